//! GPU tests of the particles node: the sprites' half-resolution layer against
//! [`particle_layers_cpu`] over the light volumes, pyramid and depth read back from
//! the GPU (each sprite lit at its centre, `albedo * (SH0 * SH1.w + sky * ambient)`,
//! faded by soft Z, `1 - coverage`, and laid front to back under the ones before it),
//! the bilinear composite `hdr * T + C` against the same on the CPU, the copy with no
//! sprites, and bad sprites.

mod common;

use common::{boxed, trilinear};
use glam::Vec3;
use voxlight_graph::{texel::decode_f16, Gpu, Graph};
use voxlight_lightvol::{
    blackbody, particle_layers_cpu, ForwardNode, ParticlesNode, SplatNode, Sprite, DEPTH, HDR,
    HDR_PARTICLES, PARTICLE_HEAT, PARTICLE_LAYER, SH0, SH1,
};
use voxlight_pyramid::{PyramidNode, PYRAMID};
use voxlight_scene::{PointLight, Scene};
use voxlight_voxel::gpu::frame;
use voxlight_voxel::{SceneNode, VoxelizeNode};

const W: u32 = 160;
const H: u32 = 90;
/// The solid box the soft-Z sprites sit in: centre and size.
const BOX: ([f32; 3], [f32; 3]) = ([-2.5, -1.0, -0.2], [1.6, 1.6, 1.4]);

