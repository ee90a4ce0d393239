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
    let n = fine_dims
        .iter()
        .try_fold(1usize, |a, &b| a.checked_mul(b))
        .ok_or_else(|| FlipError::Dimensions(format!("fine dims {fine_dims:?} overflow")))?;
    if coverage.len() != n {
        return Err(FlipError::LengthMismatch {
            name: "coverage",
            expected: n,
            actual: coverage.len(),
        });
    }
    let mut f = [0usize; 3];
    for a in 0..3 {
        if coarse_dims[a] == 0 || !fine_dims[a].is_multiple_of(coarse_dims[a]) {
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

/// Triangles made solid the way the voxelizer fills the world voxel grid:
/// from each front-facing surface (geometric normal towards +z, the camera
/// side) back to `thickness` behind it along -z; for an `open` surface (a
/// single-sided quad) a back-facing one fills `thickness` towards +z, behind
/// it as well.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThickSurface {
    /// World-space triangles, counter-clockwise seen from outside.
    pub triangles: Vec<[[f32; 3]; 3]>,
    /// Depth filled behind each surface that fills (> 0).
    pub thickness: f32,
    /// An open, single-sided surface: its back-facing triangles fill too.
    #[serde(default)]
    pub open: bool,
}

impl ThickSurface {
    /// The triangles that fill, as (xy edge functions, plane) for the column
    /// fill: the front-facing ones, and for an open surface the back-facing
    /// ones too; `None` for the rest and for edge-on triangles.
    fn filling(&self, t: &[[f32; 3]; 3]) -> Option<FrontTriangle> {
        let [a, b, c] = *t;
        // twice the signed xy area; > 0 for a normal towards +z
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        if area > 0.0 {
            Some(FrontTriangle {
                v: *t,
                area,
                back: false,
            })
        } else if self.open && area < 0.0 {
            // wound the other way round, so the edge functions hold inside
            Some(FrontTriangle {
                v: [a, c, b],
                area: -area,
                back: true,
            })
        } else {
            None
        }
    }
}

struct FrontTriangle {
    v: [[f32; 3]; 3],
    area: f32,
    /// A back-facing triangle of an open surface: it fills towards +z.
    back: bool,
}

impl FrontTriangle {
    /// The z interval a surface at depth `z` fills with `thickness`.
    #[inline]
    fn interval(&self, z: f32, thickness: f32) -> (f32, f32) {
        if self.back {
            (z, z + thickness)
        } else {
            (z - thickness, z)
        }
    }

    /// Depth of the surface above (x, y), when the point projects inside.
    #[inline]
    fn depth_at(&self, x: f32, y: f32) -> Option<f32> {
        let [a, b, c] = self.v;
        let edge =
            |p: [f32; 3], q: [f32; 3]| (q[0] - p[0]) * (y - p[1]) - (x - p[0]) * (q[1] - p[1]);
        let (w0, w1, w2) = (edge(b, c), edge(c, a), edge(a, b));
        if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
            return None;
        }
        Some((w0 * a[2] + w1 * b[2] + w2 * c[2]) / self.area)
    }
}

/// A solid shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SolidShape {
    /// Axis-aligned box.
    Box(AaBox),
    /// Sphere.
    Sphere(Sphere),
    /// Scene geometry, filled like the voxelizer does.
    Surface(ThickSurface),
}

