//! Built-in scenes parse, validate, round-trip and have the promised content.

use voxlight_scene::{builtin_names, Scene, SceneError, Shape, BUILTIN};

#[test]
fn every_builtin_parses_and_validates() {
    assert_eq!(
        builtin_names(),
        ["diorama", "cornell", "single_box", "slab", "fog", "glass"]
    );
    for (name, _) in BUILTIN {
        let scene = Scene::builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        scene.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        let mesh = scene.mesh().unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(mesh.object_bounds.len(), scene.objects.len());
        assert!(mesh.triangle_count() > 0);
        assert!(mesh
            .indices
            .iter()
            .all(|&i| (i as usize) < mesh.vertices.len()));
        // Everything fits in the volume's maximum extent (with padding).
        let ext = scene.bounds().extent() + 2.0 * scene.volume.padding;
        for (axis, (e, max)) in ext
            .to_array()
            .iter()
            .zip(scene.volume.max_extent)
            .enumerate()
        {
            assert!(*e <= max, "{name}: axis {axis}: {e} > {max}");
        }
        // Every resolved thickness is positive.
        for i in 0..scene.objects.len() {
            let t = scene.object_thickness(i).unwrap_or(0.0);
            assert!(t > 0.0, "{name}: objects[{i}] thickness {t}");
        }
    }
}

#[test]
fn every_builtin_round_trips_through_to_ron() {
    for (name, _) in BUILTIN {
        let scene = Scene::builtin(name).expect("built-in parses");
        let text = scene.to_ron();
        let back = Scene::from_ron(&text, None)
            .unwrap_or_else(|e| panic!("{name}: {e}\n--- to_ron output ---\n{text}"));
        assert_eq!(back, scene, "{name} changed in the round trip");
        // And the output is stable.
        assert_eq!(back.to_ron(), text);
    }
}

#[test]
fn diorama_has_the_promised_content() {
    let s = Scene::builtin("diorama").expect("diorama parses");
    assert!(s.lights.len() >= 8, "only {} lights", s.lights.len());
    assert!(s.sun.is_none());
    assert_eq!(s.camera.fov, 40.0);
    assert_eq!(s.camera.position, [0.0, 5.0, 22.0]);
    let has = |kind: &str| s.objects.iter().any(|o| o.shape.kind() == kind);
    assert!(has("Box") && has("Sphere") && has("Cylinder"));
    assert!(
        s.objects.iter().all(|o| o.name.is_some()),
        "every object is named"
    );
    let boxes = s
        .objects
        .iter()
        .filter(|o| matches!(o.shape, Shape::Box { .. }));
    assert!(boxes.count() >= 6);
    // Distinct light colours.
    let mut colours: Vec<_> = s.lights.iter().map(|l| format!("{:?}", l.colour)).collect();
    colours.sort();
    colours.dedup();
    assert!(colours.len() >= 8);
    assert!(s.lights.iter().all(|l| (5.0..=10.0).contains(&l.radius)));
    // Roughly 24 x 12 x 6.
    let e = s.bounds().extent();
    assert!((22.0..=26.0).contains(&e.x), "{e}");
    assert!((11.0..=14.0).contains(&e.y), "{e}");
    assert!((5.0..=8.0).contains(&e.z), "{e}");
    // No light sits inside an object.
    let mesh = s.mesh().expect("mesh");
    for (i, l) in s.lights.iter().enumerate() {
        let p = glam::Vec3::from(l.position);
        for (j, b) in mesh.object_bounds.iter().enumerate() {
            assert!(!b.contains(p), "light {i} inside object {j}");
        }
    }
}

#[test]
fn single_box_bounds_are_the_unit_cube() {
    let s = Scene::builtin("single_box").expect("parses");
    let b = s.bounds();
    assert_eq!(b.min, glam::Vec3::splat(-1.0));
    assert_eq!(b.max, glam::Vec3::splat(1.0));
    assert_eq!(s.objects.len(), 1);
    assert_eq!(s.lights.len(), 1);
}

#[test]
fn slab_shadows_positive_x() {
    let s = Scene::builtin("slab").expect("parses");
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.lights[0].position[0], -3.0);
    let mesh = s.mesh().expect("mesh");
    let slab = mesh.object_bounds[1];
    assert!(slab.min.x < 0.0 && slab.max.x > 0.0 && slab.extent().x <= 0.5 + 1e-5);
    assert!(slab.extent().y >= 6.0 - 1e-5 && slab.extent().z >= 6.0 - 1e-5);
}

#[test]
fn cornell_has_coloured_side_walls_and_turned_blocks() {
    let s = Scene::builtin("cornell").expect("parses");
    assert_eq!(s.lights.len(), 1);
    let by_name = |n: &str| {
        s.objects
            .iter()
            .find(|o| o.name.as_deref() == Some(n))
            .unwrap_or_else(|| panic!("no object {n}"))
    };
    let left = by_name("left_wall").material.albedo;
    let right = by_name("right_wall").material.albedo;
    assert!(left[0] > left[1] && right[1] > right[0]);
    for n in ["tall_block", "short_block"] {
        let r = by_name(n).transform.rotation[1].abs();
        assert!((15.0..=20.0).contains(&r), "{n} rotated {r}");
    }
}

#[test]
fn unknown_builtin_lists_the_names() {
    let e = Scene::builtin("nope").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SceneError::UnknownBuiltin { .. }));
    for n in builtin_names() {
        assert!(msg.contains(n), "{msg}");
    }
}

#[test]
fn open_takes_names_and_paths() {
    assert_eq!(
        Scene::open("cornell").expect("builtin"),
        Scene::builtin("cornell").expect("builtin")
    );
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/slab.ron");
    let from_file = Scene::open(path).expect("path");
    assert_eq!(from_file, Scene::builtin("slab").expect("builtin"));
    assert!(matches!(
        Scene::open("no_such_scene"),
        Err(SceneError::UnknownBuiltin { .. })
    ));
    assert!(matches!(
        Scene::open("missing/file.ron"),
        Err(SceneError::Io { .. })
    ));
}
