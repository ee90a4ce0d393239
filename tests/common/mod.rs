//! Helpers shared by the root crate's GPU tests.
// each test binary uses its own subset of the helpers
#![allow(dead_code)]

pub mod glow;

use voxlight::graph::Gpu;
use voxlight::scene::Scene;

/// The standard frame's linear HDR output (RGB per pixel) for `scene` at `w` x `h`
/// with `settings` (`--set` texts) applied.
pub fn hdr_frame(
    gpu: Gpu,
    scene: &Scene,
    w: u32,
    h: u32,
    settings: &[String],
) -> (Vec<[f32; 3]>, Gpu) {
    let mut g = voxlight::standard_graph(scene, w, h).unwrap();
    voxlight::apply_settings(&mut g, settings).unwrap_or_else(|e| panic!("{e}"));
    let mut r = voxlight::Renderer::new(gpu, g, [w, h]).unwrap();
    r.frame().unwrap();
    let hdr = r
        .read_hdr()
        .unwrap()
        .chunks_exact(4)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    (hdr, r.into_gpu())
}

/// A box of `size` at `at` lit by its own emission alone (black albedo, no specular):
/// a scene of these looks the same in the frame and the reference.
pub fn glowing(size: [f32; 3], at: [f32; 3], emissive: [f32; 3]) -> voxlight::scene::Object {
    use voxlight::scene::{Object, Shape, Transform};
    let mut o = Object::new(Shape::Box { size });
    o.transform = Transform {
        translation: at,
        ..Default::default()
    };
    o.material.albedo = [0.0; 3];
    o.material.specular = 0.0;
    o.material.emissive = emissive;
    o
}

/// The standard frame's linear HDR output (RGBA per pixel) at `w` x `h`, rendered at
/// `ss` x `ss` the size and averaged down (as the reference's supersampled pixels
/// are), with `settings` (`--set` texts) applied.
pub fn supersampled_frame(
    gpu: Gpu,
    scene: &Scene,
    [w, h]: [u32; 2],
    ss: u32,
    settings: &[String],
) -> (Vec<f32>, Gpu) {
    let (bw, bh) = (w * ss, h * ss);
    let mut g = voxlight::standard_graph(scene, bw, bh).unwrap();
    voxlight::apply_settings(&mut g, settings).unwrap_or_else(|e| panic!("{e}"));
    let mut r = voxlight::Renderer::new(gpu, g, [bw, bh]).unwrap();
    r.frame().unwrap();
    let big = r.read_hdr().unwrap();
    let mut out = vec![0.0f32; (w * h * 4) as usize];
    for y in 0..bh {
        for x in 0..bw {
            let (i, o) = (
                ((y * bw + x) * 4) as usize,
                (((y / ss) * w + x / ss) * 4) as usize,
            );
            for c in 0..4 {
                out[o + c] += big[i + c] / (ss * ss) as f32;
            }
        }
    }
    (out, r.into_gpu())
}

/// How an effect's change to the frame follows its change to the reference, in grey
/// (the mean of RGB): the frame with and without it (RGBA, as
/// [`supersampled_frame`] gives) against the reference's images with and without it.
#[derive(Debug)]
pub struct Change {
    /// RMS of the reference's change.
    pub reference: f64,
    /// RMS of the frame's change.
    pub frame: f64,
    /// RMS of what the frame's change misses of the reference's.
    pub missed: f64,
    /// Pixels the reference's change moves by more than 0.01.
    pub changed: usize,
    /// RMS difference of the two images without the effect.
    pub base: f64,
}

impl Change {
    /// `missed / reference`: 0 where the frame follows the reference exactly, 1 for a
    /// frame without the effect.
    pub fn ratio(&self) -> f64 {
        self.missed / self.reference
    }
}