impl SolidShape {
    fn contains(&self, p: [f32; 3]) -> bool {
        match self {
            SolidShape::Box(b) => (0..3).all(|a| p[a] >= b.min[a] && p[a] < b.max[a]),
            SolidShape::Sphere(s) => {
                let d = crate::util::sub(p, s.centre);
                d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < s.radius * s.radius
            }
            SolidShape::Surface(t) => t.triangles.iter().any(|tri| {
                t.filling(tri).is_some_and(|f| {
                    f.depth_at(p[0], p[1]).is_some_and(|z| {
                        let (lo, hi) = f.interval(z, t.thickness);
                        p[2] >= lo && p[2] <= hi
                    })
                })
            }),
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
            SolidShape::Surface(t) => {
                check_positive("surface.thickness", t.thickness)?;
                for (i, tri) in t.triangles.iter().enumerate() {
                    for v in tri {
                        if !v.iter().all(|x| x.is_finite()) {
                            return Err(FlipError::InvalidParameter {
                                name: "surface.triangles",
                                reason: format!("triangle {i} has a non-finite vertex {v:?}"),
                            });
                        }
                    }
                }
                Ok(())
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

    /// Adds scene geometry filled like the voxelizer (builder style).
    pub fn with_surface(mut self, surface: ThickSurface) -> Self {
        self.shapes.push(SolidShape::Surface(surface));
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
    /// `samples_per_axis` samples per cell axis (box and sphere by point
    /// sampling, surfaces by filling the sample columns under each
    /// front-facing triangle) and downsamples it with
    /// [`downsample_coverage`].
    pub fn rasterize(&self, frame: &GridFrame) -> Result<SolidGrid> {
        self.validate()?;
        let s = self.samples_per_axis;
        // the fine coverage grid: at most 2^28 samples (1 GiB of f32)
        let fine = frame
            .dims
            .iter()
            .try_fold(1usize, |n, &d| n.checked_mul(d))
            .and_then(|n| n.checked_mul(s * s * s))
            .filter(|&n| n <= 1 << 28);
        if fine.is_none() {
            return Err(FlipError::InvalidParameter {
                name: "samples_per_axis",
                reason: format!(
                    "{s} samples per axis over {:?} cells is more than 2^28 samples; use fewer",
                    frame.dims
                ),
            });
        }
        let fd = [frame.dims[0] * s, frame.dims[1] * s, frame.dims[2] * s];
        let o = frame.origin();
        let fh = frame.cell_size / s as f32;
        let analytic: Vec<&SolidShape> = self
            .shapes
            .iter()
            .filter(|sh| !matches!(sh, SolidShape::Surface(_)))
            .collect();
        let centre = |i: usize, a: usize| o[a] + (i as f32 + 0.5) * fh;
        let mut cov: Vec<f32> = (0..fd.iter().product::<usize>())
            .into_par_iter()
            .map(|c| {
                let p = [
                    centre(c % fd[0], 0),
                    centre((c / fd[0]) % fd[1], 1),
                    centre(c / (fd[0] * fd[1]), 2),
                ];
                if analytic.iter().any(|sh| sh.contains(p)) {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        // surfaces: per front-facing triangle, fill the sample columns it
        // covers from the surface down to `thickness` behind it
        for sh in &self.shapes {
            let SolidShape::Surface(t) = sh else {
                continue;
            };
            for f in t.triangles.iter().filter_map(|tri| t.filling(tri)) {
                let lo = |a: usize| f.v.iter().map(|v| v[a]).fold(f32::INFINITY, f32::min);
                let hi = |a: usize| f.v.iter().map(|v| v[a]).fold(f32::NEG_INFINITY, f32::max);
                // sample index range whose centres can lie in [lo, hi]
                let range = |a: usize, l: f32, h: f32| {
                    let first = ((l - o[a]) / fh - 0.5).ceil().max(0.0) as usize;
                    let last =
                        (((h - o[a]) / fh - 0.5).floor() + 1.0).clamp(0.0, fd[a] as f32) as usize;
                    first..last.max(first)
                };
                for j in range(1, lo(1), hi(1)) {
                    for i in range(0, lo(0), hi(0)) {
                        let Some(z) = f.depth_at(centre(i, 0), centre(j, 1)) else {
                            continue;
                        };
                        let (zlo, zhi) = f.interval(z, t.thickness);
                        for k in range(2, zlo, zhi) {
                            cov[i + fd[0] * (j + fd[1] * k)] = 1.0;
                        }
                    }
                }
            }
        }
        downsample_coverage(&cov, fd, frame.dims, self.threshold)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed box as 12 counter-clockwise triangles.
    fn box_triangles(min: [f32; 3], max: [f32; 3]) -> Vec<[[f32; 3]; 3]> {
        let c = |i: usize| {
            [
                if i & 1 == 0 { min[0] } else { max[0] },
                if i & 2 == 0 { min[1] } else { max[1] },
                if i & 4 == 0 { min[2] } else { max[2] },
            ]
        };
        // faces as corner quads, counter-clockwise from outside
        let quads = [
            [0, 2, 3, 1], // -z
            [4, 5, 7, 6], // +z
            [0, 1, 5, 4], // -y
            [2, 6, 7, 3], // +y
            [0, 4, 6, 2], // -x
            [1, 3, 7, 5], // +x
        ];
        quads
            .iter()
            .flat_map(|q| [[c(q[0]), c(q[1]), c(q[2])], [c(q[0]), c(q[2]), c(q[3])]])
            .collect()
    }

    #[test]
    fn surface_column_fill_matches_point_test_and_the_analytic_box() {
        let frame = GridFrame {
            dims: [24, 20, 12],
            cell_size: 0.1,
            origin_cell: [-12, -10, -6],
        };
        let (min, max) = ([-0.73, -0.41, -0.32], [0.52, 0.66, 0.27]);
        // a tilted triangle pair above the box, thickness 0.25
        let tilted = vec![
            [[-1.0, 0.7, 0.1], [1.0, 0.7, 0.3], [1.0, 0.95, 0.5]],
            [[-1.0, 0.7, 0.1], [1.0, 0.95, 0.5], [-1.0, 0.95, 0.3]],
        ];
        let surf = ThickSurface {
            triangles: box_triangles(min, max),
            thickness: max[2] - min[2],
            open: false,
        };
        let tilt = ThickSurface {
            triangles: tilted,
            thickness: 0.25,
            open: false,
        };
        let scene = SolidScene {
            shapes: vec![
                SolidShape::Surface(surf.clone()),
                SolidShape::Surface(tilt.clone()),
            ],
            samples_per_axis: 1,
            threshold: 0.5,
        };
        let grid = scene.rasterize(&frame).unwrap();
        let shapes = [SolidShape::Surface(surf), SolidShape::Surface(tilt)];
        let analytic = SolidShape::Box(AaBox { min, max });
        let d = frame.dims;
        let (mut solid, mut box_cells) = (0, 0);
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let p = frame.to_world([i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5]);
                    let want = shapes.iter().any(|s| s.contains(p));
                    assert_eq!(grid.get(i, j, k), want, "cell ({i}, {j}, {k}) at {p:?}");
                    solid += want as usize;
                    if analytic.contains(p) {
                        box_cells += 1;
                        assert!(want, "box cell ({i}, {j}, {k}) not filled");
                    }
                }
            }
        }
        println!("{solid} solid cells, {box_cells} of them in the box");
        assert!(box_cells > 100 && solid > box_cells);

        // the box's surface alone, as thick as the box is deep, fills
        // exactly the cells whose centres the box holds (both ways)
        let only_box = SolidScene {
            shapes: vec![shapes[0].clone()],
            ..scene
        };
        let grid = only_box.rasterize(&frame).unwrap();
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..d[0] {
                    let p = frame.to_world([i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5]);
                    assert_eq!(
                        grid.get(i, j, k),
                        analytic.contains(p),
                        "box surface, cell ({i}, {j}, {k}) at {p:?}"
                    );
                }
            }
        }
        assert_eq!(grid.count(), box_cells);
    }

    #[test]
    fn an_open_surface_fills_behind_either_side_a_closed_one_only_its_front() {
        // a quad in the plane z = 0 facing -z (wound clockwise seen from +z)
        let quad = vec![
            [[-0.5, -0.5, 0.0], [-0.5, 0.5, 0.0], [0.5, 0.5, 0.0]],
            [[-0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [0.5, -0.5, 0.0]],
        ];
        let frame = GridFrame::centred([8, 8, 8], 0.25, [0.0; 3]);
        let solid = |open: bool| {
            SolidScene {
                samples_per_axis: 2,
                ..SolidScene::new().with_surface(ThickSurface {
                    triangles: quad.clone(),
                    thickness: 0.5,
                    open,
                })
            }
            .rasterize(&frame)
            .unwrap()
        };
        // closed, the back-facing quad fills nothing; open, it fills the half cell
        // layers [0, 0.5] in z in front of it (cells 4 and 5 of 8 at 0.25)
        assert_eq!(solid(false).count(), 0);
        let open = solid(true);
        assert_eq!(open.count(), 4 * 4 * 2);
        assert!(open.get(3, 3, 4) && open.get(3, 3, 5) && !open.get(3, 3, 3) && !open.get(3, 3, 6));
        let point = SolidShape::Surface(ThickSurface {
            triangles: quad.clone(),
            thickness: 0.5,
            open: true,
        });
        assert!(point.contains([0.1, 0.1, 0.3]) && !point.contains([0.1, 0.1, -0.1]));
    }

    #[test]
    fn surface_with_bad_thickness_or_vertex_is_a_typed_error() {
        let mut t = ThickSurface {
            triangles: vec![[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]],
            thickness: 0.0,
            open: false,
        };
        let frame = GridFrame::centred([8, 8, 8], 0.25, [0.0; 3]);
        let err = SolidScene::new()
            .with_surface(t.clone())
            .rasterize(&frame)
            .unwrap_err();
        assert!(err.to_string().contains("surface.thickness"), "{err}");
        t.thickness = 1.0;
        t.triangles[0][1][2] = f32::NAN;
        let err = SolidScene::new()
            .with_surface(t)
            .rasterize(&frame)
            .unwrap_err();
        assert!(err.to_string().contains("surface.triangles"), "{err}");
    }
}
