//! The reference and the pipeline tonemap alike, so their images compare fairly: the
//! GPU's sRGB output equals the CPU tonemap of the GPU's own HDR within one 8-bit step.

#[test]
fn the_curve_is_narkowiczs_aces_fit() {
    // f(x) = x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14), evaluated by hand, and
    // the 8-bit sRGB codes the reference writes for it
    for (x, f, code) in [
        (0.18f32, 0.266_899, 141u8),
        (0.5, 0.616_307, 206),
        (1.0, 0.803_797, 232),
        (2.0, 0.914_855, 245),
        (4.0, 0.973_417, 252),
    ] {
        let cpu = voxlight::lightvol::tonemap_cpu([x; 3], 1.0)[0];
        assert!((cpu - f).abs() < 1e-5, "{x}: {cpu} vs {f}");
        // exposure scales the input
        let half = voxlight::lightvol::tonemap_cpu([2.0 * x; 3], 0.5)[0];
        assert!(
            (half - f).abs() < 1e-5,
            "{x} at exposure 0.5: {half} vs {f}"
        );
        assert_eq!(voxlight::reference::tonemap([x; 3], 1.0), [code; 3], "{x}");
    }
    assert_eq!(voxlight::reference::tonemap([0.0; 3], 1.0), [0; 3]);
    // a NaN pixel is black on both sides, as the GPU's max(c, 0) makes it
    assert_eq!(
        voxlight::lightvol::tonemap_cpu([f32::NAN; 3], 1.0),
        [0.0; 3]
    );
    assert_eq!(voxlight::reference::tonemap([f32::NAN; 3], 1.0), [0; 3]);
    // the fit tends to 2.51 / 2.43 > 1: clamped to white
    assert_eq!(voxlight::reference::tonemap([1e6; 3], 1.0), [255; 3]);
}

#[test]
fn gpu_tonemap_matches_the_reference_tonemap() {
    for i in 0..=200 {
        let x = i as f32 * 0.05;
        let a = voxlight::lightvol::tonemap_cpu([x; 3], 1.3)[0];
        let b = voxlight::reference::filmic(x, 1.3);
        assert!((a - b).abs() < 1e-6, "{x}: {a} vs {b}");
    }
    let (hdr, ldr) = frame("1.3");
    let mut worst = 0i32;
    for (p, q) in hdr.chunks_exact(4).zip(ldr.chunks_exact(4)) {
        let cpu = voxlight::reference::tonemap([p[0], p[1], p[2]], 1.3);
        for c in 0..3 {
            worst = worst.max((cpu[c] as i32 - q[c] as i32).abs());
        }
    }
    println!("largest 8-bit difference between GPU and CPU tonemap: {worst}");
    assert!(worst <= 1, "{worst}");
}

#[test]
fn the_largest_exposure_saturates_instead_of_overflowing() {
    // at exposure 1e6 every lit pixel is past the curve's knee: white, not the
    // black or noise that inf / inf gave
    let mut g =
        voxlight::standard_graph(&voxlight::scene::Scene::builtin("cornell").unwrap(), 8, 8)
            .unwrap();
    assert!(
        voxlight::apply_settings(&mut g, &["tonemap.exposure=2e6".into()]).is_err(),
        "past the limit"
    );
    let (hdr, ldr) = frame("1e6");
    let (mut lit, mut white) = (0, 0);
    for (p, q) in hdr.chunks_exact(4).zip(ldr.chunks_exact(4)) {
        for c in 0..3 {
            if p[c] > 1e-4 {
                lit += 1;
                white += usize::from(q[c] == 255);
            }
        }
    }
    println!("exposure 1e6: {white} of {lit} lit channels white");
    assert!(lit > 1000 && white == lit, "{white} of {lit}");
}

/// `cornell` at 64x36 (coverage too) with `tonemap.exposure`: the linear HDR frame
/// (RGBA f32) and the tonemapped output (RGBA8 sRGB).
fn frame(exposure: &str) -> (Vec<f32>, Vec<u8>) {
    let gpu = voxlight::graph::Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = voxlight::scene::Scene::builtin("cornell").unwrap();
    let (w, h) = (64, 36);
    let mut g = voxlight::standard_graph(&scene, w, h).unwrap();
    voxlight::apply_settings(
        &mut g,
        &[
            "voxelize.width=64".into(),
            "voxelize.height=36".into(),
            format!("tonemap.exposure={exposure}"),
        ],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let mut r = voxlight::Renderer::new(gpu, g, [w, h]).unwrap();
    r.frame().unwrap();
    (r.read_hdr().unwrap(), r.read_output().unwrap())
}
