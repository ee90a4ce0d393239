//! GPU test of the forward pass's skylight lookups against the same sums on the CPU.
//!
//! No light but the sky, the skylight volume on: every pixel of a wall facing +z is
//! `albedo * sky * S`, with `S` the mean of `forward.skylight_samples` lookups of the
//! skylight volume (read back from the GPU) at 1, 3, 7 and 15 times
//! `forward.skylight_offset` of its voxels off the wall along the normal, 1 outside
//! the volume. A shelf standing out of the wall shades the volume under it, so the
//! lookups differ from pixel to pixel.

mod common;

use common::trilinear;
use glam::Vec3;
use voxlight_graph::{texel::decode_f16, Gpu};
use voxlight_lightvol::{HDR, SKYLIGHT};
use voxlight_scene::Scene;
use voxlight_voxel::Placement;

const W: u32 = 160;
const H: u32 = 90;
const ALBEDO: f32 = 0.8;

/// The wall and shelf of `tests/ao.rs`, under a sky of 1.
fn scene() -> Scene {
    common::wall_with_shelf(ALBEDO, 1.0)
}

/// The HDR image, the skylight volume (channel 0) with its size, and the placement.
fn run(
    gpu: &Gpu,
    s: &Scene,
    samples: u32,
    offset: f32,
) -> (Vec<f32>, (Vec<f32>, [u32; 3]), Placement) {
    let (samples, offset) = (samples.to_string(), offset.to_string());
    let settings = [
        ("forward.skylight", "true"),
        ("forward.skylight_samples", samples.as_str()),
        ("forward.skylight_offset", offset.as_str()),
    ];
    let outputs = [HDR.name(), SKYLIGHT.name()];
    let (cg, placement, sizes) = common::run_sky_lit(gpu, s, [W, H], true, &settings, &outputs);
    let size = sizes[SKYLIGHT.name()];
    let hdr = decode_f16(&cg.read_texture(gpu, HDR, 0).unwrap());
    let sky: Vec<f32> = decode_f16(&cg.read_texture(gpu, SKYLIGHT, 0).unwrap())
        .chunks_exact(4)
        .map(|c| c[0])
        .collect();
    (hdr, (sky, size), placement)
}

/// The sky visibility the forward pass should compute at wall point `p` (normal +z).
fn skylight_cpu(
    sky: &(Vec<f32>, [u32; 3]),
    placement: &Placement,
    p: Vec3,
    samples: u32,
    offset: f32,
) -> f32 {
    let dims = Vec3::new(sky.1[0] as f32, sky.1[1] as f32, sky.1[2] as f32);
    let base = (p - placement.origin) / placement.extent;
    let mut reach = 1.0;
    let mut sum = 0.0;
    for _ in 0..samples {
        let uvw = base + Vec3::Z / dims * (offset * reach);
        sum += if uvw.cmpge(Vec3::ZERO).all() && uvw.cmple(Vec3::ONE).all() {
            trilinear(&sky.0, sky.1, 1, 0, uvw)
        } else {
            1.0
        };
        reach = 2.0 * reach + 1.0;
    }
    sum / samples as f32
}

#[test]
fn skylight_lookups_match_the_same_means_on_the_cpu() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    // the defaults (two lookups, offset 1), one, and four at offset 0.5
    for (samples, offset) in [(2u32, 1.0f32), (1, 1.0), (4, 0.5)] {
        let (hdr, sky, placement) = run(&gpu, &s, samples, offset);
        let (mut worst, mut checked) = (0.0f32, 0);
        let (mut lo, mut hi) = (f32::MAX, f32::MIN);
        for (p, i) in common::wall_pixels(&s, [W, H]) {
            let got = hdr[i] / ALBEDO;
            let want = skylight_cpu(&sky, &placement, p, samples, offset);
            let err = (got - want).abs();
            worst = worst.max(err);
            (lo, hi) = (lo.min(want), hi.max(want));
            checked += 1;
            assert!(
                err <= 0.01,
                "{samples} lookups, offset {offset}: wall point {p}: GPU {got} != CPU {want}"
            );
        }
        println!(
            "skylight, {samples} lookups at offset {offset}: {checked} wall pixels within {worst:.2e} of the CPU means, which range {lo:.3} to {hi:.3}"
        );
        assert!(checked > 200, "{checked} wall pixels");
        // the shelf's shade must reach the lookups, or the test compares constants
        assert!(hi - lo > 0.1, "the means range only {lo} to {hi}");
    }
}
