//! The `motion_blur` node: motion blur of the camera and objects moving while the
//! shutter is open.
//!
//! The talk names "heavy DOF & motion blur" as "the most important techniques to
//! achieve that 'real world mini' look". The scene gives the motion
//! (`Camera::velocity`, and each object's `velocity` and `spin`, over
//! `Camera::shutter` seconds, the frame at mid-exposure). Each pixel's point, from the
//! depth buffer, is moved by its object's motion ([`VELOCITY`], which the forward pass
//! writes: the half chord of the point's path, straight or along an arc) and
//! projected with the camera at the shutter's opening and at its close; half the difference is
//! the pixel's half motion `v` in pixels (at most `max_radius`), so near things smear
//! more than far ones; a first pass writes it for every pixel, which the tiles and the
//! taps read. The blur takes `samples` taps on a line through the pixel as
//! long as the longest motion of the 8 x 8 blocks within reach (odd taps along the
//! pixel's own motion where it has one), each tap offset by a hashed fraction of the
//! spacing so that a long smear shows as fine noise rather than as copies. Scatter as
//! gather, with the taps in two layers: a tap in front of the pixel reaches it by
//! `saturate(|v_tap| - r + 0.5)` at `r` pixels over the length `max(2 |v_tap|, 1)` it
//! is smeared over, and covers it by the sum of such weights (at most 1); a tap behind
//! reaches it through the pixel's own smear (`|v_pixel|` in place of `|v_tap|`), and
//! the uncovered rest is the mean of the pixel and those taps. So a moving edge is
//! half see-through at its middle, and a still surface over a moving one stays sharp.
//! Depths come from the opaque depth buffer alone: transparent layers and particles
//! are smeared as the surface behind them. The smear is centred on the pixel: where
//! the camera moves along its view, a point's image moves along a straight line but
//! at an uneven speed, and its mid-exposure position is not halfway between the two
//! ends, so such a smear is centred slightly off. Transparent objects write no motion,
//! so a moving one is smeared as the opaque surface behind it. With nothing moving
//! (the default) the node copies its input exactly. [`motion_blur_cpu`] is the same on
//! the CPU.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Slot,
    TextureNeeds, TextureSlot,
};
use voxlight_scene::Scene;

use crate::forward::{DEPTH, VELOCITY};

/// The frame smeared by the camera's and objects' motion (RGBA16F, the input's size).
pub const HDR_MOTION: TextureSlot = Slot::new("hdr_motion");

/// The shader (needs nothing before it).
pub const MOTION_BLUR_WGSL: &str = include_str!("shaders/motion_blur.wgsl");

/// The side, in pixels, of the blocks whose longest motion sets the gather's line
/// (the shader's `TILE`).
pub const MOTION_TILE: u32 = 8;

/// Parameters of the motion blur (`--set motion_blur.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionBlurParams {
    /// The longest half motion (and half the gather's line), in pixels of the output.
    /// Default 24; [1, 64].
    pub max_radius: f32,
    /// Taps of the gather. Default 24; 1..=256.
    pub samples: u32,
}

impl Default for MotionBlurParams {
    fn default() -> Self {
        MotionBlurParams {
            max_radius: 24.0,
            samples: 24,
        }
    }
}

impl Params for MotionBlurParams {
    fn validate(&self) -> Result<(), String> {
        crate::fullscreen::check_gather(self.max_radius, self.samples, 256)
    }
}

/// The scene's motion as the node sees it, for an output of `size` pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// The depth buffer's near plane.
    pub near: f32,
    /// The depth buffer's far plane.
    pub far: f32,
    /// `tan(fov / 2)`.
    pub tan_half: f32,
    /// Width over height.
    pub aspect: f32,
    /// The camera's displacement in view space from mid-exposure to the shutter's
    /// close: the view rotation of `velocity * shutter / 2` (0 for a still camera).
    pub shift: [f32; 3],
    /// The view rotation's rows (world to view), which turn an object's motion
    /// ([`VELOCITY`]) into view space.
    pub rotation: [[f32; 3]; 3],
    /// Whether the camera or an object moves ([`Scene::has_motion`]).
    pub moving: bool,
    /// The output's size in pixels.
    pub size: [u32; 2],
}

