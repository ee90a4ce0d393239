//! Ready-made scenes used by the tests, the benchmark and the CLI:
//! the Martin & Moyce dam break, a hydrostatic tank and a buoyant gas plume.

use serde::{Deserialize, Serialize};

use crate::emit::{fill_box_lattice, Emitter, EmitterShape};
use crate::error::{FlipError, Result};
use crate::params::SimParams;
use crate::particles::Particle;
use crate::sim::{front_position, Sim};
use crate::solid::SolidScene;

/// Grid placement of a tank scene: `dims` cells of `h`, lower corner at
/// the world origin.
fn tank_params(mut params: SimParams, dims: [usize; 3], h: f32) -> SimParams {
    params.dims = dims;
    params.cell_size = h;
    params.centre = [
        dims[0] as f32 * h * 0.5,
        dims[1] as f32 * h * 0.5,
        dims[2] as f32 * h * 0.5,
    ];
    params
}

/// Collapse of a liquid column of width `a` and height `2a` against the
/// left wall of a tank (Martin & Moyce 1952), quasi-2D with walls in z.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DamBreak {
    /// Grid resolution. Default 64 x 32 x 8.
    pub dims: [usize; 3],
    /// Cell size (world units). Default 0.005 (column width 6 cm).
    pub cell_size: f32,
    /// Column width `a` in cells. Default 12 (height 24).
    pub column_cells: usize,
    /// Particle lattice filling the column. Default 32 x 64 x 8 = 16384.
    pub lattice: [usize; 3],
    /// Solid tank walls of this many cells inside the grid on the x and y
    /// sides (world-space boxes), so the grid can scroll by up to that
    /// many cells with the tank fixed in the world. Default 0: the grid box
    /// is the tank.
    pub tank_margin_cells: usize,
    /// Jitter of the lattice (0..1). Default 1.
    pub jitter: f32,
    /// Seed of the jitter. Default 7.
    pub seed: u64,
    /// Solver parameters (dims, cell size and centre are overwritten, and
    /// `particles_per_cell` is set to the lattice's density in the column).
    pub params: SimParams,
}

impl Default for DamBreak {
    fn default() -> Self {
        Self::lbp2()
    }
}

impl DamBreak {
    /// The talk's configuration: 16384 particles on 64x32x8.
    pub fn lbp2() -> Self {
        Self {
            dims: [64, 32, 8],
            cell_size: 0.005,
            column_cells: 12,
            lattice: [32, 64, 8],
            tank_margin_cells: 0,
            jitter: 1.0,
            seed: 7,
            params: SimParams::water(),
        }
    }

    /// 131072 particles on 128x64x16 (the benchmark's large case).
    pub fn large() -> Self {
        Self {
            dims: [128, 64, 16],
            cell_size: 0.0025,
            column_cells: 24,
            lattice: [64, 128, 16],
            params: SimParams {
                max_particles: 131072,
                ..SimParams::water()
            },
            ..Self::lbp2()
        }
    }

    /// Column width `a` in world units.
    pub fn a(&self) -> f32 {
        self.column_cells as f32 * self.cell_size
    }

    /// World x of the wall the column leans on.
    pub fn wall_x(&self) -> f32 {
        self.tank_margin_cells as f32 * self.cell_size
    }

    /// Builds the simulation (grid corner at the world origin).
    pub fn build(&self) -> Result<Sim> {
        let m = self.tank_margin_cells;
        let d = self.dims;
        // in u128, where no sum of these can overflow
        let (mw, cw) = (m as u128, self.column_cells as u128);
        if self.column_cells == 0
            || mw + cw >= (d[0] as u128).saturating_sub(mw)
            || mw + 2 * cw > (d[1] as u128).saturating_sub(mw)
        {
            return Err(FlipError::InvalidParameter {
                name: "column_cells",
                reason: format!(
                    "column of {} cells (+margin {m}) does not fit {d:?}",
                    self.column_cells
                ),
            });
        }
        let h = self.cell_size;
        let mut params = tank_params(self.params, d, h);
        let count = particle_count(self.lattice, "lattice")?;
        params.max_particles = params.max_particles.max(count);
        // the rest density is the lattice's: 16384 particles over the
        // 12 x 24 x 8 column cells are 7.1 per cell, not the default 8
        let column = self.column_cells as f64 * 2.0 * self.column_cells as f64 * d[2] as f64;
        params.particles_per_cell = (count as f64 / column) as f32;
        let mut sim = Sim::new(params)?;
        if m > 0 {
            let (w, hh, z) = (d[0] as f32 * h, d[1] as f32 * h, d[2] as f32 * h);
            let t = m as f32 * h;
            let big = 100.0 * w.max(hh);
            let scene = SolidScene::new()
                .with_box([-big, -big, -big], [t, big, big])
                .with_box([w - t, -big, -big], [big, big, big])
                .with_box([-big, -big, -big], [big, t, big])
                .with_box([-big, hh - t, -big], [big, big, big]);
            let _ = z;
            sim.set_solid_scene(scene)?;
        }
        let x0 = self.wall_x();
        let y0 = m as f32 * h;
        let a = self.a();
        let p = fill_box_lattice(
            [x0, y0, 0.0],
            [x0 + a, y0 + 2.0 * a, d[2] as f32 * h],
            self.lattice,
            self.jitter,
            self.seed,
            Particle::default(),
        )?;
        sim.add_particles(&p)?;
        Ok(sim)
    }

