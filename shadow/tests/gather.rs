//! GPU test of the raymarched gather against `gather_cpu` over the pyramid read back
//! from the GPU: for a point light and a sun, at pyramid level 0 and between levels
//! 1 and 2, every voxel's visibility (recovered from SH0, one light) equals the
//! CPU march's. One slab counted once would give the same 0.25 whatever the tap
//! count, the first tap, the march length or the level; the whole volume does not.

mod common;

use voxlight_graph::{texel::decode_f16, Gpu};
use voxlight_lightvol::SH0;
use voxlight_pyramid::PYRAMID;
use voxlight_scene::{Scene, Sun};
use voxlight_shadow::{gather_cpu, gather_node, trilinear, GatherParams};
use voxlight_voxel::gpu::{lights, LightGpu};
use voxlight_voxel::Placement;

/// The shader's direction toward the light in texture space (`to_light_uvw`).
fn to_light(placement: &Placement, light: &LightGpu, uvw: [f32; 3]) -> [f32; 3] {
    let p = light.position_radius;
    std::array::from_fn(|a| {
        if light.is_sun() {
            p[a] / placement.extent[a] * voxlight_voxel::SUN_REACH
        } else {
            (p[a] - placement.origin[a]) / placement.extent[a] - uvw[a]
        }
    })
}

/// (largest, mean |GPU - CPU|, voxels compared, voxels below 0.5 visibility).
fn check(gpu: &Gpu, scene: &Scene, params: &GatherParams) -> (f32, f32, usize, usize) {
    let node = gather_node(params.clone()).unwrap();
    let settings = [
        ("shadow.samples", params.samples.to_string()),
        ("shadow.level", params.level.to_string()),
        ("shadow.max_length", params.max_length.to_string()),
        ("shadow.strength", params.strength.to_string()),
    ];
    let settings: Vec<(&str, &str)> = settings.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let (g, placement) = common::graph(gpu, scene, node, [320, 176], &settings);
    let outputs = [SH0.name(), PYRAMID.name()];
    let plan = g.plan(&outputs).unwrap();
    let (size, psize) = (plan.sizes[SH0.name()], plan.sizes[PYRAMID.name()]);
    let mut cg = g.compile(gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    let sh0 = decode_f16(&cg.read_texture(gpu, SH0, 0).unwrap());
    let lo = params.level.floor() as u32;
    let hi = params.level.ceil() as u32;
    let frac = params.level - lo as f32;
    let (a, asize) = common::pyramid_level(&cg, gpu, psize, lo);
    let (b, bsize) = common::pyramid_level(&cg, gpu, psize, hi);
    let sample =
        |q: [f32; 3]| (1.0 - frac) * trilinear(&a, asize, q) + frac * trilinear(&b, bsize, q);
    let light = lights(scene)[0];
    let (mut worst, mut sum, mut n, mut dark) = (0.0f32, 0.0f32, 0usize, 0usize);
    let vis = common::visibility_from_sh0(&sh0, size, &placement, &light, 1);
    for (i, &got) in vis.iter().enumerate() {
        if got.is_nan() {
            continue;
        }
        let i = i as u32;
        let id = [
            i % size[0],
            (i / size[0]) % size[1],
            i / (size[0] * size[1]),
        ];
        let uvw = id.map(|v| v as f32 + 0.5);
        let uvw = [0, 1, 2].map(|k| uvw[k] / size[k] as f32);
        let want = gather_cpu(params, uvw, to_light(&placement, &light, uvw), sample);
        let d = (got - want).abs();
        worst = worst.max(d);
        sum += d;
        n += 1;
        dark += usize::from(want < 0.5);
    }
    (worst, sum / n as f32, n, dark)
}

#[test]
fn gather_matches_its_march_on_the_cpu() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let point = Scene::builtin("slab").unwrap();
    let mut sun = point.clone();
    sun.lights.clear();
    sun.sun = Some(Sun {
        direction: [-0.6, -0.7, -0.4],
        colour: [1.0, 1.0, 1.0],
        intensity: 1.0,
    });
    for (name, scene) in [("point light", &point), ("sun", &sun)] {
        for (samples, level) in [(24, 0.0), (13, 1.5)] {
            let p = GatherParams {
                samples,
                level,
                ..Default::default()
            };
            let (worst, mean, n, dark) = check(&gpu, scene, &p);
            println!(
                "gather, {name}, {samples} samples at level {level}: {n} voxels ({dark} below 0.5), max |GPU - CPU| {worst:.4}, mean {mean:.5}"
            );
            assert!(n > 1000 && dark > 50, "{name}: {n} voxels, {dark} dark");
            // fp16 SH0 (~1e-3 relative) and the sampler's fixed-point filter weights,
            // summed over up to 23 taps (measured: max 1.0e-3, mean 2.7e-4 at most)
            assert!(
                worst <= 0.01 && mean <= 1e-3,
                "{name}, level {level}: max {worst}, mean {mean}"
            );
        }
    }
}
