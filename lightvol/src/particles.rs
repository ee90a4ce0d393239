//! The `particles` node: the talk's gas cloud particles drawn into the frame.
//!
//! The talk renders its FLIP particles as alpha sprites: "SPU sorts particles front to
//! back", "Comp lots of alpha sprites over top of each other", at reduced resolution
//! ("1/2 res, upsampled in post"), each "sample[s] the lighting volumes in the sprite
//! shader to pick up glow, shadows etc.", with the "soft Z" trick against the scene
//! ("alpha *= 1-solidness of voxel scene at sprite pos"), and the result is upscaled
//! and composited over the main scene. Here, in two passes:
//!
//! 1. **light**, a compute pass, lights each sprite once (as below) into a buffer its
//!    square's vertices read; then **sprites** into [`PARTICLE_LAYER`] (RGBA16F, `resolution_scale` of the input's
//!    size, cleared to nothing, `(0, 0, 0, 1)`): each sprite is a square facing the eye
//!    with a disk of opacity `alpha * (1 - r^2)` (`r` in radii from the centre),
//!    stretched along its velocity and smeared over the exposure when it moves
//!    ([`sprite_coverage`]; talk: "extrude particle along velocity to do motion
//!    blur/hide strobing"), lit
//!    once at its centre as `albedo * (SH0 * SH1.w + sky * ambient)` (for one light,
//!    what the forward pass gives a surface turned towards it) and faded by soft Z,
//!    `saturate(1 - soft_z * coverage)` of the coverage pyramid's level 0 at the centre.
//!    The sprites are sorted front to back on the CPU and laid *under* what is drawn
//!    already: the layer holds the premultiplied colour `C` and what it lets through
//!    `T`, and each fragment adds `T * a * colour` and multiplies `T` by `1 - a`.
//!    Fragments behind the opaque surface under the layer pixel's centre ([`DEPTH`])
//!    are dropped.
//! 2. **composite** into [`HDR_PARTICLES`] at the input's size: the layer sampled
//!    bilinearly, `hdr * T + C`. With no sprites this is an exact copy.
//!
//! The same layers on the CPU: [`particle_layers_cpu`]. The sprites are fixed when the
//! node is built ([`ParticlesNode::with_sprites`]), like the scene node's camera: a new
//! set of particles needs a new node.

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
use crate::fullscreen::pipeline as fullscreen_pipeline;
use crate::splat::{SH0, SH1};
use crate::LIGHT_VOLUME;
use voxlight_pyramid::PYRAMID;

/// The sprites composited on their own at reduced resolution, RGBA16F: rgb the
/// premultiplied colour, a the fraction of what is behind them that they let through.
pub const PARTICLE_LAYER: TextureSlot = Slot::new("particle_layer");
/// The particles' four heat layers (RGBA16F, the layer's size): hotness summed in each
/// of four slices of the hot sprites' distances from the eye, near to far.
pub const PARTICLE_HEAT: TextureSlot = Slot::new("particle_heat");
/// The frame with the particles laid over it (RGBA16F, the input's size).
pub const HDR_PARTICLES: TextureSlot = Slot::new("hdr_particles");

/// The shader: sprite and composite passes (needs the common WGSL before it and a
/// soft-Z term after it; [`particles_source`] assembles them).
pub const PARTICLES_WGSL: &str = include_str!("shaders/particles.wgsl");

/// One particle as the node draws it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sprite {
    /// World-space centre.
    pub position: [f32; 3],
    /// World-space radius of its disk (> 0).
    pub radius: f32,
    /// Linear albedo (each >= 0).
    pub albedo: [f32; 3],
    /// Opacity at the centre, in [0, 1].
    pub alpha: f32,
    /// Hotness at the centre (>= 0, at most [`MAX_HEAT`]): the emissive part of a fire
    /// particle, splatted into the heat layers and shown through the blackbody palette
    /// ([`blackbody`]). 0 for smoke and water.
    pub heat: f32,
    /// World-space velocity, units per second (each component's size at most
    /// [`MAX_SPEED`]): over the exposure ([`ParticleParams::shutter`]) the sprite is
    /// smeared along it (talk: "extrude particle along velocity to do motion
    /// blur/hide strobing"; see [`sprite_coverage`]).
    pub velocity: [f32; 3],
}

/// The largest [`Sprite::heat`].
pub const MAX_HEAT: f32 = 1e4;

/// The largest size of each component of [`Sprite::velocity`], world units per second.
pub const MAX_SPEED: f32 = 1e4;

/// The shader's `Sprite` (48 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct SpriteGpu {
    position_radius: [f32; 4],
    albedo_alpha: [f32; 4],
    heat_velocity: [f32; 4],
}

