//! # voxlight-reference: the CPU ground truth
//!
//! A small ray tracer that computes, without approximation, the quantities
//! the voxlight pipeline approximates with voxels, so that every node can be
//! measured against its own truth.
//!
//! ## What is computed
//!
//! For each surface seen through a pixel centre (see Transparency), with `N` the
//! interpolated vertex normal flipped to face the viewer, `V` the unit
//! vector to the camera, and for each point light `c = colour * intensity`,
//! `f` the light's falloff curve at `d / radius` (`PointLight::falloff`: by default
//! `1 - d / radius`, 0 from the radius on), `L` towards the light, `v` its
//! visibility:
//!
//! * **direct**: `albedo c f² max(0, N·L) v + specular c f² max(0, N·H)^22 [N·L > 0] v`
//!   with `H = normalize(L + V)`; the sun likewise with `f = 1` and
//!   `L = -direction`. Shadow rays go to the exact light point, so this term
//!   is deterministic. Each glow light (an emissive object with a `glow`
//!   radius, `Scene::glows`) likewise, with `c` its emissive colour, `L`
//!   toward its shape's nearest point and `f = 1 - d / glow` of the distance
//!   `d` to it, shadowed by a ray to that point through everything but its own
//!   object (as the frame's splat shadows it by default, `shadow.glow_shadows`),
//!   and not on its own object.
//! * **sky**: `albedo * sky.colour * sky.intensity * S`, `S` the
//!   cosine-weighted fraction of the hemisphere about `N` that reaches the
//!   sky (Monte Carlo, stratified).
//! * **emissive**: `+ emissive`.
//! * **fog** (single scattering in a homogeneous medium of extinction
//!   `sigma = fog_density`, albedo 1, isotropic phase `1 / 4π`): the surface
//!   radiance is multiplied by `exp(-sigma t_hit)` and
//!   `∫_0^t_hit exp(-sigma s) sigma / (4π) Σ c f(x(s))² v(x(s)) ds` is added
//!   (to infinity for rays that miss). The light path from a light to a
//!   scattering point (or a surface) is not attenuated: the falloff stands
//!   in for it, as in the pipeline. Glows scatter too, shadowed by rays to their
//!   shapes' nearest points. The sky
//!   does not scatter into the fog.
//! * The background is black.
//!
//! ## Transparency
//!
//! A camera ray composites every surface it meets, nearest first: each
//! surface's radiance (direct, sky and emissive) is weighted by its `alpha`
//! times the product of `1 - alpha` over the surfaces in front of it, and the
//! fog between two surfaces by that product, up to the first opaque surface
//! (or until less than 1e-4 of the ray is left, at most 64 surfaces). The
//! pipeline's forward pass blends the surfaces the same way (and its fog
//! node dims all of a pixel's transparent layers to their mean distance).
//! Alpha-0 surfaces are skipped; a face lying on another
//! object's face (a block standing on a floor) is still met, in either order;
//! a second triangle of one object at the same distance (a shared edge) is
//! not.
//! Shadow, sky and fog-shadow rays are multiplied by `1 - alpha` for every
//! surface (triangle) they cross, so a closed object of opacity `alpha`
//! attenuates by `(1 - alpha)²`; `alpha = 1` blocks. Crossings of one object
//! at the same distance (a ray through an edge shared by two triangles) count
//! once.
//!
//! ## Convergence
//!
//! One Monte Carlo *pass* of a pixel traces `sky_strata²` stratified
//! cosine-weighted sky rays and, per light, `fog_strata` fog points sampled
//! proportionally to `exp(-sigma s)` and stratified. Passes run in batches
//! until the relative standard error of the pixel luminance,
//! `se / max(mean, error_floor)`, is at most
//! [`Settings::target_rel_error`] (and at least `min_samples` passes ran), or
//! `max_samples` is reached. Each pixel has its own random stream seeded by
//! a hash of `(seed, x, y)`, so images are reproducible and independent of
//! the thread count.
//!
//! ## Geometry
//!
//! The scene's tessellation ([`voxlight_scene::Scene::mesh`]) is traced, so
//! spheres and cylinders are the same polygons the GPU rasterises. A binned
//! SAH BVH with Möller–Trumbore triangles serves closest-hit and
//! transmittance queries.
//!
//! ## Example
//!
//! ```
//! use voxlight_reference::{metrics, render, Settings, Terms};
//! use voxlight_scene::Scene;
//!
//! let scene = Scene::builtin("cornell")?;
//! let settings = Settings { target_rel_error: 0.05, ..Settings::new(16, 9) };
//! let truth = render(&scene, &settings, None)?;
//! assert_eq!(truth.pixels.len(), 16 * 9);
//! // Only the sky term, for judging an ambient-occlusion node:
//! let sky = render(&scene, &settings.clone().with_terms(Terms::SKY), None)?;
//! let m = metrics::compare(&truth, &truth.pixels, 1.0)?;
//! assert_eq!(m.rmse, 0.0);
//! # let _ = sky;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Modules
//!
//! [`render`] (and [`render_cached`]), [`tonemap`] and the writers, and
//! [`metrics`] for comparing images.

#![warn(missing_docs)]

mod bvh;
mod cache;
mod error;
pub mod metrics;
mod occluders;
mod output;
mod render;
mod sampling;
mod settings;

pub use cache::{
    cache_key, cache_path, read_image, render_cached, render_cached_with_occluders,
    render_cached_with_progress, write_image,
};
pub use error::RefError;
pub use occluders::{Occluders, MAX_TAU};
pub use output::{
    encode_rgba8_png, filmic, srgb_encode, tonemap, write_exr, write_file, write_png, write_rgb8,
};
pub use render::{
    camera_ray, check_particles_camera, composite_particles, lens_point, lens_ray, pixel_time,
    rays_a_side, render, render_sky_visibility, render_with_occluders, Image, Particle, Report,
    LENS_GRID, MAX_MOTION_SAMPLES, MOTION_GRID, SPECULAR_POWER,
};
pub use settings::{Settings, Terms};
