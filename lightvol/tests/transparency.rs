//! GPU test of the forward pass's transparency against the compositing formula.
//!
//! Emission only (no light, no sky): every pixel is the emissive colours of the
//! surfaces on its eye ray, blended back to front with their alphas. A quad (one
//! surface, alpha 0.5, red) stands in front of a thin box (two surfaces, alpha 0.25,
//! green) in front of an opaque blue wall, and the near quad is listed first, so a
//! draw in scene order would blend it under the box. Three regions have closed forms:
//! both panes `0.5 R + 0.5 (0.25 G + 0.75 (0.25 G + 0.75 B))`, the box alone
//! `0.25 G + 0.75 (0.25 G + 0.75 B)`, the quad alone `0.5 R + 0.5 B`. An opaque white
//! block in front of the quad's upper left must hide everything behind it
//! (the transparent draw is depth-tested against the opaque surfaces).
//!
//! Measured: error 0 in every region (these weights and colours are exact in fp16).
//! Sorting the transparent triangles front to back instead failed the test by 0.22
//! (behind both panes), and drawing them without the depth test by 0.5 (at the block).

mod common;

use common::eye_ray;
use glam::Vec3;
use voxlight_graph::{texel::decode_f16, Gpu, Graph, Node};
use voxlight_lightvol::{FogNode, ForwardNode, SplatNode, FOGGED};
use voxlight_scene::{Object, Scene, Shape, Transform};
use voxlight_voxel::{SceneNode, VoxelizeNode};

const W: u32 = 96;
const H: u32 = 54;

/// An emissive object of `shape` at `at` with `alpha`, no diffuse or specular.
fn emitter(shape: Shape, at: [f32; 3], emissive: [f32; 3], alpha: f32) -> Object {
    let mut o = Object::new(shape);
    o.transform = Transform {
        translation: at,
        ..Default::default()
    };
    o.material.albedo = [0.0; 3];
    o.material.specular = 0.0;
    o.material.emissive = emissive;
    o.material.alpha = alpha;
    o
}

/// An emissive box of `size` at `at` (see [`emitter`]).
fn boxed_emitter(size: [f32; 3], at: [f32; 3], emissive: [f32; 3], alpha: f32) -> Object {
    emitter(Shape::Box { size }, at, emissive, alpha)
}