impl From<&Sprite> for SpriteGpu {
    fn from(s: &Sprite) -> Self {
        let (p, a, v) = (s.position, s.albedo, s.velocity);
        SpriteGpu {
            position_radius: [p[0], p[1], p[2], s.radius],
            albedo_alpha: [a[0], a[1], a[2], s.alpha],
            heat_velocity: [s.heat, v[0], v[1], v[2]],
        }
    }
}

/// A sprite that cannot be drawn: its index in the list given and the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("sprites[{index}].{field}: {reason}")]
pub struct SpriteError {
    /// Index in the list given to [`ParticlesNode::with_sprites`].
    pub index: usize,
    /// The field at fault.
    pub field: &'static str,
    /// What is wrong with it.
    pub reason: String,
}

impl Sprite {
    /// Checks the fields' ranges (`index` is only for the error).
    pub fn validate(&self, index: usize) -> Result<(), SpriteError> {
        let err = |field, reason: &str| {
            Err(SpriteError {
                index,
                field,
                reason: reason.to_string(),
            })
        };
        if !self.position.iter().all(|v| v.is_finite()) {
            return err("position", "must be finite");
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return err("radius", "must be finite and above 0");
        }
        if !self.albedo.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return err("albedo", "must be finite and at least 0");
        }
        if !(0.0..=1.0).contains(&self.alpha) {
            return err("alpha", "must be in [0, 1]");
        }
        if !(0.0..=MAX_HEAT).contains(&self.heat) {
            return err("heat", "must be in [0, 1e4]");
        }
        if !self.velocity.iter().all(|v| v.abs() <= MAX_SPEED) {
            return err("velocity", "each component must be finite and within 1e4");
        }
        Ok(())
    }
}

/// Checks every sprite ([`Sprite::validate`]) and their count: the first out of range
/// is named, or the count past [`MAX_SPRITES`] (as `sprites[MAX_SPRITES].len`).
pub fn validate_sprites(sprites: &[Sprite]) -> Result<(), SpriteError> {
    if sprites.len() > MAX_SPRITES {
        return Err(SpriteError {
            index: MAX_SPRITES,
            field: "len",
            reason: format!("{} sprites, at most {MAX_SPRITES}", sprites.len()),
        });
    }
    for (i, s) in sprites.iter().enumerate() {
        s.validate(i)?;
    }
    Ok(())
}

/// Most sprites one node draws (32 MiB of sprites, within every device's storage
/// buffer binding limit of 128 MiB).
pub const MAX_SPRITES: usize = 1 << 20;

/// Sorts `sprites` front to back: by distance of the centre from `eye`, nearest first
/// (ties keep their order), as the node draws them.
pub fn sort_front_to_back(sprites: &mut [Sprite], eye: [f32; 3]) {
    let d = |s: &Sprite| {
        let v = glam::Vec3::from(s.position) - glam::Vec3::from(eye);
        v.length_squared()
    };
    sprites.sort_by(|a, b| d(a).total_cmp(&d(b)));
}

/// Parameters of the particles node (`--set particles.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleParams {
    /// The layer's size as a fraction of the frame's (talk: "1/2 res, upsampled in
    /// post"). Default 0.5; (0, 1].
    pub resolution_scale: f32,
    /// Soft Z: a sprite's opacity is multiplied by `saturate(1 - soft_z * coverage)`,
    /// the scene's coverage (pyramid level 0) at its centre (talk: "alpha *=
    /// 1-solidness of voxel scene at sprite pos"). Default 1; 0 turns it off, and the
    /// node then does not read the pyramid. [0, 16].
    pub soft_z: f32,
    /// Scale of the sky ambient on the sprites, as `forward.ambient` on surfaces.
    /// Default 1; [0, 1000].
    pub ambient: f32,
    /// The temperature, in kelvin, of hotness 1 in the blackbody palette ([`blackbody`]):
    /// hotness `h` shows at `heat_kelvin * h^(1/4)`. Default 1800; [500, 50000].
    pub heat_kelvin: f32,
    /// Radiance of hotness 1 in the palette (its luminance; `h` gives `h` times it).
    /// Default 1; [0, 1e4].
    pub heat_intensity: f32,
    /// Heat haze (talk: "Post FX uses the 'hotness' for heat haze effect strength"):
    /// the frame behind the particles is sampled this many pixels off per unit of
    /// total hotness, in a fixed ripple, at most 8 pixels. Default 2; 0 turns it off;
    /// [0, 8].
    pub haze: f32,
    /// Motion blur (talk: "extrude particle along velocity to do motion blur/hide
    /// strobing"): the exposure in seconds. Each sprite is smeared over the distance
    /// its velocity carries it in this time, centred on its position (see
    /// [`sprite_coverage`]). Default 1/60 (a half-open shutter at 30 frames a
    /// second), or the scene camera's `shutter` for [`ParticlesNode::reading`]; 0 turns
    /// it off; [0, 1].
    pub shutter: f32,
}

