use voxlight_flip::front_position;
use voxlight_flip::scenes::DamBreak;
fn hist(name: &str, d: &[f64]) {
    let inside: Vec<f64> = d.iter().copied().filter(|&x| x > 0.5).collect();
    let mx = inside.iter().cloned().fold(0.0, f64::max);
    let mean = inside.iter().sum::<f64>() / inside.len() as f64;
    let excess: f64 = d.iter().map(|x| (x - 1.0).max(0.0)).sum();
    let total: f64 = d.iter().sum();
    println!(
        "{name}: mean {mean:.4} max {mx:.4} excess/total {:.4}",
        excess / total
    );
}
fn main() {
    let k: f32 = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(0.1);
    let mut sc = DamBreak::seed();
    sc.params.volume_correction = k;
    let mut sim = sc.build().unwrap();
    let v0 = sim.fluid_volume();
    while sim.time() < 0.17 {
        sim.step(1.0 / 480.0).unwrap();
        let (t, z) = sc.front(&sim);
        let a = sc.a();
        let q = |q| front_position(&sim, 0.0, q) / a;
        if (sim.time() * 480.0).round() as i64 % 8 == 0 {
            println!(
                "T {t:.3} Z {z:.3} q99 {:.3} q995 {:.3} max {:.3}",
                q(0.99),
                q(0.995),
                q(1.0)
            );
        }
    }
    for f in 0..600 {
        sim.step(1.0 / 60.0).unwrap();
        if f % 100 == 99 {
            hist(
                &format!("t{:.1} vol {:.4}", sim.time(), sim.fluid_volume() / v0),
                &sim.density_field(),
            );
        }
    }
}
