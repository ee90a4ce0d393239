//! `move_particles_in_grid`: second-order Runge-Kutta advection through
//! the grid velocity, with collision against solid cells and closed walls.

use rayon::prelude::*;

use crate::grid::{cell_index, ffloor, CellType, GridFrame, MacGrid, Stencil, StencilShape};
use crate::particles::Particles;
use crate::simd::{Velocity4, LANES};
use crate::sort::KeyRule;
use crate::transfer::PARTICLE_CHUNK;

/// Distance (cells) kept between particles and solid faces.
const MARGIN: f32 = 1e-3;
/// Longest single move (cells) inside one advection piece.
const MAX_MOVE: f32 = 0.9;
/// Cap on pieces per particle per substep.
const MAX_PIECES: u32 = 64;

struct Collider<'a> {
    dims: [usize; 3],
    shape: StencilShape,
    cells: &'a [CellType],
    closed: bool,
}

impl Collider<'_> {
    #[inline]
    fn solid_at(&self, q: [f32; 3]) -> bool {
        let mut c = [0usize; 3];
        for a in 0..3 {
            if !(q[a] >= 0.0 && q[a] < self.shape.face_max[a]) {
                return self.closed;
            }
            c[a] = (q[a] as i32).min(self.shape.face_last[a]) as usize;
        }
        self.cells[cell_index(self.dims, c[0], c[1], c[2])] == CellType::Solid
    }

    #[inline]
    fn solid_cell(&self, c: [isize; 3]) -> bool {
        for a in 0..3 {
            if c[a] < 0 || c[a] >= self.dims[a] as isize {
                return self.closed;
            }
        }
        self.cells[cell_index(self.dims, c[0] as usize, c[1] as usize, c[2] as usize)]
            == CellType::Solid
    }

    /// Resolves a move `prev -> next` (under one cell per axis); returns
    /// the corrected position and, per axis, the direction of a wall that
    /// stopped it (-1, 0, +1). A move is blocked when it ends in a solid or
    /// passes through one on the way ([`Collider::cuts_solid`]).
    #[inline(always)]
    fn resolve(&self, prev: [f32; 3], next: [f32; 3]) -> ([f32; 3], [i8; 3]) {
        let s = &self.shape;
        if (0..3).all(|a| next[a] >= 0.0 && next[a] < s.face_max[a]) {
            // the common case, a move ending inside the grid: the same
            // result as the general path below with the cell computed once
            // (truncation is floor here, and below `dims`)
            let c = next.map(|x| x as i32);
            let at = c[0] as usize + self.dims[0] * (c[1] as usize + self.dims[1] * c[2] as usize);
            if self.cells[at] != CellType::Solid {
                // a piece that changes cell along two or three axes may
                // pass through a solid on the way (`cuts_solid`)
                let start = prev.map(ffloor);
                let end = c.map(|x| x as f32);
                if changed_axes(start, end) < 2
                    || !self.crossed_cell_is_solid(prev, next, start, end)
                {
                    return self.keep_margin_inside(next, c, at);
                }
            }
        }
        let (next, hit) = if self.blocked(prev, next) {
            self.slide(prev, next)
        } else {
            (next, [0; 3])
        };
        self.keep_margin(next, hit)
    }

    /// True when the move `prev -> next` ends in a solid or passes through
    /// one.
    #[inline(always)]
    fn blocked(&self, prev: [f32; 3], next: [f32; 3]) -> bool {
        self.solid_at(next) || self.cuts_solid(prev, next)
    }

    /// True when a move of under one cell per axis that changes cell along
    /// two or three axes passes through a solid cell on the way: the cells
    /// it crosses are entered one axis at a time, in the order the segment
    /// meets their faces. Without this, a particle could slip between two
    /// solid cells that touch only along an edge (a rasterised diagonal
    /// wall). Moves that change cell along one axis or none are not
    /// checked here (their end cell is the only one).
    #[inline(always)]
    fn cuts_solid(&self, prev: [f32; 3], next: [f32; 3]) -> bool {
        let pc = prev.map(ffloor);
        let nc = next.map(ffloor);
        changed_axes(pc, nc) >= 2 && self.crossed_cell_is_solid(prev, next, pc, nc)
    }

    #[cold]
    #[inline(never)]
    fn crossed_cell_is_solid(
        &self,
        prev: [f32; 3],
        next: [f32; 3],
        pc: [f32; 3],
        nc: [f32; 3],
    ) -> bool {
        // the fraction of the move at which it meets each axis's face
        let mut order = [(f32::INFINITY, 0), (f32::INFINITY, 1), (f32::INFINITY, 2)];
        for a in 0..3 {
            if pc[a] != nc[a] {
                let face = pc[a].max(nc[a]);
                order[a].0 = (face - prev[a]) / (next[a] - prev[a]);
            }
        }
        order.sort_by(|x, y| x.0.total_cmp(&y.0));
        let crossings = order.iter().filter(|o| o.0.is_finite()).count();
        // the cells entered before the last crossing (after it, the move
        // is in its end cell, which the caller checks)
        let mut c = pc.map(|x| x as isize);
        for &(_, a) in &order[..crossings - 1] {
            c[a] = nc[a] as isize;
            if self.solid_cell(c) {
                return true;
            }
        }
        false
    }

    /// [`Collider::keep_margin`] of a move without hits that ends in cell
    /// `c` (linear index `at`) inside the grid.
    #[inline(always)]
    fn keep_margin_inside(
        &self,
        mut next: [f32; 3],
        c: [i32; 3],
        at: usize,
    ) -> ([f32; 3], [i8; 3]) {
        let mut hit = [0i8; 3];
        let d = self.dims;
        let stride = [1, d[0], d[0] * d[1]];
        for a in 0..3 {
            let ca = c[a] as f32;
            let f = next[a] - ca;
            if f < MARGIN {
                let solid = if c[a] == 0 {
                    self.closed
                } else {
                    self.cells[at - stride[a]] == CellType::Solid
                };
                if solid {
                    next[a] = ca + MARGIN;
                    hit[a] = -1;
                }
            } else if f > 1.0 - MARGIN {
                let solid = if c[a] as usize + 1 >= d[a] {
                    self.closed
                } else {
                    self.cells[at + stride[a]] == CellType::Solid
                };
                if solid {
                    next[a] = ca + 1.0 - MARGIN;
                    hit[a] = 1;
                }
            }
        }
        (next, hit)
    }

    /// A move that ends in (or passes through) a solid: clamps it back into
    /// the previous cell along as few axes as unblock it, trying first the
    /// face the move crossed last (the one through which it entered the
    /// solid), so a particle sliding along a wall keeps its motion along the
    /// wall; cancels the move if no clamp unblocks it. Returns the move and,
    /// per axis, the wall side hit (only the clamped axes: free slip).
    #[cold]
    #[inline(never)]
    fn slide(&self, prev: [f32; 3], next: [f32; 3]) -> ([f32; 3], [i8; 3]) {
        // the axes whose cell changed, latest face crossing first
        let mut axes = [(0.0f32, 0usize); 3];
        let mut n = 0;
        for a in 0..3 {
            let pc = ffloor(prev[a]);
            if ffloor(next[a]) != pc {
                let face = pc.max(ffloor(next[a]));
                axes[n] = ((face - prev[a]) / (next[a] - prev[a]), a);
                n += 1;
            }
        }
        let axes = &mut axes[..n];
        axes.sort_by(|x, y| y.0.total_cmp(&x.0));
        let clamp = |mask: u32| {
            let mut q = next;
            let mut hit = [0i8; 3];
            for (k, &(_, a)) in axes.iter().enumerate() {
                if mask & (1 << k) != 0 {
                    let pc = ffloor(prev[a]);
                    hit[a] = if next[a] > prev[a] { 1 } else { -1 };
                    q[a] = next[a].clamp(pc + MARGIN, pc + 1.0 - MARGIN);
                }
            }
            (q, hit)
        };
        // one axis, then two, then all: masks over `axes` by popcount, each in
        // the order of the latest crossing
        let masks: &[u32] = match n {
            0 => &[],
            1 => &[0b1],
            2 => &[0b01, 0b10, 0b11],
            _ => &[0b001, 0b010, 0b100, 0b011, 0b101, 0b110, 0b111],
        };
        for &m in masks {
            let (q, hit) = clamp(m);
            if !self.blocked(prev, q) {
                return (q, hit);
            }
        }
        // nothing unblocks it: stay, and stop along every axis it tried to cross
        let all = (1u32 << n) - 1;
        (prev, clamp(all).1)
    }

    /// Keeps `next` a margin away from the solid faces of its cell.
    #[inline(always)]
    fn keep_margin(&self, mut next: [f32; 3], mut hit: [i8; 3]) -> ([f32; 3], [i8; 3]) {
        // keep a margin from solid faces of the containing cell
        let c = [ffloor(next[0]), ffloor(next[1]), ffloor(next[2])];
        let ci = [c[0] as isize, c[1] as isize, c[2] as isize];
        for a in 0..3 {
            let f = next[a] - c[a];
            let mut lo = ci;
            lo[a] -= 1;
            let mut hi = ci;
            hi[a] += 1;
            if f < MARGIN && self.solid_cell(lo) {
                next[a] = c[a] + MARGIN;
                hit[a] = -1;
            } else if f > 1.0 - MARGIN && self.solid_cell(hi) {
                next[a] = c[a] + 1.0 - MARGIN;
                hit[a] = 1;
            }
        }
        (next, hit)
    }
}

