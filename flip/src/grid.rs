//! Staggered MAC grid, its placement in the world, cell markers, face
//! masks and velocity extrapolation (the talk's `zero`, `apply_boundary_markers`
//! and `apply_boundary_velocity`).
//!
//! All grid quantities are in *grid units*: positions in cells, velocities
//! in cells per second. Particles live in world space; the conversion is
//! done by [`GridFrame`].

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Placement of the fixed-resolution grid in the world.
///
/// The grid origin is always a whole multiple of the cell size, so that
/// scrolling by whole cells keeps cells aligned with the world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridFrame {
    /// Cells per axis.
    pub dims: [usize; 3],
    /// World size of one cell.
    pub cell_size: f32,
    /// World cell index of the grid's (0,0,0) cell.
    pub origin_cell: [i64; 3],
}

impl GridFrame {
    /// Frame with `dims` cells of `cell_size`, centred (to the nearest
    /// whole cell) on `centre`.
    pub fn centred(dims: [usize; 3], cell_size: f32, centre: [f32; 3]) -> Self {
        let mut origin_cell = [0i64; 3];
        for a in 0..3 {
            let c = (centre[a] as f64 / cell_size as f64 - dims[a] as f64 * 0.5).round();
            origin_cell[a] = c as i64;
        }
        Self {
            dims,
            cell_size,
            origin_cell,
        }
    }

    /// World position of the grid's lower corner.
    pub fn origin(&self) -> [f32; 3] {
        let h = self.cell_size as f64;
        [
            (self.origin_cell[0] as f64 * h) as f32,
            (self.origin_cell[1] as f64 * h) as f32,
            (self.origin_cell[2] as f64 * h) as f32,
        ]
    }

    /// World position of the grid's upper corner.
    pub fn max_corner(&self) -> [f32; 3] {
        let h = self.cell_size as f64;
        let mut m = [0f32; 3];
        for (a, v) in m.iter_mut().enumerate() {
            *v = ((self.origin_cell[a] + self.dims[a] as i64) as f64 * h) as f32;
        }
        m
    }

    /// World centre of the grid box.
    pub fn centre(&self) -> [f32; 3] {
        let h = self.cell_size as f64;
        let mut m = [0f32; 3];
        for (a, v) in m.iter_mut().enumerate() {
            *v = ((self.origin_cell[a] as f64 + self.dims[a] as f64 * 0.5) * h) as f32;
        }
        m
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// World to grid coordinates (cells).
    #[inline]
    pub fn to_grid(&self, p: [f32; 3]) -> [f32; 3] {
        let o = self.origin();
        let ih = 1.0 / self.cell_size;
        [(p[0] - o[0]) * ih, (p[1] - o[1]) * ih, (p[2] - o[2]) * ih]
    }

    /// Grid coordinates (cells) to world.
    #[inline]
    pub fn to_world(&self, g: [f32; 3]) -> [f32; 3] {
        let o = self.origin();
        let h = self.cell_size;
        [o[0] + g[0] * h, o[1] + g[1] * h, o[2] + g[2] * h]
    }
}

/// Marker of one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum CellType {
    /// No fluid: zero pressure (free surface).
    Air = 0,
    /// Unknown pressure, solved for.
    Fluid = 1,
    /// Collision: zero normal velocity on its faces.
    Solid = 2,
}

/// Linear cell index, x fastest.
#[inline]
pub(crate) fn cell_index(dims: [usize; 3], i: usize, j: usize, k: usize) -> usize {
    i + dims[0] * (j + dims[1] * k)
}

/// Face-grid dimensions of velocity component `c` (0 = u, 1 = v, 2 = w).
#[inline]
pub(crate) fn face_dims(dims: [usize; 3], c: usize) -> [usize; 3] {
    let mut d = dims;
    d[c] += 1;
    d
}

/// Velocities on the staggered grid (cells/s). `u[c]` holds component `c`
/// at the centres of the faces normal to axis `c`, x fastest.
#[derive(Debug, Clone, PartialEq)]
pub struct MacGrid {
    /// Cells per axis.
    pub dims: [usize; 3],
    /// The three face arrays.
    pub u: [Vec<f64>; 3],
}