impl Motion {
    /// The motion of `scene`'s camera for an output of `size` pixels.
    pub fn of(scene: &Scene, size: [u32; 2]) -> Motion {
        let aspect = size[0] as f32 / size[1].max(1) as f32;
        let (near, far) = voxlight_voxel::gpu::clip_planes(scene, aspect);
        let c = &scene.camera;
        let view = c.view_matrix();
        let shift = if c.is_moving() {
            view.transform_vector3(glam::Vec3::from(c.velocity) * (c.shutter * 0.5))
                .to_array()
        } else {
            [0.0; 3]
        };
        let m = glam::Mat3::from_mat4(view).transpose();
        Motion {
            near,
            far,
            tan_half: (c.fov.to_radians() * 0.5).tan(),
            aspect,
            shift,
            rotation: [
                m.x_axis.to_array(),
                m.y_axis.to_array(),
                m.z_axis.to_array(),
            ],
            moving: scene.has_motion(),
            size,
        }
    }

    /// Whether anything moves.
    pub fn moving(&self) -> bool {
        self.moving
    }

    /// The distance along the view axis of depth-buffer value `d`.
    pub fn view_depth(&self, d: f32) -> f32 {
        crate::fullscreen::view_depth(self.near, self.far, d)
    }

    /// The pixel position of view-space point `q` (its depth kept at least `near`).
    fn project(&self, q: [f32; 3]) -> [f32; 2] {
        let z = (-q[2]).max(self.near);
        let nx = q[0] / (z * self.tan_half * self.aspect);
        let ny = q[1] / (z * self.tan_half);
        [
            (nx + 1.0) * 0.5 * self.size[0] as f32,
            (1.0 - ny) * 0.5 * self.size[1] as f32,
        ]
    }

    /// Half the motion over the shutter, in pixels, of the point at view depth `z`
    /// seen at pixel position `c` (`(x + 0.5, y + 0.5)` is pixel `(x, y)`'s centre)
    /// on an object moving by `object` world units from mid-exposure to the close
    /// ([`VELOCITY`]; 0 for a still one): where it is seen at the close less where at
    /// the opening, over 2, at most `max_radius` long.
    pub fn velocity(&self, c: [f32; 2], z: f32, object: [f32; 3], max_radius: f32) -> [f32; 2] {
        let (w, h) = (self.size[0] as f32, self.size[1] as f32);
        let nx = 2.0 * c[0] / w - 1.0;
        let ny = 1.0 - 2.0 * c[1] / h;
        let p = [
            nx * self.tan_half * self.aspect * z,
            ny * self.tan_half * z,
            -z,
        ];
        // the point's displacement from the camera's, in view space
        let r = &self.rotation;
        let dot = |a: &[f32; 3]| a[0] * object[0] + a[1] * object[1] + a[2] * object[2];
        let o = [dot(&r[0]), dot(&r[1]), dot(&r[2])];
        let s = [
            o[0] - self.shift[0],
            o[1] - self.shift[1],
            o[2] - self.shift[2],
        ];
        let a = self.project([p[0] + s[0], p[1] + s[1], p[2] + s[2]]);
        let b = self.project([p[0] - s[0], p[1] - s[1], p[2] - s[2]]);
        let mut v = [(a[0] - b[0]) * 0.5, (a[1] - b[1]) * 0.5];
        // a point at an infinite or NaN depth does not move (the shader's test)
        if !(v[0].abs() <= 1e30 && v[1].abs() <= 1e30) {
            v = [0.0; 2];
        }
        let l = (v[0] * v[0] + v[1] * v[1]).sqrt();
        if l > max_radius {
            [v[0] * (max_radius / l), v[1] * (max_radius / l)]
        } else {
            v
        }
    }
}

/// A pixel's offset of its taps along their line, in [0, 1) (the shader's `jitter`).
pub fn motion_jitter(x: u32, y: u32) -> f32 {
    let h = (x.wrapping_mul(0x9E37_79B9) ^ y.wrapping_mul(0x85EB_CA6B)).wrapping_mul(0xC2B2_AE35);
    (h >> 8) as f32 / 16_777_216.0
}

fn len2(v: [f32; 2]) -> f32 {
    v[0] * v[0] + v[1] * v[1]
}