/// How many axes two cells (integral coordinates) differ along.
#[inline(always)]
fn changed_axes(a: [f32; 3], b: [f32; 3]) -> u32 {
    (a[0] != b[0]) as u32 + (a[1] != b[1]) as u32 + (a[2] != b[2]) as u32
}

/// Advects every particle by `dt` with RK2 (midpoint) through `grid`
/// (cells/s) and returns each particle's new cell key by `rule` (the
/// `keys` stage, fused so the streams are read once). Each particle splits
/// its move into pieces of at most 0.9 cell (and never 1 cell or more per
/// axis), so it can never skip over a one-cell wall, and a piece that
/// passes through a solid cell on its way (between two solid cells that
/// touch along an edge) is blocked like one that ends in it; a blocked
/// move is clamped back into the previous cell (sliding along the wall)
/// and the particle's velocity component into the wall is removed. A
/// move is split into at most 64 pieces; a longer one (over 57.6 cells in
/// one substep) is shortened. With `simd`,
/// the midpoint samples of one-piece moves come from the AVX2 kernel where
/// the CPU has it (bit-identical, see `simd`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn advect(
    p: &mut Particles,
    local: &[Vec<f32>; 3],
    v_start: &[Vec<f32>; 3],
    frame: &GridFrame,
    grid: &MacGrid,
    cells: &[CellType],
    closed: bool,
    dt: f64,
    rule: &KeyRule,
    simd: bool,
) -> Vec<u32> {
    let h = frame.cell_size;
    let col = Collider {
        dims: frame.dims,
        shape: StencilShape::new(frame.dims),
        cells,
        closed,
    };
    let k4 = if simd { Velocity4::new(grid) } else { None };
    let dt = dt as f32;
    let n = p.len();
    let mut keys = vec![0u32; n];
    let (age, lifetime) = (&p.age[..], &p.lifetime[..]);
    const C: usize = PARTICLE_CHUNK;
    (
        p.px.par_chunks_mut(C),
        p.py.par_chunks_mut(C),
        p.pz.par_chunks_mut(C),
        p.vx.par_chunks_mut(C),
        p.vy.par_chunks_mut(C),
        p.vz.par_chunks_mut(C),
        keys.par_chunks_mut(C),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(t, (px, py, pz, vx, vy, vz, key))| {
            let at = t * C;
            let m = key.len();
            let r = at..at + m;
            let (lx, ly, lz) = (
                &local[0][r.clone()],
                &local[1][r.clone()],
                &local[2][r.clone()],
            );
            let (g0, g1, g2) = (
                &v_start[0][r.clone()],
                &v_start[1][r.clone()],
                &v_start[2][r.clone()],
            );
            let (age, lifetime) = (&age[r.clone()], &lifetime[r]);
            let (px, py, pz) = (&mut px[..m], &mut py[..m], &mut pz[..m]);
            let (vx, vy, vz) = (&mut vx[..m], &mut vy[..m], &mut vz[..m]);
            // one particle; `vm` is the grid velocity at its one-piece RK2
            // midpoint when the AVX2 kernel already sampled it
            let mut one = |i: usize, vm: Option<[f32; 3]>| {
                let v0 = [g0[i], g1[i], g2[i]];
                let s0 = crate::util::len3(v0) * dt;
                if s0 != 0.0 {
                    let q0 = [lx[i], ly[i], lz[i]];
                    let (q, hits) = match vm {
                        Some(vm) if s0 <= MAX_MOVE => col.finish_piece(q0, vm, dt),
                        _ => col.path(grid, q0, v0, s0, dt),
                    };
                    px[i] += (q[0] - q0[0]) * h;
                    py[i] += (q[1] - q0[1]) * h;
                    pz[i] += (q[2] - q0[2]) * h;
                    for (a, pva) in [&mut vx[i], &mut vy[i], &mut vz[i]].into_iter().enumerate() {
                        if (hits[a] > 0 && *pva > 0.0) || (hits[a] < 0 && *pva < 0.0) {
                            *pva = 0.0;
                        }
                    }
                }
                key[i] = rule.key(
                    [px[i], py[i], pz[i]],
                    [vx[i], vy[i], vz[i]],
                    age[i],
                    lifetime[i],
                );
            };
            // four midpoints per AVX2 kernel call (a lane whose move needs
            // several pieces, or none, ignores its sample); the particles
            // of a last partial group sample their own
            let mut vm4 = [[0f32; LANES]; 3];
            for i in 0..m {
                let l = i % LANES;
                let sampled = match &k4 {
                    Some(k4) if i - l + LANES <= m => {
                        if l == 0 {
                            let mut mid = [[0f32; LANES]; 3];
                            for l in 0..LANES {
                                let q = midpoint(
                                    [lx[i + l], ly[i + l], lz[i + l]],
                                    [g0[i + l], g1[i + l], g2[i + l]],
                                    dt,
                                );
                                for a in 0..3 {
                                    mid[a][l] = q[a];
                                }
                            }
                            vm4 = k4.at(mid);
                        }
                        true
                    }
                    _ => false,
                };
                one(i, sampled.then(|| [vm4[0][l], vm4[1][l], vm4[2][l]]));
            }
        });
    keys
}

