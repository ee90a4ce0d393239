//! The simulation driver: one [`Sim`] per sim type, stepping the stages in
//! LBP2's order with CFL substepping, plus camera tracking and zoom.

use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use crate::advect::advect;
use crate::emit::Emitter;
use crate::error::{check_finite3, check_positive, FlipError, Result};
use crate::forces::{
    add_buoyancy, add_uniform, add_vorticity_confinement, enstrophy, world_to_grid_accel,
};
use crate::grid::{CellType, ExtrapolationPlan, GridFrame, MacGrid, Region};
use crate::params::{Boundary, SimKind, SimParams};
use crate::particles::{Particle, Particles};
use crate::pressure::{add_gradient, pcg_with, PcgSetup, PoissonSystem, SolveStats};
use crate::solid::{SolidGrid, SolidScene};
use crate::sort::{keys, sort_particles, KeyRule, Removed};
use crate::transfer::{accumulate, accumulate_centres, barify, update_from_grid, velocity_update};
use crate::util::Rng;

/// Wall-clock milliseconds spent per stage group (summed over substeps).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimings {
    /// Spawning, ageing, cooling.
    pub spawn: f64,
    /// Removal and counting sort, cell markers (and the cell keys when particles
    /// were spawned or expired; otherwise the advection pass keys them).
    pub sort: f64,
    /// Particle-to-grid transfer (and, alongside it, the face masks and the
    /// extrapolation plan), boundary, extrapolation, saving old velocities.
    pub p2g: f64,
    /// Gravity / buoyancy / vorticity confinement.
    pub forces: f64,
    /// PCG and the pressure gradient (the Poisson system and its MIC(0)
    /// factors are built alongside the transfer, and counted in `p2g`).
    pub pressure: f64,
    /// Extrapolation, velocity update and grid-to-particle FLIP/PIC blend.
    pub g2p: f64,
    /// RK2 advection with collision, and each moved particle's cell key.
    pub advect: f64,
    /// Whole step.
    pub total: f64,
}

impl StageTimings {
    fn add(&mut self, o: &StageTimings) {
        self.spawn += o.spawn;
        self.sort += o.sort;
        self.p2g += o.p2g;
        self.forces += o.forces;
        self.pressure += o.pressure;
        self.g2p += o.g2p;
        self.advect += o.advect;
        self.total += o.total;
    }
}

/// What one [`Sim::step`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StepStats {
    /// Substeps taken.
    pub substeps: u32,
    /// Length of each substep (s).
    pub substep_dt: f64,
    /// Layers of velocity extrapolation each substep used: at least
    /// [`SimParams::extrapolation_layers`], more where a substep moves farther.
    pub extrapolation_layers: u32,
    /// Pressure solve of the last substep.
    pub pressure: SolveStats,
    /// PCG iterations summed over substeps.
    pub pressure_iterations: u32,
    /// Particles removed, summed over substeps.
    pub removed: Removed,
    /// Particles spawned.
    pub spawned: usize,
    /// Stage timings (ms).
    pub timings: StageTimings,
}

struct EmitterState {
    emitter: Emitter,
    rng: Rng,
    carry: f64,
}

/// One FLIP simulation (water or gas) on a camera-tracking grid.
pub struct Sim {
    params: SimParams,
    frame: GridFrame,
    particles: Particles,
    solid: SolidGrid,
    solid_scene: Option<SolidScene>,
    cells: Vec<CellType>,
    proj_cells: Vec<CellType>,
    cell_start: Vec<u32>,
    grid: MacGrid,
    warm: Vec<f64>,
    emitters: Vec<EmitterState>,
    /// `emit_burst` calls so far: each call draws a fresh random stream.
    bursts: u64,
    time: f64,
    last: StepStats,
    /// Largest vorticity magnitude (1/s) the last gas substep's confinement met.
    vorticity_max: f64,
    /// The cell size the sim was built with: the `h` of the confinement's
    /// world force `epsilon * h * (N x omega)`, kept through a zoom so that
    /// force stays constant in world units, as gravity does.
    confinement_h: f32,
}

/// How far (cells) every cell of the grid may lie from the world origin.
/// Particle positions are f32 world coordinates. At `2^11` cells out one
/// rounding moves a position by at most `2^11 * 2^-24 = 1.2e-4` cell, and a
/// substep rounds up to three times (the world update, then the grid
/// coordinates of the old and the new position): at most `3.7e-4` cell, well
/// inside the advection's wall margin (`1e-3` cell). Farther out, rounding
/// alone could put a particle resting on a wall into the wall.
const GRID_LIMIT: u64 = 1 << 11;