fn scene() -> Scene {
    let mut s = Scene {
        objects: vec![
            emitter(
                Shape::Quad { size: [4.0, 4.0] },
                [-1.0, 0.0, 2.0],
                [1.0, 0.0, 0.0],
                0.5,
            ),
            boxed_emitter([4.0, 4.0, 0.2], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0], 0.25),
            boxed_emitter([0.6, 0.6, 0.6], [-1.4, 0.85, 4.0], [1.0, 1.0, 1.0], 1.0),
            boxed_emitter([40.0, 40.0, 1.0], [0.0, 0.0, -0.5], [0.0, 0.0, 1.0], 1.0),
        ],
        lights: vec![],
        ..Default::default()
    };
    s.sky.intensity = 0.0;
    s.camera.position = [0.0, 0.0, 10.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s.camera.fov = 40.0;
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// scene -> voxelize -> unshadowed splat -> forward -> fog (no fog here: the
/// composite lays the transparent surfaces over the opaque frame); the image (RGBA).
fn hdr(gpu: &Gpu, s: &Scene, blend: bool) -> Vec<f32> {
    let mut cg = compiled(gpu, s, blend);
    cg.run(gpu).unwrap();
    decode_f16(&cg.read_texture(gpu, FOGGED, 0).unwrap())
}

fn compiled(gpu: &Gpu, s: &Scene, blend: bool) -> voxlight_graph::CompiledGraph {
    let mut g = Graph::new();
    g.add(SceneNode::new(s, W as f32 / H as f32).unwrap())
        .unwrap();
    g.add(VoxelizeNode::new(s)).unwrap();
    g.add(SplatNode::unshadowed()).unwrap();
    g.add(ForwardNode::new(W, H)).unwrap();
    g.add(FogNode::new(s, W, H)).unwrap();
    for (k, v) in [
        ("voxelize.width", "96"),
        ("voxelize.height", "56"),
        ("forward.blend", if blend { "true" } else { "false" }),
    ] {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    g.compile(gpu, &[FOGGED.name()])
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Per pixel clear of every edge: which region it is in (0 both panes, 1 the quad
/// alone, 2 the box alone, 3 the wall alone, 4 the opaque block) and its closed-form
/// colour.
fn expected(s: &Scene, x: u32, y: u32) -> Option<(usize, Vec3)> {
    let (o, d) = eye_ray(s, [W, H], x, y);
    let at = |z: f32| o + d * ((z - o.z) / d.z);
    let inside = |p: Vec3, cx: f32, m: f32| (p.x - cx).abs() < 2.0 - m && p.y.abs() < 2.0 - m;
    // the block's front face (z = 4.3, x -1.7..-1.1, y 0.55..1.15), in front of the
    // quad's upper left
    let f = at(4.3);
    let block = |m: f32| (f.x + 1.4).abs() < 0.3 - m && (f.y - 0.85).abs() < 0.3 - m;
    if block(0.03) {
        return Some((4, Vec3::ONE));
    }
    // near the block's edges and sides: no closed form
    if block(-0.15) {
        return None;
    }
    let (q, bf, bb) = (at(2.0), at(1.1), at(0.9));
    // a margin of a pixel and a half (0.1 world units at the panes)
    let on_quad = inside(q, -1.0, 0.1);
    let on_box = inside(bf, 1.0, 0.1) && inside(bb, 1.0, 0.1);
    let off_quad = !inside(q, -1.0, -0.1);
    let off_box = !inside(bf, 1.0, -0.1) && !inside(bb, 1.0, -0.1);
    let (r, g, b) = (Vec3::X, Vec3::Y, Vec3::Z);
    let behind_box = g * 0.25 + (g * 0.25 + b * 0.75) * 0.75;
    match (on_quad, on_box, off_quad, off_box) {
        (true, true, _, _) => Some((0, r * 0.5 + behind_box * 0.5)),
        (true, _, _, true) => Some((1, r * 0.5 + b * 0.5)),
        (_, true, true, _) => Some((2, behind_box)),
        (_, _, true, true) => Some((3, b)),
        _ => None,
    }
}

#[test]
fn transparent_surfaces_blend_back_to_front() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let img = hdr(&gpu, &s, true);
    let opaque = hdr(&gpu, &s, false);
    let px = |im: &[f32], x: u32, y: u32| {
        let i = ((y * W + x) * 4) as usize;
        Vec3::new(im[i], im[i + 1], im[i + 2])
    };
    let (mut counts, mut worst) = ([0usize; 5], [0.0f32; 5]);
    let mut opaque_worst = 0.0f32;
    for y in 0..H {
        for x in 0..W {
            let Some((kind, want)) = expected(&s, x, y) else {
                continue;
            };
            let got = px(&img, x, y);
            worst[kind] = worst[kind].max((got - want).abs().max_element());
            counts[kind] += 1;
            // drawn opaque, the nearest surface hides the rest
            let nearest = match kind {
                0 | 1 => Vec3::X,
                2 => Vec3::Y,
                3 => Vec3::Z,
                _ => Vec3::ONE,
            };
            opaque_worst = opaque_worst.max((px(&opaque, x, y) - nearest).abs().max_element());
        }
    }
    println!(
        "transparency: pixels {counts:?} (both panes, quad, box, wall, opaque block), worst error per region {worst:?}; drawn opaque: worst error {opaque_worst:e} against the nearest surface"
    );
    assert!(
        counts.iter().all(|&n| n >= 20),
        "every region must be seen: {counts:?}"
    );
    // the limit allows RGBA16F's rounding (2^-11 relative) at each blended layer
    for (k, w) in worst.iter().enumerate() {
        assert!(*w < 2e-3, "region {k}: blended colour off by {w}");
    }
    assert!(
        opaque_worst < 2e-3,
        "forward.blend=false: off by {opaque_worst}"
    );
}

#[test]
fn blend_set_between_frames_takes_effect() {
    // `forward.blend` decides the forward node's draw lists, built in `prepare`: a
    // change on the compiled graph must give the frame a graph compiled with it gives
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let (blended, opaque) = (hdr(&gpu, &s, true), hdr(&gpu, &s, false));
    assert_ne!(blended, opaque);
    let mut cg = compiled(&gpu, &s, true);
    let frame = |cg: &mut voxlight_graph::CompiledGraph| {
        cg.run(&gpu).unwrap_or_else(|e| panic!("{e}"));
        decode_f16(&cg.read_texture(&gpu, FOGGED, 0).unwrap())
    };
    assert_eq!(frame(&mut cg), blended);
    cg.set_param("forward.blend", "false").unwrap();
    assert_eq!(
        frame(&mut cg),
        opaque,
        "forward.blend=false on the compiled graph"
    );
    cg.set_param("forward.blend", "true").unwrap();
    assert_eq!(frame(&mut cg), blended, "and back");
}

/// Fog and transparency together, against the closed form: under a sun from straight
/// above (a uniform light volume, whose shadow rays run parallel to the pane), a pane
/// of alpha 0.4 and emission `E_p` at z = 4 in fog of extinction `σ`, before a wall of
/// emission `E_w` on the left half and nothing on the right. With `[a, b]` the eye
/// ray's part inside the light volume (where the frame marches), `t_p` the pane's
/// distance and `b_p = clamp(t_p, a, b)`, a pixel through the pane is
/// `c/4π ((e^-σa - e^-σb_p) + 0.6 (e^-σb_p - e^-σb)) + 0.4 E_p e^-σt_p + 0.6 E_w
/// e^-σt_w` (no wall term on the right). The fog node lays the transparent surfaces
/// over the fogged opaque frame: dimmed to their own distance, the fog behind them
/// dimmed by them.
#[test]
fn fog_dims_transparent_surfaces_to_their_own_distance() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut s = Scene {
        objects: vec![
            emitter(
                Shape::Quad { size: [3.0, 3.0] },
                [0.0, 0.0, 4.0],
                [0.5, 0.2, 0.0],
                0.4,
            ),
            boxed_emitter([30.0, 60.0, 1.0], [-15.0, 0.0, -0.5], [0.0, 0.1, 0.3], 1.0),
        ],
        lights: vec![],
        ..Default::default()
    };
    s.sky.intensity = 0.0;
    s.fog_density = 0.15;
    s.sun = Some(voxlight_scene::Sun {
        direction: [0.0, -1.0, 0.0],
        colour: [1.0; 3],
        intensity: 2.0,
    });
    s.camera.position = [0.0, 0.0, 10.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s.camera.fov = 30.0;
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    let img = hdr(&gpu, &s, true);
    // the volume the frame placed: the scene's settings at the test's coverage size
    let mut params: voxlight_voxel::VoxelParams =
        serde_json::from_value(VoxelizeNode::new(&s).params()).unwrap();
    (params.width, params.height) = (96, 56);
    let placement = VoxelizeNode::new(&s)
        .with_params(params)
        .unwrap()
        .placement();
    let sigma = s.fog_density;
    let scatter = Vec3::splat(2.0) / (4.0 * std::f32::consts::PI);
    let (ep, ew) = (Vec3::new(0.5, 0.2, 0.0), Vec3::new(0.0, 0.1, 0.3));
    let (lo, hi) = (placement.origin, placement.origin + placement.extent);
    let (mut worst, mut n) = (0.0f32, [0usize; 2]);
    for y in 0..H {
        for x in 0..W {
            let (o, d) = eye_ray(&s, [W, H], x, y);
            let (tp, tw) = ((4.0 - o.z) / d.z, -o.z / d.z);
            let (p, w) = (o + d * tp, o + d * tw);
            // clear of the pane's edges and of the wall's edge
            if p.x.abs() > 1.3 || p.y.abs() > 1.3 || w.x.abs() < 0.3 {
                continue;
            }
            let wall = w.x < 0.0;
            // the ray inside the light volume, up to the wall
            let (ta, tb) = ((lo - o) / d, (hi - o) / d);
            let a = ta.min(tb).max_element().max(0.0);
            let exit = ta.max(tb).min_element();
            let b = if wall { exit.min(tw) } else { exit };
            let e = |t: f32| (-sigma * t).exp();
            let bp = tp.clamp(a, b);
            let mut expect = scatter * ((e(a) - e(bp)) + 0.6 * (e(bp) - e(b))) + ep * (0.4 * e(tp));
            if wall {
                expect += ew * (0.6 * e(tw));
            }
            let i = ((y * W + x) * 4) as usize;
            let got = Vec3::new(img[i], img[i + 1], img[i + 2]);
            worst = worst.max(((got - expect) / expect.max_element()).abs().max_element());
            n[usize::from(!wall)] += 1;
        }
    }
    println!(
        "fog over a transparent pane: {n:?} pixels (wall behind, nothing behind), worst relative error {worst:.4}"
    );
    assert!(n.iter().all(|&k| k >= 20), "too few pixels: {n:?}");
    assert!(worst < 0.03, "off by {worst}");
}
