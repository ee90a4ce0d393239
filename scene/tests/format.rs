//! Details of the RON format: defaults, optional values, error positions.

use voxlight_scene::{Scene, SceneError, Shape};

const MINIMAL: &str =
    "(camera: (position: (0, 1, 5), target: (0, 0, 0)), objects: [(shape: Box(size: (1, 1, 1)))])";

#[test]
fn minimal_scene_gets_defaults() {
    let s = Scene::from_ron(MINIMAL, None).expect("valid");
    assert_eq!(s.camera.fov, 45.0);
    assert_eq!(s.camera.up, [0.0, 1.0, 0.0]);
    assert_eq!(s.sky.colour, [0.45, 0.55, 0.7]);
    assert_eq!(s.sky.intensity, 0.15);
    assert!(s.sun.is_none() && s.lights.is_empty());
    assert_eq!(s.fog_density, 0.0);
    assert_eq!(s.volume.max_extent, [48.0, 27.0, 12.0]);
    assert_eq!(s.volume.padding, 1.0);
    assert!(s.volume.snap);
    let o = &s.objects[0];
    assert_eq!(o.material.albedo, [0.8, 0.8, 0.8]);
    assert_eq!(o.material.specular, 0.2);
    assert_eq!(o.material.alpha, 1.0);
    assert_eq!(o.transform.scale, [1.0; 3]);
    assert_eq!(o.thickness, None);
    assert!((o.thickness() - 1.0).abs() < 1e-6);
    assert_eq!(Scene::from_ron(&s.to_ron(), None).expect("round trip"), s);
}

#[test]
fn optional_values_with_and_without_some() {
    let src = r#"(
        camera: (position: (0, 1, 5), target: (0, 0, 0)),
        sun: (direction: (1, -1, 0), colour: (1, 0.9, 0.8), intensity: 2),
        objects: [
            (name: "a", shape: Quad(size: (1, 1)), thickness: 0.5),
            (name: Some("b"), shape: Sphere(radius: 1), thickness: Some(0.75)),
        ],
    )"#;
    let s = Scene::from_ron(src, None).expect("valid");
    assert_eq!(s.sun.map(|s| s.intensity), Some(2.0));
    assert_eq!(s.objects[0].thickness, Some(0.5));
    assert_eq!(s.objects[1].thickness, Some(0.75));
    assert_eq!(s.objects[1].name.as_deref(), Some("b"));
    assert!(matches!(s.objects[1].shape, Shape::Sphere { radius } if radius == 1.0));
    let text = s.to_ron();
    assert_eq!(Scene::from_ron(&text, None).expect("round trip"), s);
}

#[test]
fn syntax_errors_carry_positions() {
    let e = Scene::from_ron("(\n  camera: (position: (0, 1, 5), target: (0, 0, 0)),\n  objects: [(shape: Box(size: (1, 1 1)))],\n)", None)
        .unwrap_err();
    match &e {
        SceneError::Syntax { line, column, .. } => {
            assert_eq!(*line, 3);
            assert!(*column > 1);
        }
        other => panic!("expected a syntax error, got {other:?}"),
    }
    assert!(e.to_string().starts_with("scene syntax error at 3:"), "{e}");
}

#[test]
fn programmatic_edits_are_revalidated() {
    let mut s = Scene::from_ron(MINIMAL, None).expect("valid");
    s.camera.target = s.camera.position;
    let e = s.validate().unwrap_err();
    assert!(
        matches!(&e, SceneError::Invalid { field, reason } if field == "camera.target" && reason.contains("position")),
        "{e}"
    );
    s.camera.target = [0.0; 3];
    s.objects[0].transform.translation[2] = f32::NAN;
    let e = s.validate().unwrap_err().to_string();
    assert_eq!(
        e,
        "invalid scene: objects[0].transform.translation: must be finite (component z is NaN)"
    );
}

#[test]
fn garbage_input_never_panics() {
    let inputs = [
        "",
        "(",
        ")",
        "[]",
        "(camera: 5)",
        "(camera: (position: (0, 0), target: (0, 0, 0)), objects: [])",
        "(camera: (position: (0, 0, 1), target: (0, 0, 0)), objects: [(shape: Mesh(path: \"\"))])",
        "(camera: (position: (0, 0, 1), target: (0, 0, 0)), objects: [(shape: Box(size: (1e39, 1, 1)))])",
        "\u{feff}(camera: (position: (0, 0, 1), target: (0, 0, 0)), objects: [])",
        "(camera: (position: (0, 0, 1), target: (0, 0, 0)), objects: [(shape: Box(size: (1, 1, 1)), transform: (rotation: (1e30, 0, 0)))])",
    ];
    // what each must name: a field, or (for the last, a valid if odd rotation) nothing
    let expect = [
        Some("Expected opening `(`"),
        Some("Unexpected end of RON"),
        Some("Expected opening `(`"),
        Some("Expected opening `(`"),
        Some("camera"),
        Some("camera.position"),
        Some("objects[0].shape.path"),
        Some("objects[0].shape.size"),
        Some("objects"),
        None,
    ];
    for (src, want) in inputs.iter().zip(expect) {
        let r = std::panic::catch_unwind(|| {
            Scene::from_ron(src, None).map(|s| s.mesh().map(|m| m.triangle_count()))
        });
        let r = r.unwrap_or_else(|_| panic!("panicked on {src:?}"));
        println!("{src:?} -> {r:?}");
        match (r, want) {
            (Err(e), Some(w)) => assert!(format!("{e:?} {e}").contains(w), "{src:?}: {e}"),
            (Ok(Ok(n)), None) => assert_eq!(n, 12, "{src:?}"),
            (r, w) => panic!("{src:?}: got {r:?}, wanted an error naming {w:?}"),
        }
    }
}

