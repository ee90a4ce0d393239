//! GPU tests of the sky sweep: the skylight volume against the same sweep on the CPU
//! over the pyramid read back, a shelf's shade on the floor under it, and the blur
//! carrying sky in under the shelf's edge.

mod common;

use voxlight_graph::{texel::decode_f16, Gpu};
use voxlight_lightvol::SKYLIGHT;
use voxlight_pyramid::PYRAMID;
use voxlight_scene::{Object, Scene, Shape, Transform};
use voxlight_shadow::{sky_cpu, trilinear, SkyNode, SkyParams};
use voxlight_voxel::Placement;

/// A floor with a shelf above its left half, lit by the sky alone.
fn shelf() -> Scene {
    let boxed = |size: [f32; 3], at: [f32; 3]| {
        let mut o = Object::new(Shape::Box { size });
        o.transform = Transform {
            translation: at,
            ..Default::default()
        };
        o
    };
    let mut s = Scene::builtin("slab").unwrap();
    s.lights.clear();
    s.sky.intensity = 1.0;
    s.objects = vec![
        boxed([12.0, 0.5, 8.0], [0.0, -0.25, 0.0]),
        boxed([5.0, 0.3, 8.0], [-3.5, 3.0, 0.0]),
    ];
    s.validate().unwrap();
    s
}

struct Run {
    sky: Vec<f32>,
    size: [u32; 3],
    coverage: (Vec<f32>, [u32; 3]),
    placement: Placement,
}

/// scene -> voxelize -> pyramid -> sky at a 160x88 coverage (skylight 80x44x8).
fn run(gpu: &Gpu, scene: &Scene, settings: &[(&str, &str)]) -> Run {
    let (g, placement) = common::graph(gpu, scene, SkyNode::new(), [160, 88], settings);
    let outputs = [SKYLIGHT.name(), PYRAMID.name()];
    let plan = g.plan(&outputs).unwrap();
    let (size, psize) = (plan.sizes[SKYLIGHT.name()], plan.sizes[PYRAMID.name()]);
    let mut cg = g.compile(gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    let sky = decode_f16(&cg.read_texture(gpu, SKYLIGHT, 0).unwrap())
        .chunks_exact(4)
        .map(|c| c[0])
        .collect();
    let cov = common::coverage(&cg, gpu, psize);
    Run {
        sky,
        size,
        coverage: (cov, psize),
        placement,
    }
}

#[test]
fn sky_sweep_matches_the_sweep_on_the_cpu() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    // no blur; the 3-tap kernel at its narrowest; its widest with taps between voxels
    for (spread, fade) in [("0", "0"), ("0.5", "0.01"), ("2", "0")] {
        let r = run(
            &gpu,
            &shelf(),
            &[("sky.spread", spread), ("sky.fade", fade)],
        );
        let p = SkyParams {
            spread: spread.parse().unwrap(),
            fade: fade.parse().unwrap(),
            ..Default::default()
        };
        let voxel: [f32; 3] = std::array::from_fn(|a| r.placement.extent[a] / r.size[a] as f32);
        let (cov, csize) = &r.coverage;
        let cpu = sky_cpu(&p, r.size, voxel, |q| trilinear(cov, *csize, q));
        let d: Vec<f32> = r.sky.iter().zip(&cpu).map(|(g, c)| (g - c).abs()).collect();
        let max = d.iter().cloned().fold(0.0, f32::max);
        let mean = d.iter().sum::<f32>() / d.len() as f32;
        let dark = cpu.iter().filter(|v| **v < 0.5).count();
        println!(
            "sky sweep (spread {spread}, fade {fade}) vs CPU: {} voxels ({dark} below 0.5), max |diff| {max:.4}, mean {mean:.5}",
            d.len()
        );
        assert!(dark > 5000, "only {dark} shaded voxels");
        // the sweep runs in f32 on both sides; the texture stores fp16 (~5e-4), and the
        // sampler's fixed-point weights perturb the coverage taps
        assert!(max <= 0.003 && mean <= 0.0005, "max {max}, mean {mean}");
    }
}

#[test]
fn a_shelf_shades_the_floor_under_it_and_not_beside_it() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    // at spread 2: the default 3, chosen against the reference on a sky-lit scene,
    // carries the shelf's shade 2.5 units out into the open too (measured: down to
    // 0.90 there, and up to 0.286 under the shelf)
    let r = run(&gpu, &shelf(), &[("sky.spread", "2")]);
    let (mut under, mut open) = (Vec::new(), Vec::new());
    let n = r.size.map(|v| v as usize);
    for (i, &v) in r.sky.iter().enumerate() {
        let id = [i % n[0], (i / n[0]) % n[1], i / (n[0] * n[1])];
        let p: [f32; 3] = std::array::from_fn(|a| {
            r.placement.origin[a] + (id[a] as f32 + 0.5) / n[a] as f32 * r.placement.extent[a]
        });
        // just above the floor, away from the shelf's edge (x in [-6, -1], y 3)
        if p[1] > 0.3 && p[1] < 0.8 && p[2].abs() < 2.0 {
            if p[0] > -5.0 && p[0] < -2.0 {
                under.push(v);
            } else if p[0] > 1.5 && p[0] < 5.0 {
                open.push(v);
            }
        }
    }
    let brightest = under.iter().cloned().fold(0.0, f32::max);
    let darkest = open.iter().cloned().fold(1.0, f32::min);
    println!(
        "sky over the floor: {} voxels under the shelf up to {brightest:.3}, {} in the open down to {darkest:.3}",
        under.len(),
        open.len()
    );
    assert!(under.len() > 10 && open.len() > 10);
    assert!(brightest < 0.3, "under the shelf: {brightest}");
    assert!(darkest > 0.95, "in the open: {darkest}");
}

#[test]
fn the_blur_carries_sky_in_under_the_shelf_edge() {
    // Without the blur each column sees only the sky straight above it; with it, the
    // floor under the shelf's edge (x = -1) gets some sky from beside the shelf.
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let edge = |spread: &str| {
        let r = run(&gpu, &shelf(), &[("sky.spread", spread)]);
        let n = r.size.map(|v| v as usize);
        let mut v = Vec::new();
        for (i, &s) in r.sky.iter().enumerate() {
            let id = [i % n[0], (i / n[0]) % n[1], i / (n[0] * n[1])];
            let p: [f32; 3] = std::array::from_fn(|a| {
                r.placement.origin[a] + (id[a] as f32 + 0.5) / n[a] as f32 * r.placement.extent[a]
            });
            if p[1] > 0.3 && p[1] < 0.8 && p[2].abs() < 2.0 && p[0] > -1.8 && p[0] < -1.2 {
                v.push(s);
            }
        }
        assert!(v.len() > 4);
        v.iter().sum::<f32>() / v.len() as f32
    };
    let (none, wide) = (edge("0"), edge("2"));
    println!(
        "floor just inside the shelf's edge: sky {none:.3} without the blur, {wide:.3} at spread 2"
    );
    assert!(none < 0.1, "without the blur: {none}");
    assert!(
        wide > none + 0.1,
        "the blur brought only {wide} against {none}"
    );
}