impl Default for ParticleParams {
    fn default() -> Self {
        ParticleParams {
            resolution_scale: 0.5,
            soft_z: 1.0,
            ambient: 1.0,
            heat_kelvin: 1800.0,
            heat_intensity: 1.0,
            haze: 2.0,
            shutter: 1.0 / 60.0,
        }
    }
}

impl Params for ParticleParams {
    fn validate(&self) -> Result<(), String> {
        if !(self.resolution_scale > 0.0 && self.resolution_scale <= 1.0) {
            return Err("resolution_scale must be in (0, 1]".into());
        }
        if !(self.soft_z >= 0.0 && self.soft_z <= 16.0) {
            return Err("soft_z must be in [0, 16]".into());
        }
        if !(self.ambient >= 0.0 && self.ambient <= 1e3) {
            return Err("ambient must be in [0, 1000]".into());
        }
        if !(self.heat_kelvin >= 500.0 && self.heat_kelvin <= 5e4) {
            return Err("heat_kelvin must be in [500, 50000]".into());
        }
        if !(self.heat_intensity >= 0.0 && self.heat_intensity <= 1e4) {
            return Err("heat_intensity must be in [0, 10000]".into());
        }
        if !(self.haze >= 0.0 && self.haze <= 8.0) {
            return Err("haze must be in [0, 8]".into());
        }
        if !(self.shutter >= 0.0 && self.shutter <= 1.0) {
            return Err("shutter must be in [0, 1] seconds".into());
        }
        Ok(())
    }
}

const SOFT_Z_WGSL: &str = "
@group(0) @binding(10) var coverage_tex: texture_3d<f32>;
fn soft_z(uvw: vec3<f32>) -> f32 {
    let c = textureSampleLevel(coverage_tex, lin, uvw, 0.0).r * f32(in_volume(uvw));
    return saturate(1.0 - part[0].y * c);
}
";
const SOFT_Z_OFF_WGSL: &str = "
fn soft_z(uvw: vec3<f32>) -> f32 {
    return 1.0;
}
";

/// Wavelengths, in micrometres, that stand for the red, green and blue channels in
/// [`blackbody`].
pub const BLACKBODY_WAVELENGTHS: [f32; 3] = [0.61, 0.55, 0.465];

/// The blackbody palette the composite shows hotness through: `h` (summed over one
/// heat layer) shows at temperature `t = kelvin * h^(1/4)` (radiated power goes as
/// `t^4`), with the colour of a blackbody's radiance at [`BLACKBODY_WAVELENGTHS`]
/// (Planck's law, `lambda^-5 / (exp(c2 / (lambda t)) - 1)`, `c2 = 14388 um K`,
/// taken in logarithms so that no exponential overflows) scaled to a Rec. 709
/// luminance of `intensity * h`. 0 for `h <= 0`.
pub fn blackbody(h: f32, kelvin: f32, intensity: f32) -> [f32; 3] {
    // NaN and negative hotness count as none
    if h.is_nan() || h <= 0.0 {
        return [0.0; 3];
    }
    let t = kelvin * h.sqrt().sqrt();
    let log_b = BLACKBODY_WAVELENGTHS.map(|l| {
        let x = 14388.0 / (l * t);
        -5.0 * l.ln() - x - (1.0 - (-x).exp()).ln()
    });
    let top = log_b[0].max(log_b[1]).max(log_b[2]);
    let c = log_b.map(|v| (v - top).exp());
    let luma = c[0] * LUMA[0] + c[1] * LUMA[1] + c[2] * LUMA[2];
    let scale = intensity * h / luma;
    c.map(|v| v * scale)
}

const LUMA: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// The four heat layers' split: which layer a fragment at `distance` from the eye
/// adds to, the layers splitting `[near, far]` (the hot sprites' nearest and farthest
/// centres) evenly, from the near side (talk: "split on Z values").
pub fn heat_layer(distance: f32, near: f32, far: f32) -> usize {
    if far.is_nan() || near.is_nan() || far <= near {
        return 0;
    }
    ((4.0 * (distance - near) / (far - near))
        .floor()
        .clamp(0.0, 3.0)) as usize
}

/// The particles shader as the node compiles it: the common WGSL, the body and the
/// soft-Z term (the pyramid lookup, or a constant 1).
pub fn particles_source(soft_z: bool) -> String {
    let term = if soft_z { SOFT_Z_WGSL } else { SOFT_Z_OFF_WGSL };
    voxlight_voxel::with_common(&format!("{SPRITE_WGSL}\n{PARTICLES_WGSL}\n{term}"))
}

