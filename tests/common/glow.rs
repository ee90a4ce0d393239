//! How a glow changes the frame against how it changes the reference (shared by
//! `tests/accuracy.rs` and `tests/failures.rs`).

use voxlight::graph::Gpu;
use voxlight::reference::{self, metrics, Settings};
use voxlight::scene::Scene;

pub const W: u32 = 160;
pub const H: u32 = 90;

/// The change a scene's glows make: `plain` and `glowing` differ only in glows.
pub struct GlowChange {
    /// RMS of the frame's change minus the reference's, over the RMS of the
    /// reference's change (0 tracks it exactly; a frame that ignored the glow scores 1).
    pub ratio: f64,
    /// Mean change (grey) in the reference and in the frame.
    pub mean_truth: f64,
    pub mean_frame: f64,
    /// Pixels of the reference brighter by more than 0.01.
    pub lit: usize,
}

/// Renders both scenes on the GPU and in the reference at 160x90 and compares the
/// changes; prints what it measured under `name`.
pub fn glow_change(gpu: Gpu, name: &str, plain: &Scene, glowing: &Scene) -> (GlowChange, Gpu) {
    glow_change_with(gpu, name, plain, glowing, &[])
}

/// [`glow_change`] with `settings` (`--set` texts) applied to both frames.
pub fn glow_change_with(
    gpu: Gpu,
    name: &str,
    plain: &Scene,
    glowing: &Scene,
    settings: &[String],
) -> (GlowChange, Gpu) {
    let grey = |a: &[f32; 3], b: &[f32; 3]| (a[0] + a[1] + a[2] - b[0] - b[1] - b[2]) as f64 / 3.0;
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (plain_frame, gpu) = super::hdr_frame(gpu, plain, W, H, settings);
    let (glow_frame, gpu) = super::hdr_frame(gpu, glowing, W, H, settings);
    let truth = |s: &Scene| {
        reference::render(s, &Settings::new(W, H), None).unwrap_or_else(|e| panic!("{e}"))
    };
    let (plain_truth, glow_truth) = (truth(plain), truth(glowing));
    let d_truth: Vec<f64> = (glow_truth.pixels.iter().zip(&plain_truth.pixels))
        .map(|(a, b)| grey(a, b))
        .collect();
    let d_frame: Vec<f64> = (glow_frame.iter().zip(&plain_frame))
        .map(|(a, b)| grey(a, b))
        .collect();
    let miss: Vec<f64> = d_truth.iter().zip(&d_frame).map(|(a, b)| a - b).collect();
    let c = GlowChange {
        ratio: rms(&miss) / rms(&d_truth),
        mean_truth: mean(&d_truth),
        mean_frame: mean(&d_frame),
        lit: d_truth.iter().filter(|&&d| d > 0.01).count(),
    };
    let m = metrics::compare(&glow_truth, &glow_frame, 1.0).unwrap();
    let m0 = metrics::compare(&plain_truth, &plain_frame, 1.0).unwrap();
    println!(
        "{name}: change RMS {:.4} in the reference ({} pixels brighter by 0.01), {:.4} in the \
         frame, missed {:.4} (ratio {:.3}); mean change {:+.4} and {:+.4}; FLIP {:.4}, RMSE {:.4} \
         against its reference (without the glow {:.4}, {:.4})",
        rms(&d_truth),
        c.lit,
        rms(&d_frame),
        rms(&miss),
        c.ratio,
        c.mean_truth,
        c.mean_frame,
        m.flip_mean,
        m.rmse,
        m0.flip_mean,
        m0.rmse
    );
    (c, gpu)
}
