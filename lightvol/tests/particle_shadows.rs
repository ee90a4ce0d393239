//! GPU tests of particle shadows: the particle volume's extinction against
//! `particle_density_cpu`, and the splat's march through it against `splat_cpu` with
//! `particle_transmittance_cpu` over the volume read back; with no particles the
//! splat is the one without particle shadows, bit for bit.

mod common;

use glam::Vec3;
use voxlight_graph::{texel::decode_f16, Gpu, Graph};
use voxlight_lightvol::{
    particle_bounds, particle_density_cpu, particle_transmittance_cpu, splat_cpu, voxel_centre,
    ParticleVolumeNode, ParticleVolumeParams, SplatNode, Sprite, PARTICLE_DENSITY, SH0,
};
use voxlight_scene::{PointLight, Scene};
use voxlight_voxel::{gpu, SceneNode, VoxelizeNode};

/// A floor under two point lights (nothing else to occlude them).
fn scene() -> Scene {
    let mut s = Scene {
        objects: vec![
            common::boxed([8.0, 0.2, 4.0], [0.0, -2.0, 0.0]),
            common::boxed([0.1, 0.1, 0.1], [0.0, 2.0, 0.0]),
        ],
        lights: vec![
            PointLight {
                position: [-1.0, 1.5, 0.5],
                colour: [1.0, 0.8, 0.6],
                intensity: 2.0,
                radius: 6.0,
                falloff: Default::default(),
            },
            PointLight {
                position: [2.5, 0.5, -0.5],
                colour: [0.4, 0.6, 1.0],
                intensity: 1.5,
                radius: 5.0,
                falloff: Default::default(),
            },
        ],
        ..Default::default()
    };
    s.camera.position = [0.0, 0.0, 10.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// A cloud of sprites between the lights and the floor: some smaller than a voxel,
/// some several voxels wide, of several opacities.
fn sprites() -> Vec<Sprite> {
    let mut out = Vec::new();
    for k in 0..60 {
        let t = k as f32;
        out.push(Sprite {
            position: [
                -1.5 + 3.0 * ((t * 0.37).fract()),
                -0.5 + 1.2 * ((t * 0.61).fract()),
                -0.6 + 1.2 * ((t * 0.83).fract()),
            ],
            radius: [0.05, 0.12, 0.3, 0.6][k % 4],
            albedo: [0.8; 3],
            alpha: [1.0, 0.6, 0.3][k % 3],
            ..Default::default()
        });
    }
    out
}

struct Run {
    density: Vec<f32>,
    density_size: [u32; 3],
    sh0: Vec<f32>,
    size: [u32; 3],
    placement: voxlight_voxel::Placement,
}

fn run(gpu: &Gpu, s: &Scene, sprites: Option<Vec<Sprite>>, set: &[(&str, &str)]) -> Run {
    let mut g = Graph::new();
    g.add(SceneNode::new(s, 16.0 / 9.0).unwrap()).unwrap();
    g.add(VoxelizeNode::new(s)).unwrap();
    let shadows = sprites.is_some();
    if let Some(sp) = sprites {
        g.add(
            ParticleVolumeNode::new()
                .with_sprites(sp)
                .unwrap_or_else(|e| panic!("{e}")),
        )
        .unwrap();
        g.add(SplatNode::unshadowed().with_particle_shadows())
            .unwrap();
    } else {
        g.add(SplatNode::unshadowed()).unwrap();
    }
    for (k, v) in [("voxelize.width", "96"), ("voxelize.height", "54")]
        .iter()
        .chain(set)
    {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    let placement = common::placement(&g, s);
    let mut outputs = vec![SH0.name()];
    if shadows {
        outputs.push(PARTICLE_DENSITY.name());
    }
    let sizes = g.plan(&outputs).unwrap().sizes;
    let mut cg = g.compile(gpu, &outputs).unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    let density = if shadows {
        decode_f16(&cg.read_texture(gpu, PARTICLE_DENSITY, 0).unwrap())
            .chunks(4)
            .map(|c| c[0])
            .collect()
    } else {
        Vec::new()
    };
    Run {
        density,
        density_size: sizes
            .get(PARTICLE_DENSITY.name())
            .copied()
            .unwrap_or([0; 3]),
        sh0: decode_f16(&cg.read_texture(gpu, SH0, 0).unwrap()),
        size: sizes[SH0.name()],
        placement,
    }
}

#[test]
fn the_particles_extinction_and_shadows_match_the_cpu() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let sp = sprites();
    let r = run(&gpu, &s, Some(sp.clone()), &[]);
    assert_eq!(r.density_size, r.size, "the light volume's size by default");
    let (o, e) = (r.placement.origin.to_array(), r.placement.extent.to_array());
    let cpu = particle_density_cpu(&sp, 0.5, o, e, r.density_size);
    let (mut worst, mut filled, mut peak) = (0.0f32, 0, 0.0f32);
    for (i, (&got, &want)) in r.density.iter().zip(&cpu).enumerate() {
        // fp16, and fixed point at 1/65536 of a voxel's optical depth
        let err = (got - want).abs() / (want.abs() + 1e-2);
        worst = worst.max(err);
        assert!(err <= 5e-3, "voxel {i}: GPU {got} != CPU {want}");
        filled += usize::from(want > 0.05);
        peak = peak.max(want);
    }
    println!(
        "particle volume {:?}: within {worst:.1e} of the CPU; {filled} voxels above 0.05 per unit, peak {peak:.2}",
        r.density_size
    );
    assert!(filled > 100, "{filled} voxels filled");

    // the splat: each light's falloff times the march's transmittance through the
    // volume read back (trilinear, as the sampler)
    let lights = gpu::lights(&s);
    let knots = gpu::falloff_knots(&s);
    let bounds = particle_bounds(&sp).unwrap();
    let density =
        |uvw: [f32; 3]| common::trilinear(&r.density, r.density_size, 1, 0, Vec3::from(uvw));
    let size = r.size;
    let (mut worst, mut shadowed) = (0.0f32, 0);
    for z in 0..size[2] {
        for y in 0..size[1] {
            for x in 0..size[0] {
                let p = voxel_centre(&r.placement, size, [x, y, z]);
                let uvw = (p - r.placement.origin) / r.placement.extent;
                let vis = |i: usize| {
                    let lp = Vec3::from_slice(&lights[i].position_radius[..3]);
                    let to = (lp - r.placement.origin) / r.placement.extent - uvw;
                    particle_transmittance_cpu(
                        uvw.to_array(),
                        to.to_array(),
                        o,
                        e,
                        r.density_size,
                        bounds,
                        ParticleVolumeParams::default().steps,
                        density,
                    )
                };
                let (want, _) = splat_cpu(&lights, &knots, p, vis);
                let (open, _) = splat_cpu(&lights, &knots, p, |_| 1.0);
                let i = ((z * size[1] + y) * size[0] + x) as usize;
                for (c, want) in want.iter().enumerate() {
                    let got = r.sh0[i * 4 + c];
                    let err = (got - want).abs() / (want.abs() + 1e-2);
                    worst = worst.max(err);
                    assert!(
                        err <= 5e-3,
                        "sh0 at {p} channel {c}: GPU {got} != CPU {want}"
                    );
                }
                shadowed += usize::from(open[0] > 0.05 && want[0] < 0.8 * open[0]);
            }
        }
    }
    println!("particle shadows: SH0 within {worst:.1e} of the CPU; {shadowed} voxels below 80% of their light");
    assert!(shadowed > 50, "{shadowed} voxels shadowed");
}

#[test]
fn no_particles_or_no_opacity_splat_as_without_particle_shadows() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let plain = run(&gpu, &s, None, &[]);
    let empty = run(&gpu, &s, Some(Vec::new()), &[]);
    assert_eq!(empty.density_size, [1, 1, 1]);
    assert_eq!(empty.density, vec![0.0]);
    assert_eq!(empty.sh0, plain.sh0, "no particles: the splat unchanged");
    let clear = run(
        &gpu,
        &s,
        Some(sprites()),
        &[("particle_volume.opacity", "0")],
    );
    assert!(clear.density.iter().all(|&v| v == 0.0));
    assert_eq!(clear.sh0, plain.sh0, "opacity 0: the splat unchanged");
}

#[test]
fn bad_particle_volume_input_is_named() {
    let bad = Sprite {
        radius: -1.0,
        ..Default::default()
    };
    let e = ParticleVolumeNode::new()
        .with_sprites(vec![bad])
        .err()
        .expect("a negative radius accepted");
    assert_eq!((e.index, e.field), (0, "radius"), "{e}");
    let mut n = ParticleVolumeNode::new();
    use voxlight_graph::Node;
    for (k, v) in [
        ("opacity", "1.5"),
        ("steps", "0"),
        ("resolution_scale", "0"),
    ] {
        let e = n
            .set_param(k, v)
            .err()
            .unwrap_or_else(|| panic!("{k}={v} accepted"));
        assert!(
            e.to_string().contains(&format!("particle_volume.{k}")) || e.to_string().contains(k),
            "{e}"
        );
    }
}
