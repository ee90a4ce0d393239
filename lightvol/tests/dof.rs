//! GPU tests of the depth of field: the blur against `dof_cpu` over the frame and
//! depth read back, a pinhole camera's exact copy, a wall in focus kept sharp, and
//! the two layers (a pane before the boxes) against `dof_layers_cpu`.

mod common;

use voxlight_graph::Gpu;
use voxlight_lightvol::{
    dof_cpu, dof_layers_cpu, DofNode, DofParams, FogNode, Lens, ParticlesNode, Sprite, DEPTH,
    FOGGED, HDR, HDR_BEHIND, HDR_DOF, HDR_DOF_BEHIND, HDR_DOF_FRONT, HDR_FRONT, HDR_PARTICLES,
    TRANSPARENT_DISTANCE,
};
use voxlight_scene::Scene;

const W: u32 = 120;
const H: u32 = 68;

/// [`common::boxes_before_wall`] through a lens of `aperture` in focus at `focus`.
fn scene(aperture: f32, focus: Option<f32>) -> Scene {
    let mut s = common::boxes_before_wall();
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
    let outputs = [HDR_DOF.name(), HDR.name(), DEPTH.name()];
    let cg = common::run_post(gpu, s, [W, H], DofNode::reading(s, HDR), set, &outputs);
    Run {
        hdr: common::read_rgba(gpu, &cg, HDR),
        depth: bytemuck::cast_slice(&cg.read_texture(gpu, DEPTH, 0).unwrap()).to_vec(),
        out: common::read_rgba(gpu, &cg, HDR_DOF),
    }
}

