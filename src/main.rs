//! The `voxlight` command line.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use voxlight::scene::{builtin_names, Scene, DEFAULT_SCENE};
use voxlight::{apply_settings, bench, standard_graph, write_png, Error, Renderer};

/// `println!` that returns [`Error::Stdout`] instead of panicking when standard
/// output is closed or full (`voxlight params | head -1`, `> /dev/full`).
macro_rules! say {
    ($($t:tt)*) => {
        writeln!(std::io::stdout().lock(), $($t)*).map_err(Error::Stdout)?
    };
}

/// `print!` that returns [`Error::Stdout`] instead of panicking.
macro_rules! say_raw {
    ($($t:tt)*) => {
        write!(std::io::stdout().lock(), $($t)*).map_err(Error::Stdout)?
    };
}

#[derive(Parser)]
#[command(
    name = "voxlight",
    version,
    about = "Voxel-based real-time lighting after LittleBigPlanet 2, on wgpu"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Render one frame to a PNG (default: the `diorama` scene at 640x360 to voxlight.png).
    Render {
        #[command(flatten)]
        frame: FrameArgs,
        /// Output PNG.
        #[arg(short, long, default_value = "voxlight.png")]
        output: PathBuf,
        /// Overwrite the output if it exists.
        #[arg(short, long)]
        force: bool,
        /// Pour FLIP water onto the scene for this many seconds (0 to 60) and draw it
        /// into the frame, lit by the light volumes (as a liquid surface, the `gloop`
        /// node; see `--water`).
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
        fluid: Option<f32>,
        /// How `--fluid` water is drawn: `gloop`, a liquid surface from splatted
        /// normals (the `gloop` node), or `sprites`, lit alpha sprites (the `particles`
        /// node, as the reference composites them).
        #[arg(long, value_enum, default_value_t = WaterArg::Gloop)]
        water: WaterArg,
        /// Burn a fire (the FLIP gas sim from a hot source on the floor) for this many
        /// seconds (0 to 60) and draw its smoke and heat into the frame.
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
        fire: Option<f32>,
    },
    /// Print the compiled frame graph (`--dot` for Graphviz).
    Graph {
        #[command(flatten)]
        frame: FrameArgs,
        /// Graphviz DOT output.
        #[arg(long)]
        dot: bool,
    },
    /// List the built-in scenes.
    Scenes,
    /// List every node parameter (`--set` key) with its current value.
    Params {
        #[command(flatten)]
        frame: FrameArgs,
    },
    /// Time frames: median and p95 GPU ms per node and per frame.
    Bench {
        #[command(flatten)]
        frame: FrameArgs,
        /// Frames measured after warm-up.
        #[arg(long, default_value_t = 60, allow_negative_numbers = true)]
        frames: usize,
        /// Frames run before measuring.
        #[arg(long, default_value_t = 5, allow_negative_numbers = true)]
        warmup: usize,
        /// Write the report as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Overwrite the JSON file if it exists.
        #[arg(short, long)]
        force: bool,
        /// Draw this many seconds of FLIP water poured onto the scene, as `render
        /// --fluid` does (the pour is simulated once, before the frames are timed).
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
        fluid: Option<f32>,
        /// How `--fluid` water is drawn, as `render --water`.
        #[arg(long, value_enum, default_value_t = WaterArg::Gloop)]
        water: WaterArg,
        /// Draw this many seconds of fire, as `render --fire` does.
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
        fire: Option<f32>,
    },
    /// Render the CPU ground truth: linear HDR EXR plus a tonemapped PNG beside it.
    Reference {
        /// A built-in scene name or a .ron path.
        #[arg(default_value = DEFAULT_SCENE)]
        scene: String,
        /// Output EXR (the PNG goes beside it).
        #[arg(short, long, default_value = "reference.exr")]
        output: PathBuf,
        /// Width in pixels (1 to 8192).
        #[arg(long, default_value_t = 640, allow_negative_numbers = true,
              value_parser = clap::value_parser!(u32).range(1..=8192))]
        width: u32,
        /// Height in pixels (1 to 8192).
        #[arg(long, default_value_t = 360, allow_negative_numbers = true,
              value_parser = clap::value_parser!(u32).range(1..=8192))]
        height: u32,
        /// Terms to render: any of direct, sky, fog, emissive, or all.
        #[arg(long, value_delimiter = ',', default_value = "all")]
        terms: Vec<String>,
        /// Target relative standard error per pixel for the Monte Carlo terms.
        #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
        target: f32,
        /// Random seed.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
        seed: u64,
        /// Rays per pixel along each axis (1 to 8): the mean of N x N sub-pixels, the
        /// box-filtered image anti-aliasing aims at.
        #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
        supersample: u32,
        /// Cache directory for finished renders.
        #[arg(long, default_value = ".voxlight-cache")]
        cache: PathBuf,
        /// Overwrite existing outputs.
        #[arg(short, long)]
        force: bool,
        /// Pour FLIP water onto the scene for this many seconds (0 to 60) and lay its
        /// particles over the image as sprites, lit exactly at their centres.
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
        fluid: Option<f32>,
    },
    /// Sweep settings and techniques; time each run and measure its error against the reference.
    Compare {
        #[command(flatten)]
        frame: FrameArgs,
        /// KEY=V1,V2,... (any --set key, including shadow.technique); repeat for a cartesian product.
        #[arg(long, value_name = "KEY=V1,V2,...", required = true)]
        vary: Vec<String>,
        /// Frames timed per run, after warm-up.
        #[arg(long, default_value_t = 10, allow_negative_numbers = true)]
        frames: usize,
        /// Frames run before timing.
        #[arg(long, default_value_t = 2, allow_negative_numbers = true)]
        warmup: usize,
        /// Output directory (must be empty or absent unless --force).
        #[arg(long)]
        out: PathBuf,
        /// Target relative standard error of the reference.
        #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
        target: f32,
        /// Reference rays per pixel along each axis (1 to 8), to score anti-aliasing
        /// (`--vary aa.technique=none,mlaa`) against a box-filtered image.
        #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
        supersample: u32,
        /// Cache directory for reference renders.
        #[arg(long, default_value = ".voxlight-cache")]
        cache: PathBuf,
        /// Write into a non-empty output directory: replaces results.json, index.html,
        /// chart.png, chart.svg and the reference images, and removes an earlier
        /// report's runNNN*.png.
        #[arg(short, long)]
        force: bool,
        /// Pour FLIP water onto the scene for this many seconds (0 to 60) and draw it
        /// in every run, as lit sprites (the `particles` node: the reference's model,
        /// `render --water sprites`), and over the reference (its particles lit
        /// exactly there).
        #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
        fluid: Option<f32>,
    },
    /// Run the FLIP fluid solver: a PNG particle plot per frame and front.csv.
    Fluid {
        /// Which simulation.
        #[arg(long, value_enum, default_value = "water")]
        sim: SimArg,
        /// Pour water onto this scene (a built-in name or a RON file) instead
        /// of the dam break; its geometry is the collision.
        #[arg(long)]
        scene: Option<String>,
        /// Frames to simulate.
        #[arg(long, default_value_t = 120, allow_negative_numbers = true)]
        frames: usize,
        /// Seconds per frame (more than 0, at most 0.1).
        #[arg(long, default_value_t = 1.0 / 60.0, allow_negative_numbers = true)]
        dt: f32,
        /// Plot width in pixels.
        #[arg(long, default_value_t = 512, allow_negative_numbers = true)]
        width: usize,
        /// Plot height in pixels.
        #[arg(long, default_value_t = 256, allow_negative_numbers = true)]
        height: usize,
        /// Output directory (must be empty or absent unless --force).
        #[arg(long)]
        out: PathBuf,
        /// Write into a non-empty directory: replaces front.csv, gas.csv and
        /// frame_NNNN.png, and removes an earlier run's frames beyond this run's.
        #[arg(short, long)]
        force: bool,
    },
    /// Benchmark the FLIP solver: median ms per step and per stage.
    FlipBench {
        /// Measured steps per case.
        #[arg(long, default_value_t = 60, allow_negative_numbers = true)]
        steps: usize,
        /// Skip the 131072-particle 128x64x16 case.
        #[arg(long)]
        small_only: bool,
        /// Write the report as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Overwrite the JSON file if it exists.
        #[arg(short, long)]
        force: bool,
    },
}

