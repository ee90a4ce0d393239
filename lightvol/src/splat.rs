//! The splat node: all lights into the SH0/SH1 volumes, through a visibility term.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Size, Slot,
    TextureDesc, TextureNeeds, TextureSlot,
};
use voxlight_voxel::gpu::LightGpu;
use voxlight_voxel::slots::{COVERAGE_MRT, FALLOFF, FRAME, LIGHTS, PLACEMENT};
use voxlight_voxel::Placement;

/// RGB light intensity with falloff and visibility, fp16 3D (talk: "'SH0' colour intensity").
pub const SH0: TextureSlot = Slot::new("sh0");
/// The lights' luminance-weighted mean of `falloff x direction` (xyz: for one light
/// exactly `falloff * L`, so its length is the falloff) and their mean falloff (w),
/// fp16 3D (talk: "'SH1' light direction").
pub const SH1: TextureSlot = Slot::new("sh1");

/// The splat shader as the node compiles it: the shared voxel helpers, the splat body,
/// `visibility`'s `fn visibility`, and the particle shadows' march (or, without them, a
/// transmittance of 1).
pub fn splat_source(visibility: &dyn Visibility, particle_shadows: bool) -> String {
    let particles = if particle_shadows {
        PARTICLE_MARCH_WGSL
    } else {
        "fn particle_transmittance(pos: vec3<f32>, to_light: vec3<f32>) -> f32 {\n    return 1.0;\n}\n"
    };
    voxlight_voxel::with_common(&format!(
        "{}\n{}\n{particles}",
        crate::SPLAT_WGSL,
        visibility.wgsl()
    ))
}

/// The particle shadows' march ([`SplatNode::with_particle_shadows`]); the CPU form is
/// [`crate::particle_transmittance_cpu`].
const PARTICLE_MARCH_WGSL: &str = "
@group(0) @binding(7) var particle_tex: texture_3d<f32>;
@group(0) @binding(8) var particle_sampler: sampler;
// [0].xyz, [1].xyz: the particles' world box; [0].w: steps (0: no particles)
@group(0) @binding(9) var<uniform> particle_bounds: array<vec4<f32>, 2>;

// exp(-tau) along pos -> pos + to_light (texture space), through the particles' box
// (padded by 2.5 voxel sides of the particle volume) in equal steps (`steps`, or the
// voxels crossed if fewer), each sampled at its middle
fn particle_transmittance(pos: vec3<f32>, to_light: vec3<f32>) -> f32 {
    let steps = u32(particle_bounds[0].w);
    if (steps == 0u) {
        return 1.0;
    }
    let pad = 2.5 * volume.extent.xyz / vec3<f32>(textureDimensions(particle_tex));
    let lo = (particle_bounds[0].xyz - pad - volume.origin.xyz) / volume.extent.xyz;
    let hi = (particle_bounds[1].xyz + pad - volume.origin.xyz) / volume.extent.xyz;
    var t0 = 0.0;
    var t1 = 1.0;
    for (var a = 0; a < 3; a++) {
        if (abs(to_light[a]) < 1e-12) {
            if (pos[a] < lo[a] || pos[a] > hi[a]) {
                return 1.0;
            }
        } else {
            let ta = (lo[a] - pos[a]) / to_light[a];
            let tb = (hi[a] - pos[a]) / to_light[a];
            t0 = max(t0, min(ta, tb));
            t1 = min(t1, max(ta, tb));
        }
    }
    if (t1 <= t0) {
        return 1.0;
    }
    let len = length(to_light * (t1 - t0) * volume.extent.xyz);
    // no more steps than voxels crossed
    let crossed = length(to_light * (t1 - t0) * vec3<f32>(textureDimensions(particle_tex)));
    let n = clamp(u32(ceil(crossed)), 1u, steps);
    var tau = 0.0;
    for (var k = 0u; k < n; k++) {
        let t = t0 + (t1 - t0) * (f32(k) + 0.5) / f32(n);
        let p = pos + to_light * t;
        if (in_volume(p)) {
            tau += textureSampleLevel(particle_tex, particle_sampler, p, 0.0).r;
        }
    }
    return exp(-tau * len / f32(n));
}
";

