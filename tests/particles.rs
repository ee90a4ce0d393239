//! FLIP water in the frame: water poured onto the diorama (`voxlight render --fluid
//! SECONDS`) drawn by the standard frame's `particles` node. The node's own math is
//! tested against the CPU in `lightvol/tests/particles.rs`; here, the frame with the
//! water (casting no shadows) changes where the particles' disks (smeared along their
//! velocity) project and nowhere else, bit for bit,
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
    hdr_with(gpu, scene, sprites, &[])
}

fn hdr_with(
    gpu: Gpu,
    scene: &Scene,
    sprites: Option<Vec<voxlight::lightvol::Sprite>>,
    set: &[(&str, &str)],
) -> (Vec<f32>, Gpu) {
    let mut g = voxlight::standard_graph(scene, W, H).unwrap();
    if let Some(s) = sprites {
        voxlight::with_particles(&mut g, scene, s).unwrap_or_else(|e| panic!("{e}"));
    }
    for (k, v) in set {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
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
    // without their shadows (which fall outside their disks; tested below)
    let (wet, _) = hdr_with(
        gpu,
        &scene,
        Some(sprites.clone()),
        &[("particle_volume.opacity", "0")],
    );
    assert!(wet.iter().all(|v| v.is_finite()), "non-finite pixels");

    // where each disk can reach on the screen: its centre projected, padded by its
    // radius at the depth of its near side, and by two pixels for the half-size
    // layer's bilinear upsampling; with motion blur, at every point of its smear
    // (the centre moved by velocity * shutter, centred on its position), taken at
    // most a pixel apart
    let f = voxlight::voxel::gpu::frame(&scene, W as f32 / H as f32, 0);
    let vp = Mat4::from_cols_array_2d(&f.view_proj);
    let eye = Vec3::from(scene.camera.position);
    let shutter = voxlight::lightvol::ParticleParams::default().shutter;
    let focal = H as f32 * 0.5 / (scene.camera.fov.to_radians() * 0.5).tan();
    let mut reach = vec![false; (W * H) as usize];
    let mut smeared = 0;
    for s in &sprites {
        let m = Vec3::from(s.velocity) * shutter;
        let near = (Vec3::from(s.position).distance(eye) - s.radius - m.length()).max(1e-3);
        let steps = (m.length() * focal / near).ceil().max(1.0) as u32;
        smeared += usize::from(steps > 1);
        for k in 0..=steps {
            let c = Vec3::from(s.position) + m * (k as f32 / steps as f32 - 0.5);
            let clip = vp * Vec4::from((c, 1.0));
            let (x, y) = (
                (clip.x / clip.w * 0.5 + 0.5) * W as f32,
                (0.5 - clip.y / clip.w * 0.5) * H as f32,
            );
            let r = s.radius * focal / near + 2.0;
            for py in ((y - r).floor().max(0.0) as u32)..((y + r).ceil().min(H as f32) as u32) {
                for px in ((x - r).floor().max(0.0) as u32)..((x + r).ceil().min(W as f32) as u32) {
                    reach[(py * W + px) as usize] = true;
                }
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
        "poured water: {} particles ({smeared} smeared over a pixel or more); {changed} of {} pixels changed, {reached} within their disks' reach, {outside_changed} outside it",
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
    // the reference with the particles' shadows (at the frame's default opacity)
    let occluders = voxlight::fluid::reference_occluders(
        &sprites,
        voxlight::lightvol::ParticleVolumeParams::default().opacity,
    )
    .unwrap();
    let base = reference::render_with_occluders(&scene, &st, Some(&occluders), None)
        .unwrap_or_else(|e| panic!("{e}"));
    let particles: Vec<Particle> = voxlight::fluid::reference_particles(
        &sprites,
        voxlight::lightvol::ParticleParams::default().shutter,
    );
    assert!(
        particles.iter().any(|p| p.motion != [0.0; 3]),
        "the water moves"
    );
    let truth = composite_particles(&scene, &st, &base, &particles, Some(&occluders))
        .unwrap_or_else(|e| panic!("{e}"));
    let dry_truth = reference::render(&scene, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let change = change_against_reference(&dry, &wet, &dry_truth, &truth, "poured water");
    assert_follows("poured water", change, 0.5, 0.25);
}

/// How far the particles' change to the frame (`dry` to `wet`, RGBA) misses their
/// change to the reference (`base` to `truth`), in grey: the RMS of the two changes'
/// difference over the RMS of the reference's (a frame without the particles scores
/// 1), and the mean changes, the reference's and the frame's (printed as `what`).
fn change_against_reference(
    dry: &[f32],
    wet: &[f32],
    base: &voxlight::reference::Image,
    truth: &voxlight::reference::Image,
    what: &str,
) -> (f64, f64, f64) {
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
        "{what} against the reference: change RMS {:.4} in the reference, {:.4} in the frame, missed {:.4} (ratio {ratio:.3}); mean change {mt:+.5} and {mf:+.5}",
        rms(&d_truth),
        rms(&d_frame),
        rms(&miss)
    );
    (ratio, mt, mf)
}

/// The frame and the reference (`reference_particles` over `shutter` seconds) with
/// `sprites`, and the same frame with motion blur off: how far each frame's change
/// misses the reference's ([`change_against_reference`]), the smeared one's means.
/// The particles cast no shadows in either (`particle_volume.opacity=0`): this
/// measures the smear alone.
fn smeared_against_reference(
    sprites: Vec<voxlight::lightvol::Sprite>,
    shutter: &str,
    set: &[(&str, &str)],
    what: &str,
) -> (f64, f64, f64, f64) {
    use voxlight::reference::{self, composite_particles, Settings};
    let scene = Scene::builtin("diorama").unwrap();
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (dry, gpu) = hdr(gpu, &scene, None);
    let (smeared, gpu) = hdr_with(
        gpu,
        &scene,
        Some(sprites.clone()),
        &[
            &[
                ("particles.shutter", shutter),
                ("particle_volume.opacity", "0"),
            ],
            set,
        ]
        .concat(),
    );
    let (still, _) = hdr_with(
        gpu,
        &scene,
        Some(sprites.clone()),
        &[
            &[("particles.shutter", "0"), ("particle_volume.opacity", "0")],
            set,
        ]
        .concat(),
    );
    let st = Settings::new(W, H);
    let base = reference::render(&scene, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let particles = voxlight::fluid::reference_particles(&sprites, shutter.parse().unwrap());
    let truth =
        composite_particles(&scene, &st, &base, &particles, None).unwrap_or_else(|e| panic!("{e}"));
    let (blur, mt, mf) = change_against_reference(&dry, &smeared, &base, &truth, what);
    let (no_blur, _, _) = change_against_reference(
        &dry,
        &still,
        &base,
        &truth,
        &format!("{what}, motion blur off,"),
    );
    (blur, no_blur, mt, mf)
}

/// Asserts that a frame's change follows the reference's: the ratio of
/// [`change_against_reference`] at most `max_ratio`, the mean changes within
/// `mean_tol` of the reference's.
fn assert_follows(what: &str, (ratio, mt, mf): (f64, f64, f64), max_ratio: f64, mean_tol: f64) {
    assert!(
        ratio <= max_ratio,
        "{what}: the frame's change misses {ratio:.3} of the reference's"
    );
    assert!(
        (mf - mt).abs() <= mean_tol * mt.abs(),
        "{what}: mean change {mf} in the frame, {mt} in the reference"
    );
}

/// Motion blur against ground truth (the reference: the mean of the images at
/// instants along each sweep), where the smears do not overlap: a spray of sprites in
/// front of the diorama, each smeared 1.2 units over a 0.1 s exposure (2.4 radii), in
/// rows 2.5 units apart, drawn at full resolution (a radius is 3.5 pixels). Each
/// sprite alone, the frame's smear (opacity averaged over the sweep) is the
/// reference's time average, so the frame follows the reference (ratio at most 0.15,
/// measured 0.069) and misses it by under a quarter as much as the frame without
/// motion blur does (measured 0.683).
#[test]
fn a_smeared_spray_follows_the_references_time_average() {
    let mut sprites = Vec::new();
    for j in 0..5 {
        for i in 0..8 {
            sprites.push(voxlight::lightvol::Sprite {
                position: [-8.75 + 2.5 * i as f32, 1.0 + 2.0 * j as f32, 4.0],
                radius: 0.5,
                albedo: [0.8, 0.8, 0.7],
                alpha: 0.8,
                heat: 0.0,
                velocity: [
                    if j % 2 == 0 { 12.0 } else { -12.0 },
                    2.0 * (i % 3) as f32 - 2.0,
                    0.0,
                ],
            });
        }
    }
    let (blur, no_blur, mt, mf) = smeared_against_reference(
        sprites,
        "0.1",
        &[("particles.resolution_scale", "1")],
        "smeared spray",
    );
    assert_follows("smeared spray", (blur, mt, mf), 0.15, 0.05);
    assert!(
        blur < 0.25 * no_blur,
        "motion blur brought the frame no nearer the reference: {blur:.3} against {no_blur:.3}"
    );
}

/// Motion blur where the smears overlap many deep: the poured water over a 0.1 s
/// exposure. Smearing each sprite on its own and laying the smears under one
/// another lets through less than the mean of the instants does (each instant's
/// overlapping disks hide one another; their smears, fainter and longer, hide less),
/// so the frame's change runs ahead of the reference's (mean change 15% over,
/// measured). Asserted: it still follows it (ratio at most 0.5, measured 0.157; mean
/// change within 25%); printed: the frame without motion blur, which here misses the
/// reference by less (0.114).
#[test]
fn smeared_water_follows_the_references_time_average_less_closely() {
    let scene = Scene::builtin("diorama").unwrap();
    let sprites = voxlight::fluid::pour_sprites(&scene, 0.5).unwrap_or_else(|e| panic!("{e}"));
    let (blur, no_blur, mt, mf) = smeared_against_reference(sprites, "0.1", &[], "smeared water");
    println!("smeared water: ratio {blur:.3} smeared, {no_blur:.3} still");
    assert_follows("smeared water", (blur, mt, mf), 0.5, 0.25);
}

/// Particle shadows against ground truth: the poured water casting shadows (at the
/// default `particle_volume.opacity`, 0.5) against the same without, in the frame
/// and in the reference (`Occluders`: exact extinction balls on every shadow ray, the
/// particles' lighting included). The shadows darken both, and their change to the
/// frame follows their change to the reference.
#[test]
fn the_waters_shadows_change_the_frame_as_they_change_the_reference() {
    use voxlight::reference::{self, composite_particles, Settings};
    let scene = Scene::builtin("diorama").unwrap();
    let sprites = voxlight::fluid::pour_sprites(&scene, 0.5).unwrap_or_else(|e| panic!("{e}"));
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (shadowed, gpu) = hdr(gpu, &scene, Some(sprites.clone()));
    let (open, _) = hdr_with(
        gpu,
        &scene,
        Some(sprites.clone()),
        &[("particle_volume.opacity", "0")],
    );
    let st = Settings::new(W, H);
    let shutter = voxlight::lightvol::ParticleParams::default().shutter;
    let particles = voxlight::fluid::reference_particles(&sprites, shutter);
    let occluders = voxlight::fluid::reference_occluders(
        &sprites,
        voxlight::lightvol::ParticleVolumeParams::default().opacity,
    )
    .unwrap();
    let lit = reference::render(&scene, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let dark = reference::render_with_occluders(&scene, &st, Some(&occluders), None)
        .unwrap_or_else(|e| panic!("{e}"));
    let truth_open =
        composite_particles(&scene, &st, &lit, &particles, None).unwrap_or_else(|e| panic!("{e}"));
    let truth = composite_particles(&scene, &st, &dark, &particles, Some(&occluders))
        .unwrap_or_else(|e| panic!("{e}"));
    let change =
        change_against_reference(&open, &shadowed, &truth_open, &truth, "the water's shadows");
    assert!(
        change.1 < 0.0 && change.2 < 0.0,
        "the shadows darken: {change:?}"
    );
    assert_follows("the water's shadows", change, 0.6, 0.5);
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
