//! `cargo bench -p voxlight-flip`: divan timings of whole steps, then the
//! per-stage median table from [`voxlight_flip::bench_report`].

use voxlight_flip::scenes::DamBreak;
use voxlight_flip::{bench_report, BenchConfig};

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
