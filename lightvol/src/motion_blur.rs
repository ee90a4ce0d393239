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
//! The smear is centred on the pixel: where the camera moves along its view, a
//! point's image moves along a straight line but at an uneven speed, and its
//! mid-exposure position is not halfway between the two ends, so such a smear is
//! centred slightly off.
//!
//! **Two layers.** A node built [`MotionBlurNode::with_layers`] (against the fog's
//! layers) or [`MotionBlurNode::with_layers_of`] (the standard frame's: against the
//! `dof` node's blurred ones), in a scene with transparent objects, splits its input
//! into the opaque surface and the front layer ([`crate::layers`]), smears the surface as
//! above, and the front layer (premultiplied colour and coverage) by its own motion:
//! each pixel's point at the layer's mean distance ([`TRANSPARENT_DISTANCE`]) moved
//! by its mean object motion ([`TRANSPARENT_VELOCITY`], which the forward pass writes
//! for the transparent surfaces), projected at the shutter's opening and close as
//! the opaque points are; the layer is one surface (no depth order within it, and
//! where it covers nothing it moves with the longest front motion in reach), laid
//! over the smeared surface. `motion_blur.layers=1`, and a node built without the
//! layers, smear the whole frame by the opaque surface's motion, so a moving
//! transparent object is smeared as what is behind it. With nothing moving (the
//! default) the node copies its input exactly. [`motion_blur_cpu`] and
//! [`motion_blur_layers_cpu`] are the same on the CPU.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Slot,
    TextureNeeds, TextureSlot,
};
use voxlight_scene::Scene;

use crate::forward::{
    DEPTH, DISTANCE_FORMAT, TRANSPARENT_DISTANCE, TRANSPARENT_VELOCITY, VELOCITY,
};
use crate::layers::{split_layers, Split, COVERED, HDR_BEHIND, HDR_FRONT};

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
    /// Taps of the gather (of each layer). Default 24; 1..=256.
    pub samples: u32,
    /// 2: the transparent layers are smeared by their own motion apart from the
    /// surface behind them (for a node built [`MotionBlurNode::with_layers`], in a
    /// scene with transparent objects); 1: the frame is smeared as one layer by the
    /// opaque surface's motion. Default 2.
    pub layers: u32,
}

impl Default for MotionBlurParams {
    fn default() -> Self {
        MotionBlurParams {
            max_radius: 24.0,
            samples: 24,
            layers: 2,
        }
    }
}