#[derive(Clone, Copy, PartialEq, clap::ValueEnum)]
enum WaterArg {
    /// A liquid surface: splatted normals, thresholded, lit (the `gloop` node).
    Gloop,
    /// Lit alpha sprites (the `particles` node).
    Sprites,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum SimArg {
    /// The Martin & Moyce dam break (water type).
    Water,
    /// A buoyant plume from a hot source (gas type).
    Gas,
    /// Both side by side, stepped in parallel, as LBP2 ran them (gas rows in gas.csv).
    Both,
}

#[derive(Args, Clone)]
struct FrameArgs {
    /// A built-in scene name (see `voxlight scenes`) or a path to a .ron scene file.
    #[arg(default_value = DEFAULT_SCENE)]
    scene: String,
    /// Output width in pixels (1 to 8192).
    #[arg(long, default_value_t = 640, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u32).range(1..=8192))]
    width: u32,
    /// Output height in pixels (1 to 8192).
    #[arg(long, default_value_t = 360, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u32).range(1..=8192))]
    height: u32,
    /// Set a node parameter, e.g. `--set shadow.samples=16` (see `voxlight params`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Look through a thin lens of this radius, in world units, for depth of field
    /// (the scene's `camera.aperture`; 0 is a pinhole). 0 to 1000.
    #[arg(long, value_name = "RADIUS", allow_negative_numbers = true)]
    aperture: Option<f32>,
    /// The distance in focus along the view axis (the scene's `camera.focus`; by
    /// default the distance to the camera's target). 1e-6 to 1e9.
    #[arg(long, value_name = "DISTANCE", allow_negative_numbers = true)]
    focus: Option<f32>,
    /// Move the camera at this velocity, in world units per second, while the shutter
    /// is open, for motion blur (the scene's `camera.velocity`), e.g. `--velocity
    /// 8,0,0`. Each component at most 1e6 in magnitude.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    velocity: Option<String>,
    /// How long the shutter is open, in seconds (the scene's `camera.shutter`, 1/60 by
    /// default). 0 to 1.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    shutter: Option<f32>,
}

impl FrameArgs {
    /// The scene, with `--aperture`, `--focus`, `--velocity` and `--shutter` applied to
    /// its camera.
    fn scene(&self) -> Result<Scene, Error> {
        let mut scene = Scene::open(&self.scene)?;
        if let Some(a) = self.aperture {
            if !(a.is_finite() && (0.0..=1e3).contains(&a)) {
                return Err(Error::Arg {
                    name: "--aperture",
                    reason: format!("{a} must be a lens radius in [0, 1000] world units"),
                });
            }
            scene.camera.aperture = a;
        }
        if let Some(f) = self.focus {
            if !(f.is_finite() && (1e-6..=1e9).contains(&f)) {
                return Err(Error::Arg {
                    name: "--focus",
                    reason: format!("{f} must be a distance in [1e-6, 1e9]"),
                });
            }
            scene.camera.focus = Some(f);
        }
        if let Some(v) = &self.velocity {
            let bad = |why: String| Error::Arg {
                name: "--velocity",
                reason: format!("{v:?} {why}"),
            };
            let parts: Vec<&str> = v.split(',').map(str::trim).collect();
            if parts.len() != 3 {
                return Err(bad("must be three numbers X,Y,Z".into()));
            }
            let mut out = [0.0f32; 3];
            for (o, p) in out.iter_mut().zip(&parts) {
                *o = p
                    .parse::<f32>()
                    .map_err(|e| bad(format!("has {p:?}, not a number ({e})")))?;
                if !(o.is_finite() && o.abs() <= 1e6) {
                    return Err(bad(format!(
                        "has {p}; each component must be finite and at most 1e6"
                    )));
                }
            }
            scene.camera.velocity = out;
        }
        if let Some(t) = self.shutter {
            if !(t.is_finite() && (0.0..=1.0).contains(&t)) {
                return Err(Error::Arg {
                    name: "--shutter",
                    reason: format!("{t} must be an exposure in [0, 1] seconds"),
                });
            }
            scene.camera.shutter = t;
        }
        Ok(scene)
    }
    fn graph(&self) -> Result<(Scene, voxlight::graph::Graph), Error> {
        self.graph_with_particles(None, None, WaterArg::Gloop)
    }
    /// The frame, with `fluid` seconds of water poured onto the scene (drawn as
    /// `water` says) and `fire` seconds of fire drawn in it.
    fn graph_with_particles(
        &self,
        fluid: Option<f32>,
        fire: Option<f32>,
        style: WaterArg,
    ) -> Result<(Scene, voxlight::graph::Graph), Error> {
        let scene = self.scene()?;
        let mut g = standard_graph(&scene, self.width, self.height)?;
        let (mut water, mut sprites) = (Vec::new(), Vec::new());
        if let Some(seconds) = fluid {
            let poured = voxlight::fluid::pour_sprites(&scene, seconds)?;
            eprintln!(
                "voxlight: {} particles of water after {seconds} s of pouring",
                poured.len()
            );
            match style {
                WaterArg::Gloop => water.extend(poured),
                WaterArg::Sprites => sprites.extend(poured),
            }
        }
        if let Some(seconds) = fire {
            let smoke = voxlight::fluid::fire_sprites(&scene, seconds)?;
            eprintln!(
                "voxlight: {} particles of fire after {seconds} s of burning",
                smoke.len()
            );
            sprites.extend(smoke);
        }
        if fluid.is_some() || fire.is_some() {
            voxlight::with_fluids(&mut g, &scene, water, sprites)?;
        }
        apply_settings(&mut g, &self.set)?;
        Ok((scene, g))
    }
    fn renderer_with_particles(
        &self,
        fluid: Option<f32>,
        fire: Option<f32>,
        water: WaterArg,
    ) -> Result<Renderer, Error> {
        let (_, g) = self.graph_with_particles(fluid, fire, water)?;
        let gpu = voxlight::graph::Gpu::new().map_err(voxlight::graph::GraphError::from)?;
        Renderer::new(gpu, g, [self.width, self.height])
    }
}

fn run(cli: Cli) -> Result<(), Error> {
    let command = cli.command.unwrap_or(Command::Render {
        frame: FrameArgs {
            scene: DEFAULT_SCENE.into(),
            width: 640,
            height: 360,
            set: vec![],
            aperture: None,
            focus: None,
            velocity: None,
            shutter: None,
        },
        output: "voxlight.png".into(),
        force: false,
        fluid: None,
        water: WaterArg::Gloop,
        fire: None,
    });
    match command {
        Command::Render {
            frame,
            output,
            force,
            fluid,
            water,
            fire,
        } => {
            check_output("--output", &output, Some("png"), force)?;
            let mut r = frame.renderer_with_particles(fluid, fire, water)?;
            probe_writable(&output)?;
            let t = r.frame()?;
            let px = r.read_output()?;
            write_png(&output, &px, frame.width, frame.height, force)?;
            let ms = t
                .gpu_ms
                .map(|g| format!("{g:.2} ms GPU"))
                .unwrap_or_else(|| format!("{:.2} ms wall", t.wall_ms));
            say!(
                "wrote {} ({}x{}, {}, {ms})",
                output.display(),
                frame.width,
                frame.height,
                frame.scene
            );
        }
        Command::Graph { frame, dot } => {
            let (_, g) = frame.graph()?;
            let plan = g.plan(&[voxlight::OUTPUT.name()])?;
            if dot {
                say_raw!("{}", plan.dot());
            } else {
                // columns as wide as their longest entry
                let widest =
                    |col: &[String]| plan.order.iter().map(|&i| col[i].len()).max().unwrap_or(0);
                let (lw, tw) = (widest(&plan.labels), widest(&plan.techniques));
                for &i in &plan.order {
                    let reads: Vec<&str> = plan.decls[i].reads.iter().map(|r| r.slot).collect();
                    // a mip count left to the readers: how many they take of the most
                    let writes: Vec<String> = plan.decls[i]
                        .writes
                        .iter()
                        .map(|w| match &w.desc {
                            voxlight::graph::AnyDesc::Texture(t) if t.mips_as_read => format!(
                                "{} ({} of {} mips)",
                                w.slot, plan.mips[w.slot], t.mip_level_count
                            ),
                            _ => w.slot.to_string(),
                        })
                        .collect();
                    say!(
                        "{:<lw$}  {:<tw$}  reads [{}] writes [{}]",
                        plan.labels[i],
                        plan.techniques[i],
                        reads.join(", "),
                        writes.join(", ")
                    );
                }
                if !plan.culled.is_empty() {
                    say!("culled: {}", plan.culled.join(", "));
                }
            }
        }
        Command::Scenes => {
            for name in builtin_names() {
                let s = Scene::builtin(name)?;
                let default = if name == DEFAULT_SCENE {
                    " (default)"
                } else {
                    ""
                };
                say!(
                    "{name:<12} {} objects, {} lights{default}",
                    s.objects.len(),
                    s.lights.len()
                );
            }
        }
        Command::Params { frame } => {
            let (_, g) = frame.graph()?;
            for (label, names) in voxlight::TECHNIQUES {
                let current = voxlight::technique_name(&g, label)?;
                say!(
                    "{label}.technique = {current:?} (one of: {})",
                    names.join(", ")
                );
            }
            let params = g.params();
            if let serde_json::Value::Object(nodes) = &params {
                for (label, p) in nodes {
                    if let serde_json::Value::Object(m) = p {
                        for (k, v) in m {
                            say!("{label}.{k} = {}", shown(v));
                        }
                    }
                }
            }
            // what the other techniques of each swappable node would add
            for (label, names) in voxlight::TECHNIQUES {
                let current = voxlight::technique_name(&g, label)?;
                for name in names.iter().filter(|n| **n != current) {
                    let Some(node) = voxlight::technique_node(label, name) else {
                        continue;
                    };
                    let extra: Vec<String> = match node.params() {
                        serde_json::Value::Object(m) => m
                            .into_iter()
                            .filter(|(k, _)| params[*label].get(k).is_none())
                            .map(|(k, v)| format!("{label}.{k} = {}", shown(&v)))
                            .collect(),
                        _ => Vec::new(),
                    };
                    if !extra.is_empty() {
                        say!("with {label}.technique={name}, also: {}", extra.join(", "));
                    }
                }
            }
        }
        Command::Bench {
            frame,
            frames,
            warmup,
            json,
            force,
            fluid,
            water,
            fire,
        } => {
            count("--frames", frames, 1)?;
            count("--warmup", warmup, 0)?;
            if let Some(path) = &json {
                check_output("--json", path, Some("json"), force)?;
            }
            let mut r = frame.renderer_with_particles(fluid, fire, water)?;
            if let Some(path) = &json {
                probe_writable(path)?;
            }
            let report = bench::bench(&mut r, &frame.scene, warmup, frames)?;
            // the file first: a reader that stops early (`| head`) must not lose it
            if let Some(path) = &json {
                write_json(path, &report, force)?;
            }
            let unit = if report.gpu_timestamps { "GPU" } else { "wall" };
            say!(
                "{} {}x{} on {}, {} frames",
                report.scene,
                report.width,
                report.height,
                report.adapter,
                report.frames
            );
            for n in &report.nodes {
                match (n.gpu_ms_median, n.gpu_ms_p95) {
                    (Some(m), Some(p)) => {
                        say!("  {:<10} median {m:9.3} ms   p95 {p:9.3} ms", n.label)
                    }
                    _ => say!("  {:<10} (no GPU timestamps on this adapter)", n.label),
                }
            }
            say!(
                "  {:<10} median {:9.3} ms   p95 {:9.3} ms ({unit})",
                "frame",
                report.frame_ms_median,
                report.frame_ms_p95
            );
            if let Some(path) = json {
                say!("wrote {}", path.display());
            }
        }
        Command::Reference {
            scene,
            output,
            width,
            height,
            terms,
            target,
            seed,
            supersample,
            cache,
            force,
            fluid,
        } => {
            // the EXR and its PNG preview share a stem: `-o x.exr` writes x.exr and x.png
            let png = output.with_extension("png");
            check_output("--output", &output, Some("exr"), force)?;
            check_output("--output", &png, Some("png"), force)?;
            let s = Scene::open(&scene)?;
            let mut settings = voxlight::reference::Settings::new(width, height);
            settings.terms = parse_terms(&terms)?;
            settings.target_rel_error = target;
            settings.seed = seed;
            settings.supersample = supersample;
            settings.validate().map_err(cli_setting)?;
            let particles = match fluid {
                Some(seconds) => voxlight::fluid::reference_particles(
                    &voxlight::fluid::pour_sprites(&s, seconds)?,
                    // the particles node's exposure: the camera's shutter
                    s.camera.shutter,
                ),
                None => Vec::new(),
            };
            // refused before the render, which may take minutes
            voxlight::reference::check_particles_camera(&s, &particles)?;
            probe_writable(&output)?;
            probe_writable(&png)?;
            let bar = indicatif::ProgressBar::new(1000);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {percent}% {elapsed}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_message(format!("reference {scene}"));
            let progress = |f: f32| bar.set_position((f.clamp(0.0, 1.0) * 1000.0) as u64);
            // the particles' shadows at the frame's default opacity
            let occluders = voxlight::reference::Occluders::new(
                &particles,
                voxlight::lightvol::ParticleVolumeParams::default().opacity,
            )?;
            let img = voxlight::reference::render_cached_with_occluders(
                &s,
                &settings,
                Some(&occluders),
                &cache,
                Some(&progress),
            )?;
            bar.finish_and_clear();
            let img = if particles.is_empty() {
                img
            } else {
                voxlight::reference::composite_particles(
                    &s,
                    &settings,
                    &img,
                    &particles,
                    Some(&occluders),
                )?
            };
            // checked again: the render may have taken minutes
            for p in [&output, &png] {
                if p.exists() && !force {
                    return Err(Error::Exists(p.clone()));
                }
            }
            voxlight::reference::write_exr(&output, &img)?;
            voxlight::reference::write_png(&png, &img, settings.exposure)?;
            let r = &img.report;
            // a supersampled render (or one through a lens, or of a moving camera)
            // reports its sub-pixels
            let side = voxlight::reference::rays_a_side(&s, &settings);
            let what = if side > 1 {
                format!("{side}x{side} rays per pixel; Monte Carlo sub-pixels")
            } else {
                "Monte Carlo pixels".to_string()
            };
            say!(
                "wrote {} and {} ({width}x{height}); {what} {}, mean relative standard error {:.4} (target {target}), unconverged {}",
                output.display(),
                png.display(),
                r.mc_pixels,
                r.mean_rel_error,
                r.unconverged_pixels
            );
        }
        Command::Compare {
            frame,
            vary,
            frames,
            warmup,
            out,
            target,
            supersample,
            cache,
            force,
            fluid,
        } => {
            count("--frames", frames, 1)?;
            count("--warmup", warmup, 0)?;
            if out.exists() && !out.is_dir() {
                return Err(Error::Arg {
                    name: "--out",
                    reason: format!("{} exists and is not a directory", out.display()),
                });
            }
            let scene = frame.scene()?;
            let mut reference = voxlight::reference::Settings::new(frame.width, frame.height);
            reference.target_rel_error = target;
            reference.supersample = supersample;
            reference.validate().map_err(cli_setting)?;
            let particles = match fluid {
                Some(seconds) => voxlight::fluid::pour_sprites(&scene, seconds)?,
                None => Vec::new(),
            };
            let cfg = voxlight::compare::CompareConfig {
                scene_name: frame.scene.clone(),
                width: frame.width,
                height: frame.height,
                frames,
                warmup,
                base: frame.set.clone(),
                vary: vary
                    .iter()
                    .map(|v| voxlight::compare::parse_vary(v))
                    .collect::<Result<_, _>>()?,
                out: out.clone(),
                cache,
                reference,
                force,
                particles,
            };
            // anti-aliasing scored against a reference of one ray per pixel centre
            let aa_varied = cfg.vary.iter().any(|(k, v)| {
                k.starts_with("aa.") && (k != "aa.technique" || v.iter().any(|t| t != "none"))
            });
            if aa_varied && voxlight::reference::rays_a_side(&scene, &cfg.reference) == 1 {
                let _ = writeln!(
                    std::io::stderr(),
                    "warning: the reference shoots one ray through each pixel centre, so it is \
                     aliased too; score anti-aliasing against --supersample 4"
                );
            }
            // the reference renders the frame's default look (README, Known limitations)
            for key in voxlight::compare::LOOK_KEYS {
                let varied = cfg.vary.iter().any(|(k, _)| k == key);
                let set = cfg
                    .base
                    .iter()
                    .any(|s| voxlight::split_set(s).is_ok_and(|(k, _)| k == *key));
                if varied || set {
                    let _ = writeln!(
                        std::io::stderr(),
                        "warning: the reference does not follow {key}; runs are scored against \
                         the frame's default {key}"
                    );
                }
            }
            let gpu = voxlight::graph::Gpu::new().map_err(voxlight::graph::GraphError::from)?;
            let results = voxlight::compare::compare(&scene, &cfg, gpu, |r| {
                let s: Vec<String> = r.settings.iter().map(|(k, v)| format!("{k}={v}")).collect();
                // progress only: the sweep goes on (and writes its report) if
                // standard output is gone
                let _ = writeln!(
                    std::io::stdout().lock(),
                    "run {:>3}  {:<40} {:>9.3} ms (p95 {:>9.3})  FLIP {:.4} (p95 {:.4})  RMSE {:.4}  SSIM {:.4}  direct FLIP {:.4}",
                    r.id,
                    s.join(" "),
                    r.frame_ms_median,
                    r.frame_ms_p95,
                    r.errors.full.flip_mean,
                    r.errors.full.flip_p95,
                    r.errors.full.rmse,
                    r.errors.full.ssim,
                    r.errors.direct.flip_mean
                );
                if r.errors.full.non_finite > 0 {
                    let _ = writeln!(
                        std::io::stderr(),
                        "warning: run {} left {} pixels NaN or infinite",
                        r.id,
                        r.errors.full.non_finite
                    );
                }
            })?;
            say!(
                "wrote {} runs to {} (results.json, chart.png, chart.svg, index.html)",
                results.runs.len(),
                out.display()
            );
        }
        Command::Fluid {
            sim,
            scene,
            frames,
            dt,
            width,
            height,
            out,
            force,
        } => {
            count("--frames", frames, 1)?;
            let kind = match sim {
                SimArg::Water => voxlight::fluid::SimChoice::Water,
                SimArg::Gas => voxlight::fluid::SimChoice::Gas,
                SimArg::Both => voxlight::fluid::SimChoice::Both,
            };
            let scene = scene.as_deref().map(Scene::open).transpose()?;
            voxlight::fluid::run(
                kind,
                scene.as_ref(),
                frames,
                dt,
                [width, height],
                &out,
                force,
            )?;
            let csvs = if kind == voxlight::fluid::SimChoice::Both {
                "front.csv and gas.csv"
            } else {
                "front.csv"
            };
            say!("wrote {frames} frames and {csvs} to {}", out.display());
        }
        Command::FlipBench {
            steps,
            small_only,
            json,
            force,
        } => {
            count("--steps", steps, 1)?;
            if let Some(path) = &json {
                check_output("--json", path, Some("json"), force)?;
                probe_writable(path)?;
            }
            let config = voxlight::flip::BenchConfig {
                steps,
                large: !small_only,
                ..Default::default()
            };
            let report = voxlight::flip::bench_report(&config)?;
            if let Some(path) = &json {
                write_json(path, &report, force)?;
            }
            say_raw!("{}", report.to_markdown());
            if let Some(path) = json {
                say!("wrote {}", path.display());
            }
        }
    }
    Ok(())
}

/// A reference setting the command line sets, named by its flag.
fn cli_setting(e: voxlight::reference::RefError) -> Error {
    use voxlight::reference::RefError;
    match e {
        RefError::InvalidSetting { field, reason } => Error::Arg {
            name: match field {
                "width" => "--width",
                "height" => "--height",
                "target_rel_error" => "--target",
                "supersample" => "--supersample",
                other => other,
            },
            reason,
        },
        other => other.into(),
    }
}

/// Writes `value` as JSON; without `force` an existing file is an error
/// (checked again here: the command may have run for minutes since its
/// first check).
fn write_json(
    path: &std::path::Path,
    value: &impl serde::Serialize,
    force: bool,
) -> Result<(), Error> {
    if path.exists() && !force {
        return Err(Error::Exists(path.to_path_buf()));
    }
    let fail = |e: &dyn std::fmt::Display| Error::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let text = serde_json::to_string_pretty(value).map_err(|e| fail(&e))?;
    voxlight::write_bytes(path, text.as_bytes())?;
    Ok(())
}

fn parse_terms(terms: &[String]) -> Result<voxlight::reference::Terms, Error> {
    use voxlight::reference::Terms;
    let mut t = Terms::NONE;
    for name in terms {
        match name.trim() {
            "all" => t = Terms::ALL,
            "direct" => t.direct = true,
            "sky" => t.sky = true,
            "fog" => t.fog = true,
            "emissive" => t.emissive = true,
            other => {
                return Err(Error::Arg {
                    name: "--terms",
                    reason: format!(
                        "unknown term `{other}`; terms: direct, sky, fog, emissive, all"
                    ),
                });
            }
        }
    }
    Ok(t)
}

fn main() -> ExitCode {
    quiet_mesa_device_select();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        // a reader that stopped early (`voxlight params | head -1`) is not a failure
        Err(Error::Stdout(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A parameter's value as `--set` would take it: an f32 (stored widened to f64 in
/// JSON, `0.10000000149011612`) printed as the f32 it is (`0.1`).
fn shown(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            let narrow = x as f32;
            if narrow as f64 == x {
                format!("{narrow:?}")
            } else {
                x.to_string()
            }
        }
        serde_json::Value::Array(a) => {
            format!("[{}]", a.iter().map(shown).collect::<Vec<_>>().join(","))
        }
        v => v.to_string(),
    }
}

/// The most frames (or steps) a command runs: more would only be a typo, and the
/// timings of each are kept in memory.
const MAX_COUNT: usize = 1_000_000;

/// A count flag (`--frames`, `--warmup`, `--steps`) must lie in `min..=MAX_COUNT`;
/// checked before any GPU work.
fn count(name: &'static str, n: usize, min: usize) -> Result<(), Error> {
    if n < min {
        return Err(Error::Arg {
            name,
            reason: format!("must be at least {min}"),
        });
    }
    if n > MAX_COUNT {
        return Err(Error::Arg {
            name,
            reason: format!("{n} is more than {MAX_COUNT}"),
        });
    }
    Ok(())
}

/// An output file the command will write: not a directory, with the extension
/// its format needs (when `ext` names one), and not already there unless `force`.
fn check_output(
    name: &'static str,
    path: &std::path::Path,
    ext: Option<&str>,
    force: bool,
) -> Result<(), Error> {
    if path.is_dir() {
        return Err(Error::Arg {
            name,
            reason: format!("{} is a directory; name a file", path.display()),
        });
    }
    if let Some(ext) = ext {
        let bare = path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().eq_ignore_ascii_case(&format!(".{ext}")));
        if bare {
            return Err(Error::Arg {
                name,
                reason: format!("{} has no file name before .{ext}", path.display()),
            });
        }
        if !path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case(ext))
        {
            return Err(Error::Arg {
                name,
                reason: format!(
                    "{} does not end in .{ext}; voxlight writes {} there",
                    path.display(),
                    ext.to_uppercase()
                ),
            });
        }
    }
    if path.exists() && !force {
        return Err(Error::Exists(path.to_path_buf()));
    }
    Ok(())
}

