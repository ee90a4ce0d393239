//! Accuracy regression limits: every built-in scene, default settings, against the CPU
//! reference, with each shadow technique (the gather and the smear). The limits are the
//! values measured when they were set plus a margin (15% + 0.0005), so accuracy cannot
//! silently get worse; an improvement is recorded by lowering them (the test prints
//! the current values).

use voxlight::graph::Gpu;
use voxlight::reference::{self, metrics, Settings, Terms};
use voxlight::scene::Scene;

mod common;
use common::glow::glow_change;

const W: u32 = 160;
const H: u32 = 90;

/// (scene, measured FLIP mean and RMSE with the gather, the default, then with
/// `shadow.technique=smear`) at 160x90, default settings otherwise.
const MEASURED: &[(&str, [f32; 2], [f32; 2])] = &[
    ("diorama", [0.1701, 0.0568], [0.1646, 0.0565]),
    ("cornell", [0.0699, 0.0550], [0.0704, 0.0517]),
    ("single_box", [0.0104, 0.0055], [0.0155, 0.0094]),
    ("slab", [0.0169, 0.0102], [0.0059, 0.0068]),
    ("fog", [0.1553, 0.0471], [0.1411, 0.0359]),
    ("glass", [0.1204, 0.0393], [0.1188, 0.0379]),
];

fn limit(measured: f32) -> f32 {
    measured * 1.15 + 0.0005
}

/// The standard frame's linear HDR output for `scene` at W x H with `settings`.
fn gpu_hdr(gpu: Gpu, scene: &Scene, settings: &[String]) -> (Vec<[f32; 3]>, Gpu) {
    common::hdr_frame(gpu, scene, W, H, settings)
}

/// The talk's world-space AO and its sky sweep bring a sky-lit frame closer to the
/// reference's exact sky visibility: `diorama` with its point lights removed and the
/// sky at intensity 1. Measured at 160x90, against a flat sky ambient (FLIP 0.196, RMSE
/// 0.086): `forward.ao_strength=2` gives 0.178 and 0.073, `forward.skylight=true`
/// (two lookups, `sky.spread` 3) 0.099 and 0.026. Asserted: AO lowers both by at least
/// 3%, the skylight volume by at least 40%.
#[test]
fn ao_and_the_sky_sweep_bring_a_sky_lit_frame_closer_to_the_reference() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut scene = Scene::builtin("diorama").unwrap();
    scene.lights.clear();
    scene.sky.intensity = 1.0;
    let truth =
        reference::render(&scene, &Settings::new(W, H), None).unwrap_or_else(|e| panic!("{e}"));
    let (flat, gpu) = gpu_hdr(gpu, &scene, &[]);
    let (ao, gpu) = gpu_hdr(gpu, &scene, &["forward.ao_strength=2".to_string()]);
    let (sky, _) = gpu_hdr(gpu, &scene, &["forward.skylight=true".to_string()]);
    let m0 = metrics::compare(&truth, &flat, 1.0).unwrap();
    let m = metrics::compare(&truth, &ao, 1.0).unwrap();
    let ms = metrics::compare(&truth, &sky, 1.0).unwrap();
    println!(
        "sky-lit diorama: flat FLIP {:.4}, RMSE {:.4}; with AO {:.4}, {:.4}; with the skylight volume {:.4}, {:.4}",
        m0.flip_mean, m0.rmse, m.flip_mean, m.rmse, ms.flip_mean, ms.rmse
    );
    assert!(
        m.flip_mean <= 0.97 * m0.flip_mean && m.rmse <= 0.97 * m0.rmse,
        "AO should lower FLIP and RMSE against the reference by at least 3%"
    );
    assert!(
        ms.flip_mean <= 0.6 * m0.flip_mean && ms.rmse <= 0.6 * m0.rmse,
        "the skylight volume should lower FLIP and RMSE against the reference by at least 40%"
    );
}

