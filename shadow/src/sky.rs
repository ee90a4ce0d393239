//! The sky sweep: a skylight volume filled one layer at a time from the top (the talk's
//! closing aside: "start at the top (sky) most slice; set it all white. blend in that
//! slice of your scene's voxelisation, to make occluders in that slice go black ...
//! now, move down to the next slice by blurring and fading the last slice very
//! slightly. repeat.").
//!
//! A layer is a row of the volume in y (the talk's "slice"; not the coverage's z
//! slices). [`SkyNode`] (label `sky`) writes [`SKYLIGHT`], which the forward pass reads
//! with `forward.skylight=true` (and otherwise culls this node). Per voxel, with `c` the
//! coverage there and `B` a 3x3 blur over x and z of the layer above:
//! `V = B(V above) * saturate(1 - strength * c) * (1 - fade)`, and
//! `V = saturate(1 - strength * c) * (1 - fade)` in the top layer. The blur's standard
//! deviation is `spread` layer heights, in world units, per layer; after `k` layers the
//! sky has spread by `spread * sqrt(k)` layer heights, so the result depends on the
//! layer height as well as on `spread`. [`sky_cpu`] is the same sweep on the CPU.

use serde::{Deserialize, Serialize};
use voxlight_graph::layout;
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, TextureNeeds,
};
use voxlight_lightvol::{volume_desc, SKYLIGHT};
use voxlight_pyramid::{LEVELS, PYRAMID};
use voxlight_voxel::slots::PLACEMENT;

/// Parameters of the sky sweep (`--set sky.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkyParams {
    /// Skylight-volume resolution relative to the coverage, like the splat's (a
    /// separate parameter). Default 0.5 (320x180x8 for the default coverage).
    pub resolution_scale: f32,
    /// The blur's standard deviation per layer, as a multiple of the layer height (a
    /// distance in world units, converted to voxels per axis). Default 3 (measured, see
    /// the README).
    pub spread: f32,
    /// Darkening per unit of coverage. Default 1.
    pub strength: f32,
    /// Fraction of the light lost per layer ("fading the last slice very slightly").
    /// Default 0.
    pub fade: f32,
    /// Pyramid level sampled (0 = the finest; a fraction blends two levels).
    pub level: f32,
}

impl Default for SkyParams {
    fn default() -> Self {
        SkyParams {
            resolution_scale: 0.5,
            spread: 3.0,
            strength: 1.0,
            fade: 0.0,
            level: 0.0,
        }
    }
}

impl Params for SkyParams {
    fn validate(&self) -> Result<(), String> {
        if !(self.resolution_scale > 0.0 && self.resolution_scale <= 1.0) {
            return Err("resolution_scale must be in (0, 1]".into());
        }
        if !(self.spread >= 0.0 && self.spread <= 4.0) {
            return Err("spread must be in [0, 4]".into());
        }
        if !(self.strength >= 0.0 && self.strength <= 4.0) {
            return Err("strength must be in [0, 4]".into());
        }
        if !(self.fade >= 0.0 && self.fade < 1.0) {
            return Err("fade must be in [0, 1)".into());
        }
        if !(self.level >= 0.0 && self.level <= (LEVELS - 1) as f32) {
            return Err(format!("level must be in [0, {}]", LEVELS - 1));
        }
        Ok(())
    }
}

/// The sweep's uniform (WGSL `struct Sweep`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SweepUniform {
    spread: f32,
    strength: f32,
    fade: f32,
    level: f32,
    size: [u32; 3],
    _pad: u32,
}

/// Bytes of one layer's record (WGSL `layer: vec4<u32>`, the index in x).
const LAYER_RECORD: u64 = 16;

struct Prepared {
    /// One dispatch per layer, top to bottom.
    fill: wgpu::ComputePipeline,
    /// Copies the result into the [`SKYLIGHT`] texture.
    store: wgpu::ComputePipeline,
    group: wgpu::BindGroup,
    /// Group 1: the layer index, one `stride`-byte record per layer, bound at a dynamic
    /// offset per dispatch.
    layers: wgpu::BindGroup,
    stride: u32,
    uniform: wgpu::Buffer,
    size: [u32; 3],
}

