//! GPU tests of the bloom: the node against `bloom_cpu` over the frame read back, its
//! strength 0 an exact copy, and named bad settings.

mod common;

use common::boxed;
use voxlight_graph::{texel::decode_f16, Gpu, Graph};
use voxlight_lightvol::{
    bloom_cpu, BloomNode, BloomParams, ForwardNode, SplatNode, HDR, HDR_BLOOM,
};
use voxlight_scene::{PointLight, Scene};
use voxlight_voxel::{SceneNode, VoxelizeNode};

const W: u32 = 120;
const H: u32 = 68;

/// A lit wall with two small blocks glowing far past white in front of it.
fn scene() -> Scene {
    let mut wall = boxed([20.0, 12.0, 0.2], [0.0, 0.0, -3.0]);
    wall.material.albedo = [0.7, 0.7, 0.7];
    let mut hot = boxed([0.4, 0.4, 0.4], [-1.5, -0.5, 2.0]);
    hot.material.emissive = [30.0, 12.0, 4.0];
    let mut warm = boxed([0.6, 0.3, 0.3], [2.0, 1.0, 0.0]);
    warm.material.emissive = [2.0, 6.0, 9.0];
    let mut s = Scene {
        objects: vec![wall, hot, warm],
        lights: vec![PointLight {
            position: [0.0, 2.5, 5.0],
            colour: [1.0, 0.9, 0.8],
            intensity: 3.0,
            radius: 14.0,
            falloff: Default::default(),
        }],
        ..Default::default()
    };
    s.sky.intensity = 0.3;
    s.camera.position = [0.0, 0.0, 10.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

fn run(gpu: &Gpu, s: &Scene, set: &[(&str, &str)]) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    let mut g = Graph::new();
    g.add(SceneNode::new(s, W as f32 / H as f32).unwrap())
        .unwrap();
    g.add(VoxelizeNode::new(s)).unwrap();
    g.add(SplatNode::unshadowed()).unwrap();
    g.add(ForwardNode::new(W, H)).unwrap();
    g.add(BloomNode::reading(HDR)).unwrap();
    for (k, v) in [("voxelize.width", "96"), ("voxelize.height", "54")]
        .iter()
        .chain(set)
    {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    let outputs = [HDR_BLOOM.name(), HDR.name()];
    let mut cg = g.compile(gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    let rgba = |v: Vec<f32>| v.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
    (
        rgba(decode_f16(&cg.read_texture(gpu, HDR, 0).unwrap())),
        rgba(decode_f16(&cg.read_texture(gpu, HDR_BLOOM, 0).unwrap())),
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
