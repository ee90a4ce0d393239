//! The irradiance volume and forward shading (talk: "splat lights into irradiance
//! volume in same space (fp16, 180p)", "forward renderer now just samples the light
//! volumes once per pixel").
//!
//! * [`SplatNode`] splats every light into two fp16 volumes at 180p x 8: [`SH0`] =
//!   RGB intensity with the light's falloff baked in (by default `1 - d/r`, `d` the
//!   distance, `r` the light's radius; or the scene's `Smooth` or `Curve`, read from
//!   the `falloff` buffer), [`SH1`] = the luminance-weighted mean of `falloff x direction`
//!   (xyz; for one light `falloff * L`) and the mean falloff (w).
//!   How much of each light reaches a voxel is a pluggable [`Visibility`] term: none
//!   here ([`Unshadowed`], LBP0's leaking volumes); the `voxlight-shadow` crate supplies
//!   the talk's raymarched gather. The node that writes `sh0`/`sh1` is the swap point
//!   for other propagation techniques.
//! * [`ForwardNode`] rasterizes the scene and samples the volumes once per pixel:
//!   `SH0.rgb * dot(SH1, N)` diffuse (so the falloff squared overall: `(1 - d/r)^2`
//!   by default), a specular lobe of
//!   power 22, albedo and emissive, into an HDR target; with `ao_strength > 0` the
//!   sky ambient is darkened by the talk's world-space AO from the coverage pyramid,
//!   and with `skylight = true` by the sky sweep's [`SKYLIGHT`] volume. Transparent
//!   objects are drawn after the opaque ones, back to front, into [`TRANSPARENT`] and
//!   [`TRANSPARENT_DISTANCE`], which the fog node lays over the frame. Each opaque
//!   pixel's object motion over the shutter goes into [`VELOCITY`] (for the motion
//!   blur), the transparent surfaces' into [`TRANSPARENT_VELOCITY`].
//! * [`FogNode`] adds the talk's single scattering: eye rays marched through SH0 at
//!   160p with 2x2 stratified jitter, a separable gaussian blur, and the composite
//!   `hdr * exp(-sigma t) + scattered` into [`FOGGED`]; for a scene with transparent
//!   objects also the two layers it lays together, [`HDR_FRONT`] and [`HDR_BEHIND`]
//!   (see [`layers`]).
//! * [`GloopNode`] draws FLIP water as a liquid surface into [`HDR_GLOOP`] (the talk's
//!   gloop): sphere normals and unlit colour splatted at half resolution, the summed
//!   weight thresholded into coverage, lit from SH0/SH1 with a rim light; with none it
//!   copies. The 3D field its coverage approximates: [`gloop_field`].
//! * [`MlaaNode`] anti-aliases an HDR slot into [`HDR_AA`] (the talk's "no MSAA
//!   (MLAA instead)"): morphological anti-aliasing in three full-screen passes, the same
//!   on the CPU in [`mlaa_cpu`]; [`AaOff`], the standard frame's default, copies.
//! * [`ParticlesNode`] lays particles over an HDR slot into [`HDR_PARTICLES`] (the
//!   talk's gas cloud particles): camera-facing sprites lit from SH0/SH1 at their
//!   centres, faded by soft Z against the coverage pyramid, composited front to back at
//!   half resolution and upsampled; hot sprites (fire) add their hotness into four
//!   heat layers the composite shows through a [`blackbody`] palette, with heat haze;
//!   with none it copies. The layers on the CPU: [`particle_layers_cpu`].
//! * [`ParticleVolumeNode`] casts the particles' shadows: their extinction splatted
//!   into [`PARTICLE_DENSITY`], which a splat built
//!   [`SplatNode::with_particle_shadows`] marches toward each light. The same on the
//!   CPU: [`particle_density_cpu`], [`particle_transmittance_cpu`].
//! * [`DofNode`] blurs an HDR slot into [`HDR_DOF`] by the scene camera's thin lens
//!   (depth of field, the talk's "heavy DOF"): each pixel's circle of confusion from
//!   the depth buffer, and a scatter-as-gather blur; built `with_layers`, the
//!   transparent layers blurred apart from the surface behind them and handed on
//!   ([`HDR_DOF_FRONT`], [`HDR_DOF_BEHIND`]); with a pinhole camera it copies. The
//!   same on the CPU: [`dof_cpu`], [`dof_layers_cpu`].
//! * [`MotionBlurNode`] smears an HDR slot into [`HDR_MOTION`] by the scene camera's
//!   motion over the shutter (the talk's "motion blur"): each pixel's motion from the
//!   depth buffer and the camera's displacement, and a scatter-as-gather blur along it;
//!   built with the layers, the transparent ones smeared by their own motion; with
//!   nothing moving it copies. The same on the CPU: [`motion_blur_cpu`],
//!   [`motion_blur_layers_cpu`].
//! * [`BloomNode`] adds the frame's brightest light, spread by a gaussian, into
//!   [`HDR_BLOOM`] (the talk's bloom, blurred at 160p like the fog): off by default,
//!   a copy. The same on the CPU: [`bloom_cpu`]; the full-resolution gaussian it
//!   approximates: [`bloom_exact`].
//! * [`TonemapNode`] maps HDR to the sRGB output: [`HDR`] by default,
//!   [`HDR_BLOOM`] in the standard frame ([`TonemapNode::reading`]).
//!
//! The light math on the CPU ([`splat_cpu`]) is what the GPU tests compare against.

