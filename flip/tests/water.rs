//! Water-type validation: hydrostatic rest, the Martin & Moyce dam break,
//! volume, high CFL, a thin wall, PIC dissipation and determinism.
//!
//! Experimental data: `tests/data/dam_break_collapse.csv`, surge-front
//! positions of a collapsing liquid column with height/width 2 from
//! J. C. Martin & W. J. Moyce (1952), "An experimental study of the
//! collapse of liquid columns on a rigid horizontal plane", Phil. Trans. R.
//! Soc. Lond. A 244, 312-324 (Fig. 3, a = 1.125 in and 2.25 in), and
//! S. Koshizuka & Y. Oka (1996), "Moving-particle semi-implicit method for
//! fragmentation of incompressible fluid", Nucl. Sci. Eng. 123, 421-434.

use voxlight_flip::scenes::{DamBreak, HydrostaticTank};
use voxlight_flip::{
    fill_box_lattice, CellType, Emitter, EmitterShape, Particle, Sim, SimParams, SolidScene,
    StepStats,
};

fn experiment() -> Vec<(String, f64, f64)> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/dam_break_collapse.csv"
    ))
    .expect("dam break data");
    let rows: Vec<(String, f64, f64)> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("series") && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let num = |k: usize| -> f64 {
                f.get(k)
                    .and_then(|v| v.trim().parse().ok())
                    .unwrap_or_else(|| panic!("dam break data: bad row `{l}`"))
            };
            (f[0].to_string(), num(1), num(2))
        })
        .collect();
    // every series the file holds: Martin & Moyce's two column sizes, Koshizuka & Oka
    let count = |p: &str| rows.iter().filter(|r| r.0.starts_with(p)).count();
    assert_eq!(
        (count("mm_1125"), count("mm_2250"), count("ko_1996")),
        (10, 15, 9),
        "rows per series"
    );
    rows
}

fn interp(series: &[(f64, f64)], t: f64) -> f64 {
    if t <= series[0].0 {
        return series[0].1;
    }
    for w in series.windows(2) {
        if t <= w[1].0 {
            let s = (t - w[0].0) / (w[1].0 - w[0].0);
            return w[0].1 + s * (w[1].1 - w[0].1);
        }
    }
    series[series.len() - 1].1
}

/// One step that must leave no particle in a solid. The sort at the end of every
/// substep removes a particle found in a solid cell (or outside the grid), so the
/// particles left are always clear of them: the removal count is what tells
/// whether any got in.
fn step_clear_of_solids(sim: &mut Sim, dt: f32) -> StepStats {
    let s = *sim.step(dt).unwrap();
    assert_eq!(
        s.removed.in_solid, 0,
        "{} particles ended a substep inside a solid cell (and were removed)",
        s.removed.in_solid
    );
    if let Some((i, g)) = sim.misplaced_particle() {
        panic!("particle {i} at grid position {g:?} is outside the grid, not finite or in a solid");
    }
    s
}

#[test]
fn hydrostatic_rest_stays_still_and_keeps_volume() {
    let tank = HydrostaticTank::default();
    let mut sim = tank.build().unwrap();
    let v0 = sim.fluid_volume();
    let n0 = sim.particles().len();
    let g = 9.81f64;
    let scale = (g * tank.depth() as f64).sqrt();
    let mut worst = 0.0f64;
    for frame in 0..300 {
        sim.step(1.0 / 60.0).unwrap();
        let m = sim.mean_speed();
        worst = worst.max(m);
        if frame % 60 == 59 {
            println!(
                "t = {:.2} s: mean speed {:.3e} m/s ({:.3e} sqrt(gH))",
                sim.time(),
                m,
                m / scale
            );
        }
    }
    let m = sim.mean_speed();
    let vol = sim.fluid_volume() / v0;
    println!(
        "hydrostatic after 5 s: mean speed / sqrt(gH) = {:.3e} (worst over run {:.3e}), volume ratio {vol:.5}, particles {} -> {}",
        m / scale,
        worst / scale,
        n0,
        sim.particles().len()
    );
    assert!(
        m < 1e-3 * scale,
        "mean speed {m:e} >= 1e-3 sqrt(gH) = {:e}",
        1e-3 * scale
    );
    // the limit above (1e-3 sqrt(gH) at the end); and, as a guard against slow spurious currents it
    // would let through, the worst mean speed over the whole run (measured 8e-9)
    assert!(
        worst < 1e-6 * scale,
        "mean speed reached {worst:e} = {:e} sqrt(gH) during the run",
        worst / scale
    );
    assert!((vol - 1.0).abs() <= 0.02, "volume ratio {vol}");
    assert_eq!(sim.particles().len(), n0);
}

