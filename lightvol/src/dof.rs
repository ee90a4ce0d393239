//! The `dof` node: depth of field of a thin-lens camera.
//!
//! The talk names "heavy DOF & motion blur" as "the most important techniques to
//! achieve that 'real world mini' look". The scene's camera gives the lens
//! (`Camera::aperture`, its radius in world units, and `Camera::focus_distance`); a
//! point at view depth `z` is spread over a circle of confusion of radius
//! `aperture * |z - focus| / z` on the focus plane, in pixels `aperture * |z - focus| /
//! z * (height / 2) / (focus * tan(fov / 2))`, at most `max_radius`. The blur gathers
//! `samples` taps on a golden-angle spiral over a disk around each pixel (and the
//! pixel itself), its radius the largest circle of the 8 x 8 blocks in the square of
//! blocks reaching `max_radius` around the pixel's (so small circles are sampled as
//! densely as large ones, and a sharp pixel far from any blur is left as it is); each
//! tap adds its colour in proportion to how
//! far its own circle reaches this pixel (`saturate(c - r + 0.5)` at `r` pixels) over
//! the circle's area (scatter as gather), and a tap behind the pixel is cut to the
//! pixel's circle, so a sharp surface does not take the blur of what is behind it.
//! Depths come from the opaque depth buffer alone: transparent layers and particles
//! are blurred as the surface behind them (the talk's "any technique that reads back
//! the z buffer has issues with transparency"). With an aperture of 0 (a pinhole, the
//! default) the node copies its input exactly. [`dof_cpu`] is the same on the CPU.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Slot,
    TextureNeeds, TextureSlot,
};
use voxlight_scene::Scene;

use crate::forward::DEPTH;

/// The frame through the lens (RGBA16F, the input's size).
pub const HDR_DOF: TextureSlot = Slot::new("hdr_dof");

/// The shader (needs nothing before it).
pub const DOF_WGSL: &str = include_str!("shaders/dof.wgsl");

/// Parameters of the depth of field (`--set dof.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DofParams {
    /// The largest circle of confusion, and the gather's radius, in pixels of the
    /// output. Default 12; [1, 64].
    pub max_radius: f32,
    /// Taps of the gather. Default 64; 1..=512.
    pub samples: u32,
}

impl Default for DofParams {
    fn default() -> Self {
        DofParams {
            max_radius: 12.0,
            samples: 64,
        }
    }
}

impl Params for DofParams {
    fn validate(&self) -> Result<(), String> {
        crate::fullscreen::check_gather(self.max_radius, self.samples, 512)
    }
}

/// The lens as the node sees it: near and far clip distances of the depth buffer, the
/// focus distance, and the circle of confusion in pixels per unit of `|z - focus| / z`
/// for an output `height` pixels tall (0 for a pinhole).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lens {
    /// The depth buffer's near plane.
    pub near: f32,
    /// The depth buffer's far plane.
    pub far: f32,
    /// The distance in focus, along the view axis.
    pub focus: f32,
    /// `aperture * (height / 2) / (focus * tan(fov / 2))`.
    pub coc_scale: f32,
}

impl Lens {
    /// The lens of `scene`'s camera for an output of `size` pixels.
    pub fn of(scene: &Scene, size: [u32; 2]) -> Lens {
        let aspect = size[0] as f32 / size[1].max(1) as f32;
        let (near, far) = voxlight_voxel::gpu::clip_planes(scene, aspect);
        let c = &scene.camera;
        let focus = c.focus_distance();
        let t = (c.fov.to_radians() * 0.5).tan();
        Lens {
            near,
            far,
            focus,
            coc_scale: c.aperture * (size[1] as f32 * 0.5) / (focus * t),
        }
    }

    /// The distance along the view axis of depth-buffer value `d`.
    pub fn view_depth(&self, d: f32) -> f32 {
        crate::fullscreen::view_depth(self.near, self.far, d)
    }

    /// The circle of confusion's radius in pixels at view depth `z`, at most
    /// `max_radius`.
    pub fn coc(&self, z: f32, max_radius: f32) -> f32 {
        (self.coc_scale * (z - self.focus).abs() / z).min(max_radius)
    }
}

/// The tap `k` of `n` on the gather's golden-angle spiral, in units of its radius.
pub fn dof_tap(k: u32, n: u32) -> [f32; 2] {
    let r = ((k as f32 + 0.5) / n as f32).sqrt();
    let a = k as f32 * 2.399_963_2;
    [r * a.cos(), r * a.sin()]
}

