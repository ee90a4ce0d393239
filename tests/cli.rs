//! The command line as a user meets it: output, errors that name what is wrong, no
//! overwriting without asking.

use std::process::Command;

fn voxlight(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_voxlight"))
        .args(args)
        .output()
        .expect("runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// Runs voxlight in `dir` with its standard output closed before it writes (a
/// reader that stopped, as `| head -1` does); returns its status and stderr.
fn with_closed_stdout(dir: &std::path::Path, args: &[&str]) -> (bool, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_voxlight"))
        .current_dir(dir)
        .env("NODEVICE_SELECT", "1")
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("voxlight-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Small settings so a GPU run under lavapipe takes a fraction of a second.
const SMALL: &[&str] = &[
    "--width",
    "96",
    "--height",
    "54",
    "--set",
    "voxelize.width=96",
    "--set",
    "voxelize.height=54",
];

#[test]
fn scenes_lists_the_built_ins() {
    let (ok, out, _) = voxlight(&["scenes"]);
    assert!(ok);
    assert!(
        out.contains("diorama") && out.contains("(default)") && out.contains("cornell"),
        "{out}"
    );
}

#[test]
fn graph_dot_shows_the_frame() {
    let (ok, out, err) = voxlight(&["graph", "--dot"]);
    assert!(ok, "{err}");
    for edge in [
        "\"scene\" -> \"voxelize\"",
        "\"voxelize\" -> \"pyramid\"",
        "\"pyramid\" -> \"shadow\"",
        "\"shadow\" -> \"forward\"",
        "\"forward\" -> \"fog\"",
        "\"fog\" -> \"gloop\"",
        "\"gloop\" -> \"particles\"",
        "\"particles\" -> \"aa\"",
        "\"aa\" -> \"dof\"",
        "\"dof\" -> \"motion_blur\"",
        "\"motion_blur\" -> \"bloom\"",
        "\"bloom\" -> \"tonemap\"",
        "\"voxelize\" -> \"particle_volume\"",
        "\"particle_volume\" -> \"shadow\"",
        "\"tonemap\" -> \"output: ldr\"",
    ] {
        assert!(out.contains(edge), "missing {edge} in\n{out}");
    }
}

#[test]
fn technique_swap_culls_what_no_longer_feeds_the_output() {
    let (ok, out, err) = voxlight(&["graph", "--set", "shadow.technique=unshadowed"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("unshadowed splat") && out.contains("culled: pyramid"),
        "{out}"
    );
    let (ok, _, err) = voxlight(&["graph", "--set", "shadow.technique=smoke"]);
    assert!(!ok && err.contains("gather, smear, unshadowed"), "{err}");
}

#[test]
fn smear_swaps_in_with_its_own_parameters() {
    let (ok, out, err) = voxlight(&[
        "graph",
        "--set",
        "shadow.technique=smear",
        "--set",
        "shadow.passes=6",
    ]);
    assert!(ok, "{err}");
    // the smear reads the pyramid, so only the unread sky sweep is culled
    assert!(
        out.contains("splat + smear propagation") && out.contains("culled: sky\n"),
        "{out}"
    );
    let (ok, out, err) = voxlight(&[
        "params",
        "--set",
        "shadow.technique=smear",
        "--set",
        "shadow.passes=6",
    ]);
    assert!(
        ok && out.contains("shadow.passes = 6") && out.contains("shadow.combine = \"max\""),
        "{out}{err}"
    );
    // the gather's parameter is gone with the gather, and the error says so
    let (ok, _, err) = voxlight(&[
        "graph",
        "--set",
        "shadow.technique=smear",
        "--set",
        "shadow.samples=16",
    ]);
    assert!(
        !ok && err.contains("shadow.samples")
            && err.contains("of the gather technique, not of smear"),
        "{err}"
    );
    // a key two other techniques have names both
    let (ok, _, err) = voxlight(&[
        "graph",
        "--set",
        "shadow.technique=unshadowed",
        "--set",
        "shadow.level=2",
    ]);
    assert!(
        !ok && err.contains(
            "of the gather and smear techniques, not of unshadowed; set shadow.technique=gather or smear too"
        ),
        "{err}"
    );
    let (ok, _, err) = voxlight(&[
        "graph",
        "--set",
        "shadow.technique=smear",
        "--set",
        "shadow.passes=11",
    ]);
    assert!(
        !ok && err.contains("shadow.passes") && err.contains("1..=10"),
        "{err}"
    );
}

#[test]
fn the_sky_sweep_runs_only_when_the_forward_pass_reads_it() {
    let (ok, out, err) = voxlight(&["graph"]);
    assert!(ok && out.contains("culled: sky\n"), "{out}{err}");
    let (ok, out, err) = voxlight(&["graph", "--set", "forward.skylight=true"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("sky sweep") && out.contains("writes [skylight]") && !out.contains("culled"),
        "{out}"
    );
}

#[test]
fn graph_shows_how_many_pyramid_levels_the_readers_take() {
    let (ok, out, err) = voxlight(&["graph"]);
    assert!(
        ok && out.contains("writes [pyramid (1 of 3 mips)]"),
        "{out}{err}"
    );
    let (ok, out, err) = voxlight(&["graph", "--set", "forward.ao_strength=0.5"]);
    assert!(
        ok && out.contains("writes [pyramid (3 of 3 mips)]"),
        "{out}{err}"
    );
}

#[test]
fn unknown_parameter_lists_valid_ones() {
    // `graph --set SETTING` fails, and its error holds every one of `wanted`
    let fails_with = |setting: &str, wanted: &[&str]| {
        let (ok, _, err) = voxlight(&["graph", "--set", setting]);
        assert!(!ok, "{setting} was accepted");
        for w in wanted {
            assert!(err.contains(w), "{setting}: `{w}` missing from {err}");
        }
    };
    fails_with(
        "shadow.sample=3",
        &[
            "unknown parameter `shadow.sample`",
            "shadow.samples",
            "voxelize.snap",
        ],
    );
    fails_with("shadow.samples=0", &["shadow.samples", "2..=256"]);
    fails_with(
        "shadow.samples",
        &[
            "invalid --set",
            "`shadow.samples` is not of the form KEY=VALUE",
        ],
    );
    fails_with("=3", &["invalid --set", "`=3`"]);
    // and a --vary without `=`, or a compare into a directory that holds something
    let unused = tmp("compare-vary-unused");
    let _ = std::fs::remove_dir_all(&unused);
    let (ok, _, err) = voxlight(&[
        "compare",
        "--vary",
        "shadow.samples",
        "--out",
        unused.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("invalid --vary") && err.contains("KEY=V1,V2,..."),
        "{err}"
    );
    assert!(!unused.exists(), "a refused compare made its directory");
    // the reference's size has the frame's range
    let (ok, _, err) = voxlight(&[
        "reference",
        "--width",
        "9000",
        "-o",
        unused.join("r.exr").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("--width") && err.contains("1..=8192"),
        "{err}"
    );
    let dir = tmp("compare-nonempty");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("mine.txt"), b"mine").unwrap();
    let (ok, _, err) = voxlight(&[
        "compare",
        "--vary",
        "shadow.samples=4,8",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("invalid --out")
            && err.contains("is not empty")
            && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read(dir.join("mine.txt")).unwrap(), b"mine");
    // a technique key of a node that has no techniques lists them all too
    fails_with(
        "fog.technique=x",
        &[
            "unknown parameter `fog.technique`",
            "shadow.technique",
            "fog.steps",
        ],
    );
}

#[test]
fn params_lists_every_key() {
    let (ok, out, _) = voxlight(&["params"]);
    assert!(ok);
    for k in [
        "voxelize.width = 640",
        "shadow.samples = 24",
        "shadow.max_length = 0.875",
        "forward.specular_power = 22.0",
        "tonemap.exposure",
    ] {
        assert!(out.contains(k), "missing {k} in\n{out}");
    }
}

#[test]
fn bad_scene_is_a_typed_error() {
    let (ok, _, err) = voxlight(&[
        "render",
        "no/such/scene.ron",
        "-o",
        tmp("x.png").to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("no/such/scene.ron"), "{err}");
    let broken = tmp("broken.ron");
    std::fs::write(&broken, "(camera: (position: (0.0, 0.0, 5.0), target: (0.0, 0.0, 0.0)), objects: [(shape: Sphere(radius: -1.0))])").unwrap();
    let (ok, _, err) = voxlight(&["graph", broken.to_str().unwrap()]);
    assert!(!ok);
    assert!(err.contains("objects[0].shape.radius"), "{err}");
}

#[test]
fn render_writes_a_png_and_never_overwrites_without_force() {
    let out = tmp("render.png");
    let _ = std::fs::remove_file(&out);
    let mut args = vec!["render", "-o", out.to_str().unwrap()];
    args.extend_from_slice(SMALL);
    let (ok, stdout, err) = voxlight(&args);
    assert!(ok, "{err}");
    assert!(stdout.contains("wrote"), "{stdout}");
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (96, 54));
    // a lit frame, not black
    let mean: f64 = img
        .to_rgb8()
        .pixels()
        .map(|p| p.0.iter().map(|&c| c as f64).sum::<f64>())
        .sum::<f64>()
        / (96.0 * 54.0 * 3.0);
    assert!(mean > 10.0, "mean {mean}");

    std::fs::write(&out, b"precious").unwrap();
    let (ok, _, err) = voxlight(&args);
    assert!(
        !ok && err.contains("already exists") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
    args.push("--force");
    let (ok, _, err) = voxlight(&args);
    assert!(ok, "{err}");
    assert!(image::open(&out).is_ok());
}

#[test]
fn bench_writes_json_with_per_node_times() {
    let json = tmp("bench.json");
    let _ = std::fs::remove_file(&json);
    let mut args = vec![
        "bench",
        "--frames",
        "3",
        "--warmup",
        "1",
        "--json",
        json.to_str().unwrap(),
    ];
    args.extend_from_slice(SMALL);
    let (ok, _, err) = voxlight(&args);
    assert!(ok, "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["scene"], "diorama");
    assert_eq!(v["width"], 96);
    assert_eq!(v["height"], 54);
    assert_eq!(v["frames"], 3);
    assert!(v["adapter"].as_str().is_some_and(|a| !a.is_empty()));
    let labels: Vec<&str> = v["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["label"].as_str().unwrap())
        .collect();
    assert_eq!(labels, voxlight::STANDARD_NODES);
    // lavapipe and the GPUs voxlight runs on have timestamp queries: every node has
    // GPU times
    assert_eq!(v["gpu_timestamps"], true, "{v}");
    for n in v["nodes"].as_array().unwrap() {
        for k in ["gpu_ms_median", "gpu_ms_p95"] {
            let ms = n[k].as_f64();
            assert!(ms.is_some_and(|m| m.is_finite() && m >= 0.0), "{k} of {n}");
        }
    }
    for k in ["frame_ms_median", "frame_ms_p95"] {
        let ms = v[k].as_f64();
        assert!(ms.is_some_and(|m| m.is_finite() && m > 0.0), "{k}: {v}");
    }
}

#[test]
fn fluid_writes_frames_and_csv_and_refuses_a_non_empty_directory() {
    let dir = tmp("fluid");
    let _ = std::fs::remove_dir_all(&dir);
    let (ok, _, err) = voxlight(&[
        "fluid",
        "--frames",
        "3",
        "--width",
        "64",
        "--height",
        "32",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    for f in 0..3 {
        let img = image::open(dir.join(format!("frame_{f:04}.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (64, 32));
    }
    let csv = std::fs::read_to_string(dir.join("front.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "frame,time,particles,T,Z,mean_height,mean_speed,pressure_iterations,substeps"
    );
    assert_eq!(lines.len(), 4, "{csv}");
    // the front starts at the column's width (Z = 1) and only moves out
    let z: Vec<f64> = lines[1..]
        .iter()
        .map(|l| l.split(',').nth(4).unwrap().parse().unwrap())
        .collect();
    assert!(
        z.windows(2).all(|w| w[1] >= w[0] - 1e-9) && z[0] >= 0.99,
        "{z:?}"
    );
    let (ok, _, err) = voxlight(&["fluid", "--frames", "1", "--out", dir.to_str().unwrap()]);
    assert!(
        !ok && err.contains("invalid --out")
            && err.contains("is not empty")
            && err.contains("--force"),
        "{err}"
    );
    // with --force: the earlier run's frames go, a file of the user's stays
    std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
    let (ok, _, err) = voxlight(&[
        "fluid",
        "--frames",
        "1",
        "--width",
        "64",
        "--height",
        "32",
        "--force",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["frame_0000.png", "front.csv", "notes.txt"]);
    let (ok, _, err) = voxlight(&[
        "fluid",
        "--frames",
        "0",
        "--out",
        tmp("fluid0").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("--frames"), "{err}");
}

#[test]
fn fluid_runs_both_sims_side_by_side_as_each_runs_alone() {
    let run = |sim: &str, width: &str, name: &str| {
        let dir = tmp(name);
        let _ = std::fs::remove_dir_all(&dir);
        let (ok, out, err) = voxlight(&[
            "fluid",
            "--sim",
            sim,
            "--frames",
            "2",
            "--width",
            width,
            "--height",
            "32",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        (dir, out)
    };
    let (both, said) = run("both", "64", "fluid-both");
    assert!(said.contains("front.csv and gas.csv"), "{said}");
    let (water, _) = run("water", "32", "fluid-both-water");
    let (gas, _) = run("gas", "32", "fluid-both-gas");
    let img = |dir: &std::path::Path| image::open(dir.join("frame_0001.png")).unwrap().to_rgba8();
    let (b, w, g) = (img(&both), img(&water), img(&gas));
    assert_eq!(b.dimensions(), (64, 32));
    // the sims are independent: each half is the plot of that sim run alone
    for y in 0..32 {
        for x in 0..32 {
            assert_eq!(
                b.get_pixel(x, y),
                w.get_pixel(x, y),
                "water half at ({x}, {y})"
            );
            assert_eq!(
                b.get_pixel(x + 32, y),
                g.get_pixel(x, y),
                "gas half at ({x}, {y})"
            );
        }
    }
    let read = |p: std::path::PathBuf| std::fs::read_to_string(p).unwrap();
    assert_eq!(read(both.join("front.csv")), read(water.join("front.csv")));
    assert_eq!(read(both.join("gas.csv")), read(gas.join("front.csv")));
    // two plots need two pixels
    let (ok, _, err) = voxlight(&[
        "fluid",
        "--sim",
        "both",
        "--width",
        "1",
        "--out",
        tmp("fluid-both-1").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("--width") && err.contains("--sim both"),
        "{err}"
    );
}

#[test]
fn fluid_runs_the_gas_sim_and_its_csv_has_no_front() {
    let dir = tmp("fluid-gas");
    let _ = std::fs::remove_dir_all(&dir);
    let (ok, _, err) = voxlight(&[
        "fluid",
        "--sim",
        "gas",
        "--frames",
        "2",
        "--width",
        "32",
        "--height",
        "16",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    for f in 0..2 {
        let img = image::open(dir.join(format!("frame_{f:04}.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (32, 16));
    }
    let csv = std::fs::read_to_string(dir.join("front.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2, "{csv}");
    for r in &rows {
        // a plume has no dam-break front: T and Z are NaN; it has particles
        assert_eq!((r[3], r[4]), ("NaN", "NaN"), "{csv}");
        assert!(r[2].parse::<usize>().unwrap() > 0, "{csv}");
    }
}

#[test]
fn flip_bench_writes_its_json_and_prints_the_table() {
    let file = tmp("flip-bench.json");
    let _ = std::fs::remove_file(&file);
    let (ok, out, err) = voxlight(&[
        "flip-bench",
        "--steps",
        "3",
        "--small-only",
        "--json",
        file.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("| dam16k | 16384 | 64x32x8 |"), "{out}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert!(!cases.is_empty());
    for c in cases {
        assert_eq!(c["name"], "dam16k");
        assert_eq!(c["steps"], 3);
        assert!(c["step_ms"].as_f64().unwrap() > 0.0, "{c}");
    }
    // one case per thread count, one thread among them
    assert!(cases.iter().any(|c| c["threads"] == 1), "{v}");
}

#[test]
fn fluid_pours_onto_a_scene_and_names_bad_scene_arguments() {
    let dir = tmp("fluid-scene");
    let _ = std::fs::remove_dir_all(&dir);
    let (ok, _, err) = voxlight(&[
        "fluid",
        "--scene",
        "diorama",
        "--frames",
        "4",
        "--width",
        "64",
        "--height",
        "32",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(dir.join("front.csv")).unwrap();
    let particles: Vec<usize> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(particles.len(), 4, "{csv}");
    // the emitter pours 8192 particles per second: ~137 per frame
    assert!(
        particles.windows(2).all(|w| w[1] > w[0]) && particles[3] > 400,
        "{particles:?}"
    );
    assert!(dir.join("frame_0003.png").exists());
    // a scene that does not exist, and a scene with gas: errors that name
    // the argument, nothing created
    let none = tmp("fluid-none");
    let (ok, _, err) = voxlight(&[
        "fluid",
        "--scene",
        "no_such_scene",
        "--out",
        none.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("no_such_scene"), "{err}");
    let (ok, _, err) = voxlight(&[
        "fluid",
        "--scene",
        "diorama",
        "--sim",
        "gas",
        "--out",
        none.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("--scene"), "{err}");
    assert!(!none.exists());
}

#[test]
fn reference_output_must_be_exr_so_the_png_preview_cannot_replace_it() {
    let out = tmp("preview.png");
    let (ok, _, err) = voxlight(&["reference", "-o", out.to_str().unwrap(), "--width", "8"]);
    assert!(!ok, "a .png output was accepted");
    assert!(err.contains("--output") && err.contains(".exr"), "{err}");
    assert!(
        !out.exists(),
        "nothing may be written when the output is refused"
    );
}

#[test]
fn out_of_range_values_name_their_flag_and_create_nothing() {
    let dir = tmp("fluid-width");
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let exr = dir.join("r.exr");
    let exr = exr.to_str().unwrap();
    let png = dir.join("frame.png");
    let png = png.to_str().unwrap();
    for (args, flag) in [
        (vec!["fluid", "--width", "0", "--out", d], "--width"),
        (vec!["fluid", "--height", "9000", "--out", d], "--height"),
        (vec!["flip-bench", "--steps", "0"], "--steps"),
        (vec!["reference", "--target", "0", "-o", exr], "--target"),
        (
            vec!["reference", "--supersample", "9", "-o", exr],
            "--supersample",
        ),
        (
            vec!["reference", "--supersample", "0", "-o", exr],
            "--supersample",
        ),
        (vec!["render", "--width", "0", "-o", png], "--width"),
        (
            vec![
                "render",
                "--set",
                "aa.technique=mlaa",
                "--set",
                "aa.threshold=0",
                "-o",
                png,
            ],
            "aa.threshold",
        ),
        (
            vec!["render", "--set", "aa.technique=fxaa", "-o", png],
            "aa.technique",
        ),
    ] {
        let (ok, _, err) = voxlight(&args);
        assert!(!ok, "{args:?} was accepted");
        assert!(err.contains(flag), "{args:?}: {err}");
        assert!(!dir.exists(), "{args:?} created {d}");
    }
    // an existing directory as the render output is named as such, not as a file
    // to overwrite with --force
    let existing = tmp("a-directory");
    std::fs::create_dir_all(&existing).unwrap();
    let (ok, _, err) = voxlight(&["render", "-o", existing.to_str().unwrap(), "--force"]);
    assert!(!ok && err.contains("is a directory"), "{err}");
    let e = existing.to_str().unwrap();
    let jpg = tmp("frame.jpg");
    let file = tmp("a-file");
    std::fs::write(&file, b"keep me").unwrap();
    let f = file.to_str().unwrap();
    for (args, flag, why) in [
        (
            vec!["render", "-o", jpg.to_str().unwrap()],
            "--output",
            "does not end in .png",
        ),
        (
            vec!["bench", "--json", e, "--force"],
            "--json",
            "is a directory",
        ),
        (
            vec!["flip-bench", "--json", e, "--force"],
            "--json",
            "is a directory",
        ),
        (
            vec!["bench", "--frames", "99999999999"],
            "--frames",
            "more than 1000000",
        ),
        (
            vec!["bench", "--warmup", "99999999999"],
            "--warmup",
            "more than 1000000",
        ),
        (
            vec!["flip-bench", "--steps", "99999999999"],
            "--steps",
            "more than 1000000",
        ),
        (
            vec!["fluid", "--frames", "99999999999", "--out", d],
            "--frames",
            "more than",
        ),
        (
            vec!["compare", "--vary", "fog.steps=4", "--out", f],
            "--out",
            "not a directory",
        ),
        (
            vec!["bench", "--json", "b.txt"],
            "--json",
            "does not end in .json",
        ),
        (
            vec!["render", "-o", ".png"],
            "--output",
            "no file name before .png",
        ),
        (
            vec!["bench", "--json", "/no-such-dir/b.json"],
            "/no-such-dir/b.json",
            "No such file",
        ),
    ] {
        let (ok, _, err) = voxlight(&args);
        assert!(!ok, "{args:?} was accepted");
        assert!(err.contains(flag) && err.contains(why), "{args:?}: {err}");
    }
    assert!(!jpg.exists() && !dir.exists());
    assert_eq!(std::fs::read(&file).unwrap(), b"keep me");
}

/// Runs the binary in `dir` with extra environment variables.
fn voxlight_in(dir: &std::path::Path, env: &[(&str, &str)], args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_voxlight"))
        .current_dir(dir)
        .envs(env.iter().copied())
        .args(args)
        .output()
        .expect("runs");
    (
        out.status.success(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
    )
}

#[test]
fn adapter_choices_that_find_nothing_say_what_to_do() {
    let dir = tmp("adapters");
    std::fs::create_dir_all(&dir).unwrap();
    let (ok, out) = voxlight_in(&dir, &[("WGPU_ADAPTER_NAME", "no-such-gpu")], &["render"]);
    assert!(!ok, "{out}");
    assert!(
        out.contains("WGPU_ADAPTER_NAME=no-such-gpu matches no adapter; available:"),
        "{out}"
    );
    // a backend this machine lacks (DX12 off Windows, Metal off Apple): the error
    // names the package that gives a software Vulkan device
    let absent = if cfg!(windows) { "metal" } else { "dx12" };
    let (ok, out) = voxlight_in(&dir, &[("WGPU_BACKEND", absent)], &["render"]);
    assert!(!ok, "{out}");
    assert!(
        out.contains("no GPU adapter found") && out.contains("mesa-vulkan-drivers"),
        "{out}"
    );
    // neither wrote anything
    assert!(!dir.join("voxlight.png").exists());
}

#[test]
fn render_with_no_arguments_writes_voxlight_png_and_keeps_it() {
    let dir = tmp("bare-render");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (ok, out) = voxlight_in(&dir, &[], &[]);
    assert!(ok, "{out}");
    assert!(
        out.contains("wrote voxlight.png (640x360, diorama"),
        "{out}"
    );
    let png = image::open(dir.join("voxlight.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (640, 360));
    let before = std::fs::read(dir.join("voxlight.png")).unwrap();
    let (ok, out) = voxlight_in(&dir, &[], &[]);
    assert!(!ok && out.contains("already exists; pass --force"), "{out}");
    assert_eq!(std::fs::read(dir.join("voxlight.png")).unwrap(), before);
}

#[test]
fn ao_keeps_the_pyramid_when_the_shadow_node_no_longer_reads_it() {
    let (ok, out, err) = voxlight(&[
        "graph",
        "--set",
        "shadow.technique=unshadowed",
        "--set",
        "forward.ao_strength=2",
    ]);
    assert!(ok, "{err}");
    // the unshadowed splat reads no particle shadows either
    assert!(out.contains("culled: particle_volume, sky\n"), "{out}");
    assert!(out.contains("pyramid "), "{out}");
}

#[test]
fn reference_writes_its_exr_and_png_preview_and_caches_the_render() {
    let dir = tmp("reference-run");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let args = [
        "reference",
        "cornell",
        "--width",
        "16",
        "--height",
        "9",
        "--terms",
        "direct,emissive",
        "--target",
        "0.05",
        "--cache",
        "cache",
        "-o",
        "truth.exr",
    ];
    let (ok, out) = voxlight_in(&dir, &[], &args);
    assert!(ok, "{out}");
    assert!(
        out.contains("wrote truth.exr and truth.png (16x9)"),
        "{out}"
    );
    let exr = image::open(dir.join("truth.exr")).unwrap().into_rgb32f();
    assert_eq!(exr.dimensions(), (16, 9));
    assert!(
        exr.pixels().any(|p| p.0.iter().any(|&c| c > 0.0)),
        "a black render"
    );
    assert_eq!(
        image::open(dir.join("truth.png"))
            .unwrap()
            .to_rgb8()
            .dimensions(),
        (16, 9)
    );
    let cached: Vec<_> = std::fs::read_dir(dir.join("cache")).unwrap().collect();
    assert_eq!(cached.len(), 1, "one cache file");
    // again: refused without --force, and with it the cached render, bit for bit
    let before = std::fs::read(dir.join("truth.exr")).unwrap();
    let (ok, out) = voxlight_in(&dir, &[], &args);
    assert!(!ok && out.contains("already exists"), "{out}");
    let mut forced = args.to_vec();
    forced.push("--force");
    let (ok, out) = voxlight_in(&dir, &[], &forced);
    assert!(ok, "{out}");
    assert_eq!(std::fs::read(dir.join("truth.exr")).unwrap(), before);
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_is_an_error_not_a_truncated_file() {
    // `/dev/full` fails every write with ENOSPC, as a full disk does
    let dir = tmp("full-disk");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::os::unix::fs::symlink("/dev/full", dir.join("full.png")).unwrap();
    std::os::unix::fs::symlink("/dev/full", dir.join("full.json")).unwrap();
    let mut render = vec!["render", "-o", "full.png", "--force"];
    render.extend_from_slice(SMALL);
    let mut bench = vec![
        "bench",
        "--frames",
        "1",
        "--warmup",
        "0",
        "--json",
        "full.json",
        "--force",
    ];
    bench.extend_from_slice(SMALL);
    for args in [render, bench] {
        let (ok, out) = voxlight_in(&dir, &[], &args);
        assert!(!ok, "{args:?} reported success: {out}");
        assert!(out.contains("No space left on device"), "{args:?}: {out}");
        assert!(!out.contains("wrote full"), "{args:?}: {out}");
    }
}

#[test]
fn another_techniques_parameter_names_the_technique() {
    let (ok, _, err) = voxlight(&["graph", "--set", "shadow.passes=3"]);
    assert!(!ok);
    assert!(
        err.contains("a parameter of the smear technique, not of gather")
            && err.contains("shadow.technique=smear"),
        "{err}"
    );
    let (ok, _, err) = voxlight(&[
        "graph",
        "--set",
        "shadow.technique=smear",
        "--set",
        "shadow.samples=4",
    ]);
    assert!(
        !ok && err.contains("a parameter of the gather technique"),
        "{err}"
    );
    let (ok, out, err) = voxlight(&["params"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("with shadow.technique=smear, also: shadow.bias")
            && out.contains("shadow.passes = 5"),
        "{out}"
    );
    // a key the gather has too: its own range error, not "a parameter of the smear"
    let (ok, _, err) = voxlight(&["graph", "--set", "shadow.max_length=5"]);
    assert!(!ok && err.contains("max_length must be in (0, 2]"), "{err}");
    assert!(!err.contains("technique"), "{err}");
    // an unknown key lists the other techniques' keys too
    let (ok, _, err) = voxlight(&["graph", "--set", "shadow.pases=5"]);
    assert!(
        !ok && err.contains("shadow.passes") && err.contains("shadow.fade"),
        "{err}"
    );
    // a technique quoted as JSON, and values printed as they were set
    let (ok, out, err) = voxlight(&[
        "params",
        "--set",
        "shadow.technique=\"smear\"",
        "--set",
        "tonemap.exposure=0.1",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("shadow.technique = \"smear\""), "{out}");
    assert!(out.contains("tonemap.exposure = 0.1\n"), "{out}");
    // a negative count names its flag
    let (ok, _, err) = voxlight(&["bench", "--frames", "-1"]);
    assert!(!ok && err.contains("--frames"), "{err}");
}

#[test]
fn bench_json_is_written_before_a_closed_stdout_ends_the_command() {
    let dir = tmp("bench-pipe");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut args = vec![
        "bench", "--frames", "1", "--warmup", "0", "--json", "r.json",
    ];
    args.extend_from_slice(SMALL);
    let (ok, err) = with_closed_stdout(&dir, &args);
    assert!(ok && !err.contains("panicked"), "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("r.json")).unwrap()).unwrap();
    assert!(v["frame_ms_median"].is_number(), "{v}");
}

#[test]
fn a_compare_run_that_fails_names_itself_and_keeps_the_runs_before_it() {
    // 96 lights: the smear's occlusion buffer (one f32 per light and light-volume
    // voxel, 320x180x8 at the default coverage) passes the 128 MiB storage-buffer
    // limit, while the unshadowed splat before it runs
    let dir = tmp("compare-fails");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let lights: Vec<String> = (0..96)
        .map(|i| {
            format!(
                "(position: ({}, 1.5, 1.0), colour: (1, 1, 1), intensity: 0.05, radius: 3.0)",
                (i % 12) as f32 - 6.0
            )
        })
        .collect();
    std::fs::write(
        dir.join("many.ron"),
        format!(
            "(camera: (position: (0, 2, 10), target: (0, 1, 0)), lights: [{}], objects: [(shape: Box(size: (12, 0.5, 4)))])",
            lights.join(", ")
        ),
    )
    .unwrap();
    let (ok, out) = voxlight_in(
        &dir,
        &[],
        &[
            "compare",
            "many.ron",
            "--width",
            "32",
            "--height",
            "18",
            "--frames",
            "1",
            "--warmup",
            "0",
            "--target",
            "0.2",
            "--cache",
            "cache",
            "--vary",
            "shadow.technique=unshadowed,smear",
            "--out",
            "report",
        ],
    );
    assert!(!ok, "{out}");
    assert!(
        out.contains("run 1 (shadow.technique=smear) failed")
            && out.contains("holds the 1 run(s) before it"),
        "{out}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report/results.json")).unwrap())
            .unwrap();
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0]["technique"], "unshadowed");
    assert!(dir.join("report/index.html").exists());
}

#[cfg(target_os = "linux")]
#[test]
fn a_file_cut_short_by_a_size_limit_is_removed_and_an_unopenable_one_kept() {
    let dir = tmp("size-limit");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // a 2 KiB file-size limit (SIGXFSZ ignored, so the write fails with EFBIG)
    // stops the PNG, some kilobytes, part way
    let mut args = vec![
        "-c".to_string(),
        "trap '' XFSZ; ulimit -f 2; exec \"$0\" \"$@\"".to_string(),
        env!("CARGO_BIN_EXE_voxlight").to_string(),
        "render".into(),
        "-o".into(),
        "cut.png".into(),
    ];
    args.extend(SMALL.iter().map(|s| s.to_string()));
    let out = Command::new("sh")
        .current_dir(&dir)
        .env("NODEVICE_SELECT", "1")
        .args(&args)
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{text}");
    assert!(
        text.contains("cannot write") && text.contains("cut.png"),
        "{text}"
    );
    assert!(
        !dir.join("cut.png").exists(),
        "a truncated cut.png was left"
    );
    // replacing a file with --force: the failed write leaves the old one whole
    std::fs::write(dir.join("old.png"), b"old").unwrap();
    let mut replace = args.clone();
    replace[5] = "old.png".into();
    replace.push("--force".into());
    let out = Command::new("sh")
        .current_dir(&dir)
        .env("NODEVICE_SELECT", "1")
        .args(&replace)
        .output()
        .expect("runs");
    assert!(
        !out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read(dir.join("old.png")).unwrap(), b"old");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    // a path that cannot even be opened for writing, by root either (a directory:
    // EISDIR), is left as it was, with what it holds
    let kept = dir.join("kept.json");
    std::fs::create_dir(&kept).unwrap();
    std::fs::write(kept.join("inside"), b"{}").unwrap();
    let e = voxlight::write_bytes(&kept, b"new").expect_err("a directory written over");
    assert!(e.to_string().contains("kept.json"), "{e}");
    assert!(kept.is_dir(), "the directory was replaced");
    assert_eq!(std::fs::read(kept.join("inside")).unwrap(), b"{}");
}

#[cfg(unix)]
#[test]
fn outputs_through_symbolic_links_keep_the_links() {
    let dir = tmp("links");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // a dangling link: the render goes to its target, the link stays
    std::os::unix::fs::symlink("target.png", dir.join("link.png")).unwrap();
    let mut args = vec!["render", "-o", "link.png"];
    args.extend_from_slice(SMALL);
    let (ok, out) = voxlight_in(&dir, &[], &args);
    assert!(ok, "{out}");
    assert!(std::fs::symlink_metadata(dir.join("link.png"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(image::open(dir.join("target.png")).unwrap().width(), 96);
    // a link to an existing file, replaced with --force: the file changes, the link stays
    std::fs::write(dir.join("real.png"), b"x").unwrap();
    std::os::unix::fs::symlink("real.png", dir.join("l2.png")).unwrap();
    let mut args = vec!["render", "-o", "l2.png", "--force"];
    args.extend_from_slice(SMALL);
    let (ok, out) = voxlight_in(&dir, &[], &args);
    assert!(ok, "{out}");
    assert!(std::fs::symlink_metadata(dir.join("l2.png"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(image::open(dir.join("real.png")).unwrap().width(), 96);
}

#[test]
fn a_closed_or_full_standard_output_is_not_a_panic() {
    // `voxlight params | head -1`: a closed pipe ends the command quietly
    let (ok, err) = with_closed_stdout(&std::env::temp_dir(), &["params"]);
    assert!(!err.contains("panicked"), "{err}");
    assert!(ok, "{err}");
    // a full disk is an error that says so
    #[cfg(target_os = "linux")]
    {
        let full = std::fs::File::create("/dev/full").unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_voxlight"))
            .args(["scenes"])
            .stdout(full)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && !err.contains("panicked"), "{err}");
        assert!(err.contains("standard output"), "{err}");
    }
}

#[test]
fn fluid_refuses_an_out_that_is_a_file() {
    let file = tmp("fluid-file");
    std::fs::write(&file, b"keep me").unwrap();
    for force in [false, true] {
        let mut args = vec!["fluid", "--frames", "1", "--out", file.to_str().unwrap()];
        if force {
            args.push("--force");
        }
        let (ok, _, err) = voxlight(&args);
        assert!(
            !ok && err.contains("invalid --out:") && err.contains("exists and is not a directory"),
            "{err}"
        );
        assert_eq!(std::fs::read(&file).unwrap(), b"keep me");
    }
}

#[test]
fn compare_refuses_a_varied_key_no_run_uses() {
    let out = tmp("compare-unused");
    let _ = std::fs::remove_dir_all(&out);
    // the smear has no `samples`: varying it would add no runs and vanish silently
    let (ok, _, err) = voxlight(&[
        "compare",
        "single_box",
        "--width",
        "16",
        "--height",
        "9",
        "--vary",
        "shadow.technique=smear",
        "--vary",
        "shadow.samples=8,16",
        "--set",
        "forward.ambient=0.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok, "{err}");
    // and a setting the reference does not follow is warned about first
    assert!(
        err.contains("warning: the reference does not follow forward.ambient"),
        "{err}"
    );
    assert!(
        err.contains("invalid --vary: `shadow.samples` is a parameter of none of the techniques this sweep runs (smear)"),
        "{err}"
    );
    assert!(!out.exists(), "wrote {}", out.display());
}

#[test]
fn render_fluid_out_of_range_is_named_and_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("voxlight-cli-fluid-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("wet.png");
    let json = dir.join("bench.json");
    let exr = dir.join("truth.exr");
    let report = dir.join("report");
    for bad in ["-1", "61", "nan", "inf"] {
        for args in [
            vec!["render", "single_box", "-o", out.to_str().unwrap()],
            vec!["bench", "single_box", "--json", json.to_str().unwrap()],
            vec!["reference", "single_box", "-o", exr.to_str().unwrap()],
            vec![
                "compare",
                "single_box",
                "--vary",
                "particles.soft_z=0,1",
                "--out",
                report.to_str().unwrap(),
            ],
        ] {
            let (ok, _, err) = voxlight(&[&args[..], &["--fluid", bad]].concat());
            assert!(
                !ok && err.contains("invalid --fluid:")
                    && err.contains("must be in [0, 60] seconds"),
                "{} --fluid {bad}: {err}",
                args[0]
            );
            if matches!(args[0], "render" | "bench") {
                let (ok, _, err) = voxlight(&[&args[..], &["--fire", bad]].concat());
                assert!(
                    !ok && err.contains("invalid --fire:")
                        && err.contains("must be in [0, 60] seconds"),
                    "{} --fire {bad}: {err}",
                    args[0]
                );
            }
            assert!(
                !out.exists() && !json.exists(),
                "{} --fluid {bad} wrote a file",
                args[0]
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `--aperture` and `--focus` look through a thin lens (the scene camera's): out of
/// range they are named and nothing is written; in range the frame is blurred away
/// from the focus and the same as a pinhole's with an aperture of 0.
#[test]
fn render_through_a_lens_and_bad_lens_flags_are_named() {
    let dir = std::env::temp_dir().join(format!("voxlight-cli-lens-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("lens.png");
    let json = dir.join("bench.json");
    for (flag, bad, why) in [
        ("--aperture", "-0.5", "must be a lens radius in [0, 1000]"),
        ("--aperture", "nan", "must be a lens radius in [0, 1000]"),
        ("--aperture", "2000", "must be a lens radius in [0, 1000]"),
        ("--focus", "0", "must be a distance in [1e-6, 1e9]"),
        ("--focus", "inf", "must be a distance in [1e-6, 1e9]"),
    ] {
        for args in [
            vec!["render", "cornell", "-o", out.to_str().unwrap()],
            vec!["bench", "cornell", "--json", json.to_str().unwrap()],
        ] {
            let (ok, _, err) = voxlight(&[&args[..], &[flag, bad]].concat());
            assert!(
                !ok && err.contains(&format!("invalid {flag}:")) && err.contains(why),
                "{} {flag} {bad}: {err}",
                args[0]
            );
            assert!(!out.exists() && !json.exists(), "{flag} {bad} wrote a file");
        }
    }
    let png = |name: &str, extra: &[&str]| {
        let p = dir.join(name);
        let args = [
            &[
                "render",
                "cornell",
                "--width",
                "96",
                "--height",
                "54",
                "-o",
                p.to_str().unwrap(),
            ][..],
            extra,
        ]
        .concat();
        let (ok, _, err) = voxlight(&args);
        assert!(ok, "{err}");
        std::fs::read(&p).unwrap()
    };
    let pinhole = png("pin.png", &[]);
    assert_eq!(png("zero.png", &["--aperture", "0"]), pinhole);
    assert_ne!(
        png("lens.png", &["--aperture", "1", "--focus", "8"]),
        pinhole
    );
    let (ok, out, err) = voxlight(&["graph", "cornell", "--aperture", "1"]);
    assert!(
        ok && out.contains("thin lens, scatter-as-gather"),
        "{out}{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `--velocity` and `--shutter` move the scene camera while the shutter is open: bad
/// values are named and nothing is written; a moving camera changes the frame, a
/// shutter of 0 (or no velocity) leaves it as the still camera's.
#[test]
fn render_a_moving_camera_and_bad_motion_flags_are_named() {
    let dir = std::env::temp_dir().join(format!("voxlight-cli-motion-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("motion.png");
    for (flag, bad, why) in [
        ("--velocity", "1,2", "must be three numbers X,Y,Z"),
        ("--velocity", "1,x,2", "not a number"),
        ("--velocity", "0,0,1e7", "at most 1e6"),
        ("--velocity", "0,nan,0", "at most 1e6"),
        ("--shutter", "-0.1", "must be an exposure in [0, 1] seconds"),
        ("--shutter", "2", "must be an exposure in [0, 1] seconds"),
    ] {
        let (ok, _, err) = voxlight(&["render", "cornell", "-o", out.to_str().unwrap(), flag, bad]);
        assert!(
            !ok && err.contains(&format!("invalid {flag}:")) && err.contains(why),
            "{flag} {bad}: {err}"
        );
        assert!(!out.exists(), "{flag} {bad} wrote a file");
    }
    let png = |name: &str, extra: &[&str]| {
        let p = dir.join(name);
        let args = [
            &[
                "render",
                "cornell",
                "--width",
                "96",
                "--height",
                "54",
                "-o",
                p.to_str().unwrap(),
            ][..],
            extra,
        ]
        .concat();
        let (ok, _, err) = voxlight(&args);
        assert!(ok, "{err}");
        std::fs::read(&p).unwrap()
    };
    let still = png("still.png", &[]);
    assert_eq!(
        png("closed.png", &["--velocity", "40,0,0", "--shutter", "0"]),
        still
    );
    let moving = png("moving.png", &["--velocity", "40,0,0", "--shutter", "0.05"]);
    assert_ne!(moving, still);
    // a negative first component is a value, not a flag
    let back = png("back.png", &["--velocity", "-40,0,0", "--shutter", "0.05"]);
    assert_ne!(back, still);
    assert_ne!(back, moving);
    let (ok, out, err) = voxlight(&["graph", "cornell", "--velocity", "1,0,0"]);
    assert!(
        ok && out.contains("camera motion, scatter-as-gather"),
        "{out}{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