/// The particle's struct and its square's corners, shared by the particles and gloop
/// shaders (each assembled with it before its body).
pub const SPRITE_WGSL: &str = include_str!("shaders/sprite.wgsl");

/// A pipeline drawing each sprite as an instance of six vertices (two triangles, no
/// culling, no depth buffer) from `vs_entry` and `fs_entry` of `module` into
/// `targets` (the particles' layers and the gloop's splat).
pub(crate) fn instanced_sprites(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    label: &str,
    [vs_entry, fs_entry]: [&str; 2],
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: None,
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vs_entry),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState {
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fs_entry),
            compilation_options: Default::default(),
            targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// A sprite's opacity (and hotness) over its plane, as a fraction of its centre's: at
/// `p`, in radii from the centre with `p[0]` along the sprite's motion on the plane,
/// the mean over the exposure of the still disk's `max(0, 1 - r^2)` while the centre
/// sweeps from `-half` to `+half` radii along `p[0]` (the motion blur of
/// [`ParticleParams::shutter`]). In closed form: across the chord at height `p[1]`,
/// `w^2 = 1 - p[1]^2`, the mean of `w^2 - x^2` over `x` in `[p[0] - half, p[0] + half]`
/// clipped to `[-w, w]`. With `half` 0 this is the still disk, `1 - r^2`; for any
/// `half` its integral over the plane is the still disk's, `pi / 2`.
pub fn sprite_coverage(p: [f32; 2], half: f32) -> f32 {
    let w2 = 1.0 - p[1] * p[1];
    if w2 <= 0.0 {
        return 0.0;
    }
    let w = w2.sqrt();
    let (a, b) = (p[0] - half, p[0] + half);
    if a >= -w && b <= w {
        // the whole sweep on the chord: the mean of x^2 is p^2 + half^2 / 3
        return w2 - p[0] * p[0] - half * half / 3.0;
    }
    let (lo, hi) = (a.max(-w), b.min(w));
    if hi <= lo {
        return 0.0;
    }
    // (F(hi) - F(lo)) / (2 half) with F(x) = w^2 x - x^3 / 3, factored so that it
    // does not cancel
    (hi - lo) / (2.0 * half) * (w2 - (hi * hi + hi * lo + lo * lo) / 3.0)
}

/// A sprite's plane as the vertex shader builds it, seen from `eye`: the unit
/// direction from the centre to the eye, the unit axes `u` (along the part of
/// `motion`, the world-space distance the sprite moves over the exposure, that lies on
/// the plane; any axis on the plane when none does) and `w = f x u`, and the sweep's
/// half length in radii. `None` with the eye within a radius of the centre.
fn sprite_plane(s: &Sprite, eye: glam::Vec3, shutter: f32) -> Option<SpritePlane> {
    use glam::Vec3;
    let c = Vec3::from(s.position);
    let to_eye = eye - c;
    let dist = to_eye.length();
    if dist <= s.radius {
        return None;
    }
    let f = to_eye / dist;
    let hint = if f.y.abs() > 0.999 { Vec3::X } else { Vec3::Y };
    let right = hint.cross(f).normalize();
    let m = Vec3::from(s.velocity) * shutter;
    let mp = m - f * m.dot(f);
    let len = mp.length();
    let (u, half) = if len > 1e-6 * s.radius {
        (mp / len, 0.5 * len / s.radius)
    } else {
        (right, 0.0)
    };
    Some(SpritePlane {
        centre: c,
        f,
        u,
        w: f.cross(u),
        half,
    })
}

#[derive(Clone, Copy)]
struct SpritePlane {
    centre: glam::Vec3,
    f: glam::Vec3,
    u: glam::Vec3,
    w: glam::Vec3,
    half: f32,
}