/// Writes [`SKYLIGHT`] by sweeping the coverage pyramid from the top down.
pub struct SkyNode {
    params: SkyParams,
    prepared: Option<Prepared>,
}

impl SkyNode {
    /// With default parameters.
    pub fn new() -> Self {
        SkyNode {
            params: SkyParams::default(),
            prepared: None,
        }
    }

    fn uniform(&self, size: [u32; 3]) -> SweepUniform {
        let p = &self.params;
        SweepUniform {
            spread: p.spread,
            strength: p.strength,
            fade: p.fade,
            level: p.level,
            size,
            _pad: 0,
        }
    }
}

impl Default for SkyNode {
    fn default() -> Self {
        Self::new()
    }
}

impl Node for SkyNode {
    fn label(&self) -> &str {
        "sky"
    }
    fn technique(&self) -> &str {
        "sky sweep, one layer at a time from the top"
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::{BufferUsages as B, TextureUsages as T};
        d.read(PLACEMENT, B::UNIFORM).read_texture(
            PYRAMID,
            T::TEXTURE_BINDING,
            TextureNeeds::dimension(wgpu::TextureDimension::D3)
                .with_min_mips(TextureNeeds::mips_for_level(self.params.level)),
        );
        d.write(SKYLIGHT, volume_desc(self.params.resolution_scale));
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let device = ctx.device;
        let e = ctx.res.texture(SKYLIGHT)?.size();
        let size = [e.width, e.height, e.depth_or_array_layers];
        let src = voxlight_voxel::with_common(crate::SKY_WGSL);
        let module = create_shader(device, "sky", "sky.wgsl", &src)?;
        use wgpu::{ShaderStages as S, TextureViewDimension as D};
        let l0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sky"),
            entries: &[
                layout::uniform(0, S::COMPUTE),
                layout::uniform(1, S::COMPUTE),
                layout::storage_rw(2, S::COMPUTE),
                layout::texture(3, S::COMPUTE, D::D3),
                layout::sampler(4, S::COMPUTE),
                layout::storage_texture(5, S::COMPUTE, wgpu::TextureFormat::Rgba16Float, D::D3),
            ],
        });
        let l1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sky layer"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: S::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(LAYER_RECORD),
                },
                count: None,
            }],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sky"),
            bind_group_layouts: &[Some(&l0), Some(&l1)],
            immediate_size: 0,
        });
        let pipeline = |entry| layout::compute_pipeline(device, entry, Some(&pl), &module, entry);
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sky sweep"),
            contents: bytemuck::bytes_of(&self.uniform(size)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let voxels: u64 = size.iter().map(|&v| v as u64).product();
        let skylight = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("skylight"),
            size: voxels * 4,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let sampler = layout::trilinear_sampler(device, "sky coverage");
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sky"),
            layout: &l0,
            entries: &layout::entries([
                ctx.res.buffer(PLACEMENT)?.as_entire_binding(),
                uniform.as_entire_binding(),
                skylight.as_entire_binding(),
                wgpu::BindingResource::TextureView(ctx.res.view(PYRAMID)?),
                wgpu::BindingResource::Sampler(&sampler),
                wgpu::BindingResource::TextureView(ctx.res.view(SKYLIGHT)?),
            ]),
        });
        // one record per layer, at the device's dynamic-offset alignment
        let stride = device
            .limits()
            .min_uniform_buffer_offset_alignment
            .max(LAYER_RECORD as u32);
        let mut records = vec![0u8; (stride * size[1]) as usize];
        for y in 0..size[1] {
            let at = (y * stride) as usize;
            records[at..at + 4].copy_from_slice(&y.to_le_bytes());
        }
        let layer_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sky layers"),
            contents: &records,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let layers = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sky layers"),
            layout: &l1,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &layer_buf,
                    offset: 0,
                    size: wgpu::BufferSize::new(LAYER_RECORD),
                }),
            }],
        });
        self.prepared = Some(Prepared {
            fill: pipeline("fill"),
            store: pipeline("store"),
            group,
            layers,
            stride,
            uniform,
            size,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared { node: "sky".into() });
        };
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::bytes_of(&self.uniform(p.size)));
        let ts = ctx.compute_timestamps();
        let mut pass = ctx
            .encoder
            .begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("sky sweep"),
                timestamp_writes: ts,
            });
        let [w, h, d] = p.size;
        pass.set_pipeline(&p.fill);
        pass.set_bind_group(0, &p.group, &[]);
        // from the top layer down: each reads the layer above, which the dispatch
        // before wrote (wgpu orders dispatches that share a read-write buffer)
        for y in (0..h).rev() {
            pass.set_bind_group(1, &p.layers, &[y * p.stride]);
            pass.dispatch_workgroups(w.div_ceil(8), 1, d.div_ceil(8));
        }
        pass.set_pipeline(&p.store);
        // `store` ignores the layer, but shares the layout that has it
        pass.set_bind_group(1, &p.layers, &[0]);
        pass.dispatch_workgroups(w.div_ceil(4), h.div_ceil(4), d.div_ceil(4));
        Ok(())
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "sky", key, value)
    }
}

