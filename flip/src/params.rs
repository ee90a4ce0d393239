//! Parameter structs (serde) with documented defaults and validation.

use serde::{Deserialize, Serialize};

use crate::error::{check_finite, check_finite3, check_positive, check_range, FlipError, Result};

/// Which of LBP2's two independent simulations a [`crate::Sim`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SimKind {
    /// Free-surface liquid: gravity, fluid cells are those holding particles,
    /// every other non-solid cell is air at zero pressure.
    #[default]
    Water,
    /// Smoke/fire: every non-solid cell is fluid, particles are passive
    /// velocity carriers with temperature, density, lifetime and fade.
    Gas,
}

/// What lies outside the grid box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Boundary {
    /// Solid walls on all six sides (free-slip, zero normal velocity).
    Closed,
    /// Air at zero pressure on all six sides; particles that leave are removed.
    Open,
}

/// Preconditioner used by the pressure PCG.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preconditioner {
    /// Plain conjugate gradient (identity preconditioner); for comparison.
    None,
    /// Modified incomplete Cholesky, MIC(0), as in Bridson's book.
    Mic0 {
        /// Blend between IC(0) (0) and MIC(0) (1). Default 0.97.
        tau: f64,
        /// Safety: a pivot below `sigma * diag` is replaced by `diag`. Default 0.25.
        sigma: f64,
    },
}

impl Default for Preconditioner {
    fn default() -> Self {
        Preconditioner::Mic0 {
            tau: 0.97,
            sigma: 0.25,
        }
    }
}

/// Pressure projection settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PressureParams {
    /// Stop when the max-norm residual is below `tolerance` times the
    /// max-norm of the right-hand side. Default 1e-6. The right-hand side is
    /// the pre-projection divergence of the fluid cells, so the residual is
    /// the divergence left, except where the water's volume correction asks
    /// for a non-zero divergence in over-dense cells (there the residual is
    /// the distance from that target).
    pub tolerance: f64,
    /// Iteration cap. Default 200.
    pub max_iterations: u32,
    /// Preconditioner. Default MIC(0) with tau 0.97, sigma 0.25.
    pub preconditioner: Preconditioner,
    /// Start PCG from the previous step's pressure. Default true.
    pub warm_start: bool,
}

impl Default for PressureParams {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            max_iterations: 200,
            preconditioner: Preconditioner::default(),
            warm_start: true,
        }
    }
}

impl PressureParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(FlipError::InvalidParameter {
                name: "pressure.tolerance",
                reason: format!("must be finite and > 0, got {}", self.tolerance),
            });
        }
        if self.max_iterations == 0 {
            return Err(FlipError::InvalidParameter {
                name: "pressure.max_iterations",
                reason: "must be >= 1".into(),
            });
        }
        if let Preconditioner::Mic0 { tau, sigma } = self.preconditioner {
            if !(tau.is_finite() && (0.0..=1.0).contains(&tau)) {
                return Err(FlipError::InvalidParameter {
                    name: "pressure.preconditioner.tau",
                    reason: format!("must be in [0, 1], got {tau}"),
                });
            }
            if !(sigma.is_finite() && (0.0..=1.0).contains(&sigma)) {
                return Err(FlipError::InvalidParameter {
                    name: "pressure.preconditioner.sigma",
                    reason: format!("must be in [0, 1], got {sigma}"),
                });
            }
        }
        Ok(())
    }
}

/// Water-type parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct WaterParams {
    /// Gravity in world units per second squared. Default (0, -9.81, 0).
    pub gravity: [f32; 3],
}

impl Default for WaterParams {
    fn default() -> Self {
        Self {
            gravity: [0.0, -9.81, 0.0],
        }
    }
}

