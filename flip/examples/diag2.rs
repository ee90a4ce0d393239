use voxlight_flip::front_position;
use voxlight_flip::scenes::DamBreak;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let res: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(12);
    let blend: f32 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(0.95);
    let mut sc = DamBreak::seed();
    sc.column_cells = res;
    sc.dims = [res * 16 / 3, res * 8 / 3, 8];
    sc.cell_size = 0.06 / res as f32;
    sc.lattice = [res * 8 / 3, res * 16 / 3, 8];
    sc.params.flip_blend = blend;
    sc.params.max_particles = 1 << 20;
    let mut sim = sc.build().unwrap();
    println!("dims {:?} n {}", sc.dims, sim.particles().len());
    while sim.time() < 0.17 {
        sim.step(1.0 / 480.0).unwrap();
        let (t, z) = sc.front(&sim);
        let a = sc.a();
        let q = |q| front_position(&sim, 0.0, q) / a;
        if (sim.time() * 480.0).round() as i64 % 8 == 0 {
            println!("T {t:.3} Z {z:.3} q99 {:.3} max {:.3}", q(0.99), q(1.0));
        }
    }
}
