//! Anti-aliasing: the `aa` node's MLAA (`--set aa.technique=mlaa`) on the GPU against
//! the same passes on the CPU, and against the same frame rendered at 4x4 times the
//! size and box-filtered: the image anti-aliasing aims at, each pixel the mean of the
//! same lighting over its area.

mod common;

use voxlight::graph::{texel::decode_f16, Gpu};
use voxlight::lightvol::{mlaa_cpu, MlaaParams, FOGGED, HDR_AA};
use voxlight::scene::Scene;

const W: u32 = 160;
const H: u32 = 90;

fn frame(gpu: Gpu, scene: &Scene, w: u32, h: u32, settings: &[&str]) -> (Vec<[f32; 3]>, Gpu) {
    let settings: Vec<String> = settings.iter().map(|s| s.to_string()).collect();
    common::hdr_frame(gpu, scene, w, h, &settings)
}

fn box_filter(img: &[[f32; 3]], w: u32, h: u32, s: u32) -> Vec<[f32; 3]> {
    let mut out = vec![[0.0f32; 3]; (w * h) as usize];
    for y in 0..h * s {
        for x in 0..w * s {
            let p = img[(y * w * s + x) as usize];
            let o = &mut out[((y / s) * w + x / s) as usize];
            for c in 0..3 {
                o[c] += p[c] / (s * s) as f32;
            }
        }
    }
    out
}

fn grey(p: &[f32; 3]) -> f32 {
    (p[0] + p[1] + p[2]) / 3.0
}

/// RMSE (of the channels' mean) of `a` against `b` over the pixels `mask` keeps.
fn rmse(a: &[[f32; 3]], b: &[[f32; 3]], mask: &[bool]) -> f32 {
    let (mut s, mut n) = (0.0f64, 0);
    for ((p, q), &m) in a.iter().zip(b).zip(mask) {
        if m {
            s += ((grey(p) - grey(q)) as f64).powi(2);
            n += 1;
        }
    }
    (s / n.max(1) as f64).sqrt() as f32
}

/// The node's three passes give what `mlaa_cpu` gives for the frame it reads (the
/// fog node's output, read back), within half-float rounding of the output.
#[test]
fn mlaa_on_the_gpu_matches_the_cpu_passes() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::builtin("diorama").unwrap();
    let mut g = voxlight::standard_graph(&scene, W, H).unwrap();
    voxlight::apply_settings(&mut g, &["aa.technique=mlaa".to_string()])
        .unwrap_or_else(|e| panic!("{e}"));
    let mut cg = g
        .compile(&gpu, &[FOGGED.name(), HDR_AA.name()])
        .unwrap_or_else(|e| panic!("{e}"));
    cg.run(&gpu).unwrap_or_else(|e| panic!("{e}"));
    let rgba = |v: Vec<f32>| -> Vec<[f32; 4]> {
        v.chunks_exact(4)
            .map(|p| [p[0], p[1], p[2], p[3]])
            .collect()
    };
    let input = rgba(decode_f16(&cg.read_texture(&gpu, FOGGED, 0).unwrap()));
    let output = rgba(decode_f16(&cg.read_texture(&gpu, HDR_AA, 0).unwrap()));
    let cpu = mlaa_cpu(&input, W, H, &MlaaParams::default());
    let (edges, want) = (cpu.edges, cpu.image);
    let (mut worst, mut blended) = (0.0f32, 0);
    for (i, (got, want)) in output.iter().zip(&want).enumerate() {
        if want != &input[i] {
            blended += 1;
        }
        for c in 0..3 {
            let e = (got[c] - want[c]).abs() / want[c].abs().max(1.0);
            worst = worst.max(e);
        }
    }
    let n_edges = edges.iter().filter(|e| e[0] || e[1]).count();
    println!("MLAA, diorama {W}x{H}: {n_edges} edge pixels, {blended} pixels blended; worst GPU-CPU difference {worst:.2e}");
    assert!(blended > 100, "only {blended} pixels blended");
    // half floats: 2^-11 relative
    assert!(worst <= 1e-3, "GPU and CPU MLAA differ by {worst}");
}

/// Against the frame rendered at 4x4 the size and box-filtered: on the pixels the
/// plain frame gets wrong there (off by more than 0.01, its aliased edges), MLAA must
/// lower the RMSE by at least 2% on each scene, and over the whole image it must not
/// raise it by more than 1%. Measured at 160x90: edge pixels 0.0775 -> 0.0675 (slab),
/// 0.1815 -> 0.1710 (cornell), 0.0820 -> 0.0786 (diorama); whole images 0.0068 ->
/// 0.0068, 0.0310 -> 0.0299, 0.0193 -> 0.0187.
#[test]
fn mlaa_brings_edges_toward_the_box_filtered_frame() {
    let mut gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    for name in ["slab", "cornell", "diorama"] {
        let scene = Scene::builtin(name).unwrap();
        let (fine, g) = frame(gpu, &scene, 4 * W, 4 * H, &[]);
        let (none, g) = frame(g, &scene, W, H, &[]);
        let (mlaa, g) = frame(g, &scene, W, H, &["aa.technique=mlaa"]);
        gpu = g;
        let target = box_filter(&fine, W, H, 4);
        let edges: Vec<bool> = none
            .iter()
            .zip(&target)
            .map(|(a, b)| (grey(a) - grey(b)).abs() > 0.01)
            .collect();
        let all = vec![true; edges.len()];
        let (e0, e1) = (rmse(&none, &target, &edges), rmse(&mlaa, &target, &edges));
        let (a0, a1) = (rmse(&none, &target, &all), rmse(&mlaa, &target, &all));
        println!(
            "{name}: {} aliased pixels; RMSE against the box-filtered 4x frame there {e0:.4} without AA, {e1:.4} with MLAA; whole image {a0:.4}, {a1:.4}",
            edges.iter().filter(|e| **e).count()
        );
        assert!(e1 <= 0.98 * e0, "{name}: edges {e1} with MLAA against {e0}");
        assert!(
            a1 <= 1.01 * a0,
            "{name}: whole image {a1} with MLAA against {a0}"
        );
    }
}
