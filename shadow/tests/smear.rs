//! GPU tests of the smear propagation: its passes against the same passes on the CPU,
//! against a direct march where the doubling is exact, and the slab's shadow.
//!
//! Each reads the light volume back: with one light, `SH0 = radiance * falloff *
//! visibility`, so the visibility of every voxel the light reaches is recovered.

mod common;

use glam::Vec3;
use voxlight_graph::{texel::decode_f16, Gpu};
use voxlight_lightvol::{splat_cpu, voxel_centre, SH0, SH1};
use voxlight_pyramid::PYRAMID;
use voxlight_scene::{Scene, Sun};
use voxlight_shadow::{smear_cpu, smear_node, smear_visibility, toward, trilinear, SmearParams};
use voxlight_voxel::gpu::{falloff_knots, lights, LightGpu};
use voxlight_voxel::Placement;

struct Run {
    /// Visibility per light and light-volume voxel (NaN where the light does not
    /// reach). With several lights, light l must shine in channel l alone.
    vis: Vec<Vec<f32>>,
    size: [u32; 3],
    /// Pyramid level 0 (channel 0) and its size.
    coverage: (Vec<f32>, [u32; 3]),
    placement: Placement,
    lights: Vec<LightGpu>,
}

/// scene -> voxelize -> pyramid -> smear at a 320x176 coverage (light volume 160x88x8),
/// compiled with `settings`; runs a frame, then one more after each of `between`
/// (set on the compiled graph). Returns the last frame's volumes.
fn run_between(
    gpu: &Gpu,
    scene: &Scene,
    settings: &[(&str, &str)],
    between: &[(&str, &str)],
) -> Run {
    let node = smear_node(SmearParams::default()).unwrap();
    let (g, placement) = common::graph(gpu, scene, node, [320, 176], settings);
    let outputs = [SH0.name(), PYRAMID.name()];
    let plan = g.plan(&outputs).unwrap();
    let (size, psize) = (plan.sizes[SH0.name()], plan.sizes[PYRAMID.name()]);
    let mut cg = g.compile(gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    for (k, v) in between {
        cg.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
        cg.run(gpu).unwrap();
    }
    let sh0 = decode_f16(&cg.read_texture(gpu, SH0, 0).unwrap());
    let cov = common::coverage(&cg, gpu, psize);
    let lights = lights(scene);
    let vis = lights
        .iter()
        .enumerate()
        .map(|(l, light)| {
            // one light: its green channel; several: light l's own channel
            let ch = if lights.len() == 1 { 1 } else { l };
            common::visibility_from_sh0(&sh0, size, &placement, light, ch)
        })
        .collect();
    Run {
        vis,
        size,
        coverage: (cov, psize),
        placement,
        lights,
    }
}

fn run(gpu: &Gpu, scene: &Scene, settings: &[(&str, &str)]) -> Run {
    run_between(gpu, scene, settings, &[])
}

/// The CPU passes' visibility for light `l` of a run.
fn cpu_vis(r: &Run, p: &SmearParams, l: usize) -> Vec<f32> {
    let (cov, csize) = &r.coverage;
    smear_cpu(p, &r.placement, &r.lights[l], r.size, |q| {
        trilinear(cov, *csize, q)
    })
    .iter()
    .map(|&o| smear_visibility(p, o))
    .collect()
}

/// (largest, mean) absolute difference over the voxels the light reaches.
fn compare(gpu: &[f32], cpu: &[f32]) -> (f32, f32, usize) {
    let d: Vec<f32> = gpu
        .iter()
        .zip(cpu)
        .filter(|(g, _)| !g.is_nan())
        .map(|(g, c)| (g - c).abs())
        .collect();
    let max = d.iter().cloned().fold(0.0, f32::max);
    (max, d.iter().sum::<f32>() / d.len() as f32, d.len())
}

fn gpu() -> Gpu {
    Gpu::new().unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn smear_matches_its_passes_on_the_cpu() {
    let gpu = gpu();
    let scene = Scene::builtin("slab").unwrap();
    for (combine, fade) in [("max", "0"), ("max", "0.6"), ("absorb", "0")] {
        let settings = [
            ("shadow.passes", "4"),
            ("shadow.combine", combine),
            ("shadow.strength", "0.5"),
            ("shadow.fade", fade),
        ];
        let r = run(&gpu, &scene, &settings);
        let p = SmearParams {
            passes: 4,
            strength: 0.5,
            combine: serde_json::from_value(serde_json::json!(combine)).unwrap(),
            fade: fade.parse().unwrap(),
            ..Default::default()
        };
        let (max, mean, n) = compare(&r.vis[0], &cpu_vis(&r, &p, 0));
        // a fade lightens the shadows: count them below 0.9 there, below 0.5 else
        let dark = if fade == "0" { 0.5 } else { 0.9 };
        let shadowed = r.vis[0].iter().filter(|v| **v < dark).count();
        println!(
            "smear ({combine}, fade {fade}) vs its CPU passes: {n} voxels ({shadowed} below {dark}), max |diff| {max:.4}, mean {mean:.5}"
        );
        assert!(
            n > 1000 && shadowed > 100,
            "{n} voxels, {shadowed} shadowed"
        );
        // fp16 SH0 (~1e-3 relative) and the sampler's fixed-point weights in the base
        // pass; the doubling itself is f32 on both sides
        assert!(
            max <= 0.02 && mean <= 0.002,
            "smear ({combine}): max {max}, mean {mean}"
        );
    }
}

#[test]
fn two_lights_and_a_pass_count_changed_between_frames() {
    // A red light in front of the slab and a green one behind it: each light has its
    // own occlusion volume (the second after the first in the buffers). The pass count
    // changes on the compiled graph, odd to even and back, which moves the first pass
    // to the other ping-pong buffer.
    let gpu = gpu();
    let mut scene = Scene::builtin("slab").unwrap();
    scene.lights[0].colour = [1.0, 0.0, 0.0];
    let mut green = scene.lights[0].clone();
    green.position = [3.0, 2.0, 1.0];
    green.colour = [0.0, 1.0, 0.0];
    scene.lights.push(green);
    for (passes, between) in [("3", "4"), ("4", "3")] {
        let r = run_between(
            &gpu,
            &scene,
            &[("shadow.passes", passes)],
            &[("shadow.passes", between)],
        );
        let p = SmearParams {
            passes: between.parse().unwrap(),
            ..Default::default()
        };
        for l in 0..2 {
            let (max, mean, n) = compare(&r.vis[l], &cpu_vis(&r, &p, l));
            let dark = r.vis[l].iter().filter(|v| **v < 0.5).count();
            println!(
                "light {l}, passes {passes} then {between}: {n} voxels ({dark} below 0.5), max |diff| {max:.4}, mean {mean:.5}"
            );
            assert!(n > 1000 && dark > 100, "light {l}: {n} voxels, {dark} dark");
            assert!(
                max <= 0.02 && mean <= 0.002,
                "light {l}: max {max}, mean {mean}"
            );
        }
    }
}

#[test]
fn axis_aligned_smear_equals_the_direct_march() {
    // A sun along +x, and a step of a whole number of voxels (0.5 / 2^3 of 160 = 10):
    // every doubling sample lands on a voxel centre, so the propagated value must be
    // the march of 8 samples itself.
    let gpu = gpu();
    let mut scene = Scene::builtin("slab").unwrap();
    scene.lights.clear();
    scene.sun = Some(Sun {
        direction: [1.0, 0.0, 0.0],
        colour: [1.0, 1.0, 1.0],
        intensity: 2.0,
    });
    let p = SmearParams {
        passes: 3,
        max_length: 0.5,
        ..Default::default()
    };
    let r = run(
        &gpu,
        &scene,
        &[("shadow.passes", "3"), ("shadow.max_length", "0.5")],
    );
    assert_eq!(r.size[0], 160);
    let (cov, csize) = &r.coverage;
    let step = p.step();
    let light = &r.lights[0];
    let n = r.size.map(|v| v as usize);
    let direct: Vec<f32> = (0..n[0] * n[1] * n[2])
        .map(|i| {
            let id = [i % n[0], (i / n[0]) % n[1], i / (n[0] * n[1])];
            let uvw: [f32; 3] = std::array::from_fn(|a| (id[a] as f32 + 0.5) / n[a] as f32);
            let (dir, _, _) = toward(&r.placement, light, r.size, uvw);
            let mut occ = 0.0f32;
            for k in 1..=8 {
                let t = p.bias + k as f32 * step;
                let q: [f32; 3] = std::array::from_fn(|a| uvw[a] + dir[a] * t);
                if q.iter().all(|c| (0.0..=1.0).contains(c)) {
                    occ = occ.max(trilinear(cov, *csize, q));
                }
            }
            smear_visibility(&p, occ)
        })
        .collect();
    let (max, mean, count) = compare(&r.vis[0], &direct);
    let dark = r.vis[0].iter().filter(|v| **v < 0.1).count();
    println!(
        "axis-aligned smear vs direct march: {count} voxels ({dark} below 0.1), max |diff| {max:.4}, mean {mean:.5}"
    );
    assert!(dark > 1000, "only {dark} voxels in the slab's shadow");
    assert!(max <= 0.02 && mean <= 0.002, "max {max}, mean {mean}");
}

#[test]
fn smear_shadows_the_slab_and_lights_beside_it() {
    let gpu = gpu();
    let scene = Scene::builtin("slab").unwrap();
    let r = run(&gpu, &scene, &[]);
    let lp = Vec3::from(scene.lights[0].position);
    // "beside": between the light and the slab, where nothing blocks
    let (mut behind, mut beside) = (Vec::new(), Vec::new());
    for (i, &v) in r.vis[0].iter().enumerate() {
        if v.is_nan() {
            continue;
        }
        let i = i as u32;
        let id = [
            i % r.size[0],
            (i / r.size[0]) % r.size[1],
            i / (r.size[0] * r.size[1]),
        ];
        let p = voxel_centre(&r.placement, r.size, id);
        // slab: x in [-0.25, 0.25], y in [0, 6], z in [-3, 3]; light at x = -3
        if p.x > 1.0 && p.x < 2.5 && (p.y - lp.y).abs() < 1.0 && (p.z - lp.z).abs() < 1.0 {
            behind.push(v);
        } else if p.x < -1.0 && p.x > -2.5 && p.y > 0.8 {
            beside.push(v);
        }
    }
    let max = behind.iter().cloned().fold(0.0, f32::max);
    let mean = behind.iter().sum::<f32>() / behind.len() as f32;
    let min = beside.iter().cloned().fold(1.0, f32::min);
    println!(
        "slab: {} voxels behind, mean {mean:.3}, brightest {max:.3}; {} beside, darkest {min:.3}",
        behind.len(),
        beside.len()
    );
    assert!(behind.len() > 10 && beside.len() > 10);
    // The default step (0.875 / 32 of the 16-unit volume, 0.44) is a little shorter
    // than the slab is thick (0.5), so some ray always samples it near its middle,
    // where the filtered coverage is highest but below 1; the gather leaves 0.25.
    assert!(
        mean < 0.05 && max < 0.2,
        "behind the slab: visibility mean {mean}, up to {max}"
    );
    assert!(min > 0.99, "beside the slab: visibility down to {min}");
}

#[test]
fn fully_shadowed_voxels_keep_the_light_direction_in_sh1() {
    // Behind the slab the smear leaves visibility 0, so SH0 is 0 there. SH1 must
    // still point at the light: the forward pass multiplies trilinear samples of the
    // two, and a zero SH1 would square the fade from a lit voxel into a dark one. Two
    // lights of different colour and distance on the same side, so the fallback's
    // luminance-and-falloff weighting of their directions is compared too.
    let gpu = gpu();
    let mut scene = Scene::builtin("slab").unwrap();
    let mut second = scene.lights[0].clone();
    second.position = [-2.5, 1.5, 1.0];
    second.colour = [0.2, 0.4, 1.0];
    second.intensity = 2.0;
    second.radius = 9.0;
    scene.lights.push(second);
    scene.validate().unwrap_or_else(|e| panic!("{e}"));
    let node = smear_node(SmearParams::default()).unwrap();
    let (g, placement) = common::graph(&gpu, &scene, node, [320, 176], &[]);
    let outputs = [SH0.name(), SH1.name()];
    let size = g.plan(&outputs).unwrap().sizes[SH0.name()];
    let mut cg = g.compile(&gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(&gpu).unwrap();
    let sh0 = decode_f16(&cg.read_texture(&gpu, SH0, 0).unwrap());
    let sh1 = decode_f16(&cg.read_texture(&gpu, SH1, 0).unwrap());
    let lights = lights(&scene);
    let (mut dark, mut worst) = (0, 0.0f32);
    for z in 0..size[2] {
        for y in 0..size[1] {
            for x in 0..size[0] {
                let i = ((z * size[1] + y) * size[0] + x) as usize;
                let p = voxel_centre(&placement, size, [x, y, z]);
                let (_, want) = splat_cpu(&lights, &falloff_knots(&scene), p, |_| 0.0);
                let reach = Vec3::new(want[0], want[1], want[2]).length();
                if sh0[i * 4..i * 4 + 3].iter().any(|&v| v != 0.0) || reach < 0.05 {
                    continue;
                }
                dark += 1;
                for c in 0..4 {
                    worst = worst.max((sh1[i * 4 + c] - want[c]).abs());
                }
            }
        }
    }
    println!("{dark} fully shadowed voxels; SH1 off the unshadowed mean by at most {worst:.2e}");
    assert!(dark > 10, "only {dark} fully shadowed voxels");
    assert!(worst < 5e-3, "SH1 of a fully shadowed voxel off by {worst}");
}
