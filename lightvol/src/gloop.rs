//! The `gloop` node: FLIP water drawn as a liquid surface.
//!
//! The talk runs "a 2nd version of the fluid sim in 'water' mode" and draws its
//! gloop and water particles unlike its gas: "render normals & unlit color to 1/2 res
//! RTs", then "careful thresholding of alpha channel to give art-directed balance of
//! soft/hard edge & rim light". Here, in two passes:
//!
//! 1. **splat**, at `resolution_scale` of the frame: each particle is a square facing
//!    the eye, `radius_scale` times its sprite's radius, over which a sphere's normal
//!    `x right + y up + sqrt(1 - r^2) to_eye` and the particle's albedo are added into
//!    [`GLOOP_SURFACE`] and [`GLOOP_COLOUR`], each weighted by `(1 - r^2)^2`, with the
//!    summed weight and the weighted distance of the sphere's front from the eye.
//!    Fragments whose sphere point lies behind the opaque surface are dropped.
//! 2. **composite** into [`HDR_GLOOP`]: the layer upsampled bilinearly; the coverage is
//!    the summed weight through a smoothstep about `threshold`, `softness` wide
//!    ([`gloop_coverage`]: 0 gives a hard edge, more a softer one), and the surface
//!    there, at the weights' mean distance along the eye ray with the blended normal
//!    and albedo, is lit as the forward pass lights a surface (one trilinear sample of
//!    SH0/SH1: diffuse, sky ambient, the specular lobe), plus a rim light, `rim * (1 -
//!    n.v)^rim_power` times the light reaching the point.
//!
//! The water is not fogged, nor smeared by the motion blur apart from the surface it
//! covers. With no particles (the default) the composite is an exact copy. What the
//! summed screen-space kernels approximate is the iso-surface of the same kernels
//! summed in 3D ([`gloop_field`]), which the tests ray-march for the coverage's ground
//! truth.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Size, Slot,
    TextureDesc, TextureNeeds, TextureSlot,
};
use voxlight_scene::Scene;
use voxlight_voxel::slots::{FRAME, PLACEMENT};

use crate::forward::DEPTH;
use crate::particles::{sort_front_to_back, validate_sprites, Sprite, SpriteError, SpriteGpu};
use crate::splat::{SH0, SH1};
use crate::LIGHT_VOLUME;

/// The splat's normals (RGBA16F, `resolution_scale` of the frame): xyz the summed
/// weighted world normal, w the summed weight.
pub const GLOOP_SURFACE: TextureSlot = Slot::new("gloop_surface");
/// The splat's unlit colour (RGBA16F, the layer's size): rgb the summed weighted
/// albedo, a the summed weighted distance from the eye over the farthest splat's
/// (the distance from the eye to its centre plus its radius, at least 1).
pub const GLOOP_COLOUR: TextureSlot = Slot::new("gloop_colour");
/// The frame with the water's surface laid over it (RGBA16F, the input's size).
pub const HDR_GLOOP: TextureSlot = Slot::new("hdr_gloop");

/// The shader's body (needs the common WGSL and [`crate::SPRITE_WGSL`] before it;
/// [`gloop_source`] assembles them).
pub const GLOOP_WGSL: &str = include_str!("shaders/gloop.wgsl");

/// The gloop shader as the node compiles it: the common WGSL, the sprite's struct and
/// the body.
pub fn gloop_source() -> String {
    voxlight_voxel::with_common(&format!("{}\n{GLOOP_WGSL}", crate::particles::SPRITE_WGSL))
}

/// Parameters of the gloop node (`--set gloop.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GloopParams {
    /// The layer's size as a fraction of the frame's (talk: "1/2 res RTs"). Default
    /// 0.5; (0, 1].
    pub resolution_scale: f32,
    /// Each splat's radius over its particle's sprite radius: the kernels must overlap
    /// for the particles to merge into one surface. Default 1.6; [0.1, 8].
    pub radius_scale: f32,
    /// The summed weight at which the coverage is one half (one splat alone covers a
    /// disk of `sqrt(1 - sqrt(threshold))` of its radius). Default 0.5; (0, 16].
    pub threshold: f32,
    /// Half the width of the smoothstep about the threshold (talk: "careful
    /// thresholding of alpha channel to give art-directed balance of soft/hard
    /// edge"): 0 gives a hard edge. Default 0.2; [0, 16].
    pub softness: f32,
    /// Strength of the rim light. Default 0.6; [0, 100].
    pub rim: f32,
    /// Power of the rim light's `(1 - n.v)`. Default 3; [0.1, 64].
    pub rim_power: f32,
    /// The specular lobe's power (the forward pass's 22). Default 22; [1, 1024].
    pub specular_power: f32,
    /// Scale of the sky ambient on the surface, as `forward.ambient`. Default 1;
    /// [0, 1000].
    pub ambient: f32,
}

