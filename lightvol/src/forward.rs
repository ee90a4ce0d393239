//! The forward node: rasterize the scene, sample SH0/SH1 once per pixel, and darken
//! the sky ambient by the talk's world-space AO from the coverage pyramid and, if
//! asked, by a skylight volume ([`SKYLIGHT`]). Transparent objects (alpha < 1) are
//! drawn after the opaque ones, back to front, into layers of their own
//! ([`TRANSPARENT`], [`TRANSPARENT_DISTANCE`], [`TRANSPARENT_VELOCITY`]), each surface laid over the ones behind
//! it with its alpha; the fog node lays them over the fogged frame. Transparent
//! surfaces were the talk's reason for going "back to forward".

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Slot, TextureDesc,
    TextureNeeds, TextureSlot,
};
use wgpu::TextureDimension::D3;

use crate::LIGHT_VOLUME;
use voxlight_voxel::gpu::{draw_scene, vertex_layout, SceneDraw};
use voxlight_voxel::slots::{DRAW, FRAME, INDICES, OBJECTS, PLACEMENT, VERTICES};

use crate::splat::{SH0, SH1};
use voxlight_pyramid::PYRAMID;

/// Linear HDR colour, RGBA16F.
pub const HDR: TextureSlot = Slot::new("hdr");
/// Depth of the forward pass, Depth32Float.
pub const DEPTH: TextureSlot = Slot::new("depth");
/// Each opaque pixel's object motion, RGBA16F: xyz how far its object moves in world
/// units from mid-exposure to the shutter's close (`velocity * shutter / 2`), 0 where
/// nothing is drawn or nothing moves; read by the motion blur.
pub const VELOCITY: TextureSlot = Slot::new("velocity");
/// The transparent surfaces, composited back to front on their own, RGBA16F: rgb the
/// premultiplied colour `sum of alpha_i colour_i prod_(j in front) (1 - alpha_j)`, a the
/// fraction of what is behind them that they let through, `prod (1 - alpha_i)`. The
/// fog node lays them over the fogged opaque frame.
pub const TRANSPARENT: TextureSlot = Slot::new("transparent");
/// The transparent surfaces' distances from the eye, weighted like their colours in
/// [`TRANSPARENT`] (channel 0); divided by `1 - TRANSPARENT.a` it is their mean
/// distance, which the fog node dims them to.
pub const TRANSPARENT_DISTANCE: TextureSlot = Slot::new("transparent_distance");
/// The transparent surfaces' object motion (as [`VELOCITY`]'s), weighted like their
/// colours in [`TRANSPARENT`] (RGBA16F, xyz); divided by `1 - TRANSPARENT.a` it is
/// their mean motion, which the motion blur smears the front layer by.
pub const TRANSPARENT_VELOCITY: TextureSlot = Slot::new("transparent_velocity");
/// The format of [`TRANSPARENT_DISTANCE`]: one channel (the blend still takes its
/// weights from the fragment's alpha).
pub const DISTANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R16Float;
/// How much of the sky above reaches each voxel, in channel 0 of a filterable 3D
/// texture over the light volume's box; read when `forward.skylight` is on (the
/// `voxlight-shadow` crate's sky sweep writes it).
pub const SKYLIGHT: TextureSlot = Slot::new("skylight");

/// Parameters of the forward node (`--set forward.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForwardParams {
    /// Specular power (talk: every LBP material used the default, 22).
    pub specular_power: f32,
    /// Offset of the volume lookup along the normal, in light-volume voxels, so a
    /// surface is not shadowed by its own voxel. 0.25 measured best against the
    /// reference on `diorama` and `cornell` (`voxlight compare --vary
    /// forward.normal_offset=0,0.25,0.5,1,1.5`: diorama FLIP 0.20, 0.17, 0.22, 0.28,
    /// 0.34); larger offsets light surfaces from lights just in front of them from the
    /// wrong side.
    pub normal_offset: f32,
    /// Scale of the sky ambient term.
    pub ambient: f32,
    /// World-space AO of the sky ambient (the talk's `DynamicAO`): the coverage summed
    /// over four pyramid samples off the surface, times this, is taken from 1. 0 (the
    /// default, see [`AO_STRENGTH`]) turns AO off, and the forward pass then does not
    /// read the pyramid; 2 measured best on a sky-lit scene.
    pub ao_strength: f32,
    /// How far the AO samples' direction is bent towards the sky (+y): each step
    /// rises `ao_bend` times its own world length, so a step along a horizontal
    /// normal tilts by atan(ao_bend) whichever way it faces (one along a floor's
    /// normal lengthens, one along a ceiling's shortens). The talk adds 0.75 (`aoNormal.y += 0.75`) for a sky from above;
    /// the reference's sky comes from every direction, and against it 0 measured
    /// better in RMSE (see [`AO_STRENGTH`]), so 0 is the default.
    pub ao_bend: f32,
    /// Darken the sky ambient by the skylight volume ([`SKYLIGHT`]) as well: the mean
    /// of its values off the surface along the normal (`skylight_samples` lookups,
    /// the first `skylight_offset` of its voxels out). Default off
    /// (see the README: it helps a sky-lit scene, not the dimly sky-lit built-ins).
    pub skylight: bool,
    /// Offset of the first skylight lookup along the normal, in skylight-volume
    /// voxels (the others lie 3, 7 and 15 times as far). Default 1.
    pub skylight_offset: f32,
    /// How many lookups of the skylight volume are averaged (1 to 4), at 1, 3, 7
    /// and 15 times `skylight_offset` off the surface, the AO's spacing (the talk:
    /// "sample volume a few times, off the surface, as per the AO"). Default 2
    /// (measured, see the README).
    pub skylight_samples: u32,
    /// Blend transparent objects (alpha < 1) over what is behind them, back to
    /// front, after the opaque ones. Default on; off draws every object opaque (for
    /// A/B comparisons). The voxelization scales coverage by alpha either way.
    pub blend: bool,
}