/// The side, in pixels, of the blocks whose largest circle of confusion sets the
/// gather's search radius (the shader's `TILE`).
pub const DOF_TILE: u32 = 8;

/// The node's blur on the CPU: `hdr` (RGBA, x fastest, y down) and `depth` (the depth
/// buffer) of `size` pixels through `lens` with `params`.
pub fn dof_cpu(
    hdr: &[[f32; 4]],
    depth: &[f32],
    size: [u32; 2],
    lens: &Lens,
    params: &DofParams,
) -> Vec<[f32; 4]> {
    let (w, h) = (size[0] as i64, size[1] as i64);
    let max_r = params.max_radius;
    let n = params.samples;
    let disk = |c: f32| std::f32::consts::PI * c.max(0.5) * c.max(0.5);
    let taps: Vec<[f32; 2]> = (0..n).map(|k| dof_tap(k, n)).collect();
    // the largest circle of each block
    let t = DOF_TILE as i64;
    let (tw, th) = ((w + t - 1) / t, (h + t - 1) / t);
    let mut tiles = vec![0.0f32; (tw * th) as usize];
    for y in 0..h {
        for x in 0..w {
            let c = lens.coc(lens.view_depth(depth[(y * w + x) as usize]), max_r);
            let k = ((y / t) * tw + x / t) as usize;
            tiles[k] = tiles[k].max(c);
        }
    }
    let reach = (max_r / DOF_TILE as f32).ceil() as i64;
    let mut out = Vec::with_capacity(hdr.len());
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let centre = hdr[i];
            if lens.coc_scale == 0.0 {
                out.push(centre);
                continue;
            }
            let zc = lens.view_depth(depth[i]);
            let cc = lens.coc(zc, max_r);
            let mut big = cc;
            for ty in -reach..=reach {
                for tx in -reach..=reach {
                    let kx = (x / t + tx).clamp(0, tw - 1);
                    let ky = (y / t + ty).clamp(0, th - 1);
                    big = big.max(tiles[(ky * tw + kx) as usize]);
                }
            }
            if big < 0.5 {
                out.push(centre);
                continue;
            }
            let area = std::f32::consts::PI * big * big / n as f32;
            let w0 = (cc + 0.5).clamp(0.0, 1.0) / disk(cc);
            let mut sum = [centre[0] * w0, centre[1] * w0, centre[2] * w0];
            let mut wsum = w0;
            for t in &taps {
                let o = [t[0] * big, t[1] * big];
                let qx = ((x as f32 + 0.5 + o[0]).floor() as i64).clamp(0, w - 1);
                let qy = ((y as f32 + 0.5 + o[1]).floor() as i64).clamp(0, h - 1);
                let q = (qy * w + qx) as usize;
                let z = lens.view_depth(depth[q]);
                let mut c = lens.coc(z, max_r);
                if z > zc {
                    c = c.min(cc);
                }
                let reach = (c - (o[0] * o[0] + o[1] * o[1]).sqrt() + 0.5).clamp(0.0, 1.0);
                if reach <= 0.0 {
                    continue;
                }
                let wk = area * reach / disk(c);
                for ch in 0..3 {
                    sum[ch] += hdr[q][ch] * wk;
                }
                wsum += wk;
            }
            out.push([sum[0] / wsum, sum[1] / wsum, sum[2] / wsum, centre[3]]);
        }
    }
    out
}

/// Blurs an HDR slot (RGBA16F; the anti-aliased frame in the standard one) by the
/// scene camera's lens into [`HDR_DOF`]. Labelled `dof`.
pub struct DofNode {
    input: TextureSlot,
    scene: Scene,
    params: DofParams,
    prepared: Option<Prepared>,
}

struct Prepared {
    /// The lens for the output's size, taken once (the scene's bounds decide its clip
    /// planes, and an OBJ object's bounds are read from its file).
    lens: Lens,
    tiles: (wgpu::RenderPipeline, wgpu::BindGroup),
    tile_view: wgpu::TextureView,
    blur: (wgpu::RenderPipeline, wgpu::BindGroup),
    uniform: wgpu::Buffer,
}

impl DofNode {
    /// Depth of field of `scene`'s camera over `input`.
    pub fn reading(scene: &Scene, input: TextureSlot) -> Self {
        DofNode {
            input,
            scene: scene.clone(),
            params: DofParams::default(),
            prepared: None,
        }
    }

    fn open(&self) -> bool {
        self.scene.camera.aperture > 0.0
    }