/// The sprites' layers on the CPU, as the node's two sprite passes compute them:
/// `sprites` in draw order (see [`sort_front_to_back`]) with their lit colour and
/// soft-Z-faded opacity at the centre in `shaded` (`[r, g, b, alpha]`), smeared over
/// an exposure of `shutter` seconds ([`ParticleParams::shutter`]), seen from `eye`
/// through `view_proj` (world to clip, depth 0 to 1), into layers of `layer` pixels (x
/// fastest, y down) over a frame of `full` pixels whose opaque depth at full-size
/// pixel `(x, y)` is `depth(x, y)`. Each layer pixel's centre is one sample: the eye
/// ray through it meets each sprite's plane, and a point of it with a coverage `k`
/// ([`sprite_coverage`]) above 0 in front of the opaque depth (at the full-size pixel
/// `floor(centre * full / layer)`) is laid under the ones before it with opacity
/// `alpha * k` in the first layer ([`PARTICLE_LAYER`]) and adds `heat * k` to the
/// channel of the second ([`PARTICLE_HEAT`]) that [`heat_layer`] gives its centre's
/// distance from the eye, over the hot sprites' range ([`heat_range`]).
#[allow(clippy::too_many_arguments)]
pub fn particle_layers_cpu(
    sprites: &[Sprite],
    shaded: &[[f32; 4]],
    shutter: f32,
    eye: [f32; 3],
    view_proj: [[f32; 4]; 4],
    layer: [u32; 2],
    full: [u32; 2],
    depth: impl Fn(u32, u32) -> f32,
) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    use glam::{Mat4, Vec3, Vec4};
    let range = heat_range(sprites, eye);
    let channel: Vec<usize> = sprites
        .iter()
        .map(|s| {
            heat_layer(
                Vec3::from(s.position).distance(Vec3::from(eye)),
                range[0],
                range[1],
            )
        })
        .collect();
    let vp = Mat4::from_cols_array_2d(&view_proj);
    let inv = vp.inverse();
    let eye = Vec3::from(eye);
    let planes: Vec<Option<SpritePlane>> = sprites
        .iter()
        .map(|s| sprite_plane(s, eye, shutter))
        .collect();
    let (lw, lh) = (layer[0] as f32, layer[1] as f32);
    let n = (layer[0] * layer[1]) as usize;
    let mut out = Vec::with_capacity(n);
    let mut heat = Vec::with_capacity(n);
    if full.contains(&0) {
        // no frame: nothing to draw over (and no depth to read)
        return (vec![[0.0, 0.0, 0.0, 1.0]; n], vec![[0.0; 4]; n]);
    }
    for y in 0..layer[1] {
        for x in 0..layer[0] {
            let at = [x as f32 + 0.5, y as f32 + 0.5];
            let ndc = [at[0] / lw * 2.0 - 1.0, 1.0 - at[1] / lh * 2.0];
            let far = inv * Vec4::new(ndc[0], ndc[1], 1.0, 1.0);
            let dir = (far.truncate() / far.w - eye).normalize();
            let fx = ((at[0] * full[0] as f32 / lw).floor() as u32).min(full[0] - 1);
            let fy = ((at[1] * full[1] as f32 / lh).floor() as u32).min(full[1] - 1);
            let opaque = depth(fx, fy);
            let (mut c, mut t) = (Vec3::ZERO, 1.0f32);
            let mut h = [0.0f32; 4];
            for (i, s) in sprites.iter().enumerate() {
                let Some(pl) = planes[i] else {
                    continue;
                };
                let denom = dir.dot(pl.f);
                if denom.abs() < 1e-12 {
                    continue;
                }
                let along = (pl.centre - eye).dot(pl.f) / denom;
                if along <= 0.0 {
                    continue;
                }
                let q = eye + dir * along;
                let d = q - pl.centre;
                let disk = [d.dot(pl.u) / s.radius, d.dot(pl.w) / s.radius];
                let k = sprite_coverage(disk, pl.half);
                if k <= 0.0 {
                    continue;
                }
                let clip = vp * q.extend(1.0);
                let z = clip.z / clip.w;
                // behind the eye's near plane, or the opaque surface
                if !(0.0..opaque).contains(&z) {
                    continue;
                }
                let a = shaded[i][3] * k;
                c += t * a * Vec3::new(shaded[i][0], shaded[i][1], shaded[i][2]);
                t *= 1.0 - a;
                h[channel[i]] += s.heat * k;
            }
            out.push([c.x, c.y, c.z, t]);
            heat.push(h);
        }
    }
    (out, heat)
}

/// The nearest and farthest centre, from `eye`, of the sprites with heat (`[0, 0]`
/// if none): the range the four heat layers split.
pub fn heat_range(sprites: &[Sprite], eye: [f32; 3]) -> [f32; 2] {
    let eye = glam::Vec3::from(eye);
    sprites
        .iter()
        .filter(|s| s.heat > 0.0)
        .map(|s| glam::Vec3::from(s.position).distance(eye))
        .fold(None, |r: Option<[f32; 2]>, d| {
            Some(r.map_or([d, d], |[a, b]| [a.min(d), b.max(d)]))
        })
        .unwrap_or([0.0; 2])
}

struct Prepared {
    /// Lighting each sprite once (compute), then drawing them, and their heat.
    light: Option<(wgpu::ComputePipeline, wgpu::BindGroup)>,
    sprites: Option<(wgpu::RenderPipeline, wgpu::BindGroup)>,
    heat: Option<(wgpu::RenderPipeline, wgpu::BindGroup)>,
    composite: (wgpu::RenderPipeline, wgpu::BindGroup),
    uniform: wgpu::Buffer,
    count: u32,
}

