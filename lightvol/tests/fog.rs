//! GPU test of the fog node against the closed form: under a sun alone, with nothing
//! between it and the volume, SH0 * SH1.w is the sun's radiance `c` everywhere, so
//! the single-scattered light along an eye ray that enters the volume at `a` and
//! meets a wall at `b` is `c / 4π (exp(-σ a) - exp(-σ b))` and the wall is seen
//! through `exp(-σ b)`. With no fog the node copies the shaded frame unchanged.
//! Under a point light the march itself (its jittered samples of the volume and the
//! exact step weights) is checked against the same sums on the CPU over the SH0/SH1
//! volumes read back from the GPU.

mod common;

use common::{boxed, eye_ray_at, trilinear};
use glam::Vec3;
use voxlight_graph::{texel::decode_f16, Gpu, Graph};
use voxlight_lightvol::{FogNode, ForwardNode, SplatNode, FOGGED, HDR, SCATTER, SH0, SH1};
use voxlight_scene::{PointLight, Scene, Sun};
use voxlight_voxel::{SceneNode, VoxelizeNode};

const W: u32 = 192;
const H: u32 = 108;
const SIGMA: f32 = 0.1;

/// A wall filling the view at z = -0.9 (front face), and a small box outside the
/// view near the camera so that the light volume reaches towards the eye.
fn scene(fog_density: f32) -> Scene {
    let mut s = Scene {
        objects: vec![
            boxed([20.0, 12.0, 0.2], [0.0, 0.0, -1.0]),
            boxed([0.2, 0.2, 0.2], [9.5, 5.8, 6.0]),
        ],
        sun: Some(Sun {
            direction: [0.3, -1.0, -0.4],
            colour: [1.0, 0.8, 0.6],
            intensity: 2.0,
        }),
        lights: vec![],
        fog_density,
        ..Default::default()
    };
    s.camera.position = [0.0, 0.0, 10.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

struct Run {
    hdr: Vec<f32>,
    fogged: Vec<f32>,
    scatter: Vec<f32>,
    sh0: Vec<f32>,
    sh1: Vec<f32>,
    scatter_size: [u32; 3],
    volume_size: [u32; 3],
    placement: voxlight_voxel::Placement,
}

/// scene -> voxelize -> unshadowed splat -> forward -> fog, with the march at 54 rows
/// (half the output's) and `extra` fog parameters.
fn run(gpu: &Gpu, scene: &Scene, foginess: &str) -> Run {
    run_with(gpu, scene, foginess, &[])
}

fn run_with(gpu: &Gpu, scene: &Scene, foginess: &str, extra: &[(&str, &str)]) -> Run {
    let mut g = Graph::new();
    g.add(SceneNode::new(scene, W as f32 / H as f32).unwrap())
        .unwrap();
    g.add(VoxelizeNode::new(scene)).unwrap();
    g.add(SplatNode::unshadowed()).unwrap();
    g.add(ForwardNode::new(W, H)).unwrap();
    g.add(FogNode::new(scene, W, H)).unwrap();
    for (k, v) in [
        ("voxelize.width", "64"),
        ("voxelize.height", "36"),
        ("fog.height", "54"),
        ("fog.foginess", foginess),
    ]
    .iter()
    .chain(extra)
    {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    let placement = common::placement(&g, scene);
    let outputs = [FOGGED.name(), HDR.name()];
    let plan = g.plan(&outputs).unwrap();
    let (scatter_size, volume_size) = (plan.sizes[SCATTER.name()], plan.sizes[SH0.name()]);
    let mut cg = g.compile(gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    let read = |slot| decode_f16(&cg.read_texture(gpu, slot, 0).unwrap());
    Run {
        hdr: read(HDR),
        fogged: read(FOGGED),
        scatter: read(SCATTER),
        sh0: read(SH0),
        sh1: read(SH1),
        scatter_size,
        volume_size,
        placement,
    }
}

/// Where the eye ray of pixel (x, y) enters the volume box and where it meets the
/// wall (its distances from the eye).
fn ray_interval(
    scene: &Scene,
    placement: &voxlight_voxel::Placement,
    x: u32,
    y: u32,
) -> (f32, f32) {
    ray_interval_at(scene, placement, [x as f32 + 0.5, y as f32 + 0.5])
}

/// [`ray_interval`] for the eye ray through `at` (output pixels).
fn ray_interval_at(
    scene: &Scene,
    placement: &voxlight_voxel::Placement,
    at: [f32; 2],
) -> (f32, f32) {
    let (eye, d) = eye_ray_at(scene, [W, H], at);
    let lo = (placement.origin - eye) / d;
    let hi = (placement.origin + placement.extent - eye) / d;
    let t_in = lo.min(hi).max_element().max(0.0);
    let wall = (-0.9 - eye.z) / d.z;
    (t_in, wall)
}

#[test]
fn sunlit_fog_matches_the_closed_form_and_no_fog_is_a_copy() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene(SIGMA);
    let fog = run(&gpu, &s, "1");
    assert_eq!(fog.scatter_size, [96, 54, 1], "march resolution");
    let p = &fog.placement;
    assert!(
        p.origin.z + p.extent.z > 5.0 && p.origin.z < -0.9,
        "the volume should reach from the wall towards the eye: {p:?}"
    );
    let c = Vec3::new(1.0, 0.8, 0.6) * 2.0;
    let (mut worst, mut checked) = (0.0f32, 0);
    // pixels away from the image border (the blur clamps there)
    for y in (8..H - 8).step_by(5) {
        for x in (8..W - 8).step_by(7) {
            let (a, b) = ray_interval(&s, p, x, y);
            assert!(
                b > a + 1.0,
                "pixel ({x}, {y}): the ray should cross the volume"
            );
            let scattered =
                c / (4.0 * std::f32::consts::PI) * ((-SIGMA * a).exp() - (-SIGMA * b).exp());
            let i = ((y * W + x) * 4) as usize;
            let surface = Vec3::from_slice(&fog.hdr[i..i + 3]);
            let want = surface * (-SIGMA * b).exp() + scattered;
            let got = Vec3::from_slice(&fog.fogged[i..i + 3]);
            let err = ((got - want).abs() / (want.abs() + Vec3::splat(1e-3))).max_element();
            worst = worst.max(err);
            checked += 1;
            assert!(
                err <= 0.01,
                "pixel ({x}, {y}): fogged {got} != {want} (surface {surface}, scattered {scattered}, a {a}, b {b})"
            );
        }
    }
    println!("fog: {checked} pixels within {worst:.2e} (relative) of the closed form");

    // no fog: density 0 in the scene, or foginess 0, copies the shaded frame
    for (name, r) in [
        ("fog_density 0", run(&gpu, &scene(0.0), "1")),
        ("foginess 0", run(&gpu, &s, "0")),
    ] {
        assert_eq!(r.fogged, r.hdr, "{name}: the fog node must copy its input");
    }
}

#[test]
fn point_light_march_matches_the_same_sums_on_the_cpu() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut s = scene(SIGMA);
    s.sun = None;
    s.lights = vec![PointLight {
        position: [1.0, 0.5, 2.0],
        colour: [1.0, 0.6, 0.3],
        intensity: 3.0,
        radius: 6.0,
        falloff: Default::default(),
    }];
    // no blur, so the march target holds each pixel's own jittered sum
    let r = run_with(
        &gpu,
        &s,
        "1",
        &[("fog.blur_sigma", "0"), ("fog.steps", "12")],
    );
    let [mw, mh, _] = r.scatter_size;
    let (mut worst, mut checked, mut lit) = (0.0f32, 0, 0);
    for y in (3..mh - 3).step_by(4) {
        for x in (3..mw - 3).step_by(5) {
            // the eye ray through this march pixel's centre, where the composite's
            // upsampling reads the march back (not through the centre of the output
            // pixel under it, up to half an output pixel away)
            let at = [
                (x as f32 + 0.5) / mw as f32 * W as f32,
                (y as f32 + 0.5) / mh as f32 * H as f32,
            ];
            let (a, b) = ray_interval_at(&s, &r.placement, at);
            let (eye, d) = eye_ray_at(&s, [W, H], at);
            let jitter = ((x & 1) + 2 * (y & 1)) as f32 * 0.25 + 0.125;
            let step = (b - a) / 12.0;
            let mut want = Vec3::ZERO;
            for k in 0..12 {
                let s0 = a + k as f32 * step;
                let w = (-SIGMA * s0).exp() - (-SIGMA * (s0 + step)).exp();
                let p = eye + d * (s0 + jitter * step);
                let uvw = (p - r.placement.origin) / r.placement.extent;
                let light = Vec3::new(
                    trilinear(&r.sh0, r.volume_size, 4, 0, uvw),
                    trilinear(&r.sh0, r.volume_size, 4, 1, uvw),
                    trilinear(&r.sh0, r.volume_size, 4, 2, uvw),
                );
                want += w * light * trilinear(&r.sh1, r.volume_size, 4, 3, uvw);
            }
            want /= 4.0 * std::f32::consts::PI;
            let i = ((y * mw + x) * 4) as usize;
            let got = Vec3::from_slice(&r.scatter[i..i + 3]);
            let err = ((got - want).abs() / (want.abs() + Vec3::splat(2e-3))).max_element();
            worst = worst.max(err);
            checked += 1;
            lit += usize::from(want.x > 0.01);
            assert!(
                err <= 0.02,
                "march pixel ({x}, {y}): GPU {got} != CPU {want} (a {a}, b {b})"
            );
        }
    }
    assert!(
        lit * 4 > checked,
        "too few pixels see the light: {lit} of {checked}"
    );
    println!("fog march: {checked} pixels ({lit} lit) within {worst:.2e} of the CPU sums");
}