impl MacGrid {
    /// Zero velocities (`zero` stage).
    pub fn new(dims: [usize; 3]) -> Self {
        let mk = |c| vec![0.0; face_dims(dims, c).iter().product()];
        Self {
            dims,
            u: [mk(0), mk(1), mk(2)],
        }
    }

    /// Trilinear sample of component `c` (0 = u, 1 = v, 2 = w) at grid
    /// position `p` (cells); outside the grid the nearest face values are
    /// used. Returns 0 for `c > 2`.
    ///
    /// # Panics
    /// If an axis has fewer than 2 cells (the trilinear stencils need two
    /// cell centres per axis; [`crate::SimParams::validate`] refuses such
    /// dims with a typed error). The same holds for [`MacGrid::velocity`].
    #[inline]
    pub fn sample(&self, c: usize, p: [f32; 3]) -> f64 {
        if c > 2 {
            return 0.0;
        }
        sample_component(&self.u[c], self.dims, c, p)
    }

    /// Trilinear sample of the full velocity at `p` (cells).
    #[inline]
    pub fn velocity(&self, p: [f32; 3]) -> [f64; 3] {
        Stencil::new(&StencilShape::new(self.dims), p).velocity(self)
    }

    /// Max |component| over all faces.
    pub fn max_abs(&self) -> f64 {
        self.u
            .iter()
            .map(|a| crate::util::max_abs(a))
            .fold(0.0, f64::max)
    }

    /// Net outflow (divergence, 1/s: cells/s per cell, the same at any zoom) of
    /// cell (i, j, k); 0 outside.
    #[inline]
    pub fn divergence(&self, i: usize, j: usize, k: usize) -> f64 {
        let d = self.dims;
        if i >= d[0] || j >= d[1] || k >= d[2] {
            return 0.0;
        }
        let u = &self.u[0][i + (d[0] + 1) * (j + d[1] * k)..];
        let v0 = i + d[0] * (j + (d[1] + 1) * k);
        let w0 = i + d[0] * (j + d[1] * k);
        (u[1] - u[0])
            + (self.u[1][v0 + d[0]] - self.u[1][v0])
            + (self.u[2][w0 + d[0] * d[1]] - self.u[2][w0])
    }
}

/// `floor` without a libm call (the baseline x86-64 target has no SSE4.1
/// rounding instruction). Exact for |x| < 2^31.
#[inline(always)]
pub(crate) fn ffloor(x: f32) -> f32 {
    let i = x as i32 as f32;
    if i > x {
        i - 1.0
    } else {
        i
    }
}

/// What [`Stencil::new`] needs of a grid shape, computed once per pass:
/// per axis the clamp limits of face and centre coordinates (as `f32` and
/// as the last lower sample index) and per component the face-array
/// strides.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StencilShape {
    /// Face coordinates clamp to `[0, dims]` (so this is `dims` as `f32`),
    /// centre coordinates (shifted by -0.5) to `[0, dims - 1]`.
    pub(crate) face_max: [f32; 3],
    pub(crate) cent_max: [f32; 3],
    /// Last lower sample: `dims - 1` for faces (the last cell), `dims - 2`
    /// for centres.
    pub(crate) face_last: [i32; 3],
    pub(crate) cent_last: [i32; 3],
    /// Row and layer strides of each component's face array.
    pub(crate) sy: [usize; 3],
    pub(crate) sz: [usize; 3],
}

impl StencilShape {
    /// The shape of a grid of `dims` cells (at least 2 per axis).
    pub(crate) fn new(dims: [usize; 3]) -> Self {
        assert!(
            dims.iter().all(|&d| d >= 2),
            "trilinear sampling needs at least 2 cells per axis, got {dims:?}"
        );
        let d = dims.map(|n| n as i32);
        let mut sy = [0; 3];
        let mut sz = [0; 3];
        for c in 0..3 {
            let fd = face_dims(dims, c);
            sy[c] = fd[0];
            sz[c] = fd[0] * fd[1];
        }
        Self {
            face_max: d.map(|n| n as f32),
            cent_max: d.map(|n| (n - 1) as f32),
            face_last: d.map(|n| n - 1),
            cent_last: d.map(|n| n - 2),
            sy,
            sz,
        }
    }
}