/// Transparency: `cornell` with its tall block at alpha 0.4. The reference composites
/// every surface a camera ray meets (the block's near and far faces, then the wall
/// behind); the forward pass blends the block's triangles back to front over the
/// opaque frame. Compared with drawing the block opaque (`forward.blend=false`) over
/// the pixels where the two frames differ (where the block is seen), blending must
/// lower the RMSE against the reference by at least a tenth, and it must not raise
/// the whole image's FLIP or RMSE. Both frames scale the block's coverage, and so its
/// shadow, by its alpha. (Measured at 160x90: 0.0613 blended against 0.0894 opaque
/// over 528 pixels; on the same pixels the frame with the block solid is 0.1901 off
/// its own reference, so what is left is the frame's shading of the block's faces,
/// which blending lets only 40% through. Whole image: FLIP 0.0555 against 0.0586,
/// RMSE 0.0382 against 0.0402.)
#[test]
fn blending_brings_a_transparent_object_to_the_reference() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let solid = Scene::builtin("cornell").unwrap();
    let mut scene = solid.clone();
    let block = scene
        .objects
        .iter_mut()
        .find(|o| o.name.as_deref() == Some("tall_block"))
        .expect("cornell has a tall block");
    block.material.alpha = 0.4;
    let truth =
        reference::render(&scene, &Settings::new(W, H), None).unwrap_or_else(|e| panic!("{e}"));
    let (blended, gpu) = gpu_hdr(gpu, &scene, &[]);
    let (opaque, gpu) = gpu_hdr(gpu, &scene, &["forward.blend=false".to_string()]);
    // the frame's own error on the same pixels when the block is solid
    let solid_truth =
        reference::render(&solid, &Settings::new(W, H), None).unwrap_or_else(|e| panic!("{e}"));
    let (solid_frame, _) = gpu_hdr(gpu, &solid, &[]);
    let mb = metrics::compare(&truth, &blended, 1.0).unwrap();
    let mo = metrics::compare(&truth, &opaque, 1.0).unwrap();
    // RMSE over the pixels where the block shows (the frames differ by > 0.01)
    let seen: Vec<usize> = (0..truth.pixels.len())
        .filter(|&i| (0..3).any(|c| (blended[i][c] - opaque[i][c]).abs() > 0.01))
        .collect();
    let rmse = |img: &[[f32; 3]], truth: &reference::Image| {
        let sum: f64 = seen
            .iter()
            .flat_map(|&i| (0..3).map(move |c| (i, c)))
            .map(|(i, c)| ((img[i][c] - truth.pixels[i][c]) as f64).powi(2))
            .sum();
        (sum / (3 * seen.len().max(1)) as f64).sqrt()
    };
    let (rb, ro) = (rmse(&blended, &truth), rmse(&opaque, &truth));
    let rs = rmse(&solid_frame, &solid_truth);
    println!(
        "cornell, tall block at alpha 0.4: whole image blended FLIP {:.4}, RMSE {:.4}; drawn opaque {:.4}, {:.4}; over the {} pixels where the block shows, RMSE {rb:.4} blended, {ro:.4} opaque ({rs:.4} there with the block solid, against its own reference)",
        mb.flip_mean,
        mb.rmse,
        mo.flip_mean,
        mo.rmse,
        seen.len()
    );
    assert!(
        seen.len() > 200,
        "the block should cover the frame's middle"
    );
    assert!(
        rb <= 0.9 * ro,
        "blending should lower the block's RMSE by at least a tenth"
    );
    assert!(
        mb.flip_mean <= mo.flip_mean && mb.rmse <= mo.rmse,
        "blending must not raise the whole image's error"
    );
}

