//! Camera tracking: whole-cell scrolling and zoom with constant world-space
//! gravity.

use voxlight_flip::scenes::DamBreak;
use voxlight_flip::{fill_box_lattice, Particle, Sim, SimParams};

#[test]
fn scrolled_dam_break_matches_unscrolled_run() {
    let mut sc = DamBreak::lbp2();
    sc.tank_margin_cells = 3;
    let dt = 1.0 / 480.0;
    let steps = 90; // T = 3.1
    let run = |scroll_at: Option<usize>| {
        let mut sim = sc.build().unwrap();
        let mut fronts = Vec::new();
        for s in 0..steps {
            if Some(s) == scroll_at {
                let c = sim.frame().centre();
                let h = sc.cell_size;
                let shift = sim.track([c[0] + 2.0 * h, c[1] + 1.0 * h, c[2]]).unwrap();
                assert_eq!(shift, [2, 1, 0]);
            }
            sim.step(dt).unwrap();
            fronts.push(sc.front(&sim));
        }
        (sim, fronts)
    };
    let (a, fa) = run(None);
    let (b, fb) = run(Some(45));
    assert_eq!(b.frame().origin_cell, [2, 1, 0]);
    let pa = a.particles();
    let pb = b.particles();
    assert_eq!(pa.len(), pb.len(), "scrolling removed particles");
    let h = sc.cell_size as f64;
    let mut mean = 0.0f64;
    let mut maxd = 0.0f64;
    for i in 0..pa.len() {
        let d = (((pa.px[i] - pb.px[i]) as f64).powi(2)
            + ((pa.py[i] - pb.py[i]) as f64).powi(2)
            + ((pa.pz[i] - pb.pz[i]) as f64).powi(2))
        .sqrt()
            / h;
        mean += d;
        maxd = maxd.max(d);
    }
    mean /= pa.len() as f64;
    let front_diff = fa
        .iter()
        .zip(&fb)
        .map(|(x, y)| (x.1 - y.1).abs())
        .fold(0.0f64, f64::max);
    println!(
        "scroll by (2,1,0) cells at T = {:.2}: mean particle offset {mean:.3e} cells (max {maxd:.3e}), max front difference {front_diff:.3e} (Z units)",
        fa[45].0
    );
    // tolerance: mean offset below 1e-4 cell, front within 1e-4 a (measured 3.3e-6
    // and 5e-7: the scrolled grid differs only by f32 rounding of positions); a
    // face velocity shifted by a fraction of a cell on the scroll would exceed both
    assert!(mean < 1e-4, "mean particle offset {mean} cells");
    assert!(front_diff < 1e-4, "front difference {front_diff}");
}

#[test]
fn zoom_keeps_world_gravity_constant() {
    let h = 1.0f32 / 32.0;
    let run = |zoom: bool| {
        let mut sim = Sim::new(SimParams::water()).unwrap();
        let p = fill_box_lattice(
            [28.0 * h, 22.0 * h, 0.0],
            [36.0 * h, 28.0 * h, 8.0 * h],
            [16, 12, 16],
            1.0,
            2,
            Particle::default(),
        )
        .unwrap();
        sim.add_particles(&p).unwrap();
        let y0: f64 = sim.particles().py.iter().map(|&y| y as f64).sum::<f64>()
            / sim.particles().len() as f64;
        for s in 0..30 {
            if zoom && s == 15 {
                sim.set_cell_size(1.0 / 24.0).unwrap();
            }
            sim.step(1.0 / 120.0).unwrap();
        }
        let n = sim.particles().len();
        let y1: f64 = sim.particles().py.iter().map(|&y| y as f64).sum::<f64>() / n as f64;
        (y0 - y1, sim.time(), n)
    };
    let (fa, t, na) = run(false);
    let (fb, _, nb) = run(true);
    // gravity is applied to the grid before advection (symplectic Euler),
    // so after n steps of dt the fall is g dt^2 n (n + 1) / 2
    let dt = 1.0 / 120.0;
    let exact = 0.5 * 9.81 * t * (t + dt);
    println!(
        "free fall {t:.3} s: discrete exact {exact:.4} m, fixed grid {fa:.4} m ({:+.2}%), zoomed 1/32 -> 1/24 mid-fall {fb:.4} m ({:+.2}%)",
        100.0 * (fa / exact - 1.0),
        100.0 * (fb / exact - 1.0)
    );
    assert_eq!(na, nb);
    assert!((fa / exact - 1.0).abs() < 0.01);
    assert!((fb / exact - 1.0).abs() < 0.01);
    assert!((fb / fa - 1.0).abs() < 0.01);
}

#[test]
fn scrolling_moves_a_solid_grid_with_the_world() {
    // with a plain solid grid (no world-space scene), a scroll moves the
    // solid cells by the shift, and the cells scrolled in are empty
    let params = SimParams {
        dims: [16, 12, 6],
        ..SimParams::water()
    };
    let mut sim = Sim::new(params).unwrap();
    let d = params.dims;
    let mut solid = voxlight_flip::SolidGrid::empty(d);
    let is_solid = |i: usize, j: usize, k: usize| (i * 7 + j * 3 + k * 5).is_multiple_of(4);
    for k in 0..d[2] {
        for j in 0..d[1] {
            for i in 0..d[0] {
                solid.set(i, j, k, is_solid(i, j, k));
            }
        }
    }
    sim.set_solid_grid(solid).unwrap();
    let shift = [2i64, -1, 1];
    sim.scroll(shift).unwrap();
    let mut moved = 0;
    for k in 0..d[2] {
        for j in 0..d[1] {
            for i in 0..d[0] {
                let src = [
                    i as i64 + shift[0],
                    j as i64 + shift[1],
                    k as i64 + shift[2],
                ];
                let want = (0..3).all(|a| src[a] >= 0 && src[a] < d[a] as i64)
                    && is_solid(src[0] as usize, src[1] as usize, src[2] as usize);
                assert_eq!(sim.solid().get(i, j, k), want, "cell ({i}, {j}, {k})");
                moved += want as usize;
            }
        }
    }
    assert!(moved > 100, "{moved}");
}