impl Params for MotionBlurParams {
    fn validate(&self) -> Result<(), String> {
        crate::fullscreen::check_gather(self.max_radius, self.samples, 256, self.layers)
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

    /// The distance along the view axis of a point `distance` from the eye on the
    /// ray through the centre of pixel `p`.
    pub fn axis_depth(&self, distance: f32, p: [u32; 2]) -> f32 {
        crate::fullscreen::axis_depth(distance, p, self.size, self.tan_half, self.aspect)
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

/// Each pixel's half motion in pixels and the longest of each block, on the CPU (the
/// shader's motion and tile targets).
struct Field {
    size: [i64; 2],
    v: Vec<[f32; 2]>,
    tiles: Vec<[f32; 2]>,
    tile_size: [i64; 2],
    reach: i64,
}

impl Field {
    fn new(size: [u32; 2], max_r: f32, v: Vec<[f32; 2]>) -> Field {
        let (w, h, t) = (size[0] as i64, size[1] as i64, MOTION_TILE as i64);
        let (tw, th) = ((w + t - 1) / t, (h + t - 1) / t);
        let mut tiles = vec![[0.0f32; 2]; (tw * th) as usize];
        for ty in 0..th {
            for tx in 0..tw {
                let mut m = [0.0f32; 2];
                for y in 0..t {
                    for x in 0..t {
                        let (px, py) = ((tx * t + x).min(w - 1), (ty * t + y).min(h - 1));
                        let vq = v[(py * w + px) as usize];
                        if len2(vq) > len2(m) {
                            m = vq;
                        }
                    }
                }
                tiles[(ty * tw + tx) as usize] = m;
            }
        }
        Field {
            size: [w, h],
            v,
            tiles,
            tile_size: [tw, th],
            reach: (max_r / MOTION_TILE as f32).ceil() as i64,
        }
    }

    /// The longest motion of the blocks in reach of pixel (x, y) (at least `own`).
    fn longest(&self, x: i64, y: i64, own: [f32; 2]) -> [f32; 2] {
        let (t, [tw, th]) = (MOTION_TILE as i64, self.tile_size);
        let mut vn = own;
        for ty in -self.reach..=self.reach {
            for tx in -self.reach..=self.reach {
                let kx = (x / t + tx).clamp(0, tw - 1);
                let ky = (y / t + ty).clamp(0, th - 1);
                let v = self.tiles[(ky * tw + kx) as usize];
                if len2(v) > len2(vn) {
                    vn = v;
                }
            }
        }
        vn
    }

    /// The pixel tap `k` of `n` lands on, along `d` (unit) at `tk` of `len`, and `tk`.
    fn tap(&self, [x, y]: [i64; 2], k: u32, n: u32, j: f32, d: [f32; 2], len: f32) -> (usize, f32) {
        let [w, h] = self.size;
        let tk = -1.0 + 2.0 * (k as f32 + j) / n as f32;
        let o = [d[0] * (tk * len), d[1] * (tk * len)];
        let qx = ((x as f32 + 0.5 + o[0]).floor() as i64).clamp(0, w - 1);
        let qy = ((y as f32 + 0.5 + o[1]).floor() as i64).clamp(0, h - 1);
        ((qy * w + qx) as usize, tk)
    }
}

/// The unit directions of a smear: `vn`'s (the longest, `len` long) and the pixel's
/// own `vp` where it moves half a pixel (else `vn`'s).
fn directions(vn: [f32; 2], len: f32, vp: [f32; 2]) -> ([f32; 2], [f32; 2]) {
    let dn = [vn[0] / len, vn[1] / len];
    let lp = len2(vp).sqrt();
    let dp = if lp >= 0.5 {
        [vp[0] / lp, vp[1] / lp]
    } else {
        dn
    };
    (dn, dp)
}

/// The opaque smear of `src` at pixel (x, y) along the longest motion `vn` in reach
/// (at least half a pixel long): the shader's `smear_opaque`.
fn smear_opaque(
    src: &[[f32; 4]],
    depth: &[f32],
    motion: &Motion,
    f: &Field,
    [x, y]: [i64; 2],
    vn: [f32; 2],
    n: u32,
) -> [f32; 3] {
    let i = (y * f.size[0] + x) as usize;
    let zp = motion.view_depth(depth[i]);
    let vp = f.v[i];
    let lp = len2(vp).sqrt();
    let len = len2(vn).sqrt();
    let (dn, dp) = directions(vn, len, vp);
    let spacing = 2.0 * len / n as f32;
    let j = motion_jitter(x as u32, y as u32);
    let w0 = 1.0 / (2.0 * lp).max(1.0);
    let mut back = [src[i][0] * w0, src[i][1] * w0, src[i][2] * w0];
    let mut back_w = w0;
    let (mut front, mut front_w) = ([0.0f32; 3], 0.0f32);
    for k in 0..n {
        let d = if k & 1 == 1 { dp } else { dn };
        let (q, tk) = f.tap([x, y], k, n, j, d, len);
        let is_front = motion.view_depth(depth[q]) < zp;
        let v = if is_front { len2(f.v[q]).sqrt() } else { lp };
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
            sum[c] += src[q][c] * wk;
        }
        *sw += wk;
    }
    let a = front_w.min(1.0);
    [0, 1, 2].map(|c| {
        let mut px = back[c] / back_w * (1.0 - a);
        if front_w > 0.0 {
            px += front[c] / front_w * a;
        }
        px
    })
}

/// The front layer's smear (premultiplied colour, coverage) at pixel (x, y) along
/// its longest motion `vn` in reach (at least half a pixel long): one surface, each
/// tap smeared over its own motion, where it covers nothing over `vn`'s. The
/// shader's `smear_front`.
fn smear_front(
    near: &[[f32; 4]],
    coverage: &[[f32; 4]],
    f: &Field,
    [x, y]: [i64; 2],
    vn: [f32; 2],
    n: u32,
) -> [f32; 4] {
    let i = (y * f.size[0] + x) as usize;
    let len = len2(vn).sqrt();
    // the layer's own motion where the transparent surfaces cover a pixel, else (a
    // hole, or only a blurred front's halo) the longest in reach
    let own = |q: usize| {
        if 1.0 - coverage[q][3] > COVERED {
            f.v[q]
        } else {
            vn
        }
    };
    let vp = own(i);
    let lp = len2(vp).sqrt();
    let (dn, dp) = directions(vn, len, vp);
    let spacing = 2.0 * len / n as f32;
    let j = motion_jitter(x as u32, y as u32);
    let w0 = 1.0 / (2.0 * lp).max(1.0);
    let mut sum = near[i].map(|v| v * w0);
    let mut wsum = w0;
    for k in 0..n {
        let d = if k & 1 == 1 { dp } else { dn };
        let (q, tk) = f.tap([x, y], k, n, j, d, len);
        let v = len2(own(q)).sqrt();
        let r = (v - tk.abs() * len + 0.5).clamp(0.0, 1.0);
        if r <= 0.0 {
            continue;
        }
        let wk = spacing * r / (2.0 * v).max(1.0);
        for c in 0..4 {
            sum[c] += near[q][c] * wk;
        }
        wsum += wk;
    }
    sum.map(|v| v / wsum)
}

/// Each pixel's half motion (the opaque surface's) from the depth buffer and the
/// object motion.
fn opaque_motion(
    depth: &[f32],
    objects: &[[f32; 4]],
    motion: &Motion,
    max_r: f32,
) -> Vec<[f32; 2]> {
    let w = motion.size[0] as usize;
    (0..depth.len())
        .map(|i| {
            let z = motion.view_depth(depth[i]);
            let c = [(i % w) as f32 + 0.5, (i / w) as f32 + 0.5];
            let o = objects[i];
            motion.velocity(c, z, [o[0], o[1], o[2]], max_r)
        })
        .collect()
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
    if !motion.moving() {
        return hdr.to_vec();
    }
    let (w, h) = (motion.size[0] as i64, motion.size[1] as i64);
    let max_r = params.max_radius;
    let f = Field::new(
        motion.size,
        max_r,
        opaque_motion(depth, objects, motion, max_r),
    );
    let mut out = Vec::with_capacity(hdr.len());
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let vn = f.longest(x, y, f.v[i]);
            if len2(vn).sqrt() < 0.5 {
                out.push(hdr[i]);
                continue;
            }
            let c = smear_opaque(hdr, depth, motion, &f, [x, y], vn, params.samples);
            out.push([c[0], c[1], c[2], hdr[i][3]]);
        }
    }
    out
}

