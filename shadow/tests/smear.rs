//! GPU tests of the smear propagation: its passes against the same passes on the CPU,
//! against a direct march where the doubling is exact, and the slab's shadow.
//!
//! Each reads the light volume back: with one light, `SH0 = radiance * falloff *
//! visibility`, so the visibility of every voxel the light reaches is recovered.

use glam::Vec3;
use voxlight_graph::{texel::decode_f16, wgpu, Gpu, Graph};
use voxlight_lightvol::{voxel_centre, SH0};
use voxlight_pyramid::{PyramidNode, PYRAMID};
use voxlight_scene::{Scene, Sun};
use voxlight_shadow::{smear_cpu, smear_node, smear_visibility, toward, SmearParams};
use voxlight_voxel::gpu::{lights, LightGpu};
use voxlight_voxel::{Placement, SceneNode, VoxelizeNode};

struct Run {
    /// Visibility per light-volume voxel (NaN where the light does not reach).
    vis: Vec<f32>,
    size: [u32; 3],
    /// Pyramid level 0 (channel 0) and its size.
    coverage: (Vec<f32>, [u32; 3]),
    placement: Placement,
    light: LightGpu,
}

/// scene -> voxelize -> pyramid -> smear at a 320x176 coverage (light volume 160x88x8).
fn run(gpu: &Gpu, scene: &Scene, settings: &[(&str, &str)]) -> Run {
    let mut g = Graph::new();
    g.add(SceneNode::new(scene, 16.0 / 9.0).unwrap()).unwrap();
    g.add(VoxelizeNode::new(scene)).unwrap();
    g.add(PyramidNode::new()).unwrap();
    g.add(smear_node(SmearParams::default())).unwrap();
    if !gpu.features.contains(wgpu::Features::FLOAT32_FILTERABLE) {
        g.set_param("pyramid.format", "rgba16float").unwrap();
    }
    g.set_param("voxelize.width", "320").unwrap();
    g.set_param("voxelize.height", "176").unwrap();
    for (k, v) in settings {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    let params = serde_json::from_value(g.params()["voxelize"].clone()).unwrap();
    let placement = VoxelizeNode::new(scene).with_params(params).placement();
    let outputs = [SH0.name(), PYRAMID.name()];
    let plan = g.plan(&outputs).unwrap();
    let (size, psize) = (plan.sizes[SH0.name()], plan.sizes[PYRAMID.name()]);
    let mut cg = g.compile(gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    let sh0 = decode_f16(&cg.read_texture(gpu, SH0, 0).unwrap());
    let raw = cg.read_texture(gpu, PYRAMID, 0).unwrap();
    let texels = psize.iter().product::<u32>() as usize;
    // R32Float, or RGBA16F where R32F cannot be filtered: take channel 0
    let cov: Vec<f32> = if raw.len() == texels * 4 {
        bytemuck::cast_slice::<u8, f32>(&raw).to_vec()
    } else {
        decode_f16(&raw).chunks_exact(4).map(|c| c[0]).collect()
    };
    let all = lights(scene);
    assert_eq!(all.len(), 1, "the tests use one light");
    let light = all[0];
    let vis = (0..size.iter().product::<u32>())
        .map(|i| {
            let id = [
                i % size[0],
                (i / size[0]) % size[1],
                i / (size[0] * size[1]),
            ];
            let p = voxel_centre(&placement, size, id);
            let falloff = if light.radiance_kind[3] > 0.5 {
                1.0
            } else {
                let lp = Vec3::from_slice(&light.position_radius[..3]);
                1.0 - (lp - p).length() / light.position_radius[3]
            };
            if falloff < 0.05 {
                return f32::NAN;
            }
            sh0[i as usize * 4 + 1] / (light.radiance_kind[1] * falloff)
        })
        .collect();
    Run {
        vis,
        size,
        coverage: (cov, psize),
        placement,
        light,
    }
}

/// Trilinear filtering of a scalar volume (texel centres, clamped), as the sampler.
fn trilinear(data: &[f32], size: [u32; 3], uvw: [f32; 3]) -> f32 {
    let n = size.map(|v| v as usize);
    let (mut lo, mut hi, mut t) = ([0usize; 3], [0usize; 3], [0f32; 3]);
    for a in 0..3 {
        let x = (uvw[a] * n[a] as f32 - 0.5).clamp(0.0, (n[a] - 1) as f32);
        lo[a] = (x.floor() as usize).min(n[a] - 1);
        hi[a] = (lo[a] + 1).min(n[a] - 1);
        t[a] = x - lo[a] as f32;
    }
    let at = |i: usize, j: usize, k: usize| data[(k * n[1] + j) * n[0] + i];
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
    for combine in ["max", "absorb"] {
        let settings = [
            ("shadow.passes", "4"),
            ("shadow.combine", combine),
            ("shadow.strength", "0.5"),
        ];
        let r = run(&gpu, &scene, &settings);
        let p = SmearParams {
            passes: 4,
            strength: 0.5,
            combine: serde_json::from_value(serde_json::json!(combine)).unwrap(),
            ..Default::default()
        };
        let (cov, csize) = &r.coverage;
        let occ = smear_cpu(&p, &r.placement, &r.light, r.size, |q| {
            trilinear(cov, *csize, q)
        });
        let cpu: Vec<f32> = occ.iter().map(|&o| smear_visibility(&p, o)).collect();
        let (max, mean, n) = compare(&r.vis, &cpu);
        let shadowed = r.vis.iter().filter(|v| **v < 0.5).count();
        println!(
            "smear ({combine}) vs its CPU passes: {n} voxels ({shadowed} below 0.5), max |diff| {max:.4}, mean {mean:.5}"
        );
        assert!(
            n > 1000 && shadowed > 100,
            "{n} voxels, {shadowed} shadowed"
        );
        // fp16 SH0 (~1e-3 relative) and the sampler's fixed-point weights in the base
        // pass; the doubling itself is exact f32 on both sides
        assert!(
            max <= 0.02 && mean <= 0.002,
            "smear ({combine}): max {max}, mean {mean}"
        );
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
    let n = r.size.map(|v| v as usize);
    let direct: Vec<f32> = (0..n[0] * n[1] * n[2])
        .map(|i| {
            let id = [i % n[0], (i / n[0]) % n[1], i / (n[0] * n[1])];
            let uvw: [f32; 3] = std::array::from_fn(|a| (id[a] as f32 + 0.5) / n[a] as f32);
            let (dir, _, _) = toward(&r.placement, &r.light, uvw);
            let mut occ = 0.0f32;
            for k in 1..=8 {
                let t = (p.bias + k as f32) * step;
                let q: [f32; 3] = std::array::from_fn(|a| uvw[a] + dir[a] * t);
                if q.iter().all(|c| (0.0..=1.0).contains(c)) {
                    occ = occ.max(trilinear(cov, *csize, q));
                }
            }
            smear_visibility(&p, occ)
        })
        .collect();
    let (max, mean, count) = compare(&r.vis, &direct);
    let dark = r.vis.iter().filter(|v| **v < 0.1).count();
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
    let (mut behind, mut beside) = (Vec::new(), Vec::new());
    for (i, &v) in r.vis.iter().enumerate() {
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