/// The RK2 midpoint of a piece of length `dt` from `q` with start
/// velocity `v`.
#[inline(always)]
fn midpoint(q: [f32; 3], v: [f32; 3], dt: f32) -> [f32; 3] {
    [
        q[0] + 0.5 * dt * v[0],
        q[1] + 0.5 * dt * v[1],
        q[2] + 0.5 * dt * v[2],
    ]
}

impl Collider<'_> {
    /// One particle's RK2 path from `q0` (cells) with start velocity `v0`
    /// and start move length `s0` (cells): the end point and, per axis, the
    /// direction of the last wall that stopped it.
    #[inline]
    fn path(
        &self,
        grid: &MacGrid,
        q0: [f32; 3],
        v0: [f32; 3],
        s0: f32,
        dt: f32,
    ) -> ([f32; 3], [i8; 3]) {
        if s0 <= MAX_MOVE {
            // most moves are one piece
            return self.piece(grid, q0, v0, dt);
        }
        self.path_in_pieces(grid, q0, v0, s0, dt)
    }

    /// The grid velocity at `q` (cells/s).
    #[inline(always)]
    fn velocity(&self, grid: &MacGrid, q: [f32; 3]) -> [f32; 3] {
        let v = Stencil::new(&self.shape, q).velocity(grid);
        [v[0] as f32, v[1] as f32, v[2] as f32]
    }

    /// One RK2 (midpoint) piece of length `dt` from `q` with start
    /// velocity `v`, resolved against solids.
    #[inline(always)]
    fn piece(&self, grid: &MacGrid, q: [f32; 3], v: [f32; 3], dt: f32) -> ([f32; 3], [i8; 3]) {
        let vm = self.velocity(grid, midpoint(q, v, dt));
        self.finish_piece(q, vm, dt)
    }

    /// The rest of [`Collider::piece`] given the midpoint velocity `vm`.
    #[inline(always)]
    fn finish_piece(&self, q: [f32; 3], vm: [f32; 3], dt: f32) -> ([f32; 3], [i8; 3]) {
        let d = vm.map(|v| (dt * v).clamp(-0.99, 0.99));
        self.resolve(q, [q[0] + d[0], q[1] + d[1], q[2] + d[2]])
    }

    /// [`Collider::path`] for moves longer than one piece.
    #[cold]
    #[inline(never)]
    fn path_in_pieces(
        &self,
        grid: &MacGrid,
        q0: [f32; 3],
        v0: [f32; 3],
        s0: f32,
        dt: f32,
    ) -> ([f32; 3], [i8; 3]) {
        let pieces = ((s0 / MAX_MOVE).ceil() as u32).clamp(1, MAX_PIECES);
        let sub = dt / pieces as f32;
        let mut q = q0;
        let mut v = v0;
        let mut hits = [0i8; 3];
        for piece in 0..pieces {
            if piece > 0 {
                v = self.velocity(grid, q);
            }
            let (next, hit) = self.piece(grid, q, v, sub);
            for a in 0..3 {
                if hit[a] != 0 {
                    hits[a] = hit[a];
                }
            }
            q = next;
        }
        (q, hits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An 8x8x2 box with a one-voxel wall along the diagonal i = j.
    fn diagonal_wall() -> (Vec<CellType>, [usize; 3]) {
        let dims = [8, 8, 2];
        let mut cells = vec![CellType::Fluid; 128];
        for i in 0..8 {
            for k in 0..2 {
                cells[cell_index(dims, i, i, k)] = CellType::Solid;
            }
        }
        (cells, dims)
    }

    #[test]
    fn moves_past_the_edge_between_two_solid_cells_are_stopped() {
        let (cells, dims) = diagonal_wall();
        let col = Collider {
            dims,
            shape: StencilShape::new(dims),
            cells: &cells,
            closed: true,
        };
        // from cell (4, 3) below the wall to cell (3, 4) above it: the
        // segment passes through (4, 4) or (3, 3), both solid
        for (prev, next) in [
            ([4.3, 3.7, 0.5], [3.9, 4.1, 0.5]),
            ([4.05, 3.2, 0.5], [3.6, 4.05, 0.5]),
            ([4.9, 3.95, 0.5], [3.95, 4.9, 0.5]),
            ([4.3, 3.7, 0.2], [3.9, 4.1, 1.1]),
        ] {
            let (q, _) = col.resolve(prev, next);
            let c = q.map(ffloor);
            assert!(c[0] > c[1], "{prev:?} -> {next:?} ended at {q:?}");
            assert!(
                !col.solid_at(q),
                "{prev:?} -> {next:?} ended in a solid at {q:?}"
            );
        }
        // a diagonal move between fluid cells whose crossed cells are
        // fluid is kept as it is
        let (q, hit) = col.resolve([5.5, 3.5, 0.5], [6.2, 4.2, 0.5]);
        assert_eq!((q, hit), ([6.2, 4.2, 0.5], [0; 3]));
        // three axes: (5, 1, 0) -> (6, 2, 1) crosses only fluid cells
        let (q, _) = col.resolve([5.8, 1.7, 0.9], [6.1, 2.2, 1.3]);
        assert_eq!(q, [6.1, 2.2, 1.3]);
    }

    fn closed_box(cells: &[CellType], dims: [usize; 3]) -> Collider<'_> {
        Collider {
            dims,
            shape: StencilShape::new(dims),
            cells,
            closed: true,
        }
    }

    #[test]
    fn a_landing_across_a_cell_face_keeps_its_motion_along_the_floor() {
        // a floor row j = 0 in an 8x4x2 box; a move from (5.95, 1.05) down and to
        // the right ends in the floor cell (6, 0). Only y may be clamped: the
        // particle slides on to x = 6.05 and loses only its downward velocity
        let dims = [8, 4, 2];
        let mut cells = vec![CellType::Fluid; 64];
        for i in 0..8 {
            for k in 0..2 {
                cells[cell_index(dims, i, 0, k)] = CellType::Solid;
            }
        }
        let col = closed_box(&cells, dims);
        let (q, hit) = col.resolve([5.95, 1.05, 0.5], [6.05, 0.95, 0.5]);
        assert_eq!(q[0], 6.05, "x clamped: {q:?}");
        assert!((q[1] - (1.0 + MARGIN)).abs() < 1e-6, "{q:?}");
        assert_eq!(hit, [0, -1, 0]);
        // an isolated solid cell entered across a corner: the face crossed last
        // is the one clamped, whichever axis it is. First y, at 0.5 of the move
        // (x at 0.25), where clamping axes in x, y, z order would stop x instead
        let mut cells = vec![CellType::Fluid; 64];
        cells[cell_index(dims, 4, 1, 0)] = CellType::Solid;
        let col = closed_box(&cells, dims);
        let (q, hit) = col.resolve([3.95, 2.1, 0.5], [4.15, 1.9, 0.5]);
        assert_eq!(q[0], 4.15, "{q:?}");
        assert!((q[1] - (2.0 + MARGIN)).abs() < 1e-6, "{q:?}");
        assert_eq!(hit, [0, -1, 0]);
        // and when x is crossed last, x
        let (q, hit) = col.resolve([3.9, 2.05, 0.5], [4.1, 1.85, 0.5]);
        assert!((q[0] - (4.0 - MARGIN)).abs() < 1e-6, "{q:?}");
        assert_eq!(q[1], 1.85);
        assert_eq!(hit, [1, 0, 0]);
    }
}
