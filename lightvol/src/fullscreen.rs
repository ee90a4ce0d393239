//! Full-screen passes: one triangle covering the target, shaded by a fragment entry
//! point (the tonemap and fog nodes). The vertex entry point is `vs_main` of the same
//! module, which emits the triangle from `vertex_index` alone.

use voxlight_graph::wgpu;
use voxlight_graph::{GraphError, RecordCtx, TextureSlot};

/// A full-screen pipeline for fragment entry point `entry` of `module`, writing one
/// target of `format`, with the layout derived from the shader.
pub(crate) fn pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    entry: &str,
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    pipeline_targets(device, module, entry, &[format])
}

/// [`pipeline`] writing one target of each of `formats`, in order (its
/// `@location`s).
pub(crate) fn pipeline_targets(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    entry: &str,
    formats: &[wgpu::TextureFormat],
) -> wgpu::RenderPipeline {
    pipeline_with(device, module, entry, formats, &[])
}

/// [`pipeline_targets`] with the shader's `override` constants set to `constants`
/// (name, value).
pub(crate) fn pipeline_with(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    entry: &str,
    formats: &[wgpu::TextureFormat],
    constants: &[(&str, f64)],
) -> wgpu::RenderPipeline {
    let targets: Vec<Option<wgpu::ColorTargetState>> = formats
        .iter()
        .map(|&format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        })
        .collect();
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(entry),
        layout: None,
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants,
                ..Default::default()
            },
            targets: &targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// Records one timed full-screen pass of `pipeline` with bind group 0 `bg` into the
/// texture in slot `target`.
pub(crate) fn pass(
    ctx: &mut RecordCtx,
    label: &str,
    target: TextureSlot,
    pipeline: &wgpu::RenderPipeline,
    bg: &wgpu::BindGroup,
) -> Result<(), GraphError> {
    let ts = ctx.render_timestamps();
    let view = ctx.res.view(target)?;
    draw(ctx.encoder, ts, label, &[view], pipeline, bg);
    Ok(())
}

/// [`pass`] into the textures of `targets`, one for each of the pipeline's
/// `@location`s.
pub(crate) fn pass_targets(
    ctx: &mut RecordCtx,
    label: &str,
    targets: &[TextureSlot],
    pipeline: &wgpu::RenderPipeline,
    bg: &wgpu::BindGroup,
) -> Result<(), GraphError> {
    let ts = ctx.render_timestamps();
    let views = targets
        .iter()
        .map(|t| ctx.res.view(*t))
        .collect::<Result<Vec<_>, _>>()?;
    draw(ctx.encoder, ts, label, &views, pipeline, bg);
    Ok(())
}

/// [`pass`] into `view`, a texture of the node's own.
pub(crate) fn pass_into(
    ctx: &mut RecordCtx,
    label: &str,
    view: &wgpu::TextureView,
    pipeline: &wgpu::RenderPipeline,
    bg: &wgpu::BindGroup,
) {
    let ts = ctx.render_timestamps();
    draw(ctx.encoder, ts, label, &[view], pipeline, bg)
}

/// [`pass_into`] several textures of the node's own, one for each of the pipeline's
/// `@location`s.
pub(crate) fn pass_into_targets(
    ctx: &mut RecordCtx,
    label: &str,
    views: &[&wgpu::TextureView],
    pipeline: &wgpu::RenderPipeline,
    bg: &wgpu::BindGroup,
) {
    let ts = ctx.render_timestamps();
    draw(ctx.encoder, ts, label, views, pipeline, bg)
}

fn draw(
    encoder: &mut wgpu::CommandEncoder,
    ts: Option<wgpu::RenderPassTimestampWrites>,
    label: &str,
    views: &[&wgpu::TextureView],
    pipeline: &wgpu::RenderPipeline,
    bg: &wgpu::BindGroup,
) {
    let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = views
        .iter()
        .map(|view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })
        })
        .collect();
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &attachments,
        depth_stencil_attachment: None,
        timestamp_writes: ts,
        occlusion_query_set: None,
        multiview_mask: None,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, bg, &[]);
    pass.draw(0..3, 0..1);
}

