//! The coverage pyramid (talk: "unswizzle, blur and downsample to a MIP pyramid":
//! 360p x 16 slices -> 180p x 16 -> 90p x 8 -> 45p x 4).
//!
//! [`PyramidNode`] unpacks the 4 RGBA voxelization targets into the full-resolution
//! [`COVERAGE`] volume (clamped to [0, 1]), then blurs and downsamples into the 3-level
//! [`PYRAMID`] volume. The first step halves x and y but keeps the 16 slices; the
//! next two halve all three axes, so the pyramid is an ordinary 3D mip chain whose
//! level the shaders pick with `textureSampleLevel` (the talk's "sneaky MIP-level
//! picking in w"). Reduced axes use the 4-tap `[1 3 3 1]/8` kernel, a blur and a 2:1
//! decimation in one.
//!
//! [`unswizzle_cpu`] and [`downsample_cpu`] are the same math on the CPU, for tests.

mod pyramid;

pub use pyramid::{
    downsample_cpu, unswizzle_cpu, CoverageFormat, PyramidNode, PyramidParams, COVERAGE, LEVELS,
    PYRAMID,
};

/// Unswizzle shader source.
pub const UNSWIZZLE_WGSL: &str = include_str!("shaders/unswizzle.wgsl");
/// Blur + downsample shader source.
pub const DOWNSAMPLE_WGSL: &str = include_str!("shaders/downsample.wgsl");