/// The layers [`motion_blur_layers_cpu`] reads besides the frame: the fog's
/// [`HDR_FRONT`] and [`HDR_BEHIND`] and the forward pass's [`TRANSPARENT_DISTANCE`]
/// (channel 0) and [`TRANSPARENT_VELOCITY`] (xyz), per pixel.
pub struct FrontLayer<'a> {
    /// The front layer the input is split against: the fog's [`HDR_FRONT`], or the
    /// depth of field's [`crate::HDR_DOF_FRONT`] after it.
    pub front: &'a [[f32; 4]],
    /// The surface behind it: [`HDR_BEHIND`], or [`crate::HDR_DOF_BEHIND`].
    pub behind: &'a [[f32; 4]],
    /// The fog's [`HDR_FRONT`], whose coverage weights the distances and motions.
    pub coverage: &'a [[f32; 4]],
    /// [`TRANSPARENT_DISTANCE`].
    pub distance: &'a [f32],
    /// [`TRANSPARENT_VELOCITY`].
    pub velocity: &'a [[f32; 4]],
}

/// The node's blur on the CPU with the two layers ([`MotionBlurNode::with_layers`]):
/// as [`motion_blur_cpu`], the input split ([`split_layers`]) into the surface behind,
/// smeared as above, and the front layer, smeared by its own motion (its mean distance
/// and object motion), laid over it. The split targets' half floats are not modelled.
pub fn motion_blur_layers_cpu(
    hdr: &[[f32; 4]],
    depth: &[f32],
    objects: &[[f32; 4]],
    layer: &FrontLayer,
    motion: &Motion,
    params: &MotionBlurParams,
) -> Vec<[f32; 4]> {
    if !motion.moving() {
        return hdr.to_vec();
    }
    let (w, h) = (motion.size[0] as i64, motion.size[1] as i64);
    let max_r = params.max_radius;
    let (back, near) = split_layers(hdr, layer.front, layer.behind);
    let f = Field::new(
        motion.size,
        max_r,
        opaque_motion(depth, objects, motion, max_r),
    );
    let front_v: Vec<[f32; 2]> = (0..hdr.len())
        .map(|i| {
            let cover = 1.0 - layer.coverage[i][3];
            if cover <= COVERED {
                return [0.0; 2];
            }
            let p = [(i as i64 % w) as u32, (i as i64 / w) as u32];
            let z = motion.axis_depth(layer.distance[i] / cover, p);
            let o = layer.velocity[i];
            let c = [p[0] as f32 + 0.5, p[1] as f32 + 0.5];
            motion.velocity(c, z, [o[0] / cover, o[1] / cover, o[2] / cover], max_r)
        })
        .collect();
    let ff = Field::new(motion.size, max_r, front_v);
    let mut out = Vec::with_capacity(hdr.len());
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let vn = f.longest(x, y, f.v[i]);
            let vf = ff.longest(x, y, [0.0; 2]);
            let (moves, front_moves) = (len2(vn).sqrt() >= 0.5, len2(vf).sqrt() >= 0.5);
            if !moves && !front_moves {
                out.push(hdr[i]);
                continue;
            }
            let b = if moves {
                smear_opaque(&back, depth, motion, &f, [x, y], vn, params.samples)
            } else {
                [back[i][0], back[i][1], back[i][2]]
            };
            let fr = if front_moves {
                smear_front(&near, layer.coverage, &ff, [x, y], vf, params.samples)
            } else {
                near[i]
            };
            let c = [0, 1, 2].map(|c| b[c] * (1.0 - fr[3]) + fr[c]);
            out.push([c[0], c[1], c[2], hdr[i][3]]);
        }
    }
    out
}

