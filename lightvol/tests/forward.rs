//! GPU test of the forward pass's lit shading: on a wall under one point light, every
//! pixel equals the talk's formula evaluated on the CPU over the SH0/SH1 volumes read
//! back from the GPU, at the point a quarter of a light voxel off the surface:
//! `albedo * (SH0 * max(SH1.xyz . N, 0) + sky * ambient) + specular * SH0 * SH1.w *
//! (N . H)^22 + emissive`, with `H` halfway between `normalize(SH1.xyz)` and the eye.

mod common;

use common::{boxed, eye_ray, trilinear};
use glam::Vec3;
use voxlight_graph::{texel::decode_f16, Gpu, Graph};
use voxlight_lightvol::{ForwardNode, SplatNode, HDR, SH0, SH1};
use voxlight_scene::{PointLight, Scene};
use voxlight_voxel::{SceneNode, VoxelizeNode};

const W: u32 = 160;
const H: u32 = 90;
const ALBEDO: [f32; 3] = [0.8, 0.6, 0.4];
const SPECULAR: f32 = 0.5;
const EMISSIVE: [f32; 3] = [0.01, 0.02, 0.03];
const SKY: [f32; 3] = [0.05, 0.06, 0.08];
/// The wall's front face.
const WALL_Z: f32 = -0.9;

/// A wall filling the view, lit by one point light in front of it (its falloff
/// reaching only part of the wall), and a small box near the camera so the light
/// volume reaches towards the eye.
fn scene() -> Scene {
    let mut wall = boxed([20.0, 12.0, 0.2], [0.0, 0.0, -1.0]);
    wall.material.albedo = ALBEDO;
    wall.material.specular = SPECULAR;
    wall.material.emissive = EMISSIVE;
    let mut s = Scene {
        objects: vec![wall, boxed([0.2, 0.2, 0.2], [9.5, 5.8, 6.0])],
        lights: vec![PointLight {
            position: [1.5, 0.5, 1.2],
            colour: [1.0, 0.9, 0.7],
            intensity: 2.0,
            radius: 5.0,
            falloff: Default::default(),
        }],
        ..Default::default()
    };
    s.sky.colour = [0.5, 0.6, 0.8];
    s.sky.intensity = 0.1;
    s.camera.position = [0.0, 0.0, 10.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

#[test]
fn forward_shading_matches_the_formula_over_the_volumes() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let mut g = Graph::new();
    g.add(SceneNode::new(&s, W as f32 / H as f32).unwrap())
        .unwrap();
    g.add(VoxelizeNode::new(&s)).unwrap();
    g.add(SplatNode::unshadowed()).unwrap();
    g.add(ForwardNode::new(W, H)).unwrap();
    for (k, v) in [
        ("voxelize.width", "128"),
        ("voxelize.height", "72"),
        ("forward.ambient", "0.7"),
    ] {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    let placement = common::placement(&g, &s);
    let fwd = g.params()["forward"].clone();
    let (power, offset) = (
        fwd["specular_power"].as_f64().unwrap() as f32,
        fwd["normal_offset"].as_f64().unwrap() as f32,
    );
    assert_eq!((power, offset), (22.0, 0.25), "the talk's defaults");
    let outputs = [HDR.name(), SH0.name(), SH1.name()];
    let size = g.plan(&outputs).unwrap().sizes[SH0.name()];
    let mut cg = g.compile(&gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(&gpu).unwrap();
    let read = |slot| decode_f16(&cg.read_texture(&gpu, slot, 0).unwrap());
    let (hdr, sh0, sh1) = (read(HDR), read(SH0), read(SH1));

    let n = Vec3::Z;
    let voxel = placement.extent / Vec3::new(size[0] as f32, size[1] as f32, size[2] as f32);
    let (mut worst, mut checked, mut lit, mut glossy) = (0.0f32, 0, 0, 0);
    for y in (2..H - 2).step_by(3) {
        for x in (2..W - 2).step_by(3) {
            let (eye, d) = eye_ray(&s, [W, H], x, y);
            let p = eye + d * ((WALL_Z - eye.z) / d.z);
            let uvw = (p + n * voxel * offset - placement.origin) / placement.extent;
            assert!(
                uvw.min_element() > 0.0 && uvw.max_element() < 1.0,
                "pixel ({x}, {y}) at {p} outside the light volume"
            );
            let c0 = Vec3::from_array(std::array::from_fn(|c| trilinear(&sh0, size, 4, c, uvw)));
            let c1 = Vec3::from_array(std::array::from_fn(|c| trilinear(&sh1, size, 4, c, uvw)));
            let w1 = trilinear(&sh1, size, 4, 3, uvw);
            let diffuse = c0 * c1.dot(n).max(0.0);
            let mut spec = Vec3::ZERO;
            if c1.length() > 1e-5 {
                let l = c1.normalize();
                let h = (l + (eye - p).normalize()).normalize();
                if n.dot(l) > 0.0 {
                    spec = c0 * w1 * n.dot(h).max(0.0).powf(power);
                }
            }
            let want = Vec3::from(ALBEDO) * (diffuse + Vec3::from(SKY) * 0.7)
                + SPECULAR * spec
                + Vec3::from(EMISSIVE);
            let i = ((y * W + x) * 4) as usize;
            let got = Vec3::from_slice(&hdr[i..i + 3]);
            let err = ((got - want).abs() / (want.abs() + Vec3::splat(1e-3))).max_element();
            worst = worst.max(err);
            checked += 1;
            lit += usize::from(diffuse.max_element() > 0.05);
            glossy += usize::from((SPECULAR * spec).max_element() > 0.02);
            assert!(
                err <= 0.01,
                "pixel ({x}, {y}) at {p}: GPU {got} != CPU {want} (diffuse {diffuse}, specular {spec})"
            );
        }
    }
    println!(
        "forward: {checked} wall pixels ({lit} lit, {glossy} with a visible highlight) within {worst:.2e} of the formula"
    );
    assert!(
        checked > 1000 && lit > 200 && glossy > 20,
        "{checked} {lit} {glossy}"
    );
}
