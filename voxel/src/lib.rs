//! Scene upload and voxelization: the first two nodes of the LBP2 frame.
//!
//! * [`SceneNode`] uploads the tessellated scene, its materials and lights, and the
//!   camera to GPU buffers (slots in [`slots`]).
//! * [`VoxelizeNode`] places the volume in world space ([`Placement`]: fitted to the
//!   scene, origin snapped to whole snapping units of 8 x 8 x 4 voxels, clamped to a maximum extent) and renders the
//!   scene once with an orthographic camera into 4 RGBA16F targets = 16 slices of
//!   *coverage* (talk: "render to 360p x 4MRTs -> 16 slices in one pass"), each
//!   front-facing fragment adding `saturate(zthick - abs(slice - zcen)) * alpha`.
//!
//! The GPU layouts every later node shares ([`gpu`], `shaders/common.wgsl`) live here
//! because this is where they are produced.

#![warn(missing_docs)]

pub mod gpu;
mod placement;
mod scene_node;
pub mod slots;
mod voxelize;

pub use placement::{Placement, SNAP_CELLS};
pub use scene_node::SceneNode;
pub use voxelize::{coverage_cpu, coverage_cpu_facing, VoxelParams, VoxelizeNode, SLICES};

/// WGSL structs and helpers shared by every node (include-only: no entry points).
pub const COMMON_WGSL: &str = include_str!("shaders/common.wgsl");
/// How far towards a sun the splat reaches, in volume extents: a sun's texture-space
/// `to_light` is its direction over the extent times this (`SUN_REACH` in
/// [`COMMON_WGSL`]), far past the volume, so a march clamped to its longest length
/// runs that whole length.
pub const SUN_REACH: f32 = 1000.0;
/// The voxelization shader (without [`COMMON_WGSL`], which is prepended at build).
pub const VOXELIZE_WGSL: &str = include_str!("shaders/voxelize.wgsl");

/// `COMMON_WGSL` followed by `body`: how every voxlight shader is assembled.
pub fn with_common(body: &str) -> String {
    format!("{COMMON_WGSL}\n{body}")
}