/// Smears an HDR slot (RGBA16F; the frame through the lens in the standard one) by
/// the scene camera's and objects' motion into [`HDR_MOTION`]. Labelled `motion_blur`.
pub struct MotionBlurNode {
    input: TextureSlot,
    scene: Scene,
    /// The layers its input is split against (built [`MotionBlurNode::with_layers`]
    /// or [`MotionBlurNode::with_layers_of`]): front, behind.
    layers_of: Option<[TextureSlot; 2]>,
    params: MotionBlurParams,
    prepared: Option<Prepared>,
}

struct Prepared {
    /// The motion for the output's size, taken once (the scene's bounds decide its
    /// clip planes, and an OBJ object's bounds are read from its file).
    motion: Motion,
    /// The two layers' split (with the layers).
    split: Option<Split>,
    /// The passes of one layer and (with the layers) of two.
    passes: [Option<Passes>; 2],
    uniform: wgpu::Buffer,
}

/// Each pixel's motion, the blocks' longest, and the blur, with their targets.
struct Passes {
    velocity: (wgpu::RenderPipeline, wgpu::BindGroup),
    motion_view: wgpu::TextureView,
    tiles: (wgpu::RenderPipeline, wgpu::BindGroup),
    tile_view: wgpu::TextureView,
    blur: (wgpu::RenderPipeline, wgpu::BindGroup),
}