/// Finds out before the work, not after minutes of it, that `path` cannot be
/// written: opens it without truncating (a file it had to create is removed again).
fn probe_writable(path: &std::path::Path) -> Result<(), Error> {
    // a dangling symlink is not fresh: removing it would delete the user's link;
    // the file the probe created at its target is removed instead
    let fresh = std::fs::symlink_metadata(path).is_err();
    let dangling = !fresh && !path.exists();
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(path)
        .map_err(|e| Error::Write {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    if fresh {
        let _ = std::fs::remove_file(path);
    } else if dangling {
        if let Ok(target) = std::fs::canonicalize(path) {
            let _ = std::fs::remove_file(target);
        }
    }
    Ok(())
}

/// Mesa's Vulkan device-select layer asks the Wayland compositor which GPU is
/// the default one. On a machine without a session (no `XDG_RUNTIME_DIR`, as
/// on a headless server or in CI) there is none to ask, and it prints
/// "error: XDG_RUNTIME_DIR is invalid or not set in the environment." twice
/// before voxlight's own output. voxlight ranks the adapters itself
/// (`WGPU_ADAPTER_NAME` picks one), so there the layer is switched off with
/// its own switch, unless `MESA_VK_DEVICE_SELECT` asks for it. Runs first
/// in `main`, before any thread exists.
fn quiet_mesa_device_select() {
    let unset = |k: &str| std::env::var_os(k).is_none();
    // an empty XDG_RUNTIME_DIR is as good as none to the layer
    let no_session = std::env::var_os("XDG_RUNTIME_DIR").is_none_or(|v| v.is_empty());
    if no_session && unset("MESA_VK_DEVICE_SELECT") && unset("NODEVICE_SELECT") {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
}