/// Index and fraction of coordinate `x` on an axis of samples at integer
/// positions `0..=last + 1` (clamped to the end samples; `max` is
/// `last + 1`).
#[inline(always)]
pub(crate) fn axis_weights(x: f32, max: f32, last: i32) -> (usize, f64) {
    let xf = x.clamp(0.0, max);
    let i0 = (xf as i32).min(last);
    (i0 as usize, (xf - i0 as f32) as f64)
}

/// Precomputed trilinear stencils of the three components at one point,
/// reusable for several face arrays of the same grid shape.
#[derive(Clone, Copy)]
pub(crate) struct Stencil<'a> {
    shape: &'a StencilShape,
    base: [usize; 3],
    t: [[f64; 3]; 3],
}

impl<'a> Stencil<'a> {
    /// Stencils at grid position `p` (cells) for a grid of `shape`.
    #[inline(always)]
    pub(crate) fn new(shape: &'a StencilShape, p: [f32; 3]) -> Self {
        // per axis: (index, frac) at face offset 0 and at centre offset 0.5
        let mut face = [(0usize, 0f64); 3];
        let mut cent = [(0usize, 0f64); 3];
        for a in 0..3 {
            face[a] = axis_weights(p[a], shape.face_max[a], shape.face_last[a]);
            cent[a] = axis_weights(p[a] - 0.5, shape.cent_max[a], shape.cent_last[a]);
        }
        let mut st = Stencil {
            shape,
            base: [0; 3],
            t: [[0.0; 3]; 3],
        };
        for c in 0..3 {
            let pick = |a: usize| if a == c { face[a] } else { cent[a] };
            let (i, tx) = pick(0);
            let (j, ty) = pick(1);
            let (k, tz) = pick(2);
            st.base[c] = i + shape.sy[c] * j + shape.sz[c] * k;
            st.t[c] = [tx, ty, tz];
        }
        st
    }

    /// Interpolates component `c` from its face array `a`.
    #[inline(always)]
    pub(crate) fn apply(&self, c: usize, a: &[f64]) -> f64 {
        let b = self.base[c];
        let (sy, sz) = (self.shape.sy[c], self.shape.sz[c]);
        let [tx, ty, tz] = self.t[c];
        let pair = |o: usize| -> f64 {
            let r = &a[b + o..b + o + 2];
            r[0] + (r[1] - r[0]) * tx
        };
        let c00 = pair(0);
        let c10 = pair(sy);
        let c01 = pair(sz);
        let c11 = pair(sz + sy);
        let c0 = c00 + (c10 - c00) * ty;
        let c1 = c01 + (c11 - c01) * ty;
        c0 + (c1 - c0) * tz
    }

    /// Interpolates both halves of interleaved face pairs of component
    /// `c` (each half exactly as [`Stencil::apply`] would).
    #[inline(always)]
    pub(crate) fn apply_pair(&self, c: usize, a: &[[f64; 2]]) -> [f64; 2] {
        let b = self.base[c];
        let (sy, sz) = (self.shape.sy[c], self.shape.sz[c]);
        let [tx, ty, tz] = self.t[c];
        let w = &a[b..b + sz + sy + 2];
        let lerp =
            |p: [f64; 2], q: [f64; 2], t: f64| [p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t];
        let c00 = lerp(w[0], w[1], tx);
        let c10 = lerp(w[sy], w[sy + 1], tx);
        let c01 = lerp(w[sz], w[sz + 1], tx);
        let c11 = lerp(w[sz + sy], w[sz + sy + 1], tx);
        let c0 = lerp(c00, c10, ty);
        let c1 = lerp(c01, c11, ty);
        lerp(c0, c1, tz)
    }

