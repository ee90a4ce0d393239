fn main() {
    let mut sc = voxlight_flip::scenes::DamBreak::seed();
    sc.params.max_substeps = 1;
    let mut sim = sc.build().unwrap();
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(12);
    for _ in 0..n {
        sim.step(0.002).unwrap();
    }
}
