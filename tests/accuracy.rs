//! Accuracy regression limits: every built-in scene, default settings, against the CPU
//! reference. The limits are the values measured when they were set plus a margin
//! (15% + 0.002), so accuracy cannot silently get worse; an improvement is recorded by
//! lowering them (the test prints the current values).

use voxlight::graph::Gpu;
use voxlight::reference::{self, metrics, Settings, Terms};
use voxlight::scene::Scene;

const W: u32 = 160;
const H: u32 = 90;

/// (scene, measured FLIP mean, measured RMSE) at 160x90, default settings.
const MEASURED: &[(&str, f32, f32)] = &[
    ("diorama", 0.1699, 0.0572),
    ("cornell", 0.0713, 0.0546),
    ("single_box", 0.0104, 0.0055),
    ("slab", 0.0169, 0.0102),
];

fn limit(measured: f32) -> f32 {
    measured * 1.15 + 0.002
}

#[test]
fn default_settings_stay_within_recorded_error() {
    let mut gpu = Some(Gpu::new().unwrap_or_else(|e| panic!("{e}")));
    let mut failures = Vec::new();
    for &(name, flip_measured, rmse_measured) in MEASURED {
        let scene = Scene::builtin(name).unwrap();
        let mut settings = Settings::new(W, H);
        settings.terms = Terms {
            fog: scene.fog_density > 0.0,
            ..Terms::ALL
        };
        let truth = reference::render(&scene, &settings, None).unwrap_or_else(|e| panic!("{e}"));
        let g = voxlight::standard_graph(&scene, W, H).unwrap();
        let mut r = voxlight::Renderer::new(gpu.take().unwrap(), g, [W, H]).unwrap();
        r.frame().unwrap();
        let hdr: Vec<[f32; 3]> = r
            .read_hdr()
            .unwrap()
            .chunks_exact(4)
            .map(|p| [p[0], p[1], p[2]])
            .collect();
        let m = metrics::compare(&truth, &hdr, 1.0).unwrap();
        println!(
            "{name}: FLIP mean {:.4} (limit {:.4}), RMSE {:.4} (limit {:.4}), SSIM {:.4}, PSNR {:.2} dB",
            m.flip_mean,
            limit(flip_measured),
            m.rmse,
            limit(rmse_measured),
            m.ssim,
            m.psnr
        );
        if m.flip_mean > limit(flip_measured) || m.rmse > limit(rmse_measured) {
            failures.push(name);
        }
        gpu = Some(r.into_gpu());
    }
    assert!(failures.is_empty(), "accuracy got worse on {failures:?}");
}
