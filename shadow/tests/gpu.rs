//! GPU tests: a light behind an opaque slab leaves the voxels in its shadow dark and
//! those beside it lit; walls thinner than a coverage pixel leak light (the talk's
//! known failure), with both techniques.

mod common;

use glam::Vec3;
use voxlight_graph::{texel::decode_f16, Gpu};
use voxlight_lightvol::{voxel_centre, SplatNode, SH0};
use voxlight_scene::Scene;
use voxlight_shadow::{gather_node, smear_node};

/// The SH0 volume (RGBA, x fastest) of `scene` with the `shadow` node's `technique`.
fn sh0_with(
    gpu: &Gpu,
    scene: &Scene,
    technique: &str,
) -> (Vec<f32>, voxlight_voxel::Placement, [u32; 3]) {
    let shadowed = technique != "unshadowed";
    // with the renderer's fallback where R32F coverage cannot be filtered
    let (g, placement) = match technique {
        "gather" => common::graph(
            gpu,
            scene,
            gather_node(Default::default()).unwrap(),
            [160, 90],
            &[],
        ),
        "smear" => common::graph(
            gpu,
            scene,
            smear_node(Default::default()).unwrap(),
            [160, 90],
            &[],
        ),
        _ => common::graph(gpu, scene, SplatNode::unshadowed(), [160, 90], &[]),
    };
    let plan = g.plan(&[SH0.name()]).unwrap();
    // the unshadowed splat reads no coverage: the pyramid is culled
    assert_eq!(plan.culled.contains(&"pyramid".to_string()), !shadowed);
    let size = plan.sizes["sh0"];
    let mut cg = g
        .compile(gpu, &[SH0.name()])
        .unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    (
        decode_f16(&cg.read_texture(gpu, SH0, 0).unwrap()),
        placement,
        size,
    )
}

/// Every light-volume voxel the light reaches (at least 0.2 of its unshadowed green):
/// its centre and its green with `technique` over its green unshadowed.
fn ratios(gpu: &Gpu, scene: &Scene, technique: &str) -> Vec<(Vec3, f32)> {
    let (lit, placement, size) = sh0_with(gpu, scene, technique);
    let (free, _, _) = sh0_with(gpu, scene, "unshadowed");
    let mut out = Vec::new();
    for z in 0..size[2] {
        for y in 0..size[1] {
            for x in 0..size[0] {
                let i = ((z * size[1] + y) * size[0] + x) as usize;
                let (a, b) = (lit[i * 4 + 1], free[i * 4 + 1]);
                // too far from the light to measure below 0.2
                if b >= 0.2 {
                    out.push((voxel_centre(&placement, size, [x, y, z]), a / b));
                }
            }
        }
    }
    out
}

/// Behind the slab (x in [-0.25, 0.25], y in [0, 6], z in [-3, 3]) from the light at
/// x = -3, near the light's axis.
fn behind(p: Vec3, light: Vec3) -> bool {
    p.x > 1.0 && p.x < 2.5 && (p.y - light.y).abs() < 1.0 && (p.z - light.z).abs() < 1.0
}

#[test]
fn slab_casts_a_shadow() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::builtin("slab").unwrap();
    let light = Vec3::from(scene.lights[0].position);
    let (mut shadow_ratio, mut beside_ratio) = (Vec::new(), Vec::new());
    for (p, r) in ratios(&gpu, &scene, "gather") {
        if behind(p, light) {
            shadow_ratio.push(r);
        } else if p.x < -1.0 && p.x > -2.5 && p.y > 0.8 {
            if r < 0.9 && std::env::var("VOXLIGHT_DEBUG").is_ok() {
                println!("dark beside voxel at {p}: {r}");
            }
            beside_ratio.push(r);
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    let max = |v: &[f32]| v.iter().cloned().fold(f32::MIN, f32::max);
    let min = |v: &[f32]| v.iter().cloned().fold(f32::MAX, f32::min);
    println!(
        "behind the slab: {} voxels, lit/unshadowed mean {:.3} max {:.3}; beside: {} voxels, mean {:.3} min {:.3}",
        shadow_ratio.len(),
        mean(&shadow_ratio),
        max(&shadow_ratio),
        beside_ratio.len(),
        mean(&beside_ratio),
        min(&beside_ratio)
    );
    assert!(shadow_ratio.len() > 10 && beside_ratio.len() > 10);
    // one opaque layer counted once: the talk's strength .75 leaves 1 - .75 = 25%
    // (fp16 storage of both volumes: ~1e-3 relative)
    let (m, hi) = (mean(&shadow_ratio), max(&shadow_ratio));
    assert!(
        (m - 0.25).abs() < 0.01 && hi < 0.26,
        "behind the slab: mean {m}, max {hi}; expected 0.25"
    );
    let lo = min(&beside_ratio);
    assert!(lo > 0.99, "light side darkened to {lo}");
}

/// Mean lit/unshadowed ratio (green) of the light-volume voxels behind the slab, on
/// the light's axis, for a slab `thickness` thick.
fn leak(gpu: &Gpu, technique: &str, thickness: f32) -> f32 {
    let mut scene = Scene::builtin("slab").unwrap();
    let slab = scene
        .objects
        .iter_mut()
        .find(|o| o.name.as_deref() == Some("slab"))
        .unwrap();
    slab.shape = voxlight_scene::Shape::Box {
        size: [thickness, 6.0, 6.0],
    };
    let light = Vec3::from(scene.lights[0].position);
    let ratios: Vec<f32> = ratios(gpu, &scene, technique)
        .into_iter()
        .filter(|(p, _)| behind(*p, light))
        .map(|(_, r)| r)
        .collect();
    assert!(ratios.len() > 10, "{} voxels behind the slab", ratios.len());
    ratios.iter().sum::<f32>() / ratios.len() as f32
}

#[test]
fn walls_thinner_than_a_voxel_leak_light() {
    // The reference's exact visibility leaves nothing behind any opaque wall. Here the
    // coverage is 160 pixels across a 14-unit volume, 0.09 units a pixel: the
    // voxelization's rasterizer misses walls much thinner than a pixel, so they leak
    // everything, and a wall one or two pixels thick keeps about half its coverage
    // after the pyramid's blur. (The gather at 96 samples leaks the same: the march's
    // step is not the cause.)
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    for technique in ["gather", "smear"] {
        let thin = leak(&gpu, technique, 0.02);
        let thick = leak(&gpu, technique, 0.5);
        let between: Vec<String> = [0.05, 0.1, 0.2]
            .map(|t| format!("{t}: {:.3}", leak(&gpu, technique, t)))
            .into();
        println!(
            "{technique}: light left behind a wall 0.02 thick {thin:.3}, {}, 0.5: {thick:.3}",
            between.join(", ")
        );
        assert!(thick < 0.3, "{technique}: {thick} behind the thick wall");
        assert!(
            thin > thick + 0.3,
            "{technique}: the thin wall leaks only {thin} (thick: {thick})"
        );
    }
}