/// Gas-type parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GasParams {
    /// Unit "up" direction for buoyancy. Default (0, 1, 0).
    pub up: [f32; 3],
    /// Weight of smoke density in the buoyancy force (world accel per unit
    /// density, pulls down). Default 0.5.
    pub density_weight: f32,
    /// Lift per degree above ambient (world accel per unit temperature).
    /// Default 0.3.
    pub temperature_weight: f32,
    /// Ambient temperature; cells without particles hold it. Default 0.
    pub ambient_temperature: f32,
    /// Particle temperature relaxes to ambient at this rate (1/s). Default 0.5.
    pub cooling_rate: f32,
    /// Vorticity confinement strength epsilon, in 1/s (Fedkiw et al. 2001; force
    /// `epsilon * h * (N x omega)` in world units, `h` the cell size the
    /// [`crate::Sim`] was built with, so a zoom keeps the world force).
    /// Default 2; 0 disables.
    pub vorticity: f32,
    /// Fraction of the lifetime over which alpha ramps in. Default 0.1.
    pub fade_in: f32,
    /// Fraction of the lifetime over which alpha ramps out. Default 0.3.
    pub fade_out: f32,
}

impl Default for GasParams {
    fn default() -> Self {
        Self {
            up: [0.0, 1.0, 0.0],
            density_weight: 0.5,
            temperature_weight: 0.3,
            ambient_temperature: 0.0,
            cooling_rate: 0.5,
            vorticity: 2.0,
            fade_in: 0.1,
            fade_out: 0.3,
        }
    }
}

/// All parameters of one simulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimParams {
    /// Water or gas. Default water.
    pub kind: SimKind,
    /// Grid resolution in cells. Default 64 x 32 x 8 (the talk's). Each >= 2.
    pub dims: [usize; 3],
    /// World size of one cell. Default 1/32. Must be > 0.
    pub cell_size: f32,
    /// World position the grid is centred on (snapped to whole cells).
    /// Default (1, 0.5, 0.125), i.e. the default grid's corner at the origin.
    pub centre: [f32; 3],
    /// Outside of the grid box. Default: closed for water, open for gas
    /// (see [`SimParams::gas`]).
    pub boundary: Boundary,
    /// FLIP/PIC blend: 1 = pure FLIP, 0 = pure PIC. Default 0.95.
    pub flip_blend: f32,
    /// CFL number of one substep (cells per substep at the max speed). Default 1.
    pub cfl: f32,
    /// Maximum substeps per [`crate::Sim::step`]. Default 8. When more would
    /// be needed each substep moves more than `cfl` cells, but advection
    /// itself splits each particle's move into pieces shorter than a cell, so
    /// collisions stay exact (up to 64 pieces of 0.9 cell, 57.6 cells in one
    /// substep; a longer move is shortened).
    pub max_substeps: u32,
    /// Particles faster than this (world units/s) are removed. Default 50.
    pub max_speed: f32,
    /// Emitters stop once this many particles are alive. Default 16384.
    pub max_particles: usize,
    /// Rest particle count per cell: the density the volume correction keeps
    /// cells below (above `volume_correction_threshold` times this) and the unit of
    /// [`crate::Sim::density_field`] and [`crate::Sim::fluid_volume`]. Default 8.
    /// At this struct's `cell_size`: a zoom scales it by the cell volume.
    pub particles_per_cell: f32,
    /// Layers of velocity extrapolation beyond the fluid, at least. Default 2.
    /// A substep that moves a particle more cells than this reach (minus one)
    /// extrapolates as far as it moves ([`crate::StepStats::extrapolation_layers`]).
    pub extrapolation_layers: u32,
    /// Water only: volume correction strength kappa. Where the particle
    /// density ([`crate::Sim::density_field`]) exceeds
    /// `volume_correction_threshold`, the pressure solve targets a
    /// divergence of `kappa * (density - threshold) / dt` instead of 0,
    /// pushing clumped particles apart (FLIP otherwise slowly loses volume).
    /// Default 1; 0 disables.
    pub volume_correction: f32,
    /// Density ratio (to `particles_per_cell`) above which the volume
    /// correction acts. Default 1.3: a jittered lattice at rest has
    /// density noise of about 0.09 rms, which the correction then leaves
    /// alone (a pool at rest stays still; at 1.15 it first relaxes for about
    /// a second), and a settled dam break keeps 98% of its volume (at 1.15
    /// it swells to 101-102%; with the correction off it keeps 88%).
    pub volume_correction_threshold: f32,
    /// Run the AVX2 kernels (the particle-to-grid scatter, the
    /// grid-to-particle update, the advection's midpoint sample and the
    /// PCG's matrix-vector product) where the CPU has AVX2 (detected at run
    /// time). Default true. They give bit-identical results to the scalar
    /// code, so this only changes speed (false: scalar, for A/B timing).
    pub simd: bool,
    /// Pressure solve settings.
    pub pressure: PressureParams,
    /// Water-type forces (used when `kind` is water).
    pub water: WaterParams,
    /// Gas-type forces (used when `kind` is gas).
    pub gas: GasParams,
}