/// The fog pass is what makes the frame match a foggy reference: on the `fog` scene,
/// turning it off (`fog.foginess=0`) must at least double the RMSE and raise FLIP
/// by a third. (Measured at 160x90: RMSE 0.047 against 0.129, FLIP 0.155 against
/// 0.230; the FLIP left is mostly the frame's own error away from the fog, e.g. the
/// pillars' shadows on the floor, which the voxel gather softens.)
#[test]
fn fog_pass_brings_a_foggy_frame_to_the_reference() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::builtin("fog").unwrap();
    assert!(scene.fog_density > 0.0);
    let truth =
        reference::render(&scene, &Settings::new(W, H), None).unwrap_or_else(|e| panic!("{e}"));
    let (with, gpu) = gpu_hdr(gpu, &scene, &[]);
    let (without, _) = gpu_hdr(gpu, &scene, &["fog.foginess=0".to_string()]);
    let m = metrics::compare(&truth, &with, 1.0).unwrap();
    let m0 = metrics::compare(&truth, &without, 1.0).unwrap();
    println!(
        "fog scene: with the fog pass FLIP {:.4}, RMSE {:.4}; without FLIP {:.4}, RMSE {:.4}",
        m.flip_mean, m.rmse, m0.flip_mean, m0.rmse
    );
    assert!(
        m.rmse * 2.0 <= m0.rmse && m.flip_mean * 4.0 / 3.0 <= m0.flip_mean,
        "the fog pass should halve the RMSE and cut FLIP by a quarter against the reference"
    );
}

/// Custom falloffs end to end: `diorama` (nine lights) and `cornell` (one) with
/// every light's falloff switched from the default linear to `Smooth` and to a
/// `Curve` of knots. The change a curve makes to the frame must follow the change it
/// makes to the reference: the RMS of the two changes' difference at most half the
/// RMS of the reference's change (a splat that ignored the curve would score 1), and
/// the mean changes within a quarter of each other. Measured at 160x90: ratios 0.38
/// and 0.36 on diorama, 0.16 and 0.36 on cornell; mean changes within 16%.
#[test]
fn custom_falloffs_change_the_frame_as_they_change_the_reference() {
    use voxlight::scene::Falloff;
    let mut gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let grey = |a: &[f32; 3], b: &[f32; 3]| (a[0] + a[1] + a[2] - b[0] - b[1] - b[2]) as f64 / 3.0;
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    for name in ["diorama", "cornell"] {
        let linear = Scene::builtin(name).unwrap();
        let (linear_frame, g) = gpu_hdr(gpu, &linear, &[]);
        gpu = g;
        let linear_truth = reference::render(&linear, &Settings::new(W, H), None)
            .unwrap_or_else(|e| panic!("{e}"));
        for falloff in [
            Falloff::Smooth,
            Falloff::Curve(vec![1.0, 0.95, 0.8, 0.5, 0.2, 0.05, 0.0]),
        ] {
            let mut scene = linear.clone();
            for l in &mut scene.lights {
                l.falloff = falloff.clone();
            }
            scene.validate().unwrap_or_else(|e| panic!("{e}"));
            let truth = reference::render(&scene, &Settings::new(W, H), None)
                .unwrap_or_else(|e| panic!("{e}"));
            let (frame, g) = gpu_hdr(gpu, &scene, &[]);
            gpu = g;
            let d_truth: Vec<f64> = (truth.pixels.iter().zip(&linear_truth.pixels))
                .map(|(a, b)| grey(a, b))
                .collect();
            let d_frame: Vec<f64> = frame
                .iter()
                .zip(&linear_frame)
                .map(|(a, b)| grey(a, b))
                .collect();
            let miss: Vec<f64> = d_truth.iter().zip(&d_frame).map(|(a, b)| a - b).collect();
            let ratio = rms(&miss) / rms(&d_truth);
            let (mt, mf) = (mean(&d_truth), mean(&d_frame));
            let m = metrics::compare(&truth, &frame, 1.0).unwrap();
            println!(
                "{name}, {falloff:?}: change RMS {:.4} in the reference, {:.4} in the frame, \
                 missed {:.4} (ratio {ratio:.3}); mean change {mt:+.4} and {mf:+.4} ({:.1}% apart); \
                 FLIP {:.4}, RMSE {:.4} against its reference",
                rms(&d_truth),
                rms(&d_frame),
                rms(&miss),
                100.0 * (mf - mt).abs() / mt.abs(),
                m.flip_mean,
                m.rmse
            );
            assert!(
                ratio <= 0.5,
                "{name}, {falloff:?}: the frame's change misses {ratio:.3} of the reference's"
            );
            assert!(
                (mf - mt).abs() <= 0.25 * mt.abs(),
                "{name}, {falloff:?}: mean change {mf} in the frame, {mt} in the reference"
            );
        }
    }
}

