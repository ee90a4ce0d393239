//! `voxlight fluid` and `voxlight flip-bench`: the FLIP solver from the command line.

use std::path::Path;

use voxlight_flip::scenes::{Demo, FrameRecord};
use voxlight_flip::{Emitter, EmitterShape, Sim, SimKind, SimParams, SolidScene, ThickSurface};
use voxlight_scene::Scene;

use crate::Error;

/// Which of LBP2's two simulations to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimChoice {
    /// The Martin & Moyce dam break.
    Water,
    /// A buoyant plume from a hot source.
    Gas,
    /// Both at once, as LBP2 ran them ("run a 2nd version of the fluid sim in
    /// 'water' mode in parallel with the 'gas' mode sim"): the dam break and the
    /// plume, each on its own grid, stepped side by side on two threads and plotted
    /// side by side, water on the left.
    Both,
}

fn write_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// The scene's geometry as FLIP collision, built on the CPU: each object's
/// triangles, solid from every front-facing surface back by the object's
/// voxel thickness along -z (and, for a quad, from a back-facing one forward
/// by it), which is how the voxelizer fills the world voxel grid. [`Sim::set_solid_scene`] rasterises it onto the grid and
/// downsamples it ("downsample world voxel grid for collision"), again on
/// every scroll or zoom.
pub fn solid_scene(scene: &Scene) -> Result<SolidScene, Error> {
    let mesh = scene.mesh()?;
    let mut per_object: Vec<Vec<[[f32; 3]; 3]>> = vec![Vec::new(); scene.objects.len()];
    for t in mesh.triangles() {
        if let Some(list) = per_object.get_mut(t[0].object as usize) {
            list.push([t[0].position, t[1].position, t[2].position]);
        }
    }
    let mut solids = SolidScene::new();
    for (i, triangles) in per_object.into_iter().enumerate() {
        let Some(thickness) = scene.object_thickness(i) else {
            continue;
        };
        if !triangles.is_empty() {
            solids = solids.with_surface(ThickSurface {
                triangles,
                thickness,
                // a quad is single-sided: the voxelizer fills behind either side
                open: matches!(scene.objects[i].shape, voxlight_scene::Shape::Quad { .. }),
            });
        }
    }
    Ok(solids)
}

/// Water poured onto a scene: the talk's 64x32x8 grid fitted to the
/// scene's width and height with a small margin at the sides and half the
/// scene's height of open air above (the 8 cells of depth cover the middle
/// of the scene), collision from [`solid_scene`], and a box emitter in that
/// air above the centre pouring 8192 particles per second downwards, up to
/// 16384.
pub fn scene_pour(scene: &Scene) -> Result<Sim, Error> {
    let mut sim = scene_sim(scene, SimParams::water())?;
    let h = sim.params().cell_size;
    let c = glam::Vec3::from(sim.params().centre);
    let top = sim.frame().max_corner()[1];
    let mut emitter = Emitter::new(EmitterShape::Box {
        min: [c.x - 2.0 * h, top - 4.0 * h, c.z - 2.0 * h],
        max: [c.x + 2.0 * h, top - 2.0 * h, c.z + 2.0 * h],
    });
    emitter.rate = 8192.0;
    emitter.velocity = [0.0, -4.0 * h, 0.0];
    sim.add_emitter(emitter)?;
    Ok(sim)
}

/// A fire on a scene: the grid of [`scene_pour`] running the gas sim, and a hot
/// source a few cells wide on the scene's floor below the grid's centre (the first
/// solid cell down from the middle of the grid), emitting 1500 particles per second
/// of temperature 10, living 0.8-1.4 s, rising at 3 cells per second.
pub fn scene_fire(scene: &Scene) -> Result<Sim, Error> {
    let mut sim = scene_sim(scene, SimParams::gas())?;
    let h = sim.params().cell_size;
    let f = *sim.frame();
    let d = f.dims;
    // the floor under the middle: the top of the highest solid cell in the middle column
    let (i, k) = (d[0] / 2, d[2] / 2);
    let solid = sim.solid();
    let floor_j = (0..d[1] / 2)
        .rev()
        .find(|&j| solid.get(i, j, k))
        .map_or(1, |j| j + 1);
    let base = f.to_world([i as f32, floor_j as f32 + 0.5, k as f32]);
    let mut emitter = Emitter::new(EmitterShape::Box {
        min: [base[0] - 1.5 * h, base[1], base[2] - 1.5 * h],
        max: [base[0] + 1.5 * h, base[1] + 1.5 * h, base[2] + 1.5 * h],
    });
    emitter.rate = 1500.0;
    emitter.velocity = [0.0, 3.0 * h, 0.0];
    emitter.temperature = 10.0;
    emitter.lifetime = [0.8, 1.4];
    emitter.colour = [40, 36, 34, 255];
    sim.add_emitter(emitter)?;
    Ok(sim)
}