impl Default for ForwardParams {
    fn default() -> Self {
        ForwardParams {
            specular_power: 22.0,
            normal_offset: 0.25,
            ambient: 1.0,
            ao_strength: AO_STRENGTH,
            ao_bend: 0.0,
            skylight: false,
            skylight_offset: 1.0,
            skylight_samples: 2,
            blend: true,
        }
    }
}

impl Params for ForwardParams {
    fn validate(&self) -> Result<(), String> {
        if !(self.specular_power >= 1.0 && self.specular_power <= 4096.0) {
            return Err("specular_power must be in [1, 4096]".into());
        }
        if !(self.normal_offset >= 0.0 && self.normal_offset <= 8.0) {
            return Err("normal_offset must be in [0, 8]".into());
        }
        if !(self.ambient >= 0.0 && self.ambient <= 1e3) {
            return Err("ambient must be in [0, 1000]".into());
        }
        if !(self.ao_strength >= 0.0 && self.ao_strength <= 4.0) {
            return Err("ao_strength must be in [0, 4]".into());
        }
        if !(self.skylight_offset >= 0.0 && self.skylight_offset <= 8.0) {
            return Err("skylight_offset must be in [0, 8]".into());
        }
        if !(1..=4).contains(&self.skylight_samples) {
            return Err("skylight_samples must be in [1, 4]".into());
        }
        if !(self.ao_bend >= 0.0 && self.ao_bend <= 4.0) {
            return Err("ao_bend must be in [0, 4]".into());
        }
        Ok(())
    }
}

/// Default [`ForwardParams::ao_strength`]: off. On the built-in scenes, whose sky is
/// dim, AO at 2 raised the error against the reference slightly or left it (diorama
/// FLIP 0.1701 -> 0.1704, cornell 0.0699 -> 0.0711 at 160x90); on a sky-lit diorama (no point
/// lights, sky intensity 1) it lowered FLIP from 0.196 to 0.178 and RMSE from 0.086
/// to 0.073 with `ao_bend` 0 (0.177 and 0.077 with the talk's 0.75) (README, "The
/// frame": "The AO snippet's step").
pub const AO_STRENGTH: f32 = 0.0;

/// The forward shader as the node compiles it: the common WGSL, the forward body, the
/// AO term (`ao`: the pyramid-sampling one, else a constant 1) and the skylight term
/// (`skylight`: the volume lookup, else a constant 1).
pub fn forward_source(ao: bool, skylight: bool) -> String {
    let ao = if ao {
        crate::AO_WGSL
    } else {
        crate::AO_OFF_WGSL
    };
    let sky = if skylight {
        crate::SKYLIGHT_WGSL
    } else {
        crate::SKYLIGHT_OFF_WGSL
    };
    voxlight_voxel::with_common(&format!("{}\n{ao}\n{sky}", crate::FORWARD_WGSL))
}

/// One of the forward pass's two draws: the opaque surfaces, or the transparent ones.
struct ForwardPipeline {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    /// Group 1: the AO's pyramid (bindings 0, 1) and the skylight volume (2, 3), as
    /// far as each is on.
    ao_group: Option<wgpu::BindGroup>,
    draw: SceneDraw,
}

