//! GPU tests: a single box of known size voxelizes to the coverage the fragment formula
//! gives on the CPU, and a box thinner than a slice adds up to its own thickness at any
//! depth (a property the formula must have, not a copy of it).

use voxlight_graph::{texel::decode_f16, Gpu, Graph};
use voxlight_scene::Scene;
use voxlight_voxel::{
    coverage_cpu, coverage_cpu_facing, slots::COVERAGE_MRT, Placement, SceneNode, VoxelizeNode,
};

#[test]
fn single_box_coverage_matches_cpu_formula() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::builtin("single_box").expect("built-in");
    check_box(&gpu, &scene, [0.0, 0.0, 0.0], 1.0);
}

#[test]
fn off_centre_box_lands_where_texture_coordinates_say() {
    // a second, tiny box far away makes the volume asymmetric, so a flip in x or y
    // of the render target against the texture convention would show
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut scene = Scene::builtin("single_box").expect("built-in");
    scene.objects[0].transform.translation = [1.5, 0.8, 0.0];
    let mut far = scene.objects[0].clone();
    far.transform.translation = [-6.0, -3.0, 0.0];
    far.transform.scale = [0.05, 0.05, 1.0];
    scene.objects.push(far);
    check_box(&gpu, &scene, [1.5, 0.8, 0.0], 1.0);
}

/// Voxelizes `scene` at `w x h`: the 4 RGBA targets (16 slices) and the placement.
fn voxelize(gpu: &Gpu, scene: &Scene, w: u32, h: u32) -> (Vec<f32>, Placement) {
    let mut g = Graph::new();
    g.add(SceneNode::new(scene, 16.0 / 9.0).expect("tessellates"))
        .unwrap();
    g.add(VoxelizeNode::new(scene)).unwrap();
    g.set_param("voxelize.width", &w.to_string()).unwrap();
    g.set_param("voxelize.height", &h.to_string()).unwrap();
    let placement = VoxelizeNode::new(scene)
        .with_params(serde_json::from_value(g.params()["voxelize"].clone()).unwrap())
        .unwrap()
        .placement();
    let mut cg = g
        .compile(gpu, &[COVERAGE_MRT.name()])
        .unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();
    let mrt = decode_f16(&cg.read_texture(gpu, COVERAGE_MRT, 0).unwrap());
    (mrt, placement)
}

/// The coverage pixels whose centres lie inside `[-half, half]` in world x and y,
/// a pixel clear of that square's edge.
fn pixels_within(placement: &Placement, w: u32, h: u32, half: f32) -> Vec<(u32, u32)> {
    let px = placement.extent.x / w as f32;
    let py = placement.extent.y / h as f32;
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let wx = placement.origin.x + (x as f32 + 0.5) * px;
            let wy = placement.origin.y + (y as f32 + 0.5) * py;
            wx.abs() <= half - px && wy.abs() <= half - py
        })
        .collect()
}

/// Slice `k` of pixel (x, y) in the MRT read-back.
fn slice(mrt: &[f32], w: u32, h: u32, x: u32, y: u32, k: usize) -> f32 {
    mrt[(((k / 4) * h as usize + y as usize) * w as usize + x as usize) * 4 + k % 4]
}

#[test]
fn a_box_thinner_than_a_slice_adds_up_to_its_thickness_at_any_depth() {
    // The slices' coverage of a pixel, summed, is the object's thickness in slice
    // units wherever its interval falls between slice centres; no slice holds more
    // than that thickness. A box 0.04 deep (about a quarter of a slice here) at five
    // depths a fraction of a slice apart.
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (w, h) = (64u32, 36u32);
    let mut worst_sum = 0.0f32;
    let mut worst_slice = 0.0f32;
    for dz in [0.0f32, 0.03, 0.07, 0.11, 0.15] {
        let mut scene = Scene::builtin("single_box").expect("built-in");
        scene.objects[0].transform.scale = [1.0, 1.0, 0.02];
        scene.objects[0].transform.translation = [0.0, 0.0, dz];
        let thickness = scene.objects[0].thickness();
        assert!((thickness - 0.04).abs() < 1e-5, "thickness {thickness}");
        let (mrt, placement) = voxelize(&gpu, &scene, w, h);
        let want = thickness * 16.0 / placement.extent.z;
        assert!(want < 0.5, "the box is {want} slices deep");
        let mut checked = 0;
        for (x, y) in pixels_within(&placement, w, h, 1.0) {
            let s: Vec<f32> = (0..16).map(|k| slice(&mrt, w, h, x, y, k)).collect();
            let sum: f32 = s.iter().sum();
            worst_sum = worst_sum.max((sum - want).abs() / want);
            let most = s.iter().cloned().fold(0.0, f32::max);
            worst_slice = worst_slice.max(most - want);
            checked += 1;
        }
        assert!(checked > 100, "{checked} pixels");
    }
    println!(
        "thin box: worst relative error of the slice sum {worst_sum:.2e}, \
         largest slice above the thickness by {worst_slice:.2e}"
    );
    // fp16 targets
    assert!(worst_sum < 5e-3, "slice sum off by {worst_sum}");
    assert!(
        worst_slice < 2e-3,
        "a slice holds {worst_slice} more than the thickness"
    );
}