impl MotionBlurNode {
    /// Motion blur of `scene`'s camera over `input`.
    pub fn reading(scene: &Scene, input: TextureSlot) -> Self {
        MotionBlurNode {
            input,
            scene: scene.clone(),
            layers_of: None,
            params: MotionBlurParams::default(),
            prepared: None,
        }
    }

    /// With the transparent layers smeared by their own motion apart from the
    /// surface behind them, when the scene has transparent objects: the node also
    /// reads the fog node's [`HDR_FRONT`] and [`HDR_BEHIND`] and the forward pass's
    /// [`TRANSPARENT_DISTANCE`] and [`TRANSPARENT_VELOCITY`] (all at the input's size).
    pub fn with_layers(self) -> Self {
        self.with_layers_of(HDR_FRONT, HDR_BEHIND)
    }

    /// [`MotionBlurNode::with_layers`], its input split against the layers in slots
    /// `front` and `behind` (in the form of [`HDR_FRONT`] and [`HDR_BEHIND`]) rather
    /// than the fog's: the standard frame's motion blur splits the depth of field's
    /// output against its blurred layers ([`crate::HDR_DOF_FRONT`],
    /// [`crate::HDR_DOF_BEHIND`]). It still reads the fog's [`HDR_FRONT`], whose
    /// coverage weights the forward pass's distances and motions.
    pub fn with_layers_of(mut self, front: TextureSlot, behind: TextureSlot) -> Self {
        self.layers_of = Some([front, behind]);
        self
    }

    /// Whether the node reads the two layers: built with them, for a scene with
    /// transparent objects.
    fn reads_layers(&self) -> bool {
        self.layers_of.is_some() && self.scene.has_transparency()
    }

