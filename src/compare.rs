//! `voxlight compare`: sweep settings and techniques, time every run, measure its error
//! against the CPU reference, and write results.json, a chart and an HTML report.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;
use voxlight_reference as reference;

use crate::bench::{bench, NodeStats};
use crate::chart::{Chart, Point};
use crate::graph::Gpu;
use crate::scene::Scene;
use crate::{apply_settings, standard_graph, technique_name, Error, Renderer};

/// What to sweep.
#[derive(Clone, Debug)]
pub struct CompareConfig {
    /// Scene name or path, for the report.
    pub scene_name: String,
    /// Output size.
    pub width: u32,
    /// Output size.
    pub height: u32,
    /// Frames timed per run (after `warmup`).
    pub frames: usize,
    /// Frames run before timing.
    pub warmup: usize,
    /// Settings applied to every run.
    pub base: Vec<String>,
    /// `KEY -> values`: the runs are their cartesian product, in order.
    pub vary: Vec<(String, Vec<String>)>,
    /// Output directory.
    pub out: PathBuf,
    /// Reference cache directory.
    pub cache: PathBuf,
    /// Reference render settings (size is overwritten).
    pub reference: reference::Settings,
    /// Write into a non-empty `out`.
    pub force: bool,
    /// Particles drawn in every run (the `particles` node) and laid over the reference
    /// images ([`reference::composite_particles`]); empty for none.
    pub particles: Vec<crate::lightvol::Sprite>,
}

/// Errors of one run against one reference.
#[derive(Clone, Debug, Serialize)]
pub struct RunErrors {
    /// The whole frame (direct + sky + emissive, and fog where the scene has it).
    pub full: reference::metrics::Metrics,
    /// The shadow node's own term: direct light + emissive (forward.ambient = 0).
    pub direct: reference::metrics::Metrics,
}

/// One run of the sweep.
#[derive(Clone, Debug, Serialize)]
pub struct RunRecord {
    /// Index, also in the image names.
    pub id: usize,
    /// The varied settings of this run.
    pub settings: BTreeMap<String, String>,
    /// Technique of the `shadow` node.
    pub technique: String,
    /// Per-node GPU ms.
    pub nodes: Vec<NodeStats>,
    /// Median frame ms.
    pub frame_ms_median: f64,
    /// p95 frame ms.
    pub frame_ms_p95: f64,
    /// Whether frame times are GPU timestamps.
    pub gpu_timestamps: bool,
    /// Errors against the reference.
    pub errors: RunErrors,
    /// Image files, relative to the output directory.
    pub images: BTreeMap<String, String>,
    /// Parameters of every node.
    pub params: serde_json::Value,
}

/// The reference the runs were measured against.
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceRecord {
    /// Render settings.
    pub settings: reference::Settings,
    /// Convergence of the full reference.
    pub report: reference::Report,
    /// Convergence of the direct-light reference.
    pub direct_report: reference::Report,
    /// Image files, relative to the output directory.
    pub images: BTreeMap<String, String>,
    /// Camera rays a pixel along each axis: `supersample`, or more through a lens or
    /// for a moving camera ([`reference::rays_a_side`]).
    pub rays_a_side: u32,
}

/// results.json.
#[derive(Clone, Debug, Serialize)]
pub struct Results {
    /// Scene name or path.
    pub scene: String,
    /// Adapter.
    pub adapter: String,
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
    /// Frames timed per run.
    pub frames: usize,
    /// Particles drawn in every run and laid over the reference (0: none).
    pub particles: usize,
    /// The reference.
    pub reference: ReferenceRecord,
    /// Every run.
    pub runs: Vec<RunRecord>,
}

/// Settings of the frame's look that the reference renders at their defaults only
/// (specular power 22, sky ambient 1, the scene's own fog density): a run that changes
/// one is scored against the default look.
pub const LOOK_KEYS: &[&str] = &["forward.specular_power", "forward.ambient", "fog.foginess"];

