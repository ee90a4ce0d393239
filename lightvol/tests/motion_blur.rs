//! GPU tests of the motion blur: the blur of a moving camera and a moving object
//! against `motion_blur_cpu` over the frame, depth and object motion read back, a
//! still scene's exact copy, and named bad settings.

mod common;

use voxlight_graph::Gpu;
use voxlight_lightvol::{
    motion_blur_cpu, motion_blur_layers_cpu, DofNode, FogNode, FrontLayer, Motion, MotionBlurNode,
    MotionBlurParams, DEPTH, FOGGED, HDR, HDR_BEHIND, HDR_DOF, HDR_DOF_BEHIND, HDR_DOF_FRONT,
    HDR_FRONT, HDR_MOTION, TRANSPARENT_DISTANCE, TRANSPARENT_VELOCITY, VELOCITY,
};
use voxlight_scene::Scene;

const W: u32 = 120;
const H: u32 = 68;

/// [`common::boxes_before_wall`], the camera moving at `velocity` over a shutter of
/// 1/30 s and the middle box at `box_velocity`.
fn scene(velocity: [f32; 3], box_velocity: [f32; 3]) -> Scene {
    let mut s = common::boxes_before_wall();
    s.objects[2].velocity = box_velocity;
    s.camera.velocity = velocity;
    s.camera.shutter = 1.0 / 30.0;
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

struct Run {
    hdr: Vec<[f32; 4]>,
    depth: Vec<f32>,
    objects: Vec<[f32; 4]>,
    out: Vec<[f32; 4]>,
}

fn run(gpu: &Gpu, s: &Scene, set: &[(&str, &str)]) -> Run {
    let outputs = [HDR_MOTION.name(), HDR.name(), DEPTH.name(), VELOCITY.name()];
    let node = MotionBlurNode::reading(s, HDR);
    let cg = common::run_post(gpu, s, [W, H], node, set, &outputs);
    Run {
        hdr: common::read_rgba(gpu, &cg, HDR),
        depth: bytemuck::cast_slice(&cg.read_texture(gpu, DEPTH, 0).unwrap()).to_vec(),
        objects: common::read_rgba(gpu, &cg, VELOCITY),
        out: common::read_rgba(gpu, &cg, HDR_MOTION),
    }
}

/// The camera moving sideways and toward the scene at once, and the middle box moving
/// up and away across it: the GPU's blur equals the CPU's (a tap
/// whose position rounds the other way in f32 may land one pixel over, so a handful
/// of pixels may differ by more), and a still camera copies bit for bit.
#[test]
fn the_blur_matches_the_cpu_and_a_still_camera_copies() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene([60.0, 12.0, -45.0], [-30.0, 45.0, -20.0]);
    let params = MotionBlurParams {
        max_radius: 10.0,
        samples: 20,
        ..Default::default()
    };
    let r = run(
        &gpu,
        &s,
        &[
            ("motion_blur.max_radius", "10"),
            ("motion_blur.samples", "20"),
        ],
    );
    let motion = Motion::of(&s, [W, H]);
    let cpu = motion_blur_cpu(&r.hdr, &r.depth, &r.objects, &motion, &params);
    // the box's pixels carry its motion, velocity * shutter / 2
    let want = [-0.5f32, 0.75, -1.0 / 3.0];
    let on_box = r
        .objects
        .iter()
        .filter(|o| (0..3).all(|c| (o[c] - want[c]).abs() < 2e-3))
        .count();
    assert!(on_box > 100, "{on_box} pixels carry the box's motion");
    let (worst, off) = common::against(&r.out, &cpu, 4);
    let blurred = cpu
        .iter()
        .zip(&r.hdr)
        .filter(|(want, was)| (want[1] - was[1]).abs() > 0.01)
        .count();
    let c = (H / 2 * W + W / 2) as usize;
    let v = motion.velocity(
        [W as f32 / 2.0 + 0.5, H as f32 / 2.0 + 0.5],
        motion.view_depth(r.depth[c]),
        [r.objects[c][0], r.objects[c][1], r.objects[c][2]],
        10.0,
    );
    println!(
        "motion blur: {} of {} pixels within {worst:.1e} of the CPU, {off} farther; {blurred} changed by more than 0.01; half motion at the centre {:.2} px",
        cpu.len() - off,
        cpu.len(),
        v[0].hypot(v[1])
    );
    assert!(
        off * 200 <= cpu.len(),
        "{off} of {} pixels differ from the CPU by more than 0.5%",
        cpu.len()
    );
    assert!(blurred > 600, "{blurred} pixels blurred");
    assert!(v[0].hypot(v[1]) > 2.0);

    // nothing moving: the input bit for bit
    let still = run(&gpu, &scene([0.0; 3], [0.0; 3]), &[]);
    assert_eq!(still.out, still.hdr, "a still scene copies");
    assert!(still.objects.iter().all(|o| o[..3] == [0.0; 3]));
}

