//! Renders a reference image and writes `<out>.exr`, `<out>.png` and the
//! sky visibility `<out>_sky.png` (S linearly, 1 as 255); it stops, before rendering, if any of
//! them exists.
//!
//! `cargo run --release -p voxlight-reference --example render -- [scene] [width] [height] [out] [target]`
//! (defaults: diorama 320 180 reference 0.01).

use std::path::PathBuf;
use std::time::Instant;

use voxlight_reference::{
    render, render_sky_visibility, write_exr, write_png, write_rgb8, Settings,
};
use voxlight_scene::Scene;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.into());
    let scene = Scene::open(&arg(0, "diorama"))?;
    let settings = Settings {
        target_rel_error: arg(4, "0.01").parse()?,
        ..Settings::new(arg(1, "320").parse()?, arg(2, "180").parse()?)
    };
    let out = PathBuf::from(arg(3, "reference"));
    let sky_name = format!(
        "{}_sky.png",
        out.file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("reference")
    );
    let sky_path = out.with_file_name(sky_name);
    for p in [
        out.with_extension("exr"),
        out.with_extension("png"),
        sky_path.clone(),
    ] {
        if p.exists() {
            return Err(format!("{} exists; remove it or pick another <out>", p.display()).into());
        }
    }
    let t = Instant::now();
    let progress = |f: f32| eprint!("\r{:5.1} %", 100.0 * f);
    let image = render(&scene, &settings, Some(&progress))?;
    eprintln!();
    println!(
        "full render: {:.2} s, {:?}",
        t.elapsed().as_secs_f64(),
        image.report
    );
    write_exr(&out.with_extension("exr"), &image)?;
    write_png(&out.with_extension("png"), &image, settings.exposure)?;
    let t = Instant::now();
    let sky = render_sky_visibility(&scene, &settings, None)?;
    println!(
        "sky visibility: {:.2} s, {:?}",
        t.elapsed().as_secs_f64(),
        sky.report
    );
    // S itself, linearly (0 -> 0, 1 -> 255), not through the display tonemap
    let s8: Vec<[u8; 3]> = sky
        .pixels
        .iter()
        .map(|p| p.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8))
        .collect();
    write_rgb8(&sky_path, sky.width, sky.height, &s8)?;
    Ok(())
}
