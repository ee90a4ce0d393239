//! Tessellation: triangle counts, winding, normals, transforms and OBJ input.

use std::path::PathBuf;

use glam::Vec3;
use voxlight_scene::{Mesh, Object, Scene, SceneError, Shape, Transform};

fn scene_with(objects: Vec<Object>) -> Scene {
    let scene = Scene {
        objects,
        base_dir: Some(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data")),
        ..Default::default()
    };
    scene.validate().expect("test scene is valid");
    scene
}

fn mesh_of(shape: Shape, transform: Transform) -> Mesh {
    let mut o = Object::new(shape);
    o.transform = transform;
    scene_with(vec![o]).mesh().expect("tessellates")
}

/// Every triangle's geometric normal (CCW cross product) agrees with its
/// vertex normals, all normals are unit length, and the triangle is not
/// degenerate.
fn check_winding(mesh: &Mesh) {
    for (t, [a, b, c]) in mesh.triangles().enumerate() {
        let (pa, pb, pc) = (
            Vec3::from(a.position),
            Vec3::from(b.position),
            Vec3::from(c.position),
        );
        let g = (pb - pa).cross(pc - pa);
        assert!(g.length() > 1e-8, "triangle {t} is degenerate");
        for v in [a, b, c] {
            let n = Vec3::from(v.normal);
            assert!((n.length() - 1.0).abs() < 1e-4, "normal {n} not unit");
            assert!(
                g.normalize().dot(n) > 0.0,
                "triangle {t}: winding {g} vs normal {n}"
            );
        }
    }
}

/// For convex shapes centred at `centre`: normals point away from it.
fn check_outward(mesh: &Mesh, centre: Vec3) {
    for v in &mesh.vertices {
        let p = Vec3::from(v.position) - centre;
        assert!(p.dot(Vec3::from(v.normal)) > 0.0, "inward normal at {p}");
    }
}

fn approx(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-4
}

#[test]
fn box_has_12_outward_ccw_triangles() {
    let m = mesh_of(
        Shape::Box {
            size: [2.0, 1.0, 3.0],
        },
        Transform::default(),
    );
    assert_eq!(m.triangle_count(), 12);
    check_winding(&m);
    check_outward(&m, Vec3::ZERO);
    let b = m.object_bounds[0];
    assert!(approx(b.min, Vec3::new(-1.0, -0.5, -1.5)) && approx(b.max, Vec3::new(1.0, 0.5, 1.5)));
    // Six distinct axis normals.
    for axis in [
        Vec3::X,
        Vec3::NEG_X,
        Vec3::Y,
        Vec3::NEG_Y,
        Vec3::Z,
        Vec3::NEG_Z,
    ] {
        let n = m
            .vertices
            .iter()
            .filter(|v| approx(Vec3::from(v.normal), axis))
            .count();
        assert_eq!(n, 4, "{axis}");
    }
}

#[test]
fn quad_faces_plus_z() {
    let m = mesh_of(Shape::Quad { size: [2.0, 1.0] }, Transform::default());
    assert_eq!(m.triangle_count(), 2);
    check_winding(&m);
    assert!(m.vertices.iter().all(|v| v.normal == [0.0, 0.0, 1.0]));
}

#[test]
fn sphere_vertices_lie_at_radius() {
    let c = Vec3::new(1.0, 2.0, -3.0);
    let t = Transform {
        translation: c.to_array(),
        ..Default::default()
    };
    let m = mesh_of(Shape::Sphere { radius: 1.5 }, t);
    assert_eq!(m.triangle_count(), 32 * 14 * 2 + 2 * 32);
    for v in &m.vertices {
        let r = (Vec3::from(v.position) - c).length();
        assert!((r - 1.5).abs() < 1e-4, "vertex at radius {r}");
        let n = Vec3::from(v.normal);
        assert!(approx(n, (Vec3::from(v.position) - c) / 1.5));
    }
    check_winding(&m);
    check_outward(&m, c);
    let b = m.object_bounds[0];
    assert!(approx(b.min, c - 1.5) && approx(b.max, c + 1.5), "{b:?}");
}

#[test]
fn cylinder_is_capped_and_outward() {
    let m = mesh_of(
        Shape::Cylinder {
            radius: 0.5,
            height: 2.0,
        },
        Transform::default(),
    );
    assert_eq!(m.triangle_count(), 32 * 2 + 32 * 2);
    check_winding(&m);
    check_outward(&m, Vec3::ZERO);
    let b = m.object_bounds[0];
    assert!(approx(b.min, Vec3::new(-0.5, -1.0, -0.5)) && approx(b.max, Vec3::new(0.5, 1.0, 0.5)));
}

#[test]
fn translation_moves_bounds() {
    let t = Transform {
        translation: [3.0, -1.0, 2.0],
        ..Default::default()
    };
    let m = mesh_of(
        Shape::Box {
            size: [2.0, 2.0, 2.0],
        },
        t,
    );
    let b = m.object_bounds[0];
    assert!(approx(b.min, Vec3::new(2.0, -2.0, 1.0)) && approx(b.max, Vec3::new(4.0, 0.0, 3.0)));
}

#[test]
fn rotation_90_about_y_swaps_x_and_z() {
    let t = Transform {
        rotation: [0.0, 90.0, 0.0],
        ..Default::default()
    };
    let m = mesh_of(
        Shape::Box {
            size: [4.0, 1.0, 2.0],
        },
        t,
    );
    let b = m.object_bounds[0];
    assert!(approx(b.min, Vec3::new(-1.0, -0.5, -2.0)), "{b:?}");
    assert!(approx(b.max, Vec3::new(1.0, 0.5, 2.0)), "{b:?}");
    check_winding(&m);
    check_outward(&m, Vec3::ZERO);
    // The +Z face of the quad turns to +X under a 90 degree Y rotation.
    let q = mesh_of(Shape::Quad { size: [1.0, 1.0] }, t);
    assert!(q
        .vertices
        .iter()
        .all(|v| approx(Vec3::from(v.normal), Vec3::X)));
}

#[test]
fn euler_order_is_x_then_y_then_z() {
    // X by 90 sends +Z to -Y; then Z by 90 sends -Y to +X.
    let t = Transform {
        rotation: [90.0, 0.0, 90.0],
        ..Default::default()
    };
    let q = mesh_of(Shape::Quad { size: [1.0, 1.0] }, t);
    assert!(
        q.vertices
            .iter()
            .all(|v| approx(Vec3::from(v.normal), Vec3::X)),
        "{:?}",
        q.vertices[0]
    );
}

#[test]
fn non_uniform_scale_uses_inverse_transpose_normals() {
    let t = Transform {
        scale: [3.0, 1.0, 0.5],
        ..Default::default()
    };
    let m = mesh_of(Shape::Sphere { radius: 1.0 }, t);
    let b = m.object_bounds[0];
    assert!(approx(b.min, Vec3::new(-3.0, -1.0, -0.5)) && approx(b.max, Vec3::new(3.0, 1.0, 0.5)));
    check_winding(&m);
    // Ellipsoid x²/9 + y² + z²/0.25 = 1 has gradient (x/9, y, 4z).
    for v in &m.vertices {
        let p = Vec3::from(v.position);
        let g = Vec3::new(p.x / 9.0, p.y, p.z * 4.0).normalize();
        assert!(approx(Vec3::from(v.normal), g), "{p}");
    }
}

#[test]
fn mirroring_scale_keeps_ccw_front_faces() {
    let t = Transform {
        scale: [-1.0, 1.0, 1.0],
        rotation: [10.0, 20.0, 30.0],
        ..Default::default()
    };
    let m = mesh_of(
        Shape::Box {
            size: [1.0, 2.0, 3.0],
        },
        t,
    );
    check_winding(&m);
    check_outward(&m, Vec3::ZERO);
}

#[test]
fn thickness_defaults() {
    let mut o = Object::new(Shape::Box {
        size: [1.0, 1.0, 3.0],
    });
    assert!((o.thickness() - 3.0).abs() < 1e-5);
    o.transform.rotation = [0.0, 90.0, 0.0];
    assert!((o.thickness() - 1.0).abs() < 1e-5);
    o.thickness = Some(0.7);
    assert_eq!(o.thickness(), 0.7);
    let q = Object::new(Shape::Quad { size: [4.0, 4.0] });
    assert_eq!(q.thickness(), 0.25);
    let mut s = Object::new(Shape::Sphere { radius: 0.5 });
    s.transform.scale = [1.0, 1.0, 2.0];
    assert!((s.thickness() - 2.0).abs() < 1e-4);
    let c = Object::new(Shape::Cylinder {
        radius: 0.5,
        height: 3.0,
    });
    assert!((c.thickness() - 1.0).abs() < 1e-4);
}

#[test]
fn obj_fixture_loads() {
    let mut o = Object::new(Shape::Mesh {
        path: "tetra.obj".into(),
    });
    o.transform.translation = [0.0, 5.0, 0.0];
    let scene = scene_with(vec![Object::new(Shape::Box { size: [1.0; 3] }), o]);
    let m = scene.mesh().expect("tessellates");
    assert_eq!(m.triangle_count(), 12 + 4);
    let tetra: Vec<_> = m.vertices.iter().filter(|v| v.object == 1).collect();
    assert_eq!(tetra.len(), 12);
    let b = m.object_bounds[1];
    assert!(approx(b.min, Vec3::new(-1.0, 4.0, -1.0)) && approx(b.max, Vec3::new(1.0, 6.0, 1.0)));
    check_winding(&m);
    for v in tetra {
        let p = Vec3::from(v.position) - Vec3::new(0.0, 5.0, 0.0);
        assert!(
            p.dot(Vec3::from(v.normal)) > 0.0,
            "inward tetra normal at {p}"
        );
    }
    assert!((scene.object_thickness(1).unwrap_or(0.0) - 2.0).abs() < 1e-5);
    assert!(approx(scene.bounds().max, Vec3::new(1.0, 6.0, 1.0)));
}

#[test]
fn obj_with_normals_and_polygon() {
    let scene = scene_with(vec![Object::new(Shape::Mesh {
        path: "quad_normals.obj".into(),
    })]);
    let m = scene.mesh().expect("tessellates");
    assert_eq!(m.triangle_count(), 2);
    check_winding(&m);
}

#[test]
fn obj_errors_are_reported_from_mesh_too() {
    let mut scene = scene_with(vec![Object::new(Shape::Box { size: [1.0; 3] })]);
    scene.objects.push(Object::new(Shape::Mesh {
        path: "nowhere.obj".into(),
    }));
    match scene.mesh() {
        Err(SceneError::Obj { field, path, .. }) => {
            assert_eq!(field, "objects[1].shape.path");
            assert!(path.ends_with("nowhere.obj"));
        }
        other => panic!("expected an Obj error, got {other:?}"),
    }
    // bounds() skips the broken object instead of failing.
    assert!(approx(scene.bounds().max, Vec3::splat(0.5)));
}

#[test]
fn empty_scene_bounds_are_empty() {
    let scene = Scene::default();
    assert!(scene.bounds().is_empty());
    assert_eq!(scene.mesh().expect("empty mesh").triangle_count(), 0);
    assert!(scene.validate().is_err());
}

#[test]
fn vertex_is_pod() {
    let m = mesh_of(Shape::Box { size: [1.0; 3] }, Transform::default());
    let bytes: &[u8] = bytemuck::cast_slice(&m.vertices);
    assert_eq!(bytes.len(), m.vertices.len() * 28);
    assert_eq!(std::mem::size_of::<voxlight_scene::Vertex>(), 28);
}