    /// Dimensionless (T, Z) of the current state: `T = t sqrt(2 g / a)`,
    /// `Z = x / a` with x the front ([`front_position`], half-density
    /// interface) measured from the wall.
    pub fn front(&self, sim: &Sim) -> (f64, f64) {
        let g = crate::util::len3(sim.params().water.gravity) as f64;
        let a = self.a() as f64;
        let t = sim.time() * (2.0 * g / a).sqrt();
        let z = front_position(sim, self.wall_x(), 0.5) as f64 / a;
        (t, z)
    }

    /// Like [`DamBreak::front`] with the front taken as the `quantile` of
    /// particle x ([`crate::front_position_quantile`]).
    pub fn front_quantile(&self, sim: &Sim, quantile: f32) -> (f64, f64) {
        let (t, _) = self.front(sim);
        let z = crate::sim::front_position_quantile(sim, self.wall_x(), quantile) as f64
            / self.a() as f64;
        (t, z)
    }
}

/// A closed tank filled to `fill_cells` with a jittered lattice of
/// `per_axis^3` particles per cell, at rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HydrostaticTank {
    /// Grid resolution. Default 32 x 32 x 8.
    pub dims: [usize; 3],
    /// Cell size. Default 1/32.
    pub cell_size: f32,
    /// Fill height in cells. Default 16 (half full).
    pub fill_cells: usize,
    /// Particles per cell axis. Default 2.
    pub per_axis: usize,
    /// Jitter (0..1). Default 1.
    pub jitter: f32,
    /// Solver parameters (dims, cell size and centre are overwritten).
    pub params: SimParams,
}

impl Default for HydrostaticTank {
    fn default() -> Self {
        Self {
            dims: [32, 32, 8],
            cell_size: 1.0 / 32.0,
            fill_cells: 16,
            per_axis: 2,
            jitter: 1.0,
            params: SimParams::water(),
        }
    }
}

/// The particles of a `lattice`, at most 2^31 (32-bit particle indices);
/// an error naming `name` otherwise.
fn particle_count(lattice: [usize; 3], name: &'static str) -> Result<usize> {
    lattice
        .iter()
        .try_fold(1usize, |a, &b| a.checked_mul(b))
        .filter(|&c| c <= 1 << 31)
        .ok_or(FlipError::InvalidParameter {
            name,
            reason: format!("a lattice of {lattice:?} particles is more than 2^31"),
        })
}

impl HydrostaticTank {
    /// Fill depth in world units.
    pub fn depth(&self) -> f32 {
        self.fill_cells as f32 * self.cell_size
    }

    /// Builds the simulation.
    pub fn build(&self) -> Result<Sim> {
        let d = self.dims;
        let h = self.cell_size;
        if self.fill_cells == 0 || self.fill_cells > d[1] || self.per_axis == 0 {
            return Err(FlipError::InvalidParameter {
                name: "fill_cells",
                reason: "must be in [1, dims[1]] with per_axis >= 1".into(),
            });
        }
        let mut params = tank_params(self.params, d, h);
        let n = self.per_axis;
        params.particles_per_cell = (n as f64).powi(3) as f32;
        let per = |cells: usize| {
            cells.checked_mul(n).ok_or(FlipError::InvalidParameter {
                name: "per_axis",
                reason: format!("{n} particles per cell axis overflow the lattice"),
            })
        };
        let counts = [per(d[0])?, per(self.fill_cells)?, per(d[2])?];
        params.max_particles = params
            .max_particles
            .max(particle_count(counts, "per_axis")?);
        let mut sim = Sim::new(params)?;
        let p = fill_box_lattice(
            [0.0; 3],
            [d[0] as f32 * h, self.depth(), d[2] as f32 * h],
            counts,
            self.jitter,
            3,
            Particle::default(),
        )?;
        sim.add_particles(&p)?;
        Ok(sim)
    }
}

/// A hot, buoyant gas source near the floor of an open 64x32x8 box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GasPlume {
    /// Solver parameters (kind should be gas). Default [`SimParams::gas`]
    /// with cell size 1/32 and the grid corner at the origin.
    pub params: SimParams,
    /// Source emitter. Default: sphere of radius 3 cells, 2 cells above the
    /// floor at x = 1/4 of the box, 3000 particles/s, temperature 10,
    /// density 0.2, lifetime 2-3 s, small upward velocity.
    pub emitter: Emitter,
}

