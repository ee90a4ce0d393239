//! GPU test of the forward pass's world-space AO against the same sums on the CPU.
//!
//! No light but the sky: every pixel of a wall facing +z is `albedo * sky * AO`. The
//! CPU walks the talk's `DynamicAO` (four samples 1, 3, 7 and 15 steps out along the
//! normal bent towards +y, levels 0, 0, 1, 2, nothing outside the volume) through the
//! pyramid read back from the
//! GPU, and the two must agree; a shelf standing out of the wall must darken the wall
//! under it, and with AO off every wall pixel gets the whole sky.

mod common;

use common::trilinear;
use glam::Vec3;
use voxlight_graph::{texel::decode_f16, Gpu};
use voxlight_lightvol::HDR;
use voxlight_pyramid::PYRAMID;
use voxlight_scene::Scene;
use voxlight_voxel::Placement;

const W: u32 = 160;
const H: u32 = 90;
const ALBEDO: f32 = 0.8;
const SKY: f32 = 1.0;
const BEND: f32 = 0.75;
const STRENGTH: f32 = 2.0;

fn scene() -> Scene {
    common::wall_with_shelf(ALBEDO, SKY)
}

/// One pyramid level read back: texels (x fastest) and size.
type Level = (Vec<f32>, [u32; 3]);

/// scene -> voxelize -> pyramid; unshadowed splat -> forward, at a 160x88 coverage.
/// Returns the HDR image, the pyramid's levels and the volume placement.
fn run(gpu: &Gpu, s: &Scene, strength: f32) -> (Vec<f32>, Vec<Level>, Placement) {
    let strength = strength.to_string();
    let settings = [
        ("forward.ao_strength", strength.as_str()),
        ("forward.ao_bend", "0.75"),
    ];
    let outputs = [HDR.name(), PYRAMID.name()];
    let (cg, placement, sizes) = common::run_sky_lit(gpu, s, [W, H], false, &settings, &outputs);
    let base = sizes[PYRAMID.name()];
    let hdr = decode_f16(&cg.read_texture(gpu, HDR, 0).unwrap());
    let levels = (0..3)
        .map(|m| {
            let raw = cg.read_texture(gpu, PYRAMID, m).unwrap();
            let size = [
                (base[0] >> m).max(1),
                (base[1] >> m).max(1),
                (base[2] >> m).max(1),
            ];
            let texels = (size[0] * size[1] * size[2]) as usize;
            // R32Float, or RGBA16F where R32F cannot be filtered: take channel 0
            let v: Vec<f32> = if raw.len() == texels * 4 {
                bytemuck::cast_slice::<u8, f32>(&raw).to_vec()
            } else {
                decode_f16(&raw).chunks_exact(4).map(|c| c[0]).collect()
            };
            (v, size)
        })
        .collect();
    (hdr, levels, placement)
}

/// The AO the forward pass should compute at wall point `p` (normal +z).
fn ao_cpu(levels: &[Level], placement: &Placement, p: Vec3) -> f32 {
    let dims = Vec3::new(
        levels[0].1[0] as f32,
        levels[0].1[1] as f32,
        levels[0].1[2] as f32,
    );
    // one voxel along the normal (+z), then bent up by BEND times its world length
    let along = Vec3::Z * placement.extent / dims;
    let mut step = (along + Vec3::Y * BEND * along.length()) / placement.extent;
    let mut uvw = (p - placement.origin) / placement.extent + step;
    let mut ao = 0.0;
    for lod in [0usize, 0, 1, 2] {
        if uvw.cmpge(Vec3::ZERO).all() && uvw.cmple(Vec3::ONE).all() {
            ao += trilinear(&levels[lod].0, levels[lod].1, 1, 0, uvw);
        }
        step *= 2.0;
        uvw += step;
    }
    (1.0 - ao * STRENGTH).clamp(0.0, 1.0)
}

#[test]
fn ao_matches_the_same_sums_on_the_cpu_and_darkens_under_a_shelf() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let (hdr, levels, placement) = run(&gpu, &s, STRENGTH);
    let (flat, _, _) = run(&gpu, &s, 0.0);
    let (mut worst, mut checked) = (0.0f32, 0);
    // the least-darkened pixel under the shelf, the most-darkened one far from it
    let (mut near, mut far) = (0.0f32, f32::MAX);
    let (mut n_near, mut n_far) = (0usize, 0usize);
    for (p, i) in common::wall_pixels(&s, [W, H]) {
        let gpu_ao = hdr[i] / (ALBEDO * SKY);
        let want = ao_cpu(&levels, &placement, p);
        let err = (gpu_ao - want).abs();
        worst = worst.max(err);
        checked += 1;
        assert!(err <= 0.01, "wall point {p}: GPU AO {gpu_ao} != CPU {want}");
        // with AO off, the wall gets the whole sky
        assert!(
            (flat[i] / (ALBEDO * SKY) - 1.0).abs() < 2e-3,
            "flat {}",
            flat[i]
        );
        if p.x > -3.5 && p.x < -0.5 && p.y > 0.2 && p.y < 0.8 {
            near = near.max(gpu_ao);
            n_near += 1;
        } else if (p.x + 2.0).abs() > 6.0 || p.y < -2.0 {
            far = far.min(gpu_ao);
            n_far += 1;
        }
    }
    println!(
        "AO: {checked} wall pixels within {worst:.2e} of the CPU sums; under the shelf at most {near:.3} ({n_near} pixels), away from it at least {far:.3} ({n_far} pixels)"
    );
    assert!(checked > 200, "{checked} wall pixels");
    assert!(
        // measured 9 and 708 of the pixels sampled
        n_near >= 6 && n_far >= 100,
        "too few pixels under the shelf ({n_near}) or away from it ({n_far})"
    );
    // under the shelf the four samples find it and AO saturates to black; far from
    // it they find next to nothing (measured 0.000 and 0.977: the bent samples of the
    // wall below the shelf rise towards it)
    assert!(
        near <= 0.05 && far >= 0.95,
        "the shelf should darken the wall under it: {near} vs {far}"
    );
}
