//! A glow's shadows against ground truth: a hot block beside a wall, over a floor
//! that runs on past the wall. The reference shadows the glow (rays toward the nearest
//! point of the glowing shape), and so does the frame by default (the splat's march
//! toward that point, `shadow.glow_shadows`); the talk's unshadowed splat
//! (`shadow.glow_shadows=false`) lights the floor behind the wall too.

mod common;

use common::glow::glow_change_with;
use voxlight::graph::Gpu;
use voxlight::scene::{Object, Scene, Shape};

/// A floor, a wall across it (x = 0, 2 units high) and a block hanging left of the
/// wall, 0.9 units above the floor (a glow's light comes from the nearest point of
/// its shape, so a block standing on the floor would light it only at grazing); a
/// dim light above so the scene is not black, seen from the front and above.
fn scene(glow: f32) -> Scene {
    let mut floor = Object::new(Shape::Box {
        size: [10.0, 0.2, 6.0],
    });
    floor.transform.translation = [0.0, -0.1, 0.0];
    floor.material.albedo = [0.7, 0.7, 0.7];
    let mut wall = Object::new(Shape::Box {
        size: [0.3, 2.0, 6.0],
    });
    wall.transform.translation = [0.0, 1.0, 0.0];
    wall.material.albedo = [0.6, 0.6, 0.6];
    let mut block = Object::new(Shape::Box {
        size: [0.6, 0.6, 0.6],
    });
    block.transform.translation = [-0.8, 1.2, 0.0];
    block.material.albedo = [0.2, 0.2, 0.2];
    block.material.emissive = [3.0, 1.5, 0.4];
    block.material.glow = glow;
    let mut s = Scene {
        objects: vec![floor, wall, block],
        lights: vec![voxlight::scene::PointLight {
            position: [0.0, 6.0, 3.0],
            colour: [1.0, 1.0, 1.0],
            intensity: 0.3,
            radius: 14.0,
            falloff: Default::default(),
        }],
        ..Default::default()
    };
    s.sky.intensity = 0.05;
    s.camera.position = [0.0, 5.0, 7.5];
    s.camera.target = [0.0, 0.5, 0.0];
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

#[test]
fn a_wall_stops_a_glow() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (plain, glowing) = (scene(0.0), scene(3.0));
    assert_eq!(glowing.glows().len(), 1);
    let (on, gpu) = glow_change_with(gpu, "a glow beside a wall, shadowed", &plain, &glowing, &[]);
    let off_set = ["shadow.glow_shadows=false".to_string()];
    let (off, _) = glow_change_with(
        gpu,
        "a glow beside a wall, unshadowed",
        &plain,
        &glowing,
        &off_set,
    );
    assert!(
        on.lit > 200,
        "the glow lights {} pixels of the reference",
        on.lit
    );
    // measured 0.173 shadowed, 0.317 unshadowed
    assert!(
        on.ratio <= 0.25,
        "the frame's change misses {:.3} of the reference's",
        on.ratio
    );
    assert!(
        on.ratio <= 0.7 * off.ratio,
        "shadowed, the frame's change misses {:.3} of the reference's; unshadowed {:.3}",
        on.ratio,
        off.ratio
    );
}