/// The node's blur on the CPU: `hdr` (RGBA, x fastest, y down), `depth` (the depth
/// buffer) and `objects` (each pixel's object motion, [`VELOCITY`]'s xyz) of
/// `motion.size` pixels smeared by `motion` with `params`.
pub fn motion_blur_cpu(
    hdr: &[[f32; 4]],
    depth: &[f32],
    objects: &[[f32; 4]],
    motion: &Motion,
    params: &MotionBlurParams,
) -> Vec<[f32; 4]> {
    let (w, h) = (motion.size[0] as i64, motion.size[1] as i64);
    if !motion.moving() {
        return hdr.to_vec();
    }
    let max_r = params.max_radius;
    let obj = |i: usize| [objects[i][0], objects[i][1], objects[i][2]];
    let vel = |x: i64, y: i64| {
        let i = (y * w + x) as usize;
        let z = motion.view_depth(depth[i]);
        (
            z,
            motion.velocity([x as f32 + 0.5, y as f32 + 0.5], z, obj(i), max_r),
        )
    };
    // the longest motion of each block
    let t = MOTION_TILE as i64;
    let (tw, th) = ((w + t - 1) / t, (h + t - 1) / t);
    let mut tiles = vec![[0.0f32; 2]; (tw * th) as usize];
    for ty in 0..th {
        for tx in 0..tw {
            let mut m = [0.0f32; 2];
            for y in 0..t {
                for x in 0..t {
                    let v = vel((tx * t + x).min(w - 1), (ty * t + y).min(h - 1)).1;
                    if len2(v) > len2(m) {
                        m = v;
                    }
                }
            }
            tiles[(ty * tw + tx) as usize] = m;
        }
    }
    let reach = (max_r / MOTION_TILE as f32).ceil() as i64;
    let n = params.samples;
    let mut out = Vec::with_capacity(hdr.len());
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let centre = hdr[i];
            let (zp, vp) = vel(x, y);
            let lp = len2(vp).sqrt();
            let mut vn = vp;
            for ty in -reach..=reach {
                for tx in -reach..=reach {
                    let kx = (x / t + tx).clamp(0, tw - 1);
                    let ky = (y / t + ty).clamp(0, th - 1);
                    let v = tiles[(ky * tw + kx) as usize];
                    if len2(v) > len2(vn) {
                        vn = v;
                    }
                }
            }
            let len = len2(vn).sqrt();
            if len < 0.5 {
                out.push(centre);
                continue;
            }
            let dn = [vn[0] / len, vn[1] / len];
            let dp = if lp >= 0.5 {
                [vp[0] / lp, vp[1] / lp]
            } else {
                dn
            };
            let spacing = 2.0 * len / n as f32;
            let j = motion_jitter(x as u32, y as u32);
            let w0 = 1.0 / (2.0 * lp).max(1.0);
            let mut back = [centre[0] * w0, centre[1] * w0, centre[2] * w0];
            let mut back_w = w0;
            let (mut front, mut front_w) = ([0.0f32; 3], 0.0f32);
            for k in 0..n {
                let tk = -1.0 + 2.0 * (k as f32 + j) / n as f32;
                let d = if k & 1 == 1 { dp } else { dn };
                let o = [d[0] * (tk * len), d[1] * (tk * len)];
                let qx = ((x as f32 + 0.5 + o[0]).floor() as i64).clamp(0, w - 1);
                let qy = ((y as f32 + 0.5 + o[1]).floor() as i64).clamp(0, h - 1);
                let q = (qy * w + qx) as usize;
                let zq = motion.view_depth(depth[q]);
                let is_front = zq < zp;
                let v = if is_front {
                    let vq = motion.velocity([qx as f32 + 0.5, qy as f32 + 0.5], zq, obj(q), max_r);
                    len2(vq).sqrt()
                } else {
                    lp
                };
                let r = (v - tk.abs() * len + 0.5).clamp(0.0, 1.0);
                if r <= 0.0 {
                    continue;
                }
                let wk = spacing * r / (2.0 * v).max(1.0);
                let (sum, sw) = if is_front {
                    (&mut front, &mut front_w)
                } else {
                    (&mut back, &mut back_w)
                };
                for c in 0..3 {
                    sum[c] += hdr[q][c] * wk;
                }
                *sw += wk;
            }
            let a = front_w.min(1.0);
            let mut px = [0.0f32; 4];
            for c in 0..3 {
                px[c] = back[c] / back_w * (1.0 - a);
                if front_w > 0.0 {
                    px[c] += front[c] / front_w * a;
                }
            }
            px[3] = centre[3];
            out.push(px);
        }
    }
    out
}