/// How much of a light reaches a voxel: the pluggable part of the splat.
///
/// `wgsl()` must define
/// `fn visibility(pos: vec3<f32>, to_light: vec3<f32>, light: u32) -> f32`: `pos` is
/// the voxel centre in the volume's [0, 1] texture space (`(p - origin) / extent`),
/// `to_light` the unnormalised texture-space offset to the light (it reaches the
/// light exactly; for a sun it is the direction over the extent times
/// `voxlight_voxel::SUN_REACH`, 1000, far past the volume; for a glow, kind 2, whose
/// `position_radius` holds its shape's centre, it stops [`GLOW_GAP`] light-volume
/// voxels short of the shape's nearest point), `light` the index into the light buffer. It may read the
/// `vis_params` uniform ([`Visibility::uniform`]) and the splat's group-0 bindings
/// (`volume`, `frame`, `lights`; the smear also reads `sh0_out`'s size), and must
/// not reuse the splat's names (`main`, `LUMA`, `UNSHADOWED`, `sh0_out`, `sh1_out`,
/// `falloff_knots`, `light_falloff`). What it
/// binds at `@group(1)` comes from [`Visibility::prepare`]: by default the texture of
/// the slot [`Visibility::reads`] names, as
/// `@group(1) @binding(0) var coverage_tex: texture_3d<f32>` with
/// `@group(1) @binding(1) var coverage_sampler: sampler` (trilinear, clamped).
///
/// A term that needs passes of its own before the splat (a propagation) builds them,
/// and its own group, in [`Visibility::prepare`] and records them in
/// [`Visibility::record`]; the splat node runs those dispatches in its compute pass,
/// before its own.
pub trait Visibility: Send {
    /// Name shown in reports, e.g. "raymarched gather".
    fn technique(&self) -> &str;
    /// The WGSL of `fn visibility`.
    fn wgsl(&self) -> String;
    /// Values of `vis_params`.
    fn uniform(&self) -> [f32; 4];
    /// The 3D texture the term samples, if any.
    fn reads(&self) -> Option<TextureSlot>;
    /// What the term requires of the texture it [`Visibility::reads`]: by default
    /// any 3D texture. A term that samples a pyramid level above 0 states the
    /// mips it needs ([`TextureNeeds::with_min_mips`]), so a pyramid with fewer
    /// is a typed error and one that leaves its count to its readers builds them.
    fn needs(&self) -> TextureNeeds {
        TextureNeeds::dimension(wgpu::TextureDimension::D3)
    }
    /// Parameters as a JSON object.
    fn params(&self) -> serde_json::Value;
    /// Sets one parameter; `prefix` is the node label, for messages.
    fn set_param(&mut self, prefix: &str, key: &str, value: &str) -> Result<(), ParamError>;
    /// Builds the term's `@group(1)` (layout and bind group; `None` for no group)
    /// and any passes of its own. `ctx` holds the splat node's resources (those it
    /// declares, including [`Visibility::reads`]); `volume` is the light volume's size.
    /// By default [`slot_group`] of [`Visibility::reads`].
    fn prepare(
        &mut self,
        ctx: &PrepareCtx,
        volume: [u32; 3],
    ) -> Result<Option<(wgpu::BindGroupLayout, wgpu::BindGroup)>, GraphError> {
        let _ = volume;
        self.reads().map(|slot| slot_group(ctx, slot)).transpose()
    }
    /// Records the term's own dispatches into the splat's compute pass, before the
    /// splat's. By default nothing.
    fn record(&mut self, queue: &wgpu::Queue, pass: &mut wgpu::ComputePass) {
        let _ = (queue, pass);
    }
}

/// The default `@group(1)` of a [`Visibility`]: the texture of `slot` at binding 0
/// and a trilinear, clamped sampler at binding 1.
pub fn slot_group(
    ctx: &PrepareCtx,
    slot: TextureSlot,
) -> Result<(wgpu::BindGroupLayout, wgpu::BindGroup), GraphError> {
    use voxlight_graph::layout;
    use wgpu::{ShaderStages as S, TextureViewDimension as D};
    let device = ctx.device;
    let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("visibility"),
        entries: &[
            layout::texture(0, S::COMPUTE, D::D3),
            layout::sampler(1, S::COMPUTE),
        ],
    });
    let sampler = layout::trilinear_sampler(device, "coverage trilinear");
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("visibility"),
        layout: &bgl,
        entries: &layout::entries([
            wgpu::BindingResource::TextureView(ctx.res.view(slot)?),
            wgpu::BindingResource::Sampler(&sampler),
        ]),
    });
    Ok((bgl, group))
}

/// No occlusion at all: every light reaches every voxel in its radius (LBP0's leak).
#[derive(Clone, Debug, Default)]
pub struct Unshadowed;

