//! `voxlight compare` end to end on a tiny scene: a 2x2 sweep writes a complete
//! results.json, chart and report, and more gather samples mean less error.

use voxlight::compare::{compare, CompareConfig};
use voxlight::graph::Gpu;
use voxlight::scene::Scene;

/// An empty directory `voxlight-NAME-PID` under the system's temporary directory.
fn fresh_dir(name: &str) -> std::path::PathBuf {
    let out = std::env::temp_dir().join(format!("voxlight-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    out
}

/// A sweep of `vary` on `slab` at 96x54 (coverage too) into `out`, its reference
/// cached there.
fn slab_sweep(
    out: &std::path::Path,
    frames: usize,
    vary: Vec<(String, Vec<String>)>,
) -> CompareConfig {
    let (w, h) = (96, 54);
    CompareConfig {
        scene_name: "slab".into(),
        width: w,
        height: h,
        frames,
        warmup: 1,
        base: vec![
            format!("voxelize.width={w}"),
            format!("voxelize.height={h}"),
        ],
        vary,
        out: out.to_path_buf(),
        cache: out.join("cache"),
        reference: voxlight::reference::Settings::new(w, h),
        force: false,
        particles: Vec::new(),
    }
}

#[test]
fn two_by_two_sweep_reports_and_more_samples_reduce_error() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::builtin("slab").unwrap();
    let out = fresh_dir("compare");
    let cfg = slab_sweep(
        &out,
        2,
        vec![
            ("shadow.samples".into(), vec!["2".into(), "24".into()]),
            (
                "forward.normal_offset".into(),
                vec!["1.0".into(), "0.5".into()],
            ),
        ],
    );
    let mut seen = 0;
    let results = compare(&scene, &cfg, gpu, |_| seen += 1).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(seen, 4);

    for f in [
        "results.json",
        "chart.png",
        "chart.svg",
        "index.html",
        "reference.png",
        "reference.exr",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(v["scene"], "slab");
    assert!(v["adapter"].as_str().is_some_and(|a| !a.is_empty()));
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    for r in runs {
        for key in [
            "settings",
            "technique",
            "nodes",
            "frame_ms_median",
            "frame_ms_p95",
            "errors",
            "images",
            "params",
        ] {
            assert!(!r[key].is_null(), "run lacks {key}: {r}");
        }
        for term in ["full", "direct"] {
            for m in [
                "rmse",
                "rel_mse",
                "psnr",
                "ssim",
                "flip_mean",
                "flip_p95",
                "non_finite",
            ] {
                assert!(
                    r["errors"][term][m].is_number(),
                    "{term}.{m} missing in {r}"
                );
            }
        }
        for img in r["images"].as_object().unwrap().values() {
            assert!(out.join(img.as_str().unwrap()).is_file());
        }
        assert_eq!(r["technique"], "gather");
    }
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("chart.png") && html.contains("run003.png") && html.contains("<table"));

    // runs are the cartesian product in order: samples 2 first, then 24
    for offset in ["1.0", "0.5"] {
        let err = |samples: &str| {
            results
                .runs
                .iter()
                .find(|r| {
                    r.settings["shadow.samples"] == samples
                        && r.settings["forward.normal_offset"] == offset
                })
                .map(|r| r.errors.direct.rmse)
                .unwrap()
        };
        println!(
            "normal offset {offset}: direct-light RMSE with 2 samples {:.4}, with 24 samples {:.4}",
            err("2"),
            err("24")
        );
        assert!(
            err("24") < err("2"),
            "more gather samples must reduce the error"
        );
    }
}

#[test]
fn each_run_is_scored_at_its_own_exposure() {
    // The display metrics (FLIP, SSIM, PSNR) compare tonemapped images: a run that
    // sets tonemap.exposure must be scored as it shows, the reference tonemapped the
    // same way. The linear metrics do not depend on it.
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::builtin("slab").unwrap();
    let out = fresh_dir("exposure");
    let cfg = slab_sweep(
        &out,
        1,
        vec![("tonemap.exposure".into(), vec!["1".into(), "4".into()])],
    );
    let results = compare(&scene, &cfg, gpu, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let [a, b] = [&results.runs[0].errors.full, &results.runs[1].errors.full];
    println!(
        "exposure 1: FLIP {:.4}, RMSE {:.4}; exposure 4: FLIP {:.4}, RMSE {:.4}",
        a.flip_mean, a.rmse, b.flip_mean, b.rmse
    );
    assert_eq!(a.rmse, b.rmse, "the linear RMSE changed with the exposure");
    assert_ne!(a.flip_mean, b.flip_mean, "both runs scored at one exposure");
    let png = |i: usize| std::fs::read(out.join(&results.runs[i].images["render"])).unwrap();
    assert_ne!(png(0), png(1), "both run images written at one exposure");
    // reference.png is at exposure 1; the run at 4 gets the reference it was scored
    // against beside it, in the report too
    assert!(!results.runs[0].images.contains_key("reference"));
    let own = &results.runs[1].images["reference"];
    assert_eq!(own, "run001-reference.png");
    assert_ne!(
        std::fs::read(out.join(own)).unwrap(),
        std::fs::read(out.join("reference.png")).unwrap()
    );
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(
        html.contains("<img src=\"run001-reference.png\">"),
        "{html}"
    );

    // again into the same directory with --force and one run: the earlier sweep's
    // second run and a longer sweep's images go, a file of the user's stays
    std::fs::write(out.join("run1000.png"), b"stale").unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    let again = CompareConfig {
        vary: vec![("tonemap.exposure".into(), vec!["2".into()])],
        force: true,
        ..cfg
    };
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let results = compare(&scene, &again, gpu, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(results.runs.len(), 1);
    let mut runs: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("run"))
        .collect();
    runs.sort();
    // the earlier run 1's reference image went with it; this run at exposure 2 has its own
    assert_eq!(
        runs,
        ["run000-heatmap.png", "run000-reference.png", "run000.png"]
    );
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    let _ = std::fs::remove_dir_all(&out);
}

/// `compare --fluid`: the poured water is drawn in every run and laid over the
/// reference; the particles node's parameters can be swept like any other.
#[test]
fn a_sweep_with_particles_draws_them_and_varies_their_node() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::builtin("slab").unwrap();
    let out = fresh_dir("compare-particles");
    let mut cfg = slab_sweep(
        &out,
        1,
        vec![(
            "particles.resolution_scale".into(),
            vec!["0.5".into(), "1".into()],
        )],
    );
    cfg.particles = voxlight::fluid::pour_sprites(&scene, 0.3).unwrap_or_else(|e| panic!("{e}"));
    assert!(cfg.particles.len() > 1000, "{} poured", cfg.particles.len());
    let results = compare(&scene, &cfg, gpu, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(results.particles, cfg.particles.len());
    let [a, b] = [&results.runs[0].errors.full, &results.runs[1].errors.full];
    println!(
        "slab with {} particles: half-size layer FLIP {:.4} RMSE {:.4}, full-size FLIP {:.4} RMSE {:.4}",
        results.particles, a.flip_mean, a.rmse, b.flip_mean, b.rmse
    );
    assert!(a.rmse.is_finite() && b.rmse.is_finite());
    assert_ne!(a.rmse, b.rmse, "the layer's size did not reach the node");
    let json = std::fs::read_to_string(out.join("results.json")).unwrap();
    assert!(
        json.contains(&format!("\"particles\": {}", cfg.particles.len())),
        "{json}"
    );
}

/// One reference serves every run, so with particles their exposure cannot be varied
/// (the reference's particles move over one): refused before anything is rendered or
/// written, naming `--vary`.
#[test]
fn a_sweep_refuses_to_vary_the_particles_exposure() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::builtin("slab").unwrap();
    let out = fresh_dir("compare-shutter");
    let mut cfg = slab_sweep(
        &out,
        1,
        vec![("particles.shutter".into(), vec!["0".into(), "0.05".into()])],
    );
    cfg.particles = voxlight::fluid::pour_sprites(&scene, 0.3).unwrap_or_else(|e| panic!("{e}"));
    let Err(e) = compare(&scene, &cfg, gpu, |_| {}) else {
        panic!("a varied particles.shutter accepted");
    };
    let msg = e.to_string();
    assert!(
        msg.contains("--vary") && msg.contains("particles.shutter"),
        "{msg}"
    );
    assert!(!out.exists(), "the report directory was created");
}

/// A run with bloom is scored against the reference with the full-resolution bloom
/// the node approximates (`bloom_exact`), written beside it as its own reference: with
/// everything above 0 blooming at strength 1 (the frame about twice as bright), the
/// run's error stays within 1.5 times the run's without bloom (measured RMSE 0.0236
/// against 0.0198).
#[test]
fn a_run_with_bloom_is_scored_against_the_bloomed_reference() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::builtin("slab").unwrap();
    let out = fresh_dir("compare-bloom");
    let mut cfg = slab_sweep(
        &out,
        1,
        vec![("bloom.strength".into(), vec!["0".into(), "1".into()])],
    );
    cfg.base.push("bloom.threshold=0".into());
    let results = compare(&scene, &cfg, gpu, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let [a, b] = [&results.runs[0].errors.full, &results.runs[1].errors.full];
    println!(
        "slab: without bloom RMSE {:.4} FLIP {:.4}; with bloom (against the bloomed reference) RMSE {:.4} FLIP {:.4}",
        a.rmse, a.flip_mean, b.rmse, b.flip_mean
    );
    assert!(b.rmse < 1.5 * a.rmse, "{} against {}", b.rmse, a.rmse);
    assert!(!results.runs[0].images.contains_key("reference"));
    let own = &results.runs[1].images["reference"];
    assert_ne!(
        std::fs::read(out.join(own)).unwrap(),
        std::fs::read(out.join("reference.png")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// The reference lays particles over a still camera's image only: with a moving
/// camera a sweep with particles is refused, naming `camera.velocity`, before any
/// reference is rendered (none is cached).
#[test]
fn a_sweep_with_particles_refuses_a_moving_camera_before_rendering() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut scene = Scene::builtin("slab").unwrap();
    let out = fresh_dir("compare-moving-particles");
    let mut cfg = slab_sweep(
        &out,
        1,
        vec![("particles.resolution_scale".into(), vec!["0.5".into()])],
    );
    cfg.particles = voxlight::fluid::pour_sprites(&scene, 0.3).unwrap_or_else(|e| panic!("{e}"));
    scene.camera.velocity = [2.0, 0.0, 0.0];
    let Err(e) = compare(&scene, &cfg, gpu, |_| {}) else {
        panic!("a moving camera with particles accepted");
    };
    let msg = e.to_string();
    assert!(msg.contains("camera.velocity"), "{msg}");
    let cached = std::fs::read_dir(out.join("cache")).map_or(0, |d| d.count());
    assert_eq!(cached, 0, "a reference was rendered first");
    // a still camera, a moving object: refused as well
    scene.camera.velocity = [0.0; 3];
    scene.objects[0].velocity = [0.0, 1.0, 0.0];
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let Err(e) = compare(&scene, &cfg, gpu, |_| {}) else {
        panic!("a moving object with particles accepted");
    };
    assert!(e.to_string().contains("objects[].velocity"), "{e}");
    let cached = std::fs::read_dir(out.join("cache")).map_or(0, |d| d.count());
    assert_eq!(cached, 0, "a reference was rendered first");
    let _ = std::fs::remove_dir_all(&out);
}
