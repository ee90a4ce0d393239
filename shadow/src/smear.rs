//! Smear propagation: the occlusion toward every light built by doubling passes, in
//! place of the gather's march (talk: "was planning to then 'smear' this (propagate
//! light) in multiple steps"; the god rays' smear: "each pass doubles distance of
//! smear", "smears dark regions with MIN blending").
//!
//! Per light-volume voxel `x` and light, the occlusion is the combination of the
//! coverage at `x + (bias + i s) w`, `i = 1 ..= 2^passes`, `w` the unit texture-space
//! direction toward the light, `s = max_length / 2^passes` and `bias` a texture-space
//! distance skipped next to the voxel; samples past the light or outside the volume
//! count as empty. The `base` pass takes sample 1; pass `k` combines each voxel with the
//! value at `x + 2^(k-1) s w`, which already holds the next `2^(k-1)` samples of the
//! same ray. `passes` dispatches after the base reach `2^passes` samples, where the
//! gather takes one tap per sample. (The base pass takes one filtered tap of the
//! pyramid; each doubling pass reads the voxel's own value and filters the previous
//! pass by hand, 9 loads.) The price is the resampling: pass `k` reads the previous
//! pass trilinearly between voxels whose rays differ, so shadows blur as they travel.
//!
//! Two combinations: [`Combine::Max`] (the smear's MIN blending of light: the densest
//! occluder decides, `1 - strength * max`) and [`Combine::Absorb`] (coverage as an
//! absorbing medium: `exp(-strength * sum)` with each sample weighted by its step's
//! world length in light-volume voxel widths, [`step_length`], so a medium absorbs
//! alike along every axis; the reference renders opaque objects as opaque, so this is
//! a model of its own, not the reference's transmittance).

use serde::{Deserialize, Serialize};
use voxlight_graph::layout;
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, GraphError, ParamError, PrepareCtx, TextureNeeds, TextureSlot,
};
use voxlight_lightvol::{SplatNode, Visibility};
use voxlight_pyramid::{LEVELS, PYRAMID};
use voxlight_voxel::gpu::LightGpu;
use voxlight_voxel::slots::{FRAME, LIGHTS, PLACEMENT};
use voxlight_voxel::Placement;

/// Most doubling passes (1024 samples per ray).
const MAX_PASSES: u32 = 10;

/// How the samples of one ray combine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// The largest coverage on the ray: `saturate(1 - strength * max)`.
    Max,
    /// Coverage as absorption: `exp(-strength * sum(coverage * step))`, each step its
    /// world length in light-voxel widths ([`step_length`]).
    Absorb,
}

/// Parameters of the smear (`--set shadow.KEY=VALUE` with `shadow.technique=smear`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmearParams {
    /// Doubling passes after the base pass: `2^passes` samples per ray. Default 5
    /// (32 samples, against the gather's 24 samples, 23 taps).
    pub passes: u32,
    /// Length of the march after `bias`, in volume texture space (the gather's
    /// `max_length`, .875): the samples lie `bias + max_length * i / 2^passes` out.
    pub max_length: f32,
    /// Texture-space distance skipped next to the voxel before the samples start, so a
    /// lit surface does not shadow itself (the gather also skips its first step).
    /// Default 0.875 / 32, one step of the default march.
    pub bias: f32,
    /// `max` or `absorb`. Default `max`.
    pub combine: Combine,
    /// Darkening per unit of occlusion. Default 1.
    pub strength: f32,
    /// Pyramid level sampled by the base pass (0 = 180p x 16).
    pub level: f32,
    /// `max` only: how much of its coverage a sample loses over the march's whole
    /// length, the talk's "the sampled values are biased by the smear distance, and
    /// then min-blended": a sample `t` out counts `coverage - fade * t / max_length`,
    /// so a shadow lightens with its distance from the occluder. Default 0 (by
    /// measurement against the reference: README, "The smear"); 1 fades a sample at
    /// the march's end to nothing.
    pub fade: f32,
}

impl Default for SmearParams {
    fn default() -> Self {
        SmearParams {
            passes: 5,
            max_length: 0.875,
            bias: 0.875 / 32.0,
            combine: Combine::Max,
            strength: 1.0,
            level: 0.0,
            fade: 0.0,
        }
    }
}