/// The forward pipeline. Opaque: into [`HDR`] and [`VELOCITY`], depth test and write,
/// no blending.
/// Transparent (objects with alpha < 1, drawn back to front after the opaque ones):
/// into [`TRANSPARENT`], [`TRANSPARENT_DISTANCE`] and [`TRANSPARENT_VELOCITY`], depth-tested against the opaque
/// surfaces without writing depth, each fragment laid over the ones behind it.
fn forward_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    transparent: bool,
) -> wgpu::RenderPipeline {
    // transparent: each fragment laid over what is behind it, `alpha * colour + (1 -
    // alpha) * behind`, and the target's alpha multiplied by `1 - alpha`
    let over = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::SrcAlpha,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    };
    let keep_through = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::Zero,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    };
    let target = |format, blend| {
        Some(wgpu::ColorTargetState {
            format,
            blend,
            write_mask: wgpu::ColorWrites::ALL,
        })
    };
    let targets = if transparent {
        let b = wgpu::BlendState {
            color: over,
            alpha: keep_through,
        };
        vec![
            target(wgpu::TextureFormat::Rgba16Float, Some(b)),
            target(DISTANCE_FORMAT, Some(b)),
            target(wgpu::TextureFormat::Rgba16Float, Some(b)),
        ]
    } else {
        vec![
            target(wgpu::TextureFormat::Rgba16Float, None),
            target(wgpu::TextureFormat::Rgba16Float, None),
        ]
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(if transparent {
            "forward transparent"
        } else {
            "forward"
        }),
        layout: None,
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(vertex_layout())],
        },
        primitive: wgpu::PrimitiveState {
            front_face: wgpu::FrontFace::Ccw,
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(!transparent),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(if transparent {
                "fs_transparent"
            } else {
                "fs_main"
            }),
            compilation_options: Default::default(),
            targets: &targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}

struct Prepared {
    passes: Vec<ForwardPipeline>,
    uniform: wgpu::Buffer,
    depth_view: wgpu::TextureView,
}

/// Shades the scene from the light volumes into [`HDR`].
pub struct ForwardNode {
    /// Output size; the camera's aspect ratio is set from the same numbers.
    size: [u32; 2],
    params: ForwardParams,
    prepared: Option<Prepared>,
}

impl ForwardNode {
    /// At `width` x `height` with default shading parameters.
    pub fn new(width: u32, height: u32) -> Self {
        ForwardNode {
            size: [width, height],
            params: ForwardParams::default(),
            prepared: None,
        }
    }
    fn ao(&self) -> bool {
        self.params.ao_strength > 0.0
    }
    fn uniform(&self) -> [f32; 8] {
        let p = &self.params;
        [
            p.specular_power,
            p.normal_offset,
            p.ambient,
            0.0,
            p.ao_strength,
            p.ao_bend,
            p.skylight_offset,
            p.skylight_samples as f32,
        ]
    }
}

