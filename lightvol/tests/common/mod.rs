//! Helpers shared by the lightvol GPU tests.
// each test binary uses its own subset of the helpers
#![allow(dead_code)]

use glam::{Mat4, Vec3, Vec4};
use voxlight_graph::{CompiledGraph, Gpu, Graph};
use voxlight_lightvol::{ForwardNode, SplatNode};
use voxlight_pyramid::PyramidNode;
use voxlight_scene::{Object, Scene, Shape, Transform};
use voxlight_voxel::gpu::frame;
use voxlight_voxel::{Placement, SceneNode, VoxelizeNode};

/// The eye and the unit direction of the eye ray through the centre of pixel (x, y)
/// of a `size` image of `scene` (the camera the frame uniform holds).
pub fn eye_ray(scene: &Scene, size: [u32; 2], x: u32, y: u32) -> (Vec3, Vec3) {
    eye_ray_at(scene, size, [x as f32 + 0.5, y as f32 + 0.5])
}

/// Like [`eye_ray`], through the point `at` of the image, in pixels (pixel `i`'s
/// centre at `i + 0.5`).
pub fn eye_ray_at(scene: &Scene, size: [u32; 2], at: [f32; 2]) -> (Vec3, Vec3) {
    let [w, h] = size.map(|v| v as f32);
    let f = frame(scene, w / h, 0);
    let inv = Mat4::from_cols_array_2d(&f.inv_view_proj);
    let ndc = [at[0] / w * 2.0 - 1.0, 1.0 - at[1] / h * 2.0];
    let p = inv * Vec4::new(ndc[0], ndc[1], 1.0, 1.0);
    let eye = Vec3::from(scene.camera.position);
    (eye, (p.truncate() / p.w - eye).normalize())
}

/// A box of `size` centred at `at`, default material.
pub fn boxed(size: [f32; 3], at: [f32; 3]) -> Object {
    let mut o = Object::new(Shape::Box { size });
    o.transform = Transform {
        translation: at,
        ..Default::default()
    };
    o
}

/// Trilinear filtering of channel `ch` of a volume of `size` with `channels` values
/// per texel (x fastest) at `uvw`, as the nodes' linear samplers filter.
pub fn trilinear(data: &[f32], size: [u32; 3], channels: usize, ch: usize, uvw: Vec3) -> f32 {
    voxlight_pyramid::trilinear_cpu(data, size, channels, ch, uvw.to_array())
}