#[test]
fn hydrostatic_rest_holds_with_the_surface_inside_a_cell() {
    // The default tank's surface lies on a cell face (16 full rows). Here it lies half
    // way up row 15: the top fluid row is half full, and its air neighbour above is at
    // p = 0 one cell centre away, not at the surface.
    let tank = HydrostaticTank::default();
    let params = *tank.build().unwrap().params();
    let mut sim = Sim::new(params).unwrap();
    let h = tank.cell_size;
    let d = tank.dims;
    let p = fill_box_lattice(
        [0.0; 3],
        [d[0] as f32 * h, 15.5 * h, d[2] as f32 * h],
        [2 * d[0], 31, 2 * d[2]],
        1.0,
        3,
        Particle::default(),
    )
    .unwrap();
    sim.add_particles(&p).unwrap();
    let (v0, n0) = (sim.fluid_volume(), sim.particles().len());
    let scale = (9.81f64 * 15.5 * h as f64).sqrt();
    let mut worst = 0.0f64;
    for _ in 0..300 {
        step_clear_of_solids(&mut sim, 1.0 / 60.0);
        worst = worst.max(sim.mean_speed());
    }
    let m = sim.mean_speed();
    let vol = sim.fluid_volume() / v0;
    println!(
        "hydrostatic, surface mid-cell, after 5 s: mean speed / sqrt(gH) = {:.3e} (worst {:.3e}), volume ratio {vol:.5}",
        m / scale,
        worst / scale
    );
    assert!(m < 1e-3 * scale, "mean speed {m:e} >= 1e-3 sqrt(gH)");
    // and, against the currents that limit would let through: settled by the end
    // (measured 7.8e-9 sqrt(gH)), and never more than the half-full row's first
    // settling (1.2e-5 at worst, early)
    assert!(
        m < 1e-6 * scale,
        "mean speed {:e} sqrt(gH) at the end",
        m / scale
    );
    assert!(
        worst < 1e-4 * scale,
        "mean speed reached {:e} sqrt(gH) during the run",
        worst / scale
    );
    assert!((vol - 1.0).abs() <= 0.02, "volume ratio {vol}");
    assert_eq!(sim.particles().len(), n0);
}

#[test]
fn dam_break_front_within_15_percent_of_martin_moyce_for_t_up_to_3() {
    let data = experiment();
    let sc = DamBreak::lbp2();
    let mut sim = sc.build().unwrap();
    let mut series = vec![sc.front(&sim)];
    let mut series_q = vec![sc.front_quantile(&sim, 0.999)];
    while series.last().map(|s| s.0).unwrap_or(0.0) < 3.05 {
        sim.step(1.0 / 480.0).unwrap();
        series.push(sc.front(&sim));
        series_q.push(sc.front_quantile(&sim, 0.999));
    }
    // The assertion is against the Martin & Moyce (1952) experiment; the
    // Koshizuka & Oka (1996) series is printed and reported alongside.
    let (mut n_mm, mut n_ko) = (0, 0);
    let mut worst_mm: (f64, f64) = (0.0, 0.0);
    let mut worst_ko: (f64, f64) = (0.0, 0.0);
    println!(
        "series      T      Z_exp  Z_sim  rel.err  (Z of the 0.999 particle quantile, rel.err)"
    );
    for (name, t, z) in data.iter().filter(|d| d.1 <= 3.0) {
        let zs = interp(&series, *t);
        let e = (zs - z).abs() / z;
        let zq = interp(&series_q, *t);
        println!(
            "{name:8} {t:6.3} {z:6.3} {zs:6.3} {e:7.3}  ({zq:6.3} {:6.3})",
            (zq - z).abs() / z
        );
        let w = if name.starts_with("mm") {
            n_mm += 1;
            &mut worst_mm
        } else {
            n_ko += 1;
            &mut worst_ko
        };
        if e > w.0 {
            *w = (e, *t);
        }
    }
    println!(
        "dam break: worst relative front error vs Martin & Moyce {:.3} (T = {:.3}); vs Koshizuka & Oka {:.3} (T = {:.3})",
        worst_mm.0, worst_mm.1, worst_ko.0, worst_ko.1
    );
    // T <= 3: 5 + 4 Martin & Moyce points, 8 of Koshizuka & Oka's
    assert_eq!((n_mm, n_ko), (9, 8), "points compared");
    assert!(
        worst_mm.0 <= 0.15,
        "front error vs Martin & Moyce {:.3} > 0.15",
        worst_mm.0
    );
}