impl Visibility for Unshadowed {
    fn technique(&self) -> &str {
        "unshadowed splat"
    }
    fn wgsl(&self) -> String {
        "fn visibility(pos: vec3<f32>, to_light: vec3<f32>, light: u32) -> f32 {\n    return 1.0;\n}\n".into()
    }
    fn uniform(&self) -> [f32; 4] {
        [0.0; 4]
    }
    fn reads(&self) -> Option<TextureSlot> {
        None
    }
    fn params(&self) -> serde_json::Value {
        serde_json::json!({})
    }
    fn set_param(&mut self, prefix: &str, key: &str, _: &str) -> Result<(), ParamError> {
        Err(ParamError::UnknownKey {
            key: format!("{prefix}.{key}"),
            valid: vec![],
        })
    }
}

/// Parameters of the splat itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplatParams {
    /// Light-volume resolution relative to the coverage (talk: 360p x 16 -> 180p x 8).
    pub resolution_scale: f32,
    /// Whether the glows of emissive objects are shadowed: their visibility from each
    /// voxel toward the nearest point of the glowing shape, the march stopped
    /// [`GLOW_GAP`] light-volume voxels short of it and the shadow faded in over as
    /// far again (so the shape's own blurred
    /// coverage does not shadow it). The talk splats its glows unshadowed (false).
    /// Read when the node is prepared. Default true.
    pub glow_shadows: bool,
}

impl Default for SplatParams {
    fn default() -> Self {
        SplatParams {
            resolution_scale: 0.5,
            glow_shadows: true,
        }
    }
}

/// How far short of a glowing shape, in light-volume voxels counted along the march
/// (the march's texture-space offset times the volume's size), a glow's visibility
/// march stops (the shader's `GLOW_GAP`): the pyramid's blur and the trilinear taps
/// spread the shape's own coverage about that far out.
pub const GLOW_GAP: f32 = 1.5;

impl Params for SplatParams {
    fn validate(&self) -> Result<(), String> {
        if !(self.resolution_scale > 0.0 && self.resolution_scale <= 1.0) {
            return Err("resolution_scale must be in (0, 1]".into());
        }
        Ok(())
    }
}

struct Prepared {
    pipeline: wgpu::ComputePipeline,
    groups: Vec<wgpu::BindGroup>,
    dispatch: [u32; 3],
    vis_uniform: wgpu::Buffer,
}

/// Writes [`SH0`] and [`SH1`] from every light, each attenuated by its [`Visibility`]
/// (and, [`SplatNode::with_particle_shadows`], by the particles between).
pub struct SplatNode {
    label: String,
    technique: String,
    params: SplatParams,
    visibility: Box<dyn Visibility>,
    particle_shadows: bool,
    prepared: Option<Prepared>,
}

impl SplatNode {
    /// A splat labelled `label` using `visibility`.
    pub fn new(label: impl Into<String>, visibility: impl Visibility + 'static) -> Self {
        let technique = format!("splat + {}", visibility.technique());
        SplatNode {
            label: label.into(),
            technique,
            params: SplatParams::default(),
            visibility: Box::new(visibility),
            particle_shadows: false,
            prepared: None,
        }
    }

    /// Also shadows the lights by the particles: each light's visibility (a glow's
    /// too, with [`SplatParams::glow_shadows`]) times the transmittance of a march toward it through
    /// [`crate::PARTICLE_DENSITY`], across the particles' box
    /// ([`crate::PARTICLE_BOUNDS`]); both written by [`crate::ParticleVolumeNode`],
    /// which the graph must then hold.
    pub fn with_particle_shadows(mut self) -> Self {
        self.particle_shadows = true;
        self
    }

    /// The unshadowed splat, labelled `shadow` so it can stand in for the gather.
    pub fn unshadowed() -> Self {
        Self::new("shadow", Unshadowed)
    }
}

