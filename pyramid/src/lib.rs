//! The coverage pyramid (talk: "unswizzle, blur and downsample to a MIP pyramid":
//! 360p x 16 slices -> 180p x 16 -> 90p x 8 -> 45p x 4).
//!
//! [`PyramidNode`] builds the [`PYRAMID`] volume, up to 3 levels (as many as its readers
//! sample), from the 4 RGBA voxelization targets. Its first pass unswizzles them (slice = 4 x layer + channel, clamped to
//! [0, 1]), blurs and downsamples at once: it halves x and y but keeps the 16 slices.
//! The next two halve all three axes, so the pyramid is an ordinary 3D mip chain whose
//! level the shaders pick with `textureSampleLevel` (the talk's "sneaky MIP-level
//! picking in w"). Reduced axes use the 4-tap `[1 3 3 1]/8` kernel, a blur and a 2:1
//! decimation in one.
//!
//! [`UnswizzleNode`] writes the full-resolution [`COVERAGE`] volume on its own, for
//! graphs that read it (the lit frame does not).
//!
//! [`unswizzle_cpu`] and [`downsample_cpu`] are the same math on the CPU, for tests, and
//! [`trilinear_cpu`] is how the shaders' linear samplers filter a volume.

#![warn(missing_docs)]

mod pyramid;

/// Trilinear filtering of channel `channel` of a volume of `size` with `channels`
/// values per texel (x fastest) at texture coordinate `uvw`: texel centres at
/// `(i + 0.5) / n`, clamped to the edge, as the nodes' linear samplers filter (up to
/// the sampler's fixed-point weights).
///
/// # Panics
///
/// If a side of `size` is 0, `channel >= channels`, or `data` holds fewer than
/// `size[0] * size[1] * size[2] * channels` values: it is a mirror for tests,
/// called on volumes the caller made.
pub fn trilinear_cpu(
    data: &[f32],
    size: [u32; 3],
    channels: usize,
    channel: usize,
    uvw: [f32; 3],
) -> f32 {
    let n = size.map(|v| v as usize);
    let (mut lo, mut hi, mut t) = ([0usize; 3], [0usize; 3], [0f32; 3]);
    for a in 0..3 {
        let x = (uvw[a] * n[a] as f32 - 0.5).clamp(0.0, (n[a] - 1) as f32);
        lo[a] = (x.floor() as usize).min(n[a] - 1);
        hi[a] = (lo[a] + 1).min(n[a] - 1);
        t[a] = x - lo[a] as f32;
    }
    let at = |i: usize, j: usize, k: usize| data[((k * n[1] + j) * n[0] + i) * channels + channel];
    let mut v = 0.0;
    for (k, wz) in [(lo[2], 1.0 - t[2]), (hi[2], t[2])] {
        for (j, wy) in [(lo[1], 1.0 - t[1]), (hi[1], t[1])] {
            for (i, wx) in [(lo[0], 1.0 - t[0]), (hi[0], t[0])] {
                v += wx * wy * wz * at(i, j, k);
            }
        }
    }
    v
}

pub use pyramid::{
    downsample_cpu, unswizzle_cpu, CoverageFormat, PyramidNode, PyramidParams, UnswizzleNode,
    COVERAGE, LEVELS, PYRAMID,
};

/// Unswizzle shader source ([`UnswizzleNode`]).
pub const UNSWIZZLE_WGSL: &str = include_str!("shaders/unswizzle.wgsl");
/// Level 0 shader source: unswizzle, blur and downsample in one pass.
pub const LEVEL0_WGSL: &str = concat!(
    include_str!("shaders/taps.wgsl"),
    include_str!("shaders/level0.wgsl")
);
/// Blur + downsample shader source (levels 1 and 2).
pub const DOWNSAMPLE_WGSL: &str = concat!(
    include_str!("shaders/taps.wgsl"),
    include_str!("shaders/downsample.wgsl")
);