/// Parses `KEY=V1,V2,...`.
pub fn parse_vary(s: &str) -> Result<(String, Vec<String>), Error> {
    let bad = |reason: String| Error::Arg {
        name: "--vary",
        reason,
    };
    let (k, v) = crate::graph::params::split_assignment(s)
        .map_err(|_| bad(format!("`{s}` is not of the form KEY=V1,V2,...")))?;
    // split on the commas outside brackets, so a list value (`[1,0,0]`) stays whole
    let (mut values, mut depth, mut start) = (Vec::new(), 0i32, 0);
    for (i, c) in v.char_indices() {
        match c {
            '[' | '(' => depth += 1,
            ']' | ')' => depth -= 1,
            ',' if depth == 0 => {
                values.push(v[start..i].trim().to_string());
                start = i + 1;
            }
            _ => {}
        }
    }
    values.push(v[start..].trim().to_string());
    if depth != 0 {
        return Err(bad(format!("`{s}`: unbalanced brackets")));
    }
    if values.iter().any(|x| x.is_empty()) {
        return Err(bad(format!("`{s}` has an empty value")));
    }
    if let Some(d) = values
        .iter()
        .enumerate()
        .find(|(i, x)| values[..*i].contains(x))
        .map(|(_, x)| x)
    {
        return Err(bad(format!("`{s}` lists `{d}` twice")));
    }
    Ok((k.to_string(), values))
}

/// Checks that no key is varied twice (the second list would replace the first).
pub fn check_vary(vary: &[(String, Vec<String>)]) -> Result<(), Error> {
    for (i, (k, _)) in vary.iter().enumerate() {
        if vary[..i].iter().any(|(j, _)| j == k) {
            return Err(Error::Arg {
                name: "--vary",
                reason: format!("`{k}` is varied twice; list all its values in one --vary"),
            });
        }
    }
    Ok(())
}

fn product(vary: &[(String, Vec<String>)]) -> Vec<Vec<(String, String)>> {
    let mut out = vec![Vec::new()];
    for (k, vals) in vary {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                vals.iter().map(move |v| {
                    let mut p = prefix.clone();
                    p.push((k.clone(), v.clone()));
                    p
                })
            })
            .collect();
    }
    out
}