impl Params for SmearParams {
    fn validate(&self) -> Result<(), String> {
        if !(1..=MAX_PASSES).contains(&self.passes) {
            return Err(format!(
                "passes must be in 1..={MAX_PASSES} (2 to {} samples)",
                1u32 << MAX_PASSES
            ));
        }
        if !(self.max_length > 0.0 && self.max_length <= 2.0) {
            return Err("max_length must be in (0, 2]".into());
        }
        if !(self.bias >= 0.0 && self.bias <= 1.0) {
            return Err("bias must be in [0, 1]".into());
        }
        if !(self.strength >= 0.0 && self.strength <= 16.0) {
            return Err("strength must be in [0, 16]".into());
        }
        if !(self.level >= 0.0 && self.level <= (LEVELS - 1) as f32) {
            return Err(format!("level must be in [0, {}]", LEVELS - 1));
        }
        if !(self.fade >= 0.0 && self.fade <= 64.0) {
            return Err("fade must be in [0, 64]".into());
        }
        if self.fade > 0.0 && self.combine == Combine::Absorb {
            return Err("fade applies to combine=max; with absorb it must be 0".into());
        }
        Ok(())
    }
}

impl SmearParams {
    /// The step `s`, in texture space.
    pub fn step(&self) -> f32 {
        self.max_length / (1u32 << self.passes.min(MAX_PASSES)) as f32
    }

    /// Coverage lost per unit of texture-space distance (`fade / max_length`).
    pub fn fade_rate(&self) -> f32 {
        if self.combine == Combine::Max {
            self.fade / self.max_length
        } else {
            0.0
        }
    }

    fn pass_uniform(&self, pass: u32, size: [u32; 3]) -> PassUniform {
        PassUniform {
            step: self.step(),
            offset: pass_offset(pass),
            bias: self.bias,
            level: self.level,
            size,
            absorb: (self.combine == Combine::Absorb) as u32,
            fade: [self.fade_rate(), 0.0, 0.0, 0.0],
        }
    }
}

/// One pass's uniform (WGSL `struct Smear`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct PassUniform {
    /// The step `s` (texture space).
    step: f32,
    /// This pass's offset in steps: 0 (the base pass), then 1, 2, 4, ...
    offset: f32,
    bias: f32,
    level: f32,
    /// The light volume's size.
    size: [u32; 3],
    /// 1 to sum (absorption), 0 for the max.
    absorb: u32,
    /// x: coverage lost per unit of texture-space distance (max only).
    fade: [f32; 4],
}

/// Pass p's offset in steps: 0 for the base pass, then 1, 2, 4, ...
fn pass_offset(p: u32) -> f32 {
    if p == 0 {
        0.0
    } else {
        (1u32 << (p - 1)) as f32
    }
}

/// What [`Smear::prepare`] builds. Two storage buffers of occlusion, one value per light
/// and light-volume voxel, ping-pong between the passes; the bind groups hold them.
struct Passes {
    /// The base pass's pipeline and the doubling passes'.
    base: wgpu::ComputePipeline,
    double: wgpu::ComputePipeline,
    /// `groups[passes % 2][p]` for pass p (0 = the base): in a smear of `passes`
    /// passes, pass p writes buffer `(passes + p) % 2` and reads the other, so the last
    /// pass always writes buffer 0, the one the splat binds, whatever pass count is
    /// set between frames.
    groups: [Vec<wgpu::BindGroup>; 2],
    /// Pass p's uniform, rewritten each frame.
    uniforms: Vec<wgpu::Buffer>,
    dispatch: [u32; 3],
    size: [u32; 3],
}

/// The smear visibility: propagation passes, then a per-voxel lookup in the splat.
#[derive(Default)]
pub struct Smear {
    params: SmearParams,
    passes: Option<Passes>,
}

impl Smear {
    /// A smear with `params`, checked as `--set` checks them.
    pub fn new(params: SmearParams) -> Result<Self, ParamError> {
        // named as the node it goes into and its --set keys: `shadow`
        params::check("shadow", &params)?;
        Ok(Smear {
            params,
            passes: None,
        })
    }

    /// Its parameters (change them with `set_param`, which checks them).
    pub fn params(&self) -> &SmearParams {
        &self.params
    }
}