#[test]
fn dam_break_keeps_volume_after_settling_10s() {
    let sc = DamBreak::lbp2();
    let mut sim = sc.build().unwrap();
    let v0 = sim.fluid_volume();
    let n0 = sim.particles().len();
    for frame in 0..600 {
        step_clear_of_solids(&mut sim, 1.0 / 60.0);
        if frame % 120 == 119 {
            println!(
                "t = {:.1} s: volume ratio {:.4}, mean speed {:.3} m/s",
                sim.time(),
                sim.fluid_volume() / v0,
                sim.mean_speed()
            );
        }
    }
    let vol = sim.fluid_volume() / v0;
    let n = sim.particles().len();
    println!("dam break after 10 s: volume ratio {vol:.4}, particles {n0} -> {n}");
    assert!((vol - 1.0).abs() <= 0.05, "volume ratio {vol}");
}

#[test]
fn high_cfl_substepping_stays_finite_and_bounded() {
    // Bounded means no energy is made: in a closed tank the particles'
    // kinetic energy can never exceed the potential energy they have
    // released (the projection and the transfers only dissipate), and no
    // particle reaches the speed cap. A splash's fastest particle is not
    // bounded by the fall alone (pressure hands energy from the bulk to a
    // jet), so it is printed, not asserted.
    let mut sc = DamBreak::lbp2();
    sc.params.cfl = 5.0;
    sc.params.max_substeps = 4;
    let mut sim = sc.build().unwrap();
    let h = sc.cell_size as f64;
    let g = 9.81f64;
    let energies = |sim: &Sim| {
        let p = sim.particles();
        let ke: f64 = (0..p.len())
            .map(|i| 0.5 * (p.speed(i) as f64).powi(2))
            .sum();
        let pe: f64 = p.py.iter().map(|&y| g * y as f64).sum();
        (ke, pe)
    };
    let (_, pe0) = energies(&sim);
    let n0 = sim.particles().len();
    let mut max_cfl = 0.0f64;
    let mut vmax = 0.0f64;
    let mut worst_ratio = 0.0f64;
    for _ in 0..120 {
        let s = step_clear_of_solids(&mut sim, 1.0 / 60.0);
        assert_eq!(s.removed.too_fast, 0, "particles hit the speed cap");
        let p = sim.particles();
        let v = (0..p.len()).map(|i| p.speed(i) as f64).fold(0.0, f64::max);
        assert!(v.is_finite());
        vmax = vmax.max(v);
        max_cfl = max_cfl.max(v * s.substep_dt / h);
        let (ke, pe) = energies(&sim);
        let released = pe0 - pe;
        assert!(
            ke <= released.max(0.0) + 1e-9 * pe0,
            "kinetic energy {ke:.4} exceeds the released potential energy {released:.4}"
        );
        if released > 1e-3 * pe0 {
            worst_ratio = worst_ratio.max(ke / released);
        }
    }
    assert_eq!(sim.particles().len(), n0);
    println!(
        "CFL 5 substeps: max particle CFL {max_cfl:.2}, max speed {vmax:.3} m/s, \
         kinetic / released potential energy at most {worst_ratio:.3}"
    );
    assert!(max_cfl > 2.0, "test did not reach a high CFL ({max_cfl})");
}