fn io(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn rgb_of(hdr_rgba: &[f32]) -> Vec<[f32; 3]> {
    hdr_rgba
        .chunks_exact(4)
        .map(|p| [p[0], p[1], p[2]])
        .collect()
}

/// The graph of one run: the base settings and the run's, the run's winning where both
/// set a key. Every `LABEL.technique` is applied first (the base's, then the run's), so
/// base parameters reach the node the run swapped in. A parameter of a node whose
/// technique this run swapped, which the new technique does not have (the gather's
/// `samples` for the unshadowed splat), is left out; the applied settings come back,
/// the run's own first.
fn build(
    scene: &Scene,
    cfg: &CompareConfig,
    run: &[(String, String)],
) -> Result<(crate::graph::Graph, Vec<(String, String)>), Error> {
    let mut g = standard_graph(scene, cfg.width, cfg.height)?;
    if !cfg.particles.is_empty() {
        crate::with_particles(&mut g, scene, cfg.particles.clone())?;
    }
    let base = cfg
        .base
        .iter()
        .map(|s| crate::split_set(s).map(|(k, v)| (k.to_string(), v.to_string())))
        .collect::<Result<Vec<_>, _>>()?;
    let is_tech = |k: &str| k.ends_with(".technique");
    let in_run = |k: &str| run.iter().any(|(r, _)| r == k);
    // the base's settings the run does not override, then the run's
    let merged: Vec<(String, String)> = base
        .iter()
        .filter(|(k, _)| !in_run(k))
        .chain(run.iter())
        .cloned()
        .collect();
    let tech: Vec<String> = merged
        .iter()
        .filter(|(k, _)| is_tech(k))
        .map(|(k, v)| format!("{k}={v}"))
        .collect();
    apply_settings(&mut g, &tech)?;
    // a key the node this run swapped in lacks, but another technique of that node has
    let other_technique_has = |key: &str| {
        let Some((label, param)) = key.split_once('.') else {
            return false;
        };
        let swapped = run
            .iter()
            .any(|(t, _)| is_tech(t) && t.trim_end_matches(".technique") == label);
        swapped
            && crate::TECHNIQUES
                .iter()
                .filter(|(l, _)| *l == label)
                .flat_map(|(_, names)| names.iter())
                .filter_map(|name| crate::technique_node(label, name))
                .any(|n| n.params().get(param).is_some())
    };
    // whether the node now in the key's label has the key
    let has = |g: &crate::graph::Graph, key: &str| {
        key.split_once('.').is_some_and(|(label, param)| {
            g.params()
                .get(label)
                .is_some_and(|p| p.get(param).is_some())
        })
    };
    let mut applied: Vec<(String, String)> = Vec::new();
    for (k, v) in merged.iter().filter(|(k, _)| !is_tech(k)) {
        if !has(&g, k) && other_technique_has(k) {
            continue;
        }
        apply_settings(&mut g, &[format!("{k}={v}")])?;
        applied.push((k.clone(), v.clone()));
    }
    // the run's settings first (its techniques, then its parameters), as it listed them
    let mut out: Vec<(String, String)> = run.iter().filter(|(k, _)| is_tech(k)).cloned().collect();
    out.extend(applied.iter().filter(|(k, _)| in_run(k)).cloned());
    Ok((g, out))
}

/// Runs the sweep. `on_run` sees each record as soon as it is measured.
pub fn compare(
    scene: &Scene,
    cfg: &CompareConfig,
    gpu: Gpu,
    mut on_run: impl FnMut(&RunRecord),
) -> Result<Results, Error> {
    if cfg.frames == 0 {
        return Err(Error::Arg {
            name: "--frames",
            reason: "must be at least 1".into(),
        });
    }
    check_vary(&cfg.vary)?;
    let out = &cfg.out;
    if out.exists()
        && !cfg.force
        && std::fs::read_dir(out)
            .map_err(|e| io(out, e))?
            .next()
            .is_some()
    {
        return Err(Error::Arg {
            name: "--out",
            reason: format!(
                "{} is not empty; pass --force to write the report into it (replacing \
                 results.json, index.html, chart.* and reference*, and removing an earlier \
                 report's runNNN*.png)",
                out.display()
            ),
        });
    }
    // (the earlier report's run images are removed below, once the settings pass)
    // Check every run's settings before the (slow) reference render, and before
    // anything is written, drop settings a run's technique does not have, and drop
    // runs that end up identical.
    let mut runs: Vec<Vec<(String, String)>> = Vec::new();
    let mut seen: Vec<(String, String)> = Vec::new();
    // every varied key some run applied
    let mut used: Vec<String> = Vec::new();
    for run in product(&cfg.vary) {
        let (g, applied) = build(scene, cfg, &run)?;
        used.extend(applied.iter().map(|(k, _)| k.clone()));
        let key = (run_technique(&g)?, g.params().to_string());
        if !seen.contains(&key) {
            seen.push(key);
            runs.push(applied);
        }
    }
    // a varied key that no run's technique has would vanish from the sweep silently
    if let Some((k, _)) = cfg
        .vary
        .iter()
        .find(|(k, _)| !k.ends_with(".technique") && !used.contains(k))
    {
        // each technique once, in the order the sweep first runs it
        let mut techniques: Vec<&str> = Vec::new();
        for (t, _) in &seen {
            if !techniques.contains(&t.as_str()) {
                techniques.push(t);
            }
        }
        return Err(Error::Arg {
            name: "--vary",
            reason: format!(
                "`{k}` is a parameter of none of the techniques this sweep runs ({}): \
                 vary the technique over one that has it, or leave `{k}` out",
                techniques.join(", ")
            ),
        });
    }
    // one reference for every run: its particles move over one exposure and cast
    // shadows of one opacity
    if let Some((k, _)) = cfg.vary.iter().find(|(k, _)| {
        !cfg.particles.is_empty() && (k == "particles.shutter" || k == "particle_volume.opacity")
    }) {
        return Err(Error::Arg {
            name: "--vary",
            reason: format!(
                "`{k}` cannot be varied: one reference serves every run, its particles \
                 moving over one exposure and casting shadows of one opacity; set it with --set"
            ),
        });
    }
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;

    let mut rs = cfg.reference.clone();
    rs.width = cfg.width;
    rs.height = cfg.height;
    let exposure = rs.exposure;
    rs.terms = reference::Terms {
        fog: scene.fog_density > 0.0,
        ..reference::Terms::ALL
    };
    let mut direct_settings = rs.clone();
    direct_settings.terms = reference::Terms {
        direct: true,
        emissive: true,
        ..reference::Terms::NONE
    };
    // the particles' exposure and shadow opacity as the base settings give the frame
    let (shutter, opacity) = if cfg.particles.is_empty() {
        (0.0, 0.0)
    } else {
        let (g, _) = build(scene, cfg, &[])?;
        let p = g.params();
        (
            p["particles"]["shutter"]
                .as_f64()
                .unwrap_or(crate::lightvol::ParticleParams::default().shutter as f64)
                as f32,
            p["particle_volume"]["opacity"]
                .as_f64()
                .unwrap_or(crate::lightvol::ParticleVolumeParams::default().opacity as f64)
                as f32,
        )
    };
    let occluders = crate::fluid::reference_occluders(&cfg.particles, opacity)?;
    // refused before the references render, which may take minutes
    reference::check_particles_camera(
        scene,
        &crate::fluid::reference_particles(&cfg.particles, 0.0),
    )?;
    let full_ref =
        reference::render_cached_with_occluders(scene, &rs, Some(&occluders), &cfg.cache, None)?;
    let direct_ref = reference::render_cached_with_occluders(
        scene,
        &direct_settings,
        Some(&occluders),
        &cfg.cache,
        None,
    )?;
    // the particles over both, lit as each reference lights them (the direct one
    // without the sky), shadowed by one another
    let (full_ref, direct_ref) = if cfg.particles.is_empty() {
        (full_ref, direct_ref)
    } else {
        let parts = crate::fluid::reference_particles(&cfg.particles, shutter);
        (
            reference::composite_particles(scene, &rs, &full_ref, &parts, Some(&occluders))?,
            reference::composite_particles(
                scene,
                &direct_settings,
                &direct_ref,
                &parts,
                Some(&occluders),
            )?,
        )
    };
    reference::write_png(&out.join("reference.png"), &full_ref, exposure)?;
    reference::write_exr(&out.join("reference.exr"), &full_ref)?;
    reference::write_png(&out.join("reference-direct.png"), &direct_ref, exposure)?;
    let mut ref_images = BTreeMap::new();
    ref_images.insert("full".into(), "reference.png".into());
    ref_images.insert("full_exr".into(), "reference.exr".into());
    ref_images.insert("direct".into(), "reference-direct.png".into());

    let mut results = Results {
        scene: cfg.scene_name.clone(),
        adapter: gpu.describe(),
        width: cfg.width,
        height: cfg.height,
        frames: cfg.frames,
        particles: cfg.particles.len(),
        reference: ReferenceRecord {
            rays_a_side: reference::rays_a_side(scene, &rs),
            settings: rs,
            report: full_ref.report.clone(),
            direct_report: direct_ref.report.clone(),
            images: ref_images,
        },
        runs: Vec::new(),
    };
    // with --force into an earlier report: its run images go (once the reference is
    // rendered, so a failed render leaves that report whole), so none of a longer
    // sweep is left beside this one's
    crate::remove_earlier_outputs(out, |n| {
        crate::numbered(n, "run", 3, &[".png", "-heatmap.png", "-reference.png"])
    })?;
    // a report with no runs yet: a first run that fails leaves a report that says so
    // (and replaces a stale one in a directory reused with --force)
    write_outputs(&results, out)?;
    let mut gpu = Some(gpu);
    for (id, run) in runs.iter().enumerate() {
        // the report is rewritten after every run, so a run that fails (a resource
        // past the device's limits, say) leaves the finished ones readable
        let rec = measure_run(
            scene,
            cfg,
            id,
            run,
            &mut gpu,
            &full_ref,
            &direct_ref,
            exposure,
        )
        .map_err(|e| Error::Run {
            id,
            settings: run
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(" "),
            out: out.clone(),
            source: Box::new(e),
        })?;
        on_run(&rec);
        results.runs.push(rec);
        write_outputs(&results, out)?;
    }
    if let Some(g) = &gpu {
        results.adapter = g.describe();
    }
    write_outputs(&results, out)?;
    Ok(results)
}

/// One run of the sweep: its graph on the GPU (handed back in `gpu` when it
/// succeeds), its timings, its errors against both references and its images.
#[allow(clippy::too_many_arguments)]
fn measure_run(
    scene: &Scene,
    cfg: &CompareConfig,
    id: usize,
    run: &[(String, String)],
    gpu: &mut Option<Gpu>,
    full_ref: &reference::Image,
    direct_ref: &reference::Image,
    exposure: f32,
) -> Result<RunRecord, Error> {
    let out = &cfg.out;
    {
        let (g, _) = build(scene, cfg, run)?;
        let technique = run_technique(&g)?;
        // a run with bloom is scored against the references with the full-resolution
        // bloom its node approximates (bloom is a look the reference does not render)
        let bloom: Option<crate::lightvol::BloomParams> = g
            .params()
            .get("bloom")
            .and_then(|b| serde_json::from_value(b.clone()).ok())
            .filter(|b: &crate::lightvol::BloomParams| b.strength > 0.0);
        let bloomed = |img: &reference::Image| {
            bloom.as_ref().map(|b| reference::Image {
                pixels: crate::lightvol::bloom_exact(&img.pixels, [img.width, img.height], b),
                ..img.clone()
            })
        };
        let (full_bloom, direct_bloom) = (bloomed(full_ref), bloomed(direct_ref));
        let full_ref = full_bloom.as_ref().unwrap_or(full_ref);
        let direct_ref = direct_bloom.as_ref().unwrap_or(direct_ref);
        let reference_exposure = exposure;
        // both images are scored as this run shows them: at its own exposure
        // (`--set` or `--vary tonemap.exposure`), where the graph has a tonemap
        let exposure = g.params()["tonemap"]["exposure"]
            .as_f64()
            .map_or(exposure, |e| e as f32);
        let Some(device) = gpu.take() else {
            return Err(Error::Arg {
                name: "--vary",
                reason: "the GPU was lost in an earlier run".into(),
            });
        };
        let mut r = Renderer::new(device, g, [cfg.width, cfg.height])?;
        let report = bench(&mut r, &cfg.scene_name, cfg.warmup, cfg.frames)?;
        let full = rgb_of(&r.read_hdr()?);
        // the direct-light reference has neither the sky nor the fog
        r.graph.set_param("forward.ambient", "0")?;
        if r.graph.params().get("particles").is_some() {
            r.graph.set_param("particles.ambient", "0")?;
        }
        if r.graph.params().get("fog").is_some() {
            r.graph.set_param("fog.foginess", "0")?;
        }
        r.frame()?;
        let direct = rgb_of(&r.read_hdr()?);
        let errors = RunErrors {
            full: reference::metrics::compare(full_ref, &full, exposure)?,
            direct: reference::metrics::compare(direct_ref, &direct, exposure)?,
        };
        let mut images = BTreeMap::new();
        let render_name = format!("run{id:03}.png");
        let rgb8: Vec<[u8; 3]> = full
            .iter()
            .map(|&p| reference::tonemap(p, exposure))
            .collect();
        reference::write_rgb8(&out.join(&render_name), cfg.width, cfg.height, &rgb8)?;
        images.insert("render".into(), render_name);
        let flip =
            reference::metrics::flip(&full_ref.to_rgb8(exposure), &rgb8, cfg.width, cfg.height)?;
        let heat_name = format!("run{id:03}-heatmap.png");
        reference::metrics::write_heatmap(
            &out.join(&heat_name),
            &flip.errors,
            cfg.width,
            cfg.height,
            1.0,
        )?;
        images.insert("heatmap".into(), heat_name);
        // reference.png is at the reference's exposure and without bloom: a run at
        // another one, or with bloom, gets the reference as it was scored against,
        // beside its render
        if exposure != reference_exposure || bloom.is_some() {
            let name = format!("run{id:03}-reference.png");
            reference::write_png(&out.join(&name), full_ref, exposure)?;
            images.insert("reference".into(), name);
        }
        let rec = RunRecord {
            id,
            settings: run.iter().cloned().collect(),
            technique,
            nodes: report.nodes,
            frame_ms_median: report.frame_ms_median,
            frame_ms_p95: report.frame_ms_p95,
            gpu_timestamps: report.gpu_timestamps,
            errors,
            images,
            params: report.params,
        };
        *gpu = Some(r.into_gpu());
        Ok(rec)
    }
}

/// A run's error on the chart: its mean FLIP, or NaN (off the chart and the Pareto
/// front) for a run that left NaN or infinite pixels, which is broken however its
/// tonemapped, so finite, FLIP scores.
pub fn chart_error(m: &reference::metrics::Metrics) -> f64 {
    if m.non_finite > 0 {
        f64::NAN
    } else {
        m.flip_mean as f64
    }
}

/// The chart of a result set: frame time against mean FLIP, one series per technique.
pub fn chart(results: &Results) -> Chart {
    Chart {
        title: format!(
            "{}: speed vs accuracy ({}x{})",
            results.scene, results.width, results.height
        ),
        x_title: "frame time (ms, median)".into(),
        y_title: "error (mean FLIP vs reference)".into(),
        points: results
            .runs
            .iter()
            .map(|r| Point {
                x: r.frame_ms_median,
                y: chart_error(&r.errors.full),
                series: r.technique.clone(),
                label: r
                    .settings
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(" "),
            })
            .collect(),
    }
}

fn write_outputs(results: &Results, out: &Path) -> Result<(), Error> {
    let json = serde_json::to_string_pretty(results).map_err(|e| io(out, e))?;
    let p = out.join("results.json");
    crate::write_bytes(&p, json.as_bytes())?;
    let c = chart(results);
    let p = out.join("chart.svg");
    crate::write_bytes(&p, c.svg().as_bytes())?;
    let (px, w, h) = c.png_pixels();
    let p = out.join("chart.png");
    let rgba: Vec<u8> = px
        .chunks_exact(3)
        .flat_map(|c| [c[0], c[1], c[2], 255])
        .collect();
    crate::write_png(&p, &rgba, w, h, true)?;
    let p = out.join("index.html");
    crate::write_bytes(&p, html(results).as_bytes())?;
    Ok(())
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// What the reference holds, in words, for the report.
fn reference_terms(t: &reference::Terms) -> String {
    let mut terms = Vec::new();
    if t.direct {
        terms.push("direct light with exact ray-traced visibility");
    }
    if t.sky {
        terms.push("sky light with Monte Carlo sky visibility");
    }
    if t.fog {
        terms.push("the fog's attenuation and single scattering (Monte Carlo)");
    }
    if t.emissive {
        terms.push("emissive surfaces");
    }
    terms.join(", ")
}

fn html(r: &Results) -> String {
    let mut rows = String::new();
    let mut figures = String::new();
    for run in &r.runs {
        let settings = run
            .settings
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(" ");
        let e = &run.errors;
        rows.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.4}</td><td>{:.4}</td><td>{:.4}</td><td>{:.4}</td><td>{:.2}</td><td>{:.4}</td><td>{:.4}</td></tr>\n",
            run.id,
            esc(&settings),
            esc(&run.technique),
            run.frame_ms_median,
            run.frame_ms_p95,
            e.full.flip_mean,
            e.full.flip_p95,
            e.full.rmse,
            e.full.rel_mse,
            e.full.psnr,
            e.full.ssim,
            e.direct.flip_mean
        ));
        // the reference at the run's exposure, where it differs from reference.png's
        let reference = run
            .images
            .get("reference")
            .map(|r| format!("<img src=\"{r}\">"))
            .unwrap_or_default();
        figures.push_str(&format!(
            "<figure>{reference}<img src=\"{}\"><img src=\"{}\"><figcaption>run {}: {} ({}), {:.2} ms, FLIP {:.4}</figcaption></figure>\n",
            run.images["render"],
            run.images["heatmap"],
            run.id,
            esc(&settings),
            esc(&run.technique),
            run.frame_ms_median,
            e.full.flip_mean
        ));
    }
    format!(
        r#"<!doctype html>
<html><head><meta charset="utf-8"><title>voxlight compare: {scene}</title>
<style>body{{font-family:sans-serif;margin:2em}} table{{border-collapse:collapse}} td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}} th{{cursor:pointer;background:#eee}} figure{{display:inline-block;margin:8px}} img{{image-rendering:pixelated;margin-right:4px}}</style></head>
<body>
<h1>voxlight compare: {scene}</h1>
<p>{w}x{h} on {adapter}; {frames} timed frames per run. Errors against the CPU reference ({terms}; {rays}; mean relative standard error {rel:.4}).</p>
<h2>Speed vs accuracy</h2>
<img src="chart.png" alt="frame time vs error"> <p><a href="chart.svg">chart.svg</a> · <a href="results.json">results.json</a></p>
<h2>Runs</h2>
<p>Click a column to sort.</p>
<table id="runs"><thead><tr><th>run</th><th>settings</th><th>technique</th><th>frame ms (median)</th><th>frame ms (p95)</th><th>FLIP mean</th><th>FLIP p95</th><th>RMSE</th><th>rel MSE</th><th>PSNR dB</th><th>SSIM</th><th>direct FLIP mean</th></tr></thead>
<tbody>
{rows}</tbody></table>
<h2>Reference</h2>
<figure><img src="reference.png"><figcaption>full reference</figcaption></figure>
<figure><img src="reference-direct.png"><figcaption>direct light only</figcaption></figure>
<h2>Each run (render, FLIP error map)</h2>
{figures}
<script>
document.querySelectorAll('#runs th').forEach((th, col) => th.addEventListener('click', () => {{
  const body = document.querySelector('#runs tbody');
  const rows = Array.from(body.rows);
  const num = rows.every(r => !isNaN(parseFloat(r.cells[col].textContent)));
  const dir = th.dataset.dir === 'asc' ? -1 : 1; th.dataset.dir = dir === 1 ? 'asc' : 'desc';
  rows.sort((a, b) => {{ const x = a.cells[col].textContent, y = b.cells[col].textContent;
    return dir * (num ? parseFloat(x) - parseFloat(y) : x.localeCompare(y)); }});
  rows.forEach(r => body.appendChild(r));
}}));
</script>
</body></html>
"#,
        scene = esc(&r.scene),
        w = r.width,
        h = r.height,
        adapter = esc(&r.adapter),
        frames = r.frames,
        rel = r.reference.report.mean_rel_error,
        terms = reference_terms(&r.reference.settings.terms),
        rays = match r.reference.rays_a_side {
            1 => "one ray through each pixel centre".to_string(),
            s => format!("{s}x{s} rays per pixel, box-filtered"),
        },
        rows = rows,
        figures = figures
    )
}

