//! GPU tests of the splat: one unoccluded light against the analytic SH0/SH1 (for
//! each falloff curve), 1024 lights in one frame against the CPU splat, and a light exactly on a voxel centre
//! (where normalising the zero vector toward it gave NaN).

mod common;

use glam::Vec3;
use voxlight_graph::{texel::decode_f16, Gpu, Graph};
use voxlight_lightvol::{splat_cpu, voxel_centre, SplatNode, SH0, SH1};
use voxlight_scene::{Falloff, Object, PointLight, Scene, Shape, Transform};
use voxlight_voxel::{gpu, SceneNode, VoxelizeNode};

fn scene_with(lights: Vec<PointLight>) -> Scene {
    // a wide thin floor far below defines the bounds; nothing occludes the lights
    let mut floor = Object::new(Shape::Box {
        size: [8.0, 0.1, 4.0],
    });
    floor.transform = Transform {
        translation: [0.0, -2.0, 0.0],
        ..Default::default()
    };
    let mut top = Object::new(Shape::Box {
        size: [0.1, 0.1, 0.1],
    });
    top.transform = Transform {
        translation: [0.0, 2.0, 0.0],
        ..Default::default()
    };
    let mut s = Scene {
        lights,
        objects: vec![floor, top],
        ..Default::default()
    };
    s.camera.position = [0.0, 0.0, 10.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// Runs scene -> voxelize -> unshadowed splat at 64x36 coverage (32x18x8 light volume).
fn splat(gpu: &Gpu, scene: &Scene) -> (Vec<f32>, Vec<f32>, voxlight_voxel::Placement, [u32; 3]) {
    let mut g = Graph::new();
    g.add(SceneNode::new(scene, 16.0 / 9.0).unwrap()).unwrap();
    g.add(VoxelizeNode::new(scene)).unwrap();
    g.add(SplatNode::unshadowed()).unwrap();
    g.set_param("voxelize.width", "64").unwrap();
    g.set_param("voxelize.height", "36").unwrap();
    let placement = common::placement(&g, scene);
    let plan = g.plan(&[SH0.name(), SH1.name()]).unwrap();
    assert_eq!(plan.sizes["sh0"], [32, 18, 8]);
    let mut cg = g
        .compile(gpu, &[SH0.name(), SH1.name()])
        .unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    let sh0 = decode_f16(&cg.read_texture(gpu, SH0, 0).unwrap());
    let sh1 = decode_f16(&cg.read_texture(gpu, SH1, 0).unwrap());
    (sh0, sh1, placement, [32, 18, 8])
}

/// Compares the unshadowed splat read back with `splat_cpu` at every voxel: SH1 within
/// 5e-3 (asserted); returns the largest relative SH0 error (against at least 1e-2) and
/// how many voxels the CPU lights above 0.05.
fn against_cpu(
    sh0: &[f32],
    sh1: &[f32],
    placement: &voxlight_voxel::Placement,
    size: [u32; 3],
    lights: &[gpu::LightGpu],
    knots: &[f32],
) -> (f32, usize) {
    let (mut max_rel, mut lit) = (0.0f32, 0);
    for z in 0..size[2] {
        for y in 0..size[1] {
            for x in 0..size[0] {
                let p = voxel_centre(placement, size, [x, y, z]);
                let (w0, w1) = splat_cpu(lights, knots, p, |_| 1.0);
                let i = ((z * size[1] + y) * size[0] + x) as usize;
                for c in 0..3 {
                    let rel = (sh0[i * 4 + c] - w0[c]).abs() / w0[c].abs().max(1e-2);
                    max_rel = max_rel.max(rel);
                }
                for c in 0..4 {
                    assert!(
                        (sh1[i * 4 + c] - w1[c]).abs() < 5e-3,
                        "sh1 at {p}: {:?} vs {w1:?}",
                        &sh1[i * 4..i * 4 + 4]
                    );
                }
                lit += usize::from(w0.iter().any(|&v| v > 0.05));
            }
        }
    }
    (max_rel, lit)
}

fn close(a: f32, b: f32) -> bool {
    // fp16 storage: ~1e-3 relative, plus a small absolute floor
    (a - b).abs() <= 2e-3 * a.abs().max(b.abs()) + 2e-3
}

#[test]
fn one_light_matches_analytic_sh_for_every_falloff() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    for falloff in [
        Falloff::Linear,
        Falloff::Smooth,
        // not monotonic, and a step at the radius: the knots are read as given
        Falloff::Curve(vec![1.0, 0.2, 0.6, 0.3, 0.1]),
    ] {
        one_light(&gpu, falloff);
    }
}

fn one_light(gpu: &Gpu, falloff: Falloff) {
    let light = PointLight {
        position: [0.3, 0.7, 0.2],
        colour: [1.0, 0.5, 0.25],
        intensity: 2.0,
        radius: 3.0,
        falloff,
    };
    let scene = scene_with(vec![light.clone()]);
    let (sh0, sh1, placement, size) = splat(gpu, &scene);
    let lp = Vec3::from(light.position);
    let (mut lit, mut checked) = (0, 0);
    for z in 0..size[2] {
        for y in 0..size[1] {
            for x in 0..size[0] {
                let p = voxel_centre(&placement, size, [x, y, z]);
                let d = lp - p;
                let f = light.falloff(d.length());
                let dir = d.normalize();
                let want0 = light.colour.map(|c| c * light.intensity * f);
                let want1 = [dir.x * f, dir.y * f, dir.z * f, f];
                let i = ((z * size[1] + y) * size[0] + x) as usize;
                for c in 0..3 {
                    assert!(
                        close(sh0[i * 4 + c], want0[c]),
                        "{:?}: sh0 at {p}: {:?} vs {want0:?}",
                        light.falloff,
                        &sh0[i * 4..i * 4 + 3]
                    );
                }
                if f > 0.0 {
                    for c in 0..4 {
                        assert!(
                            close(sh1[i * 4 + c], want1[c]),
                            "{:?}: sh1 at {p}: {:?} vs {want1:?}",
                            light.falloff,
                            &sh1[i * 4..i * 4 + 4]
                        );
                    }
                    lit += 1;
                }
                checked += 1;
            }
        }
    }
    println!(
        "{:?}: {checked} voxels checked, {lit} inside the light's radius",
        light.falloff
    );
    assert!(lit > 200 && lit < checked, "{lit} of {checked}");
}

#[test]
fn a_thousand_lights_in_one_frame() {
    let device = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut seed = 7u32;
    let mut rnd = |lo: f32, hi: f32| {
        seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
        lo + (hi - lo) * ((seed >> 8) as f32 / (1u32 << 24) as f32)
    };
    // every third light of each falloff; the curves of 2 to 17 random knots
    let lights: Vec<PointLight> = (0..1024)
        .map(|i| PointLight {
            position: [rnd(-4.0, 4.0), rnd(-2.0, 2.0), rnd(-2.0, 2.0)],
            colour: [rnd(0.0, 1.0), rnd(0.0, 1.0), rnd(0.0, 1.0)],
            intensity: rnd(0.01, 0.05),
            radius: rnd(0.5, 2.0),
            falloff: match i % 3 {
                0 => Falloff::Linear,
                1 => Falloff::Smooth,
                _ => Falloff::Curve(
                    (0..2 + (rnd(0.0, 16.0) as usize))
                        .map(|_| rnd(0.0, 1.0))
                        .collect(),
                ),
            },
        })
        .collect();
    let scene = scene_with(lights);
    let gpu_lights = gpu::lights(&scene);
    let knots = gpu::falloff_knots(&scene);
    assert_eq!(gpu_lights.len(), 1024);
    assert!(knots.len() > 341 * 2, "{} knots", knots.len());
    let (sh0, sh1, placement, size) = splat(&device, &scene);
    let (max_rel, _) = against_cpu(&sh0, &sh1, &placement, size, &gpu_lights, &knots);
    println!("1024 lights: max relative SH0 error vs CPU {max_rel:e}");
    assert!(max_rel < 5e-3, "{max_rel}");
}

#[test]
fn a_light_on_a_voxel_centre_splats_finite_values() {
    let device = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    // the placement depends only on the bounds, not on the lights
    let probe = scene_with(Vec::new());
    let (_, _, placement, size) = splat(&device, &probe);
    let at = [10, 9, 4];
    let centre = voxel_centre(&placement, size, at);
    let scene = scene_with(vec![PointLight {
        position: centre.to_array(),
        colour: [1.0, 0.8, 0.6],
        intensity: 1.0,
        radius: 2.0,
        falloff: Default::default(),
    }]);
    let (sh0, sh1, placement2, _) = splat(&device, &scene);
    assert_eq!(placement, placement2);
    let gpu_lights = gpu::lights(&scene);
    let i = ((at[2] * size[1] + at[1]) * size[0] + at[0]) as usize;
    let (w0, w1) = splat_cpu(&gpu_lights, &gpu::falloff_knots(&scene), centre, |_| 1.0);
    println!(
        "light on voxel {at:?}: GPU sh0 {:?} sh1 {:?}, CPU {w0:?} {w1:?}",
        &sh0[i * 4..i * 4 + 3],
        &sh1[i * 4..i * 4 + 4]
    );
    assert!(
        sh0.iter().chain(&sh1).all(|v| v.is_finite()),
        "non-finite values in the light volume"
    );
    for c in 0..3 {
        assert!(
            close(sh0[i * 4 + c], w0[c]),
            "sh0 {:?} vs {w0:?}",
            &sh0[i * 4..i * 4 + 3]
        );
    }
    // the direction is zero there (or, where the centre is off by rounding, any unit
    // vector times a falloff of 1); the falloff itself is 1
    assert!(close(sh1[i * 4 + 3], 1.0), "sh1.w {}", sh1[i * 4 + 3]);
}

#[test]
fn a_light_brighter_than_half_floats_saturates_sh0_instead_of_overflowing() {
    let device = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = scene_with(vec![PointLight {
        position: [0.3, 0.2, 0.1],
        colour: [1.0, 0.5, 0.25],
        intensity: 1e6,
        radius: 3.0,
        falloff: Default::default(),
    }]);
    let (sh0, sh1, _, _) = splat(&device, &scene);
    let top = sh0.iter().cloned().fold(0.0f32, f32::max);
    println!("a light of intensity 1e6: largest SH0 value {top}");
    assert!(
        sh0.iter().chain(&sh1).all(|v| v.is_finite()),
        "non-finite values in the light volume"
    );
    // near the light the sum is far past RGBA16F's largest value, 65504
    assert_eq!(top, 65504.0);
}

/// Glow lights (emissive objects with a `glow` radius): a turned, scaled box, a quad,
/// a sphere and a cylinder glowing beside a point light, against `splat_cpu` at every
/// voxel: each glow falls off from its shape's nearest point and points there, so the
/// voxels beside a long box are lit alike along it.
#[test]
fn glows_splat_their_shapes() {
    let device = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut scene = scene_with(vec![PointLight {
        position: [2.5, 1.0, 0.5],
        colour: [1.0, 1.0, 1.0],
        intensity: 0.5,
        radius: 2.0,
        falloff: Falloff::Linear,
    }]);
    let glowing = |shape, translation, rotation, scale, emissive, glow| {
        let mut o = Object::new(shape);
        o.transform = Transform {
            translation,
            rotation,
            scale,
        };
        o.material.emissive = emissive;
        o.material.glow = glow;
        o
    };
    scene.objects.extend([
        glowing(
            Shape::Box {
                size: [2.0, 0.3, 0.3],
            },
            [-2.0, 0.5, 0.0],
            [0.0, 20.0, 15.0],
            [1.0, 1.5, 1.0],
            [1.0, 0.4, 0.1],
            1.0,
        ),
        glowing(
            Shape::Quad { size: [1.0, 1.0] },
            [0.0, -1.0, 0.5],
            [-60.0, 0.0, 0.0],
            [1.0; 3],
            [0.2, 0.5, 1.0],
            0.8,
        ),
        glowing(
            Shape::Sphere { radius: 0.4 },
            [1.0, 0.0, -0.5],
            [0.0; 3],
            [1.0; 3],
            [0.3, 1.0, 0.3],
            1.2,
        ),
        glowing(
            Shape::Cylinder {
                radius: 0.25,
                height: 1.0,
            },
            [3.0, -1.0, 0.0],
            [0.0, 0.0, 40.0],
            [1.0; 3],
            [1.0, 1.0, 0.2],
            0.6,
        ),
    ]);
    scene.validate().unwrap_or_else(|e| panic!("{e}"));
    let gpu_lights = gpu::lights(&scene);
    assert_eq!(
        gpu_lights.iter().filter(|l| l.is_glow()).count(),
        4,
        "one glow per glowing object"
    );
    let knots = gpu::falloff_knots(&scene);
    let (sh0, sh1, placement, size) = splat(&device, &scene);
    let (max_rel, lit) = against_cpu(&sh0, &sh1, &placement, size, &gpu_lights, &knots);
    // voxels inside a glowing shape, where the glow points toward the shape's centre
    let inside = (0..size.iter().product::<u32>())
        .filter(|&i| {
            let id = [
                i % size[0],
                (i / size[0]) % size[1],
                i / (size[0] * size[1]),
            ];
            let p = voxel_centre(&placement, size, id).to_array();
            scene.glows().iter().any(|g| g.contains(p))
        })
        .count();
    assert!(
        inside >= 2,
        "{inside} voxel centres inside the glowing shapes"
    );
    // the glows alone: the point light's own share is far smaller than what is lit
    let point_only = scene_with(scene.lights.clone());
    let point_lights = gpu::lights(&point_only);
    let point_lit = (0..size.iter().product::<u32>())
        .filter(|&i| {
            let id = [
                i % size[0],
                (i / size[0]) % size[1],
                i / (size[0] * size[1]),
            ];
            let (w0, _) = splat_cpu(
                &point_lights,
                &[],
                voxel_centre(&placement, size, id),
                |_| 1.0,
            );
            w0.iter().any(|&v| v > 0.05)
        })
        .count();
    println!(
        "glows: {lit} voxels lit ({point_lit} by the point light alone, {inside} inside a glowing shape), max relative SH0 error vs CPU {max_rel:e}"
    );
    assert!(max_rel < 5e-3, "{max_rel}");
    assert!(
        lit > 2 * point_lit,
        "{lit} lit with glows, {point_lit} without"
    );
}
