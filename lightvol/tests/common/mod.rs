//! Helpers shared by the lightvol GPU tests.

use glam::{Mat4, Vec3, Vec4};
use voxlight_scene::{Object, Scene, Shape, Transform};
use voxlight_voxel::gpu::frame;

/// The eye and the unit direction of the eye ray through the centre of pixel (x, y)
/// of a `size` image of `scene` (the camera the frame uniform holds).
pub fn eye_ray(scene: &Scene, size: [u32; 2], x: u32, y: u32) -> (Vec3, Vec3) {
    let [w, h] = size.map(|v| v as f32);
    let f = frame(scene, w / h, 0);
    let inv = Mat4::from_cols_array_2d(&f.inv_view_proj);
    let ndc = [
        (x as f32 + 0.5) / w * 2.0 - 1.0,
        1.0 - (y as f32 + 0.5) / h * 2.0,
    ];
    let p = inv * Vec4::new(ndc[0], ndc[1], 1.0, 1.0);
    let eye = Vec3::from(scene.camera.position);
    (eye, (p.truncate() / p.w - eye).normalize())
}

/// A box of `size` centred at `at`, default material.
pub fn boxed(size: [f32; 3], at: [f32; 3]) -> Object {
    let mut o = Object::new(Shape::Box { size });
    o.transform = Transform {
        translation: at,
        ..Default::default()
    };
    o
}

/// Trilinear filtering of channel `ch` of a volume of `size` with `channels` values
/// per texel (x fastest) at `uvw`: texel centres at `(i + 0.5) / n`, clamped to the
/// edge, as the nodes' linear samplers filter.
pub fn trilinear(data: &[f32], size: [u32; 3], channels: usize, ch: usize, uvw: Vec3) -> f32 {
    let n = size.map(|v| v as usize);
    let mut lo = [0usize; 3];
    let mut hi = [0usize; 3];
    let mut t = [0f32; 3];
    for a in 0..3 {
        let x = (uvw[a] * n[a] as f32 - 0.5).clamp(0.0, (n[a] - 1) as f32);
        lo[a] = (x.floor() as usize).min(n[a] - 1);
        hi[a] = (lo[a] + 1).min(n[a] - 1);
        t[a] = x - lo[a] as f32;
    }
    let at = |i: usize, j: usize, k: usize| data[((k * n[1] + j) * n[0] + i) * channels + ch];
    let mut v = 0.0;
    for (k, wz) in [(lo[2], 1.0 - t[2]), (hi[2], t[2])] {
        for (j, wy) in [(lo[1], 1.0 - t[1]), (hi[1], t[1])] {
            for (i, wx) in [(lo[0], 1.0 - t[0]), (hi[0], t[0])] {
                v += wx * wy * wz * at(i, j, k);
            }
        }
    }
    v
}