    fn uniform(&self, l: &Lens) -> [f32; 8] {
        [
            l.near,
            l.far,
            l.focus,
            l.coc_scale,
            self.params.max_radius,
            self.params.samples as f32,
            if self.open() { 1.0 } else { 0.0 },
            0.0,
        ]
    }
}

impl Node for DofNode {
    fn label(&self) -> &str {
        "dof"
    }
    fn technique(&self) -> &str {
        if self.open() {
            "thin lens, scatter-as-gather"
        } else {
            "pinhole, a copy"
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
            .write(
                HDR_DOF,
                crate::fullscreen::same_size(self.input, wgpu::TextureFormat::Rgba16Float),
            );
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        use wgpu::BindingResource as R;
        let device = ctx.device;
        let t = ctx.res.texture(HDR_DOF)?;
        let lens = Lens::of(&self.scene, [t.width(), t.height()]);
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("dof params"),
            contents: bytemuck::cast_slice(&self.uniform(&lens)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let module = create_shader(device, "dof", "dof.wgsl", DOF_WGSL)?;
        // the blocks' largest circles: R32F, so the search radius is the CPU's exactly
        let tile_view = crate::fullscreen::own_target(
            device,
            "dof tiles",
            [t.width().div_ceil(DOF_TILE), t.height().div_ceil(DOF_TILE)],
            wgpu::TextureFormat::R32Float,
        );
        let tp =
            crate::fullscreen::pipeline(device, &module, "fs_tiles", wgpu::TextureFormat::R32Float);
        let tg = crate::fullscreen::bind_group(
            device,
            &tp.get_bind_group_layout(0),
            "dof tiles",
            &[
                (1, R::TextureView(ctx.res.view(DEPTH)?)),
                (2, uniform.as_entire_binding()),
            ],
        );
        let p = crate::fullscreen::pipeline(
            device,
            &module,
            "fs_dof",
            wgpu::TextureFormat::Rgba16Float,
        );
        let g = crate::fullscreen::bind_group(
            device,
            &p.get_bind_group_layout(0),
            "dof",
            &[
                (0, R::TextureView(ctx.res.view(self.input)?)),
                (1, R::TextureView(ctx.res.view(DEPTH)?)),
                (2, uniform.as_entire_binding()),
                (3, R::TextureView(&tile_view)),
            ],
        );
        self.prepared = Some(Prepared {
            lens,
            tiles: (tp, tg),
            tile_view,
            blur: (p, g),
            uniform,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared { node: "dof".into() });
        };
        // the parameters may change between frames; the lens does not
        let v = self.uniform(&p.lens);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::cast_slice(&v));
        if self.open() {
            crate::fullscreen::pass_into(ctx, "dof tiles", &p.tile_view, &p.tiles.0, &p.tiles.1);
        }
        crate::fullscreen::pass(ctx, "dof", HDR_DOF, &p.blur.0, &p.blur.1)
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "dof", key, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The depth buffer's value of a point at view depth z inverts to z, and the
    /// circle of confusion is 0 at the focus and grows away from it.
    #[test]
    fn view_depth_inverts_the_projection_and_the_circle_grows_off_focus() {
        let mut s = Scene::default();
        s.camera.aperture = 0.1;
        s.camera.focus = Some(8.0);
        let lens = Lens::of(&s, [160, 90]);
        let proj = s
            .camera
            .projection_matrix(160.0 / 90.0, lens.near, lens.far);
        for z in [lens.near * 1.5, 1.0, 7.5, 30.0, lens.far * 0.9] {
            let clip = proj * glam::Vec4::new(0.0, 0.0, -z, 1.0);
            let d = clip.z / clip.w;
            let back = lens.view_depth(d);
            assert!((back - z).abs() <= 1e-3 * z, "{z}: {back}");
        }
        assert_eq!(lens.coc(8.0, 64.0), 0.0);
        assert!(lens.coc(4.0, 64.0) > lens.coc(6.0, 64.0));
        assert!(lens.coc(30.0, 64.0) > lens.coc(12.0, 64.0));
        // 0.1 * |4 - 8| / 4 = 0.1 on the focus plane, whose 2 * 8 * tan(22.5 deg)
        // spans 90 pixels
        let want = 0.1 * 45.0 / (8.0 * (22.5f32).to_radians().tan());
        assert!((lens.coc(4.0, 64.0) - want).abs() < 1e-4);
        // the taps fill the unit disk
        for k in 0..64 {
            let t = dof_tap(k, 64);
            assert!(t[0].hypot(t[1]) <= 1.0);
        }
    }
}
