//! The single-scattering node: eye rays marched through the SH0 volume at low
//! resolution, blurred, and composited over the shaded frame (talk: "Single
//! scattering ... probably the most defining thing of the LBP2 atmosphere/look").

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Slot, TextureDesc,
    TextureNeeds, TextureSlot,
};
use voxlight_scene::Scene;
use voxlight_voxel::slots::{FRAME, PLACEMENT};

use crate::forward::{DEPTH, HDR, TRANSPARENT, TRANSPARENT_DISTANCE};
use crate::fullscreen::{pass, pipeline};
use crate::splat::{SH0, SH1};
use crate::{HDR_TARGET, LIGHT_VOLUME};

/// The shaded frame seen through the fog: linear HDR, RGBA16F, the size of [`HDR`].
pub const FOGGED: TextureSlot = Slot::new("hdr_fog");
/// The fogged frame's front layer, for the nodes that treat it apart from the surface
/// behind it (the depth of field's and the motion blur's two layers): the forward pass's transparent layers
/// as [`FOGGED`] lays them over the surface (premultiplied colour, dimmed by the fog
/// and with the light scattered in front of them, in RGB; in alpha what they let
/// through), RGBA16F, the size of [`HDR`]. `FOGGED = HDR_BEHIND * a + rgb`.
pub const HDR_FRONT: TextureSlot = Slot::new("hdr_front");
/// The opaque surface seen through the fog without the transparent layers over it
/// (RGBA16F, the size of [`HDR`]): [`FOGGED`] where no transparent surface is.
pub const HDR_BEHIND: TextureSlot = Slot::new("hdr_behind");
/// The in-scattered light at the march resolution (blurred), RGBA16F.
pub const SCATTER: TextureSlot = Slot::new("scatter");
/// The blur's intermediate (after the horizontal pass).
pub const SCATTER_BLUR: TextureSlot = Slot::new("scatter_blur");

/// Parameters of the fog node (`--set fog.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FogParams {
    /// The talk's "foginess" slider: scales the scene's `fog_density` (extinction per
    /// world unit). At 0 the pass only composites the transparent layers (a copy
    /// where there are none).
    pub foginess: f32,
    /// Rows of the march (the talk: 160p); the width follows the output's aspect
    /// ratio. Never more than the output's rows.
    pub height: u32,
    /// Samples per eye ray, spread evenly between the eye (or where the ray enters
    /// the light volume) and the z buffer (or where it leaves).
    pub steps: u32,
    /// Standard deviation of the separable gaussian blur, in march pixels (0: none).
    pub blur_sigma: f32,
}

impl Default for FogParams {
    fn default() -> Self {
        FogParams {
            foginess: 1.0,
            height: 160,
            steps: 32,
            blur_sigma: 1.0,
        }
    }
}

impl Params for FogParams {
    fn validate(&self) -> Result<(), String> {
        if !(self.foginess >= 0.0 && self.foginess <= 1e3) {
            return Err("foginess must be in [0, 1000]".into());
        }
        if !(1..=4320).contains(&self.height) {
            return Err("height must be in 1..=4320".into());
        }
        if !(1..=1024).contains(&self.steps) {
            return Err("steps must be in 1..=1024".into());
        }
        if !(self.blur_sigma >= 0.0 && self.blur_sigma <= 4.0) {
            return Err("blur_sigma must be in [0, 4] (the kernel reaches 3 sigma)".into());
        }
        Ok(())
    }
}

impl FogParams {
    /// The march resolution for an output of `size`.
    pub fn march_size(&self, size: [u32; 2]) -> [u32; 2] {
        let [w, h] = size.map(|v| v.max(1));
        let lo = self.height.min(h).max(1);
        let lw = ((w as u64 * lo as u64 + h as u64 / 2) / h as u64) as u32;
        [lw.clamp(1, w), lo]
    }
}

struct Prepared {
    march: wgpu::RenderPipeline,
    blur_x: wgpu::RenderPipeline,
    blur_y: wgpu::RenderPipeline,
    composite: wgpu::RenderPipeline,
    march_bg: wgpu::BindGroup,
    blur_x_bg: wgpu::BindGroup,
    blur_y_bg: wgpu::BindGroup,
    composite_bg: wgpu::BindGroup,
    uniform: wgpu::Buffer,
}