#[test]
fn thin_wall_is_never_crossed() {
    let h = 1.0f32 / 32.0;
    let params = SimParams {
        centre: [1.0, 0.5, 0.125],
        ..SimParams::water()
    };
    let mut sim = Sim::new(params).unwrap();
    let wall_x = 40.0 * h;
    sim.set_solid_scene(SolidScene::new().with_box([wall_x, -1.0, -1.0], [wall_x + h, 2.0, 1.0]))
        .unwrap();
    assert_eq!(sim.solid().count(), 32 * 8);
    let mut e = Emitter::new(EmitterShape::Box {
        min: [4.0 * h, 10.0 * h, 0.0],
        max: [8.0 * h, 20.0 * h, 8.0 * h],
    });
    e.rate = 4000.0;
    e.velocity = [6.0, 2.0, 0.0];
    sim.add_emitter(e).unwrap();
    let mut crossed = 0usize;
    let mut max_x = 0.0f32;
    let mut left = 0usize;
    for _ in 0..600 {
        // a particle that got into the wall is removed there: counted, not seen
        let s = step_clear_of_solids(&mut sim, 1.0 / 60.0);
        left += s.removed.outside;
        let p = sim.particles();
        for &x in &p.px {
            max_x = max_x.max(x);
            if x >= wall_x {
                crossed += 1;
            }
        }
    }
    println!(
        "thin wall: {} particles alive after 10 s, max x {:.4} cells before wall face {:.1}, crossings {crossed}",
        sim.particles().len(),
        max_x / h,
        wall_x / h
    );
    assert_eq!(crossed, 0);
    // the tank is closed: nothing leaves it either, so every particle emitted is
    // still there (the cap stops the emitter)
    assert_eq!(left, 0, "{left} particles left the grid");
    assert_eq!(sim.particles().len(), sim.params().max_particles);
}

#[test]
fn pic_kinetic_energy_decays_monotonically_in_closed_box() {
    let h = 1.0f32 / 32.0;
    let params = SimParams {
        dims: [32, 32, 8],
        centre: [0.5, 0.5, 0.125],
        flip_blend: 0.0,
        water: voxlight_flip::WaterParams { gravity: [0.0; 3] },
        ..SimParams::water()
    };
    let mut sim = Sim::new(params).unwrap();
    let mut p = fill_box_lattice(
        [6.0 * h, 6.0 * h, 0.0],
        [26.0 * h, 26.0 * h, 8.0 * h],
        [40, 40, 16],
        1.0,
        4,
        Particle::default(),
    )
    .unwrap();
    for i in 0..p.len() {
        let (x, y) = (p.px[i] - 0.5, p.py[i] - 0.5);
        p.vx[i] = -3.0 * y + 0.3 * (7.0 * x).sin();
        p.vy[i] = 3.0 * x;
    }
    sim.add_particles(&p).unwrap();
    let mut ke = sim.particles().kinetic_energy();
    let ke0 = ke;
    for step in 0..150 {
        sim.step(1.0 / 60.0).unwrap();
        let k = sim.particles().kinetic_energy();
        assert!(k <= ke, "step {step}: kinetic energy rose {ke} -> {k}");
        ke = k;
    }
    println!("PIC: kinetic energy {ke0:.4} -> {ke:.4} over 150 steps, monotone");
    assert!(ke < ke0);
}

#[test]
fn one_and_two_threads_and_the_scalar_kernels_give_bit_identical_particles() {
    #[cfg(target_arch = "x86_64")]
    assert!(
        std::arch::is_x86_feature_detected!("avx2"),
        "this x86-64 CPU has no AVX2, so the AVX2 kernels cannot be checked against the scalar ones here"
    );
    let run = |threads: usize, simd: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sc = DamBreak::lbp2();
            sc.params.simd = simd;
            let mut sim = sc.build().unwrap();
            for _ in 0..100 {
                sim.step(1.0 / 240.0).unwrap();
            }
            sim.particles().clone()
        })
    };
    let a = run(1, true);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    // two threads; then two threads with the scalar stencil kernels in
    // place of the AVX2 ones (the same code where the CPU has no AVX2)
    for (what, b) in [
        ("2 threads", run(2, true)),
        ("scalar kernels", run(2, false)),
    ] {
        assert_eq!(a.len(), b.len(), "{what}");
        for (x, y) in [
            (&a.px, &b.px),
            (&a.py, &b.py),
            (&a.pz, &b.pz),
            (&a.vx, &b.vx),
            (&a.vy, &b.vy),
            (&a.vz, &b.vz),
        ] {
            assert_eq!(bits(x), bits(y), "{what}");
        }
    }
    println!(
        "determinism: {} particles bit-identical after 100 steps with 1 and 2 threads and with the scalar kernels",
        a.len()
    );
}

#[test]
fn cells_are_marked_from_particles() {
    let sim = DamBreak::lbp2().build().unwrap();
    let fluid = sim
        .cells()
        .iter()
        .filter(|&&c| c == CellType::Fluid)
        .count();
    assert_eq!(fluid, 12 * 24 * 8);
}
