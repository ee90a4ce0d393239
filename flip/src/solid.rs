//! Collision from the voxel scene: a solid occupancy grid at simulation
//! resolution ("downsample world voxel grid for collision"), built either by
//! downsampling a finer coverage grid or by rasterising simple shapes.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{check_finite3, check_positive, check_range, FlipError, Result};
use crate::grid::GridFrame;

/// Solid occupancy at simulation resolution, x fastest.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SolidGrid {
    /// Cells per axis.
    pub dims: [usize; 3],
    /// `true` where the cell is solid.
    pub solid: Vec<bool>,
}

impl SolidGrid {
    /// All-empty grid.
    pub fn empty(dims: [usize; 3]) -> Self {
        Self {
            dims,
            solid: vec![false; dims.iter().product()],
        }
    }

    /// Wraps an occupancy array; its length must match `dims`.
    pub fn from_vec(dims: [usize; 3], solid: Vec<bool>) -> Result<Self> {
        let n: usize = dims.iter().product();
        if solid.len() != n {
            return Err(FlipError::LengthMismatch {
                name: "solid",
                expected: n,
                actual: solid.len(),
            });
        }
        Ok(Self { dims, solid })
    }

    /// Whether cell (i, j, k) is solid; out of range is `false`.
    pub fn get(&self, i: usize, j: usize, k: usize) -> bool {
        if i >= self.dims[0] || j >= self.dims[1] || k >= self.dims[2] {
            return false;
        }
        self.solid[i + self.dims[0] * (j + self.dims[1] * k)]
    }

    /// Sets cell (i, j, k); out of range is ignored.
    pub fn set(&mut self, i: usize, j: usize, k: usize, v: bool) {
        if i < self.dims[0] && j < self.dims[1] && k < self.dims[2] {
            self.solid[i + self.dims[0] * (j + self.dims[1] * k)] = v;
        }
    }

    /// Number of solid cells.
    pub fn count(&self) -> usize {
        self.solid.iter().filter(|&&s| s).count()
    }
}

/// Downsamples a fine coverage grid (values in [0, 1], x fastest, e.g. the
/// world voxel grid) to `coarse_dims`: a coarse cell is solid when the mean
/// coverage of its fine cells is at least `threshold`. Each fine dimension
/// must be a whole multiple of the coarse one.
pub fn downsample_coverage(
    coverage: &[f32],
    fine_dims: [usize; 3],
    coarse_dims: [usize; 3],
    threshold: f32,
) -> Result<SolidGrid> {
    check_range("threshold", threshold, 0.0, 1.0)?;
    let n: usize = fine_dims.iter().product();
    if coverage.len() != n {
        return Err(FlipError::LengthMismatch {
            name: "coverage",
            expected: n,
            actual: coverage.len(),
        });
    }
    let mut f = [0usize; 3];
    for a in 0..3 {
        if coarse_dims[a] == 0 || fine_dims[a] % coarse_dims[a] != 0 {
            return Err(FlipError::Dimensions(format!(
                "fine dims {fine_dims:?} are not whole multiples of coarse dims {coarse_dims:?}"
            )));
        }
        f[a] = fine_dims[a] / coarse_dims[a];
    }
    if let Some(bad) = coverage.iter().find(|v| !v.is_finite()) {
        return Err(FlipError::InvalidParameter {
            name: "coverage",
            reason: format!("values must be finite, found {bad}"),
        });
    }
    let inv = 1.0 / (f[0] * f[1] * f[2]) as f64;
    let cd = coarse_dims;
    let solid: Vec<bool> = (0..cd.iter().product::<usize>())
        .into_par_iter()
        .map(|c| {
            let i = c % cd[0];
            let j = (c / cd[0]) % cd[1];
            let k = c / (cd[0] * cd[1]);
            let mut s = 0.0f64;
            for kk in k * f[2]..(k + 1) * f[2] {
                for jj in j * f[1]..(j + 1) * f[1] {
                    let row = fine_dims[0] * (jj + fine_dims[1] * kk);
                    for ii in i * f[0]..(i + 1) * f[0] {
                        s += coverage[row + ii].clamp(0.0, 1.0) as f64;
                    }
                }
            }
            s * inv >= threshold as f64
        })
        .collect();
    Ok(SolidGrid {
        dims: coarse_dims,
        solid,
    })
}

