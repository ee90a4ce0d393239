//! FLIP collision from the voxlight scene, built on the CPU (no GPU): the
//! diorama's objects become solid cells where the voxelizer would fill the
//! world voxel grid, and water poured onto it never ends inside them.

use voxlight::fluid::{scene_pour, solid_scene};
use voxlight::scene::Scene;
use voxlight_flip::{GridFrame, Sim};

/// World-space corners of cell (i, j, k).
fn cell_box(f: &GridFrame, i: usize, j: usize, k: usize) -> ([f32; 3], [f32; 3]) {
    (
        f.to_world([i as f32, j as f32, k as f32]),
        f.to_world([i as f32 + 1.0, j as f32 + 1.0, k as f32 + 1.0]),
    )
}

#[test]
fn diorama_solids_cover_its_boxes_and_nothing_far_from_its_objects() {
    let scene = Scene::builtin("diorama").unwrap();
    let sim = scene_pour(&scene).unwrap();
    let (f, solid) = (*sim.frame(), sim.solid());
    let mesh = scene.mesh().unwrap();
    // every object's region: its bounds, deepened along -z by its thickness
    // (the fill runs back from the front surface)
    let regions: Vec<([f32; 3], [f32; 3])> = mesh
        .object_bounds
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let t = scene.object_thickness(i).unwrap();
            let mut lo = b.min.to_array();
            lo[2] -= t;
            (lo, b.max.to_array())
        })
        .collect();
    // unrotated boxes: cells entirely inside must be solid
    let boxes: Vec<([f32; 3], [f32; 3])> = scene
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| {
            matches!(o.shape, voxlight::scene::Shape::Box { .. })
                && o.transform.rotation == [0.0; 3]
        })
        .map(|(i, _)| {
            (
                mesh.object_bounds[i].min.to_array(),
                mesh.object_bounds[i].max.to_array(),
            )
        })
        .collect();
    let d = f.dims;
    let (mut inside, mut far, mut solid_cells) = (0, 0, 0);
    for k in 0..d[2] {
        for j in 0..d[1] {
            for i in 0..d[0] {
                let (lo, hi) = cell_box(&f, i, j, k);
                let s = solid.get(i, j, k);
                solid_cells += s as usize;
                if boxes
                    .iter()
                    .any(|(a, b)| (0..3).all(|x| lo[x] >= a[x] && hi[x] <= b[x]))
                {
                    inside += 1;
                    assert!(s, "cell ({i}, {j}, {k}) lies inside a box but is not solid");
                }
                let touches = regions
                    .iter()
                    .any(|(a, b)| (0..3).all(|x| hi[x] > a[x] && lo[x] < b[x]));
                if !touches {
                    far += 1;
                    assert!(!s, "cell ({i}, {j}, {k}) touches no object but is solid");
                }
            }
        }
    }
    println!(
        "{} cells: {solid_cells} solid, {inside} inside a box (all solid), {far} away from every object (all empty)",
        d.iter().product::<usize>()
    );
    assert!(
        inside >= d[0] * d[2],
        "the floor alone fills a row: {inside}"
    );
    assert!(far > 1000, "{far}");
    // the same scene rasterised directly agrees with what the sim uses
    let direct = solid_scene(&scene).unwrap().rasterize(&f).unwrap();
    assert_eq!(&direct, solid);
}

/// The sort at the end of every substep removes a particle found in a solid cell,
/// so the removal count, not the particles left, tells whether one got in.
fn assert_outside_solids(sim: &Sim) {
    let s = sim.last_step();
    assert_eq!(
        s.removed.in_solid, 0,
        "{} particles ended a substep in a solid (and were removed)",
        s.removed.in_solid
    );
    if let Some((i, g)) = sim.misplaced_particle() {
        panic!("particle {i} at grid position {g:?} is outside the grid or in a solid");
    }
}

#[test]
fn water_poured_on_the_diorama_stays_out_of_its_solids() {
    let scene = Scene::builtin("diorama").unwrap();
    let mut sim = scene_pour(&scene).unwrap();
    for _ in 0..90 {
        sim.step(1.0 / 60.0).unwrap();
        assert_outside_solids(&sim);
    }
    let p = sim.particles();
    let lowest = p.py.iter().fold(f32::INFINITY, |m, &y| m.min(y));
    let mean_speed = sim.mean_speed();
    println!(
        "after 1.5 s: {} particles, lowest at y = {lowest:.3} (floor top 0), mean speed {mean_speed:.2}",
        p.len()
    );
    assert!(p.len() > 8000, "{} particles", p.len());
    // the floor (top at y = 0) holds the water up, to within the one cell
    // that downsampling may leave open at its top
    let h = sim.frame().cell_size;
    assert!(
        lowest >= -h,
        "a particle fell through the floor to y = {lowest}"
    );
}
