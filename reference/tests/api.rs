//! Settings validation, reproducibility, the cache and the writers.

use std::path::PathBuf;
use std::sync::Mutex;

use voxlight_reference::{
    cache_path, read_image, render, render_cached, tonemap, write_exr, write_image, write_png,
    RefError, Settings, Terms,
};
use voxlight_scene::Scene;

fn temp_dir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("voxlight-reference-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn field_of(err: RefError) -> &'static str {
    match err {
        RefError::InvalidSetting { field, .. } => field,
        other => panic!("expected InvalidSetting, got {other}"),
    }
}

#[test]
fn bad_settings_are_named() {
    let scene = Scene::builtin("single_box").unwrap();
    let cases: Vec<(Settings, &str)> = vec![
        (Settings::new(0, 4), "width"),
        (Settings::new(4, 0), "height"),
        (
            Settings {
                target_rel_error: f32::NAN,
                ..Settings::new(4, 4)
            },
            "target_rel_error",
        ),
        (
            Settings {
                target_rel_error: 0.0,
                ..Settings::new(4, 4)
            },
            "target_rel_error",
        ),
        (
            Settings {
                error_floor: -1.0,
                ..Settings::new(4, 4)
            },
            "error_floor",
        ),
        (
            Settings {
                min_samples: 1,
                ..Settings::new(4, 4)
            },
            "min_samples",
        ),
        (
            Settings {
                max_samples: 3,
                ..Settings::new(4, 4)
            },
            "max_samples",
        ),
        (
            Settings {
                batch: 0,
                ..Settings::new(4, 4)
            },
            "batch",
        ),
        (
            Settings {
                supersample: 0,
                ..Settings::new(4, 4)
            },
            "supersample",
        ),
        (
            Settings {
                supersample: 9,
                ..Settings::new(4, 4)
            },
            "supersample",
        ),
        // 8192^2 pixels fit; 64 rays each do not
        (
            Settings {
                supersample: 8,
                ..Settings::new(8192, 8192)
            },
            "supersample",
        ),
        (
            Settings {
                sky_strata: 0,
                ..Settings::new(4, 4)
            },
            "sky_strata",
        ),
        (
            Settings {
                fog_strata: 0,
                ..Settings::new(4, 4)
            },
            "fog_strata",
        ),
        (
            Settings {
                exposure: f32::INFINITY,
                ..Settings::new(4, 4)
            },
            "exposure",
        ),
    ];
    for (settings, field) in cases {
        let err = render(&scene, &settings, None).unwrap_err();
        println!("{err}");
        assert_eq!(field_of(err), field);
    }
    let mut bad = scene.clone();
    bad.lights[0].radius = f32::NAN;
    assert!(matches!(
        render(&bad, &Settings::new(4, 4), None),
        Err(RefError::Scene(_))
    ));
    // Settings round-trip through JSON (the cache key).
    let s = Settings {
        seed: 9,
        terms: Terms::SKY,
        ..Settings::new(7, 5)
    };
    let json = serde_json::to_string(&s).unwrap();
    assert_eq!(serde_json::from_str::<Settings>(&json).unwrap(), s);
}

