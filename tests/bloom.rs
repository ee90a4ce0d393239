//! The bloom node's approximation against its ground truth: on the default scene's
//! frame, the low-resolution bloom (`bloom_cpu`, which the GPU test in
//! `lightvol/tests/bloom.rs` holds the node to) against the full-resolution gaussian
//! it stands for (`bloom_exact`), for buffers from a quarter of the frame's rows to
//! all of them. The light it adds matches within a fraction of a percent, and pixel
//! by pixel the coarser buffers drift further from the gaussian. Measured at 320x180:
//! relative RMS differences of the added light 0.0306 at 45 rows, 0.0115 at 80 (the
//! default's share of the frame's rows, 160 of 360) and 0 at 180.

use voxlight::graph::Gpu;
use voxlight::lightvol::{bloom_cpu, bloom_exact, BloomParams};
use voxlight::scene::Scene;

#[test]
fn the_low_resolution_bloom_follows_the_full_resolution_gaussian_on_diorama() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (w, h) = (320u32, 180u32);
    let scene = Scene::builtin("diorama").unwrap();
    let g = voxlight::standard_graph(&scene, w, h).unwrap();
    let mut r = voxlight::Renderer::new(gpu, g, [w, h]).unwrap();
    r.frame().unwrap();
    let hdr: Vec<[f32; 4]> = r
        .read_hdr()
        .unwrap()
        .chunks(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect();
    let rgb: Vec<[f32; 3]> = hdr.iter().map(|c| [c[0], c[1], c[2]]).collect();
    let above = hdr
        .iter()
        .filter(|c| c[0].max(c[1]).max(c[2]) > 0.5)
        .count();
    let mut errors = Vec::new();
    for rows in [45u32, 80, 180] {
        let params = BloomParams {
            strength: 0.5,
            threshold: 0.5,
            sigma: 4.0,
            height: rows,
        };
        let got = bloom_cpu(&hdr, [w, h], &params);
        let want = bloom_exact(&rgb, [w, h], &params);
        let (mut added, mut truth, mut e2, mut t2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for i in 0..rgb.len() {
            for c in 0..3 {
                let a = (got[i][c] - hdr[i][c]) as f64;
                let b = (want[i][c] - rgb[i][c]) as f64;
                added += a;
                truth += b;
                e2 += (a - b) * (a - b);
                t2 += b * b;
            }
        }
        let rel = (e2 / t2).sqrt();
        println!(
            "diorama {w}x{h}, {above} pixels above 0.5: a buffer of {rows} rows adds {:.4} of the gaussian's light, relative RMS difference {rel:.4}",
            added / truth
        );
        assert!(truth > 10.0, "too little light blooms ({truth})");
        assert!(
            (added / truth - 1.0).abs() < 0.01,
            "{added} against {truth}"
        );
        errors.push(rel);
    }
    // all the rows: the gaussian itself
    assert!(errors[2] < 1e-4, "{errors:?}");
    // the default's share of the rows (160 of 360): within 5% of the gaussian
    assert!(errors[1] < 0.05, "{errors:?}");
    assert!(errors[0] > errors[1], "{errors:?}");
}