impl Visibility for Smear {
    fn technique(&self) -> &str {
        "smear propagation"
    }
    fn wgsl(&self) -> String {
        crate::SMEAR_VIS_WGSL.to_string()
    }
    fn uniform(&self) -> [f32; 4] {
        let absorb = (self.params.combine == Combine::Absorb) as u32;
        [self.params.strength, absorb as f32, 0.0, 0.0]
    }
    fn reads(&self) -> Option<TextureSlot> {
        Some(PYRAMID)
    }
    fn needs(&self) -> TextureNeeds {
        TextureNeeds::dimension(wgpu::TextureDimension::D3)
            .with_min_mips(TextureNeeds::mips_for_level(self.params.level))
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, prefix: &str, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, prefix, key, value)
    }
    fn prepare(
        &mut self,
        ctx: &PrepareCtx,
        volume: [u32; 3],
    ) -> Result<Option<(wgpu::BindGroupLayout, wgpu::BindGroup)>, GraphError> {
        let device = ctx.device;
        // one occlusion volume per light the buffer holds (the scene node pads it to at
        // least one); the passes loop over the frame's light count
        let light_size = std::mem::size_of::<LightGpu>() as u64;
        let lights = (ctx.res.buffer(LIGHTS)?.size() / light_size).max(1);
        let voxels: u64 = volume.iter().map(|&v| v as u64).product();
        let bytes = voxels * lights * 4;
        let limit = device.limits().max_storage_buffer_binding_size;
        if bytes > limit {
            return Err(GraphError::Allocation {
                what: "the smear's occlusion volumes".to_string(),
                node: ctx.res.node().to_string(),
                message: format!(
                    "the smear needs {bytes} bytes of occlusion ({lights} lights x {volume:?} \
                     voxels), over the adapter's storage buffer limit of {limit}; lower the \
                     splat node's resolution_scale (`shadow.resolution_scale` in the standard \
                     frame), or use the gather"
                ),
            });
        }
        let make = |label| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        };
        let buffers = [make("smear occlusion"), make("smear scratch")];
        let src = voxlight_voxel::with_common(crate::SMEAR_WGSL);
        let module = create_shader(device, "smear", "smear.wgsl", &src)?;
        use wgpu::{ShaderStages as S, TextureViewDimension as D};
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("smear"),
            entries: &[
                layout::uniform(0, S::COMPUTE),
                layout::uniform(1, S::COMPUTE),
                layout::storage_read(2, S::COMPUTE),
                layout::uniform(3, S::COMPUTE),
                layout::storage_read(4, S::COMPUTE),
                layout::storage_rw(5, S::COMPUTE),
                layout::texture(6, S::COMPUTE, D::D3),
                layout::sampler(7, S::COMPUTE),
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("smear"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let pipeline = |entry| layout::compute_pipeline(device, entry, Some(&pl), &module, entry);
        let (base, double) = (pipeline("base"), pipeline("double"));
        let sampler = layout::trilinear_sampler(device, "smear trilinear");
        let uniforms: Vec<wgpu::Buffer> = (0..=MAX_PASSES)
            .map(|p| {
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("smear pass"),
                    contents: bytemuck::bytes_of(&self.params.pass_uniform(p, volume)),
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                })
            })
            .collect();
        let group = |p: usize, dst: usize| -> Result<wgpu::BindGroup, GraphError> {
            Ok(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("smear pass"),
                layout: &bgl,
                entries: &layout::entries([
                    ctx.res.buffer(PLACEMENT)?.as_entire_binding(),
                    ctx.res.buffer(FRAME)?.as_entire_binding(),
                    ctx.res.buffer(LIGHTS)?.as_entire_binding(),
                    uniforms[p].as_entire_binding(),
                    buffers[1 - dst].as_entire_binding(),
                    buffers[dst].as_entire_binding(),
                    wgpu::BindingResource::TextureView(ctx.res.view(PYRAMID)?),
                    wgpu::BindingResource::Sampler(&sampler),
                ]),
            }))
        };
        let mut groups = [Vec::new(), Vec::new()];
        for (parity, list) in groups.iter_mut().enumerate() {
            for p in 0..=MAX_PASSES as usize {
                list.push(group(p, (parity + p) % 2)?);
            }
        }
        // the splat's group: the last pass's result
        let splat_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("smear visibility"),
            entries: &[layout::storage_read(0, S::COMPUTE)],
        });
        let splat_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("smear visibility"),
            layout: &splat_layout,
            entries: &layout::entries([buffers[0].as_entire_binding()]),
        });
        self.passes = Some(Passes {
            base,
            double,
            groups,
            uniforms,
            dispatch: volume.map(|v| v.div_ceil(4)),
            size: volume,
        });
        Ok(Some((splat_layout, splat_group)))
    }
    fn record(&mut self, queue: &wgpu::Queue, pass: &mut wgpu::ComputePass) {
        let Some(g) = &self.passes else {
            return;
        };
        // `new` and `set_param` keep `passes` in 1..=MAX_PASSES
        let passes = self.params.passes.min(MAX_PASSES);
        let groups = &g.groups[(passes % 2) as usize];
        for p in 0..=passes {
            // parameters may change between frames (sweeps)
            let uniform = self.params.pass_uniform(p, g.size);
            queue.write_buffer(&g.uniforms[p as usize], 0, bytemuck::bytes_of(&uniform));
            pass.set_pipeline(if p == 0 { &g.base } else { &g.double });
            pass.set_bind_group(0, &groups[p as usize], &[]);
            pass.dispatch_workgroups(g.dispatch[0], g.dispatch[1], g.dispatch[2]);
        }
    }
}