#[test]
fn cache_hit_is_identical_and_writers_work() {
    let dir = temp_dir("cache");
    let scene = Scene::builtin("diorama").unwrap();
    let settings = Settings {
        target_rel_error: 0.02,
        ..Settings::new(32, 18)
    };
    let t0 = std::time::Instant::now();
    let first = render_cached(&scene, &settings, &dir).unwrap();
    let t_render = t0.elapsed();
    let path = cache_path(&scene, &settings, &dir).unwrap();
    assert!(path.exists());
    let t1 = std::time::Instant::now();
    let second = render_cached(&scene, &settings, &dir).unwrap();
    let t_hit = t1.elapsed();
    assert_eq!(first, second);
    let direct = render(&scene, &settings, None).unwrap();
    assert_eq!(first, direct, "the cache returns what render returns");
    println!(
        "diorama 32x18: rendered in {t_render:?}, cache hit in {t_hit:?}; {:?}",
        first.report
    );
    assert!(first.report.unconverged_pixels == 0);
    assert!(first.report.max_rel_error <= 0.02);
    // Other settings miss.
    let other = Settings {
        seed: 1,
        ..settings.clone()
    };
    assert_ne!(cache_path(&scene, &other, &dir).unwrap(), path);
    // An edited scene misses: a light's radius, the camera.
    let mut edited = scene.clone();
    edited.lights[0].radius *= 1.5;
    assert_ne!(cache_path(&edited, &settings, &dir).unwrap(), path);
    let mut edited = scene.clone();
    edited.camera.fov += 1.0;
    assert_ne!(cache_path(&edited, &settings, &dir).unwrap(), path);
    // The exposure does not change the linear pixels: the same file.
    let brighter = Settings {
        exposure: 2.0,
        ..settings.clone()
    };
    assert_eq!(cache_path(&scene, &brighter, &dir).unwrap(), path);
    assert_eq!(render_cached(&scene, &brighter, &dir).unwrap(), first);
    // The key holds the scene model's evaluation, not only the scene's text.
    let key = voxlight_reference::cache_key(&scene, &settings).unwrap();
    assert!(key.contains("\nmodel: "), "{key}");
    // A cache that cannot be written still gives the render.
    let blocked = dir.join("not-a-dir");
    std::fs::write(&blocked, b"a file where the cache directory should be").unwrap();
    assert_eq!(render_cached(&scene, &settings, &blocked).unwrap(), first);
    // Two writers of one key at once (threads of one process) both succeed.
    let shared = dir.join("shared");
    let tiny = Settings {
        target_rel_error: 0.05,
        ..Settings::new(8, 4)
    };
    let both: Vec<_> = std::thread::scope(|s| {
        let a = s.spawn(|| render_cached(&scene, &tiny, &shared));
        let b = s.spawn(|| render_cached(&scene, &tiny, &shared));
        vec![a.join().unwrap(), b.join().unwrap()]
    });
    assert!(both.iter().all(|r| r.is_ok()), "{both:?}");
    let leftovers: Vec<_> = std::fs::read_dir(&shared)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    // A corrupt file is replaced, not trusted.
    std::fs::write(&path, b"garbage").unwrap();
    assert!(read_image(&path).is_err());
    assert_eq!(render_cached(&scene, &settings, &dir).unwrap(), first);

    // Writers.
    let png = dir.join("diorama.png");
    let exr = dir.join("diorama.exr");
    let bin = dir.join("diorama.vxref");
    write_png(&png, &first, 1.0).unwrap();
    write_exr(&exr, &first).unwrap();
    write_image(&bin, &first).unwrap();
    assert_eq!(read_image(&bin).unwrap(), first);
    let back = image::open(&exr).unwrap().into_rgb32f();
    assert_eq!(back.dimensions(), (32, 18));
    for (p, q) in back.pixels().zip(&first.pixels) {
        assert_eq!(&p.0, q);
    }
    let back = image::open(&png).unwrap().into_rgb8();
    for (p, q) in back.pixels().zip(&first.pixels) {
        assert_eq!(p.0, tonemap(*q, 1.0));
    }
    let heat = dir.join("heat.png");
    let errors: Vec<f32> = (0..32 * 18).map(|i| i as f32 / (32.0 * 18.0)).collect();
    voxlight_reference::metrics::write_heatmap(&heat, &errors, 32, 18, 1.0).unwrap();
    assert_eq!(
        image::open(&heat).unwrap().into_rgb8().dimensions(),
        (32, 18)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn terms_add_up_and_progress_reports() {
    let scene = Scene::builtin("cornell").unwrap();
    let base = Settings::new(16, 12);
    let calls = Mutex::new(Vec::new());
    let progress = |f: f32| calls.lock().unwrap().push(f);
    let all = render(
        &scene,
        &Settings {
            terms: Terms {
                fog: false,
                ..Terms::ALL
            },
            ..base.clone()
        },
        Some(&progress),
    )
    .unwrap();
    let calls = calls.into_inner().unwrap();
    assert_eq!(calls.last(), Some(&1.0));
    assert!(calls.windows(2).all(|w| w[0] <= w[1]));
    let direct = render(&scene, &base.clone().with_terms(Terms::DIRECT), None).unwrap();
    // the sky alone from another seed: with the same seed its samples would be the
    // full render's own, and the sum would hold by construction
    let sky = render(
        &scene,
        &Settings {
            seed: base.seed.wrapping_add(1),
            ..base.clone().with_terms(Terms::SKY)
        },
        None,
    )
    .unwrap();
    let emissive = render(&scene, &base.clone().with_terms(Terms::EMISSIVE), None).unwrap();
    let none = render(&scene, &base.clone().with_terms(Terms::NONE), None).unwrap();
    assert!(none.pixels.iter().flatten().all(|&v| v == 0.0));
    for i in 0..all.pixels.len() {
        for c in 0..3 {
            let sum = direct.pixels[i][c] + sky.pixels[i][c] + emissive.pixels[i][c];
            // independent estimates: 5 combined standard errors (576 comparisons)
            let tol =
                5.0 * (all.std_error[i][c].powi(2) + sky.std_error[i][c].powi(2)).sqrt() + 1e-6;
            assert!(
                (all.pixels[i][c] - sum).abs() <= tol,
                "pixel {i}: {} vs {sum}",
                all.pixels[i][c]
            );
        }
    }
}

/// `supersample = s` is the render at `s` times the size, each sub-pixel to `s`
/// times the target error, with each block of `s x s` pixels averaged: the same
/// rays (a sub-pixel grid), their standard errors combined as a mean's.
#[test]
fn supersampling_box_filters_the_finer_render() {
    let scene = Scene::builtin("single_box").unwrap();
    let (w, h, s) = (12u32, 8u32, 3u32);
    let coarse = render(
        &scene,
        &Settings {
            supersample: s,
            ..Settings::new(w, h)
        },
        None,
    )
    .unwrap();
    // each sub-pixel to s times the target
    let fine = Settings {
        target_rel_error: 0.01 * s as f32,
        ..Settings::new(w * s, h * s)
    };
    let fine = render(&scene, &fine, None).unwrap();
    assert_eq!((coarse.width, coarse.height), (w, h));
    let mut edge = 0;
    for y in 0..h {
        for x in 0..w {
            let (mut mean, mut var, mut n) = ([0.0f32; 3], [0.0f32; 3], 0u32);
            for j in 0..s {
                for i in 0..s {
                    let k = ((y * s + j) * w * s + x * s + i) as usize;
                    for c in 0..3 {
                        mean[c] += fine.pixels[k][c] / (s * s) as f32;
                        var[c] += (fine.std_error[k][c] / (s * s) as f32).powi(2);
                    }
                    n += fine.samples[k];
                }
            }
            let k = (y * w + x) as usize;
            for c in 0..3 {
                assert!(
                    (coarse.pixels[k][c] - mean[c]).abs() <= 1e-6,
                    "pixel ({x}, {y})"
                );
                assert!((coarse.std_error[k][c] - var[c].sqrt()).abs() <= 1e-6);
            }
            assert_eq!(coarse.samples[k], n);
            // a pixel the box's silhouette crosses is a mix of its sub-pixels
            let sub: Vec<f32> = (0..s * s)
                .map(|q| fine.pixels[((y * s + q / s) * w * s + x * s + q % s) as usize][0])
                .collect();
            if sub.iter().any(|v| (v - sub[0]).abs() > 0.05) {
                edge += 1;
            }
        }
    }
    assert!(edge >= 4, "only {edge} pixels on the silhouette");
}

/// A lens takes at least `LENS_GRID^2` rays a pixel, and those count toward the 2^28
/// rays a render may take: a size `Settings::validate` accepts for a pinhole is
/// refused through a lens, naming `supersample`, before anything is traced; the
/// particles' composite refuses it too.
#[test]
fn a_lens_counts_its_rays_against_the_limit() {
    let mut scene = Scene::builtin("single_box").unwrap();
    scene.camera.aperture = 0.1;
    let st = Settings::new(16384, 16384);
    st.validate().unwrap();
    let e = render(&scene, &st, None).unwrap_err();
    assert!(e.to_string().contains("a lens takes at least"), "{e}");
    assert_eq!(field_of(e), "supersample");
    let image = voxlight_reference::Image::exact(1, 1, vec![[0.0; 3]]);
    let small = Settings::new(1, 1);
    let ok = voxlight_reference::composite_particles(&scene, &small, &image, &[], None);
    assert!(ok.is_ok(), "{:?}", ok.err());
    let big = voxlight_reference::Image::exact(16384, 16384, Vec::new());
    let e = voxlight_reference::composite_particles(&scene, &st, &big, &[], None).unwrap_err();
    assert_eq!(field_of(e), "supersample");
}

/// A moving camera takes at least `MOTION_GRID^2` rays a pixel, counted toward the
/// 2^28 limit; the particles' composite, which models a still camera only, refuses
/// one with particles, naming `camera.velocity`, and a still camera's shutter alone
/// changes nothing.
#[test]
fn a_moving_camera_counts_its_rays_and_the_particles_refuse_it() {
    let mut scene = Scene::builtin("single_box").unwrap();
    scene.camera.velocity = [1.0, 0.0, 0.0];
    let st = Settings::new(16384, 16384);
    let e = render(&scene, &st, None).unwrap_err();
    assert!(e.to_string().contains("a moving camera"), "{e}");
    assert_eq!(field_of(e), "supersample");
    let small = Settings::new(2, 2);
    let image = voxlight_reference::Image::exact(2, 2, vec![[0.0; 3]; 4]);
    let p = voxlight_reference::Particle {
        position: [0.0, 0.0, 0.0],
        radius: 0.5,
        albedo: [1.0; 3],
        alpha: 0.5,
        motion: [0.0; 3],
    };
    match voxlight_reference::composite_particles(&scene, &small, &image, &[p], None) {
        Err(RefError::Unsupported { field, .. }) => assert_eq!(field, "camera.velocity"),
        other => panic!("expected Unsupported, got {other:?}"),
    }
    assert!(voxlight_reference::composite_particles(&scene, &small, &image, &[], None).is_ok());
    // a still camera with a long shutter is the still render
    let mut still = Scene::builtin("single_box").unwrap();
    let a = render(&still, &Settings::new(8, 6), None).unwrap();
    still.camera.shutter = 0.5;
    let b = render(&still, &Settings::new(8, 6), None).unwrap();
    assert_eq!(a.pixels, b.pixels);
}