    /// Whether this frame smears two layers.
    fn two_layers(&self) -> bool {
        self.reads_layers() && self.params.layers == 2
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
        match (
            self.scene.has_moving_objects(),
            self.scene.has_motion(),
            self.two_layers(),
        ) {
            (_, false, _) => "nothing moves, a copy",
            (true, _, false) => "camera and object motion, scatter-as-gather",
            (true, _, true) => "camera and object motion, scatter-as-gather, two layers",
            (false, _, false) => "camera motion, scatter-as-gather",
            (false, _, true) => "camera motion, scatter-as-gather, two layers",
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
        if let (true, Some([front, behind])) = (self.reads_layers(), self.layers_of) {
            d.read_texture(HDR_FRONT, T::TEXTURE_BINDING, crate::HDR_TARGET);
            if front.name() != HDR_FRONT.name() {
                d.read_texture(front, T::TEXTURE_BINDING, crate::HDR_TARGET);
            }
            d.read_texture(behind, T::TEXTURE_BINDING, crate::HDR_TARGET)
                .read_texture(
                    TRANSPARENT_DISTANCE,
                    T::TEXTURE_BINDING,
                    TextureNeeds::d2(DISTANCE_FORMAT),
                )
                .read_texture(
                    TRANSPARENT_VELOCITY,
                    T::TEXTURE_BINDING,
                    TextureNeeds::d2(wgpu::TextureFormat::Rgba16Float),
                );
        }
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        use wgpu::BindingResource as R;
        let device = ctx.device;
        let layers_of = self.layers_of.filter(|_| self.reads_layers());
        let layers = layers_of.is_some();
        let mut reads = vec![self.input, DEPTH, VELOCITY];
        if let Some(l) = layers_of {
            reads.extend(l);
            reads.extend([HDR_FRONT, TRANSPARENT_DISTANCE, TRANSPARENT_VELOCITY]);
        }
        let size = crate::fullscreen::one_size(ctx, "motion_blur", &reads)?;
        let motion = Motion::of(&self.scene, size);
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("motion blur params"),
            contents: bytemuck::cast_slice(&self.uniform(&motion)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let module = create_shader(device, "motion_blur", "motion_blur.wgsl", MOTION_BLUR_WGSL)?;
        let split = match layers_of {
            Some(l) => Some(Split::new(ctx, "motion_blur", self.input, l, size)?),
            None => None,
        };
        // the split layers and the front layer's distance and motion where the layers
        // are read; a 1 x 1 stand-in (never read) otherwise
        let hdr = wgpu::TextureFormat::Rgba16Float;
        let stand_in = crate::fullscreen::own_target(device, "motion blur stand-in", [1, 1], hdr);
        let (split_behind, split_front, distance, front_velocity, coverage) = match &split {
            Some(sp) => (
                sp.behind(),
                sp.front(),
                ctx.res.view(TRANSPARENT_DISTANCE)?,
                ctx.res.view(TRANSPARENT_VELOCITY)?,
                ctx.res.view(HDR_FRONT)?,
            ),
            None => (&stand_in, &stand_in, &stand_in, &stand_in, &stand_in),
        };
        let (depth, input) = (ctx.res.view(DEPTH)?, ctx.res.view(self.input)?);
        let velocity_in = ctx.res.view(VELOCITY)?;
        // one layer, and (where the layers are read) two: pipelines specialised by the
        // shader's TWO_LAYERS
        let make_passes = |two: bool| {
            let constants = [("TWO_LAYERS", if two { 1.0 } else { 0.0 })];
            // each pixel's half motion, and the blocks' longest: f32, so the gather's
            // line is the CPU's exactly; with two layers the front layer's in zw
            let format = if two {
                wgpu::TextureFormat::Rgba32Float
            } else {
                wgpu::TextureFormat::Rg32Float
            };
            let motion_view =
                crate::fullscreen::own_target(device, "motion blur motion", size, format);
            let tile_view = crate::fullscreen::own_target(
                device,
                "motion blur tiles",
                [size[0].div_ceil(MOTION_TILE), size[1].div_ceil(MOTION_TILE)],
                format,
            );
            let make = |entry: &str, format, entries: &[(u32, R)]| {
                let p =
                    crate::fullscreen::pipeline_with(device, &module, entry, &[format], &constants);
                let g = crate::fullscreen::bind_group(
                    device,
                    &p.get_bind_group_layout(0),
                    entry,
                    entries,
                );
                (p, g)
            };
            let velocity = make(
                "fs_velocity",
                format,
                &[
                    (1, R::TextureView(depth)),
                    (2, uniform.as_entire_binding()),
                    (4, R::TextureView(velocity_in)),
                    (8, R::TextureView(distance)),
                    (9, R::TextureView(front_velocity)),
                    (10, R::TextureView(coverage)),
                ],
            );
            let tiles = make("fs_tiles", format, &[(5, R::TextureView(&motion_view))]);
            let blur = make(
                "fs_blur",
                hdr,
                &[
                    (0, R::TextureView(input)),
                    (1, R::TextureView(depth)),
                    (2, uniform.as_entire_binding()),
                    (3, R::TextureView(&tile_view)),
                    (5, R::TextureView(&motion_view)),
                    (6, R::TextureView(split_behind)),
                    (7, R::TextureView(split_front)),
                    (10, R::TextureView(coverage)),
                ],
            );
            Passes {
                velocity,
                motion_view,
                tiles,
                tile_view,
                blur,
            }
        };
        let passes = [Some(make_passes(false)), layers.then(|| make_passes(true))];
        self.prepared = Some(Prepared {
            motion,
            split,
            passes,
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
        let two = self.two_layers();
        let Some(passes) = &p.passes[usize::from(two)] else {
            return Err(GraphError::NotPrepared {
                node: "motion_blur".into(),
            });
        };
        if p.motion.moving() {
            if let (true, Some(split)) = (two, &p.split) {
                split.record(ctx);
            }
            let (vp, vg) = &passes.velocity;
            crate::fullscreen::pass_into(ctx, "motion blur motion", &passes.motion_view, vp, vg);
            let (tp, tg) = &passes.tiles;
            crate::fullscreen::pass_into(ctx, "motion blur tiles", &passes.tile_view, tp, tg);
        }
        let (bp, bg) = &passes.blur;
        crate::fullscreen::pass(ctx, "motion blur", HDR_MOTION, bp, bg)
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
            ..Default::default()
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
                ..Default::default()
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
