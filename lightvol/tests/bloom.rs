//! GPU tests of the bloom: the node against `bloom_cpu` over the frame read back, its
//! strength 0 an exact copy, and named bad settings.

mod common;

use voxlight_graph::Gpu;
use voxlight_lightvol::{bloom_cpu, BloomNode, BloomParams, HDR, HDR_BLOOM};
use voxlight_scene::Scene;

const W: u32 = 120;
const H: u32 = 68;

/// [`common::boxes_before_wall`], its boxes glowing far past white.
fn scene() -> Scene {
    let mut s = common::boxes_before_wall();
    s.objects[1].material.emissive = [30.0, 12.0, 4.0];
    s.objects[2].material.emissive = [2.0, 6.0, 9.0];
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

fn run(gpu: &Gpu, s: &Scene, set: &[(&str, &str)]) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    let outputs = [HDR_BLOOM.name(), HDR.name()];
    let cg = common::run_post(gpu, s, [W, H], BloomNode::reading(HDR), set, &outputs);
    (
        common::read_rgba(gpu, &cg, HDR),
        common::read_rgba(gpu, &cg, HDR_BLOOM),
    )
}

#[test]
fn the_bloom_matches_the_cpu_and_strength_0_copies() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let params = BloomParams {
        strength: 0.4,
        threshold: 1.0,
        sigma: 5.0,
        height: 30,
    };
    let (hdr, out) = run(
        &gpu,
        &s,
        &[
            ("bloom.strength", "0.4"),
            ("bloom.sigma", "5"),
            ("bloom.height", "30"),
        ],
    );
    let cpu = bloom_cpu(&hdr, [W, H], &params);
    let (mut worst, mut glowing) = (0.0f32, 0usize);
    for (i, (got, want)) in out.iter().zip(&cpu).enumerate() {
        for c in 0..4 {
            let err = (got[c] - want[c]).abs() / (want[c].abs() + 0.01);
            worst = worst.max(err);
            assert!(
                err <= 5e-3,
                "pixel ({}, {}) channel {c}: GPU {got:?} != CPU {want:?}",
                i as u32 % W,
                i as u32 / W
            );
        }
        glowing += usize::from(want[0] - hdr[i][0] > 0.01);
    }
    println!("bloom: within {worst:.1e} of the CPU; {glowing} pixels brightened by more than 0.01");
    assert!(glowing > 500, "{glowing} pixels bloomed");

    // off: the input bit for bit
    let (hdr, out) = run(&gpu, &s, &[]);
    assert_eq!(out, hdr, "strength 0 copies");
}

#[test]
fn bad_bloom_settings_are_named() {
    use voxlight_graph::Node;
    let mut n = BloomNode::reading(HDR);
    for (k, v) in [
        ("strength", "-1"),
        ("strength", "17"),
        ("threshold", "-0.5"),
        ("sigma", "0.5"),
        ("sigma", "65"),
        ("height", "0"),
    ] {
        let e = n
            .set_param(k, v)
            .err()
            .unwrap_or_else(|| panic!("{k}={v} accepted"));
        assert!(e.to_string().contains(&format!("bloom.{k}")), "{e}");
    }
}