/// Lays lit particle sprites over an HDR slot (RGBA16F; the fog node's output in the
/// standard frame) into [`HDR_PARTICLES`], through [`PARTICLE_LAYER`]. Labelled
/// `particles`.
pub struct ParticlesNode {
    input: TextureSlot,
    eye: [f32; 3],
    sprites: Vec<Sprite>,
    /// The hot sprites' range from the eye ([`heat_range`]), taken when they are given.
    heat_range: [f32; 2],
    params: ParticleParams,
    prepared: Option<Prepared>,
}

impl ParticlesNode {
    /// No particles (the composite is then an exact copy of `input`), seen from
    /// `scene`'s camera.
    pub fn reading(scene: &Scene, input: TextureSlot) -> Self {
        ParticlesNode {
            input,
            eye: scene.camera.position,
            sprites: Vec::new(),
            heat_range: [0.0; 2],
            // the camera's exposure, unless `particles.shutter` says otherwise
            params: ParticleParams {
                shutter: scene.camera.shutter,
                ..ParticleParams::default()
            },
            prepared: None,
        }
    }

    /// Draws `sprites`, sorted here front to back from the camera. Errors name the
    /// first sprite out of range, or the count past [`MAX_SPRITES`].
    pub fn with_sprites(mut self, mut sprites: Vec<Sprite>) -> Result<Self, SpriteError> {
        validate_sprites(&sprites)?;
        sort_front_to_back(&mut sprites, self.eye);
        self.heat_range = heat_range(&sprites, self.eye);
        self.sprites = sprites;
        Ok(self)
    }

    /// The sprites in draw order (front to back).
    pub fn sprites(&self) -> &[Sprite] {
        &self.sprites
    }

    fn uniform(&self, layer: [u32; 2]) -> [f32; 12] {
        let p = &self.params;
        let range = self.heat_range;
        [
            p.ambient,
            p.soft_z,
            layer[0] as f32,
            layer[1] as f32,
            range[0],
            range[1],
            p.heat_kelvin,
            p.heat_intensity,
            p.haze,
            p.shutter,
            0.0,
            0.0,
        ]
    }

    fn soft_z(&self) -> bool {
        self.params.soft_z > 0.0
    }
}

fn bind_group(
    device: &wgpu::Device,
    pipeline: &wgpu::RenderPipeline,
    label: &str,
    entries: Vec<(u32, wgpu::BindingResource)>,
) -> wgpu::BindGroup {
    crate::fullscreen::bind_group(device, &pipeline.get_bind_group_layout(0), label, &entries)
}

/// The sprites' pipeline: `heat` false lays each fragment under what the layer holds
/// (`colour += T * (a * colour)`, `T *= 1 - a`, with `T` in the target's alpha); true
/// adds each fragment's hotness into the heat layers.
fn sprite_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    heat: bool,
) -> wgpu::RenderPipeline {
    let add = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    };
    let blend = if heat {
        wgpu::BlendState {
            color: add,
            alpha: add,
        }
    } else {
        wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::DstAlpha,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::Zero,
                dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                operation: wgpu::BlendOperation::Add,
            },
        }
    };
    let label = if heat {
        "particles heat"
    } else {
        "particles sprites"
    };
    let fs = if heat { "fs_heat" } else { "fs_sprite" };
    let target = Some(wgpu::ColorTargetState {
        format: wgpu::TextureFormat::Rgba16Float,
        blend: Some(blend),
        write_mask: wgpu::ColorWrites::ALL,
    });
    instanced_sprites(device, module, label, ["vs_sprite", fs], &[target])
}