#[test]
fn bad_motion_blur_settings_are_named() {
    use voxlight_graph::Node;
    let mut n = MotionBlurNode::reading(&scene([1.0, 0.0, 0.0], [0.0; 3]), HDR);
    for (k, v) in [
        ("max_radius", "0.5"),
        ("max_radius", "65"),
        ("samples", "0"),
        ("samples", "257"),
        ("layers", "0"),
    ] {
        let e = n
            .set_param(k, v)
            .err()
            .unwrap_or_else(|| panic!("{k}={v} accepted"));
        assert!(e.to_string().contains(&format!("motion_blur.{k}")), "{e}");
    }
    let mut bad = scene([0.0; 3], [0.0; 3]);
    bad.camera.shutter = -0.01;
    let e = bad.validate().unwrap_err();
    assert!(e.to_string().contains("camera.shutter"), "{e}");
    bad.camera.shutter = 0.01;
    bad.camera.velocity = [0.0, f32::NAN, 0.0];
    let e = bad.validate().unwrap_err();
    assert!(e.to_string().contains("camera.velocity"), "{e}");
}

/// A spinning box writes each of its pixels' own motion: the spin's half chord
/// crossed with the point's offset from the box's centre (the point found from the
/// depth buffer along the pixel's eye ray), so its edges move and its centre stays.
#[test]
fn a_spinning_box_writes_each_points_motion() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut s = scene([0.0; 3], [0.0; 3]);
    s.objects[2].spin = [0.0, 0.0, 600.0];
    let r = run(&gpu, &s, &[]);
    let motion = Motion::of(&s, [W, H]);
    let o = voxlight_voxel::gpu::objects(&s)[2];
    let (spin, centre) = (
        glam::Vec3::from_slice(&o.spin[..3]),
        glam::Vec3::from_slice(&o.centre[..3]),
    );
    let fwd = s.camera.forward();
    let (mut seen, mut worst, mut largest) = (0, 0.0f32, 0.0f32);
    for y in 0..H {
        for x in 0..W {
            let i = (y * W + x) as usize;
            let got = glam::Vec3::from_slice(&r.objects[i][..3]);
            if got == glam::Vec3::ZERO {
                continue;
            }
            let (eye, dir) = common::eye_ray(&s, [W, H], x, y);
            let p = eye + dir * (motion.view_depth(r.depth[i]) / dir.dot(fwd));
            let want = spin.cross(p - centre);
            worst = worst.max((got - want).length());
            largest = largest.max(want.length());
            seen += 1;
        }
    }
    println!("spinning box: {seen} pixels, motion up to {largest:.3}, off by at most {worst:.1e}");
    assert!(seen > 100, "{seen} pixels carry a motion");
    assert!(largest > 0.05, "{largest}");
    assert!(worst < 0.02 * largest, "{worst} against {largest}");
    // and the smear follows the CPU's
    let cpu = motion_blur_cpu(
        &r.hdr,
        &r.depth,
        &r.objects,
        &motion,
        &MotionBlurParams::default(),
    );
    let off = r
        .out
        .iter()
        .zip(&cpu)
        .filter(|(g, c)| (0..3).any(|k| (g[k] - c[k]).abs() > 5e-3 * (c[k].abs() + 0.01)))
        .count();
    assert!(off * 200 <= cpu.len(), "{off} pixels differ from the CPU");
}

