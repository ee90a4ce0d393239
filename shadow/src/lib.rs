//! Shadows for the light volume: two visibility terms for the `shadow` splat node
//! (a [`voxlight_lightvol::SplatNode`], which splats every light into `sh0`/`sh1`),
//! and the sky sweep.
//!
//! * [`Gather`], the talk's ("in a quick hack we just sampled the voxel texture 24
//!   times towards the light. It was fast! Real raycast shadows FTW!"): from each
//!   voxel, 24 samples (23 trilinear taps of the coverage pyramid, `i = 24 ..= 2`,
//!   the talk's loop) toward each light, at most
//!   `max_length` (0.875) of the volume away; occlusion accumulates wherever coverage
//!   *rises* along the march, and the light is scaled by `saturate(1 - occ * 0.75)`.
//!   [`gather_node`] builds it.
//! * [`Smear`], the propagation the talk planned first ("was planning to then 'smear'
//!   this (propagate light) in multiple steps"): the occlusion toward every light is
//!   built by doubling passes over the light volume, `2^passes` samples per ray for
//!   one filtered pyramid tap and 9 storage-buffer loads per pass and voxel, then the
//!   splat looks it up. [`smear_node`] builds it
//!   (`--set shadow.technique=smear`).
//!
//! [`SkyNode`] is the talk's sky sweep (its closing aside): a skylight volume filled one
//! layer (a row in y) at a time from the top, which the forward pass reads with
//! `forward.skylight=true` to darken the sky ambient where the sky above is blocked.
//!
//! Another technique replaces the node by writing the same two slots
//! (`Graph::replace("shadow", ...)`). [`gather_cpu`] and [`smear_cpu`] are the same
//! math on the CPU, for tests.

#![warn(missing_docs)]

mod gather;
mod sky;
mod smear;

pub use gather::{gather_cpu, gather_node, Gather, GatherParams};
pub use sky::{sky_cpu, SkyNode, SkyParams};
pub use smear::{
    smear_cpu, smear_node, smear_visibility, toward, trilinear, Combine, Smear, SmearParams,
};

/// The gather's WGSL (`fn visibility`), appended to the splat shader.
pub const GATHER_WGSL: &str = include_str!("shaders/gather.wgsl");
/// The smear's propagation passes (`base`, `double`; needs the common WGSL before it).
pub const SMEAR_WGSL: &str = include_str!("shaders/smear.wgsl");
/// The smear's `fn visibility`, appended to the splat shader: a lookup of the passes'
/// result.
pub const SMEAR_VIS_WGSL: &str = include_str!("shaders/smear_vis.wgsl");
/// The sky sweep's passes (`fill`, one layer per dispatch, and `store`; needs the common
/// WGSL before it).
pub const SKY_WGSL: &str = include_str!("shaders/sky.wgsl");