    /// Full velocity from a grid.
    #[inline(always)]
    pub(crate) fn velocity(&self, g: &MacGrid) -> [f64; 3] {
        [
            self.apply(0, &g.u[0]),
            self.apply(1, &g.u[1]),
            self.apply(2, &g.u[2]),
        ]
    }
}

#[inline]
pub(crate) fn sample_component(a: &[f64], dims: [usize; 3], c: usize, p: [f32; 3]) -> f64 {
    Stencil::new(&StencilShape::new(dims), p).apply(c, a)
}

/// A box of cells (`lo` inclusive, `hi` exclusive) outside which the
/// face stages do no work: everything there is zero velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Region {
    pub lo: [usize; 3],
    pub hi: [usize; 3],
}

impl Region {
    /// Bounding box of the fluid cells, grown by `margin` cells.
    pub(crate) fn around_fluid(dims: [usize; 3], cells: &[CellType], margin: usize) -> Self {
        let mut lo = dims;
        let mut hi = [0usize; 3];
        let mut any = false;
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                let row = &cells[dims[0] * (j + dims[1] * k)..dims[0] * (j + dims[1] * k + 1)];
                let first = row.iter().position(|&c| c == CellType::Fluid);
                if let Some(f) = first {
                    let last = row.iter().rposition(|&c| c == CellType::Fluid).unwrap_or(f);
                    any = true;
                    lo = [lo[0].min(f), lo[1].min(j), lo[2].min(k)];
                    hi = [hi[0].max(last + 1), hi[1].max(j + 1), hi[2].max(k + 1)];
                }
            }
        }
        if !any {
            return Self {
                lo: [0; 3],
                hi: [0; 3],
            };
        }
        for a in 0..3 {
            lo[a] = lo[a].saturating_sub(margin);
            hi[a] = (hi[a] + margin).min(dims[a]);
        }
        Self { lo, hi }
    }

    /// Face-index range along axis `a` of component `c`.
    #[inline]
    pub(crate) fn faces(&self, c: usize, a: usize) -> std::ops::Range<usize> {
        if self.hi[a] <= self.lo[a] {
            return 0..0;
        }
        self.lo[a]..self.hi[a] + (a == c) as usize
    }
}

/// Per-face classification derived from the cell markers.
pub(crate) const FACE_FREE: u8 = 0; // neither side fluid: extrapolated
pub(crate) const FACE_FLUID: u8 = 1; // a fluid side, no solid side: solved
pub(crate) const FACE_WALL: u8 = 2; // exactly one solid side: zero normal velocity

/// Face class from the markers of the cells below (`lo`) and above (`hi`)
/// the face: exactly one solid side is a wall, no solid side and a fluid
/// side is solved, anything else (air/air, solid/solid) is free. As
/// arithmetic on the marker values (air 0, fluid 1, solid 2) so that rows
/// of faces compile to vector code; `face_class_matches_the_rule` checks
/// it against the rule for all nine pairs.
#[inline(always)]
fn face_class(lo: u8, hi: u8) -> u8 {
    let any = lo | hi;
    // bit 1: one solid side; bit 0: fluid side and no solid side
    ((lo ^ hi) & 2) | (any & !(any >> 1) & 1)
}