#[test]
fn zoom_keeps_vorticity_confinement_constant_in_world_units() {
    // Confinement's world force is epsilon * h0 * (N x omega), h0 the cell
    // size the sim was built with. A sim built at 1/32 and zoomed to 1/24 must
    // therefore step like a sim built at 1/24 whose epsilon is scaled by
    // (1/32) / (1/24), and unlike one built there with the same epsilon.
    let (h0, h1) = (1.0f32 / 32.0, 1.0f32 / 24.0);
    let swirl = || {
        // a gas blob turning about z, fastest at its rim: |omega| varies, so
        // N is defined and the confinement acts
        let mut p = fill_box_lattice(
            [22.0 * h0, 10.0 * h0, 0.0],
            [42.0 * h0, 22.0 * h0, 8.0 * h0],
            [40, 24, 16],
            0.0,
            3,
            Particle {
                lifetime: 10.0,
                ..Particle::default()
            },
        )
        .unwrap();
        let c = [32.0 * h0, 16.0 * h0];
        for i in 0..p.len() {
            let (dx, dy) = (p.px[i] - c[0], p.py[i] - c[1]);
            let r2 = (dx * dx + dy * dy) / (6.0 * h0).powi(2);
            let s = 4.0 * (-r2).exp();
            p.vx[i] = -s * dy;
            p.vy[i] = s * dx;
        }
        p
    };
    let base = |epsilon: f32| {
        let mut params = SimParams::gas();
        params.gas.temperature_weight = 0.0;
        params.gas.density_weight = 0.0;
        params.gas.cooling_rate = 0.0;
        params.gas.vorticity = epsilon;
        params.max_substeps = 1;
        params
    };
    let step = |mut sim: Sim| {
        sim.add_particles(&swirl()).unwrap();
        sim.step(1.0 / 240.0).unwrap();
        let p = sim.particles();
        (0..p.len())
            .map(|i| [p.px[i], p.py[i], p.vx[i], p.vy[i]])
            .collect::<Vec<_>>()
    };
    let zoomed = |epsilon: f32| {
        let mut sim = Sim::new(base(epsilon)).unwrap();
        sim.set_cell_size(h1).unwrap();
        sim
    };
    let built_at_h1 = |epsilon: f32| {
        let mut params = base(epsilon);
        let zoomed = zoomed(epsilon);
        params.cell_size = h1;
        params.centre = zoomed.params().centre;
        params.particles_per_cell = zoomed.params().particles_per_cell;
        Sim::new(params).unwrap()
    };
    let max_diff = |a: &[[f32; 4]], b: &[[f32; 4]]| {
        assert_eq!(a.len(), b.len());
        a.iter()
            .zip(b)
            .flat_map(|(x, y)| (2..4).map(move |k| (x[k] - y[k]).abs()))
            .fold(0.0f32, f32::max)
    };
    let eps = 20.0;
    let a = step(zoomed(eps));
    let same_world = step(built_at_h1(eps * h0 / h1));
    let same_grid = step(built_at_h1(eps));
    let none = step(zoomed(0.0));
    let (d_world, d_grid, d_none) = (
        max_diff(&a, &same_world),
        max_diff(&a, &same_grid),
        max_diff(&a, &none),
    );
    println!(
        "zoomed 1/32 -> 1/24 against a sim built at 1/24: largest velocity difference \
         {d_world:.2e} m/s with epsilon scaled by h0/h1, {d_grid:.2e} with the same epsilon; \
         the confinement itself changed velocities by up to {d_none:.2e}"
    );
    assert!(d_none > 1e-3, "confinement did not act ({d_none})");
    assert!(d_world <= 1e-4 * d_none, "world force not kept: {d_world}");
    assert!(
        d_grid > 0.1 * d_none,
        "the test cannot tell the two apart: {d_grid}"
    );
}

#[test]
fn set_params_after_a_zoom_keeps_the_zoomed_rest_density() {
    // `particles_per_cell` of the struct passed is at that struct's cell size: a
    // fresh SimParams::water() after a zoom must not put back the unzoomed density
    let mut sim = Sim::new(SimParams::water()).unwrap();
    sim.set_cell_size(1.0 / 24.0).unwrap();
    let zoomed = sim.params().particles_per_cell;
    let want = SimParams::water().particles_per_cell * (32.0f32 / 24.0).powi(3);
    assert!((zoomed / want - 1.0).abs() < 1e-6, "{zoomed} vs {want}");
    let mut fresh = SimParams::water();
    fresh.flip_blend = 0.5;
    sim.set_params(fresh).unwrap();
    let after = sim.params().particles_per_cell;
    assert!((after / zoomed - 1.0).abs() < 1e-6, "{after} vs {zoomed}");
    assert_eq!(sim.params().flip_blend, 0.5);
    // the live parameters given back keep every bit
    let live = *sim.params();
    sim.set_params(live).unwrap();
    assert_eq!(sim.params().particles_per_cell, after);
    // a step of zero seconds runs and reports no substep
    let s = sim.step(0.0).unwrap();
    assert_eq!(s.substeps, 0);
}