/// Smears an HDR slot (RGBA16F; the frame through the lens in the standard one) by
/// the scene camera's and objects' motion into [`HDR_MOTION`]. Labelled `motion_blur`.
pub struct MotionBlurNode {
    input: TextureSlot,
    scene: Scene,
    params: MotionBlurParams,
    prepared: Option<Prepared>,
}

struct Prepared {
    /// The motion for the output's size, taken once (the scene's bounds decide its
    /// clip planes, and an OBJ object's bounds are read from its file).
    motion: Motion,
    velocity: (wgpu::RenderPipeline, wgpu::BindGroup),
    motion_view: wgpu::TextureView,
    tiles: (wgpu::RenderPipeline, wgpu::BindGroup),
    tile_view: wgpu::TextureView,
    blur: (wgpu::RenderPipeline, wgpu::BindGroup),
    uniform: wgpu::Buffer,
}

impl MotionBlurNode {
    /// Motion blur of `scene`'s camera over `input`.
    pub fn reading(scene: &Scene, input: TextureSlot) -> Self {
        MotionBlurNode {
            input,
            scene: scene.clone(),
            params: MotionBlurParams::default(),
            prepared: None,
        }
    }

    fn uniform(&self, m: &Motion) -> [f32; 24] {
        let s = m.shift;
        let r = &m.rotation;
        [
            m.near,
            m.far,
            m.tan_half,
            m.aspect,
            s[0],
            s[1],
            s[2],
            if m.moving() { 1.0 } else { 0.0 },
            self.params.max_radius,
            self.params.samples as f32,
            0.0,
            0.0,
            r[0][0],
            r[0][1],
            r[0][2],
            0.0,
            r[1][0],
            r[1][1],
            r[1][2],
            0.0,
            r[2][0],
            r[2][1],
            r[2][2],
            0.0,
        ]
    }
}

