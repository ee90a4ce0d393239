//! The reference and the pipeline tonemap alike, so their images compare fairly: the
//! GPU's sRGB output equals the CPU tonemap of the GPU's own HDR within one 8-bit step.

#[test]
fn gpu_tonemap_matches_the_reference_tonemap() {
    for i in 0..=200 {
        let x = i as f32 * 0.05;
        let a = voxlight::lightvol::tonemap_cpu([x; 3], 1.3)[0];
        let b = voxlight::reference::filmic(x, 1.3);
        assert!((a - b).abs() < 1e-6, "{x}: {a} vs {b}");
    }
    let gpu = voxlight::graph::Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = voxlight::scene::Scene::builtin("cornell").unwrap();
    let (w, h) = (64, 36);
    let mut g = voxlight::standard_graph(&scene, w, h).unwrap();
    voxlight::apply_settings(
        &mut g,
        &[
            "voxelize.width=64".into(),
            "voxelize.height=36".into(),
            "tonemap.exposure=1.3".into(),
        ],
    )
    .unwrap();
    let mut r = voxlight::Renderer::new(gpu, g, [w, h]).unwrap();
    r.frame().unwrap();
    let ldr = r.read_output().unwrap();
    let hdr = r.read_hdr().unwrap();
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
