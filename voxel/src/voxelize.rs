//! The `voxelize` node: 16 coverage slices in one orthographic pass.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu;
use voxlight_graph::{
    create_shader, BufferDesc, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Size,
    TextureDesc,
};
use voxlight_scene::{Aabb, Scene};

use crate::gpu::{draw_scene, vertex_layout, SceneDraw, VolumeGpu};
use crate::placement::Placement;
use crate::slots::{COVERAGE_MRT, DRAW, INDICES, OBJECTS, PLACEMENT, VERTICES};

/// Coverage slices: 4 render targets x RGBA (talk: "360p x 4MRTs -> 16 slices").
pub const SLICES: u32 = 16;

/// Parameters of the voxelize node (`--set voxelize.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VoxelParams {
    /// Coverage width in voxels (talk: 360p, i.e. 640 at 16:9).
    pub width: u32,
    /// Coverage height in voxels (talk: 360).
    pub height: u32,
    /// Snap the volume origin to whole snapping units, 8 x 8 x 4 voxels: a voxel of the
    /// coarsest pyramid level (talk: "quantize to stop crawling").
    pub snap: bool,
    /// Largest world extent the volume covers per axis (talk: "clamp maximum size");
    /// its textures span one snapping unit more (see [`Placement::fit`]).
    pub max_extent: [f32; 3],
    /// World-space margin around the scene bounds.
    pub padding: f32,
    /// Offset of the volume's anchor from the camera target (tests move it).
    pub anchor_shift: [f32; 3],
}

impl Default for VoxelParams {
    fn default() -> Self {
        VoxelParams {
            width: 640,
            height: 360,
            snap: true,
            max_extent: [48.0, 27.0, 12.0],
            padding: 1.0,
            anchor_shift: [0.0; 3],
        }
    }
}

impl Params for VoxelParams {
    fn validate(&self) -> Result<(), String> {
        // the placement sizes the volume for at least 16 voxels across (the snapping
        // unit is 8 coverage voxels): a smaller target would not match it
        if self.width < 16 || self.height < 16 || self.width > 8192 || self.height > 8192 {
            return Err("width and height must be in 16..=8192".into());
        }
        if self.max_extent.iter().any(|e| !(e.is_finite() && *e > 0.0)) {
            return Err("max_extent components must be finite and positive".into());
        }
        if !(self.padding.is_finite() && self.padding >= 0.0) {
            return Err("padding must be finite and >= 0".into());
        }
        // the anchor moves the volume around the camera target: farther than the
        // largest extent it covers would leave the scene out altogether
        if let Some(a) = (0..3).find(|&a| {
            let e = self.anchor_shift[a];
            !(e.is_finite() && e.abs() <= self.max_extent[a])
        }) {
            return Err(format!(
                "anchor_shift[{a}] must be finite and within max_extent[{a}] ({})",
                self.max_extent[a]
            ));
        }
        Ok(())
    }
}

/// Renders the scene into [`COVERAGE_MRT`] and publishes the placement in [`PLACEMENT`].
pub struct VoxelizeNode {
    params: VoxelParams,
    bounds: Aabb,
    target: Vec3,
    pipeline: Option<wgpu::RenderPipeline>,
    bind_group: Option<wgpu::BindGroup>,
    layers: Vec<wgpu::TextureView>,
}

impl VoxelizeNode {
    /// For `scene`, with parameters taken from its volume settings.
    pub fn new(scene: &Scene) -> Self {
        let params = VoxelParams {
            snap: scene.volume.snap,
            max_extent: scene.volume.max_extent,
            padding: scene.volume.padding,
            ..VoxelParams::default()
        };
        VoxelizeNode {
            params,
            bounds: scene.bounds(),
            target: Vec3::from(scene.camera.target),
            pipeline: None,
            bind_group: None,
            layers: Vec::new(),
        }
    }

    /// With explicit parameters, checked as `--set voxelize.KEY=VALUE` checks them.
    pub fn with_params(mut self, params: VoxelParams) -> Result<Self, ParamError> {
        params::check("voxelize", &params)?;
        self.params = params;
        Ok(self)
    }

    /// Coverage resolution (x, y, slices).
    pub fn resolution(&self) -> [u32; 3] {
        [self.params.width, self.params.height, SLICES]
    }

    /// This frame's placement.
    pub fn placement(&self) -> Placement {
        let p = &self.params;
        Placement::fit(
            self.bounds,
            p.padding,
            Vec3::from(p.max_extent),
            self.target + Vec3::from(p.anchor_shift),
            self.resolution(),
            p.snap,
        )
    }
}

/// CPU version of the fragment shader: coverage of the 16 slices for a front-facing
/// surface at world depth `front_z` with `thickness` and `alpha`. Each slice gets the
/// length of `[front - thickness, front]` inside it, in slice units, times `alpha`.
pub fn coverage_cpu(front_z: f32, thickness: f32, alpha: f32, placement: &Placement) -> [f32; 16] {
    coverage_cpu_facing(front_z, thickness, alpha, placement, true)
}