/// A sim of `params`' kind on `scene`'s grid ([`scene_pour`]'s), its objects as
/// collision.
fn scene_sim(scene: &Scene, mut params: SimParams) -> Result<Sim, Error> {
    let b = scene.bounds();
    if b.is_empty() {
        return Err(Error::Arg {
            name: "--scene",
            reason: "the scene has no geometry to pour onto".into(),
        });
    }
    // the grid spans the scene's bounds with a margin of a twentieth at the sides
    // and half the scene's height of open air above, where the water starts: a grid
    // fitted to the bounds alone would start it inside whatever reaches the top
    // (all of `single_box`)
    let (ext, c) = (b.extent(), b.center());
    let ext = ext * glam::Vec3::new(1.1, 1.55, 1.1);
    let c = c + glam::Vec3::new(0.0, 0.25 * b.extent().y, 0.0);
    params.cell_size = (ext.x / params.dims[0] as f32).max(ext.y / params.dims[1] as f32) * 1.02;
    params.centre = c.to_array();
    let usable = params.cell_size.is_finite()
        && params.cell_size > 0.0
        && c.to_array().iter().all(|v| v.is_finite());
    if !usable {
        return Err(Error::Arg {
            name: "--scene",
            reason: format!(
                "the scene's bounds (size {ext:?}, centre {c:?}) give no finite fluid grid"
            ),
        });
    }
    let mut sim = Sim::new(params).map_err(|e| Error::Arg {
        name: "--scene",
        reason: format!(
            "the scene's bounds (size {:?}, centre {:?}) give no usable fluid grid: {e}",
            b.extent(),
            b.center()
        ),
    })?;
    sim.set_solid_scene(solid_scene(scene)?)?;
    Ok(sim)
}

/// The FLIP water of [`scene_pour`] after `seconds` of pouring (stepped at 60 Hz),
/// as sprites for the frame's `particles` node: each particle a disk of radius 0.75
/// cells (the pour's 8 particles per cell lie half a cell apart, so neighbours
/// overlap), its albedo the particle's colour (sRGB decoded) and opacity 0.35 times
/// its alpha.
pub fn pour_sprites(scene: &Scene, seconds: f32) -> Result<Vec<voxlight_lightvol::Sprite>, Error> {
    let sim = simulated("--fluid", seconds, || scene_pour(scene))?;
    Ok(sprites_of(&sim))
}

/// The fire of [`scene_fire`] after `seconds` (stepped at 60 Hz), as sprites: smoke
/// of the particles' colour, faded in and out over each one's life, whose hotness
/// follows its temperature above the ambient (0.2 at the source's temperature, 10: the
/// disks of the particles near the source overlap many deep, so a flame's core sums
/// to a few).
pub fn fire_sprites(scene: &Scene, seconds: f32) -> Result<Vec<voxlight_lightvol::Sprite>, Error> {
    let sim = simulated("--fire", seconds, || scene_fire(scene))?;
    Ok(sprites_of(&sim))
}

/// The sim `build` makes, stepped at 60 Hz for `seconds` (0 to 60; out of range an
/// error naming the argument `name`).
fn simulated(
    name: &'static str,
    seconds: f32,
    build: impl FnOnce() -> Result<Sim, Error>,
) -> Result<Sim, Error> {
    if !(seconds.is_finite() && (0.0..=60.0).contains(&seconds)) {
        return Err(Error::Arg {
            name,
            reason: format!("{seconds} must be in [0, 60] seconds"),
        });
    }
    let mut sim = build()?;
    let dt = 1.0 / 60.0;
    for _ in 0..(seconds / dt).round() as usize {
        sim.step(dt)?;
    }
    Ok(sim)
}

