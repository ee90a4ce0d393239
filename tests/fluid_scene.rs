//! FLIP collision from the voxlight scene, built on the CPU (no GPU): the
//! diorama's objects become solid cells where the voxelizer would fill the
//! world voxel grid, and water poured onto it never ends inside them.

use voxlight::fluid::scene_pour;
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
    // enough cells lie wholly inside the boxes for the check to mean something
    // (measured 80: the crates and the wall; the floor is thinner than a cell)
    assert!(inside >= 50, "only {inside} cells lie inside a box");
    assert!(far > 1000, "{far}");
    // the floor, thinner than a cell, is still solid under the whole scene: every
    // column at the floor's height holds a solid cell
    let floor_row = f.to_grid([0.0, -0.5 * f.cell_size, 0.0])[1] as usize;
    let over_floor: Vec<(usize, usize)> = (0..d[0])
        .flat_map(|i| (0..d[2]).map(move |k| (i, k)))
        .filter(|&(i, k)| {
            let (lo, hi) = cell_box(&f, i, floor_row, k);
            regions.first().is_some_and(|(a, b)| {
                (lo[0] >= a[0] && hi[0] <= b[0]) && (lo[2] >= a[2] && hi[2] <= b[2])
            })
        })
        .collect();
    assert!(
        over_floor.len() >= d[0] * d[2] / 2,
        "{} floor columns",
        over_floor.len()
    );
    let open: Vec<&(usize, usize)> = over_floor
        .iter()
        .filter(|&&(i, k)| !(floor_row.saturating_sub(1)..=floor_row).any(|j| solid.get(i, j, k)))
        .collect();
    assert!(
        open.is_empty(),
        "floor columns with no solid cell: {open:?}"
    );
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

#[test]
fn water_pours_onto_every_built_in_scene() {
    // the water starts in open air above each scene: none of it is refused for
    // starting inside a solid (a grid fitted to `single_box` alone was all box)
    for name in voxlight::scene::builtin_names() {
        let scene = Scene::builtin(name).unwrap();
        let mut sim = scene_pour(&scene).unwrap();
        for _ in 0..10 {
            sim.step(1.0 / 60.0).unwrap();
            assert_outside_solids(&sim);
        }
        let n = sim.particles().len();
        println!("{name}: {n} particles after 10 frames");
        // 8192 per second for 1/6 s, less what the cap or the grid's edge takes
        assert!(n > 1000, "{name}: only {n} particles poured");
    }
}

/// `with_fluids` hands the water to the `gloop` node and the sprites to the
/// `particles` node, both to the particles' shadows, and settings applied after it
/// keep them.
#[test]
fn with_fluids_gives_each_node_its_particles() {
    use voxlight::lightvol::Sprite;
    let scene = voxlight::scene::Scene::builtin("diorama").unwrap();
    let mut g = voxlight::standard_graph(&scene, 64, 36).unwrap();
    let drop = |x: f32| Sprite {
        position: [x, 2.0, 0.0],
        radius: 0.2,
        albedo: [0.2, 0.4, 0.9],
        alpha: 0.5,
        ..Default::default()
    };
    voxlight::with_fluids(&mut g, &scene, vec![drop(0.0), drop(0.3)], vec![drop(1.0)]).unwrap();
    voxlight::apply_settings(&mut g, &["gloop.threshold=0.4".to_string()]).unwrap();
    let technique = |label: &str| g.node(label).unwrap().technique().to_string();
    assert!(
        technique("gloop").starts_with("splatted normals"),
        "{}",
        technique("gloop")
    );
    assert!(
        technique("particles").starts_with("lit sprites"),
        "{}",
        technique("particles")
    );
    assert!(
        !technique("particle_volume").contains("no particles"),
        "{}",
        technique("particle_volume")
    );
    // no water: the gloop node copies
    voxlight::with_particles(&mut g, &scene, vec![drop(1.0)]).unwrap();
    assert_eq!(g.node("gloop").unwrap().technique(), "no water, a copy");
}