/// The `shadow` node with the smear as visibility: a drop-in for [`crate::gather_node`].
/// Fails if `params` are out of range.
pub fn smear_node(params: SmearParams) -> Result<SplatNode, ParamError> {
    Ok(SplatNode::new("shadow", Smear::new(params)?))
}

/// The ray toward `light` from texture-space point `uvw` of a light volume of `size`,
/// as the splat and the smear measure it: the unit texture-space direction, the
/// texture-space distance (huge for a sun), and whether the smear computes the voxel:
/// within a point light's radius plus one voxel diagonal, so that every voxel the
/// splat lights filters only computed ones.
pub fn toward(
    placement: &Placement,
    light: &LightGpu,
    size: [u32; 3],
    uvw: [f32; 3],
) -> ([f32; 3], f32, bool) {
    let p = light.position_radius;
    let sun = light.is_sun();
    let v: [f32; 3] = std::array::from_fn(|a| {
        if sun {
            p[a] / placement.extent[a] * voxlight_voxel::SUN_REACH
        } else {
            (p[a] - placement.origin[a]) / placement.extent[a] - uvw[a]
        }
    });
    let len = |v: [f32; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let d = len(v);
    let diagonal = len(std::array::from_fn(|a| {
        placement.extent[a] / size[a] as f32
    }));
    // the smear does not shadow a glow: its occlusion stays 0 (visibility 1)
    let lit = sun
        || (!light.is_glow()
            && len(std::array::from_fn(|a| v[a] * placement.extent[a])) < p[3] + diagonal);
    (v.map(|c| c / d.max(1e-12)), d, lit)
}

/// The world length of a texture-space step `step` along the unit texture-space
/// direction `dir`, in widths (x) of a light-volume voxel of a volume of `size`: what
/// the absorbing smear weights a sample's coverage by, alike along every axis.
pub fn step_length(placement: &Placement, size: [u32; 3], dir: [f32; 3], step: f32) -> f32 {
    let world = (0..3)
        .map(|a| (dir[a] * step * placement.extent[a]).powi(2))
        .sum::<f32>()
        .sqrt();
    world / (placement.extent[0] / size[0] as f32)
}

/// The smear's passes on the CPU for one light: the occlusion of every voxel of a light
/// volume of `size` (x fastest; 0 beyond a point light's radius plus a voxel diagonal), with `coverage(uvw)`
/// the base pass's (trilinear) pyramid sample. Each doubling pass filters the previous
/// one trilinearly (texel centres, clamped to the edge), in f32, as the shader does.
pub fn smear_cpu(
    params: &SmearParams,
    placement: &Placement,
    light: &LightGpu,
    size: [u32; 3],
    coverage: impl Fn([f32; 3]) -> f32,
) -> Vec<f32> {
    let [w, h, d] = size.map(|v| v as usize);
    let n = w * h * d;
    let centre = |i: usize| -> [f32; 3] {
        let (x, y, z) = (i % w, (i / w) % h, i / (w * h));
        [
            (x as f32 + 0.5) / w as f32,
            (y as f32 + 0.5) / h as f32,
            (z as f32 + 0.5) / d as f32,
        ]
    };
    let inside = |q: [f32; 3]| q.iter().all(|c| (0.0..=1.0).contains(c));
    let step = params.step();
    let absorb = params.combine == Combine::Absorb;
    let fade = params.fade_rate();
    let mut occlusion: Vec<f32> = (0..n)
        .map(|i| {
            let uvw = centre(i);
            let (dir, dist, lit) = toward(placement, light, size, uvw);
            let at = params.bias + step;
            let q: [f32; 3] = std::array::from_fn(|a| uvw[a] + dir[a] * at);
            if !(lit && at < dist && inside(q)) {
                return 0.0;
            }
            let mut occ = coverage(q);
            if absorb {
                occ *= step_length(placement, size, dir, step);
            } else {
                occ = (occ - fade * at).max(0.0);
            }
            occ
        })
        .collect();
    for k in 1..=params.passes {
        let off = pass_offset(k) * step;
        let prev = occlusion.clone();
        for (i, ei) in occlusion.iter_mut().enumerate() {
            let uvw = centre(i);
            let (dir, dist, lit) = toward(placement, light, size, uvw);
            let q: [f32; 3] = std::array::from_fn(|a| uvw[a] + dir[a] * off);
            if lit && off < dist && inside(q) {
                let far = trilinear(&prev, size, q);
                *ei = if absorb {
                    *ei + far
                } else {
                    ei.max(far - fade * off)
                };
            }
        }
    }
    occlusion
}

/// The visibility the splat takes from an occlusion value.
pub fn smear_visibility(params: &SmearParams, occlusion: f32) -> f32 {
    match params.combine {
        Combine::Absorb => (-params.strength * occlusion).exp(),
        Combine::Max => (1.0 - params.strength * occlusion).clamp(0.0, 1.0),
    }
}

/// Trilinear filtering of a scalar volume of `size` (x fastest) at `uvw`, texel centres
/// at `(i + 0.5) / n`, clamped to the edge: the doubling passes' filter, and the
/// sampler's (up to its fixed-point weights).
pub fn trilinear(data: &[f32], size: [u32; 3], uvw: [f32; 3]) -> f32 {
    voxlight_pyramid::trilinear_cpu(data, size, 1, 0, uvw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn point(at: [f32; 3], radius: f32) -> LightGpu {
        LightGpu {
            axes: [[0.0; 4]; 3],
            position_radius: [at[0], at[1], at[2], radius],
            radiance_kind: [1.0, 1.0, 1.0, 0.0],
            falloff: [0; 4],
        }
    }

    /// A smooth coverage field with a dense blob, so every sample matters.
    fn coverage(q: [f32; 3]) -> f32 {
        let d = Vec3::from(q) - Vec3::new(0.6, 0.5, 0.5);
        (1.0 - 6.0 * d.length()).clamp(0.0, 1.0) + 0.1 * q[1]
    }

    /// The march the doubling stands for: samples `bias + 1 ..= bias + 2^passes` steps
    /// out, those before the light and inside the volume.
    fn march(p: &SmearParams, pl: &Placement, l: &LightGpu, size: [u32; 3], i: usize) -> f32 {
        let n = size.map(|v| v as usize);
        let id = [i % n[0], (i / n[0]) % n[1], i / (n[0] * n[1])];
        let uvw: [f32; 3] = std::array::from_fn(|a| (id[a] as f32 + 0.5) / n[a] as f32);
        let (dir, dist, lit) = toward(pl, l, size, uvw);
        if !lit {
            return 0.0;
        }
        let s = p.step();
        let len = step_length(pl, size, dir, s);
        let mut occ = 0.0f32;
        for k in 1..=(1u32 << p.passes) {
            let t = p.bias + k as f32 * s;
            let q: [f32; 3] = std::array::from_fn(|a| uvw[a] + dir[a] * t);
            if t < dist && q.iter().all(|c| (0.0..=1.0).contains(c)) {
                occ = match p.combine {
                    Combine::Max => occ.max(coverage(q) - p.fade_rate() * t),
                    Combine::Absorb => occ + coverage(q) * len,
                };
            }
        }
        occ
    }

    #[test]
    fn doubling_equals_the_march_along_a_voxel_axis() {
        // A light on the x axis of the voxel row it lights and steps of 2 voxels: the
        // doubling's samples fall on voxel centres, where filtering is exact.
        let pl = Placement {
            origin: Vec3::ZERO,
            extent: Vec3::new(64.0, 8.0, 8.0),
        };
        let size = [64, 8, 8];
        let light = point([63.5, 4.5, 4.5], 1000.0);
        for (combine, fade) in [
            (Combine::Max, 0.0),
            (Combine::Max, 0.8),
            (Combine::Absorb, 0.0),
        ] {
            let p = SmearParams {
                passes: 4,
                max_length: 0.5,
                combine,
                fade,
                ..Default::default()
            };
            let e = smear_cpu(&p, &pl, &light, size, coverage);
            // the voxel row through the light: y = z = 4
            for x in 0..64usize {
                let i = x + 64 * (4 + 8 * 4);
                let want = march(&p, &pl, &light, size, i);
                assert!(
                    (e[i] - want).abs() <= 1e-4 * (1.0 + want),
                    "{combine:?} x {x}: {} against {want}",
                    e[i]
                );
            }
        }
    }

    #[test]
    fn absorption_weighs_world_length_alike_along_every_axis() {
        // a cube 64 wide in 64 x 8 x 8 voxels: 1 wide in x, 8 deep in y and z, so a
        // step of one texture-space length spans the same world length along each axis
        let pl = Placement {
            origin: Vec3::ZERO,
            extent: Vec3::splat(64.0),
        };
        let size = [64, 8, 8];
        let sun = |d: [f32; 3]| LightGpu {
            axes: [[0.0; 4]; 3],
            position_radius: [d[0], d[1], d[2], 0.0],
            radiance_kind: [1.0, 1.0, 1.0, 1.0],
            falloff: [0; 4],
        };
        let p = SmearParams {
            combine: Combine::Absorb,
            passes: 2,
            max_length: 0.4,
            ..Default::default()
        };
        // a uniform medium: the voxel in the middle, toward a sun along x, then along z
        let mid = 32 + 64 * (4 + 8 * 3);
        let along_x = smear_cpu(&p, &pl, &sun([1.0, 0.0, 0.0]), size, |_| 1.0)[mid];
        let along_z = smear_cpu(&p, &pl, &sun([0.0, 0.0, 1.0]), size, |_| 1.0)[mid];
        // 4 samples, all inside, of p.step() * 64 world units each, in voxel widths
        // of 1 (counted in voxels along each axis, z gave an eighth of x)
        let want = 4.0 * p.step() * 64.0;
        assert!(
            (along_x - want).abs() < 1e-4 && (along_z - want).abs() < 1e-4,
            "along x {along_x}, along z {along_z}, want {want}"
        );
        assert_eq!(
            step_length(&pl, size, [0.0, 0.0, 1.0], 0.25),
            step_length(&pl, size, [1.0, 0.0, 0.0], 0.25)
        );
    }

    #[test]
    fn point_lights_stop_at_the_light_and_their_radius() {
        let pl = Placement {
            origin: Vec3::ZERO,
            extent: Vec3::new(32.0, 32.0, 32.0),
        };
        let size = [32, 32, 32];
        let light = point([16.0, 16.0, 16.0], 8.0);
        let p = SmearParams::default();
        let e = smear_cpu(&p, &pl, &light, size, |_| 1.0);
        let mut margin = 0;
        for (i, &v) in e.iter().enumerate() {
            let id = [i % 32, (i / 32) % 32, i / 1024];
            let c = Vec3::new(id[0] as f32, id[1] as f32, id[2] as f32) + 0.5;
            let d = (c - Vec3::splat(16.0)).length();
            // computed out to the radius plus a voxel diagonal (sqrt 3 here)
            if d >= 8.0 + 3f32.sqrt() {
                assert_eq!(v, 0.0, "beyond the radius and its margin at {c}");
            } else if d >= 8.0 {
                margin += 1;
                assert!(
                    (v - 1.0).abs() < 1e-5,
                    "in the margin past the radius at {c}: {v}"
                );
            } else if d <= (p.bias + p.step()) * 32.0 {
                // the first sample would lie past the light
                assert_eq!(v, 0.0, "next to the light at {c}");
            }
        }
        assert!(e.contains(&1.0));
        assert!(margin > 100, "{margin} voxels in the margin");
    }

    #[test]
    fn bad_parameters_name_the_key() {
        let mut s = Smear::default();
        for (k, v) in [
            ("passes", "0"),
            ("passes", "11"),
            ("bias", "2"),
            ("max_length", "0"),
            ("strength", "-1"),
            ("combine", "sum"),
            ("level", "9"),
            ("fade", "-1"),
        ] {
            let e = s.set_param("shadow", k, v).unwrap_err().to_string();
            assert!(e.contains(&format!("shadow.{k}")), "{e}");
        }
        assert_eq!(s.params, SmearParams::default());
        s.set_param("shadow", "combine", "absorb").unwrap();
        assert_eq!(s.params.combine, Combine::Absorb);
        let bad = SmearParams {
            passes: 32,
            ..Default::default()
        };
        let e = smear_node(bad).err().expect("rejected").to_string();
        assert!(e.contains("passes must be in 1..=10"), "{e}");
        assert!(e.starts_with("parameter `shadow`"), "{e}");
    }
}
