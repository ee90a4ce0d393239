//! The `particle_volume` node: particle shadows through the light volume.
//!
//! The talk renders its gas into variance shadow maps "so as to not look 'pasted
//! on'", with "50% stipple so particle shadows aren't as strong as mesh shadows" and
//! "shrink particles as they fade". voxlight has no shadow maps: its shadows are
//! marched through volumes. So the particles' extinction goes into a volume of its own
//! over the light volume's box ([`PARTICLE_DENSITY`]), and a splat built
//! [`SplatNode::with_particle_shadows`](crate::SplatNode::with_particle_shadows)
//! multiplies each light's visibility by the transmittance `exp(-tau)` of a march from
//! the voxel toward the light through it. The particles then shadow the scene, and each
//! other, and themselves, since the particles node lights them from the same volume.
//!
//! Each sprite is a ball of extinction of its radius, falling off as `1 - d^2/r^2`,
//! whose optical depth through the centre is `-ln(1 - opacity * alpha)`: the talk's
//! stipple is `opacity` (0.5 by default), and its shrinking is the alpha in it (a
//! fading sprite's shadow fades with it). Along an axis where a sprite is smaller than
//! 1.5 voxel sides it is spread over 1.5 of them, keeping its mass (the density
//! integrated over the ball), so small particles are not lost between voxel centres. [`particle_density_cpu`] is the same
//! on the CPU, and [`particle_transmittance_cpu`] the march.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, BufferDesc, BufferSlot, Declare, GraphError, Node, ParamError, PrepareCtx,
    RecordCtx, Size, Slot, TextureDesc, TextureSlot,
};
use voxlight_voxel::slots::PLACEMENT;

use crate::particles::{validate_sprites, Sprite, SpriteError, SpriteGpu};

/// The particles' extinction per world unit (3D RGBA16F, red; over the light volume's
/// box at `particle_volume.resolution_scale` of the coverage; 1 x 1 x 1 and 0 with no
/// particles).
pub const PARTICLE_DENSITY: TextureSlot = Slot::new("particle_density");
/// The march's bounds (uniform, two `vec4<f32>`): the particles' world box, its low
/// corner in `[0].xyz` and high in `[1].xyz` (centres padded by their radii), and the
/// march's step count in `[0].w` (0 with no particles: no march).
pub const PARTICLE_BOUNDS: BufferSlot = Slot::new("particle_bounds");

/// The shader: splat and resolve (needs the common WGSL before it).
pub const PARTICLE_VOLUME_WGSL: &str = include_str!("shaders/particle_volume.wgsl");

/// The largest optical depth through a sprite's centre (the shader's `MAX_TAU`).
pub const MAX_TAU: f32 = 10.0;
/// The widest kernel, in voxels from its centre (the shader's `MAX_EXTENT`).
const MAX_EXTENT: f32 = 32.0;

/// Parameters of the particle volume (`--set particle_volume.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleVolumeParams {
    /// A sprite's shadow opacity per unit of its alpha: the optical depth through its
    /// centre is `-ln(1 - opacity * alpha)` (talk: "50% stipple so particle shadows
    /// aren't as strong as mesh shadows"). Default 0.5; 0 casts none; [0, 1].
    pub opacity: f32,
    /// The volume's resolution relative to the coverage, as `shadow.resolution_scale`.
    /// Default 0.5 (the light volume's); (0, 1].
    pub resolution_scale: f32,
    /// Samples of the march from a voxel toward a light across the particles' box
    /// (fewer where the path crosses fewer voxels of the particle volume: no more
    /// than one a voxel). Default 16 (on the poured water, 4 to 32 steps follow the
    /// reference alike); 1..=256. A box much wider than `steps` voxels
    /// is sampled more sparsely than its particles are spread (1.5 voxels at least),
    /// and its shadows band.
    pub steps: u32,
}

impl Default for ParticleVolumeParams {
    fn default() -> Self {
        ParticleVolumeParams {
            opacity: 0.5,
            resolution_scale: 0.5,
            steps: 16,
        }
    }
}

impl Params for ParticleVolumeParams {
    fn validate(&self) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.opacity) {
            return Err("opacity must be in [0, 1]".into());
        }
        if !(self.resolution_scale > 0.0 && self.resolution_scale <= 1.0) {
            return Err("resolution_scale must be in (0, 1]".into());
        }
        if !(1..=256).contains(&self.steps) {
            return Err("steps must be in 1..=256".into());
        }
        Ok(())
    }
}

