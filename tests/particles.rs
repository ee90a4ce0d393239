//! FLIP water in the frame: water poured onto the diorama (`voxlight render --fluid
//! SECONDS`) drawn by the standard frame's `particles` node. The node's own math is
//! tested against the CPU in `lightvol/tests/particles.rs`; here, the frame with the
//! water changes where the particles' disks project and nowhere else, bit for bit,
//! and changes as the reference's particles (`reference::composite_particles`:
//! exact lighting at each centre, full resolution, exact depth) change the
//! reference.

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

/// The water's change to the frame follows its change to the reference: the RMS of
/// the two changes' difference at most half the RMS of the reference's change (a frame
/// without the particles scores 1), and the mean changes within a quarter of each
/// other.
#[test]
fn poured_water_changes_the_frame_as_it_changes_the_reference() {
    use voxlight::reference::{self, composite_particles, Particle, Settings};
    let scene = Scene::builtin("diorama").unwrap();
    let sprites = voxlight::fluid::pour_sprites(&scene, 0.5).unwrap_or_else(|e| panic!("{e}"));
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (dry, gpu) = hdr(gpu, &scene, None);
    let (wet, _) = hdr(gpu, &scene, Some(sprites.clone()));
    let st = Settings::new(W, H);
    let base = reference::render(&scene, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let particles: Vec<Particle> = sprites
        .iter()
        .map(|s| Particle {
            position: s.position,
            radius: s.radius,
            albedo: s.albedo,
            alpha: s.alpha,
        })
        .collect();
    let truth =
        composite_particles(&scene, &st, &base, &particles).unwrap_or_else(|e| panic!("{e}"));
    let grey = |p: &[f32]| (p[0] + p[1] + p[2]) as f64 / 3.0;
    let n = (W * H) as usize;
    let d_truth: Vec<f64> = (0..n)
        .map(|i| grey(&truth.pixels[i]) - grey(&base.pixels[i]))
        .collect();
    let d_frame: Vec<f64> = (0..n)
        .map(|i| grey(&wet[i * 4..i * 4 + 3]) - grey(&dry[i * 4..i * 4 + 3]))
        .collect();
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let miss: Vec<f64> = d_truth.iter().zip(&d_frame).map(|(a, b)| a - b).collect();
    let ratio = rms(&miss) / rms(&d_truth);
    let (mt, mf) = (mean(&d_truth), mean(&d_frame));
    println!(
        "poured water against the reference: change RMS {:.4} in the reference, {:.4} in the frame, missed {:.4} (ratio {ratio:.3}); mean change {mt:+.5} and {mf:+.5}",
        rms(&d_truth),
        rms(&d_frame),
        rms(&miss)
    );
    assert!(
        ratio <= 0.5,
        "the frame's change misses {ratio:.3} of the reference's"
    );
    assert!(
        (mf - mt).abs() <= 0.25 * mt.abs(),
        "mean change {mf} in the frame, {mt} in the reference"
    );
}

/// A fire on `diorama` (`render --fire`): the gas sim's particles carry heat while hot,
/// and the frame glows where they are: brighter, and redder than it is blue.
#[test]
fn a_fire_glows_in_the_frame() {
    let scene = Scene::builtin("diorama").unwrap();
    let sprites = voxlight::fluid::fire_sprites(&scene, 1.0).unwrap_or_else(|e| panic!("{e}"));
    let hot = sprites.iter().filter(|s| s.heat > 0.05).count();
    assert!(
        sprites.len() > 500 && hot > 100,
        "{} particles, {hot} hot",
        sprites.len()
    );
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (cold, gpu) = hdr(gpu, &scene, None);
    let (lit, _) = hdr(gpu, &scene, Some(sprites));
    let (mut brighter, mut warm) = (0, 0);
    for i in 0..(W * H) as usize {
        let d: [f32; 3] = std::array::from_fn(|c| lit[i * 4 + c] - cold[i * 4 + c]);
        if d[0] > 0.1 {
            brighter += 1;
            warm += usize::from(d[0] > d[2]);
        }
    }
    println!("fire: {brighter} pixels brighter by 0.1 in red, {warm} of them redder than blue");
    assert!(
        brighter > 30 && warm as f32 > 0.9 * brighter as f32,
        "{brighter} {warm}"
    );
}