/// Every particle of `sim` as a sprite (see [`pour_sprites`]; a gas's, see
/// [`fire_sprites`]).
pub fn sprites_of(sim: &Sim) -> Vec<voxlight_lightvol::Sprite> {
    let p = sim.particles();
    let gas = &sim.params().gas;
    let is_gas = sim.params().kind == SimKind::Gas;
    let radius = 0.75 * sim.params().cell_size;
    let linear = |c: u8| {
        let c = c as f32 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    (0..p.len())
        .map(|i| {
            let [r, g, b, a] = p.colour[i].to_le_bytes();
            let (alpha, heat) = if is_gas {
                let fade =
                    voxlight_flip::fade_alpha(p.age[i], p.lifetime[i], gas.fade_in, gas.fade_out);
                let heat = 0.02 * (p.temperature[i] - gas.ambient_temperature);
                (
                    0.25 * fade * a as f32 / 255.0,
                    (fade * heat).clamp(0.0, voxlight_lightvol::MAX_HEAT),
                )
            } else {
                (0.35 * a as f32 / 255.0, 0.0)
            };
            voxlight_lightvol::Sprite {
                position: [p.px[i], p.py[i], p.pz[i]],
                radius,
                albedo: [linear(r), linear(g), linear(b)],
                alpha: alpha.clamp(0.0, 1.0),
                heat,
                velocity: [p.vx[i], p.vy[i], p.vz[i]]
                    .map(|v| v.clamp(-voxlight_lightvol::MAX_SPEED, voxlight_lightvol::MAX_SPEED)),
            }
        })
        .collect()
}

/// The reference's form of `sprites` ([`voxlight_reference::composite_particles`]),
/// each moving over an exposure of `shutter` seconds (the particles node's
/// `particles.shutter`) as far as its velocity carries it.
pub fn reference_particles(
    sprites: &[voxlight_lightvol::Sprite],
    shutter: f32,
) -> Vec<voxlight_reference::Particle> {
    sprites
        .iter()
        .map(|s| voxlight_reference::Particle {
            position: s.position,
            radius: s.radius,
            albedo: s.albedo,
            alpha: s.alpha,
            motion: s.velocity.map(|v| v * shutter),
        })
        .collect()
}

/// The shadows `sprites` cast in the reference ([`voxlight_reference::Occluders`]) at
/// the particle volume's `opacity` (`particle_volume.opacity`), from their positions.
pub fn reference_occluders(
    sprites: &[voxlight_lightvol::Sprite],
    opacity: f32,
) -> Result<voxlight_reference::Occluders, Error> {
    Ok(voxlight_reference::Occluders::new(
        &reference_particles(sprites, 0.0),
        opacity,
    )?)
}

/// Simulates `frames` frames of `dt` seconds (the dam break, the gas plume or both,
/// or with `scene` water poured onto it, see [`scene_pour`]) and writes `frame_NNNN.png` (an
/// orthographic particle plot) per frame and `front.csv` to `out` (with
/// [`SimChoice::Both`], `front.csv` for the water and `gas.csv` for the gas, and the
/// two plots side by side in each frame). `out` must be empty or absent unless `force`.
pub fn run(
    sim_kind: SimChoice,
    scene: Option<&Scene>,
    frames: usize,
    dt: f32,
    size: [usize; 2],
    out: &Path,
    force: bool,
) -> Result<(), Error> {
    if frames == 0 {
        return Err(Error::Arg {
            name: "--frames",
            reason: "must be at least 1".into(),
        });
    }
    if !(dt.is_finite() && dt > 0.0 && dt <= 0.1) {
        return Err(Error::Arg {
            name: "--dt",
            reason: format!("{dt} must be in (0, 0.1] seconds"),
        });
    }
    for (name, v) in [("--width", size[0]), ("--height", size[1])] {
        if !(1..=8192).contains(&v) {
            return Err(Error::Arg {
                name,
                reason: format!("{v} must be in 1..=8192 pixels"),
            });
        }
    }
    if sim_kind == SimChoice::Both && size[0] < 2 {
        return Err(Error::Arg {
            name: "--width",
            reason: "must be at least 2 with --sim both (two plots side by side)".into(),
        });
    }
    if out.exists() && !out.is_dir() {
        return Err(Error::Arg {
            name: "--out",
            reason: format!("{} exists and is not a directory", out.display()),
        });
    }
    if out.exists()
        && !force
        && std::fs::read_dir(out)
            .map_err(|e| write_err(out, e))?
            .next()
            .is_some()
    {
        return Err(Error::Arg {
            name: "--out",
            reason: format!(
                "{} is not empty; pass --force to write into it (replacing front.csv, gas.csv \
                 and frame_NNNN.png, and removing an earlier run's frames beyond this run's)",
                out.display()
            ),
        });
    }
    // each sim with the CSV its rows go to
    let mut demos: Vec<(Demo, &str)> = match (scene, sim_kind) {
        (Some(scene), SimChoice::Water) => vec![(Demo::from_sim(scene_pour(scene)?), "front.csv")],
        (Some(_), _) => {
            return Err(Error::Arg {
                name: "--scene",
                reason: "pours water; use it with --sim water".into(),
            })
        }
        (None, SimChoice::Water) => vec![(Demo::new(SimKind::Water)?, "front.csv")],
        (None, SimChoice::Gas) => vec![(Demo::new(SimKind::Gas)?, "front.csv")],
        (None, SimChoice::Both) => vec![
            (Demo::new(SimKind::Water)?, "front.csv"),
            (Demo::new(SimKind::Gas)?, "gas.csv"),
        ],
    };
    std::fs::create_dir_all(out).map_err(|e| write_err(out, e))?;
    // Every file is replaced whole (written beside it and renamed over it): the
    // frames as they are made, the CSVs once at the end, or where a frame fails, so a
    // run that stops part way leaves complete files (this run's frames so far and
    // their rows, and whatever an earlier run had beyond them).
    let mut csvs: Vec<String> = demos
        .iter()
        .map(|_| format!("{}\n", FrameRecord::CSV_HEADER))
        .collect();
    // the plots side by side: the first sim gets the left half (rounded down)
    let widths: Vec<usize> = match demos.len() {
        1 => vec![size[0]],
        _ => vec![size[0] / 2, size[0] - size[0] / 2],
    };
    let run = (0..frames).try_for_each(|frame| {
        // every sim steps on a thread of its own (each spreads its stages over the
        // rayon pool)
        let records = std::thread::scope(|s| {
            let steps: Vec<_> = demos
                .iter_mut()
                .map(|(demo, _)| s.spawn(move || demo.step_frame(dt)))
                .collect();
            steps
                .into_iter()
                .map(|h| h.join().expect("a sim's thread panicked"))
                .collect::<Result<Vec<_>, _>>()
        })?;
        let mut rgba = vec![0u8; size[0] * size[1] * 4];
        let mut x0 = 0;
        for ((demo, _), &w) in demos.iter().zip(&widths) {
            let plot = voxlight_flip::plot_particles(demo.sim(), w, size[1])?;
            for y in 0..size[1] {
                let dst = (y * size[0] + x0) * 4;
                rgba[dst..dst + w * 4].copy_from_slice(&plot[y * w * 4..(y + 1) * w * 4]);
            }
            x0 += w;
        }
        let path = out.join(format!("frame_{frame:04}.png"));
        crate::write_png(&path, &rgba, size[0] as u32, size[1] as u32, true)?;
        for (csv, rec) in csvs.iter_mut().zip(&records) {
            csv.push_str(&rec.csv_row());
            csv.push('\n');
        }
        Ok::<(), Error>(())
    });
    let mut wrote = Ok(());
    for ((_, name), csv) in demos.iter().zip(&csvs) {
        let w = crate::write_bytes(&out.join(name), csv.as_bytes());
        wrote = wrote.and(w);
    }
    // the frame's error first: it is why the run stopped
    run?;
    wrote?;
    // with --force into an earlier, longer run's directory: its frames past this
    // run's go, so none is left beside this one's
    crate::remove_earlier_outputs(out, |n| {
        crate::numbered(n, "frame_", 4, &[".png"])
            && n["frame_".len()..n.len() - ".png".len()]
                .parse::<usize>()
                .is_ok_and(|i| i >= frames)
    })?;
    Ok(())
}