/// Builds the face mask of component `c` from cell markers
/// (`apply_boundary_markers`) inside `region` (faces outside it stay
/// [`FACE_FREE`]). Outside the grid counts as solid for a closed boundary
/// and as air for an open one.
pub(crate) fn face_mask(
    dims: [usize; 3],
    cells: &[CellType],
    closed: bool,
    region: &Region,
    c: usize,
) -> Vec<u8> {
    let outside = if closed {
        CellType::Solid
    } else {
        CellType::Air
    } as u8;
    let fd = face_dims(dims, c);
    let mut m = vec![FACE_FREE; fd.iter().product()];
    let (ri, rj, rk) = (region.faces(c, 0), region.faces(c, 1), region.faces(c, 2));
    if ri.is_empty() || rj.is_empty() || rk.is_empty() {
        return m;
    }
    let nx = dims[0];
    // marker rows as bytes: `lo` and `hi` for y and z faces, `lo` padded
    // with the outside at both ends for x faces
    let mut lo = vec![outside; nx + 2];
    let mut hi = vec![outside; nx];
    let copy_row = |dst: &mut [u8], j: usize, k: usize| {
        let at = nx * (j + dims[1] * k);
        for (d, &t) in dst.iter_mut().zip(&cells[at..at + nx]) {
            *d = t as u8;
        }
    };
    for k in rk {
        for j in rj.clone() {
            let frow = fd[0] * (j + fd[1] * k);
            let out = &mut m[frow + ri.start..frow + ri.end];
            let (l, h): (&[u8], &[u8]) = if c == 0 {
                // face i lies between cells i - 1 and i: padded bytes i, i + 1
                copy_row(&mut lo[1..=nx], j, k);
                (&lo[ri.start..ri.end], &lo[ri.start + 1..ri.end + 1])
            } else {
                // faces between the rows below and above along y or z
                let pos = if c == 1 { j } else { k };
                let at = |p: usize| if c == 1 { (p, k) } else { (j, p) };
                if pos > 0 {
                    let (a, b) = at(pos - 1);
                    copy_row(&mut lo[..nx], a, b);
                } else {
                    lo[..nx].fill(outside);
                }
                if pos < dims[c] {
                    let (a, b) = at(pos);
                    copy_row(&mut hi, a, b);
                } else {
                    hi.fill(outside);
                }
                (&lo[ri.clone()], &hi[ri.clone()])
            };
            for ((o, &a), &b) in out.iter_mut().zip(l).zip(h) {
                *o = face_class(a, b);
            }
        }
    }
    m
}

/// One extrapolation layer: (face, neighbours from earlier layers, count).
type Layer = Vec<(u32, [u32; 6], u8)>;

/// Which faces velocity extrapolation fills, layer by layer, and from
/// which neighbours: computed once per substep from the face masks and
/// applied after the transfer and again after the projection.
pub(crate) struct ExtrapolationPlan {
    /// Per component, per layer: (face, neighbours from earlier layers).
    layers: [Vec<Layer>; 3],
    /// Per component: wall faces (zero normal velocity).
    walls: [Vec<u32>; 3],
    /// Per component: free faces (neither fluid nor wall).
    free: [Vec<u32>; 3],
}

impl ExtrapolationPlan {
    /// The face masks of the three components (see [`face_mask`]) and the
    /// extrapolation plan built from them: breadth-first layers (Jacobi
    /// order, deterministic) up to `layers` rings beyond the valid (fluid
    /// or wall) faces. One task per component.
    pub(crate) fn build(
        dims: [usize; 3],
        cells: &[CellType],
        closed: bool,
        layers: u32,
        region: &Region,
    ) -> ([Vec<u8>; 3], Self) {
        let mut plan = Self {
            layers: Default::default(),
            walls: Default::default(),
            free: Default::default(),
        };
        let per_comp: Vec<_> = (0..3)
            .into_par_iter()
            .map(|c| {
                let mask = face_mask(dims, cells, closed, region, c);
                let r = [region.faces(c, 0), region.faces(c, 1), region.faces(c, 2)];
                let p = Self::component(face_dims(dims, c), &mask, layers.min(250) as u8, r);
                (mask, p)
            })
            .collect();
        let mut masks: [Vec<u8>; 3] = Default::default();
        for (c, (m, (l, w, f))) in per_comp.into_iter().enumerate() {
            masks[c] = m;
            plan.layers[c] = l;
            plan.walls[c] = w;
            plan.free[c] = f;
        }
        (masks, plan)
    }

    /// Sets wall faces to zero normal velocity (`apply_boundary_velocity`).
    pub(crate) fn apply_walls(&self, grid: &mut MacGrid) {
        for c in 0..3 {
            let u = &mut grid.u[c];
            for &f in &self.walls[c] {
                u[f as usize] = 0.0;
            }
        }
    }

