//! FLIP water in the frame: water poured onto the diorama (`voxlight render --fluid
//! SECONDS`) drawn by the standard frame's `particles` node. The node's own math is
//! tested against the CPU in `lightvol/tests/particles.rs`; here, the frame with the
//! water changes where the particles' disks project and nowhere else, bit for bit.

use glam::{Mat4, Vec3, Vec4};
use voxlight::graph::Gpu;
use voxlight::scene::Scene;

const W: u32 = 160;
const H: u32 = 90;

fn hdr(
    gpu: Gpu,
    scene: &Scene,
    sprites: Option<Vec<voxlight::lightvol::Sprite>>,
) -> (Vec<f32>, Gpu) {
    let mut g = voxlight::standard_graph(scene, W, H).unwrap();
    if let Some(s) = sprites {
        voxlight::with_particles(&mut g, scene, s).unwrap_or_else(|e| panic!("{e}"));
    }
    let mut r = voxlight::Renderer::new(gpu, g, [W, H]).unwrap();
    r.frame().unwrap();
    (r.read_hdr().unwrap(), r.into_gpu())
}

#[test]
fn poured_water_changes_the_frame_only_under_its_particles() {
    let scene = Scene::builtin("diorama").unwrap();
    let sprites = voxlight::fluid::pour_sprites(&scene, 0.5).unwrap_or_else(|e| panic!("{e}"));
    assert!(sprites.len() > 1000, "{} particles poured", sprites.len());
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (dry, gpu) = hdr(gpu, &scene, None);
    let (wet, _) = hdr(gpu, &scene, Some(sprites.clone()));
    assert!(wet.iter().all(|v| v.is_finite()), "non-finite pixels");

    // where each disk can reach on the screen: its centre projected, padded by its
    // radius at the depth of its near side, and by two pixels for the half-size
    // layer's bilinear upsampling
    let f = voxlight::voxel::gpu::frame(&scene, W as f32 / H as f32, 0);
    let vp = Mat4::from_cols_array_2d(&f.view_proj);
    let eye = Vec3::from(scene.camera.position);
    let mut reach = vec![false; (W * H) as usize];
    for s in &sprites {
        let c = Vec3::from(s.position);
        let clip = vp * Vec4::from((c, 1.0));
        let (x, y) = (
            (clip.x / clip.w * 0.5 + 0.5) * W as f32,
            (0.5 - clip.y / clip.w * 0.5) * H as f32,
        );
        let near = (c.distance(eye) - s.radius).max(1e-3);
        let focal = H as f32 * 0.5 / (scene.camera.fov.to_radians() * 0.5).tan();
        let r = s.radius * focal / near + 2.0;
        for py in ((y - r).floor().max(0.0) as u32)..((y + r).ceil().min(H as f32) as u32) {
            for px in ((x - r).floor().max(0.0) as u32)..((x + r).ceil().min(W as f32) as u32) {
                reach[(py * W + px) as usize] = true;
            }
        }
    }
    let (mut changed, mut reached, mut outside_changed) = (0, 0, 0);
    for i in 0..(W * H) as usize {
        let differs = (0..3).any(|c| wet[i * 4 + c] != dry[i * 4 + c]);
        changed += usize::from(differs);
        reached += usize::from(reach[i]);
        outside_changed += usize::from(differs && !reach[i]);
    }
    println!(
        "poured water: {} particles; {changed} of {} pixels changed, {reached} within their disks' reach, {outside_changed} outside it",
        sprites.len(),
        W * H
    );
    assert_eq!(
        outside_changed, 0,
        "pixels changed where no particle projects"
    );
    // and it is drawn: most of the pixels the disks can reach change (their
    // padded squares cover more than the disks)
    assert!(
        reached > 100 && changed as f32 > 0.4 * reached as f32,
        "only {changed} of the {reached} pixels within reach changed"
    );
}
