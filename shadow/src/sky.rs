//! The sky sweep: a skylight volume filled one slice at a time from the top (the talk's
//! closing aside: "start at the top (sky) most slice; set it all white. blend in that
//! slice of your scene's voxelisation, to make occluders in that slice go black ...
//! now, move down to the next slice by blurring and fading the last slice very
//! slightly. repeat.").
//!
//! [`SkyNode`] (label `sky`) writes [`SKYLIGHT`], which the forward pass reads with
//! `forward.skylight=true` (and otherwise culls this node). Per voxel, with `c` the
//! coverage there and `B` a 3x3 blur over x and z of the slice above:
//! `V = B(V above) * saturate(1 - strength * c) * (1 - fade)`, and `V = 1 - strength * c`
//! in the top slice. [`sky_cpu`] is the same sweep on the CPU.

use serde::{Deserialize, Serialize};
use voxlight_graph::layout;
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Size, TextureDesc,
};
use voxlight_lightvol::SKYLIGHT;
use voxlight_pyramid::{LEVELS, PYRAMID};
use voxlight_voxel::slots::{COVERAGE_MRT, PLACEMENT};

/// Parameters of the sky sweep (`--set sky.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkyParams {
    /// Skylight-volume resolution relative to the coverage, as the light volume's.
    /// Default 0.5 (320x180x8 for the default coverage).
    pub resolution_scale: f32,
    /// How far light spreads sideways per slice, in slice heights (world units): the
    /// standard deviation of the blur. Default 2 (measured, see the README).
    pub spread: f32,
    /// Darkening per unit of coverage. Default 1.
    pub strength: f32,
    /// Fraction of the light lost per slice ("fading the last slice very slightly").
    /// Default 0.
    pub fade: f32,
    /// Pyramid level sampled (0 = the finest).
    pub level: f32,
}

impl Default for SkyParams {
    fn default() -> Self {
        SkyParams {
            resolution_scale: 0.5,
            spread: 2.0,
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

struct Prepared {
    fill: wgpu::ComputePipeline,
    store: wgpu::ComputePipeline,
    group: wgpu::BindGroup,
    /// Group 1: the slice index, one `stride`-byte record per slice (dynamic offset).
    slices: wgpu::BindGroup,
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
        "sky sweep, one slice at a time from the top"
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::{BufferUsages as B, TextureUsages as T};
        d.read(PLACEMENT, B::UNIFORM)
            .read(PYRAMID, T::TEXTURE_BINDING);
        let s = self.params.resolution_scale;
        d.write(
            SKYLIGHT,
            TextureDesc {
                // coverage_mrt has 4 layers of 4 slices: z = 16 * scale
                size: Size::Relative {
                    of: COVERAGE_MRT.name(),
                    scale: [s, s, 4.0 * s],
                },
                format: wgpu::TextureFormat::Rgba16Float,
                dimension: wgpu::TextureDimension::D3,
                mip_level_count: 1,
                usage: T::STORAGE_BINDING | T::TEXTURE_BINDING,
            },
        );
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
            label: Some("sky slice"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: S::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(16),
                },
                count: None,
            }],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sky"),
            bind_group_layouts: &[Some(&l0), Some(&l1)],
            immediate_size: 0,
        });
        let pipeline = |entry| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&pl),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sky sweep"),
            contents: bytemuck::bytes_of(&self.uniform(size)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let voxels: u64 = size.iter().map(|&v| v as u64).product();
        let vis = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sky visibility"),
            size: voxels * 4,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("sky coverage"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sky"),
            layout: &l0,
            entries: &layout::entries([
                ctx.res.buffer(PLACEMENT)?.as_entire_binding(),
                uniform.as_entire_binding(),
                vis.as_entire_binding(),
                wgpu::BindingResource::TextureView(ctx.res.view(PYRAMID)?),
                wgpu::BindingResource::Sampler(&sampler),
                wgpu::BindingResource::TextureView(ctx.res.view(SKYLIGHT)?),
            ]),
        });
        // one 16-byte record per slice, at the device's dynamic-offset alignment
        let stride = device.limits().min_uniform_buffer_offset_alignment.max(16);
        let mut records = vec![0u8; (stride * size[1]) as usize];
        for y in 0..size[1] {
            let at = (y * stride) as usize;
            records[at..at + 4].copy_from_slice(&y.to_le_bytes());
        }
        let slice_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sky slices"),
            contents: &records,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let slices = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sky slices"),
            layout: &l1,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &slice_buf,
                    offset: 0,
                    size: wgpu::BufferSize::new(16),
                }),
            }],
        });
        self.prepared = Some(Prepared {
            fill: pipeline("fill"),
            store: pipeline("store"),
            group,
            slices,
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
        // from the top slice down: each reads the one before
        for y in (0..h).rev() {
            pass.set_bind_group(1, &p.slices, &[y * p.stride]);
            pass.dispatch_workgroups(w.div_ceil(8), 1, d.div_ceil(8));
        }
        pass.set_pipeline(&p.store);
        pass.set_bind_group(1, &p.slices, &[0]);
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
/// (trilinear) pyramid sample, in f32 as the shader computes it.
pub fn sky_cpu(
    params: &SkyParams,
    size: [u32; 3],
    voxel: [f32; 3],
    coverage: impl Fn([f32; 3]) -> f32,
) -> Vec<f32> {
    let [nx, ny, nz] = size.map(|v| v as usize);
    let side = |width: f32| {
        let sigma = params.spread * voxel[1] / width;
        (0.5 * sigma * sigma).min(1.0 / 3.0)
    };
    let (ax, az) = (side(voxel[0]), side(voxel[2]));
    let wx = [ax, 1.0 - 2.0 * ax, ax];
    let wz = [az, 1.0 - 2.0 * az, az];
    let at = |x: usize, y: usize, z: usize| (z * ny + y) * nx + x;
    let mut vis = vec![0.0f32; nx * ny * nz];
    for y in (0..ny).rev() {
        for z in 0..nz {
            for x in 0..nx {
                let uvw = [
                    (x as f32 + 0.5) / nx as f32,
                    (y as f32 + 0.5) / ny as f32,
                    (z as f32 + 0.5) / nz as f32,
                ];
                let mut sky = 1.0;
                if y + 1 < ny {
                    sky = 0.0;
                    for (k, wk) in wz.iter().enumerate() {
                        for (i, wi) in wx.iter().enumerate() {
                            let (xi, zk) = (x as i64 + i as i64 - 1, z as i64 + k as i64 - 1);
                            let above = if xi < 0 || xi >= nx as i64 || zk < 0 || zk >= nz as i64 {
                                1.0
                            } else {
                                vis[at(xi as usize, y + 1, zk as usize)]
                            };
                            sky += wi * wk * above;
                        }
                    }
                }
                let block = (1.0 - params.strength * coverage(uvw)).clamp(0.0, 1.0);
                vis[at(x, y, z)] = sky * block * (1.0 - params.fade);
            }
        }
    }
    vis
}