/// A wall (front face z = 0) filling the view of a camera 12 in front of it, with a
/// shelf standing 3 out of it (x from -4 to 0, y from 1 to 1.5), both grey (`albedo`,
/// no specular), lit by a white sky of intensity `sky` alone.
pub fn wall_with_shelf(albedo: f32, sky: f32) -> Scene {
    let grey = |size, at| {
        let mut o = boxed(size, at);
        o.material.albedo = [albedo; 3];
        o.material.specular = 0.0;
        o
    };
    let mut s = Scene {
        objects: vec![
            grey([24.0, 14.0, 1.0], [0.0, 0.0, -0.5]),
            grey([4.0, 0.5, 3.0], [-2.0, 1.25, 1.5]),
        ],
        lights: vec![],
        ..Default::default()
    };
    s.sky.colour = [1.0; 3];
    s.sky.intensity = sky;
    s.camera.position = [0.0, 0.0, 12.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// The pixels the tests of [`wall_with_shelf`] sample in a `size` image (every third,
/// 4 from the edges) that see the wall itself, not the shelf or the wall behind its
/// silhouette: each with the point where its eye ray meets the wall (z = 0) and the
/// index of its first channel in an RGBA image.
pub fn wall_pixels(scene: &Scene, size: [u32; 2]) -> Vec<(Vec3, usize)> {
    let [w, h] = size;
    let mut out = Vec::new();
    for y in (4..h - 4).step_by(3) {
        for x in (4..w - 4).step_by(3) {
            let (eye, d) = eye_ray(scene, size, x, y);
            let p = eye + d * (-eye.z / d.z);
            let hidden = p.x > -5.5 && p.x < 0.2 && p.y > 0.95 && p.y < 2.1;
            if !hidden {
                out.push((p, ((y * w + x) * 4) as usize));
            }
        }
    }
    out
}

/// scene -> voxelize -> pyramid -> unshadowed splat (-> sky sweep, with `sky`) ->
/// forward at `size`, the coverage 160x88, with `settings` applied, compiled for
/// `outputs` and run once. Returns the graph, the volume placement and the plan's
/// texture sizes.
pub fn run_sky_lit(
    gpu: &Gpu,
    s: &Scene,
    size: [u32; 2],
    sky: bool,
    settings: &[(&str, &str)],
    outputs: &[&'static str],
) -> (
    CompiledGraph,
    Placement,
    std::collections::HashMap<&'static str, [u32; 3]>,
) {
    let mut g = Graph::new();
    g.add(SceneNode::new(s, size[0] as f32 / size[1] as f32).unwrap())
        .unwrap();
    g.add(VoxelizeNode::new(s)).unwrap();
    g.add(PyramidNode::new()).unwrap();
    g.add(SplatNode::unshadowed()).unwrap();
    if sky {
        g.add(voxlight_shadow::SkyNode::new()).unwrap();
    }
    g.add(ForwardNode::new(size[0], size[1])).unwrap();
    // R32F coverage needs FLOAT32_FILTERABLE; the renderer's fallback otherwise
    if !gpu
        .features
        .contains(voxlight_graph::wgpu::Features::FLOAT32_FILTERABLE)
    {
        g.set_param("pyramid.format", "rgba16float").unwrap();
    }
    for (k, v) in [("voxelize.width", "160"), ("voxelize.height", "88")]
        .iter()
        .chain(settings)
    {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    let placement = placement(&g, s);
    let sizes = g.plan(outputs).unwrap().sizes;
    let mut cg = g.compile(gpu, outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    (cg, placement, sizes)
}

/// The volume placement the `voxelize` node of `g` (with its parameters as set) makes
/// for `scene`.
pub fn placement(g: &Graph, scene: &Scene) -> Placement {
    let params = serde_json::from_value(g.params()["voxelize"].clone()).unwrap();
    VoxelizeNode::new(scene)
        .with_params(params)
        .unwrap()
        .placement()
}

/// A grey wall 13 units before a camera at `(0, 0, 10)`, a red box 6 units before it
/// and a green one 10 (the objects in that order), under one warm light and a sky of
/// 0.3: the scene of the post-processing tests (depth of field, motion blur, bloom).
pub fn boxes_before_wall() -> Scene {
    let mut wall = boxed([20.0, 12.0, 0.2], [0.0, 0.0, -3.0]);
    wall.material.albedo = [0.7, 0.7, 0.7];
    let mut near = boxed([1.0, 1.0, 1.0], [-1.5, -0.5, 4.0]);
    near.material.albedo = [0.9, 0.2, 0.1];
    let mut mid = boxed([1.2, 2.0, 1.2], [0.8, 0.0, 0.0]);
    mid.material.albedo = [0.1, 0.8, 0.2];
    let mut s = Scene {
        objects: vec![wall, near, mid],
        lights: vec![voxlight_scene::PointLight {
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
    s
}

/// `scene` through the forward pass (unshadowed light volume, coverage at 96x54) into
/// `post`, the node under test, at `w` x `h`, with `set` applied (`label.key`,
/// value), run once, `outputs` kept for reading back.
pub fn run_post(
    gpu: &Gpu,
    scene: &Scene,
    size: [u32; 2],
    post: impl voxlight_graph::Node + 'static,
    set: &[(&str, &str)],
    outputs: &[&'static str],
) -> CompiledGraph {
    run_chain(gpu, scene, size, vec![Box::new(post)], set, outputs)
}

/// [`run_post`] with the nodes of `post` after the forward pass, in order.
pub fn run_chain(
    gpu: &Gpu,
    scene: &Scene,
    [w, h]: [u32; 2],
    post: Vec<Box<dyn voxlight_graph::Node>>,
    set: &[(&str, &str)],
    outputs: &[&'static str],
) -> CompiledGraph {
    let mut g = Graph::new();
    g.add(SceneNode::new(scene, w as f32 / h as f32).unwrap())
        .unwrap();
    g.add(VoxelizeNode::new(scene)).unwrap();
    g.add(SplatNode::unshadowed()).unwrap();
    g.add(ForwardNode::new(w, h)).unwrap();
    for node in post {
        g.add_boxed(node).unwrap();
    }
    for (k, v) in [("voxelize.width", "96"), ("voxelize.height", "54")]
        .iter()
        .chain(set)
    {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    let mut cg = g.compile(gpu, outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    cg
}

/// An RGBA16F texture read back as RGBA f32 per pixel.
pub fn read_rgba(
    gpu: &Gpu,
    cg: &CompiledGraph,
    slot: voxlight_graph::TextureSlot,
) -> Vec<[f32; 4]> {
    voxlight_graph::texel::decode_f16(&cg.read_texture(gpu, slot, 0).unwrap())
        .chunks(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect()
}

/// How `got` follows `want` (RGBA per pixel), in the first `channels` channels: the
/// worst relative error `|got - want| / (|want| + 0.01)` among the pixels within 0.5%,
/// and how many pixels are farther (a NaN counts as farther).
pub fn against(got: &[[f32; 4]], want: &[[f32; 4]], channels: usize) -> (f32, usize) {
    let (mut worst, mut off) = (0.0f32, 0usize);
    for (g, w) in got.iter().zip(want) {
        let err = (0..channels)
            .map(|c| (g[c] - w[c]).abs() / (w[c].abs() + 0.01))
            .fold(
                0.0,
                |a: f32, b: f32| if b.is_nan() || b > a { b } else { a },
            );
        if err > 5e-3 || err.is_nan() {
            off += 1;
        } else {
            worst = worst.max(err);
        }
    }
    (worst, off)
}