/// [`coverage_cpu`] for either side: a surface at world depth `z` whose side facing
/// the voxelizing camera is its front (`facing`, the interval `[z - thickness, z]`)
/// or its back (an open surface turned away: `[z, z + thickness]`).
pub fn coverage_cpu_facing(
    z: f32,
    thickness: f32,
    alpha: f32,
    placement: &Placement,
    facing: bool,
) -> [f32; 16] {
    let scale = SLICES as f32 / placement.extent.z;
    let surface = (z - placement.origin.z) * scale - 0.5;
    let half = 0.5 * thickness * scale;
    let far_end = if facing {
        surface - 2.0 * half
    } else {
        surface + 2.0 * half
    };
    // the ends cut to the slices' span, as the shader does
    let (lo, hi) = (
        surface.min(far_end).max(-1.0),
        surface.max(far_end).min(16.0),
    );
    let zcen = 0.5 * (lo + hi);
    let cut = (0.5 * (hi - lo)).max(0.0);
    std::array::from_fn(|k| {
        (cut + 0.5 - (k as f32 - zcen).abs())
            .clamp(0.0, 1.0)
            .min(2.0 * half)
            * alpha
    })
}

impl Node for VoxelizeNode {
    fn label(&self) -> &str {
        "voxelize"
    }
    fn technique(&self) -> &str {
        "z-coverage MRT"
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::{BufferUsages as B, TextureUsages as T};
        d.read(VERTICES, B::VERTEX)
            .read(INDICES, B::INDEX)
            .read(OBJECTS, B::STORAGE)
            .read(DRAW, B::INDIRECT);
        d.write(
            COVERAGE_MRT,
            TextureDesc {
                size: Size::Absolute([self.params.width, self.params.height, SLICES / 4]),
                format: wgpu::TextureFormat::Rgba16Float,
                dimension: wgpu::TextureDimension::D2,
                mip_level_count: 1,
                usage: T::RENDER_ATTACHMENT,
                mips_as_read: false,
            },
        );
        d.write(
            PLACEMENT,
            BufferDesc {
                size: std::mem::size_of::<VolumeGpu>() as u64,
                usage: B::UNIFORM | B::COPY_DST,
            },
        );
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let device = ctx.device;
        let src = crate::with_common(crate::VOXELIZE_WGSL);
        let module = create_shader(device, "voxelize", "voxelize.wgsl", &src)?;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("voxelize"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("voxelize"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let additive = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
        };
        let target = Some(wgpu::ColorTargetState {
            format: wgpu::TextureFormat::Rgba16Float,
            blend: Some(additive),
            write_mask: wgpu::ColorWrites::ALL,
        });
        self.pipeline = Some(
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("voxelize"),
                layout: Some(&pl),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout())],
                },
                primitive: wgpu::PrimitiveState {
                    // the y flip of the voxelizing matrix mirrors the winding
                    front_face: wgpu::FrontFace::Cw,
                    // Both sides: a front face covers `thickness` behind it; the fragment
                    // shader drops the back faces of closed surfaces and fills behind an
                    // open surface (a quad) turned away from the voxelizing camera.
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: None,
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[target.clone(), target.clone(), target.clone(), target],
                }),
                multiview_mask: None,
                cache: None,
            }),
        );
        self.bind_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("voxelize"),
            layout: &layout,
            entries: &voxlight_graph::layout::entries([
                ctx.res.buffer(PLACEMENT)?.as_entire_binding(),
                ctx.res.buffer(OBJECTS)?.as_entire_binding(),
            ]),
        }));
        let tex = ctx.res.texture(COVERAGE_MRT)?;
        self.layers = (0..SLICES / 4)
            .map(|layer| {
                tex.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("coverage_mrt layer"),
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: layer,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let p = self.placement();
        let res = self.resolution();
        let vol = VolumeGpu {
            origin: p.origin.extend(0.0).to_array(),
            extent: p.extent.extend(0.0).to_array(),
            voxelize: p.voxelize_matrix().to_cols_array_2d(),
            coverage_size: [res[0], res[1], res[2], 0],
        };
        ctx.queue
            .write_buffer(ctx.res.buffer(PLACEMENT)?, 0, bytemuck::bytes_of(&vol));
        let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = self
            .layers
            .iter()
            .map(|view| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })
            })
            .collect();
        let ts = ctx.render_timestamps();
        let mut pass = ctx.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("voxelize"),
            color_attachments: &attachments,
            depth_stencil_attachment: None,
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let (Some(pipeline), Some(bg)) = (&self.pipeline, &self.bind_group) else {
            return Err(GraphError::NotPrepared {
                node: "voxelize".into(),
            });
        };
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bg, &[]);
        draw_scene(&mut pass, &ctx.res, SceneDraw::All)
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "voxelize", key, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_huge_thickness_covers_the_slices_as_a_moderate_one_does() {
        // A surface at slice 7.3, its thickness reaching far behind the volume: 1e7
        // units is 1.6e7 slices, where f32 steps by 1 and `half + 0.5 - |k - zcen|`
        // loses its fraction; cut to the slices' span it gives what 100 units give.
        let placement = Placement {
            origin: Vec3::ZERO,
            extent: Vec3::new(10.0, 10.0, 10.0),
        };
        let z = (7.3 + 0.5) * 10.0 / 16.0;
        for facing in [true, false] {
            let moderate = coverage_cpu_facing(z, 100.0, 1.0, &placement, facing);
            let huge = coverage_cpu_facing(z, 1e7, 1.0, &placement, facing);
            for k in 0..16 {
                assert!(
                    (moderate[k] - huge[k]).abs() < 1e-5,
                    "facing {facing}, slice {k}: {} against {}",
                    huge[k],
                    moderate[k]
                );
            }
            // the slice the surface crosses is partly covered: 0.8 of it lies behind
            // the surface, where a front-facing surface fills; the back-facing one
            // fills the 0.2 in front of it
            let want = if facing { 0.8 } else { 0.2 };
            assert!(
                (moderate[7] - want).abs() < 1e-4,
                "facing {facing}: slice 7 covered {}, not {want}",
                moderate[7]
            );
        }
    }
}
