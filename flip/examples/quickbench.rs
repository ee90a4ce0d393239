fn main() {
    let large = std::env::args().nth(1).is_some();
    let r = voxlight_flip::bench_report(&voxlight_flip::BenchConfig {
        warmup_steps: 40,
        steps: 40,
        large,
        threads: vec![2, 1],
    })
    .unwrap();
    println!("{}", r.to_markdown());
}
