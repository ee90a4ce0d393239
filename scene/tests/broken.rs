//! Every file in tests/broken/ is a realistic mistake; loading it must fail
//! cleanly (no panic) with an error that names the problem.
//!
//! Each file starts with one or more `// expect: TEXT` comment lines; the
//! error's Display must contain every TEXT.

use std::path::PathBuf;

use voxlight_scene::Scene;

#[test]
fn broken_scenes_fail_with_useful_errors() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/broken");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/broken exists")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    assert_eq!(
        files.len(),
        53,
        "broken scenes found (update the count with the README)"
    );

    let mut failures = Vec::new();
    for path in &files {
        let name = path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let src = std::fs::read_to_string(path).expect("readable");
        let expects: Vec<&str> = src
            .lines()
            .map_while(|l| l.trim().strip_prefix("// expect:"))
            .map(str::trim)
            .collect();
        assert!(
            !expects.is_empty(),
            "{name}: first line must be `// expect: ...`"
        );

        let p = path.clone();
        let result = std::panic::catch_unwind(move || Scene::load(&p));
        let Ok(result) = result else {
            failures.push(format!("{name}: PANICKED"));
            continue;
        };
        match result {
            Ok(_) => failures.push(format!("{name}: loaded without error")),
            Err(e) => {
                let msg = e.to_string();
                println!("{name}: {msg}");
                for want in &expects {
                    if !msg.contains(want) {
                        failures.push(format!("{name}: error `{msg}` lacks `{want}`"));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}