/// An axis-aligned box in world space.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AaBox {
    /// Lower corner.
    pub min: [f32; 3],
    /// Upper corner.
    pub max: [f32; 3],
}

/// A sphere in world space.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sphere {
    /// Centre.
    pub centre: [f32; 3],
    /// Radius (> 0).
    pub radius: f32,
}

/// A solid shape.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SolidShape {
    /// Axis-aligned box.
    Box(AaBox),
    /// Sphere.
    Sphere(Sphere),
}

impl SolidShape {
    fn contains(&self, p: [f32; 3]) -> bool {
        match self {
            SolidShape::Box(b) => (0..3).all(|a| p[a] >= b.min[a] && p[a] < b.max[a]),
            SolidShape::Sphere(s) => {
                let d = crate::util::sub(p, s.centre);
                d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < s.radius * s.radius
            }
        }
    }

    fn validate(&self) -> Result<()> {
        match self {
            SolidShape::Box(b) => {
                check_finite3("box.min", b.min)?;
                check_finite3("box.max", b.max)?;
                if (0..3).any(|a| b.max[a] <= b.min[a]) {
                    return Err(FlipError::InvalidParameter {
                        name: "box",
                        reason: format!("max {:?} must exceed min {:?}", b.max, b.min),
                    });
                }
                Ok(())
            }
            SolidShape::Sphere(s) => {
                check_finite3("sphere.centre", s.centre)?;
                check_positive("sphere.radius", s.radius)
            }
        }
    }
}

/// Solid geometry in world space, rasterised onto the moving grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SolidScene {
    /// The shapes (union).
    pub shapes: Vec<SolidShape>,
    /// Supersamples per cell axis used to estimate coverage. Default 4.
    pub samples_per_axis: usize,
    /// Coverage at or above which a cell is solid. Default 0.5.
    pub threshold: f32,
}

impl Default for SolidScene {
    fn default() -> Self {
        Self::new()
    }
}

impl SolidScene {
    /// Empty scene with 4 samples per axis and threshold 0.5.
    pub fn new() -> Self {
        Self {
            shapes: Vec::new(),
            samples_per_axis: 4,
            threshold: 0.5,
        }
    }

    /// Adds a box (builder style).
    pub fn with_box(mut self, min: [f32; 3], max: [f32; 3]) -> Self {
        self.shapes.push(SolidShape::Box(AaBox { min, max }));
        self
    }

    /// Adds a sphere (builder style).
    pub fn with_sphere(mut self, centre: [f32; 3], radius: f32) -> Self {
        self.shapes
            .push(SolidShape::Sphere(Sphere { centre, radius }));
        self
    }

    /// Checks every shape and the sampling settings.
    pub fn validate(&self) -> Result<()> {
        if !(1..=16).contains(&self.samples_per_axis) {
            return Err(FlipError::InvalidParameter {
                name: "samples_per_axis",
                reason: format!("must be in [1, 16], got {}", self.samples_per_axis),
            });
        }
        check_range("threshold", self.threshold, 0.0, 1.0)?;
        self.shapes.iter().try_for_each(|s| s.validate())
    }

    /// Rasterises the scene on the CPU: builds a fine coverage grid with
    /// `samples_per_axis` samples per cell axis and downsamples it with
    /// [`downsample_coverage`].
    pub fn rasterize(&self, frame: &GridFrame) -> Result<SolidGrid> {
        self.validate()?;
        let s = self.samples_per_axis;
        let fd = [frame.dims[0] * s, frame.dims[1] * s, frame.dims[2] * s];
        let o = frame.origin();
        let fh = frame.cell_size / s as f32;
        let shapes = &self.shapes;
        let cov: Vec<f32> = (0..fd.iter().product::<usize>())
            .into_par_iter()
            .map(|c| {
                let i = c % fd[0];
                let j = (c / fd[0]) % fd[1];
                let k = c / (fd[0] * fd[1]);
                let p = [
                    o[0] + (i as f32 + 0.5) * fh,
                    o[1] + (j as f32 + 0.5) * fh,
                    o[2] + (k as f32 + 0.5) * fh,
                ];
                if shapes.iter().any(|sh| sh.contains(p)) {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        downsample_coverage(&cov, fd, frame.dims, self.threshold)
    }
}