/// Glow lights end to end: a hot block floating over `diorama`'s floor, in front of
/// its back wall, first emissive only, then with a glow of 3 world units. The change
/// the glow makes to the frame must follow the change it makes to the reference, as
/// the falloff curves' must: the RMS of the two changes' difference at most half the
/// reference's change (a frame without the glow scores 1), the mean changes within
/// half of each other. Measured at 160x90: ratio 0.482, mean change +0.0034 in the
/// frame against +0.0064 in the reference (0.392 and +0.0039 with the glow's
/// shadows off, `shadow.glow_shadows=false`: the march toward the block from the
/// voxels around it darkens them as a point light's does). The wall a world unit behind the block,
/// closer than one of the light volume's 8 slices over the scene's depth, takes the
/// light the frame misses; with the block 2.5 units from the wall the mean changes
/// agree within 10% (+0.0011 and +0.0010), but the change is smaller and the ratio
/// 0.649. (A glow hugging a wall, the diorama's sign, is a known failure:
/// `tests/failures.rs`.)
#[test]
fn a_glow_changes_the_frame_as_it_changes_the_reference() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut plain = Scene::builtin("diorama").unwrap();
    let mut block = voxlight::scene::Object::new(voxlight::scene::Shape::Box {
        size: [1.2, 0.6, 1.0],
    });
    block.transform.translation = [-4.0, 2.5, -1.5];
    block.material.albedo = [0.3, 0.3, 0.3];
    block.material.emissive = [3.0, 1.2, 0.3];
    plain.objects.push(block);
    plain.validate().unwrap_or_else(|e| panic!("{e}"));
    let mut glowing = plain.clone();
    glowing.objects.last_mut().unwrap().material.glow = 3.0;
    glowing.validate().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(glowing.glows().len(), 1);
    let c = glow_change(gpu, "diorama, a hot block's glow", &plain, &glowing).0;
    assert!(
        c.lit > 200,
        "the glow lights {} pixels of the reference",
        c.lit
    );
    assert!(
        c.ratio <= 0.5,
        "the frame's change misses {:.3} of the reference's",
        c.ratio
    );
    assert!(
        (c.mean_frame - c.mean_truth).abs() <= 0.5 * c.mean_truth.abs(),
        "mean change {} in the frame, {} in the reference",
        c.mean_frame,
        c.mean_truth
    );
}

#[test]
fn default_settings_stay_within_recorded_error() {
    let mut gpu = Some(Gpu::new().unwrap_or_else(|e| panic!("{e}")));
    let mut failures = Vec::new();
    for &(name, gather, smear) in MEASURED {
        let scene = Scene::builtin(name).unwrap();
        let mut settings = Settings::new(W, H);
        settings.terms = Terms {
            fog: scene.fog_density > 0.0,
            ..Terms::ALL
        };
        let truth = reference::render(&scene, &settings, None).unwrap_or_else(|e| panic!("{e}"));
        for (technique, [flip_measured, rmse_measured]) in [("gather", gather), ("smear", smear)] {
            let set = [format!("shadow.technique={technique}")];
            let (hdr, back) = gpu_hdr(gpu.take().unwrap(), &scene, &set);
            gpu = Some(back);
            let m = metrics::compare(&truth, &hdr, 1.0).unwrap();
            println!(
                "{name} ({technique}): FLIP mean {:.4} (limit {:.4}), RMSE {:.4} (limit {:.4}), SSIM {:.4}, PSNR {:.2} dB",
                m.flip_mean,
                limit(flip_measured),
                m.rmse,
                limit(rmse_measured),
                m.ssim,
                m.psnr
            );
            if m.flip_mean > limit(flip_measured) || m.rmse > limit(rmse_measured) {
                failures.push(format!("{name} ({technique})"));
            }
        }
    }
    assert!(failures.is_empty(), "accuracy got worse on {failures:?}");
}
