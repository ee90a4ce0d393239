//! Gas-type validation: a buoyant plume rises, vorticity confinement adds
//! enstrophy, emitters and lifetimes behave.

use voxlight_flip::scenes::GasPlume;
use voxlight_flip::{Emitter, EmitterShape, GasParams, Sim, SimParams};

fn run_plume_with(params: impl Fn(&mut GasParams), seconds: f32) -> Sim {
    let mut sc = GasPlume::default();
    params(&mut sc.params.gas);
    let mut sim = sc.build().unwrap();
    let frames = (seconds * 60.0).round() as usize;
    for _ in 0..frames {
        sim.step(1.0 / 60.0).unwrap();
    }
    sim
}

fn run_plume(vorticity: f32, seconds: f32) -> Sim {
    run_plume_with(|g| g.vorticity = vorticity, seconds)
}

fn mean(v: &[f32]) -> f64 {
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64
}

#[test]
fn buoyant_plume_rises() {
    // The emitter launches its particles upwards at 0.2 m/s; the same plume
    // with its buoyancy off (a control that moves by that launch alone) shows
    // how much of the rise is buoyancy's.
    let sc = GasPlume::default();
    let src_y = match sc.emitter.shape {
        EmitterShape::Sphere { centre, .. } => centre[1] as f64,
        _ => unreachable!(),
    };
    let measure = |sim: &Sim| {
        let p = sim.particles();
        let top = p.py.iter().cloned().fold(f32::MIN, f32::max) as f64;
        (p.len(), mean(&p.py) - src_y, mean(&p.vy), top - src_y)
    };
    let (n, rise, mvy, top) = measure(&run_plume(sc.params.gas.vorticity, 1.5));
    let (n0, rise0, mvy0, top0) = measure(&run_plume_with(
        |g| {
            g.temperature_weight = 0.0;
            g.density_weight = 0.0;
        },
        1.5,
    ));
    println!(
        "plume after 1.5 s: {n} particles, mean height {rise:.3} above the source, top {top:.3}, \
         mean vy {mvy:.3} m/s; without buoyancy: {n0} particles, {rise0:.3}, top {top0:.3}, \
         mean vy {mvy0:.3} m/s"
    );
    assert!(n > 1000);
    assert!(mvy > 0.05, "mean vertical velocity {mvy}");
    assert!(
        rise > 0.05,
        "plume did not rise: mean height {rise} above the source"
    );
    assert!(top > 0.25, "plume top {top} above the source");
    // what buoyancy adds over the control (measured: 0.35 m/s and 0.155 m)
    assert!(
        mvy - mvy0 > 0.2 && rise - rise0 > 0.1,
        "buoyancy adds too little to the launch: mean vy {mvy} against {mvy0} m/s, \
         rise {rise} against {rise0} m"
    );
}

#[test]
fn vorticity_confinement_raises_enstrophy() {
    let a = run_plume(0.0, 1.5);
    let b = run_plume(GasPlume::default().params.gas.vorticity, 1.5);
    let (ea, eb) = (a.enstrophy(), b.enstrophy());
    println!(
        "enstrophy after 1.5 s: no confinement {ea:.1}, epsilon {} -> {eb:.1} (ratio {:.2})",
        GasPlume::default().params.gas.vorticity,
        eb / ea
    );
    assert!(
        eb > ea * 1.05,
        "confinement did not raise enstrophy: {ea} -> {eb}"
    );
}

#[test]
fn mesh_emitter_explodes_along_normals_and_particles_expire() {
    // a gas sim: no gravity acts on it (water's is ignored)
    let mut sim = Sim::new(SimParams::gas()).unwrap();
    // a single upward-facing quad at y = 0.4, in the middle of the box
    let positions = vec![
        [0.8, 0.4, 0.05],
        [1.2, 0.4, 0.05],
        [1.2, 0.4, 0.2],
        [0.8, 0.4, 0.2],
    ];
    let indices = vec![0, 2, 1, 0, 3, 2];
    let mut e = Emitter::new(EmitterShape::Mesh { positions, indices });
    e.explosiveness = 1.0;
    e.velocity = [0.5, 0.0, 0.0];
    e.lifetime = [0.2, 0.3];
    let kept = sim.emit_burst(&e, 500).unwrap();
    assert_eq!(kept, 500);
    let p = sim.particles();
    for i in 0..p.len() {
        assert!((p.py[i] - 0.4).abs() < 1e-5, "not on the surface");
        assert!(
            (p.vy[i] - 1.0).abs() < 1e-5 && (p.vx[i] - 0.5).abs() < 1e-5,
            "velocity"
        );
        assert!(p.px[i] >= 0.8 && p.px[i] <= 1.2 && p.pz[i] >= 0.05 && p.pz[i] <= 0.2);
    }
    // every particle must go by expiring, not by leaving the box or the speed cap
    let mut expired = 0;
    for _ in 0..10 {
        let s = sim.step(1.0 / 30.0).unwrap();
        assert_eq!(
            (s.removed.outside, s.removed.too_fast, s.removed.in_solid),
            (0, 0, 0),
            "removed other than by expiry"
        );
        expired += s.removed.expired;
    }
    assert_eq!(sim.particles().len(), 0, "lifetimes did not expire");
    assert_eq!(expired, 500, "removed as expired");
}

