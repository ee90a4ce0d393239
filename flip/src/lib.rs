//! # voxlight-flip: LBP2's FLIP particle-grid fluid on the CPU
//!
//! LittleBigPlanet 2 ran its fluids as a FLIP integrator (Bridson's book),
//! coded as 47 small SPU job kernels streaming over particles and a
//! low-resolution 64x32x8 grid with 16384 particles (SIGGRAPH 2011,
//! "Voxels in LBP2", slides "Particles & Fluids" to "Gas cloud particles").
//! This crate keeps that shape: particles are structure-of-arrays streams,
//! and each step is a fixed sequence of data-parallel stage functions
//! (rayon), named after the talk's kernels:
//!
//! | stage | module | the talk's kernels |
//! |---|---|---|
//! | spawn, age, cool | [`emit`], `sim` | `flip_spawn`, `flip_generate(_vel)`, `flip_alive` |
//! | keys, removal, counting sort | `sort` | `flip_keys`, `flip_sort`, `flip_order` |
//! | markers, boundary | `sim` (`Sim::mark`), [`grid`] | `flip_splat_fluid_markers`, `flip_apply_boundary_*` |
//! | particle to grid | `transfer` | `flip_barify`, `flip_accumulate`, `flip_average` |
//! | forces | [`forces`] | `flip_add_gravity`, `flip_vorticity(_force)` |
//! | pressure | [`pressure`] | `flip_form_poisson`, `flip_form_preconditioner`, `flip_apply_preconditioner1/2`, `flip_apply_poisson`, `flip_dot`, `flip_add_gradient` |
//! | grid to particle | `transfer` | `flip_save_velocities`, `flip_get_velocity_update`, `flip_trilerp_velocities`, `flip_update_from_grid` |
//! | advection | `advect` | `flip_move_particles_in_grid1/2` (RK2) |
//!
//! Design points:
//! * The particle-to-grid transfer has no atomics: particles are sorted by
//!   cell, so each cell layer's particles are a contiguous run, and blocks
//!   of two layers add their trilinear weights straight into the output
//!   sums in two phases (even blocks, then odd), because blocks two apart
//!   reach disjoint sample layers. Every reduction uses a fixed partition,
//!   so results are bit-identical for any thread count.
//! * The grid works in grid units (cells, cells/s); particles live in world
//!   space. World forces are divided by the cell size each step, which is
//!   what keeps gravity constant when the camera-tracking grid zooms.
//! * Pressure: matrix-free PCG with MIC(0) (tau 0.97, sigma 0.25), warm
//!   started, over a compact list of fluid cells, free surface at zero
//!   pressure. The matrix and its MIC(0) factors ([`PcgSetup`]) depend on
//!   the cell markers only and are formed alongside the transfer.
//! * The per-particle stencil work (the particle-to-grid scatter, the
//!   grid-to-particle update and the advection's midpoint sample) and the
//!   Poisson matrix-vector product have AVX2 versions (`simd`), chosen at
//!   run time where the CPU has AVX2. They do the same IEEE operations in
//!   the same order as the scalar code, so results are bit-identical
//!   either way; [`SimParams::simd`] turns them off for A/B timing.
//! * Collision comes from a solid occupancy grid: downsampled from a finer
//!   coverage grid ([`downsample_coverage`]) or rasterised on the CPU from
//!   boxes, spheres and thick triangle surfaces ([`SolidScene`]).
//!
//! Entry points: [`Sim`] (with [`SimParams`]), ready-made scenes in
//! [`scenes`], [`plot_particles`], [`front_position`] and [`bench_report`].

#![warn(missing_docs)]
// index loops over the three axes of parallel arrays read clearer here
#![allow(clippy::needless_range_loop)]

mod advect;
pub mod bench;
pub mod emit;
pub mod error;
pub mod forces;
pub mod grid;
pub mod params;
pub mod particles;
pub mod plot;
pub mod pressure;
pub mod scenes;
mod sim;
mod simd;
pub mod solid;
mod sort;
mod transfer;
pub mod util;

pub use bench::{bench_report, BenchCase, BenchConfig, BenchReport};
pub use emit::{fill_box_lattice, Emitter, EmitterShape};
pub use error::{FlipError, Result};
pub use forces::world_to_grid_accel;
pub use grid::{CellType, GridFrame, MacGrid};
pub use params::{
    Boundary, GasParams, Preconditioner, PressureParams, SimKind, SimParams, WaterParams,
};
pub use particles::{fade_alpha, Particle, Particles};
pub use plot::plot_particles;
pub use pressure::{PcgSetup, PoissonSystem, SolveStats};
pub use sim::{front_position, front_position_quantile, Sim, StageTimings, StepStats};
pub use solid::{
    downsample_coverage, AaBox, SolidGrid, SolidScene, SolidShape, Sphere, ThickSurface,
};
pub use sort::Removed;