/// [`scene`] with a glass pane (alpha 0.5, blue) 3.5 units from the camera, before
/// the near box's left half and the wall, moving at `pane_velocity`.
fn pane_scene(velocity: [f32; 3], pane_velocity: [f32; 3]) -> Scene {
    let mut s = scene(velocity, [0.0; 3]);
    let mut pane = common::boxed([2.0, 1.6, 0.05], [-2.2, 0.2, 6.5]);
    pane.material.albedo = [0.2, 0.3, 0.9];
    pane.material.alpha = 0.5;
    pane.velocity = pane_velocity;
    s.objects.push(pane);
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// The forward pass, the fog's composite and a `motion_blur` node with the two
/// layers: a pane moving sideways before a still scene (and, second, a camera moving
/// past both), the blur of the fogged frame against `motion_blur_layers_cpu` over the
/// layers read back, and `motion_blur.layers=1` against `motion_blur_cpu`, which
/// leaves the moving pane sharp (it writes no opaque motion).
#[test]
fn two_layers_match_the_cpu() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let outputs = [
        HDR_MOTION.name(),
        FOGGED.name(),
        HDR_FRONT.name(),
        HDR_BEHIND.name(),
        DEPTH.name(),
        VELOCITY.name(),
        TRANSPARENT_DISTANCE.name(),
        TRANSPARENT_VELOCITY.name(),
    ];
    for (name, camera) in [
        ("a moving pane", [0.0; 3]),
        ("and a moving camera", [20.0, 0.0, 0.0]),
    ] {
        let s = pane_scene(camera, [60.0, 0.0, 0.0]);
        let motion = Motion::of(&s, [W, H]);
        let mut results = Vec::new();
        for layers in [2, 1] {
            let nodes: Vec<Box<dyn voxlight_graph::Node>> = vec![
                Box::new(FogNode::new(&s, W, H)),
                Box::new(MotionBlurNode::reading(&s, FOGGED).with_layers()),
            ];
            let l = layers.to_string();
            let set = [
                ("motion_blur.max_radius", "12"),
                ("motion_blur.samples", "24"),
                ("motion_blur.layers", l.as_str()),
            ];
            let cg = common::run_chain(&gpu, &s, [W, H], nodes, &set, &outputs);
            let fogged = common::read_rgba(&gpu, &cg, FOGGED);
            let depth: Vec<f32> =
                bytemuck::cast_slice(&cg.read_texture(&gpu, DEPTH, 0).unwrap()).to_vec();
            let objects = common::read_rgba(&gpu, &cg, VELOCITY);
            let params = MotionBlurParams {
                max_radius: 12.0,
                samples: 24,
                layers,
            };
            let want = if layers == 2 {
                let distance = voxlight_graph::texel::decode_f16(
                    &cg.read_texture(&gpu, TRANSPARENT_DISTANCE, 0).unwrap(),
                );
                let front = common::read_rgba(&gpu, &cg, HDR_FRONT);
                let behind = common::read_rgba(&gpu, &cg, HDR_BEHIND);
                let velocity = common::read_rgba(&gpu, &cg, TRANSPARENT_VELOCITY);
                // the pane's pixels carry its motion (velocity * shutter / 2), weighted
                let on_pane = velocity
                    .iter()
                    .zip(&front)
                    .filter(|(v, f)| f[3] < 0.9 && (v[0] / (1.0 - f[3]) - 1.0).abs() < 2e-3)
                    .count();
                assert!(on_pane > 200, "{on_pane} pixels carry the pane's motion");
                let layer = FrontLayer {
                    front: &front,
                    behind: &behind,
                    coverage: &front,
                    distance: &distance,
                    velocity: &velocity,
                };
                motion_blur_layers_cpu(&fogged, &depth, &objects, &layer, &motion, &params)
            } else {
                motion_blur_cpu(&fogged, &depth, &objects, &motion, &params)
            };
            let got = common::read_rgba(&gpu, &cg, HDR_MOTION);
            let (worst, off) = common::against(&got, &want, 4);
            println!(
                "motion blur, {name}, {layers} layer(s): {} of {} pixels within {worst:.1e} of the CPU, {off} farther",
                want.len() - off,
                want.len()
            );
            assert!(
                off * 200 <= want.len(),
                "{off} pixels differ from the CPU by more than 0.5%"
            );
            results.push((got, fogged));
        }
        // the pane moves 2 units over the shutter (about 30 pixels at its depth): two
        // layers smear it, one does not
        let (two, one) = (&results[0].0, &results[1].0);
        let differ = two
            .iter()
            .zip(one)
            .filter(|(a, b)| (0..3).any(|c| (a[c] - b[c]).abs() > 0.02))
            .count();
        println!("motion blur, {name}: {differ} pixels differ by more than 0.02 between two layers and one");
        assert!(differ > 100, "{differ} pixels differ");
    }
}