/// The extinction of `sprites` on the CPU, as the node splats it: per voxel of a
/// volume of `size` voxels over the box at `origin` of `extent` (x fastest), in
/// extinction per world unit (see the module docs; the GPU rounds each sprite's
/// addition to a voxel's optical depth across its mean width to 1/65536, dropping
/// additions under half of that).
pub fn particle_density_cpu(
    sprites: &[Sprite],
    opacity: f32,
    origin: [f32; 3],
    extent: [f32; 3],
    size: [u32; 3],
) -> Vec<f32> {
    let n = (size[0] * size[1] * size[2]) as usize;
    let mut acc = vec![0.0f64; n];
    let vox: [f64; 3] = std::array::from_fn(|a| extent[a] as f64 / size[a] as f64);
    let vv = vox[0] * vox[1] * vox[2];
    for s in sprites {
        let r = s.radius as f64;
        // the kernel's radii, in voxels
        let ext: [f64; 3] =
            std::array::from_fn(|a| r.max(1.5 * vox[a]).min(MAX_EXTENT as f64 * vox[a]) / vox[a]);
        let a = (opacity * s.alpha).clamp(0.0, 1.0) as f64;
        let tau0 = (-(1.0 - a).max((-MAX_TAU as f64).exp()).ln()).min(MAX_TAU as f64);
        if tau0 <= 0.0 {
            continue;
        }
        // 3 tau0 / (4 r) * 8 pi r^3 / 15, without the r^3 that overflows for tiny radii
        let mass = tau0 * 0.4 * std::f64::consts::PI * r * r;
        let c: [f64; 3] =
            std::array::from_fn(|k| (s.position[k] - origin[k]) as f64 / vox[k] - 0.5);
        let lo: [i64; 3] = std::array::from_fn(|k| (c[k] - ext[k]).ceil() as i64);
        let hi: [i64; 3] = std::array::from_fn(|k| (c[k] + ext[k]).floor() as i64);
        let w = |x: i64, y: i64, z: i64| {
            let d = [
                (x as f64 - c[0]) / ext[0],
                (y as f64 - c[1]) / ext[1],
                (z as f64 - c[2]) / ext[2],
            ];
            (1.0 - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2])).max(0.0)
        };
        let mut sum = 0.0;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    sum += w(x, y, z);
                }
            }
        }
        if sum <= 0.0 {
            continue;
        }
        for z in lo[2].max(0)..=hi[2].min(size[2] as i64 - 1) {
            for y in lo[1].max(0)..=hi[1].min(size[1] as i64 - 1) {
                for x in lo[0].max(0)..=hi[0].min(size[0] as i64 - 1) {
                    let k = x as usize
                        + size[0] as usize * (y as usize + size[1] as usize * z as usize);
                    acc[k] += mass * w(x, y, z) / sum / vv;
                }
            }
        }
    }
    acc.into_iter().map(|v| v as f32).collect()
}

