//! `voxlight fluid` and `voxlight flip-bench`: the FLIP solver from the command line.

use std::io::Write;
use std::path::Path;

use voxlight_flip::scenes::{Demo, FrameRecord};
use voxlight_flip::SimKind;

use crate::Error;

/// Which of LBP2's two simulations to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimChoice {
    /// The Martin & Moyce dam break.
    Water,
    /// A buoyant plume from a hot source.
    Gas,
}

fn write_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Simulates `frames` frames of `dt` seconds and writes `frame_NNNN.png` (an
/// orthographic particle plot) per frame and `front.csv` to `out`. `out` must be empty
/// or absent unless `force`.
pub fn run(
    sim_kind: SimChoice,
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
    if out.exists()
        && !force
        && std::fs::read_dir(out)
            .map_err(|e| write_err(out, e))?
            .next()
            .is_some()
    {
        return Err(Error::Exists(out.to_path_buf()));
    }
    std::fs::create_dir_all(out).map_err(|e| write_err(out, e))?;
    let mut demo = Demo::new(match sim_kind {
        SimChoice::Water => SimKind::Water,
        SimChoice::Gas => SimKind::Gas,
    })?;
    let csv_path = out.join("front.csv");
    let mut csv = std::fs::File::create(&csv_path).map_err(|e| write_err(&csv_path, e))?;
    writeln!(csv, "{}", FrameRecord::CSV_HEADER).map_err(|e| write_err(&csv_path, e))?;
    for frame in 0..frames {
        let rec = demo.step_frame(dt)?;
        writeln!(csv, "{}", rec.csv_row()).map_err(|e| write_err(&csv_path, e))?;
        let rgba = voxlight_flip::plot_particles(demo.sim(), size[0], size[1]);
        let path = out.join(format!("frame_{frame:04}.png"));
        crate::write_png(&path, &rgba, size[0] as u32, size[1] as u32, true)?;
    }
    Ok(())
}
