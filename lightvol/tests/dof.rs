//! GPU tests of the depth of field: the blur against `dof_cpu` over the frame and
//! depth read back, a pinhole camera's exact copy, and a wall in focus kept sharp.

mod common;

use common::boxed;
use voxlight_graph::{texel::decode_f16, Gpu, Graph};
use voxlight_lightvol::{
    dof_cpu, DofNode, DofParams, ForwardNode, Lens, SplatNode, DEPTH, HDR, HDR_DOF,
};
use voxlight_scene::{PointLight, Scene};
use voxlight_voxel::{SceneNode, VoxelizeNode};

const W: u32 = 120;
const H: u32 = 68;

/// Boxes at several depths in front of a wall, under one light, through a lens of
/// `aperture` in focus at `focus`.
fn scene(aperture: f32, focus: Option<f32>) -> Scene {
    let mut wall = boxed([20.0, 12.0, 0.2], [0.0, 0.0, -3.0]);
    wall.material.albedo = [0.7, 0.7, 0.7];
    let mut near = boxed([1.0, 1.0, 1.0], [-1.5, -0.5, 4.0]);
    near.material.albedo = [0.9, 0.2, 0.1];
    let mut mid = boxed([1.2, 2.0, 1.2], [0.8, 0.0, 0.0]);
    mid.material.albedo = [0.1, 0.8, 0.2];
    let mut s = Scene {
        objects: vec![wall, near, mid],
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
    s.camera.aperture = aperture;
    s.camera.focus = focus;
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

struct Run {
    hdr: Vec<[f32; 4]>,
    depth: Vec<f32>,
    out: Vec<[f32; 4]>,
}

fn run(gpu: &Gpu, s: &Scene, set: &[(&str, &str)]) -> Run {
    let mut g = Graph::new();
    g.add(SceneNode::new(s, W as f32 / H as f32).unwrap())
        .unwrap();
    g.add(VoxelizeNode::new(s)).unwrap();
    g.add(SplatNode::unshadowed()).unwrap();
    g.add(ForwardNode::new(W, H)).unwrap();
    g.add(DofNode::reading(s, HDR)).unwrap();
    for (k, v) in [("voxelize.width", "96"), ("voxelize.height", "54")]
        .iter()
        .chain(set)
    {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    let outputs = [HDR_DOF.name(), HDR.name(), DEPTH.name()];
    let mut cg = g.compile(gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    let rgba = |v: Vec<f32>| v.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
    Run {
        hdr: rgba(decode_f16(&cg.read_texture(gpu, HDR, 0).unwrap())),
        depth: bytemuck::cast_slice(&cg.read_texture(gpu, DEPTH, 0).unwrap()).to_vec(),
        out: rgba(decode_f16(&cg.read_texture(gpu, HDR_DOF, 0).unwrap())),
    }
}

#[test]
fn the_blur_matches_the_cpu_and_a_pinhole_copies() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene(1.0, Some(10.0));
    let params = DofParams {
        max_radius: 8.0,
        samples: 48,
    };
    let r = run(&gpu, &s, &[("dof.max_radius", "8"), ("dof.samples", "48")]);
    let lens = Lens::of(&s, [W, H]);
    let cpu = dof_cpu(&r.hdr, &r.depth, [W, H], &lens, &params);
    let (mut worst, mut blurred) = (0.0f32, 0);
    for (i, (got, want)) in r.out.iter().zip(&cpu).enumerate() {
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
        blurred += usize::from((want[1] - r.hdr[i][1]).abs() > 0.01);
    }
    // the nearest box (6 units away, focus 10): circles of several pixels
    let zc = lens.view_depth(r.depth[(H / 2 * W + W / 2) as usize]);
    println!(
        "dof: within {worst:.1e} of the CPU; {blurred} pixels changed by more than 0.01; circle {:.2} px at the centre (depth {zc:.2}), {:.2} px at depth 6",
        lens.coc(zc, 8.0),
        lens.coc(6.0, 8.0)
    );
    assert!(blurred > 300, "{blurred} pixels blurred");
    assert!(lens.coc(6.0, 8.0) > 2.0);

    // a pinhole: the input bit for bit
    let pin = run(&gpu, &scene(0.0, None), &[]);
    assert_eq!(pin.out, pin.hdr, "a pinhole camera copies");
}

/// A wall facing the camera at the focus distance: every circle under half a pixel,
/// so the blur leaves it as it was (to fp16).
#[test]
fn a_wall_in_focus_stays_sharp() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut s = scene(0.5, Some(12.9));
    s.objects.truncate(1);
    let r = run(&gpu, &s, &[]);
    let mut worst = 0.0f32;
    for (got, was) in r.out.iter().zip(&r.hdr) {
        for c in 0..3 {
            worst = worst.max((got[c] - was[c]).abs() / (was[c].abs() + 1e-3));
        }
    }
    println!("dof: a wall in focus changed by at most {worst:.1e} (relative)");
    assert!(worst <= 2e-3, "{worst}");
}

#[test]
fn bad_dof_settings_are_named() {
    use voxlight_graph::Node;
    let mut n = DofNode::reading(&scene(0.1, None), HDR);
    for (k, v) in [
        ("max_radius", "0.5"),
        ("max_radius", "100"),
        ("samples", "0"),
    ] {
        let e = n
            .set_param(k, v)
            .err()
            .unwrap_or_else(|| panic!("{k}={v} accepted"));
        assert!(e.to_string().contains(&format!("dof.{k}")), "{e}");
    }
    let mut bad = scene(0.1, None);
    bad.camera.aperture = -1.0;
    let e = bad.validate().unwrap_err();
    assert!(e.to_string().contains("camera.aperture"), "{e}");
}