impl Node for ForwardNode {
    fn label(&self) -> &str {
        "forward"
    }
    fn technique(&self) -> &str {
        if self.params.blend {
            "forward, one volume sample per pixel, transparency blended"
        } else {
            "forward, one volume sample per pixel, all opaque"
        }
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::{BufferUsages as B, TextureUsages as T};
        d.read(VERTICES, B::VERTEX)
            .read(INDICES, B::INDEX)
            .read(DRAW, B::INDIRECT)
            .read(OBJECTS, B::STORAGE)
            .read(FRAME, B::UNIFORM)
            .read(PLACEMENT, B::UNIFORM)
            .read_texture(SH0, T::TEXTURE_BINDING, LIGHT_VOLUME)
            .read_texture(SH1, T::TEXTURE_BINDING, LIGHT_VOLUME);
        if self.ao() {
            // R32F, or RGBA16F where R32F cannot be filtered
            // the AO's taps sample levels 0, 0, 1 and 2
            d.read_texture(
                PYRAMID,
                T::TEXTURE_BINDING,
                TextureNeeds::dimension(D3).with_min_mips(voxlight_pyramid::LEVELS),
            );
        }
        if self.params.skylight {
            d.read_texture(SKYLIGHT, T::TEXTURE_BINDING, LIGHT_VOLUME);
        }
        let [w, h] = self.size;
        d.write(
            HDR,
            TextureDesc::d2(
                w,
                h,
                wgpu::TextureFormat::Rgba16Float,
                T::RENDER_ATTACHMENT | T::TEXTURE_BINDING,
            ),
        );
        d.write(
            DEPTH,
            TextureDesc::d2(
                w,
                h,
                wgpu::TextureFormat::Depth32Float,
                T::RENDER_ATTACHMENT,
            ),
        );
        d.write(
            VELOCITY,
            TextureDesc::d2(
                w,
                h,
                wgpu::TextureFormat::Rgba16Float,
                T::RENDER_ATTACHMENT | T::TEXTURE_BINDING,
            ),
        );
        for (slot, format) in [
            (TRANSPARENT, wgpu::TextureFormat::Rgba16Float),
            (TRANSPARENT_DISTANCE, DISTANCE_FORMAT),
            (TRANSPARENT_VELOCITY, wgpu::TextureFormat::Rgba16Float),
        ] {
            d.write(
                slot,
                TextureDesc::d2(w, h, format, T::RENDER_ATTACHMENT | T::TEXTURE_BINDING),
            );
        }
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let device = ctx.device;
        let src = forward_source(self.ao(), self.params.skylight);
        let module = create_shader(device, "forward", "forward.wgsl", &src)?;
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("forward params"),
            contents: bytemuck::cast_slice(&self.uniform()),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("light volume"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        // with blending off, one opaque draw of every object
        let draws: &[(bool, SceneDraw)] = if self.params.blend {
            &[(false, SceneDraw::Opaque), (true, SceneDraw::Transparent)]
        } else {
            &[(false, SceneDraw::All)]
        };
        let mut passes = Vec::with_capacity(draws.len());
        for &(transparent, draw) in draws {
            let pipeline = forward_pipeline(device, &module, transparent);
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("forward"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &voxlight_graph::layout::entries([
                    ctx.res.buffer(FRAME)?.as_entire_binding(),
                    ctx.res.buffer(PLACEMENT)?.as_entire_binding(),
                    ctx.res.buffer(OBJECTS)?.as_entire_binding(),
                    wgpu::BindingResource::TextureView(ctx.res.view(SH0)?),
                    wgpu::BindingResource::TextureView(ctx.res.view(SH1)?),
                    wgpu::BindingResource::Sampler(&sampler),
                    uniform.as_entire_binding(),
                ]),
            });
            let mut entries = Vec::new();
            let mut entry = |binding, resource| {
                entries.push(wgpu::BindGroupEntry { binding, resource });
            };
            if self.ao() {
                entry(
                    0,
                    wgpu::BindingResource::TextureView(ctx.res.view(PYRAMID)?),
                );
                entry(1, wgpu::BindingResource::Sampler(&sampler));
            }
            if self.params.skylight {
                entry(
                    2,
                    wgpu::BindingResource::TextureView(ctx.res.view(SKYLIGHT)?),
                );
                entry(3, wgpu::BindingResource::Sampler(&sampler));
            }
            let ao_group = (!entries.is_empty()).then(|| {
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("forward ao and skylight"),
                    layout: &pipeline.get_bind_group_layout(1),
                    entries: &entries,
                })
            });
            passes.push(ForwardPipeline {
                pipeline,
                bind_group,
                ao_group,
                draw,
            });
        }
        let depth_view = ctx.res.view(DEPTH)?.clone();
        self.prepared = Some(Prepared {
            passes,
            uniform,
            depth_view,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let u = self.uniform();
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared {
                node: "forward".into(),
            });
        };
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::cast_slice(&u));
        let colour = |view, clear| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(clear),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        let draw = |pass: &mut wgpu::RenderPass<'_>, f: &ForwardPipeline| {
            pass.set_pipeline(&f.pipeline);
            pass.set_bind_group(0, &f.bind_group, &[]);
            if let Some(g) = &f.ao_group {
                pass.set_bind_group(1, g, &[]);
            }
            draw_scene(pass, &ctx.res, f.draw)
        };
        // the opaque surfaces (with blending off, every surface)
        let ts = ctx.render_timestamps();
        let mut pass = ctx.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("forward"),
            color_attachments: &[
                colour(ctx.res.view(HDR)?, wgpu::Color::BLACK),
                colour(ctx.res.view(VELOCITY)?, wgpu::Color::TRANSPARENT),
            ],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &p.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        draw(&mut pass, &p.passes[0])?;
        drop(pass);
        // the transparent ones, back to front, on their own (nothing: all let through),
        // depth-tested against the opaque surfaces
        let ts = ctx.render_timestamps();
        let mut pass = ctx.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("forward transparent"),
            color_attachments: &[
                colour(ctx.res.view(TRANSPARENT)?, wgpu::Color::BLACK),
                colour(
                    ctx.res.view(TRANSPARENT_DISTANCE)?,
                    wgpu::Color::TRANSPARENT,
                ),
                colour(
                    ctx.res.view(TRANSPARENT_VELOCITY)?,
                    wgpu::Color::TRANSPARENT,
                ),
            ],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &p.depth_view,
                depth_ops: None,
                stencil_ops: None,
            }),
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if let Some(f) = p.passes.get(1) {
            draw(&mut pass, f)?;
        }
        Ok(())
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "forward", key, value)
    }
}