impl Node for SplatNode {
    fn label(&self) -> &str {
        &self.label
    }
    fn technique(&self) -> &str {
        &self.technique
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::{BufferUsages as B, TextureUsages as T};
        d.read(PLACEMENT, B::UNIFORM)
            .read(FRAME, B::UNIFORM)
            .read(LIGHTS, B::STORAGE)
            .read(FALLOFF, B::STORAGE);
        if let Some(slot) = self.visibility.reads() {
            // the coverage pyramid: R32F, or RGBA16F where R32F cannot be filtered
            d.read_texture(slot, T::TEXTURE_BINDING, self.visibility.needs());
        }
        if self.particle_shadows {
            d.read_texture(
                crate::PARTICLE_DENSITY,
                T::TEXTURE_BINDING,
                TextureNeeds::dimension(wgpu::TextureDimension::D3),
            )
            .read(crate::PARTICLE_BOUNDS, B::UNIFORM);
        }
        let desc = volume_desc(self.params.resolution_scale);
        d.write(SH0, desc.clone()).write(SH1, desc);
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let device = ctx.device;
        let src = splat_source(self.visibility.as_ref(), self.particle_shadows);
        let module = create_shader(device, &self.label, "splat.wgsl", &src)?;
        use voxlight_graph::layout;
        use wgpu::{ShaderStages as S, TextureViewDimension as D};
        let f16 = wgpu::TextureFormat::Rgba16Float;
        // explicit layouts: a visibility term may leave `vis_params` unused
        let mut entries = vec![
            layout::uniform(0, S::COMPUTE),
            layout::uniform(1, S::COMPUTE),
            layout::storage_read(2, S::COMPUTE),
            layout::storage_texture(3, S::COMPUTE, f16, D::D3),
            layout::storage_texture(4, S::COMPUTE, f16, D::D3),
            layout::uniform(5, S::COMPUTE),
            layout::storage_read(6, S::COMPUTE),
        ];
        if self.particle_shadows {
            entries.extend([
                layout::texture(7, S::COMPUTE, D::D3),
                layout::sampler(8, S::COMPUTE),
                layout::uniform(9, S::COMPUTE),
            ]);
        }
        let l0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("splat"),
            entries: &entries,
        });
        let s = ctx.res.texture(SH0)?.size();
        let vis_group = self
            .visibility
            .prepare(ctx, [s.width, s.height, s.depth_or_array_layers])?;
        let mut layouts = vec![Some(&l0)];
        if let Some((l1, _)) = &vis_group {
            layouts.push(Some(l1));
        }
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("splat"),
            bind_group_layouts: &layouts,
            immediate_size: 0,
        });
        let constants = [
            (
                "GLOW_SHADOWS",
                if self.params.glow_shadows { 1.0 } else { 0.0 },
            ),
            ("GLOW_GAP", GLOW_GAP as f64),
        ];
        let pipeline =
            layout::compute_pipeline_with(device, "splat", Some(&pl), &module, "main", &constants);
        let vis_uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vis_params"),
            contents: bytemuck::cast_slice(&self.visibility.uniform()),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let sh0_view = ctx.res.view(SH0)?;
        let sh1_view = ctx.res.view(SH1)?;
        let sampler = layout::trilinear_sampler(device, "particle density trilinear");
        let mut resources = vec![
            ctx.res.buffer(PLACEMENT)?.as_entire_binding(),
            ctx.res.buffer(FRAME)?.as_entire_binding(),
            ctx.res.buffer(LIGHTS)?.as_entire_binding(),
            wgpu::BindingResource::TextureView(sh0_view),
            wgpu::BindingResource::TextureView(sh1_view),
            vis_uniform.as_entire_binding(),
            ctx.res.buffer(FALLOFF)?.as_entire_binding(),
        ];
        if self.particle_shadows {
            resources.extend([
                wgpu::BindingResource::TextureView(ctx.res.view(crate::PARTICLE_DENSITY)?),
                wgpu::BindingResource::Sampler(&sampler),
                ctx.res.buffer(crate::PARTICLE_BOUNDS)?.as_entire_binding(),
            ]);
        }
        let g0 = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("splat"),
            layout: &l0,
            entries: &voxlight_graph::layout::entries(resources),
        });
        let mut groups = vec![g0];
        groups.extend(vis_group.map(|(_, g)| g));
        self.prepared = Some(Prepared {
            pipeline,
            groups,
            dispatch: [
                s.width.div_ceil(4),
                s.height.div_ceil(4),
                s.depth_or_array_layers.div_ceil(4),
            ],
            vis_uniform,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared {
                node: self.label.clone(),
            });
        };
        // parameters may change between frames (sample count sweeps)
        ctx.queue.write_buffer(
            &p.vis_uniform,
            0,
            bytemuck::cast_slice(&self.visibility.uniform()),
        );
        let ts = ctx.compute_timestamps();
        let mut pass = ctx
            .encoder
            .begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("splat"),
                timestamp_writes: ts,
            });
        self.visibility.record(ctx.queue, &mut pass);
        pass.set_pipeline(&p.pipeline);
        for (i, g) in p.groups.iter().enumerate() {
            pass.set_bind_group(i as u32, g, &[]);
        }
        pass.dispatch_workgroups(p.dispatch[0], p.dispatch[1], p.dispatch[2]);
        Ok(())
    }
    fn params(&self) -> serde_json::Value {
        let mut v = params::to_value(&self.params);
        if let (serde_json::Value::Object(m), serde_json::Value::Object(vis)) =
            (&mut v, self.visibility.params())
        {
            m.extend(vis);
        }
        v
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        if params::keys(&self.params).iter().any(|k| k == key) {
            params::set(&mut self.params, &self.label, key, value)
        } else {
            self.visibility.set_param(&self.label, key, value)
        }
    }
}