/// A bind group of `layout` from `(binding, resource)` pairs.
pub(crate) fn bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    label: &str,
    entries: &[(u32, wgpu::BindingResource)],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = entries
        .iter()
        .map(|(binding, resource)| wgpu::BindGroupEntry {
            binding: *binding,
            resource: resource.clone(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A 2D target of `format` the size of slot `input`, rendered into and sampled (the
/// output of a full-screen pass over `input`).
pub(crate) fn same_size(
    input: TextureSlot,
    format: wgpu::TextureFormat,
) -> voxlight_graph::TextureDesc {
    voxlight_graph::TextureDesc {
        size: voxlight_graph::Size::Relative {
            of: input.name(),
            scale: [1.0; 3],
        },
        format,
        dimension: wgpu::TextureDimension::D2,
        mip_level_count: 1,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        mips_as_read: false,
    }
}

/// A texture of the node's own, `size` pixels of `format`, rendered into and sampled
/// (the tile maxima of the depth of field and the motion blur, the bloom's buffers).
pub(crate) fn own_target(
    device: &wgpu::Device,
    label: &str,
    size: [u32; 2],
    format: wgpu::TextureFormat,
) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

/// The size of the textures in `slots`, which a node named `node` reads at the same
/// pixels: an error naming the first two that differ.
pub(crate) fn one_size(
    ctx: &voxlight_graph::PrepareCtx,
    node: &str,
    slots: &[TextureSlot],
) -> Result<[u32; 2], GraphError> {
    let mut first: Option<(TextureSlot, [u32; 2])> = None;
    for &slot in slots {
        let t = ctx.res.texture(slot)?;
        let size = [t.width(), t.height()];
        match first {
            None => first = Some((slot, size)),
            Some((a, sa)) if sa != size => {
                return Err(GraphError::Pipeline {
                    node: node.into(),
                    message: format!(
                        "reads `{}` ({}x{}) and `{}` ({}x{}) at the same pixels: they must be one size",
                        a.name(),
                        sa[0],
                        sa[1],
                        slot.name(),
                        size[0],
                        size[1]
                    ),
                });
            }
            Some(_) => {}
        }
    }
    Ok(first.map_or([0, 0], |(_, s)| s))
}

/// The distance along the view axis of depth-buffer value `d` (glam's
/// `perspective_rh`, depth in [0, 1]) between clip planes `near` and `far`: `f n / (f
/// - d (f - n))`, without the product `f n` (past f32's range for a scene 1e19 away).
pub(crate) fn view_depth(near: f32, far: f32, d: f32) -> f32 {
    near / (1.0 - d * (1.0 - near / far))
}

/// The distance along the view axis of a point `distance` from the eye on the ray
/// through the centre of pixel `p` of an output of `size` pixels, for a camera of
/// vertical `tan(fov / 2)` `tan_half` and width over height `aspect`.
pub(crate) fn axis_depth(
    distance: f32,
    p: [u32; 2],
    size: [u32; 2],
    tan_half: f32,
    aspect: f32,
) -> f32 {
    let s = [
        ((p[0] as f32 + 0.5) / size[0] as f32 * 2.0 - 1.0) * tan_half * aspect,
        (1.0 - (p[1] as f32 + 0.5) / size[1] as f32 * 2.0) * tan_half,
    ];
    distance / (1.0 + s[0] * s[0] + s[1] * s[1]).sqrt()
}

/// The range check of a gather's parameters (the depth of field's and the motion
/// blur's): `max_radius` in [1, 64] pixels, `samples` in `1..=max_samples`, `layers`
/// 1 or 2.
pub(crate) fn check_gather(
    max_radius: f32,
    samples: u32,
    max_samples: u32,
    layers: u32,
) -> Result<(), String> {
    if !(1..=2).contains(&layers) {
        return Err("layers must be 1 or 2".into());
    }
    if !(1.0..=64.0).contains(&max_radius) {
        return Err("max_radius must be in [1, 64] pixels".into());
    }
    if !(1..=max_samples).contains(&samples) {
        return Err(format!("samples must be in 1..={max_samples}"));
    }
    Ok(())
}