impl Default for SimParams {
    fn default() -> Self {
        Self::water()
    }
}

impl SimParams {
    /// Default water simulation: 64x32x8, closed box, gravity.
    pub fn water() -> Self {
        Self {
            kind: SimKind::Water,
            dims: [64, 32, 8],
            cell_size: 1.0 / 32.0,
            centre: [1.0, 0.5, 0.125],
            boundary: Boundary::Closed,
            flip_blend: 0.95,
            cfl: 1.0,
            max_substeps: 8,
            max_speed: 50.0,
            max_particles: 16384,
            particles_per_cell: 8.0,
            extrapolation_layers: 2,
            volume_correction: 1.0,
            volume_correction_threshold: 1.3,
            simd: true,
            pressure: PressureParams::default(),
            water: WaterParams::default(),
            gas: GasParams::default(),
        }
    }

    /// Default gas simulation: 64x32x8, open box, buoyancy and vorticity
    /// confinement.
    pub fn gas() -> Self {
        Self {
            kind: SimKind::Gas,
            boundary: Boundary::Open,
            ..Self::water()
        }
    }

    /// Checks every field; returns the first violation.
    pub fn validate(&self) -> Result<()> {
        for (a, &d) in self.dims.iter().enumerate() {
            if !(2..=4096).contains(&d) {
                return Err(FlipError::InvalidParameter {
                    name: "dims",
                    reason: format!("axis {a} must be in [2, 4096], got {d}"),
                });
            }
        }
        if self.dims.iter().product::<usize>() > (1 << 26) {
            return Err(FlipError::InvalidParameter {
                name: "dims",
                reason: "more than 2^26 cells".into(),
            });
        }
        check_positive("cell_size", self.cell_size)?;
        check_finite3("centre", self.centre)?;
        check_range("flip_blend", self.flip_blend, 0.0, 1.0)?;
        check_positive("cfl", self.cfl)?;
        if self.max_substeps == 0 {
            return Err(FlipError::InvalidParameter {
                name: "max_substeps",
                reason: "must be >= 1".into(),
            });
        }
        check_positive("max_speed", self.max_speed)?;
        // particle indices are 32-bit (cell starts, the sort's keys)
        if self.max_particles > 1 << 31 {
            return Err(FlipError::InvalidParameter {
                name: "max_particles",
                reason: format!("{} is more than 2^31", self.max_particles),
            });
        }
        check_range("particles_per_cell", self.particles_per_cell, 1e-6, 1e9)?;
        if self.extrapolation_layers > 16 {
            return Err(FlipError::InvalidParameter {
                name: "extrapolation_layers",
                reason: "must be <= 16".into(),
            });
        }
        check_range("volume_correction", self.volume_correction, 0.0, 10.0)?;
        check_range(
            "volume_correction_threshold",
            self.volume_correction_threshold,
            0.0,
            100.0,
        )?;
        self.pressure.validate()?;
        check_finite3("water.gravity", self.water.gravity)?;
        let g = &self.gas;
        check_finite3("gas.up", g.up)?;
        let n = (g.up[0] * g.up[0] + g.up[1] * g.up[1] + g.up[2] * g.up[2]).sqrt();
        if n < 1e-6 {
            return Err(FlipError::InvalidParameter {
                name: "gas.up",
                reason: "must be non-zero".into(),
            });
        }
        check_finite("gas.density_weight", g.density_weight)?;
        check_finite("gas.temperature_weight", g.temperature_weight)?;
        check_finite("gas.ambient_temperature", g.ambient_temperature)?;
        check_range("gas.cooling_rate", g.cooling_rate, 0.0, 1e6)?;
        check_range("gas.vorticity", g.vorticity, 0.0, 1e3)?;
        check_range("gas.fade_in", g.fade_in, 0.0, 1.0)?;
        check_range("gas.fade_out", g.fade_out, 0.0, 1.0)?;
        Ok(())
    }
}