/// Whether a grid box from `origin_cell` spanning `dims` cells lies within
/// [`GRID_LIMIT`] on every axis.
fn within_limit(origin_cell: [i64; 3], dims: [usize; 3]) -> bool {
    (0..3).all(|a| {
        let far = origin_cell[a].saturating_add(dims[a] as i64);
        origin_cell[a].unsigned_abs() <= GRID_LIMIT && far.unsigned_abs() <= GRID_LIMIT
    })
}

fn out_of_range(name: &'static str, v: impl std::fmt::Debug) -> FlipError {
    FlipError::InvalidParameter {
        name,
        reason: format!(
            "{v:?} puts the grid more than 2^11 cells from the world origin, where \
             f32 world positions are too coarse for the solver's wall margin"
        ),
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl Sim {
    /// New empty simulation; validates `params`.
    pub fn new(params: SimParams) -> Result<Self> {
        params.validate()?;
        let frame = GridFrame::centred(params.dims, params.cell_size, params.centre);
        // the limit `scroll`, `track` and `set_cell_size` keep (a tiny cell size
        // puts even a modest centre past it)
        if !within_limit(frame.origin_cell, frame.dims) {
            return Err(FlipError::InvalidParameter {
                name: "centre",
                reason: format!(
                    "{:?} at cell size {:e} puts the grid more than 2^11 cells from the world \
                     origin, where f32 world positions are too coarse for the solver's wall margin",
                    params.centre, params.cell_size
                ),
            });
        }
        let n = frame.cell_count();
        Ok(Self {
            params,
            frame,
            particles: Particles::default(),
            solid: SolidGrid::empty(params.dims),
            solid_scene: None,
            cells: vec![CellType::Air; n],
            proj_cells: vec![CellType::Air; n],
            cell_start: vec![0; n + 1],
            grid: MacGrid::new(params.dims),
            warm: vec![0.0; n],
            emitters: Vec::new(),
            bursts: 0,
            time: 0.0,
            last: StepStats::default(),
            vorticity_max: 0.0,
            confinement_h: params.cell_size,
        })
    }

    /// Parameters in force.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// Replaces the non-structural parameters (everything but `dims`,
    /// `cell_size` and `centre`, which change through [`Sim::track`] and
    /// [`Sim::set_cell_size`]).
    pub fn set_params(&mut self, mut params: SimParams) -> Result<()> {
        params.validate()?;
        if params.dims != self.params.dims {
            return Err(FlipError::Dimensions(
                "dims cannot change on a live Sim; build a new one".into(),
            ));
        }
        // `particles_per_cell` is given at the cell size `params` describes: a zoom
        // since has scaled the live one by the cell volume, and so is this
        let r = (self.params.cell_size / params.cell_size) as f64;
        let ppc = params.particles_per_cell as f64 * (r * r * r);
        if !((1e-6..=1e9).contains(&ppc)) {
            return Err(FlipError::InvalidParameter {
                name: "particles_per_cell",
                reason: format!(
                    "{:e} at cell size {:e} is {ppc:e} at the sim's {:e}, outside [1e-6, 1e9]",
                    params.particles_per_cell, params.cell_size, self.params.cell_size
                ),
            });
        }
        params.particles_per_cell = ppc as f32;
        params.cell_size = self.params.cell_size;
        params.centre = self.params.centre;
        self.params = params;
        // the cell markers follow the sim type (air cells are water's) and the
        // removal rules the speed cap: refresh both now, not at the next spawn
        self.resort();
        Ok(())
    }

    /// Where the grid is.
    pub fn frame(&self) -> &GridFrame {
        &self.frame
    }

    /// The particle streams (world space, sorted by cell after each step).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// Cell markers for the current particles (refreshed after every step).
    pub fn cells(&self) -> &[CellType] {
        &self.cells
    }

    /// Cell markers the last pressure projection used (they belong with
    /// [`Sim::grid`]).
    pub fn projection_cells(&self) -> &[CellType] {
        &self.proj_cells
    }

    /// Grid velocities (cells/s) after the last projection.
    pub fn grid(&self) -> &MacGrid {
        &self.grid
    }

    /// Solid occupancy in use.
    pub fn solid(&self) -> &SolidGrid {
        &self.solid
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Stats of the last [`Sim::step`].
    pub fn last_step(&self) -> &StepStats {
        &self.last
    }

    /// Uses a solid occupancy grid (e.g. from
    /// [`crate::downsample_coverage`]) in grid coordinates. It is shifted
    /// with the grid on [`Sim::track`] (cells scrolled in are empty) and kept
    /// as is on [`Sim::set_cell_size`]; supply a new one after either for
    /// exact collision. Particles now inside solids are removed.
    pub fn set_solid_grid(&mut self, solid: SolidGrid) -> Result<()> {
        if solid.dims != self.params.dims {
            return Err(FlipError::Dimensions(format!(
                "solid grid {:?} does not match sim dims {:?}",
                solid.dims, self.params.dims
            )));
        }
        let cells = solid.dims.iter().product::<usize>();
        if solid.solid.len() != cells {
            return Err(FlipError::LengthMismatch {
                name: "solid.solid",
                expected: cells,
                actual: solid.solid.len(),
            });
        }
        self.solid = solid;
        self.solid_scene = None;
        self.resort();
        Ok(())
    }

    /// Uses world-space solid geometry, re-rasterised whenever the grid
    /// moves or zooms. Particles now inside solids are removed.
    pub fn set_solid_scene(&mut self, scene: SolidScene) -> Result<()> {
        self.solid = scene.rasterize(&self.frame)?;
        self.solid_scene = Some(scene);
        self.resort();
        Ok(())
    }

    /// Adds a continuous emitter; returns its index.
    pub fn add_emitter(&mut self, emitter: Emitter) -> Result<usize> {
        emitter.validate()?;
        let rng = Rng::new(emitter.seed);
        self.emitters.push(EmitterState {
            emitter,
            rng,
            carry: 0.0,
        });
        Ok(self.emitters.len() - 1)
    }

    /// Emits `count` particles from `emitter` now; returns how many were
    /// kept (those inside the grid, outside solids, under `max_particles`;
    /// no more than there is room for are drawn). Each call draws new
    /// samples: the `n`-th burst of a sim uses the emitter's seed mixed
    /// with `n + 1` (never the seed itself, which the same emitter added
    /// with [`Sim::add_emitter`] streams from), so repeated bursts, and a
    /// burst beside the continuous stream, do not stack copies.
    pub fn emit_burst(&mut self, emitter: &Emitter, count: usize) -> Result<usize> {
        emitter.validate()?;
        let mix = (self.bursts + 1).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let mut rng = Rng::new(emitter.seed ^ mix);
        self.bursts += 1;
        let count = count.min(self.room());
        let mut v = Vec::with_capacity(count);
        emitter.sample(&mut rng, count, &mut v);
        Ok(self.push_filtered(v.into_iter()))
    }

    /// Particles that can still be added under `max_particles`.
    fn room(&self) -> usize {
        self.params
            .max_particles
            .saturating_sub(self.particles.len())
    }

    /// Adds particles; returns how many were kept: those with finite
    /// position, velocity, age, temperature and density and a lifetime that
    /// is not NaN (infinite is never expiring), inside the grid and outside
    /// solids, below the speed cap and not yet expired, up to
    /// `max_particles`. Streams of different lengths are a
    /// [`FlipError::LengthMismatch`].
    pub fn add_particles(&mut self, p: &Particles) -> Result<usize> {
        p.check_lengths()?;
        let it = (0..p.len()).filter_map(|i| p.get(i));
        Ok(self.push_filtered(it))
    }

    fn push_filtered(&mut self, it: impl Iterator<Item = Particle>) -> usize {
        let kept = self.push_valid(it);
        if kept > 0 {
            // the re-sort applies the removal rules (speed cap, lifetime): what it
            // removes again was not kept
            let r = self.resort();
            return kept.saturating_sub(r.total());
        }
        kept
    }

    /// Appends the particles that are finite, inside the grid and outside solids,
    /// up to `max_particles`; returns how many (no re-sort).
    fn push_valid(&mut self, it: impl Iterator<Item = Particle>) -> usize {
        let mut kept = 0;
        let d = self.frame.dims;
        for p in it {
            if self.particles.len() >= self.params.max_particles {
                break;
            }
            let finite = p
                .position
                .iter()
                .chain(p.velocity.iter())
                .chain([p.age, p.temperature, p.density].iter())
                .all(|x| x.is_finite());
            if !finite || p.lifetime.is_nan() {
                continue;
            }
            let g = self.frame.to_grid(p.position);
            if (0..3).any(|a| !(g[a] >= 0.0 && g[a] < d[a] as f32)) {
                continue;
            }
            let c = [
                (g[0] as usize).min(d[0] - 1),
                (g[1] as usize).min(d[1] - 1),
                (g[2] as usize).min(d[2] - 1),
            ];
            if self.solid.get(c[0], c[1], c[2]) {
                continue;
            }
            self.particles.push(p);
            kept += 1;
        }
        kept
    }

    /// Re-keys, removes dead particles and sorts; refreshes markers.
    fn resort(&mut self) -> Removed {
        let rule = KeyRule::new(&self.frame, &self.solid.solid, self.params.max_speed);
        let k = keys(&self.particles, &rule);
        self.sort_by_keys(&k)
    }

    /// Removes dead particles and sorts by precomputed keys (`alive` +
    /// `sort`); refreshes markers.
    fn sort_by_keys(&mut self, keys: &[u32]) -> Removed {
        let (start, removed) = sort_particles(&mut self.particles, keys, self.frame.cell_count());
        self.cell_start = start;
        self.mark();
        removed
    }

    /// `splat_fluid_markers`: water cells holding particles are fluid; for
    /// gas every non-solid cell is.
    fn mark(&mut self) {
        let gas = self.params.kind == SimKind::Gas;
        let cs = &self.cell_start;
        self.cells = self
            .solid
            .solid
            .par_iter()
            .enumerate()
            .map(|(c, &s)| {
                if s {
                    CellType::Solid
                } else if gas || cs[c + 1] > cs[c] {
                    CellType::Fluid
                } else {
                    CellType::Air
                }
            })
            .collect();
    }

    /// Advances by `dt` seconds, split into CFL substeps.
    pub fn step(&mut self, dt: f32) -> Result<&StepStats> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(FlipError::InvalidParameter {
                name: "dt",
                reason: format!("must be finite and >= 0, got {dt}"),
            });
        }
        let t0 = Instant::now();
        let p = &self.particles;
        // the fastest particle, and for gas the largest buoyancy any
        // particle's temperature and smoke density give (cell values are
        // weighted means of these, so none exceeds it)
        let gp = self.params.gas;
        let gas = self.params.kind == SimKind::Gas;
        let (vmax, buoyancy) = (0..p.len())
            .into_par_iter()
            .map(|i| {
                let b = if gas {
                    (gp.temperature_weight * (p.temperature[i] - gp.ambient_temperature)).abs()
                        + (gp.density_weight * p.density[i]).abs()
                } else {
                    0.0
                };
                (p.speed(i), b)
            })
            .reduce(|| (0.0f32, 0.0f32), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        // particles a continuous emitter spawns during the step move from their
        // first substep on: their speed counts too
        let vmax = self
            .emitters
            .iter()
            .filter(|e| e.emitter.rate > 0.0)
            .map(|e| e.emitter.max_speed())
            .fold(vmax, f32::max);
        // vorticity confinement accelerates by epsilon h0 |omega| m/s^2 (N is
        // unit): estimated from the largest vorticity of the last substep (1/s,
        // the same at any zoom, and kept across a scroll, which clears the grid)
        let confinement = if gas && gp.vorticity > 0.0 {
            (gp.vorticity as f64 * self.vorticity_max * self.confinement_h as f64) as f32
        } else {
            0.0
        };
        let g = match self.params.kind {
            SimKind::Water => crate::util::len3(self.params.water.gravity),
            SimKind::Gas => buoyancy + confinement,
        };
        let umax = vmax + g * dt;
        let cfl_dt = self.params.cfl * self.frame.cell_size / umax.max(1e-6);
        // a zero step runs no substep (and reports none)
        let n = if dt > 0.0 {
            ((dt / cfl_dt).ceil() as u32).clamp(1, self.params.max_substeps)
        } else {
            0
        };
        let sub = dt as f64 / n.max(1) as f64;
        // The advection samples the grid velocity up to a substep's move away from
        // the fluid; beyond the extrapolated layers the velocity is 0 and a particle
        // leaving the fluid there would stall. So a substep that moves more cells
        // than the layers reach (a CFL above `extrapolation_layers - 1`, or a step
        // cut short by `max_substeps`) extrapolates further, as far as the
        // advection's longest split move (64 pieces of 0.9 cell: 57.6 cells, so
        // 58 layers).
        let reach = (umax as f64 * sub / self.frame.cell_size as f64).ceil();
        let layers = self
            .params
            .extrapolation_layers
            .max((reach.min(58.0) as u32).saturating_add(1));
        let mut stats = StepStats {
            substeps: n,
            substep_dt: sub,
            extrapolation_layers: layers,
            ..Default::default()
        };
        for _ in 0..n {
            self.substep(sub, layers, &mut stats);
        }
        stats.timings.total = ms(t0);
        self.last = stats;
        Ok(&self.last)
    }

    fn substep(&mut self, dt: f64, layers: u32, stats: &mut StepStats) {
        let mut tm = StageTimings::default();
        let t_all = Instant::now();
        let closed = self.params.boundary == Boundary::Closed;

        // spawn, age, cool
        let t = Instant::now();
        let mut fresh = Vec::new();
        let room = self.room();
        for e in &mut self.emitters {
            e.carry += e.emitter.rate as f64 * dt;
            let k = e.carry.floor();
            e.carry -= k;
            // what could not be kept is not drawn
            let k = (k as usize).min(room.saturating_sub(fresh.len()));
            e.emitter.sample(&mut e.rng, k, &mut fresh);
        }
        let before = self.particles.len();
        self.push_valid(fresh.into_iter());
        let spawned = self.particles.len() - before;
        stats.spawned += spawned;
        let dtf = dt as f32;
        let expired = self
            .particles
            .age
            .par_iter_mut()
            .zip(self.particles.lifetime.par_iter())
            .map(|(a, l)| {
                *a += dtf;
                *a >= *l
            })
            .reduce(|| false, |x, y| x || y);
        if self.params.kind == SimKind::Gas && self.params.gas.cooling_rate > 0.0 {
            let amb = self.params.gas.ambient_temperature;
            let f = (-(self.params.gas.cooling_rate as f64) * dt).exp() as f32;
            self.particles
                .temperature
                .par_iter_mut()
                .for_each(|t| *t = amb + (*t - amb) * f);
        }
        tm.spawn = ms(t);

        // keys, alive, sort, markers (the previous substep ended sorted)
        let t = Instant::now();
        if spawned > 0 || expired {
            let r = self.resort();
            stats.removed.add(&r);
        }
        let dims = self.frame.dims;
        tm.sort = ms(t);

        // particle to grid (with the cell densities of the volume
        // correction in the same pass), alongside the face masks and the
        // extrapolation plan, which need only the cell markers
        let t = Instant::now();
        let kappa = self.params.volume_correction as f64;
        let correct = self.params.kind == SimKind::Water && kappa > 0.0;
        let ((region, masks, plan, (sys, setup)), (local, (mut grid, density))) = rayon::join(
            || {
                // face work is limited to the fluid's bounding box plus the
                // extrapolation rings and one cell of stencil reach
                let region = Region::around_fluid(dims, &self.cells, layers as usize + 2);
                let (masks, plan) =
                    ExtrapolationPlan::build(dims, &self.cells, closed, layers, &region);
                // the Poisson matrix and its preconditioner need only the
                // markers too
                let sys = PoissonSystem::new(dims, &self.cells, closed);
                let setup = PcgSetup::new(&sys, &self.params.pressure).with_simd(self.params.simd);
                (region, masks, plan, (sys, setup))
            },
            || {
                let local = barify(&self.particles, &self.frame);
                let acc = accumulate(dims, &self.cell_start, &local, correct, self.params.simd);
                (local, acc)
            },
        );
        plan.apply_walls(&mut grid);
        plan.apply(&mut grid);
        let old = grid.clone();
        tm.p2g = ms(t);

        // forces
        let t = Instant::now();
        let h = self.frame.cell_size;
        match self.params.kind {
            SimKind::Water => {
                add_uniform(
                    &mut grid,
                    world_to_grid_accel(self.params.water.gravity, h),
                    dt,
                    &region,
                );
            }
            SimKind::Gas => {
                let gp = self.params.gas;
                let (_, td) = accumulate_centres(
                    dims,
                    &self.cell_start,
                    &local,
                    &self.particles,
                    Some(gp.ambient_temperature),
                );
                let (temp, dens) = td.unwrap_or_default();
                add_buoyancy(
                    &mut grid,
                    &self.cells,
                    &temp,
                    &dens,
                    gp.up,
                    gp.density_weight,
                    gp.temperature_weight,
                    gp.ambient_temperature,
                    h,
                    dt,
                );
                // grid units (cells/s^2): the world epsilon * h0 * (N x omega)
                // over the current cell size h
                let eps = gp.vorticity as f64 * (self.confinement_h as f64 / h as f64);
                self.vorticity_max = add_vorticity_confinement(&mut grid, &self.cells, eps, dt);
            }
        }
        plan.apply_walls(&mut grid);
        tm.forces = ms(t);

        // pressure
        let t = Instant::now();
        let mut b = sys.rhs(&grid);
        if let Some(m) = density {
            let ppc = self.params.particles_per_cell as f64;
            let thr = self.params.volume_correction_threshold as f64;
            for (bi, &c) in b.iter_mut().zip(sys.cells.iter()) {
                let rho = m[c as usize] / ppc;
                if rho > thr {
                    *bi += kappa * (rho - thr) / dt;
                }
            }
        }
        let mut x: Vec<f64> = if self.params.pressure.warm_start {
            sys.cells
                .iter()
                .map(|&c| self.warm[c as usize] * dt)
                .collect()
        } else {
            vec![0.0; sys.len()]
        };
        let solve = pcg_with(&sys, &setup, &b, &mut x, &self.params.pressure);
        add_gradient(&mut grid, &sys, &x, &masks);
        self.warm.iter_mut().for_each(|w| *w = 0.0);
        for (r, &c) in sys.cells.iter().enumerate() {
            self.warm[c as usize] = x[r] / dt;
        }
        stats.pressure = solve;
        stats.pressure_iterations += solve.iterations;
        tm.pressure = ms(t);

        // grid to particles
        let t = Instant::now();
        plan.apply(&mut grid);
        plan.apply_walls(&mut grid);
        let pairs = velocity_update(&grid, &old);
        let v_start = update_from_grid(
            &mut self.particles,
            &local,
            &pairs,
            dims,
            self.params.flip_blend,
            h,
            self.params.simd,
        );
        tm.g2p = ms(t);

        // advection, keying each moved particle (`keys` + `alive`)
        let t = Instant::now();
        let rule = KeyRule::new(&self.frame, &self.solid.solid, self.params.max_speed);
        let keys = advect(
            &mut self.particles,
            &local.x,
            &v_start,
            &self.frame,
            &grid,
            &self.cells,
            closed,
            dt,
            &rule,
            self.params.simd,
        );
        tm.advect = ms(t);

        // remove (speed cap, left the box, in a solid) and sort for the
        // next pass
        let t = Instant::now();
        self.proj_cells.clone_from(&self.cells);
        let r = self.sort_by_keys(&keys);
        stats.removed.add(&r);
        tm.sort += ms(t);

        self.grid = grid;
        self.time += dt;
        tm.total = ms(t_all);
        let keep_total = stats.timings.total;
        stats.timings.add(&tm);
        stats.timings.total = keep_total + tm.total;
    }

    /// Camera tracking: moves the grid so that it is centred on `centre`
    /// (world), in whole-cell steps. Particles stay where they are in world
    /// space; those now outside the grid are removed. Returns the shift in
    /// cells.
    pub fn track(&mut self, centre: [f32; 3]) -> Result<[i64; 3]> {
        check_finite3("centre", centre)?;
        let target = GridFrame::centred(self.frame.dims, self.frame.cell_size, centre);
        if !within_limit(target.origin_cell, target.dims) {
            return Err(out_of_range("centre", centre));
        }
        let s: [i64; 3] =
            std::array::from_fn(|a| target.origin_cell[a] - self.frame.origin_cell[a]);
        if s != [0; 3] {
            self.scroll(s)?;
        }
        Ok(s)
    }

    /// Scrolls the grid by whole cells (`shift`, grid axes). A shift that
    /// would put any cell of the grid beyond 2^11 cells from the world
    /// origin is an error: particle positions are f32 world coordinates,
    /// too coarse there for the solver's wall margin.
    pub fn scroll(&mut self, shift: [i64; 3]) -> Result<()> {
        let mut origin = self.frame.origin_cell;
        for a in 0..3 {
            origin[a] = origin[a]
                .checked_add(shift[a])
                .ok_or_else(|| out_of_range("shift", shift))?;
        }
        if !within_limit(origin, self.frame.dims) {
            return Err(out_of_range("shift", shift));
        }
        let d = self.frame.dims;
        let moved = |old: &[f64]| -> Vec<f64> {
            let mut out = vec![0.0; old.len()];
            for k in 0..d[2] {
                for j in 0..d[1] {
                    for i in 0..d[0] {
                        let src = [
                            (i as i64).saturating_add(shift[0]),
                            (j as i64).saturating_add(shift[1]),
                            (k as i64).saturating_add(shift[2]),
                        ];
                        if (0..3).all(|a| src[a] >= 0 && src[a] < d[a] as i64) {
                            out[i + d[0] * (j + d[1] * k)] = old[src[0] as usize
                                + d[0] * (src[1] as usize + d[1] * src[2] as usize)];
                        }
                    }
                }
            }
            out
        };
        self.warm = moved(&self.warm);
        self.frame.origin_cell = origin;
        self.params.centre = self.frame.centre();
        if let Some(scene) = &self.solid_scene {
            self.solid = scene.rasterize(&self.frame)?;
        } else {
            let f: Vec<f64> = self.solid.solid.iter().map(|&s| s as u8 as f64).collect();
            let g = moved(&f);
            self.solid.solid = g.iter().map(|&x| x > 0.5).collect();
        }
        self.grid = MacGrid::new(d);
        self.resort();
        Ok(())
    }

    /// Zoom: changes the world size of a cell at fixed resolution, keeping
    /// the grid centred where it was. World-space forces are re-expressed
    /// in grid units every step (see [`crate::world_to_grid_accel`]), so
    /// gravity stays constant in world units. `particles_per_cell` is scaled
    /// by the cell volume ratio (the same particles are the same water), the
    /// warm-start pressure is reset, particles outside the new box are
    /// removed.
    pub fn set_cell_size(&mut self, cell_size: f32) -> Result<()> {
        check_positive("cell_size", cell_size)?;
        let centre = self.frame.centre();
        let r = (cell_size / self.frame.cell_size) as f64;
        let frame = GridFrame::centred(self.frame.dims, cell_size, centre);
        if !within_limit(frame.origin_cell, frame.dims) {
            return Err(out_of_range("cell_size", cell_size));
        }
        // the same particles are the same water: their count per cell scales
        // with the cell's volume, and must stay a usable density
        let ppc = self.params.particles_per_cell as f64 * (r * r * r);
        if !((1e-6..=1e9).contains(&ppc)) {
            return Err(FlipError::InvalidParameter {
                name: "cell_size",
                reason: format!(
                    "{cell_size:e} (from {:e}) scales particles_per_cell to {ppc:e}, outside [1e-6, 1e9]",
                    self.frame.cell_size
                ),
            });
        }
        self.frame = frame;
        self.params.cell_size = cell_size;
        self.params.particles_per_cell = ppc as f32;
        self.params.centre = self.frame.centre();
        self.warm.iter_mut().for_each(|w| *w = 0.0);
        if let Some(scene) = &self.solid_scene {
            self.solid = scene.rasterize(&self.frame)?;
        }
        self.grid = MacGrid::new(self.frame.dims);
        self.resort();
        Ok(())
    }

    /// Particle mass per cell relative to rest (`particles_per_cell`):
    /// particles are splatted to cell centres with tent weights, stencils
    /// clamped into the grid so every particle's mass is kept. 1 = rest
    /// density.
    pub fn density_field(&self) -> Vec<f64> {
        let ppc = self.params.particles_per_cell as f64;
        let local = barify(&self.particles, &self.frame);
        let (mut m, _) = accumulate_centres(
            self.frame.dims,
            &self.cell_start,
            &local,
            &self.particles,
            None,
        );
        m.iter_mut().for_each(|x| *x /= ppc);
        m
    }

    /// Fluid volume estimate (world units^3): each cell counts
    /// `min(1, density)` of its volume, with the density of
    /// [`Sim::density_field`]. Compression (particles clumping, the usual
    /// FLIP volume loss) lowers it; spray counts at its own density.
    pub fn fluid_volume(&self) -> f64 {
        let h = self.frame.cell_size as f64;
        self.density_field()
            .iter()
            .map(|&x| x.min(1.0))
            .sum::<f64>()
            * h
            * h
            * h
    }

    /// Max |divergence| (1/s) of the current grid over fluid cells.
    pub fn max_fluid_divergence(&self) -> f64 {
        let d = self.frame.dims;
        (0..self.frame.cell_count())
            .into_par_iter()
            .filter(|&c| self.proj_cells[c] == CellType::Fluid)
            .map(|c| {
                let (i, j, k) = (c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1]));
                self.grid.divergence(i, j, k).abs()
            })
            .reduce(|| 0.0, f64::max)
    }

    /// Total enstrophy of the current grid velocity (see
    /// [`crate::forces::enstrophy`]).
    pub fn enstrophy(&self) -> f64 {
        enstrophy(&self.grid, &self.proj_cells)
    }

    /// The first particle that is not where the solver guarantees it to be
    /// (finite, inside the grid, outside solid cells): its index and grid
    /// position. `None` when every particle is fine.
    pub fn misplaced_particle(&self) -> Option<(usize, [f32; 3])> {
        let (p, f) = (&self.particles, &self.frame);
        (0..p.len()).find_map(|i| {
            let g = f.to_grid([p.px[i], p.py[i], p.pz[i]]);
            let inside = (0..3).all(|a| g[a].is_finite() && g[a] >= 0.0 && g[a] < f.dims[a] as f32);
            let ok = inside && !self.solid.get(g[0] as usize, g[1] as usize, g[2] as usize);
            (!ok).then_some((i, g))
        })
    }

    /// Mean particle speed (world units/s).
    pub fn mean_speed(&self) -> f64 {
        let p = &self.particles;
        if p.is_empty() {
            return 0.0;
        }
        (0..p.len()).map(|i| p.speed(i) as f64).sum::<f64>() / p.len() as f64
    }
}