/// The march the splat takes toward a light on the CPU: from `pos` along `to_light`
/// (texture space of the box at `origin` of `extent`, as the splat's `visibility`
/// gets them), the part inside `bounds` (the world box of [`PARTICLE_BOUNDS`], padded
/// by 2.5 voxel sides of a volume of `size`) in equal pieces, `steps` of them or as
/// many as the voxels the part crosses if fewer,
/// each sampling `density(uvw)` (extinction per world unit, trilinear as the GPU's
/// sampler, 0 outside the volume) at its middle: `exp(-tau)`.
#[allow(clippy::too_many_arguments)]
pub fn particle_transmittance_cpu(
    pos: [f32; 3],
    to_light: [f32; 3],
    origin: [f32; 3],
    extent: [f32; 3],
    size: [u32; 3],
    bounds: [[f32; 3]; 2],
    steps: u32,
    density: impl Fn([f32; 3]) -> f32,
) -> f32 {
    if steps == 0 {
        return 1.0;
    }
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for a in 0..3 {
        let pad = 2.5 * extent[a] / size[a] as f32;
        let lo = (bounds[0][a] - pad - origin[a]) / extent[a];
        let hi = (bounds[1][a] + pad - origin[a]) / extent[a];
        if to_light[a].abs() < 1e-12 {
            if pos[a] < lo || pos[a] > hi {
                return 1.0;
            }
        } else {
            let ta = (lo - pos[a]) / to_light[a];
            let tb = (hi - pos[a]) / to_light[a];
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    if t1 <= t0 {
        return 1.0;
    }
    let seg: [f32; 3] = std::array::from_fn(|a| to_light[a] * (t1 - t0) * extent[a]);
    let len = (seg[0] * seg[0] + seg[1] * seg[1] + seg[2] * seg[2]).sqrt();
    // no more steps than voxels crossed
    let vox: [f32; 3] = std::array::from_fn(|a| to_light[a] * (t1 - t0) * size[a] as f32);
    let crossed = (vox[0] * vox[0] + vox[1] * vox[1] + vox[2] * vox[2]).sqrt();
    let n = (crossed.ceil() as u32).clamp(1, steps);
    let mut tau = 0.0f32;
    for k in 0..n {
        let t = t0 + (t1 - t0) * (k as f32 + 0.5) / n as f32;
        let p: [f32; 3] = std::array::from_fn(|a| pos[a] + to_light[a] * t);
        if p.iter().all(|v| (0.0..=1.0).contains(v)) {
            tau += density(p);
        }
    }
    (-tau * len / n as f32).exp()
}

/// The world box of `sprites` (centres padded by their radii), as [`PARTICLE_BOUNDS`]
/// holds it; `None` for no sprites.
pub fn particle_bounds(sprites: &[Sprite]) -> Option<[[f32; 3]; 2]> {
    sprites.iter().fold(None, |b, s| {
        let lo = s.position.map(|v| v - s.radius);
        let hi = s.position.map(|v| v + s.radius);
        Some(match b {
            None => [lo, hi],
            Some([l, h]) => [
                std::array::from_fn(|a| l[a].min(lo[a])),
                std::array::from_fn(|a| h[a].max(hi[a])),
            ],
        })
    })
}

struct Prepared {
    splat: Option<(wgpu::ComputePipeline, wgpu::BindGroup)>,
    resolve: (wgpu::ComputePipeline, wgpu::BindGroup),
    acc: wgpu::Buffer,
    size: [u32; 3],
    count: u32,
}

/// Splats sprites' extinction into [`PARTICLE_DENSITY`] and their box into
/// [`PARTICLE_BOUNDS`]. Labelled `particle_volume`.
#[derive(Default)]
pub struct ParticleVolumeNode {
    sprites: Vec<Sprite>,
    /// The sprites' box ([`particle_bounds`]), taken when they are given.
    bounds: Option<[[f32; 3]; 2]>,
    params: ParticleVolumeParams,
    prepared: Option<Prepared>,
}

impl ParticleVolumeNode {
    /// No particles: an empty 1 x 1 x 1 volume and no march.
    pub fn new() -> Self {
        Self::default()
    }

    /// Casts the shadows of `sprites`. Errors name the first sprite out of range, or
    /// the count past [`crate::MAX_SPRITES`].
    pub fn with_sprites(mut self, sprites: Vec<Sprite>) -> Result<Self, SpriteError> {
        validate_sprites(&sprites)?;
        self.bounds = particle_bounds(&sprites);
        self.sprites = sprites;
        Ok(self)
    }

    /// The sprites whose shadows it casts.
    pub fn sprites(&self) -> &[Sprite] {
        &self.sprites
    }

    fn bounds(&self) -> [f32; 8] {
        match self.bounds {
            Some([lo, hi]) if self.params.opacity > 0.0 => [
                lo[0],
                lo[1],
                lo[2],
                self.params.steps as f32,
                hi[0],
                hi[1],
                hi[2],
                0.0,
            ],
            _ => [0.0; 8],
        }
    }
}

impl Node for ParticleVolumeNode {
    fn label(&self) -> &str {
        "particle_volume"
    }
    fn technique(&self) -> &str {
        if self.sprites.is_empty() {
            "no particles, no shadows"
        } else {
            "particle extinction volume"
        }
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::{BufferUsages as B, TextureUsages as T};
        d.read(PLACEMENT, B::UNIFORM);
        let size = if self.sprites.is_empty() {
            Size::Absolute([1, 1, 1])
        } else {
            crate::splat::volume_desc(self.params.resolution_scale).size
        };
        d.write(
            PARTICLE_DENSITY,
            TextureDesc {
                size,
                format: wgpu::TextureFormat::Rgba16Float,
                dimension: wgpu::TextureDimension::D3,
                mip_level_count: 1,
                usage: T::STORAGE_BINDING | T::TEXTURE_BINDING,
                mips_as_read: false,
            },
        )
        .write(
            PARTICLE_BOUNDS,
            BufferDesc {
                size: 32,
                usage: B::UNIFORM | B::COPY_DST,
            },
        );
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        use wgpu::BindingResource as R;
        let device = ctx.device;
        let module = create_shader(
            device,
            "particle_volume",
            "particle_volume.wgsl",
            &voxlight_voxel::with_common(PARTICLE_VOLUME_WGSL),
        )?;
        let t = ctx.res.texture(PARTICLE_DENSITY)?.size();
        let size = [t.width, t.height, t.depth_or_array_layers];
        let pv = [
            self.params.opacity,
            size[0] as f32,
            size[1] as f32,
            size[2] as f32,
        ];
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("particle_volume params"),
            contents: bytemuck::cast_slice(&pv),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let acc = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("particle_volume acc"),
            size: (size[0] * size[1] * size[2]) as u64 * 4,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let pipeline = |entry: &str| {
            voxlight_graph::layout::compute_pipeline(device, entry, None, &module, entry)
        };
        let splat = if self.sprites.is_empty() {
            None
        } else {
            let gpu: Vec<SpriteGpu> = self.sprites.iter().map(SpriteGpu::from).collect();
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("particle_volume sprites"),
                contents: bytemuck::cast_slice(&gpu),
                usage: wgpu::BufferUsages::STORAGE,
            });
            let p = pipeline("cs_splat");
            let g = crate::fullscreen::bind_group(
                device,
                &p.get_bind_group_layout(0),
                "particle_volume splat",
                &[
                    (0, ctx.res.buffer(PLACEMENT)?.as_entire_binding()),
                    (1, buffer.as_entire_binding()),
                    (2, acc.as_entire_binding()),
                    (3, uniform.as_entire_binding()),
                ],
            );
            Some((p, g))
        };
        let p = pipeline("cs_resolve");
        let g = crate::fullscreen::bind_group(
            device,
            &p.get_bind_group_layout(0),
            "particle_volume resolve",
            &[
                (0, ctx.res.buffer(PLACEMENT)?.as_entire_binding()),
                (2, acc.as_entire_binding()),
                (3, uniform.as_entire_binding()),
                (4, R::TextureView(ctx.res.view(PARTICLE_DENSITY)?)),
            ],
        );
        self.prepared = Some(Prepared {
            splat,
            resolve: (p, g),
            acc,
            size,
            count: self.sprites.len() as u32,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared {
                node: "particle_volume".into(),
            });
        };
        ctx.queue.write_buffer(
            ctx.res.buffer(PARTICLE_BOUNDS)?,
            0,
            bytemuck::cast_slice(&self.bounds()),
        );
        ctx.encoder.clear_buffer(&p.acc, 0, None);
        let ts = ctx.compute_timestamps();
        let mut pass = ctx
            .encoder
            .begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("particle_volume"),
                timestamp_writes: ts,
            });
        if let Some((pipeline, bg)) = &p.splat {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.dispatch_workgroups(p.count.div_ceil(64), 1, 1);
        }
        pass.set_pipeline(&p.resolve.0);
        pass.set_bind_group(0, &p.resolve.1, &[]);
        pass.dispatch_workgroups(
            p.size[0].div_ceil(4),
            p.size[1].div_ceil(4),
            p.size[2].div_ceil(4),
        );
        Ok(())
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "particle_volume", key, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sprite's mass is kept however it falls on the voxels, and a ray through the
    /// centre of one much wider than a voxel gets its optical depth,
    /// `-ln(1 - opacity * alpha)`.
    #[test]
    fn a_sprite_keeps_its_mass_and_its_optical_depth() {
        let (origin, extent, size) = ([0.0; 3], [4.0, 4.0, 4.0], [40, 40, 40]);
        let vv = 0.1f64.powi(3);
        for (r, p) in [
            (0.05f32, [2.0, 2.0, 2.0]),
            (0.07, [1.33, 2.71, 1.96]),
            (0.8, [2.0, 2.0, 2.0]),
        ] {
            let s = Sprite {
                position: p,
                radius: r,
                alpha: 0.8,
                ..Default::default()
            };
            let d = particle_density_cpu(&[s], 0.5, origin, extent, size);
            let mass: f64 = d.iter().map(|&v| v as f64 * vv).sum();
            let tau0 = -(1.0f64 - 0.4).ln();
            let want = 3.0 * tau0 / (4.0 * r as f64)
                * (8.0 * std::f64::consts::PI / 15.0)
                * (r as f64).powi(3);
            assert!(
                (mass / want - 1.0).abs() < 1e-5,
                "r {r}: mass {mass} vs {want}"
            );
        }
        // radius 0.8 = 8 voxels: the column through its centre
        let s = Sprite {
            position: [2.0, 2.0, 2.0],
            radius: 0.8,
            alpha: 0.8,
            ..Default::default()
        };
        let d = particle_density_cpu(&[s], 0.5, origin, extent, size);
        // voxel centres at 0.05 + 0.1 k: the column nearest x = y = 2
        let tau: f64 = (0..40)
            .map(|z| d[19 + 40 * (19 + 40 * z)] as f64 * 0.1)
            .sum();
        let want = -(1.0f64 - 0.4).ln();
        // the column is 0.05 * sqrt(2) off the centre: (1 - b^2/r^2)^1.5 of the depth
        let off = (1.0 - 0.005 / 0.64f64).powf(1.5);
        assert!(
            (tau / (want * off) - 1.0).abs() < 0.01,
            "{tau} vs {}",
            want * off
        );
    }
}
