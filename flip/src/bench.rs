//! Benchmark hook: per-stage medians of the water dam break, for
//! `cargo bench -p voxlight-flip` and the CLI's `flip-bench --json FILE`.

use serde::{Deserialize, Serialize};

use crate::error::{FlipError, Result};
use crate::scenes::DamBreak;

/// What to measure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BenchConfig {
    /// Unmeasured steps first, so the flow is developed. Default 40.
    pub warmup_steps: usize,
    /// Measured steps per case. Default 60.
    pub steps: usize,
    /// Include the 131072-particle 128x64x16 case. Default true.
    pub large: bool,
    /// Thread counts to run each case with (a rayon pool each). Default:
    /// all available threads, then 1.
    pub threads: Vec<usize>,
}

impl Default for BenchConfig {
    fn default() -> Self {
        let n = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1);
        let threads = if n > 1 { vec![n, 1] } else { vec![1] };
        Self {
            warmup_steps: 40,
            steps: 60,
            large: true,
            threads,
        }
    }
}

/// Medians of one case. A "step" is one full solver pass (the benchmark
/// runs with one substep per step at a fixed dt of CFL about 0.6-1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchCase {
    /// Case name, e.g. `dam16k`.
    pub name: String,
    /// Particles at the start.
    pub particles: usize,
    /// Grid resolution.
    pub dims: [usize; 3],
    /// Threads of the pool.
    pub threads: usize,
    /// Measured steps.
    pub steps: usize,
    /// Step length (s).
    pub dt: f32,
    /// Median wall time per step (ms).
    pub step_ms: f64,
    /// Median spawn/age stage (ms).
    pub spawn_ms: f64,
    /// Median keys + sort + markers (ms).
    pub sort_ms: f64,
    /// Median particle-to-grid (ms).
    pub p2g_ms: f64,
    /// Median forces (ms).
    pub forces_ms: f64,
    /// Median pressure solve (ms).
    pub pressure_ms: f64,
    /// Median PCG iterations.
    pub pressure_iterations: f64,
    /// Median grid-to-particle (ms).
    pub g2p_ms: f64,
    /// Median advection (ms).
    pub advect_ms: f64,
}

/// All cases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// Threads the machine offers.
    pub available_threads: usize,
    /// One entry per (scene, thread count).
    pub cases: Vec<BenchCase>,
}

impl BenchReport {
    /// Markdown table of the medians.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from(
            "| case | particles | grid | threads | step ms | sort | P2G | forces | pressure (iters) | G2P | advect |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for c in &self.cases {
            s.push_str(&format!(
                "| {} | {} | {}x{}x{} | {} | **{:.2}** | {:.2} | {:.2} | {:.2} | {:.2} ({:.0}) | {:.2} | {:.2} |\n",
                c.name,
                c.particles,
                c.dims[0],
                c.dims[1],
                c.dims[2],
                c.threads,
                c.step_ms,
                c.sort_ms,
                c.p2g_ms,
                c.forces_ms,
                c.pressure_ms,
                c.pressure_iterations,
                c.g2p_ms,
                c.advect_ms
            ));
        }
        s
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs one dam-break case in the current rayon pool.
pub fn bench_case(
    name: &str,
    scene: &DamBreak,
    dt: f32,
    warmup: usize,
    steps: usize,
    threads: usize,
) -> Result<BenchCase> {
    let mut sc = scene.clone();
    sc.params.max_substeps = 1;
    let mut sim = sc.build()?;
    let particles = sim.particles().len();
    for _ in 0..warmup {
        sim.step(dt)?;
    }
    let mut cols: [Vec<f64>; 9] = Default::default();
    for _ in 0..steps {
        let s = *sim.step(dt)?;
        let t = s.timings;
        for (c, v) in cols.iter_mut().zip([
            t.total,
            t.spawn,
            t.sort,
            t.p2g,
            t.forces,
            t.pressure,
            s.pressure_iterations as f64,
            t.g2p,
            t.advect,
        ]) {
            c.push(v);
        }
    }
    let [mut a, mut b, mut c, mut d, mut e, mut f, mut g, mut h, mut i] = cols;
    Ok(BenchCase {
        name: name.to_string(),
        particles,
        dims: sc.dims,
        threads,
        steps,
        dt,
        step_ms: median(&mut a),
        spawn_ms: median(&mut b),
        sort_ms: median(&mut c),
        p2g_ms: median(&mut d),
        forces_ms: median(&mut e),
        pressure_ms: median(&mut f),
        pressure_iterations: median(&mut g),
        g2p_ms: median(&mut h),
        advect_ms: median(&mut i),
    })
}

/// Measures the water dam break at 16384 particles on 64x32x8 (and, with
/// `config.large`, 131072 on 128x64x16) for each thread count, returning
/// per-stage medians. Each case runs inside its own rayon pool.
pub fn bench_report(config: &BenchConfig) -> Result<BenchReport> {
    if config.steps == 0 {
        return Err(FlipError::InvalidParameter {
            name: "steps",
            reason: "need at least 1 measured step".into(),
        });
    }
    if config.threads.is_empty() || config.threads.contains(&0) {
        return Err(FlipError::InvalidParameter {
            name: "threads",
            reason: format!("need thread counts >= 1, got {:?}", config.threads),
        });
    }
    let mut scenes = vec![("dam16k", DamBreak::lbp2(), 0.002f32)];
    if config.large {
        scenes.push(("dam131k", DamBreak::large(), 0.001));
    }
    let mut cases = Vec::new();
    for (name, scene, dt) in &scenes {
        for &t in &config.threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| FlipError::ThreadPool(e.to_string()))?;
            let c = pool
                .install(|| bench_case(name, scene, *dt, config.warmup_steps, config.steps, t))?;
            cases.push(c);
        }
    }
    Ok(BenchReport {
        available_threads: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        cases,
    })
}