#![warn(missing_docs)]

mod bloom;
mod dof;
mod fog;
mod forward;
mod fullscreen;
mod gloop;
pub mod layers;
mod mlaa;
mod motion_blur;
mod particle_volume;
mod particles;
mod splat;
mod tonemap;

pub use bloom::{
    bloom_cpu, bloom_exact, bloom_kernel, bloom_size, BloomNode, BloomParams, BLOOM_WGSL, HDR_BLOOM,
};
pub use dof::{
    dof_cpu, dof_layers_cpu, dof_tap, DofNode, DofParams, Layered, Lens, DOF_TILE, DOF_WGSL,
    HDR_DOF, HDR_DOF_BEHIND, HDR_DOF_FRONT,
};
pub use fog::{FogNode, FogParams, FOGGED, HDR_BEHIND, HDR_FRONT, SCATTER, SCATTER_BLUR};
pub use forward::{
    forward_source, ForwardNode, ForwardParams, AO_STRENGTH, DEPTH, DISTANCE_FORMAT, HDR, SKYLIGHT,
    TRANSPARENT, TRANSPARENT_DISTANCE, TRANSPARENT_VELOCITY, VELOCITY,
};
pub use gloop::{
    gloop_basis, gloop_coverage, gloop_field, gloop_kernel, gloop_source, GloopNode, GloopParams,
    GLOOP_COLOUR, GLOOP_SURFACE, GLOOP_WGSL, HDR_GLOOP,
};
pub use layers::{split_layers, COVERED, LAYER_SPLIT, SPLIT_WGSL};
pub use mlaa::{
    edge_area, mlaa_cpu, perceptual_luma, AaOff, Mlaa, MlaaNode, MlaaParams, AA_EDGES, AA_WEIGHTS,
    HDR_AA,
};
pub use motion_blur::{
    motion_blur_cpu, motion_blur_layers_cpu, motion_jitter, FrontLayer, Motion, MotionBlurNode,
    MotionBlurParams, HDR_MOTION, MOTION_BLUR_WGSL, MOTION_TILE,
};
pub use particle_volume::{
    particle_bounds, particle_density_cpu, particle_transmittance_cpu, ParticleVolumeNode,
    ParticleVolumeParams, MAX_TAU, PARTICLE_BOUNDS, PARTICLE_DENSITY, PARTICLE_VOLUME_WGSL,
};
pub use particles::{
    blackbody, heat_layer, heat_range, particle_layers_cpu, particles_source, sort_front_to_back,
    sprite_coverage, validate_sprites, ParticleParams, ParticlesNode, Sprite, SpriteError,
    BLACKBODY_WAVELENGTHS, HDR_PARTICLES, MAX_HEAT, MAX_SPEED, MAX_SPRITES, PARTICLES_WGSL,
    PARTICLE_HEAT, PARTICLE_LAYER, SPRITE_WGSL,
};
pub use splat::{
    slot_group, splat_cpu, splat_source, volume_desc, voxel_centre, SplatNode, SplatParams,
    Unshadowed, Visibility, GLOW_GAP, SH0, SH1,
};
pub use tonemap::{tonemap_cpu, TonemapNode, TonemapParams, LDR};

/// What readers of SH0, SH1 and the skylight volume require: 3D RGBA16F (a
/// replacement shadow or sky node must write them so).
pub const LIGHT_VOLUME: voxlight_graph::TextureNeeds =
    voxlight_graph::TextureNeeds::d3(voxlight_graph::wgpu::TextureFormat::Rgba16Float);
/// What readers of the HDR frame and the transparent layers require: 2D RGBA16F.
pub const HDR_TARGET: voxlight_graph::TextureNeeds =
    voxlight_graph::TextureNeeds::d2(voxlight_graph::wgpu::TextureFormat::Rgba16Float);

/// Splat shader body (needs the common WGSL before it and a visibility term after
/// it: [`splat_source`] assembles the three).
pub const SPLAT_WGSL: &str = include_str!("shaders/splat.wgsl");
/// Forward shading shader body (needs the common WGSL before it, and an AO term and a
/// skylight term after it: [`AO_WGSL`] or [`AO_OFF_WGSL`], [`SKYLIGHT_WGSL`] or
/// [`SKYLIGHT_OFF_WGSL`]).
pub const FORWARD_WGSL: &str = include_str!("shaders/forward.wgsl");
/// The forward pass's world-space AO term (`ao_visibility`), sampling the pyramid.
pub const AO_WGSL: &str = include_str!("shaders/ao.wgsl");
/// The forward pass's AO term when AO is off.
pub const AO_OFF_WGSL: &str = include_str!("shaders/ao_off.wgsl");
/// The forward pass's skylight term (`skylight_visibility`), sampling [`SKYLIGHT`].
pub const SKYLIGHT_WGSL: &str = include_str!("shaders/skylight.wgsl");
/// The forward pass's skylight term when the skylight volume is off.
pub const SKYLIGHT_OFF_WGSL: &str = include_str!("shaders/skylight_off.wgsl");
/// Single-scattering shader body (needs the common WGSL prepended).
pub const FOG_WGSL: &str = include_str!("shaders/fog.wgsl");
/// Tonemap shader.
pub const TONEMAP_WGSL: &str = include_str!("shaders/tonemap.wgsl");
/// MLAA shader: the `aa` node's edges, weights, blend and copy passes.
pub const MLAA_WGSL: &str = include_str!("shaders/mlaa.wgsl");