/// An RGBA16F 3D volume over the placement's box at `scale` of the coverage in x and y
/// and of its 16 slices in z (the light volume at 0.5: talk's 180p x 8), written as
/// storage and sampled: the light volume's and the skylight volume's descriptor.
pub fn volume_desc(scale: f32) -> TextureDesc {
    TextureDesc {
        // coverage_mrt holds 4 array layers of 4 z slices: z = 16 * scale
        size: Size::Relative {
            of: COVERAGE_MRT.name(),
            scale: [scale, scale, 4.0 * scale],
        },
        format: wgpu::TextureFormat::Rgba16Float,
        dimension: wgpu::TextureDimension::D3,
        mip_level_count: 1,
        usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
        mips_as_read: false,
    }
}

/// CPU version of the splat at world point `p`: returns (SH0 rgb, SH1 xyzw) given
/// the falloff buffer's `knots` (`voxlight_voxel::gpu::falloff_knots`) and a
/// visibility function `vis(light_index) -> [0, 1]` (for a glow, its visibility
/// toward the shape's nearest point; a point inside the shape is not shadowed). SH1
/// blends in the same mean taken
/// without visibility at 1e-4 of its weight, so that where every light's visibility is
/// 0 it still points at the lights; SH0 saturates at 65504, the largest RGBA16F value.
pub fn splat_cpu(
    lights: &[LightGpu],
    knots: &[f32],
    p: Vec3,
    vis: impl Fn(usize) -> f32,
) -> ([f32; 3], [f32; 4]) {
    let luma = Vec3::new(0.2126, 0.7152, 0.0722);
    let (mut sh0, mut dir, mut wsum, mut fsum) = (Vec3::ZERO, Vec3::ZERO, 0.0f32, 0.0f32);
    let (mut dir_u, mut wsum_u, mut fsum_u) = (Vec3::ZERO, 0.0f32, 0.0f32);
    for (i, l) in lights.iter().enumerate() {
        let glow = l.glow();
        let inside = glow.as_ref().is_some_and(|g| g.contains(p.to_array()));
        let lp = match &glow {
            Some(_) if inside => p,
            Some(g) => Vec3::from(g.closest_point(p.to_array())),
            None => Vec3::from_slice(&l.position_radius[..3]),
        };
        let (falloff, to_light) = if l.is_sun() {
            (1.0, lp.normalize())
        } else {
            let d = lp - p;
            let dir = match &glow {
                // inside the glowing shape: toward its centre
                Some(g) if inside => (Vec3::from(g.centre) - p).normalize_or_zero(),
                _ => d.normalize_or_zero(),
            };
            (l.falloff_at(knots, d.length()), dir)
        };
        if falloff <= 0.0 {
            continue;
        }
        // inside a glowing shape nothing shadows its glow
        let a = falloff * if inside { 1.0 } else { vis(i) };
        let rad = Vec3::from_slice(&l.radiance_kind[..3]);
        sh0 += rad * a;
        let w = rad.dot(luma) * a;
        dir += w * falloff * to_light;
        wsum += w;
        fsum += w * falloff;
        let wu = rad.dot(luma) * falloff;
        dir_u += wu * falloff * to_light;
        wsum_u += wu;
        fsum_u += wu * falloff;
    }
    // the unshadowed means at 1e-4 of their weight, as the shader blends them
    let u = 1e-4f32;
    let wt = wsum + u * wsum_u;
    let sh1 = if wt > 1e-12 {
        ((dir + u * dir_u) / wt)
            .extend((fsum + u * fsum_u) / wt)
            .to_array()
    } else {
        [0.0; 4]
    };
    (sh0.min(Vec3::splat(65504.0)).to_array(), sh1)
}

/// World position of the centre of light-volume voxel `id` in a volume of `size`.
pub fn voxel_centre(placement: &Placement, size: [u32; 3], id: [u32; 3]) -> Vec3 {
    let uvw = Vec3::new(
        (id[0] as f32 + 0.5) / size[0] as f32,
        (id[1] as f32 + 0.5) / size[1] as f32,
        (id[2] as f32 + 0.5) / size[2] as f32,
    );
    placement.origin + uvw * placement.extent
}