/// A run's technique as the report and the chart's series name it: the shadow
/// technique, and ` + mlaa` (any `aa` technique but `none`) where the frame
/// anti-aliases.
fn run_technique(g: &crate::graph::Graph) -> Result<String, Error> {
    let shadow = technique_name(g, "shadow")?;
    Ok(match technique_name(g, "aa") {
        Ok(aa) if aa != "none" => format!("{shadow} + {aa}"),
        _ => shadow,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_with_non_finite_pixels_is_off_the_chart_and_the_front() {
        let (w, h) = (16u32, 8u32);
        let n = (w * h) as usize;
        let pixels: Vec<[f32; 3]> = (0..n).map(|i| [i as f32 / n as f32; 3]).collect();
        let truth = reference::Image::exact(w, h, pixels.clone());
        let mut broken = pixels.clone();
        broken[5] = [f32::NAN; 3];
        let good = reference::metrics::compare(&truth, &pixels, 1.0).unwrap();
        let bad = reference::metrics::compare(&truth, &broken, 1.0).unwrap();
        // the tonemap makes the NaN black: its FLIP alone would look fine
        assert!(bad.flip_mean.is_finite() && bad.non_finite == 1);
        assert_eq!(chart_error(&good), 0.0);
        assert!(chart_error(&bad).is_nan());
        let point = |y| crate::chart::Point {
            x: 1.0,
            y,
            series: "gather".into(),
            label: String::new(),
        };
        // the broken run, fastest and with the lowest FLIP, is not on the front
        let points = [point(chart_error(&bad)), point(0.1)];
        assert_eq!(crate::chart::pareto(&points), [1]);
    }

    fn config(base: &[&str]) -> CompareConfig {
        CompareConfig {
            scene_name: "single_box".into(),
            width: 64,
            height: 36,
            frames: 1,
            warmup: 0,
            base: base.iter().map(|s| s.to_string()).collect(),
            vary: Vec::new(),
            out: PathBuf::from("unused"),
            cache: PathBuf::from("unused"),
            reference: reference::Settings::default(),
            force: false,
            particles: Vec::new(),
        }
    }

    fn run(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    fn error(scene: &Scene, cfg: &CompareConfig, r: &[(&str, &str)]) -> Error {
        match build(scene, cfg, &run(r)) {
            Ok(_) => panic!("{r:?} should not build"),
            Err(e) => e,
        }
    }

    fn param(g: &crate::graph::Graph, node: &str, key: &str) -> serde_json::Value {
        g.params()[node][key].clone()
    }

    #[test]
    fn vary_lists_split_outside_brackets_and_refuse_empty_or_repeated_values() {
        let (k, v) = parse_vary("voxelize.anchor_shift=[0,0,0], [1, 0,0]").unwrap();
        assert_eq!(k, "voxelize.anchor_shift");
        assert_eq!(v, ["[0,0,0]", "[1, 0,0]"]);
        assert_eq!(parse_vary("shadow.samples=8,16").unwrap().1, ["8", "16"]);
        for (bad, why) in [
            ("shadow.samples=8,,16", "empty value"),
            ("shadow.samples=", "empty value"),
            ("shadow.samples=8,8", "lists `8` twice"),
            ("voxelize.anchor_shift=[0,0", "unbalanced"),
        ] {
            let e = parse_vary(bad).unwrap_err().to_string();
            assert!(e.contains("--vary") && e.contains(why), "{bad}: {e}");
        }
        let twice = vec![
            ("shadow.samples".to_string(), vec!["8".to_string()]),
            ("shadow.samples".to_string(), vec!["4".to_string()]),
        ];
        let e = check_vary(&twice).unwrap_err().to_string();
        assert!(e.contains("varied twice"), "{e}");
    }

    #[test]
    fn base_settings_reach_the_node_a_run_swaps_in() {
        let scene = Scene::builtin("single_box").unwrap();
        // a base parameter of the gather, with the technique varied
        let cfg = config(&["shadow.samples=8", "fog.steps=5"]);
        let (g, applied) = build(&scene, &cfg, &run(&[("shadow.technique", "gather")])).unwrap();
        assert_eq!(param(&g, "shadow", "samples"), 8.0);
        assert_eq!(param(&g, "fog", "steps"), 5);
        assert_eq!(applied, run(&[("shadow.technique", "gather")]));
        // the smear has no `samples`: left out, the other base setting kept
        let (g, _) = build(&scene, &cfg, &run(&[("shadow.technique", "smear")])).unwrap();
        assert_eq!(technique_name(&g, "shadow").unwrap(), "smear");
        assert_eq!(param(&g, "fog", "steps"), 5);
        // a base parameter only the smear has
        let cfg = config(&["shadow.passes=3"]);
        let (g, _) = build(&scene, &cfg, &run(&[("shadow.technique", "smear")])).unwrap();
        assert_eq!(param(&g, "shadow", "passes"), 3);
    }

    #[test]
    fn a_run_overrides_the_base_and_bad_base_keys_are_errors() {
        let scene = Scene::builtin("single_box").unwrap();
        let cfg = config(&["shadow.samples=8", "shadow.technique=smear"]);
        let (g, applied) = build(
            &scene,
            &cfg,
            &run(&[("shadow.technique", "gather"), ("shadow.samples", "12")]),
        )
        .unwrap();
        assert_eq!(technique_name(&g, "shadow").unwrap(), "gather");
        assert_eq!(param(&g, "shadow", "samples"), 12.0);
        assert_eq!(
            applied,
            run(&[("shadow.technique", "gather"), ("shadow.samples", "12")])
        );
        // a key no technique of the node has is an error, even in a run that swaps it
        for (base, r) in [
            ("shadow.nonsense=1", ("shadow.technique", "smear")),
            ("shadow.nonsense=1", ("fog.steps", "4")),
        ] {
            let e = error(&scene, &config(&[base]), &[r]);
            assert!(e.to_string().contains("shadow.nonsense"), "{e}");
        }
        let e = error(
            &scene,
            &config(&[]),
            &[("shadow.technique", "smear"), ("shadow.bogus", "2")],
        );
        assert!(e.to_string().contains("shadow.bogus"), "{e}");
    }
}
