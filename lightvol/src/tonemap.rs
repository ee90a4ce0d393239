//! The tonemap node: HDR -> sRGB output.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Size, Slot,
    TextureDesc, TextureSlot,
};

use crate::forward::HDR;
use crate::fullscreen::{pass, pipeline};

/// The tonemapped frame, RGBA8 sRGB.
pub const LDR: TextureSlot = Slot::new("ldr");

/// Parameters of the tonemap node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TonemapParams {
    /// Exposure multiplier applied before the curve.
    pub exposure: f32,
}

impl Default for TonemapParams {
    fn default() -> Self {
        TonemapParams { exposure: 1.0 }
    }
}

impl Params for TonemapParams {
    fn validate(&self) -> Result<(), String> {
        if !(self.exposure > 0.0 && self.exposure <= 1e6) {
            return Err("exposure must be in (0, 1e6]".into());
        }
        Ok(())
    }
}

/// The same curve on the CPU (linear in, display-referred linear out, before sRGB encoding).
pub fn tonemap_cpu(c: [f32; 3], exposure: f32) -> [f32; 3] {
    c.map(|x| {
        // clamped far above where the curve reaches 1 (x = 7.24): no inf / inf
        // NaN maps to 0 as on the GPU (`max`), which clamp would keep as NaN
        #[allow(clippy::manual_clamp)]
        let x = (x * exposure).max(0.0).min(1e4);
        ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
    })
}

/// Tonemaps an HDR slot ([`HDR`] unless built with [`TonemapNode::reading`]) into
/// [`LDR`].
pub struct TonemapNode {
    input: TextureSlot,
    params: TonemapParams,
    prepared: Option<(wgpu::RenderPipeline, wgpu::BindGroup, wgpu::Buffer)>,
}

impl Default for TonemapNode {
    fn default() -> Self {
        Self::reading(HDR)
    }
}

impl TonemapNode {
    /// Tonemaps [`HDR`], with default exposure.
    pub fn new() -> Self {
        Self::default()
    }

    /// Tonemaps `input` (an RGBA16F texture, e.g. the fog node's output).
    pub fn reading(input: TextureSlot) -> Self {
        TonemapNode {
            input,
            params: TonemapParams::default(),
            prepared: None,
        }
    }

    /// The HDR slot it reads.
    pub fn input(&self) -> TextureSlot {
        self.input
    }
}

impl Node for TonemapNode {
    fn label(&self) -> &str {
        "tonemap"
    }
    fn technique(&self) -> &str {
        "filmic (ACES fit)"
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::TextureUsages as T;
        d.read_texture(self.input, T::TEXTURE_BINDING, crate::HDR_TARGET);
        d.write(
            LDR,
            TextureDesc {
                size: Size::Relative {
                    of: self.input.name(),
                    scale: [1.0; 3],
                },
                format: wgpu::TextureFormat::Rgba8UnormSrgb,
                dimension: wgpu::TextureDimension::D2,
                mip_level_count: 1,
                usage: T::RENDER_ATTACHMENT,
                mips_as_read: false,
            },
        );
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let device = ctx.device;
        let module = create_shader(device, "tonemap", "tonemap.wgsl", crate::TONEMAP_WGSL)?;
        let pipeline = pipeline(
            device,
            &module,
            "fs_main",
            wgpu::TextureFormat::Rgba8UnormSrgb,
        );
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("tonemap params"),
            contents: bytemuck::cast_slice(&[self.params.exposure, 0.0, 0.0, 0.0]),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tonemap"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &voxlight_graph::layout::entries([
                wgpu::BindingResource::TextureView(ctx.res.view(self.input)?),
                uniform.as_entire_binding(),
            ]),
        });
        self.prepared = Some((pipeline, bg, uniform));
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some((pipeline, bg, uniform)) = &self.prepared else {
            return Err(GraphError::NotPrepared {
                node: "tonemap".into(),
            });
        };
        ctx.queue.write_buffer(
            uniform,
            0,
            bytemuck::cast_slice(&[self.params.exposure, 0.0, 0.0, 0.0]),
        );
        pass(ctx, "tonemap", LDR, pipeline, bg)
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "tonemap", key, value)
    }
}