impl Node for ParticlesNode {
    fn label(&self) -> &str {
        "particles"
    }
    fn technique(&self) -> &str {
        if self.sprites.is_empty() {
            "no particles, a copy"
        } else {
            "lit sprites, front to back, upsampled"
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
            if self.soft_z() {
                d.read_texture(
                    PYRAMID,
                    T::TEXTURE_BINDING,
                    TextureNeeds::dimension(wgpu::TextureDimension::D3),
                );
            }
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
        d.write(PARTICLE_LAYER, desc(self.params.resolution_scale))
            .write(PARTICLE_HEAT, desc(self.params.resolution_scale))
            .write(HDR_PARTICLES, desc(1.0));
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        use wgpu::BindingResource as R;
        let device = ctx.device;
        let layer = ctx.res.texture(PARTICLE_LAYER)?;
        let layer_size = [layer.width(), layer.height()];
        let module = create_shader(
            device,
            "particles",
            "particles.wgsl",
            &particles_source(self.soft_z()),
        )?;
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("particles params"),
            contents: bytemuck::cast_slice(&self.uniform(layer_size)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("particles"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let (light, sprites, heat) = if self.sprites.is_empty() {
            (None, None, None)
        } else {
            let gpu: Vec<SpriteGpu> = self.sprites.iter().map(SpriteGpu::from).collect();
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("particles sprites"),
                contents: bytemuck::cast_slice(&gpu),
                usage: wgpu::BufferUsages::STORAGE,
            });
            let lit = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("particles lit"),
                size: self.sprites.len() as u64 * 16,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            });
            let cp = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("particles light"),
                layout: None,
                module: &module,
                entry_point: Some("cs_light"),
                compilation_options: Default::default(),
                cache: None,
            });
            let mut entries = vec![
                (0, ctx.res.buffer(FRAME)?.as_entire_binding()),
                (1, ctx.res.buffer(PLACEMENT)?.as_entire_binding()),
                (2, buffer.as_entire_binding()),
                (3, R::TextureView(ctx.res.view(SH0)?)),
                (4, R::TextureView(ctx.res.view(SH1)?)),
                (5, R::Sampler(&sampler)),
                (7, uniform.as_entire_binding()),
                (11, lit.as_entire_binding()),
            ];
            if self.soft_z() {
                entries.push((10, R::TextureView(ctx.res.view(PYRAMID)?)));
            }
            let cg = crate::fullscreen::bind_group(
                device,
                &cp.get_bind_group_layout(0),
                "particles light",
                &entries,
            );
            let draw = |heat: bool| {
                let p = sprite_pipeline(device, &module, heat);
                let entries = vec![
                    (0, ctx.res.buffer(FRAME)?.as_entire_binding()),
                    (2, buffer.as_entire_binding()),
                    (6, R::TextureView(ctx.res.view(DEPTH)?)),
                    (7, uniform.as_entire_binding()),
                    (12, lit.as_entire_binding()),
                ];
                let g = bind_group(device, &p, "particles sprites", entries);
                Ok::<_, GraphError>((p, g))
            };
            (Some((cp, cg)), Some(draw(false)?), Some(draw(true)?))
        };
        let p = fullscreen_pipeline(
            device,
            &module,
            "fs_composite",
            wgpu::TextureFormat::Rgba16Float,
        );
        let g = bind_group(
            device,
            &p,
            "particles composite",
            vec![
                (5, R::Sampler(&sampler)),
                (7, uniform.as_entire_binding()),
                (8, R::TextureView(ctx.res.view(PARTICLE_LAYER)?)),
                (9, R::TextureView(ctx.res.view(self.input)?)),
                (13, R::TextureView(ctx.res.view(PARTICLE_HEAT)?)),
            ],
        );
        self.prepared = Some(Prepared {
            light,
            sprites,
            heat,
            composite: (p, g),
            uniform,
            count: self.sprites.len() as u32,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared {
                node: "particles".into(),
            });
        };
        let layer = ctx.res.texture(PARTICLE_LAYER)?;
        let u = self.uniform([layer.width(), layer.height()]);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::cast_slice(&u));
        if let Some((pipeline, bg)) = &p.light {
            let ts = ctx.compute_timestamps();
            let mut pass = ctx
                .encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("particles light"),
                    timestamp_writes: ts,
                });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.dispatch_workgroups(p.count.div_ceil(64), 1, 1);
        }
        let ts = ctx.render_timestamps();
        let mut pass = ctx.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("particles sprites"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: ctx.res.view(PARTICLE_LAYER)?,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    // nothing drawn: no colour, everything behind let through
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: 0.0,
                        g: 0.0,
                        b: 0.0,
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if let Some((pipeline, bg)) = &p.sprites {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.draw(0..6, 0..p.count);
        }
        drop(pass);
        // the heat layers: nothing, then each fragment's hotness added
        let ts = ctx.render_timestamps();
        let mut pass = ctx.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("particles heat"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: ctx.res.view(PARTICLE_HEAT)?,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: ts,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        // only where some sprite is hot
        if let (Some((pipeline, bg)), true) = (&p.heat, self.sprites.iter().any(|s| s.heat > 0.0)) {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bg, &[]);
            pass.draw(0..6, 0..p.count);
        }
        drop(pass);
        crate::fullscreen::pass(
            ctx,
            "particles composite",
            HDR_PARTICLES,
            &p.composite.0,
            &p.composite.1,
        )
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "particles", key, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn luma(c: [f32; 3]) -> f32 {
        c[0] * LUMA[0] + c[1] * LUMA[1] + c[2] * LUMA[2]
    }

    /// The palette's luminance is the hotness times the intensity; it runs from red
    /// towards white as the hotness (and so the temperature) rises; nothing is cold.
    #[test]
    fn blackbody_brightens_and_whitens_with_heat() {
        assert_eq!(blackbody(0.0, 1800.0, 1.0), [0.0; 3]);
        assert_eq!(blackbody(-1.0, 1800.0, 1.0), [0.0; 3]);
        assert_eq!(blackbody(f32::NAN, 1800.0, 1.0), [0.0; 3]);
        let mut last_blue = 0.0;
        for h in [0.01f32, 0.1, 0.5, 1.0, 4.0, 16.0, 256.0, 1e4] {
            let c = blackbody(h, 1800.0, 2.0);
            assert!(c.iter().all(|v| v.is_finite() && *v >= 0.0), "{h}: {c:?}");
            assert!(
                (luma(c) - 2.0 * h).abs() <= 1e-4 * 2.0 * h,
                "{h}: luminance {}",
                luma(c)
            );
            let blue = c[2] / c[0];
            assert!(blue > last_blue, "{h}: blue/red {blue} after {last_blue}");
            last_blue = blue;
        }
        // 1800 K is red-orange; about 6500 K (hotness (6500/1800)^4 = 170) near white
        let warm = blackbody(1.0, 1800.0, 1.0);
        assert!(
            warm[0] > 1.5 * warm[1] && warm[1] > 2.0 * warm[2],
            "{warm:?}"
        );
        let white = blackbody((6500.0f32 / 1800.0).powi(4), 1800.0, 1.0);
        let spread = white.iter().fold(0.0f32, |m, v| m.max(*v))
            / white.iter().fold(f32::MAX, |m, v| m.min(*v));
        assert!(spread < 1.35, "{white:?}");
    }

    /// The closed form is the still disk's profile averaged over the sweep (against a
    /// 2000-step midpoint rule in time), it is the still disk with no motion, and
    /// its integral over the plane stays the still disk's, pi / 2, however long the
    /// sweep.
    #[test]
    fn the_smear_is_the_still_disk_averaged_over_the_exposure() {
        let still = |x: f32, y: f32| (1.0 - x * x - y * y).max(0.0);
        let n = 2000;
        let mut worst = 0.0f32;
        for half in [0.0f32, 1e-4, 0.01, 0.3, 1.0, 2.5] {
            for iy in -11..=11 {
                for ix in -40..=40 {
                    let p = [ix as f32 * 0.09, iy as f32 * 0.09];
                    let mean = (0..n)
                        .map(|k| {
                            let t = (k as f32 + 0.5) / n as f32 - 0.5;
                            still(p[0] - 2.0 * half * t, p[1]) as f64
                        })
                        .sum::<f64>()
                        / n as f64;
                    let got = sprite_coverage(p, half);
                    let err = (got as f64 - mean).abs() as f32;
                    worst = worst.max(err);
                    assert!(err < 2e-5, "half {half}, p {p:?}: {got} != {mean}");
                }
            }
            // the integral over the plane, on a fine grid
            let step = 0.005f32;
            let (nx, ny) = (((1.0 + half) / step) as i32 + 2, (1.0 / step) as i32 + 2);
            let mut area = 0.0f64;
            for iy in -ny..=ny {
                for ix in -nx..=nx {
                    let p = [(ix as f32 + 0.5) * step, (iy as f32 + 0.5) * step];
                    area += sprite_coverage(p, half) as f64;
                }
            }
            area *= (step * step) as f64;
            assert!(
                (area - std::f64::consts::FRAC_PI_2).abs() < 1e-4,
                "half {half}: integral {area}"
            );
        }
        assert_eq!(sprite_coverage([0.3, 0.4], 0.0), 1.0 - 0.09 - 0.16);
        assert_eq!(sprite_coverage([0.0, 1.0], 0.5), 0.0);
        assert_eq!(sprite_coverage([3.0, 0.0], 1.0), 0.0);
        println!("sprite_coverage within {worst:.1e} of the time average");
    }

    #[test]
    fn heat_layers_split_the_hot_range_in_four() {
        assert_eq!(heat_layer(5.0, 5.0, 9.0), 0);
        assert_eq!(heat_layer(6.1, 5.0, 9.0), 1);
        assert_eq!(heat_layer(8.9, 5.0, 9.0), 3);
        assert_eq!(heat_layer(9.0, 5.0, 9.0), 3);
        assert_eq!(heat_layer(1.0, 5.0, 9.0), 0);
        assert_eq!(heat_layer(3.0, 3.0, 3.0), 0);
        let s = |z: f32, heat: f32| Sprite {
            position: [0.0, 0.0, z],
            radius: 0.1,
            heat,
            ..Default::default()
        };
        assert_eq!(
            heat_range(
                &[s(-1.0, 0.0), s(-2.0, 1.0), s(-6.0, 2.0), s(-9.0, 0.0)],
                [0.0; 3]
            ),
            [2.0, 6.0]
        );
        assert_eq!(heat_range(&[s(-1.0, 0.0)], [0.0; 3]), [0.0, 0.0]);
    }
}