/// The [`Change`] of `with` over `without` (frames, RGBA) against `truth` over
/// `truth_without` (reference images).
pub fn change(
    with: &[f32],
    without: &[f32],
    truth: &voxlight::reference::Image,
    truth_without: &voxlight::reference::Image,
) -> Change {
    let grey = |p: &[f32]| (p[0] + p[1] + p[2]) as f64 / 3.0;
    let n = truth.pixels.len();
    let d_ref: Vec<f64> = (0..n)
        .map(|i| grey(&truth.pixels[i]) - grey(&truth_without.pixels[i]))
        .collect();
    let d_frame: Vec<f64> = (0..n)
        .map(|i| grey(&with[i * 4..i * 4 + 3]) - grey(&without[i * 4..i * 4 + 3]))
        .collect();
    let base: Vec<f64> = (0..n)
        .map(|i| grey(&without[i * 4..i * 4 + 3]) - grey(&truth_without.pixels[i]))
        .collect();
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let miss: Vec<f64> = d_ref.iter().zip(&d_frame).map(|(a, b)| a - b).collect();
    Change {
        reference: rms(&d_ref),
        frame: rms(&d_frame),
        missed: rms(&miss),
        changed: d_ref.iter().filter(|d| d.abs() > 0.01).count(),
        base: rms(&base),
    }
}

/// A scene lit by its own emission alone, seen from `(0, 0, 10)`: a dim wall 16 units
/// away with 15 bright tiles on it, a box 10 away and one 6 away (the last object).
pub fn glowing_stage() -> Scene {
    let mut objects = vec![glowing([20.0, 12.0, 0.2], [0.0, 0.0, -6.1], [0.05; 3])];
    for (i, x) in [-5.0f32, -2.5, 0.0, 2.5, 5.0].iter().enumerate() {
        for (j, y) in [-2.0f32, 0.5, 3.0].iter().enumerate() {
            let c = [0.3 + 0.2 * (i % 3) as f32, 0.5, 0.3 + 0.3 * (j % 2) as f32];
            objects.push(glowing([1.0, 1.0, 0.2], [*x, *y, -5.9], c));
        }
    }
    objects.push(glowing([1.5, 1.5, 1.5], [1.0, -0.5, 0.0], [0.2, 0.9, 0.3]));
    objects.push(glowing([1.0, 1.0, 1.0], [-1.5, 0.8, 4.0], [0.9, 0.2, 0.1]));
    let mut s = Scene {
        objects,
        ..Default::default()
    };
    s.sky.intensity = 0.0;
    s.camera.position = [0.0, 0.0, 10.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s
}

/// Reference settings for [`glowing_stage`]: emission alone, `ss x ss` rays a pixel.
pub fn emission_only(w: u32, h: u32, ss: u32) -> voxlight::reference::Settings {
    voxlight::reference::Settings {
        terms: voxlight::reference::Terms {
            emissive: true,
            ..voxlight::reference::Terms::NONE
        },
        supersample: ss,
        ..voxlight::reference::Settings::new(w, h)
    }
}

/// An effect's [`Change`] with the transparent layers treated apart (`{node}.layers=2`)
/// and as one (`{node}.layers=1`): `with` and `without` rendered in the standard frame
/// at `size`, `ss x ss` supersampled, with `set` and the node's layers; the reference
/// lit by emission alone with `grid x grid` rays a pixel. The frame without the effect
/// is rendered with two layers.
pub fn layers_change(
    with: &Scene,
    without: &Scene,
    node: &str,
    set: &[String],
    size: [u32; 2],
    [ss, grid]: [u32; 2],
) -> [Change; 2] {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let settings = |layers: u32| {
        let mut v = set.to_vec();
        v.push(format!("{node}.layers={layers}"));
        v
    };
    let (two, gpu) = supersampled_frame(gpu, with, size, ss, &settings(2));
    let (one, gpu) = supersampled_frame(gpu, with, size, ss, &settings(1));
    let (base, _) = supersampled_frame(gpu, without, size, ss, &settings(2));
    let st = emission_only(size[0], size[1], grid);
    let truth = voxlight::reference::render(with, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let truth_without =
        voxlight::reference::render(without, &st, None).unwrap_or_else(|e| panic!("{e}"));
    [
        change(&two, &base, &truth, &truth_without),
        change(&one, &base, &truth, &truth_without),
    ]
}
