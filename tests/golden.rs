//! Golden images: `diorama`, `cornell` and `fog` at 320x180 against committed references,
//! compared with NVIDIA's FLIP (the metric wgpu's own image tests use).
//!
//! Every run writes `tests/reference/NAME-actual.png` and `NAME-difference.png` (the
//! FLIP error map, git-ignored) so a failure is something to look at. A missing
//! reference is an error; `VOXLIGHT_BLESS=1 cargo test --test golden` writes it (and
//! fails: a bless run compares nothing).

use std::path::PathBuf;

/// Mean FLIP error allowed. lavapipe and hardware GPUs differ in filtering and fp16
/// rounding by far less than this; a lighting change (a shadow, a light's falloff)
/// moves the mean above it.
const MEAN_FLIP_MAX: f32 = 0.02;

fn golden(name: &str) {
    let gpu = voxlight::graph::Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = voxlight::scene::Scene::builtin(name).unwrap();
    let (w, h) = (320u32, 180u32);
    let rgba = voxlight::render(gpu, &scene, w, h, &[]).unwrap_or_else(|e| panic!("{e}"));
    let rgb: Vec<u8> = rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/reference");
    let expected = dir.join(format!("{name}.png"));
    let actual = dir.join(format!("{name}-actual.png"));
    image::RgbImage::from_raw(w, h, rgb.clone())
        .unwrap()
        .save(&actual)
        .unwrap();
    let bless = std::env::var("VOXLIGHT_BLESS").is_ok_and(|v| v == "1");
    if bless {
        // blessing makes the comparison below trivially pass: never in CI
        assert!(
            std::env::var_os("CI").is_none(),
            "VOXLIGHT_BLESS=1 with CI set: references are blessed by hand, not in CI"
        );
        std::fs::copy(&actual, &expected).unwrap();
        // a bless run compares nothing, so it must not count as a pass
        panic!(
            "blessed {}; look at it, then run the test again without VOXLIGHT_BLESS",
            expected.display()
        );
    }
    let reference = image::open(&expected)
        .unwrap_or_else(|e| panic!("missing reference {} ({e}); run VOXLIGHT_BLESS=1 cargo test --test golden to create it", expected.display()))
        .to_rgb8();
    assert_eq!(reference.dimensions(), (w, h), "reference size");
    let r = nv_flip::FlipImageRgb8::with_data(w, h, reference.as_raw());
    let t = nv_flip::FlipImageRgb8::with_data(w, h, &rgb);
    let err = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let diff = err.apply_color_lut(&nv_flip::magma_lut());
    image::RgbImage::from_raw(w, h, diff.to_vec())
        .unwrap()
        .save(dir.join(format!("{name}-difference.png")))
        .unwrap();
    let mut pool = nv_flip::FlipPool::from_image(&err);
    let mean = pool.mean();
    let p95 = pool.get_percentile(0.95, true);
    println!("{name}: FLIP mean {mean:.5}, p95 {p95:.5} (limit mean {MEAN_FLIP_MAX})");
    assert!(
        mean <= MEAN_FLIP_MAX,
        "{name}: FLIP mean {mean} > {MEAN_FLIP_MAX}; see {}",
        actual.display()
    );
}

#[test]
fn diorama_matches_reference() {
    golden("diorama");
}

#[test]
fn cornell_matches_reference() {
    golden("cornell");
}

/// The fog node's output, through the whole frame.
#[test]
fn fog_matches_reference() {
    golden("fog");
}

/// The limit can fail: the same frame with the shadows taken out
/// (`shadow.technique=unshadowed`, the leaking splat) is far from the golden
/// `diorama`, as is one with the lights' falloff range changed.
#[test]
fn a_lighting_change_fails_the_limit() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/reference");
    let reference = image::open(dir.join("diorama.png"))
        .unwrap_or_else(|e| panic!("missing reference diorama.png ({e})"))
        .to_rgb8();
    let (w, h) = (320u32, 180u32);
    let mut gpu = Some(voxlight::graph::Gpu::new().unwrap_or_else(|e| panic!("{e}")));
    for (what, settings, scene_edit) in [
        (
            "no shadows",
            vec!["shadow.technique=unshadowed".to_string()],
            1.0f32,
        ),
        ("lights reaching 20% further", vec![], 1.2),
    ] {
        let mut scene = voxlight::scene::Scene::builtin("diorama").unwrap();
        for l in &mut scene.lights {
            l.radius *= scene_edit;
        }
        let mut g = voxlight::standard_graph(&scene, w, h).unwrap();
        voxlight::apply_settings(&mut g, &settings).unwrap_or_else(|e| panic!("{e}"));
        let mut r = voxlight::Renderer::new(gpu.take().unwrap(), g, [w, h])
            .unwrap_or_else(|e| panic!("{e}"));
        r.frame().unwrap();
        let rgba = r.read_output().unwrap();
        gpu = Some(r.into_gpu());
        let rgb: Vec<u8> = rgba
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        let err = nv_flip::flip(
            nv_flip::FlipImageRgb8::with_data(w, h, reference.as_raw()),
            nv_flip::FlipImageRgb8::with_data(w, h, &rgb),
            nv_flip::DEFAULT_PIXELS_PER_DEGREE,
        );
        let mean = nv_flip::FlipPool::from_image(&err).mean();
        println!(
            "diorama, {what}: FLIP mean {mean:.4} against the golden image (limit {MEAN_FLIP_MAX})"
        );
        assert!(
            mean > MEAN_FLIP_MAX,
            "{what}: FLIP {mean} within the limit {MEAN_FLIP_MAX}: the limit cannot see it"
        );
    }
}
