//! `cargo bench -p voxlight-flip`: divan timings of whole steps and of
//! the pressure solve (AVX2 and scalar kernels), then the per-stage
//! median table from [`voxlight_flip::bench_report`].

use voxlight_flip::pressure::{pcg_with, PcgSetup, PoissonSystem};
use voxlight_flip::scenes::DamBreak;
use voxlight_flip::{bench_report, BenchConfig, PressureParams};

fn main() {
    divan::main();
    match bench_report(&BenchConfig::default()) {
        Ok(r) => {
            println!("\nper-stage medians (ms), one solver pass per step:\n");
            println!("{}", r.to_markdown());
        }
        Err(e) => eprintln!("bench_report failed: {e}"),
    }
}

fn bench_scene(bencher: divan::Bencher, scene: DamBreak, dt: f32, threads: usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let mut sc = scene;
    sc.params.max_substeps = 1;
    let mut sim = pool.install(|| {
        let mut s = sc.build().expect("scene");
        for _ in 0..40 {
            s.step(dt).expect("step");
        }
        s
    });
    bencher.bench_local(|| {
        pool.install(|| {
            sim.step(dt).expect("step");
        })
    });
}

/// 16384 particles on 64x32x8 (the talk's configuration).
#[divan::bench(args = [1, 2], sample_count = 60, sample_size = 1)]
fn dam16k_step(bencher: divan::Bencher, threads: usize) {
    bench_scene(bencher, DamBreak::lbp2(), 0.002, threads);
}

/// 131072 particles on 128x64x16.
#[divan::bench(args = [1, 2], sample_count = 20, sample_size = 1)]
fn dam131k_step(bencher: divan::Bencher, threads: usize) {
    bench_scene(bencher, DamBreak::large(), 0.001, threads);
}

/// One PCG + MIC(0) solve, from zero, on the cells of the 16384-particle
/// dam break after 40 steps, with a fixed pseudo-random right-hand side,
/// on one thread; `simd`: the AVX2 product (else the scalar one).
#[divan::bench(args = [true, false], sample_count = 200, sample_size = 1)]
fn dam16k_pressure_solve(bencher: divan::Bencher, simd: bool) {
    let mut sc = DamBreak::lbp2();
    sc.params.max_substeps = 1;
    let mut sim = sc.build().expect("scene");
    for _ in 0..40 {
        sim.step(0.002).expect("step");
    }
    let sys = PoissonSystem::new(sim.frame().dims, sim.cells(), true);
    let params = PressureParams::default();
    let setup = PcgSetup::new(&sys, &params).with_simd(simd);
    // a fixed xorshift sequence in [-1, 1)
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let b: Vec<f64> = (0..sys.len())
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
        .collect();
    bencher.bench_local(|| {
        let mut x = vec![0.0; sys.len()];
        pcg_with(&sys, &setup, &b, &mut x, &params)
    });
}