impl Node for MotionBlurNode {
    fn label(&self) -> &str {
        "motion_blur"
    }
    fn technique(&self) -> &str {
        if self.scene.has_moving_objects() {
            "camera and object motion, scatter-as-gather"
        } else if self.scene.has_motion() {
            "camera motion, scatter-as-gather"
        } else {
            "nothing moves, a copy"
        }
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::TextureUsages as T;
        d.read_texture(self.input, T::TEXTURE_BINDING, crate::HDR_TARGET)
            .read_texture(
                DEPTH,
                T::TEXTURE_BINDING,
                TextureNeeds::d2(wgpu::TextureFormat::Depth32Float),
            )
            .read_texture(
                VELOCITY,
                T::TEXTURE_BINDING,
                TextureNeeds::d2(wgpu::TextureFormat::Rgba16Float),
            )
            .write(
                HDR_MOTION,
                crate::fullscreen::same_size(self.input, wgpu::TextureFormat::Rgba16Float),
            );
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        use wgpu::BindingResource as R;
        let device = ctx.device;
        crate::fullscreen::one_size(ctx, "motion_blur", &[self.input, DEPTH])?;
        let t = ctx.res.texture(HDR_MOTION)?;
        let motion = Motion::of(&self.scene, [t.width(), t.height()]);
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("motion blur params"),
            contents: bytemuck::cast_slice(&self.uniform(&motion)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let module = create_shader(device, "motion_blur", "motion_blur.wgsl", MOTION_BLUR_WGSL)?;
        // the blocks' longest motions: RG32F, so the gather's line is the CPU's exactly
        // each pixel's half motion, and the blocks' longest: RG32F, so the gather's
        // line is the CPU's exactly
        let motion_view = crate::fullscreen::own_target(
            device,
            "motion blur motion",
            [t.width(), t.height()],
            wgpu::TextureFormat::Rg32Float,
        );
        let tile_view = crate::fullscreen::own_target(
            device,
            "motion blur tiles",
            [
                t.width().div_ceil(MOTION_TILE),
                t.height().div_ceil(MOTION_TILE),
            ],
            wgpu::TextureFormat::Rg32Float,
        );
        let make = |entry: &str, format, entries: &[(u32, R)]| {
            let p = crate::fullscreen::pipeline(device, &module, entry, format);
            let g =
                crate::fullscreen::bind_group(device, &p.get_bind_group_layout(0), entry, entries);
            (p, g)
        };
        let rg = wgpu::TextureFormat::Rg32Float;
        let velocity = make(
            "fs_velocity",
            rg,
            &[
                (1, R::TextureView(ctx.res.view(DEPTH)?)),
                (2, uniform.as_entire_binding()),
                (4, R::TextureView(ctx.res.view(VELOCITY)?)),
            ],
        );
        let tiles = make("fs_tiles", rg, &[(5, R::TextureView(&motion_view))]);
        let blur = make(
            "fs_blur",
            wgpu::TextureFormat::Rgba16Float,
            &[
                (0, R::TextureView(ctx.res.view(self.input)?)),
                (1, R::TextureView(ctx.res.view(DEPTH)?)),
                (2, uniform.as_entire_binding()),
                (3, R::TextureView(&tile_view)),
                (5, R::TextureView(&motion_view)),
            ],
        );
        self.prepared = Some(Prepared {
            motion,
            velocity,
            motion_view,
            tiles,
            tile_view,
            blur,
            uniform,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared {
                node: "motion_blur".into(),
            });
        };
        // the parameters may change between frames; the motion does not
        let v = self.uniform(&p.motion);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::cast_slice(&v));
        if p.motion.moving() {
            crate::fullscreen::pass_into(
                ctx,
                "motion blur motion",
                &p.motion_view,
                &p.velocity.0,
                &p.velocity.1,
            );
            crate::fullscreen::pass_into(
                ctx,
                "motion blur tiles",
                &p.tile_view,
                &p.tiles.0,
                &p.tiles.1,
            );
        }
        crate::fullscreen::pass(ctx, "motion blur", HDR_MOTION, &p.blur.0, &p.blur.1)
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "motion_blur", key, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera moving sideways smears a point by `velocity * shutter` over its
    /// depth (in pixels of the focal length), nearer points farther; moving along
    /// its view, the centre of the frame stays put and the edges spread out.
    #[test]
    fn a_pixel_moves_as_the_camera_does() {
        let mut s = Scene::default();
        s.camera.velocity = [6.0, 0.0, 0.0];
        s.camera.shutter = 0.5;
        let m = Motion::of(&s, [160, 90]);
        // the camera moves 3 units right; a point 10 units deep moves 3 / 10 of the
        // half-height's 10 tan(22.5 deg) ... = 3 / (10 tan) * 45 pixels left
        let f = 45.0 / (22.5f32).to_radians().tan();
        for z in [5.0f32, 10.0, 20.0] {
            let v = m.velocity([80.0, 45.0], z, [0.0; 3], 64.0);
            let want = -3.0 / z * f * 0.5;
            assert!(
                (v[0] - want).abs() < 1e-3 * want.abs(),
                "{z}: {v:?} vs {want}"
            );
            assert!(v[1].abs() < 1e-4);
        }
        // at most max_radius long
        let v = m.velocity([80.0, 45.0], 1.0, [0.0; 3], 4.0);
        assert!((len2(v).sqrt() - 4.0).abs() < 1e-4);
        // forward: the centre is still, a pixel right of it moves right (outward)
        s.camera.velocity = [0.0, 0.0, -4.0];
        let m = Motion::of(&s, [160, 90]);
        let c = m.velocity([80.0, 45.0], 10.0, [0.0; 3], 64.0);
        assert!(len2(c).sqrt() < 1e-4, "{c:?}");
        let r = m.velocity([150.0, 45.0], 10.0, [0.0; 3], 64.0);
        assert!(r[0] > 1.0 && r[1].abs() < 1e-3, "{r:?}");
        // still
        s.camera.velocity = [0.0; 3];
        assert!(!Motion::of(&s, [160, 90]).moving());
        // an object moving right before a still camera moves on screen as the camera
        // moving left would make it
        s.objects
            .push(voxlight_scene::Object::new(voxlight_scene::Shape::Box {
                size: [1.0; 3],
            }));
        s.objects[0].velocity = [6.0, 0.0, 0.0];
        s.camera.shutter = 0.5;
        let m = Motion::of(&s, [160, 90]);
        assert!(m.moving());
        let o = m.velocity([60.0, 30.0], 8.0, [1.5, 0.0, 0.0], 64.0);
        s.objects[0].velocity = [0.0; 3];
        s.camera.velocity = [-6.0, 0.0, 0.0];
        let c = Motion::of(&s, [160, 90]).velocity([60.0, 30.0], 8.0, [0.0; 3], 64.0);
        assert!(
            (o[0] - c[0]).abs() < 1e-4 && (o[1] - c[1]).abs() < 1e-4,
            "{o:?} {c:?}"
        );
        assert!(o[0] > 1.0, "{o:?}");
        // the object moving with the camera stands still on screen (its motion as
        // the scene's GPU objects give it)
        s.objects[0].velocity = [-6.0, 0.0, 0.0];
        let m = Motion::of(&s, [160, 90]);
        let g = voxlight_voxel::gpu::objects(&s)[0].motion;
        let v = m.velocity([60.0, 30.0], 8.0, [g[0], g[1], g[2]], 64.0);
        assert!(v[0].abs() < 1e-4 && v[1].abs() < 1e-4, "{v:?}");
        // the jitter is a fraction
        for (x, y) in [(0, 0), (5, 7), (1000, 3)] {
            assert!((0.0..1.0).contains(&motion_jitter(x, y)));
        }
    }

    /// A flat wall, all of it moving the same: the blur is a box filter along the
    /// motion, so a step edge in its colour becomes a ramp about `2 |v|` long.
    #[test]
    fn a_uniform_motion_is_a_box_filter() {
        let mut s = Scene::default();
        s.camera.velocity = [20.0, 0.0, 0.0];
        s.camera.shutter = 1.0;
        let (w, h) = (96u32, 8u32);
        let mut m = Motion::of(&s, [w, h]);
        m.near = 1.0;
        m.far = 100.0;
        // every pixel at depth 10 (the depth buffer's value for it)
        let d = (m.far * (10.0 - m.near)) / (10.0 * (m.far - m.near));
        assert!((m.view_depth(d) - 10.0).abs() < 1e-3);
        let depth = vec![d; (w * h) as usize];
        let still = vec![[0.0f32; 4]; (w * h) as usize];
        let hdr: Vec<[f32; 4]> = (0..w * h)
            .map(|i| {
                if i % w < w / 2 {
                    [0.0; 4]
                } else {
                    [1.0, 1.0, 1.0, 1.0]
                }
            })
            .collect();
        let params = MotionBlurParams {
            max_radius: 64.0,
            samples: 64,
        };
        let v = m.velocity([48.0, 4.0], 10.0, [0.0; 3], 64.0);
        let l = len2(v).sqrt();
        assert!(l > 3.0 && l < 64.0, "{l}");
        let out = motion_blur_cpu(&hdr, &depth, &still, &m, &params);
        let row = &out[(4 * w) as usize..(5 * w) as usize];
        // far from the edge: untouched; across it, the box's ramp
        assert_eq!(row[2][0], 0.0);
        assert_eq!(row[(w - 3) as usize][0], 1.0);
        for x in 0..w {
            let d = x as f32 + 0.5 - 48.0;
            let want = ((d + l) / (2.0 * l)).clamp(0.0, 1.0);
            let got = row[x as usize][0];
            assert!(
                (got - want).abs() < 0.12,
                "x {x}: {got} vs the box's {want} (half motion {l})"
            );
        }
        // with few taps each is jittered over its whole share of the line: over the
        // rows the ramp is still centred (no bias to either side)
        for n in [2u32, 4, 7] {
            let few = MotionBlurParams {
                max_radius: 64.0,
                samples: n,
            };
            let out = motion_blur_cpu(&hdr, &depth, &still, &m, &few);
            let (mut bias, mut count) = (0.0f32, 0);
            for y in 0..h {
                for x in 0..w {
                    let d = x as f32 + 0.5 - 48.0;
                    if d.abs() < l {
                        bias += out[(y * w + x) as usize][0] - (d + l) / (2.0 * l);
                        count += 1;
                    }
                }
            }
            let bias = bias / count as f32;
            assert!(bias.abs() < 0.03, "{n} taps: the ramp is off by {bias}");
        }
    }
}
