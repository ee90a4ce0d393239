//! Glow lights: the closest point of each glowing shape, against the object's own
//! tessellated surface.

use glam::Vec3;
use voxlight_scene::{GlowShape, Material, Object, Scene, Shape, Transform};

fn glowing(shape: Shape, transform: Transform) -> Scene {
    let mut o = Object::new(shape);
    o.transform = transform;
    o.material = Material {
        emissive: [2.0, 1.0, 0.5],
        glow: 1.5,
        ..Default::default()
    };
    let s = Scene {
        objects: vec![o],
        ..Default::default()
    };
    s.validate_values().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// Deterministic points around the origin, out to `r`.
fn points(r: f32) -> impl Iterator<Item = Vec3> {
    let mut state = 0x2545_f491_u32;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32 * 2.0 - 1.0
    };
    (0..1000).map(move |_| Vec3::new(next(), next(), next()) * r)
}

#[test]
fn the_closest_point_is_no_farther_than_any_surface_vertex_and_lies_on_the_shape() {
    let turned = Transform {
        translation: [1.0, -0.5, 2.0],
        rotation: [20.0, 35.0, -10.0],
        scale: [1.0, 2.0, 1.0],
    };
    let cases = [
        (
            Shape::Box {
                size: [1.0, 0.5, 2.0],
            },
            turned,
            GlowShape::Box,
        ),
        (Shape::Quad { size: [2.0, 1.0] }, turned, GlowShape::Box),
        (
            Shape::Sphere { radius: 0.8 },
            Transform {
                translation: [0.5, 0.0, -1.0],
                ..Default::default()
            },
            GlowShape::Sphere,
        ),
        (
            Shape::Cylinder {
                radius: 0.6,
                height: 1.5,
            },
            Transform {
                translation: [0.0, 1.0, 0.0],
                rotation: [0.0, 0.0, 30.0],
                ..Default::default()
            },
            GlowShape::Cylinder,
        ),
    ];
    for (shape, t, kind) in cases {
        let s = glowing(shape.clone(), t);
        let glows = s.glows();
        assert_eq!(glows.len(), 1, "{shape:?}");
        let g = glows[0];
        assert_eq!(
            (g.shape, g.radius, g.radiance),
            (kind, 1.5, [2.0, 1.0, 0.5])
        );
        let mesh = s.mesh().unwrap();
        let verts: Vec<Vec3> = mesh
            .vertices
            .iter()
            .map(|v| Vec3::from(v.position))
            .collect();
        let (mut inside, mut outside) = (0, 0);
        for p in points(2.5).map(|p| p + Vec3::from(t.translation)) {
            let q = Vec3::from(g.closest_point(p.to_array()));
            let d = p.distance(q);
            let nearest_vertex = verts
                .iter()
                .map(|v| p.distance(*v))
                .fold(f32::MAX, f32::min);
            assert!(
                d <= nearest_vertex + 1e-4,
                "{shape:?}: {p} -> {q} ({d}) farther than a vertex ({nearest_vertex})"
            );
            // a second projection leaves the point where it is: it is on or in the shape
            let qq = Vec3::from(g.closest_point(q.to_array()));
            assert!(
                qq.distance(q) < 1e-4,
                "{shape:?}: {q} is not on the shape ({qq})"
            );
            // inside exactly where the nearest point is the point itself (up to the
            // rounding of the way back to world space)
            assert_eq!(g.contains(p.to_array()), d < 1e-5, "{shape:?}: {p} ({d})");
            if g.contains(p.to_array()) {
                inside += 1;
            } else {
                outside += 1;
                assert!(
                    d <= p.distance(Vec3::from(g.centre)) + 1e-4,
                    "{shape:?}: farther than the centre"
                );
            }
        }
        // a flat quad has no inside
        assert!(
            outside > 100 && (inside > 0 || matches!(shape, Shape::Quad { .. })),
            "{shape:?}: {inside} in, {outside} out"
        );
        assert!(
            g.reach()
                >= verts
                    .iter()
                    .map(|v| v.distance(Vec3::from(g.centre)))
                    .fold(0.0, f32::max)
                    + 1.5
                    - 1e-4
        );
    }
}

#[test]
fn objects_without_glow_or_emission_cast_none() {
    let mut s = glowing(Shape::Box { size: [1.0; 3] }, Transform::default());
    s.objects.push(Object::new(Shape::Sphere { radius: 1.0 }));
    assert_eq!(s.glows().len(), 1);
    s.objects[0].material.glow = 0.0;
    assert!(s.glows().is_empty());
}
