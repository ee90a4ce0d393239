//! Runs the 16384-particle dam break for a fixed number of steps in one
//! rayon pool, for profilers: `cargo run --release -p voxlight-flip
//! --example profile_dam -- [steps] [threads] [scalar]` (`scalar`: the
//! scalar kernels, `SimParams::simd = false`).

use voxlight_flip::scenes::DamBreak;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let steps: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(500);
    let threads: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1);
    let simd = match args.next().as_deref() {
        None => true,
        Some("scalar") => false,
        Some(other) => {
            return Err(format!("third argument: expected `scalar`, got `{other}`").into())
        }
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| -> voxlight_flip::Result<()> {
        let mut sc = DamBreak::lbp2();
        sc.params.max_substeps = 1;
        sc.params.simd = simd;
        let mut sim = sc.build()?;
        for _ in 0..40 {
            sim.step(0.002)?;
        }
        let mut total = Vec::new();
        let mut stages = [0.0f64; 7];
        let mut unknowns = 0;
        let mut iters = 0;
        for _ in 0..steps {
            let s = sim.step(0.002)?;
            let t = s.timings;
            for (a, b) in stages.iter_mut().zip([t.spawn, t.sort, t.p2g, t.forces, t.pressure, t.g2p, t.advect]) {
                *a += b / steps as f64;
            }
            unknowns += s.pressure.unknowns;
            iters += s.pressure_iterations;
            total.push(t.total);
        }
        println!(
            "mean ms: spawn {:.2} sort {:.2} p2g {:.2} forces {:.2} pressure {:.2} g2p {:.2} advect {:.2}; mean unknowns {}, iterations {:.1}",
            stages[0], stages[1], stages[2], stages[3], stages[4], stages[5], stages[6],
            unknowns / steps, iters as f64 / steps as f64
        );
        total.sort_by(f64::total_cmp);
        let p = sim.particles();
        let mut hash = 0xcbf29ce484222325u64;
        for v in [&p.px, &p.py, &p.pz, &p.vx, &p.vy, &p.vz] {
            for x in v.iter() {
                hash = (hash ^ x.to_bits() as u64).wrapping_mul(0x100000001b3);
            }
        }
        println!("state hash {hash:016x} ({} particles)", p.len());
        println!(
            "median step {:.3} ms (fastest {:.3}, 10th percentile {:.3}) over {steps} steps, {threads} threads",
            total[steps / 2],
            total[0],
            total[steps / 10]
        );
        Ok(())
    })?;
    Ok(())
}