fn check_box(gpu: &Gpu, scene: &Scene, centre: [f32; 3], half: f32) {
    let (w, h) = (64u32, 36u32);
    let (mrt, placement) = voxelize(gpu, scene, w, h);

    // the box spans centre +- half; its front face is z = centre + half, thickness its depth
    let thickness = scene.objects[0].thickness();
    assert!(
        (thickness - 2.0 * half).abs() < 1e-5,
        "thickness {thickness}"
    );
    let expect_inside = coverage_cpu(centre[2] + half, thickness, 1.0, &placement);
    let px = placement.extent.x / w as f32;
    let py = placement.extent.y / h as f32;
    let (mut max_err, mut checked_in, mut checked_out) = (0.0f32, 0, 0);
    for y in 0..h {
        for x in 0..w {
            let wx = placement.origin.x + (x as f32 + 0.5) * px;
            let wy = placement.origin.y + (y as f32 + 0.5) * py;
            // skip pixels whose centre lies within half a pixel of the box's outline
            let (dx, dy) = ((wx - centre[0]).abs(), (wy - centre[1]).abs());
            let edge = (dx - half).abs() < px || (dy - half).abs() < py || (wx + 6.0).abs() < 1.0;
            if edge {
                continue;
            }
            let inside = dx < half && dy < half;
            // row 0 is the volume's min y, as the texture coordinate
            let row = y;
            for (k, &e) in expect_inside.iter().enumerate() {
                let got = slice(&mrt, w, h, x, row, k);
                let want = if inside { e } else { 0.0 };
                max_err = max_err.max((got - want).abs());
            }
            if inside {
                checked_in += 1;
            } else {
                checked_out += 1;
            }
        }
    }
    println!(
        "max |gpu - cpu| = {max_err:.5} over {checked_in} inside and {checked_out} outside pixels"
    );
    println!("expected slices inside: {expect_inside:?}");
    assert!(
        checked_in > 40 && checked_out > 100,
        "{checked_in} inside, {checked_out} outside"
    );
    // fp16 targets: 1e-3 relative; one blend of one fragment per pixel
    assert!(max_err < 2e-3, "max error {max_err}");
    // slices wholly inside the box are fully covered, those outside empty
    let full = expect_inside.iter().filter(|&&c| c > 0.999).count();
    let empty = expect_inside.iter().filter(|&&c| c == 0.0).count();
    assert!(full >= 4 && empty >= 4, "{expect_inside:?}");
}

#[test]
fn a_refused_size_change_after_compiling_keeps_the_old_size() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::builtin("single_box").expect("built-in");
    let mut g = Graph::new();
    g.add(SceneNode::new(&scene, 16.0 / 9.0).expect("tessellates"))
        .unwrap();
    g.add(VoxelizeNode::new(&scene)).unwrap();
    g.set_param("voxelize.width", "32").unwrap();
    g.set_param("voxelize.height", "16").unwrap();
    let mut cg = g
        .compile(&gpu, &[COVERAGE_MRT.name()])
        .unwrap_or_else(|e| panic!("{e}"));
    let e = cg.set_param("voxelize.width", "64").unwrap_err();
    assert!(e.to_string().contains("voxelize.width"), "{e}");
    assert_eq!(
        cg.params()["voxelize"]["width"],
        32,
        "the refused value stuck"
    );
    // a change that keeps the resources still applies
    cg.set_param("voxelize.anchor_shift", "[0.5, 0.0, 0.0]")
        .unwrap();
    assert_eq!(cg.params()["voxelize"]["anchor_shift"][0], 0.5);
    cg.run(&gpu).unwrap();
}

#[test]
fn a_quad_turned_away_still_fills_its_thickness_behind_it() {
    // A quad is single-sided and open: facing the voxelizing camera (+z) it fills
    // [z - t, z]; turned half a turn about y (facing -z) it must fill [z, z + t]
    // rather than vanish, or a wall turned away casts no shadow. A box behind it
    // and one in front set the volume's depth.
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (w, h) = (64u32, 36u32);
    let mut worst = 0.0f32;
    for turned in [false, true] {
        let mut scene = Scene::builtin("single_box").expect("built-in");
        let mut quad =
            voxlight_scene::Object::new(voxlight_scene::Shape::Quad { size: [1.2, 1.2] });
        quad.transform.translation = [0.0, 0.0, 0.3];
        if turned {
            quad.transform.rotation = [0.0, 180.0, 0.0];
        }
        // the box far off to the side keeps the volume's extent
        scene.objects[0].transform.translation = [3.0, 0.0, 0.0];
        let mut front = scene.objects[0].clone();
        front.transform.translation = [3.0, 0.0, 1.5];
        scene.objects.push(front);
        scene.objects.push(quad);
        let t = scene.object_thickness(2).unwrap();
        let (mrt, placement) = voxelize(&gpu, &scene, w, h);
        let want = coverage_cpu_facing(0.3, t, 1.0, &placement, !turned);
        assert!(want.iter().sum::<f32>() > 0.5, "{want:?}");
        let mut checked = 0;
        for (x, y) in pixels_within(&placement, w, h, 0.6) {
            for (k, want) in want.iter().enumerate() {
                let got = slice(&mrt, w, h, x, y, k);
                worst = worst.max((got - want).abs());
                assert!(
                    (got - want).abs() < 2e-3,
                    "turned {turned}, pixel ({x}, {y}) slice {k}: {got} vs {want}"
                );
            }
            checked += 1;
        }
        assert!(checked > 20, "{checked} pixels");
    }
    println!("quad, either side towards the voxelizing camera: worst slice error {worst:.2e}");
}