impl Default for GasPlume {
    fn default() -> Self {
        let params = SimParams::gas();
        let h = params.cell_size;
        let mut e = Emitter::new(EmitterShape::Sphere {
            centre: [16.0 * h, 5.0 * h, 4.0 * h],
            radius: 3.0 * h,
        });
        e.rate = 3000.0;
        e.temperature = 10.0;
        e.density = 0.2;
        e.lifetime = [2.0, 3.0];
        e.velocity = [0.0, 0.2, 0.0];
        e.explosiveness = 0.1;
        e.colour = [230, 200, 170, 255];
        e.seed = 11;
        Self { params, emitter: e }
    }
}

impl GasPlume {
    /// Builds the simulation with the emitter attached.
    pub fn build(&self) -> Result<Sim> {
        let mut sim = Sim::new(self.params)?;
        sim.add_emitter(self.emitter.clone())?;
        Ok(sim)
    }
}

/// One frame of a [`Demo`] run, for the CLI's CSV.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameRecord {
    /// Frame index (0 = after the first step).
    pub frame: usize,
    /// Simulated time (s).
    pub time: f64,
    /// Live particles.
    pub particles: usize,
    /// Dam break only: dimensionless time `T = t sqrt(2g/a)` (NaN for gas).
    pub t_star: f64,
    /// Dam break only: dimensionless front `Z = x/a` (NaN for gas).
    pub z_front: f64,
    /// Mean particle height (world y).
    pub mean_height: f64,
    /// Mean particle speed (world units/s).
    pub mean_speed: f64,
    /// PCG iterations summed over the frame's substeps.
    pub pressure_iterations: u32,
    /// Substeps taken.
    pub substeps: u32,
}

impl FrameRecord {
    /// CSV header matching [`FrameRecord::csv_row`].
    pub const CSV_HEADER: &'static str =
        "frame,time,particles,T,Z,mean_height,mean_speed,pressure_iterations,substeps";

    /// One CSV row (no newline).
    pub fn csv_row(&self) -> String {
        format!(
            "{},{:.6},{},{:.5},{:.5},{:.6},{:.6},{},{}",
            self.frame,
            self.time,
            self.particles,
            self.t_star,
            self.z_front,
            self.mean_height,
            self.mean_speed,
            self.pressure_iterations,
            self.substeps
        )
    }
}

/// A ready-made demo for the CLI's `voxlight fluid --sim water|gas`: the
/// talk's dam break (water) or the gas plume, stepped a frame at a time.
///
/// ```no_run
/// use voxlight_flip::scenes::{Demo, FrameRecord};
/// use voxlight_flip::{plot_particles, SimKind};
/// let mut demo = Demo::new(SimKind::Water)?;
/// println!("{}", FrameRecord::CSV_HEADER);
/// for _ in 0..120 {
///     let rec = demo.step_frame(1.0 / 60.0)?;
///     let rgba = plot_particles(demo.sim(), 512, 256)?; // write as PNG
///     println!("{}", rec.csv_row());
/// #   let _ = rgba;
/// }
/// # Ok::<(), voxlight_flip::FlipError>(())
/// ```
pub struct Demo {
    sim: Sim,
    dam: Option<DamBreak>,
    frame: usize,
}

impl Demo {
    /// Builds the default scene of `kind`.
    pub fn new(kind: crate::params::SimKind) -> Result<Self> {
        match kind {
            crate::params::SimKind::Water => {
                let dam = DamBreak::lbp2();
                Ok(Self {
                    sim: dam.build()?,
                    dam: Some(dam),
                    frame: 0,
                })
            }
            crate::params::SimKind::Gas => Ok(Self {
                sim: GasPlume::default().build()?,
                dam: None,
                frame: 0,
            }),
        }
    }

    /// Wraps any simulation (no dam-break front: `T` and `Z` are NaN).
    pub fn from_sim(sim: Sim) -> Self {
        Self {
            sim,
            dam: None,
            frame: 0,
        }
    }

    /// The simulation.
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// The simulation, mutably (e.g. to track a camera).
    pub fn sim_mut(&mut self) -> &mut Sim {
        &mut self.sim
    }

    /// Advances one frame of `dt` seconds and reports it.
    pub fn step_frame(&mut self, dt: f32) -> Result<FrameRecord> {
        let s = *self.sim.step(dt)?;
        let (t_star, z_front) = match &self.dam {
            Some(d) => d.front(&self.sim),
            None => (f64::NAN, f64::NAN),
        };
        let p = self.sim.particles();
        let mean_height = if p.is_empty() {
            0.0
        } else {
            p.py.iter().map(|&y| y as f64).sum::<f64>() / p.len() as f64
        };
        let rec = FrameRecord {
            frame: self.frame,
            time: self.sim.time(),
            particles: p.len(),
            t_star,
            z_front,
            mean_height,
            mean_speed: self.sim.mean_speed(),
            pressure_iterations: s.pressure_iterations,
            substeps: s.substeps,
        };
        self.frame += 1;
        Ok(rec)
    }
}