/// Front position for dam-break style runs, measured from `wall_x` along
/// +x: the farthest x at which the fluid interface reaches, taken as the
/// `iso` level (0.5 = half rest density, the usual smoothed-particle
/// interface) of the particle density ([`Sim::density_field`]) averaged
/// over z, maximised over height, with linear interpolation between cell
/// centres. Returns 0 without fluid.
pub fn front_position(sim: &Sim, wall_x: f32, iso: f64) -> f32 {
    let f = sim.frame();
    let d = f.dims;
    let rho = sim.density_field();
    let prof: Vec<f64> = (0..d[0])
        .map(|i| {
            (0..d[1])
                .map(|j| {
                    (0..d[2])
                        .map(|k| rho[i + d[0] * (j + d[1] * k)])
                        .sum::<f64>()
                        / d[2] as f64
                })
                .fold(0.0, f64::max)
        })
        .collect();
    let Some(last) = (0..d[0]).rev().find(|&i| prof[i] >= iso) else {
        return 0.0;
    };
    let mut x = last as f64 + 0.5;
    if last + 1 < d[0] {
        let (a, b) = (prof[last], prof[last + 1]);
        if a > b {
            x += ((a - iso) / (a - b)).clamp(0.0, 1.0);
        }
    }
    f.origin()[0] + (x * f.cell_size as f64) as f32 - wall_x
}