    #[allow(clippy::type_complexity)]
    fn component(
        fd: [usize; 3],
        mask: &[u8],
        layers: u8,
        r: [std::ops::Range<usize>; 3],
    ) -> (Vec<Layer>, Vec<u32>, Vec<u32>) {
        // reserved for every face of the region (untouched capacity costs
        // nothing), so the pushes below never reallocate
        let faces = r[0].len() * r[1].len() * r[2].len();
        let mut walls = Vec::with_capacity(faces);
        let mut free = Vec::with_capacity(faces);
        for k in r[2].clone() {
            for j in r[1].clone() {
                let row = fd[0] * (j + fd[1] * k);
                for i in r[0].clone() {
                    let f = row + i;
                    match mask[f] {
                        FACE_WALL => walls.push(f as u32),
                        FACE_FREE => free.push(f as u32),
                        _ => {}
                    }
                }
            }
        }
        if layers == 0 || r.iter().any(|x| x.is_empty()) {
            return (Vec::new(), walls, free);
        }
        // distances live on the region's faces plus a one-face border
        // (never valid, never filled: the region reaches `layers + 2` cells
        // beyond the fluid, so the front never gets there), which makes every
        // neighbour offset constant
        const NEVER: u8 = 253;
        const UNKNOWN: u8 = 255;
        let bd = [r[0].len() + 2, r[1].len() + 2, r[2].len() + 2];
        let (by, bz) = (bd[0], bd[0] * bd[1]);
        let (gy, gz) = (fd[0], fd[0] * fd[1]);
        // neighbour order -x, +x, -y, +y, -z, +z (box and grid offsets)
        let boff: [isize; 6] = [
            -1,
            1,
            -(by as isize),
            by as isize,
            -(bz as isize),
            bz as isize,
        ];
        let goff: [isize; 6] = [
            -1,
            1,
            -(gy as isize),
            gy as isize,
            -(gz as isize),
            gz as isize,
        ];
        let mut dist = vec![NEVER; bd[0] * bd[1] * bd[2]];
        for (bk, k) in r[2].clone().enumerate() {
            for (bj, j) in r[1].clone().enumerate() {
                let brow = 1 + by * (bj + 1) + bz * (bk + 1);
                let grow = r[0].start + gy * j + gz * k;
                let src = &mask[grow..grow + r[0].len()];
                for (d, &m) in dist[brow..brow + r[0].len()].iter_mut().zip(src) {
                    *d = if m == FACE_FREE { UNKNOWN } else { 0 };
                }
            }
        }
        let at = |b: usize, n: usize| (b as isize + boff[n]) as usize;
        // layer L: the unknown faces with a neighbour of distance < L, in
        // face order (Jacobi: distances are set after the whole layer), one
        // scan of the box per layer; a row's test is branch-free over
        // shifted slices, so it runs as vector byte minima
        let (rx, ry, rz) = (r[0].len(), r[1].len(), r[2].len());
        let mut hit = vec![0u8; rx];
        let mut out = Vec::new();
        let mut found_box = Vec::new();
        for layer in 1..=layers {
            let mut found: Layer = Vec::new();
            found_box.clear();
            for bk in 1..=rz {
                for bj in 1..=ry {
                    let b0 = 1 + by * bj + bz * bk;
                    let row = |o: isize| {
                        let s = (b0 as isize + o) as usize;
                        &dist[s..s + rx]
                    };
                    let (c, xm, xp) = (row(0), row(boff[0]), row(boff[1]));
                    let (ym, yp, zm, zp) = (row(boff[2]), row(boff[3]), row(boff[4]), row(boff[5]));
                    let mut any = 0u8;
                    let nbs = xm.iter().zip(xp).zip(ym).zip(yp).zip(zm).zip(zp);
                    for ((h, &c), (((((&a, &b), &d), &e), &f), &g)) in
                        hit.iter_mut().zip(c).zip(nbs)
                    {
                        let m = a.min(b).min(d).min(e).min(f).min(g);
                        *h = ((c == UNKNOWN) & (m < layer)) as u8;
                        any |= *h;
                    }
                    if any == 0 {
                        continue;
                    }
                    let g0 = r[0].start + gy * r[1].start + gz * r[2].start;
                    let grow = g0 + gy * (bj - 1) + gz * (bk - 1);
                    for (i, _) in hit.iter().enumerate().filter(|(_, &h)| h != 0) {
                        let (b, g) = (b0 + i, grow + i);
                        found.push((g as u32, [0u32; 6], 0u8));
                        let e = found.last_mut().expect("just pushed");
                        for n in 0..6 {
                            if dist[at(b, n)] < layer {
                                e.1[e.2 as usize] = (g as isize + goff[n]) as u32;
                                e.2 += 1;
                            }
                        }
                        found_box.push(b as u32);
                    }
                }
            }
            if found.is_empty() {
                break;
            }
            for &b in &found_box {
                dist[b as usize] = layer;
            }
            out.push(found);
        }
        (out, walls, free)
    }