#[test]
fn the_blur_matches_the_cpu_and_a_pinhole_copies() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene(1.0, Some(10.0));
    let params = DofParams {
        max_radius: 8.0,
        samples: 48,
        ..Default::default()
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

/// [`scene`] with a glass pane (alpha 0.5, blue) 3.5 units from the camera, before
/// the near box's left half and the wall: out of focus (focus 10, the mid box).
fn pane_scene() -> Scene {
    let mut s = scene(1.0, Some(10.0));
    let mut pane = common::boxed([2.0, 1.6, 0.05], [-2.2, 0.2, 6.5]);
    pane.material.albedo = [0.2, 0.3, 0.9];
    pane.material.alpha = 0.5;
    s.objects.push(pane);
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// A few particles over the pane and the wall (light grey sprites, 4 to 7 units from
/// the camera), so that the frame the depth of field reads differs from the fog's
/// layers laid together and the split has something to share out.
fn sprites() -> Vec<Sprite> {
    (0..24)
        .map(|i| {
            let t = i as f32 / 23.0;
            Sprite {
                position: [-3.5 + 4.0 * t, 0.6 - 0.8 * t, 6.0 - 3.0 * t],
                radius: 0.35,
                albedo: [0.8, 0.8, 0.75],
                alpha: 0.6,
                ..Default::default()
            }
        })
        .collect()
}

/// The forward pass, the fog node's composite (in fog), particles laid over it and a
/// `dof` node with the two layers: the blur against `dof_layers_cpu` over the layers
/// read back, the frame and the blurred layers it hands on, and `dof.layers=1`
/// against `dof_cpu` (the pane blurred as the surface behind it).
#[test]
fn two_layers_match_the_cpu() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut s = pane_scene();
    s.fog_density = 0.03;
    let outputs = [
        HDR_DOF.name(),
        HDR_DOF_FRONT.name(),
        HDR_DOF_BEHIND.name(),
        HDR_PARTICLES.name(),
        FOGGED.name(),
        HDR_FRONT.name(),
        HDR_BEHIND.name(),
        DEPTH.name(),
        TRANSPARENT_DISTANCE.name(),
    ];
    let lens = Lens::of(&s, [W, H]);
    let mut results = Vec::new();
    for layers in [2, 1] {
        let particles = ParticlesNode::reading(&s, FOGGED)
            .with_sprites(sprites())
            .unwrap_or_else(|e| panic!("{e}"));
        let nodes: Vec<Box<dyn voxlight_graph::Node>> = vec![
            Box::new(FogNode::new(&s, W, H)),
            Box::new(particles),
            Box::new(DofNode::reading(&s, HDR_PARTICLES).with_layers()),
        ];
        let l = layers.to_string();
        let set = [
            ("particles.soft_z", "0"),
            ("dof.max_radius", "10"),
            ("dof.samples", "48"),
            ("dof.layers", l.as_str()),
        ];
        let cg = common::run_chain(&gpu, &s, [W, H], nodes, &set, &outputs);
        let input = common::read_rgba(&gpu, &cg, HDR_PARTICLES);
        let fogged = common::read_rgba(&gpu, &cg, FOGGED);
        let depth: Vec<f32> =
            bytemuck::cast_slice(&cg.read_texture(&gpu, DEPTH, 0).unwrap()).to_vec();
        let front = common::read_rgba(&gpu, &cg, HDR_FRONT);
        let behind = common::read_rgba(&gpu, &cg, HDR_BEHIND);
        let params = DofParams {
            max_radius: 10.0,
            samples: 48,
            layers,
        };
        let got = common::read_rgba(&gpu, &cg, HDR_DOF);
        let got_front = common::read_rgba(&gpu, &cg, HDR_DOF_FRONT);
        let got_behind = common::read_rgba(&gpu, &cg, HDR_DOF_BEHIND);
        if layers == 2 {
            let distance = voxlight_graph::texel::decode_f16(
                &cg.read_texture(&gpu, TRANSPARENT_DISTANCE, 0).unwrap(),
            );
            // the fog's two layers make up its frame; the particles changed it over
            // the pane
            let (mut covered, mut added) = (0, 0);
            for (((x, f), b), i) in fogged.iter().zip(&front).zip(&behind).zip(&input) {
                for c in 0..3 {
                    let made = b[c] * f[3] + f[c];
                    assert!(
                        (made - x[c]).abs() <= 2e-3 * (x[c].abs() + 0.01),
                        "{x:?} != {b:?} under {f:?}"
                    );
                }
                covered += usize::from(f[3] < 0.9);
                added += usize::from(f[3] < 0.9 && (i[1] - x[1]).abs() > 0.01);
            }
            assert!(covered > 200, "the pane covers {covered} pixels");
            assert!(
                added > 20,
                "the particles change {added} of the pane's pixels"
            );
            let want = dof_layers_cpu(
                &input,
                &depth,
                &front,
                &behind,
                &distance,
                [W, H],
                &lens,
                &params,
            );
            for (name, g, w, ch) in [
                ("frame", &got, &want.frame, 4),
                ("front", &got_front, &want.front, 4),
                ("behind", &got_behind, &want.behind, 3),
            ] {
                let (worst, off) = common::against(g, w, ch);
                println!(
                    "dof, two layers, {name}: within {worst:.1e} of the CPU, {off} pixels farther"
                );
                assert_eq!(
                    off, 0,
                    "{off} pixels of the {name} differ from the CPU's by more than 0.5%"
                );
            }
            // laid together, the blurred layers are the frame
            for ((g, f), b) in got.iter().zip(&got_front).zip(&got_behind) {
                for c in 0..3 {
                    let made = b[c] * f[3] + f[c];
                    assert!(
                        (made - g[c]).abs() <= 4e-3 * (g[c].abs() + 0.01),
                        "{g:?} != {b:?} under {f:?}"
                    );
                }
            }
        } else {
            let want = dof_cpu(&input, &depth, [W, H], &lens, &params);
            let (worst, off) = common::against(&got, &want, 4);
            println!("dof, one layer: within {worst:.1e} of the CPU");
            assert_eq!(
                off, 0,
                "{off} pixels differ from the CPU's by more than 0.5%"
            );
            // one layer hands the fog's layers on
            assert_eq!(got_front, front);
            assert_eq!(got_behind, behind);
        }
        results.push(got);
    }
    // the pane, 3.5 units away, is blurred over circles of 10 pixels with two layers;
    // with one it takes the circles of the boxes and the wall behind it
    let differ = results[0]
        .iter()
        .zip(&results[1])
        .filter(|(a, b)| (0..3).any(|c| (a[c] - b[c]).abs() > 0.02))
        .count();
    println!(
        "dof: {differ} pixels differ by more than 0.02 between two layers and one; front circle {:.2} px",
        lens.coc(3.5, 10.0)
    );
    assert!(differ > 100, "{differ} pixels differ");
}

#[test]
fn bad_dof_settings_are_named() {
    use voxlight_graph::Node;
    let mut n = DofNode::reading(&scene(0.1, None), HDR);
    for (k, v) in [
        ("max_radius", "0.5"),
        ("max_radius", "100"),
        ("samples", "0"),
        ("layers", "3"),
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