/// Front position as the `quantile` (e.g. 0.999) of particle world x,
/// minus `wall_x`: the leading particles themselves, the top
/// `1 - quantile` treated as spray. Returns 0 without particles.
pub fn front_position_quantile(sim: &Sim, wall_x: f32, quantile: f32) -> f32 {
    let p = &sim.particles;
    if p.is_empty() {
        return 0.0;
    }
    let mut xs = p.px.clone();
    xs.sort_by(f32::total_cmp);
    let q = quantile.clamp(0.0, 1.0);
    let idx = ((xs.len() - 1) as f32 * q).round() as usize;
    xs[idx.min(xs.len() - 1)] - wall_x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn misplaced_particle_finds_particles_in_solids_outside_or_not_finite() {
        let mut sim = Sim::new(SimParams::water()).unwrap();
        let mut solid = SolidGrid::empty(sim.params.dims);
        solid.set(3, 4, 2, true);
        sim.set_solid_grid(solid).unwrap();
        let frame = sim.frame;
        let at = |g: [f32; 3]| Particle {
            position: frame.to_world(g),
            ..Default::default()
        };
        let fine = at([10.5, 10.5, 4.5]);
        assert_eq!(sim.add_particles(&one(fine)), Ok(1));
        assert_eq!(sim.misplaced_particle(), None);
        // bypass the admission filter, as a solver bug would
        for (g, want) in [
            ([3.5, 4.5, 2.5], 1),
            ([-0.25, 1.0, 1.0], 1),
            ([1.0, 1.0, f32::NAN], 1),
        ] {
            sim.particles.push(at(g));
            let (i, _) = sim.misplaced_particle().expect("found");
            assert_eq!(i, want, "{g:?}");
            sim.particles = one(fine);
        }
    }

    fn one(p: Particle) -> Particles {
        let mut ps = Particles::default();
        ps.push(p);
        ps
    }
}