/// Adds single-scattered light from the SH0/SH1 volumes to [`HDR`], into [`FOGGED`].
///
/// The medium is homogeneous, of extinction `fog_density * foginess`, albedo 1 and
/// isotropic phase `1 / 4π`, and the light reaching a point of it is
/// `SH0.rgb * SH1.w` (for one light `colour * falloff² * visibility` at the voxel
/// centres, what the forward pass shades with). Four passes: the march at `height` rows, each
/// pixel of a 2x2 block offsetting its samples by a different quarter step; a
/// horizontal and a vertical gaussian blur; and, at the output resolution,
/// `hdr * exp(-sigma t) + scattered` with `t` from the z buffer. The composite then
/// lays the forward pass's transparent layers ([`TRANSPARENT`],
/// [`TRANSPARENT_DISTANCE`]) over it, dimmed to their mean distance, with the light
/// scattered in front of them (the march's, times the fraction of its extinction
/// integral before that distance). With no fog (density or foginess 0) only the
/// composite runs: [`HDR`] with the transparent layers over it, and a copy of
/// [`HDR`] where there are none. Light outside the volume does not scatter. For a scene
/// with transparent objects the same pass writes the two layers it composites apart,
/// [`HDR_FRONT`] and [`HDR_BEHIND`] (for other scenes they are not written).
pub struct FogNode {
    size: [u32; 2],
    /// The scene's `fog_density`. The shader reads it from the `frame` uniform
    /// (`sky.w`); the node keeps it only to skip the march when there is no fog.
    density: f32,
    /// The scene has transparent objects: the composite also writes the layers.
    layers: bool,
    params: FogParams,
    prepared: Option<Prepared>,
}

impl FogNode {
    /// For `scene` (its `fog_density`) rendered at `width` x `height`: the scene the
    /// `scene` node uploads (the shader takes the density from the `frame` uniform;
    /// this one only decides whether the march runs), and the forward pass's size
    /// (its targets are read at that size, or `plan` refuses the graph with a
    /// `SizeMismatch`).
    pub fn new(scene: &Scene, width: u32, height: u32) -> Self {
        FogNode {
            size: [width, height],
            density: scene.fog_density,
            layers: scene.has_transparency(),
            params: FogParams::default(),
            prepared: None,
        }
    }

    /// The composite's targets: the frame, and for a scene with transparent objects
    /// its two layers.
    fn outputs(&self) -> &'static [TextureSlot] {
        if self.layers {
            &[FOGGED, HDR_FRONT, HDR_BEHIND]
        } else {
            &[FOGGED]
        }
    }

    fn active(&self) -> bool {
        self.density * self.params.foginess > 0.0
    }

    fn uniform(&self) -> [f32; 8] {
        let lo = self.params.march_size(self.size);
        let p = &self.params;
        [
            p.foginess,
            p.steps as f32,
            p.blur_sigma,
            0.0,
            lo[0] as f32,
            lo[1] as f32,
            0.0,
            0.0,
        ]
    }
}

fn bind_group(
    device: &wgpu::Device,
    label: &str,
    pipeline: &wgpu::RenderPipeline,
    entries: &[(u32, wgpu::BindingResource)],
) -> wgpu::BindGroup {
    crate::fullscreen::bind_group(device, &pipeline.get_bind_group_layout(0), label, entries)
}