/// The standard frame's chain: the fog (in fog), the depth of field with the two
/// layers (the lens open on the moving pane) and the motion blur splitting the depth
/// of field's output against its blurred layers. The GPU's smear equals
/// `motion_blur_layers_cpu` over what the depth of field handed on; the pane's blurred
/// halo moves with it (pixels the blurred front covers beyond the pane's own smear
/// differ from the depth of field's frame).
#[test]
fn after_the_depth_of_field_the_blurred_layers_are_smeared() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut s = pane_scene([0.0; 3], [60.0, 0.0, 0.0]);
    s.camera.aperture = 0.6;
    s.camera.focus = Some(10.0);
    s.fog_density = 0.03;
    let outputs = [
        HDR_MOTION.name(),
        HDR_DOF.name(),
        HDR_DOF_FRONT.name(),
        HDR_DOF_BEHIND.name(),
        HDR_FRONT.name(),
        DEPTH.name(),
        VELOCITY.name(),
        TRANSPARENT_DISTANCE.name(),
        TRANSPARENT_VELOCITY.name(),
    ];
    let nodes: Vec<Box<dyn voxlight_graph::Node>> = vec![
        Box::new(FogNode::new(&s, W, H)),
        Box::new(DofNode::reading(&s, FOGGED).with_layers()),
        Box::new(
            MotionBlurNode::reading(&s, HDR_DOF).with_layers_of(HDR_DOF_FRONT, HDR_DOF_BEHIND),
        ),
    ];
    let set = [
        ("dof.max_radius", "8"),
        ("motion_blur.max_radius", "12"),
        ("motion_blur.samples", "24"),
    ];
    let cg = common::run_chain(&gpu, &s, [W, H], nodes, &set, &outputs);
    let read = |slot| common::read_rgba(&gpu, &cg, slot);
    let (dof, dof_front, dof_behind) = (read(HDR_DOF), read(HDR_DOF_FRONT), read(HDR_DOF_BEHIND));
    let coverage = read(HDR_FRONT);
    let depth: Vec<f32> = bytemuck::cast_slice(&cg.read_texture(&gpu, DEPTH, 0).unwrap()).to_vec();
    let distance =
        voxlight_graph::texel::decode_f16(&cg.read_texture(&gpu, TRANSPARENT_DISTANCE, 0).unwrap());
    let velocity = read(TRANSPARENT_VELOCITY);
    let layer = FrontLayer {
        front: &dof_front,
        behind: &dof_behind,
        coverage: &coverage,
        distance: &distance,
        velocity: &velocity,
    };
    let params = MotionBlurParams {
        max_radius: 12.0,
        samples: 24,
        layers: 2,
    };
    let motion = Motion::of(&s, [W, H]);
    let want = motion_blur_layers_cpu(&dof, &depth, &read(VELOCITY), &layer, &motion, &params);
    let got = read(HDR_MOTION);
    let (worst, off) = common::against(&got, &want, 4);
    // the halo: pixels the blurred front covers but the pane itself does not
    let halo = dof_front
        .iter()
        .zip(&coverage)
        .filter(|(d, f)| d[3] < 0.95 && f[3] > 0.999)
        .count();
    println!(
        "motion blur after the depth of field: {} of {} pixels within {worst:.1e} of the CPU, {off} farther; {halo} pixels of the pane's blurred halo",
        want.len() - off,
        want.len()
    );
    assert!(halo > 50, "{halo} halo pixels");
    assert!(
        off * 200 <= want.len(),
        "{off} pixels differ from the CPU by more than 0.5%"
    );
}
