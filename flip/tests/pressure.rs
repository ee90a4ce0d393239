//! Pressure projection validation: PCG with MIC(0) against a dense direct
//! solve, against plain CG, and the divergence left after projection.

use voxlight_flip::pressure::{pcg, pcg_with, PcgSetup, PoissonSystem};
use voxlight_flip::scenes::DamBreak;
use voxlight_flip::util::Rng;
use voxlight_flip::{CellType, Preconditioner, PressureParams};

/// Dense Cholesky solve of an SPD system (row-major `a`, n x n).
fn cholesky_solve(a: &[f64], b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                assert!(s > 0.0, "matrix not SPD at {i}");
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * y[k];
        }
        y[i] = s / l[i * n + i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= l[k * n + i] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
    x
}

fn small_cells(dims: [usize; 3]) -> Vec<CellType> {
    let mut cells = vec![CellType::Fluid; dims.iter().product()];
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let c = i + dims[0] * (j + dims[1] * k);
                // air above a sloped surface, a solid block inside
                if j as f32 > 4.0 + 0.3 * i as f32 {
                    cells[c] = CellType::Air;
                }
                if (2..4).contains(&i) && (1..3).contains(&j) && (1..3).contains(&k) {
                    cells[c] = CellType::Solid;
                }
            }
        }
    }
    cells
}

#[test]
fn pcg_mic0_matches_dense_direct_solve() {
    let dims = [8, 7, 4];
    let cells = small_cells(dims);
    for closed in [true, false] {
        let sys = PoissonSystem::new(dims, &cells, closed);
        let n = sys.len();
        assert!(n > 50 && n < 300, "{n} unknowns");
        let mut rng = Rng::new(5);
        let b: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0) as f64).collect();
        let xd = cholesky_solve(&sys.to_dense(), &b);
        let mut x = vec![0.0; n];
        let params = PressureParams {
            tolerance: 1e-12,
            max_iterations: 500,
            ..Default::default()
        };
        let st = pcg(&sys, &b, &mut x, &params);
        let scale = xd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = x
            .iter()
            .zip(&xd)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
            / scale;
        println!(
            "closed={closed}: {n} unknowns, {} PCG iterations, max rel error vs dense {err:.3e}",
            st.iterations
        );
        assert!(st.converged);
        assert!(err <= 1e-6, "relative error {err:e} > 1e-6");
    }
}

#[test]
fn mic0_needs_at_most_half_the_iterations_of_plain_cg() {
    // a developed dam-break state on the talk's 64x32x8 grid
    let sc = DamBreak::lbp2();
    let mut sim = sc.build().unwrap();
    for _ in 0..30 {
        sim.step(1.0 / 240.0).unwrap();
    }
    let dims = sim.frame().dims;
    let sys = PoissonSystem::new(dims, sim.cells(), true);
    let n = sys.len();
    let mut rng = Rng::new(9);
    let b: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0) as f64).collect();
    let run = |pc: Preconditioner| {
        let mut x = vec![0.0; n];
        let p = PressureParams {
            tolerance: 1e-6,
            max_iterations: 2000,
            preconditioner: pc,
            warm_start: false,
        };
        pcg(&sys, &b, &mut x, &p)
    };
    let mic = run(Preconditioner::default());
    let cg = run(Preconditioner::None);
    // IC(0), tau = 0: the modified term's share. A wrong modified term would
    // leave MIC(0) no better than this
    let ic = run(Preconditioner::Mic0 {
        tau: 0.0,
        sigma: 0.25,
    });
    println!(
        "64x32x8, {n} fluid cells: MIC(0) {} iterations, IC(0) {}, plain CG {}, ratio {:.2}",
        mic.iterations,
        ic.iterations,
        cg.iterations,
        cg.iterations as f64 / mic.iterations as f64
    );
    assert!(mic.converged && cg.converged && ic.converged);
    assert!(
        mic.iterations < ic.iterations,
        "MIC(0) {} iterations, IC(0) {}: the modified term does not help",
        mic.iterations,
        ic.iterations
    );
    assert!(
        cg.iterations >= 2 * mic.iterations,
        "MIC(0) {} vs CG {}",
        mic.iterations,
        cg.iterations
    );
}