/// A wall filling the view under one point light, and a box standing out of it.
fn scene() -> Scene {
    let mut wall = boxed([20.0, 12.0, 0.2], [0.0, 0.0, -1.0]);
    wall.material.albedo = [0.6, 0.6, 0.6];
    let mut s = Scene {
        objects: vec![wall, boxed(BOX.1, BOX.0)],
        lights: vec![PointLight {
            position: [1.0, 0.5, 1.5],
            colour: [1.0, 0.9, 0.7],
            intensity: 3.0,
            radius: 6.0,
            falloff: Default::default(),
        }],
        ..Default::default()
    };
    s.sky.colour = [0.5, 0.6, 0.8];
    s.sky.intensity = 0.2;
    s.camera.position = [0.0, 0.0, 10.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

fn sprite(p: [f32; 3], radius: f32, albedo: [f32; 3], alpha: f32) -> Sprite {
    Sprite {
        position: p,
        radius,
        albedo,
        alpha,
        heat: 0.0,
        velocity: [0.0; 3],
    }
}

/// Sprites given far to near (the node must sort them): overlapping ones of other
/// colours, one hidden behind the wall, ones in and at the edge of the box (soft Z),
/// one across the box's silhouette (the depth test), one outside the light volume.
fn sprites() -> Vec<Sprite> {
    let (c, _) = BOX;
    vec![
        sprite([3.0, 2.0, -2.0], 1.0, [1.0, 1.0, 1.0], 1.0),
        sprite([c[0], c[1], c[2]], 0.5, [1.0, 0.2, 0.2], 0.9),
        sprite([c[0] + 0.75, c[1], c[2] + 0.55], 0.6, [0.2, 1.0, 0.2], 0.9),
        sprite([c[0] + 1.1, c[1] + 0.9, 0.9], 0.7, [0.9, 0.9, 0.3], 0.8),
        sprite([0.5, 0.0, 0.0], 1.2, [0.3, 0.5, 0.9], 0.6),
        sprite([1.2, 0.4, 0.6], 0.9, [0.9, 0.4, 0.2], 0.7),
        sprite([1.6, -0.3, 1.2], 0.6, [0.8, 0.8, 0.8], 0.5),
        sprite([-0.8, 1.4, 0.4], 0.8, [0.4, 0.9, 0.6], 1.0),
        sprite([4.5, -2.5, 0.3], 1.0, [0.7, 0.3, 0.9], 0.8),
        sprite([-5.0, 3.0, 6.0], 0.5, [1.0, 1.0, 1.0], 1.0),
    ]
}

struct Run {
    layer: Vec<f32>,
    heat: Vec<f32>,
    hdr: Vec<f32>,
    out: Vec<f32>,
    depth: Vec<f32>,
    sh0: Vec<f32>,
    sh1: Vec<f32>,
    coverage: Vec<f32>,
    sizes: std::collections::HashMap<&'static str, [u32; 3]>,
    placement: voxlight_voxel::Placement,
    node_sprites: Vec<Sprite>,
}

fn run(gpu: &Gpu, s: &Scene, sprites: Vec<Sprite>, set: &[(&str, &str)]) -> Run {
    let mut g = Graph::new();
    g.add(SceneNode::new(s, W as f32 / H as f32).unwrap())
        .unwrap();
    g.add(VoxelizeNode::new(s)).unwrap();
    g.add(PyramidNode::new()).unwrap();
    g.add(SplatNode::unshadowed()).unwrap();
    g.add(ForwardNode::new(W, H)).unwrap();
    let node = ParticlesNode::reading(s, HDR)
        .with_sprites(sprites)
        .unwrap_or_else(|e| panic!("{e}"));
    let node_sprites = node.sprites().to_vec();
    g.add(node).unwrap();
    for (k, v) in [("voxelize.width", "128"), ("voxelize.height", "72")]
        .iter()
        .chain(set)
    {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    let placement = common::placement(&g, s);
    let outputs = [
        HDR_PARTICLES.name(),
        PARTICLE_LAYER.name(),
        PARTICLE_HEAT.name(),
        HDR.name(),
        DEPTH.name(),
        SH0.name(),
        SH1.name(),
        PYRAMID.name(),
    ];
    let sizes = g.plan(&outputs).unwrap().sizes;
    let mut cg = g.compile(gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    let half = |slot| decode_f16(&cg.read_texture(gpu, slot, 0).unwrap());
    let float = |slot| -> Vec<f32> {
        bytemuck::cast_slice(&cg.read_texture(gpu, slot, 0).unwrap()).to_vec()
    };
    let pyramid_format = cg.texture(PYRAMID).unwrap().format();
    let coverage = if pyramid_format == voxlight_graph::wgpu::TextureFormat::R32Float {
        float(PYRAMID)
    } else {
        // RGBA16F where R32F cannot be filtered: channel 0
        half(PYRAMID).chunks(4).map(|c| c[0]).collect()
    };
    Run {
        layer: half(PARTICLE_LAYER),
        heat: half(PARTICLE_HEAT),
        hdr: half(HDR),
        out: half(HDR_PARTICLES),
        depth: float(DEPTH),
        sh0: half(SH0),
        sh1: half(SH1),
        coverage,
        sizes,
        placement,
        node_sprites,
    }
}

/// Each sprite's lit colour and soft-Z-faded opacity at its centre, on the CPU, and
/// its soft-Z factor.
fn shade(r: &Run, s: &Scene, ambient: f32, soft_z: f32) -> (Vec<[f32; 4]>, Vec<f32>) {
    let f = frame(s, W as f32 / H as f32, 1);
    let sky = Vec3::new(f.sky[0], f.sky[1], f.sky[2]);
    let (lsize, psize) = (r.sizes[SH0.name()], r.sizes[PYRAMID.name()]);
    let mut fades = Vec::new();
    let shaded = r
        .node_sprites
        .iter()
        .map(|sp| {
            let uvw = (Vec3::from(sp.position) - r.placement.origin) / r.placement.extent;
            let inside = (uvw.min_element() >= 0.0 && uvw.max_element() <= 1.0) as u8 as f32;
            let sh0 =
                Vec3::from_array(std::array::from_fn(|c| trilinear(&r.sh0, lsize, 4, c, uvw)))
                    * inside;
            let w = trilinear(&r.sh1, lsize, 4, 3, uvw);
            let lit = Vec3::from(sp.albedo) * (sh0 * w + sky * ambient);
            let cov = trilinear(&r.coverage, psize, 1, 0, uvw) * inside;
            let fade = (1.0 - soft_z * cov).clamp(0.0, 1.0);
            fades.push(fade);
            [lit.x, lit.y, lit.z, sp.alpha * fade]
        })
        .collect();
    (shaded, fades)
}

fn cpu_layer(r: &Run, s: &Scene, shaded: &[[f32; 4]]) -> (Vec<[f32; 4]>, [u32; 2]) {
    let (cpu, _, layer) = cpu_layers(r, s, shaded, 1.0 / 60.0);
    (cpu, layer)
}

/// Both layers on the CPU with an exposure of `shutter` seconds.
fn cpu_layers(
    r: &Run,
    s: &Scene,
    shaded: &[[f32; 4]],
    shutter: f32,
) -> (Vec<[f32; 4]>, Vec<[f32; 4]>, [u32; 2]) {
    let lsize = r.sizes[PARTICLE_LAYER.name()];
    let layer = [lsize[0], lsize[1]];
    let f = frame(s, W as f32 / H as f32, 1);
    let (cpu, heat) = particle_layers_cpu(
        &r.node_sprites,
        shaded,
        shutter,
        s.camera.position,
        f.view_proj,
        layer,
        [W, H],
        |x, y| r.depth[(y * W + x) as usize],
    );
    (cpu, heat, layer)
}

#[test]
fn the_layer_matches_the_cpu_over_the_volumes_and_the_composite_upsamples_it() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let r = run(&gpu, &s, sprites(), &[("particles.ambient", "0.5")]);
    // sorted front to back
    let eye = Vec3::from(s.camera.position);
    let d: Vec<f32> = r
        .node_sprites
        .iter()
        .map(|sp| Vec3::from(sp.position).distance(eye))
        .collect();
    assert!(
        d.windows(2).all(|w| w[0] <= w[1]),
        "not front to back: {d:?}"
    );
    let (shaded, fades) = shade(&r, &s, 0.5, 1.0);
    let (cpu, layer) = cpu_layer(&r, &s, &shaded);
    assert_eq!(layer, [W / 2, H / 2], "half resolution by default");
    let (mut worst, mut covered, mut opaque) = (0.0f32, 0, 0);
    for (i, want) in cpu.iter().enumerate() {
        let got = &r.layer[i * 4..i * 4 + 4];
        for c in 0..4 {
            let err = (got[c] - want[c]).abs() / (want[c].abs() + 0.02);
            worst = worst.max(err);
            assert!(
                err <= 0.02,
                "layer pixel ({}, {}) channel {c}: GPU {got:?} != CPU {want:?}",
                i as u32 % layer[0],
                i as u32 / layer[0]
            );
        }
        covered += usize::from(want[3] < 0.95);
        opaque += usize::from(want[3] < 0.3);
    }
    // soft Z ran: a sprite inside the box faded out, one at its edge in part
    let fully = fades.iter().filter(|&&f| f < 0.05).count();
    let partly = fades.iter().filter(|&&f| f > 0.1 && f < 0.9).count();
    println!(
        "particles: layer {}x{} within {worst:.2e} of the CPU (relative + 0.02); {covered} pixels covered, {opaque} below T = 0.3; soft Z {fades:.3?}",
        layer[0], layer[1]
    );
    assert!(covered > 300 && opaque > 30, "{covered} {opaque}");
    assert!(fully >= 1 && partly >= 1, "soft Z fades {fades:?}");

    // the composite: the layer upsampled bilinearly (clamped at the edges) over the
    // frame
    let at = |x: i64, y: i64, c: usize| {
        let x = x.clamp(0, layer[0] as i64 - 1) as u32;
        let y = y.clamp(0, layer[1] as i64 - 1) as u32;
        r.layer[((y * layer[0] + x) * 4) as usize + c]
    };
    let mut worst = 0.0f32;
    for y in 0..H {
        for x in 0..W {
            let u = (x as f32 + 0.5) / W as f32 * layer[0] as f32 - 0.5;
            let v = (y as f32 + 0.5) / H as f32 * layer[1] as f32 - 0.5;
            let (x0, y0) = (u.floor(), v.floor());
            let (fx, fy) = (u - x0, v - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let bi = |c| {
                let top = at(x0, y0, c) * (1.0 - fx) + at(x0 + 1, y0, c) * fx;
                let bottom = at(x0, y0 + 1, c) * (1.0 - fx) + at(x0 + 1, y0 + 1, c) * fx;
                top * (1.0 - fy) + bottom * fy
            };
            let i = ((y * W + x) * 4) as usize;
            let t = bi(3);
            for c in 0..3 {
                let want = r.hdr[i + c] * t + bi(c);
                let got = r.out[i + c];
                let err = (got - want).abs() / (want.abs() + 0.01);
                worst = worst.max(err);
                assert!(
                    err <= 0.01,
                    "pixel ({x}, {y}) channel {c}: GPU {got} != CPU {want}"
                );
            }
        }
    }
    println!("particles: composite within {worst:.2e} of the CPU (relative + 0.01)");
}

#[test]
fn soft_z_off_keeps_a_sprite_in_the_box_and_full_resolution_is_honoured() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let r = run(
        &gpu,
        &s,
        sprites(),
        &[
            ("particles.soft_z", "0"),
            ("particles.resolution_scale", "1"),
        ],
    );
    let (shaded, fades) = shade(&r, &s, 1.0, 0.0);
    assert!(fades.iter().all(|&f| f == 1.0));
    let (cpu, layer) = cpu_layer(&r, &s, &shaded);
    assert_eq!(layer, [W, H]);
    for (i, want) in cpu.iter().enumerate() {
        let got = &r.layer[i * 4..i * 4 + 4];
        for c in 0..4 {
            assert!(
                (got[c] - want[c]).abs() <= 0.02 * (want[c].abs() + 0.02),
                "layer pixel {i} channel {c}: GPU {got:?} != CPU {want:?}"
            );
        }
    }
}

#[test]
fn no_sprites_copy_the_frame_exactly() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let r = run(&gpu, &s, Vec::new(), &[]);
    assert!(r.hdr.iter().any(|&v| v > 0.01), "a lit frame");
    assert_eq!(r.out, r.hdr, "no sprites: the composite copies its input");
}

#[test]
fn bad_sprites_are_named() {
    let s = scene();
    let ok = sprite([0.0; 3], 1.0, [0.5; 3], 0.5);
    for (bad, field) in [
        (
            Sprite {
                position: [0.0, f32::NAN, 0.0],
                ..ok
            },
            "position",
        ),
        (Sprite { radius: 0.0, ..ok }, "radius"),
        (
            Sprite {
                radius: f32::INFINITY,
                ..ok
            },
            "radius",
        ),
        (
            Sprite {
                albedo: [0.5, -0.1, 0.5],
                ..ok
            },
            "albedo",
        ),
        (Sprite { alpha: 1.5, ..ok }, "alpha"),
        (
            Sprite {
                alpha: f32::NAN,
                ..ok
            },
            "alpha",
        ),
        (
            Sprite {
                velocity: [0.0, 0.0, f32::INFINITY],
                ..ok
            },
            "velocity",
        ),
        (
            Sprite {
                velocity: [2e4, 0.0, 0.0],
                ..ok
            },
            "velocity",
        ),
    ] {
        let e = ParticlesNode::reading(&s, HDR)
            .with_sprites(vec![ok, ok, bad])
            .err()
            .unwrap_or_else(|| panic!("{bad:?} accepted"));
        assert_eq!((e.index, e.field), (2, field), "{e}");
        assert!(
            e.to_string().starts_with(&format!("sprites[2].{field}: ")),
            "{e}"
        );
    }
}

/// Fire: hot sprites add their hotness to four heat layers split on their distance
/// (against `particle_layers_cpu`), and the composite adds each layer through the
/// blackbody palette and shifts the frame behind by the heat haze (against the same
/// on the CPU: bilinear lookups of the layers, the ripple, the palette).
#[test]
fn hot_sprites_fill_the_heat_layers_and_glow_through_the_palette() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let mut sprites = sprites();
    for (i, sp) in sprites.iter_mut().enumerate() {
        sp.heat = [0.0, 0.3, 1.5, 0.0, 0.8, 2.5, 0.0, 1.0, 0.4, 0.0][i];
    }
    let (kelvin, intensity, haze) = (1600.0, 0.8, 1.5);
    let r = run(
        &gpu,
        &s,
        sprites,
        &[
            ("particles.heat_kelvin", "1600"),
            ("particles.heat_intensity", "0.8"),
            ("particles.haze", "1.5"),
        ],
    );
    let (shaded, _) = shade(&r, &s, 1.0, 1.0);
    let (_, heat, layer) = cpu_layers(&r, &s, &shaded, 1.0 / 60.0);
    let (mut worst, mut hot) = (0.0f32, [0usize; 4]);
    for (i, want) in heat.iter().enumerate() {
        for c in 0..4 {
            let got = r.heat[i * 4 + c];
            let err = (got - want[c]).abs() / (want[c].abs() + 0.02);
            worst = worst.max(err);
            assert!(
                err <= 0.02,
                "heat pixel {i} layer {c}: GPU {got} != CPU {}",
                want[c]
            );
            hot[c] += usize::from(want[c] > 0.05);
        }
    }
    println!("heat: layers within {worst:.2e} of the CPU; hot pixels per layer {hot:?}");
    assert!(
        hot.iter().filter(|&&n| n > 10).count() >= 3,
        "the heat spread over the layers: {hot:?}"
    );

    // the composite on the CPU from the layers read back
    let sample = |img: &[f32], w: u32, h: u32, u: f32, v: f32, c: usize| {
        let (x, y) = (u * w as f32 - 0.5, v * h as f32 - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let at = |x: f32, y: f32| {
            let x = (x as i64).clamp(0, w as i64 - 1) as u32;
            let y = (y as i64).clamp(0, h as i64 - 1) as u32;
            img[((y * w + x) * 4) as usize + c]
        };
        let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1.0, y0) * fx;
        let bottom = at(x0, y0 + 1.0) * (1.0 - fx) + at(x0 + 1.0, y0 + 1.0) * fx;
        top * (1.0 - fy) + bottom * fy
    };
    let (mut worst, mut glowing, mut shifted) = (0.0f32, 0, 0);
    for y in 0..H {
        for x in 0..W {
            let (u, v) = ((x as f32 + 0.5) / W as f32, (y as f32 + 0.5) / H as f32);
            let hk: [f32; 4] =
                std::array::from_fn(|c| sample(&r.heat, layer[0], layer[1], u, v, c));
            let total: f32 = hk.iter().sum();
            let shift = (haze * total).min(8.0);
            let i = ((y * W + x) * 4) as usize;
            let behind: [f32; 3] = if shift > 0.0 {
                let a = std::f32::consts::TAU * (x as f32 * 0.11 + y as f32 * 0.07);
                let (qx, qy) = (
                    x as f32 + 0.5 + shift * a.sin(),
                    y as f32 + 0.5 + shift * a.cos(),
                );
                std::array::from_fn(|c| sample(&r.hdr, W, H, qx / W as f32, qy / H as f32, c))
            } else {
                std::array::from_fn(|c| r.hdr[i + c])
            };
            shifted += usize::from(shift > 0.5);
            let t = sample(&r.layer, layer[0], layer[1], u, v, 3);
            let mut glow = [0.0f32; 3];
            for h in hk {
                let b = blackbody(h, kelvin, intensity);
                for c in 0..3 {
                    glow[c] += b[c];
                }
            }
            glowing += usize::from(glow[0] > 0.1);
            for c in 0..3 {
                let want = behind[c] * t + sample(&r.layer, layer[0], layer[1], u, v, c) + glow[c];
                let got = r.out[i + c];
                let err = (got - want).abs() / (want.abs() + 0.02);
                worst = worst.max(err);
                assert!(
                    err <= 0.03,
                    "pixel ({x}, {y}) channel {c}: GPU {got} != CPU {want}"
                );
            }
        }
    }
    println!(
        "heat: composite within {worst:.2e} of the CPU; {glowing} pixels glowing, {shifted} shifted by haze over half a pixel"
    );
    assert!(glowing > 200 && shifted > 100, "{glowing} {shifted}");
}

/// Motion blur: moving sprites (across the view, along it, slow and fast, hot and
/// not) are smeared along their velocity over the exposure, against
/// `particle_layers_cpu` in both layers; and smearing keeps a faint sprite's total
/// opacity while stretching it along its motion on the screen.
#[test]
fn moving_sprites_are_smeared_along_their_velocity() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let mut sprites = sprites();
    let velocities = [
        [4.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, 3.0, 0.0],
        [-2.0, -2.0, 6.0],
        [0.0, 0.0, -8.0],
        [6.0, 1.0, 0.0],
        [0.3, -0.2, 0.0],
        [-3.0, 4.0, 1.0],
        [0.0, -6.0, 0.0],
        [1.0, 1.0, 1.0],
    ];
    for (i, sp) in sprites.iter_mut().enumerate() {
        sp.velocity = velocities[i];
        sp.heat = [0.0, 0.3, 1.5, 0.0, 0.8, 2.5, 0.0, 1.0, 0.4, 0.0][i];
    }
    let r = run(&gpu, &s, sprites.clone(), &[("particles.shutter", "0.25")]);
    let (shaded, _) = shade(&r, &s, 1.0, 1.0);
    let (cpu, heat, layer) = cpu_layers(&r, &s, &shaded, 0.25);
    let still = particle_layers_cpu(
        &r.node_sprites,
        &shaded,
        0.0,
        s.camera.position,
        frame(&s, W as f32 / H as f32, 1).view_proj,
        layer,
        [W, H],
        |x, y| r.depth[(y * W + x) as usize],
    );
    let (mut worst, mut moved) = (0.0f32, 0);
    for (i, (want, want_heat)) in cpu.iter().zip(&heat).enumerate() {
        for c in 0..4 {
            for (got, want) in [
                (r.layer[i * 4 + c], want[c]),
                (r.heat[i * 4 + c], want_heat[c]),
            ] {
                let err = (got - want).abs() / (want.abs() + 0.02);
                worst = worst.max(err);
                assert!(
                    err <= 0.02,
                    "layer pixel ({}, {}) channel {c}: GPU {got} != CPU {want}",
                    i as u32 % layer[0],
                    i as u32 / layer[0]
                );
            }
        }
        moved += usize::from((want[3] - still.0[i][3]).abs() > 0.05);
    }
    println!(
        "motion blur: layers within {worst:.2e} of the CPU; {moved} pixels changed by the smear"
    );
    assert!(moved > 200, "the smear changed {moved} pixels");

    // one sprite in front of the wall, still and moving across the view: alone, it
    // lets through `T = 1 - a`, so `1 - T` sums its opacity
    let faint = |v: [f32; 3]| Sprite {
        velocity: v,
        ..sprite([0.0, 0.0, 2.0], 0.8, [1.0; 3], 1.0)
    };
    let measure = |v: [f32; 3]| {
        let r = run(
            &gpu,
            &s,
            vec![faint(v)],
            &[
                ("particles.shutter", "0.25"),
                ("particles.resolution_scale", "1"),
            ],
        );
        let (mut opacity, mut cols) = (0.0f64, Vec::new());
        for (i, px) in r.layer.chunks(4).enumerate() {
            let a = 1.0 - px[3] as f64;
            opacity += a;
            if a > 1e-3 {
                cols.push(i as u32 % W);
            }
        }
        let width = cols.iter().max().unwrap() - cols.iter().min().unwrap() + 1;
        (opacity, width)
    };
    let (still_opacity, still_width) = measure([0.0; 3]);
    let (moving_opacity, moving_width) = measure([12.0, 0.0, 0.0]);
    println!(
        "motion blur: a sprite's summed opacity {still_opacity:.3} still, {moving_opacity:.3} moving 3 units over the exposure; {still_width} -> {moving_width} pixels wide"
    );
    // a smear keeps the coverage's integral (sampled on the pixels: within 0.1% for
    // either, see `sprite_coverage`'s unit test for the continuum)
    assert!(
        (moving_opacity / still_opacity - 1.0).abs() < 0.01,
        "{moving_opacity} vs {still_opacity}"
    );
    // 3 units of motion on a 1.6-unit disk (the smear's faint ends cut at 1e-3 of
    // the centre's opacity, as the still disk's rim): about 2.8 times as wide
    assert!(
        moving_width as f64 > 2.0 * still_width as f64,
        "{still_width} -> {moving_width}"
    );
}