impl Node for FogNode {
    fn label(&self) -> &str {
        "fog"
    }
    fn technique(&self) -> &str {
        "single scattering, raymarched through SH0 at low resolution"
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::TextureUsages as T;
        // the composite reads the forward pass's targets pixel for pixel, and the
        // march's size follows the output's aspect: all at the node's size
        let at = [self.size[0], self.size[1], 1];
        d.read(FRAME, wgpu::BufferUsages::UNIFORM)
            .read(PLACEMENT, wgpu::BufferUsages::UNIFORM)
            .read_texture(HDR, T::TEXTURE_BINDING, HDR_TARGET.with_size(at))
            .read_texture(
                DEPTH,
                T::TEXTURE_BINDING,
                TextureNeeds::d2(wgpu::TextureFormat::Depth32Float).with_size(at),
            )
            .read_texture(TRANSPARENT, T::TEXTURE_BINDING, HDR_TARGET.with_size(at))
            .read_texture(
                TRANSPARENT_DISTANCE,
                T::TEXTURE_BINDING,
                TextureNeeds::d2(crate::forward::DISTANCE_FORMAT).with_size(at),
            )
            .read_texture(SH0, T::TEXTURE_BINDING, LIGHT_VOLUME)
            .read_texture(SH1, T::TEXTURE_BINDING, LIGHT_VOLUME);
        let lo = self.params.march_size(self.size);
        let low = T::RENDER_ATTACHMENT | T::TEXTURE_BINDING;
        let f = wgpu::TextureFormat::Rgba16Float;
        d.write(SCATTER, TextureDesc::d2(lo[0], lo[1], f, low));
        d.write(SCATTER_BLUR, TextureDesc::d2(lo[0], lo[1], f, low));
        for slot in self.outputs() {
            d.write(*slot, crate::fullscreen::same_size(HDR, f));
        }
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let device = ctx.device;
        let src = voxlight_voxel::with_common(crate::FOG_WGSL);
        let module = create_shader(device, "fog", "fog.wgsl", &src)?;
        let hdr = wgpu::TextureFormat::Rgba16Float;
        let march = pipeline(device, &module, "fs_march", hdr);
        let blur_x = pipeline(device, &module, "fs_blur_x", hdr);
        let blur_y = pipeline(device, &module, "fs_blur_y", hdr);
        let composite = if self.layers {
            crate::fullscreen::pipeline_targets(device, &module, "fs_composite", &[hdr; 3])
        } else {
            pipeline(device, &module, "fs_composite_frame", hdr)
        };
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("fog params"),
            contents: bytemuck::cast_slice(&self.uniform()),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("fog"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        use wgpu::BindingResource as R;
        let r = &ctx.res;
        let (frame, placement) = (r.buffer(FRAME)?, r.buffer(PLACEMENT)?);
        let (depth, scatter, blur) = (r.view(DEPTH)?, r.view(SCATTER)?, r.view(SCATTER_BLUR)?);
        let march_bg = bind_group(
            device,
            "fog march",
            &march,
            &[
                (0, frame.as_entire_binding()),
                (1, placement.as_entire_binding()),
                (2, R::TextureView(depth)),
                (3, R::TextureView(r.view(SH0)?)),
                (4, R::TextureView(r.view(SH1)?)),
                (5, R::Sampler(&sampler)),
                (6, uniform.as_entire_binding()),
            ],
        );
        let blur_bg = |label: &str, p: &wgpu::RenderPipeline, src: &wgpu::TextureView| {
            bind_group(
                device,
                label,
                p,
                &[(6, uniform.as_entire_binding()), (7, R::TextureView(src))],
            )
        };
        let blur_x_bg = blur_bg("fog blur x", &blur_x, scatter);
        let blur_y_bg = blur_bg("fog blur y", &blur_y, blur);
        let composite_bg = bind_group(
            device,
            "fog composite",
            &composite,
            &[
                (0, frame.as_entire_binding()),
                (2, R::TextureView(depth)),
                (5, R::Sampler(&sampler)),
                (6, uniform.as_entire_binding()),
                (1, placement.as_entire_binding()),
                (8, R::TextureView(r.view(HDR)?)),
                (9, R::TextureView(scatter)),
                (10, R::TextureView(r.view(TRANSPARENT)?)),
                (11, R::TextureView(r.view(TRANSPARENT_DISTANCE)?)),
            ],
        );
        self.prepared = Some(Prepared {
            march,
            blur_x,
            blur_y,
            composite,
            march_bg,
            blur_x_bg,
            blur_y_bg,
            composite_bg,
            uniform,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let u = self.uniform();
        let active = self.active();
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared { node: "fog".into() });
        };
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::cast_slice(&u));
        if active {
            pass(ctx, "fog march", SCATTER, &p.march, &p.march_bg)?;
            pass(ctx, "fog blur x", SCATTER_BLUR, &p.blur_x, &p.blur_x_bg)?;
            pass(ctx, "fog blur y", SCATTER, &p.blur_y, &p.blur_y_bg)?;
        }
        crate::fullscreen::pass_targets(
            ctx,
            "fog composite",
            self.outputs(),
            &p.composite,
            &p.composite_bg,
        )
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "fog", key, value)
    }
}
