//! Shadows for the light volume (talk: "in a quick hack we just sampled the voxel
//! texture 24 times towards the light. It was fast! Real raycast shadows FTW!").
//!
//! [`Gather`] is the raymarched visibility used while each light is splatted: from a
//! voxel, 24 trilinear taps of the coverage pyramid toward the light, at most
//! `max_length` (0.875) of the volume away; occlusion accumulates wherever coverage
//! *rises* along the march, and the light is scaled by `saturate(1 - occ * 0.75)`.
//! [`gather_node`] is the `shadow` node: a splat with this visibility, writing
//! `sh0`/`sh1`. Another propagation technique replaces that node by writing the same
//! two slots (`Graph::replace("shadow", ...)`).
//!
//! [`gather_cpu`] is the same march on the CPU, for tests.

mod gather;

pub use gather::{gather_cpu, gather_node, Gather, GatherParams};

/// The gather's WGSL (`fn visibility`), appended to the splat shader.
pub const GATHER_WGSL: &str = include_str!("shaders/gather.wgsl");