// Only on x86-64, where the AVX2 kernels exist; elsewhere both sides would be the
// scalar code.
#[cfg(target_arch = "x86_64")]
#[test]
fn the_avx2_and_the_scalar_poisson_product_give_the_same_solve() {
    assert!(
        std::arch::is_x86_feature_detected!("avx2"),
        "this x86-64 CPU has no AVX2, so the AVX2 kernels cannot be checked against the scalar ones here"
    );
    // the dam-break system above, with and without the AVX2 product:
    // bit-identical iterates
    let mut sim = DamBreak::lbp2().build().unwrap();
    for _ in 0..30 {
        sim.step(1.0 / 240.0).unwrap();
    }
    let sys = PoissonSystem::new(sim.frame().dims, sim.cells(), true);
    let n = sys.len();
    let mut rng = Rng::new(10);
    let b: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0) as f64).collect();
    let p = PressureParams::default();
    let solve = |simd: bool| {
        let mut x = vec![0.0; n];
        let st = pcg_with(
            &sys,
            &PcgSetup::new(&sys, &p).with_simd(simd),
            &b,
            &mut x,
            &p,
        );
        (x, st)
    };
    let (xa, sa) = solve(true);
    let (xb, sb) = solve(false);
    assert!(sa.converged, "{sa:?}");
    assert_eq!(sa, sb);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&xa), bits(&xb));
    println!(
        "{n} unknowns: {} iterations, identical with the scalar product",
        sa.iterations
    );
}

#[test]
fn projection_removes_divergence_to_1e5_relative_within_200_iterations() {
    let mut sc = DamBreak::lbp2();
    // the volume correction deliberately targets a non-zero divergence in
    // over-dense cells; measure the plain projection
    sc.params.volume_correction = 0.0;
    sc.params.pressure.max_iterations = 200;
    let mut sim = sc.build().unwrap();
    let (mut worst, mut worst_gap) = (0.0f64, 0.0f64);
    let mut max_it = 0;
    for _ in 0..60 {
        let s = *sim.step(1.0 / 240.0).unwrap();
        let pre = s.pressure.initial_residual;
        let post = sim.max_fluid_divergence();
        let rel = post / pre;
        worst = worst.max(rel);
        max_it = max_it.max(s.pressure.iterations);
        // converged: the tolerance was reached within the 200-iteration cap
        assert!(s.pressure.converged, "{:?}", s.pressure);
        assert!(
            rel <= 1e-5,
            "relative divergence {rel:e} (pre {pre:e}, post {post:e})"
        );
        // the velocities the pressure gradient left are as divergent as the solve's
        // residual said, to rounding (measured 1e-14 of pre): the gradient applied is the
        // one the matrix assumed
        let gap = (post - s.pressure.final_residual).abs() / pre;
        worst_gap = worst_gap.max(gap);
        assert!(
            gap <= 1e-10,
            "divergence after projection {post:e}, the solve's residual {:e} (pre {pre:e})",
            s.pressure.final_residual
        );
    }
    println!(
        "worst relative max-norm divergence {worst:.3e}, max iterations per solve {max_it}, \
         worst |divergence - residual| / pre {worst_gap:.3e}"
    );
}

#[test]
fn a_solve_past_the_parallel_threshold_is_bit_identical_on_1_and_2_threads() {
    // 40x40x24 fluid cells open to air on every side: 38400 unknowns, past the
    // 32768 from which the solver splits its products, dots and norms over threads
    let dims = [40, 40, 24];
    let cells = vec![CellType::Fluid; dims.iter().product()];
    let sys = PoissonSystem::new(dims, &cells, false);
    assert!(sys.len() > 32768, "{} unknowns", sys.len());
    let mut rng = Rng::new(5);
    let b: Vec<f64> = (0..sys.len())
        .map(|_| rng.range(-1.0, 1.0) as f64)
        .collect();
    let solve = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut x = vec![0.0; sys.len()];
            let s = pcg(&sys, &b, &mut x, &PressureParams::default());
            (s, x)
        })
    };
    let (s1, x1) = solve(1);
    let (s2, x2) = solve(2);
    println!(
        "{} unknowns: {} iterations, residual {:e}",
        sys.len(),
        s1.iterations,
        s1.final_residual
    );
    assert!(s1.converged, "{s1:?}");
    assert_eq!(s1, s2);
    assert!(
        x1.iter().zip(&x2).all(|(a, b)| a.to_bits() == b.to_bits()),
        "solutions differ between 1 and 2 threads"
    );
}