#[test]
fn strong_vorticity_confinement_takes_more_substeps() {
    // The substep count must bound the confinement's acceleration (epsilon
    // |omega|) as it bounds buoyancy; at epsilon 1000 it dominates
    let mut sim = GasPlume::default().build().unwrap();
    for _ in 0..30 {
        sim.step(1.0 / 60.0).unwrap();
    }
    let mild = sim.step(1.0 / 60.0).unwrap().substeps;
    let mut p = *sim.params();
    p.gas.vorticity = 1000.0;
    sim.set_params(p).unwrap();
    let strong = sim.step(1.0 / 60.0).unwrap().substeps;
    println!(
        "substeps at epsilon {}: {mild}; at 1000: {strong}",
        GasPlume::default().params.gas.vorticity
    );
    assert!(
        strong > mild,
        "{strong} substeps at epsilon 1000, {mild} before"
    );
}

#[test]
fn gas_plume_is_bit_identical_on_one_and_two_threads() {
    // the gas path: a continuous emitter, buoyancy from the cell-centre
    // gather, vorticity confinement, ageing, cooling and expiry; every
    // stream compared, not only positions and velocities
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sc = GasPlume::default();
            // lifetimes short enough that some expire within the run
            sc.emitter.lifetime = [0.5, 1.0];
            let mut sim = sc.build().unwrap();
            let mut expired = 0;
            for _ in 0..100 {
                expired += sim.step(1.0 / 60.0).unwrap().removed.expired;
            }
            (sim.particles().clone(), expired)
        })
    };
    let ((a, ea), (b, eb)) = (run(1), run(2));
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!((a.len(), ea), (b.len(), eb));
    assert!(
        ea > 0,
        "no particle expired: the test does not reach expiry"
    );
    for (name, x, y) in [
        ("px", &a.px, &b.px),
        ("py", &a.py, &b.py),
        ("pz", &a.pz, &b.pz),
        ("vx", &a.vx, &b.vx),
        ("vy", &a.vy, &b.vy),
        ("vz", &a.vz, &b.vz),
        ("age", &a.age, &b.age),
        ("lifetime", &a.lifetime, &b.lifetime),
        ("temperature", &a.temperature, &b.temperature),
        ("density", &a.density, &b.density),
    ] {
        assert_eq!(bits(x), bits(y), "{name}");
    }
    assert_eq!(a.colour, b.colour, "colour");
    println!(
        "gas determinism: {} particles ({ea} expired) bit-identical in every stream after 100 steps on 1 and 2 threads",
        a.len()
    );
}

#[test]
fn alpha_fades_in_and_out_over_the_lifetime() {
    use voxlight_flip::fade_alpha;
    // lifetime 2 s, fade in over the first 10%, out over the last 30%
    let a = |age: f32| fade_alpha(age, 2.0, 0.1, 0.3);
    assert_eq!(a(0.0), 0.0);
    // half way through the ramp in: smoothstep(0.5) = 0.5
    assert!((a(0.1) - 0.5).abs() < 1e-6, "{}", a(0.1));
    assert_eq!(a(0.2), 1.0);
    assert_eq!(a(1.0), 1.0);
    assert_eq!(a(1.4), 1.0);
    // the ramp out is the mirror image
    assert!((a(1.7) - 0.5).abs() < 1e-6, "{}", a(1.7));
    assert_eq!(a(2.0), 0.0);
    // monotone up, then flat, then down
    let v: Vec<f32> = (0..=200).map(|i| a(i as f32 * 0.01)).collect();
    assert!(v[..=20].windows(2).all(|w| w[1] >= w[0]));
    assert!(v[140..].windows(2).all(|w| w[1] <= w[0]));
    // water lives for ever and is never faded
    assert_eq!(fade_alpha(5.0, f32::INFINITY, 0.1, 0.3), 1.0);
}

#[test]
fn emitters_add_the_rigid_bodys_spin_and_the_explosion_along_the_normal() {
    let mut sim = Sim::new(SimParams::gas()).unwrap();
    let c = [1.0f32, 0.5, 0.125];
    // a spinning sphere: v = w x (p - pivot), nothing else
    let mut spin = Emitter::new(EmitterShape::Sphere {
        centre: c,
        radius: 0.05,
    });
    spin.angular_velocity = [0.0, 0.0, 2.0];
    spin.pivot = c;
    spin.lifetime = [1.0, 1.0];
    assert_eq!(sim.emit_burst(&spin, 200).unwrap(), 200);
    // an exploding box moving right: v = velocity + 0.5 * unit(p - box centre)
    let (lo, hi) = ([0.4f32, 0.4, 0.05], [0.5f32, 0.5, 0.15]);
    let mut blast = Emitter::new(EmitterShape::Box { min: lo, max: hi });
    blast.velocity = [0.3, 0.0, 0.0];
    blast.explosiveness = 0.5;
    blast.lifetime = [1.0, 1.0];
    assert_eq!(sim.emit_burst(&blast, 200).unwrap(), 200);
    let p = sim.particles();
    let (mut spun, mut blasted) = (0, 0);
    for i in 0..p.len() {
        let (x, y, z) = (p.px[i], p.py[i], p.pz[i]);
        let v = [p.vx[i], p.vy[i], p.vz[i]];
        if x >= lo[0] && x <= hi[0] && y >= lo[1] && y <= hi[1] {
            let m = [0.45f32, 0.45, 0.1];
            let d = [x - m[0], y - m[1], z - m[2]];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let want = [0.3 + 0.5 * d[0] / l, 0.5 * d[1] / l, 0.5 * d[2] / l];
            assert!(
                (0..3).all(|k| (v[k] - want[k]).abs() < 1e-5),
                "{v:?} vs {want:?}"
            );
            blasted += 1;
        } else {
            let want = [-2.0 * (y - c[1]), 2.0 * (x - c[0]), 0.0];
            assert!(
                (0..3).all(|k| (v[k] - want[k]).abs() < 1e-5),
                "{v:?} vs {want:?}"
            );
            spun += 1;
        }
    }
    assert_eq!((spun, blasted), (200, 200));
}