/// The sweep on the CPU: the skylight value of every voxel of a volume of `size` (x
/// fastest) with voxels `voxel` world units wide per axis, `coverage(uvw)` the
/// (trilinear) pyramid sample at `params.level`, in f32 as the shader computes it.
pub fn sky_cpu(
    params: &SkyParams,
    size: [u32; 3],
    voxel: [f32; 3],
    coverage: impl Fn([f32; 3]) -> f32,
) -> Vec<f32> {
    let [nx, ny, nz] = size.map(|v| v as usize);
    // the side taps' weight and offset in voxels along an axis `width` wide
    let kernel = |width: f32| {
        let sigma = params.spread * voxel[1] / width;
        let v = sigma * sigma;
        if v <= 2.0 / 3.0 {
            (0.5 * v, 1.0)
        } else {
            (1.0 / 3.0, sigma * 1.5f32.sqrt())
        }
    };
    let (kx, kz) = (kernel(voxel[0]), kernel(voxel[2]));
    let wx = [kx.0, 1.0 - 2.0 * kx.0, kx.0];
    let wz = [kz.0, 1.0 - 2.0 * kz.0, kz.0];
    let index = |x: usize, y: usize, z: usize| (z * ny + y) * nx + x;
    let mut sky = vec![0.0f32; nx * ny * nz];
    // layer y's value at voxel (x, z), open sky beyond the sides
    let at = |sky: &[f32], x: i64, y: usize, z: i64| {
        if x < 0 || x >= nx as i64 || z < 0 || z >= nz as i64 {
            1.0
        } else {
            sky[index(x as usize, y, z as usize)]
        }
    };
    let filtered = |sky: &[f32], x: f32, y: usize, z: f32| {
        let (x0, z0) = (x.floor(), z.floor());
        let (tx, tz) = (x - x0, z - z0);
        let (i, k) = (x0 as i64, z0 as i64);
        let mix = |a: f32, b: f32, t: f32| a * (1.0 - t) + b * t;
        let a = mix(at(sky, i, y, k), at(sky, i + 1, y, k), tx);
        let b = mix(at(sky, i, y, k + 1), at(sky, i + 1, y, k + 1), tx);
        mix(a, b, tz)
    };
    for y in (0..ny).rev() {
        for z in 0..nz {
            for x in 0..nx {
                let uvw = [
                    (x as f32 + 0.5) / nx as f32,
                    (y as f32 + 0.5) / ny as f32,
                    (z as f32 + 0.5) / nz as f32,
                ];
                let mut above = 1.0;
                if y + 1 < ny {
                    above = 0.0;
                    for (k, wk) in wz.iter().enumerate() {
                        for (i, wi) in wx.iter().enumerate() {
                            let fx = x as f32 + (i as f32 - 1.0) * kx.1;
                            let fz = z as f32 + (k as f32 - 1.0) * kz.1;
                            above += wi * wk * filtered(&sky, fx, y + 1, fz);
                        }
                    }
                }
                let block = (1.0 - params.strength * coverage(uvw)).clamp(0.0, 1.0);
                sky[index(x, y, z)] = above * block * (1.0 - params.fade);
            }
        }
    }
    sky
}