impl Default for GloopParams {
    fn default() -> Self {
        GloopParams {
            resolution_scale: 0.5,
            radius_scale: 1.6,
            threshold: 0.5,
            softness: 0.2,
            rim: 0.6,
            rim_power: 3.0,
            specular_power: 22.0,
            ambient: 1.0,
        }
    }
}

impl Params for GloopParams {
    fn validate(&self) -> Result<(), String> {
        let check = |name: &str, v: f32, lo: f32, hi: f32, open_lo: bool| {
            let ok = if open_lo { v > lo } else { v >= lo } && v <= hi;
            if ok {
                Ok(())
            } else {
                let l = if open_lo { "(" } else { "[" };
                Err(format!("{name} must be in {l}{lo}, {hi}]"))
            }
        };
        check("resolution_scale", self.resolution_scale, 0.0, 1.0, true)?;
        check("radius_scale", self.radius_scale, 0.1, 8.0, false)?;
        check("threshold", self.threshold, 0.0, 16.0, true)?;
        check("softness", self.softness, 0.0, 16.0, false)?;
        check("rim", self.rim, 0.0, 100.0, false)?;
        check("rim_power", self.rim_power, 0.1, 64.0, false)?;
        check("specular_power", self.specular_power, 1.0, 1024.0, false)?;
        check("ambient", self.ambient, 0.0, 1000.0, false)
    }
}

