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