#[test]
fn to_ron_is_readable() {
    let text = Scene::builtin("single_box").expect("parses").to_ron();
    println!("{text}");
    assert!(text.contains("Box("));
    assert!(
        !text.contains("Some("),
        "implicit_some keeps optional values plain"
    );
}

#[cfg(unix)]
#[test]
fn an_endless_file_is_refused_not_read_until_memory_runs_out() {
    let e = Scene::load(std::path::Path::new("/dev/zero")).unwrap_err();
    assert!(e.to_string().contains("larger than 64 MiB"), "{e}");
}

#[test]
fn a_file_past_the_limit_is_too_large_even_where_the_cut_splits_a_character() {
    // 64 MiB of spaces, then a two-byte "é": the reader stops one byte past the
    // limit, inside that character
    let path = std::env::temp_dir().join(format!("voxlight-scene-utf8-{}.ron", std::process::id()));
    let mut text = vec![b' '; voxlight_scene::MAX_SCENE_BYTES as usize];
    text.extend_from_slice("é".as_bytes());
    text.extend_from_slice(b" ()");
    std::fs::write(&path, &text).unwrap();
    let e = Scene::load(&path).unwrap_err();
    let _ = std::fs::remove_file(&path);
    assert!(e.to_string().contains("larger than 64 MiB"), "{e}");
}

#[test]
fn light_falloff_curves_read_evaluate_and_round_trip() {
    use voxlight_scene::Falloff;
    let src = r#"(
        camera: (position: (0, 1, 5), target: (0, 0, 0)),
        lights: [
            (position: (0, 2, 0), radius: 4),
            (position: (1, 2, 0), radius: 4, falloff: Smooth),
            (position: (2, 2, 0), radius: 4, falloff: Curve([1.0, 0.25, 0.5])),
        ],
        objects: [(shape: Box(size: (1, 1, 1)))],
    )"#;
    let s = Scene::from_ron(src, None).expect("valid");
    assert_eq!(s.lights[0].falloff, Falloff::Linear, "the default");
    assert_eq!(s.lights[1].falloff, Falloff::Smooth);
    assert_eq!(Scene::from_ron(&s.to_ron(), None).expect("round trip"), s);
    // d = 0, 1, 2, 3, 4, 5 of radius 4: x = d / 4
    let at = |l: usize| -> Vec<f32> { (0..6).map(|d| s.lights[l].falloff(d as f32)).collect() };
    assert_eq!(at(0), [1.0, 0.75, 0.5, 0.25, 0.0, 0.0]);
    // (1 - x^2)^2: (15/16)^2, (3/4)^2, (7/16)^2
    assert_eq!(at(1), [1.0, 0.878_906_25, 0.5625, 0.191_406_25, 0.0, 0.0]);
    // knots at x = 0, 0.5, 1: straight lines between, 0 from the radius on
    // even though the last knot is 0.5
    assert_eq!(at(2), [1.0, 0.625, 0.25, 0.375, 0.0, 0.0]);
    // a knot exactly: x = 0.5 is knot 1
    assert_eq!(Falloff::Curve(vec![0.0, 0.7, 0.0]).eval(0.5), 0.7);
    assert_eq!(Falloff::Linear.eval(f32::NAN), 0.0);
}

/// A moving object's placement over the exposure: its translation moves by `velocity
/// * t`; its spin turns it about world axes through its translation, after its own
/// rotation; `at_instant` stands the scene still there; the RON fields round-trip.
#[test]
fn moving_and_spinning_objects_are_placed_at_an_instant() {
    let s = Scene::from_ron(
        r#"(
        camera: (position: (0, 0, 10), target: (0, 0, 0), shutter: 0.5),
        objects: [
            (shape: Box(size: (1, 1, 1)), transform: (translation: (1, 2, 3), rotation: (90, 0, 0)),
             velocity: (2, 0, 0), spin: (0, 0, 90)),
        ],
    )"#,
        None,
    )
    .unwrap();
    assert!(s.has_motion() && s.has_moving_objects());
    let o = &s.objects[0];
    let tr = o.transform_at(1.0);
    assert_eq!(tr.translation, [3.0, 2.0, 3.0]);
    // local +Y: turned to +Z by the object's own rotation (90 about X), then about
    // world Z by the spin (which leaves +Z alone); local +Z: to -Y, then to +X
    let m = tr.rotation_matrix();
    let y = m * glam::Vec3::Y;
    let z = m * glam::Vec3::Z;
    assert!((y - glam::Vec3::Z).length() < 1e-5, "{y}");
    assert!((z - glam::Vec3::X).length() < 1e-5, "{z}");
    // the still scene at that instant
    let still = s.at_instant(1.0);
    assert!(!still.has_motion());
    assert_eq!(still.objects[0].transform, tr);
    // no motion at t = 0
    assert_eq!(o.transform_at(0.0), o.transform);
    let back = Scene::from_ron(&s.to_ron(), None).unwrap();
    assert_eq!(back.objects[0].spin, [0.0, 0.0, 90.0]);
    assert_eq!(back.objects[0].velocity, [2.0, 0.0, 0.0]);
}