/// The coverage of a summed weight `w` (the shader's `coverage`): a smoothstep from
/// `threshold - softness` (at least 0, so no water covers nothing) to `threshold +
/// softness`, a step at the threshold for no softness.
pub fn gloop_coverage(w: f32, params: &GloopParams) -> f32 {
    let (lo, hi) = (
        (params.threshold - params.softness).max(0.0),
        params.threshold + params.softness,
    );
    if hi <= lo {
        return if w >= params.threshold { 1.0 } else { 0.0 };
    }
    let t = ((w - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The splat's kernel at `r2`, the squared distance from its centre in its radii:
/// `(1 - r^2)^2` inside, 0 outside.
pub fn gloop_kernel(r2: f32) -> f32 {
    if r2 >= 1.0 {
        0.0
    } else {
        (1.0 - r2) * (1.0 - r2)
    }
}

/// The basis of the plane through `c` facing `eye` that a splat's square lies in
/// (right, up; the shader's `basis`).
pub fn gloop_basis(c: glam::Vec3, eye: glam::Vec3) -> (glam::Vec3, glam::Vec3) {
    let f = (eye - c).normalize();
    let hint = if f.y.abs() > 0.999 {
        glam::Vec3::X
    } else {
        glam::Vec3::Y
    };
    let right = hint.cross(f).normalize();
    (right, f.cross(right))
}

/// The 3D field the splats approximate: the kernels of `sprites` (each `radius_scale`
/// times its radius) summed at world point `p`. Its iso-surface at `threshold` is the
/// water's surface in world space.
pub fn gloop_field(sprites: &[Sprite], radius_scale: f32, p: glam::Vec3) -> f32 {
    sprites
        .iter()
        .map(|s| {
            let r = s.radius * radius_scale;
            gloop_kernel(glam::Vec3::from(s.position).distance_squared(p) / (r * r))
        })
        .sum()
}

/// Lays FLIP water over an HDR slot (RGBA16F; the fog node's output in the standard
/// frame) as a lit liquid surface into [`HDR_GLOOP`]. Labelled `gloop`.
pub struct GloopNode {
    input: TextureSlot,
    eye: [f32; 3],
    sprites: Vec<Sprite>,
    params: GloopParams,
    prepared: Option<Prepared>,
}

struct Prepared {
    splat: Option<(wgpu::RenderPipeline, wgpu::BindGroup)>,
    composite: (wgpu::RenderPipeline, wgpu::BindGroup),
    uniform: wgpu::Buffer,
    count: u32,
}

impl GloopNode {
    /// No water (the composite is then an exact copy of `input`), seen from `scene`'s
    /// camera.
    pub fn reading(scene: &Scene, input: TextureSlot) -> Self {
        GloopNode {
            input,
            eye: scene.camera.position,
            sprites: Vec::new(),
            params: GloopParams::default(),
            prepared: None,
        }
    }

    /// Draws `sprites` (their positions, radii and albedos; their alpha, heat and
    /// velocity are not used) as water. Errors name the first sprite out of range.
    pub fn with_sprites(mut self, mut sprites: Vec<Sprite>) -> Result<Self, SpriteError> {
        validate_sprites(&sprites)?;
        // the order does not change the sums but keeps the float adds repeatable
        sort_front_to_back(&mut sprites, self.eye);
        self.sprites = sprites;
        Ok(self)
    }

    /// The particles it draws.
    pub fn sprites(&self) -> &[Sprite] {
        &self.sprites
    }

    fn uniform(&self, layer: [u32; 2]) -> [f32; 12] {
        let p = &self.params;
        // the splat sums distance x weight in half floats: stored over the farthest
        // splat's reach, every sum stays within the weights' own range
        let eye = glam::Vec3::from(self.eye);
        let far = self
            .sprites
            .iter()
            .map(|s| eye.distance(glam::Vec3::from(s.position)) + s.radius * p.radius_scale)
            .fold(1.0f32, f32::max);
        [
            p.radius_scale,
            p.threshold,
            p.softness,
            p.ambient,
            p.rim,
            p.rim_power,
            p.specular_power,
            1.0 / far,
            layer[0] as f32,
            layer[1] as f32,
            0.0,
            0.0,
        ]
    }
}

/// The splat's pipeline: two RGBA16F targets, each fragment added.
fn splat_pipeline(device: &wgpu::Device, module: &wgpu::ShaderModule) -> wgpu::RenderPipeline {
    let add = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    };
    let target = Some(wgpu::ColorTargetState {
        format: wgpu::TextureFormat::Rgba16Float,
        blend: Some(wgpu::BlendState {
            color: add,
            alpha: add,
        }),
        write_mask: wgpu::ColorWrites::ALL,
    });
    let targets = [target.clone(), target];
    crate::particles::instanced_sprites(
        device,
        module,
        "gloop splat",
        ["vs_splat", "fs_splat"],
        &targets,
    )
}

impl Node for GloopNode {
    fn label(&self) -> &str {
        "gloop"
    }
    fn technique(&self) -> &str {
        if self.sprites.is_empty() {
            "no water, a copy"
        } else {
            "splatted normals, thresholded, lit from the light volumes"
        }
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::{BufferUsages as B, TextureUsages as T};
        d.read_texture(self.input, T::TEXTURE_BINDING, crate::HDR_TARGET);
        if !self.sprites.is_empty() {
            d.read(FRAME, B::UNIFORM)
                .read(PLACEMENT, B::UNIFORM)
                .read_texture(SH0, T::TEXTURE_BINDING, LIGHT_VOLUME)
                .read_texture(SH1, T::TEXTURE_BINDING, LIGHT_VOLUME)
                .read_texture(
                    DEPTH,
                    T::TEXTURE_BINDING,
                    TextureNeeds::d2(wgpu::TextureFormat::Depth32Float),
                );
        }
        let desc = |scale: f32| TextureDesc {
            size: Size::Relative {
                of: self.input.name(),
                scale: [scale, scale, 1.0],
            },
            format: wgpu::TextureFormat::Rgba16Float,
            dimension: wgpu::TextureDimension::D2,
            mip_level_count: 1,
            usage: T::RENDER_ATTACHMENT | T::TEXTURE_BINDING,
            mips_as_read: false,
        };
        // with no water the layer is not drawn: 1 x 1
        let layer = if self.sprites.is_empty() {
            TextureDesc::d2(
                1,
                1,
                wgpu::TextureFormat::Rgba16Float,
                T::RENDER_ATTACHMENT | T::TEXTURE_BINDING,
            )
        } else {
            desc(self.params.resolution_scale)
        };
        d.write(GLOOP_SURFACE, layer.clone())
            .write(GLOOP_COLOUR, layer)
            .write(HDR_GLOOP, desc(1.0));
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        use wgpu::BindingResource as R;
        let device = ctx.device;
        let layer = ctx.res.texture(GLOOP_SURFACE)?;
        let layer_size = [layer.width(), layer.height()];
        let module = create_shader(device, "gloop", "gloop.wgsl", &gloop_source())?;
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("gloop params"),
            contents: bytemuck::cast_slice(&self.uniform(layer_size)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("gloop"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let bind = |p: &wgpu::RenderPipeline, label: &str, entries: &[(u32, R)]| {
            crate::fullscreen::bind_group(device, &p.get_bind_group_layout(0), label, entries)
        };
        let hdr = wgpu::TextureFormat::Rgba16Float;
        let (splat, composite) = if self.sprites.is_empty() {
            let p = crate::fullscreen::pipeline(device, &module, "fs_copy", hdr);
            let g = bind(
                &p,
                "gloop copy",
                &[(10, R::TextureView(ctx.res.view(self.input)?))],
            );
            (None, (p, g))
        } else {
            let gpu: Vec<SpriteGpu> = self.sprites.iter().map(SpriteGpu::from).collect();
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("gloop particles"),
                contents: bytemuck::cast_slice(&gpu),
                usage: wgpu::BufferUsages::STORAGE,
            });
            let sp = splat_pipeline(device, &module);
            let sg = bind(
                &sp,
                "gloop splat",
                &[
                    (0, ctx.res.buffer(FRAME)?.as_entire_binding()),
                    (2, buffer.as_entire_binding()),
                    (6, R::TextureView(ctx.res.view(DEPTH)?)),
                    (7, uniform.as_entire_binding()),
                ],
            );
            let composite = crate::fullscreen::pipeline(device, &module, "fs_composite", hdr);
            let g = bind(
                &composite,
                "gloop composite",
                &[
                    (0, ctx.res.buffer(FRAME)?.as_entire_binding()),
                    (1, ctx.res.buffer(PLACEMENT)?.as_entire_binding()),
                    (3, R::TextureView(ctx.res.view(SH0)?)),
                    (4, R::TextureView(ctx.res.view(SH1)?)),
                    (5, R::Sampler(&sampler)),
                    (7, uniform.as_entire_binding()),
                    (8, R::TextureView(ctx.res.view(GLOOP_SURFACE)?)),
                    (9, R::TextureView(ctx.res.view(GLOOP_COLOUR)?)),
                    (10, R::TextureView(ctx.res.view(self.input)?)),
                ],
            );
            (Some((sp, sg)), (composite, g))
        };
        self.prepared = Some(Prepared {
            splat,
            composite,
            uniform,
            count: self.sprites.len() as u32,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared {
                node: "gloop".into(),
            });
        };
        let layer = ctx.res.texture(GLOOP_SURFACE)?;
        let u = self.uniform([layer.width(), layer.height()]);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::cast_slice(&u));
        if let Some((pipeline, bg)) = &p.splat {
            let ts = ctx.render_timestamps();
            let attachment = |view| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })
            };
            let mut pass = ctx.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("gloop splat"),
                color_attachments: &[
                    attachment(ctx.res.view(GLOOP_SURFACE)?),
                    attachment(ctx.res.view(GLOOP_COLOUR)?),
                ],
                depth_stencil_attachment: None,
                timestamp_writes: ts,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.draw(0..6, 0..p.count);
        }
        crate::fullscreen::pass(
            ctx,
            "gloop composite",
            HDR_GLOOP,
            &p.composite.0,
            &p.composite.1,
        )
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "gloop", key, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The coverage is a smoothstep about the threshold (a step with no softness),
    /// and one splat alone covers half at `sqrt(1 - sqrt(threshold))` of its radius.
    #[test]
    fn coverage_thresholds_the_summed_weight() {
        let p = GloopParams::default();
        assert_eq!(gloop_coverage(0.0, &p), 0.0);
        assert_eq!(gloop_coverage(p.threshold + p.softness, &p), 1.0);
        assert!((gloop_coverage(p.threshold, &p) - 0.5).abs() < 1e-6);
        let hard = GloopParams {
            softness: 0.0,
            ..p.clone()
        };
        assert_eq!(gloop_coverage(0.499, &hard), 0.0);
        assert_eq!(gloop_coverage(0.5, &hard), 1.0);
        let r = (1.0 - p.threshold.sqrt()).sqrt();
        assert!((gloop_kernel(r * r) - p.threshold).abs() < 1e-6);
        // the field of one particle is its kernel
        let s = Sprite {
            position: [1.0, 2.0, 3.0],
            radius: 0.5,
            ..Default::default()
        };
        let at = glam::Vec3::new(1.0, 2.0, 3.4);
        let want = gloop_kernel((0.4f32 / 0.8).powi(2));
        assert!((gloop_field(&[s], 1.6, at) - want).abs() < 1e-6);
    }

    #[test]
    fn bad_settings_are_named() {
        let mut n = GloopNode::reading(&Scene::default(), crate::fog::FOGGED);
        for (k, v) in [
            ("resolution_scale", "0"),
            ("radius_scale", "9"),
            ("threshold", "0"),
            ("softness", "-1"),
            ("rim_power", "0"),
        ] {
            let e = n.set_param(k, v).err().unwrap_or_else(|| panic!("{k}={v}"));
            assert!(e.to_string().contains(&format!("gloop.{k}")), "{e}");
        }
    }
}