    /// Zeroes every free face, then fills the planned layers with the mean
    /// of their already-known neighbours (one task per component).
    pub(crate) fn apply(&self, grid: &mut MacGrid) {
        grid.u.par_iter_mut().enumerate().for_each(|(c, vals)| {
            for &f in &self.free[c] {
                vals[f as usize] = 0.0;
            }
            let mut v = Vec::new();
            for layer in &self.layers[c] {
                v.clear();
                v.extend(layer.iter().map(|(_, nb, cnt)| {
                    let s: f64 = nb[..*cnt as usize].iter().map(|&q| vals[q as usize]).sum();
                    s / *cnt as f64
                }));
                for ((f, _, _), &x) in layer.iter().zip(&v) {
                    vals[*f as usize] = x;
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extrapolation_layers_match_a_breadth_first_reference() {
        // random face masks and regions: the plan's walls, free faces and
        // layers against a direct per-face breadth-first search (Jacobi
        // order: a layer's distances are set after the whole layer; faces
        // outside the region are never valid and never filled)
        let mut rng = crate::util::Rng::new(11);
        for trial in 0..40 {
            let fd = [3 + trial % 7, 2 + trial % 5, 2 + trial % 4];
            let n: usize = fd.iter().product();
            let mask: Vec<u8> = (0..n)
                .map(|_| match (rng.next_f32() * 10.0) as u32 {
                    0..=5 => FACE_FREE,
                    6..=8 => FACE_FLUID,
                    _ => FACE_WALL,
                })
                .collect();
            let r: [std::ops::Range<usize>; 3] = std::array::from_fn(|a| {
                let lo = (rng.next_f32() * 2.0) as usize % fd[a];
                let hi = (lo + 1 + (rng.next_f32() * fd[a] as f32) as usize).min(fd[a]);
                lo..hi
            });
            let layers = 1 + (trial % 3) as u8;
            let (got, walls, free) = ExtrapolationPlan::component(fd, &mask, layers, r.clone());

            let index = |i: usize, j: usize, k: usize| i + fd[0] * (j + fd[1] * k);
            let inside = |q: [isize; 3]| {
                (0..3).all(|a| q[a] >= r[a].start as isize && q[a] < r[a].end as isize)
            };
            let mut order = Vec::new();
            for k in r[2].clone() {
                for j in r[1].clone() {
                    for i in r[0].clone() {
                        order.push([i, j, k]);
                    }
                }
            }
            // the region's faces of one class, in face order
            let of_class = |class: u8| -> Vec<u32> {
                order
                    .iter()
                    .map(|&[i, j, k]| index(i, j, k))
                    .filter(|&f| mask[f] == class)
                    .map(|f| f as u32)
                    .collect()
            };
            assert_eq!(walls, of_class(FACE_WALL), "trial {trial}: walls");
            assert_eq!(free, of_class(FACE_FREE), "trial {trial}: free faces");

            // distance per face: 0 valid, u32::MAX unknown or outside
            let mut dist: Vec<u32> = (0..n)
                .map(|f| if mask[f] == FACE_FREE { u32::MAX } else { 0 })
                .collect();
            let mut want = Vec::new();
            for layer in 1..=layers as u32 {
                let mut found = Vec::new();
                for &[i, j, k] in &order {
                    let f = index(i, j, k);
                    if dist[f] != u32::MAX {
                        continue;
                    }
                    let p = [i as isize, j as isize, k as isize];
                    let mut nb = Vec::new();
                    for (a, d) in [(0, -1), (0, 1), (1, -1), (1, 1), (2, -1), (2, 1)] {
                        let mut q = p;
                        q[a] += d;
                        if inside(q) {
                            let g = index(q[0] as usize, q[1] as usize, q[2] as usize);
                            if dist[g] < layer {
                                nb.push(g as u32);
                            }
                        }
                    }
                    if !nb.is_empty() {
                        found.push((f, nb));
                    }
                }
                if found.is_empty() {
                    break;
                }
                for (f, _) in &found {
                    dist[*f] = layer;
                }
                want.push(found);
            }
            let got: Vec<Vec<(usize, Vec<u32>)>> = got
                .iter()
                .map(|l| {
                    l.iter()
                        .map(|(f, nb, c)| (*f as usize, nb[..*c as usize].to_vec()))
                        .collect()
                })
                .collect();
            assert_eq!(got, want, "trial {trial}: layers");
        }
    }

    #[test]
    fn face_class_matches_the_rule() {
        use CellType::{Air, Fluid, Solid};
        for lo in [Air, Fluid, Solid] {
            for hi in [Air, Fluid, Solid] {
                let solids = (lo == Solid) as u8 + (hi == Solid) as u8;
                let want = if solids == 1 {
                    FACE_WALL
                } else if solids == 0 && (lo == Fluid || hi == Fluid) {
                    FACE_FLUID
                } else {
                    FACE_FREE
                };
                assert_eq!(face_class(lo as u8, hi as u8), want, "{lo:?} | {hi:?}");
            }
        }
    }

    #[test]
    fn face_masks_follow_the_markers_inside_the_region_only() {
        // random markers; every face of the region classified from its two
        // cells (outside the grid: solid when closed, air when open), every
        // face outside the region free
        let dims = [6, 5, 4];
        let mut rng = crate::util::Rng::new(5);
        let cells: Vec<CellType> = (0..dims.iter().product::<usize>())
            .map(|_| match (rng.next_f32() * 3.0) as u32 {
                0 => CellType::Air,
                1 => CellType::Fluid,
                _ => CellType::Solid,
            })
            .collect();
        for (region, closed) in [
            (
                Region {
                    lo: [1, 0, 1],
                    hi: [5, 5, 3],
                },
                true,
            ),
            (
                Region {
                    lo: [1, 0, 1],
                    hi: [5, 5, 3],
                },
                false,
            ),
            (
                Region {
                    lo: [0; 3],
                    hi: dims,
                },
                true,
            ),
            (
                Region {
                    lo: [0; 3],
                    hi: dims,
                },
                false,
            ),
        ] {
            let outside = if closed {
                CellType::Solid
            } else {
                CellType::Air
            };
            for c in 0..3 {
                let m = face_mask(dims, &cells, closed, &region, c);
                let fd = face_dims(dims, c);
                for k in 0..fd[2] {
                    for j in 0..fd[1] {
                        for i in 0..fd[0] {
                            let q = [i, j, k];
                            let inside = (0..3).all(|a| region.faces(c, a).contains(&q[a]));
                            let cell = |p: [usize; 3]| {
                                if p[c] == usize::MAX || p[c] >= dims[c] {
                                    outside
                                } else {
                                    cells[cell_index(dims, p[0], p[1], p[2])]
                                }
                            };
                            let mut below = q;
                            below[c] = q[c].wrapping_sub(1);
                            let want = if inside {
                                face_class(cell(below) as u8, cell(q) as u8)
                            } else {
                                FACE_FREE
                            };
                            assert_eq!(m[i + fd[0] * (j + fd[1] * k)], want, "c {c} at {q:?}");
                        }
                    }
                }
            }
        }
    }
}
