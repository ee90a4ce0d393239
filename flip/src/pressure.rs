//! Pressure projection: `compress_markers`/`form_poisson` (a compact,
//! matrix-free 7-point Poisson system over fluid cells),
//! `find_divergence`, `form_preconditioner` (MIC(0)),
//! `apply_preconditioner` (two triangular sweeps), `apply_poisson`, `dot`,
//! the PCG loop, and `add_gradient`.
//!
//! Unknowns are `q = dt * p / rho` in grid units (h = 1), so that the face
//! update is `u -= q[b] - q[a]` and the system reads `A q = -div u`, with
//! `A[i][i]` = number of non-solid neighbours and `A[i][j]` = -1 for fluid
//! neighbours (air neighbours have `q = 0`: the free surface).

use rayon::prelude::*;
use serde::Serialize;

use crate::grid::{face_dims, CellType, MacGrid, FACE_FLUID};
use crate::params::{Preconditioner, PressureParams};
use crate::util::{dot, max_abs, max_abs_seq, zip_apply, PAR_MIN};

/// Sentinel for "no fluid neighbour".
pub const NONE: u32 = u32::MAX;

/// The compact Poisson system over fluid cells, in lexicographic cell order
/// (x fastest), which is also the MIC(0) elimination order.
#[derive(Debug, Clone, PartialEq)]
pub struct PoissonSystem {
    /// Grid dimensions the system was formed on.
    pub dims: [usize; 3],
    /// Linear cell index of each unknown.
    pub cells: Vec<u32>,
    /// Diagonal: count of non-solid neighbours.
    pub diag: Vec<f64>,
    /// Neighbour unknowns in order -x, +x, -y, +y, -z, +z, or [`NONE`].
    pub nbr: Vec<[u32; 6]>,
}

impl PoissonSystem {
    /// `form_poisson` from cell markers. Outside the grid counts as solid
    /// when `closed`, else as air.
    ///
    /// # Panics
    /// If `cells` does not have one marker per cell of `dims`.
    pub fn new(dims: [usize; 3], cells: &[CellType], closed: bool) -> Self {
        let n = dims[0] * dims[1] * dims[2];
        assert_eq!(cells.len(), n, "one cell marker per cell of {dims:?}");
        // compress_markers: fluid cell -> unknown index
        let mut map = vec![NONE; n];
        let mut list = Vec::new();
        for (c, t) in cells.iter().enumerate().take(n) {
            if *t == CellType::Fluid {
                map[c] = list.len() as u32;
                list.push(c as u32);
            }
        }
        let out_diag = if closed { 0.0 } else { 1.0 };
        let stride = [1, dims[0], dims[0] * dims[1]];
        let mut diag = Vec::with_capacity(list.len());
        let mut nbr = Vec::with_capacity(list.len());
        let (mut i, mut j, mut k) = (0usize, 0usize, 0usize);
        let mut last = 0usize;
        for &c in &list {
            let c = c as usize;
            // walk the coordinates forward instead of dividing
            let step = c - last;
            last = c;
            walk(&mut i, &mut j, &mut k, step, dims);
            let q = [i, j, k];
            let mut d = 0.0;
            let mut nb = [NONE; 6];
            for a in 0..3 {
                for (s, lo) in [(0usize, true), (1, false)] {
                    let edge = if lo { q[a] == 0 } else { q[a] + 1 == dims[a] };
                    if edge {
                        d += out_diag;
                        continue;
                    }
                    let cc = if lo { c - stride[a] } else { c + stride[a] };
                    match cells[cc] {
                        CellType::Solid => {}
                        CellType::Air => d += 1.0,
                        CellType::Fluid => {
                            d += 1.0;
                            nb[2 * a + s] = map[cc];
                        }
                    }
                }
            }
            diag.push(d);
            nbr.push(nb);
        }
        Self {
            dims,
            cells: list,
            diag,
            nbr,
        }
    }

    /// Number of unknowns.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// True when there is no fluid cell.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// `apply_poisson`: `out = A x`.
    pub fn apply(&self, x: &[f64], out: &mut [f64]) {
        let row = |(r, o): (usize, &mut f64)| {
            let mut s = self.diag[r] * x[r];
            for &n in &self.nbr[r] {
                if n != NONE {
                    s -= x[n as usize];
                }
            }
            *o = s;
        };
        if out.len() <= PAR_MIN {
            out.iter_mut().enumerate().for_each(row);
        } else {
            out.par_iter_mut().enumerate().for_each(row);
        }
    }

    /// Dense copy of `A` (row major), for validation on small grids.
    pub fn to_dense(&self) -> Vec<f64> {
        let n = self.len();
        let mut a = vec![0.0; n * n];
        for r in 0..n {
            a[r * n + r] = self.diag[r];
            for &c in &self.nbr[r] {
                if c != NONE {
                    a[r * n + c as usize] = -1.0;
                }
            }
        }
        a
    }

    /// `find_divergence`: right-hand side `-div u` per unknown, in one
    /// sequential pass (the rayon version was no faster at the talk's
    /// sizes, where a hand-off costs about as much as the pass).
    pub fn rhs(&self, grid: &MacGrid) -> Vec<f64> {
        let d = self.dims;
        let (mut i, mut j, mut k) = (0usize, 0usize, 0usize);
        let mut last = 0usize;
        self.cells
            .iter()
            .map(|&c| {
                let c = c as usize;
                walk(&mut i, &mut j, &mut k, c - last, d);
                last = c;
                -grid.divergence(i, j, k)
            })
            .collect()
    }
}

/// `form_preconditioner`: MIC(0) inverse pivots (Bridson, "Fluid Simulation
/// for Computer Graphics", 2nd ed., fig. 5.7). Sequential: each pivot needs
/// its lower neighbours'.
pub fn form_preconditioner(sys: &PoissonSystem, tau: f64, sigma: f64) -> Vec<f64> {
    let n = sys.len();
    let mut precon = vec![0.0f64; n];
    let has = |r: usize, s: usize| -> f64 {
        if sys.nbr[r][s] != NONE {
            1.0
        } else {
            0.0
        }
    };
    for r in 0..n {
        let mut e = sys.diag[r];
        // lower neighbours: -x (slot 0), -y (2), -z (4)
        for a in 0..3 {
            let l = sys.nbr[r][2 * a];
            if l == NONE {
                continue;
            }
            let l = l as usize;
            let pl = precon[l];
            // A_plus(axis a) of l is -1 (r is fluid); square term
            e -= pl * pl;
            // the other two "plus" couplings of l
            let others: f64 = (0..3).filter(|&b| b != a).map(|b| has(l, 2 * b + 1)).sum();
            e -= tau * others * pl * pl;
        }
        if e < sigma * sys.diag[r] {
            e = sys.diag[r];
        }
        precon[r] = if e > 0.0 { 1.0 / e.sqrt() } else { 0.0 };
    }
    precon
}

/// `apply_preconditioner`: `z = M^-1 r` with the two triangular sweeps
/// (`apply_preconditioner1` forward, `apply_preconditioner2` backward).
///
/// # Panics
/// If `precon`, `r` or `z` does not have one entry per unknown.
pub fn apply_preconditioner(sys: &PoissonSystem, precon: &[f64], r: &[f64], z: &mut [f64]) {
    let n = sys.len();
    assert!(
        precon.len() == n && r.len() == n && z.len() == n,
        "apply_preconditioner: {n} unknowns, precon {}, r {}, z {}",
        precon.len(),
        r.len(),
        z.len()
    );
    // forward: L q = r
    for i in 0..n {
        let mut t = r[i];
        for a in 0..3 {
            let l = sys.nbr[i][2 * a];
            if l != NONE {
                let l = l as usize;
                t += precon[l] * z[l];
            }
        }
        z[i] = t * precon[i];
    }
    // backward: L^T z = q
    for i in (0..n).rev() {
        let mut t = z[i];
        let mut s = 0.0;
        for a in 0..3 {
            let u = sys.nbr[i][2 * a + 1];
            if u != NONE {
                s += z[u as usize];
            }
        }
        t += precon[i] * s;
        z[i] = t * precon[i];
    }
}

/// Outcome of one pressure solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SolveStats {
    /// Unknowns (fluid cells).
    pub unknowns: usize,
    /// PCG iterations taken.
    pub iterations: u32,
    /// Max-norm of the right-hand side (pre-projection divergence).
    pub initial_residual: f64,
    /// Max-norm of the final residual (divergence left).
    pub final_residual: f64,
    /// Whether the tolerance was reached within the cap.
    pub converged: bool,
}

/// Preconditioned conjugate gradient on `A x = b`, starting from `x`
/// (warm start). Stops when `|r|_inf <= tolerance * |b|_inf`.
///
/// Systems up to [`PAR_MIN`] unknowns (the talk's grids) take a fused,
/// branch-free single-thread path; larger ones parallelise the vector
/// kernels. Both are deterministic; which runs depends on the size only.
/// Forms the preconditioner first ([`PcgSetup`]); [`pcg_with`] takes one
/// formed beforehand. Input checks and panics as for [`pcg_with`].
pub fn pcg(sys: &PoissonSystem, b: &[f64], x: &mut [f64], params: &PressureParams) -> SolveStats {
    pcg_with(sys, &PcgSetup::new(sys, params), b, x, params)
}

/// What PCG needs of a system besides the right-hand side: the MIC(0)
/// factors of `params.preconditioner` (`form_preconditioner`) and, for
/// the single-thread path, the padded neighbour lists. It depends on the
/// cell markers only, so the solver forms it while the particle-to-grid
/// transfer runs.
pub struct PcgSetup {
    /// Unknowns of the system it was formed for.
    unknowns: usize,
    /// Padded neighbours (single-thread path only).
    nb: Vec<[u32; 6]>,
    /// Chained MIC(0) sweeps (single-thread path).
    mic: Option<ChainMic>,
    /// The AVX2 matrix-vector product (single-thread path, where the CPU
    /// has AVX2; bit-identical to the scalar one).
    product: Option<crate::simd::PoissonProduct>,
    /// MIC(0) inverse pivots (parallel path).
    precon: Option<Vec<f64>>,
}

impl PcgSetup {
    /// Forms the setup of `sys` for `params.preconditioner`.
    pub fn new(sys: &PoissonSystem, params: &PressureParams) -> Self {
        let n = sys.len();
        let pivots = match params.preconditioner {
            Preconditioner::Mic0 { tau, sigma } if n > 0 => {
                Some(form_preconditioner(sys, tau, sigma))
            }
            _ => None,
        };
        if n <= PAR_MIN {
            let nb = padded_neighbours(sys);
            Self {
                unknowns: n,
                product: crate::simd::PoissonProduct::new(&nb),
                nb,
                mic: pivots.map(|p| ChainMic::new(sys, &p)),
                precon: None,
            }
        } else {
            Self {
                unknowns: n,
                nb: Vec::new(),
                mic: None,
                product: None,
                precon: pivots,
            }
        }
    }

    /// With `false`, the scalar matrix-vector product runs even where the
    /// CPU has AVX2 (the results are the same; for A/B timing).
    pub fn with_simd(mut self, simd: bool) -> Self {
        if !simd {
            self.product = None;
        }
        self
    }
}

/// [`pcg`] with a [`PcgSetup`] formed beforehand for `sys` (its
/// preconditioner is used, whatever `params.preconditioner` says).
///
/// A non-finite entry in `b` or `x` returns at once, unconverged, with
/// NaN residuals and `x` untouched.
///
/// # Panics
/// If `setup` was formed for a system of another size, or `b` or `x` does
/// not have one entry per unknown.
pub fn pcg_with(
    sys: &PoissonSystem,
    setup: &PcgSetup,
    b: &[f64],
    x: &mut [f64],
    params: &PressureParams,
) -> SolveStats {
    let n = sys.len();
    assert_eq!(
        setup.unknowns, n,
        "PcgSetup formed for {} unknowns, the system has {n}",
        setup.unknowns
    );
    assert_eq!(b.len(), n, "right-hand side length");
    assert_eq!(x.len(), n, "solution length");
    let bnorm = max_abs(b);
    let mut stats = SolveStats {
        unknowns: n,
        initial_residual: bnorm,
        ..Default::default()
    };
    if n == 0 {
        stats.converged = true;
        return stats;
    }
    // the max-norms skip NaN (as `f64::max` does), so a non-finite input
    // would otherwise read as a zero residual: report it unconverged
    if !b
        .iter()
        .chain(x.iter())
        .chain(sys.diag.iter())
        .all(|v| v.is_finite())
    {
        stats.initial_residual = f64::NAN;
        stats.final_residual = f64::NAN;
        return stats;
    }
    if n <= PAR_MIN {
        pcg_small(sys, setup, b, x, params, stats)
    } else {
        pcg_large(sys, setup, b, x, params, stats)
    }
}

/// The start is already a solution (zero right-hand side: `x = 0`, or the
/// warm start within tolerance): records it and returns true.
fn settled(stats: &mut SolveStats, x: &mut [f64], rn: f64, target: f64) -> bool {
    if stats.initial_residual == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        stats.final_residual = 0.0;
    } else if rn <= target {
        stats.final_residual = rn;
    } else {
        return false;
    }
    stats.converged = true;
    true
}

/// Sequential PCG (one thread). Neighbour slots point at a padding entry `n`
/// that always holds 0, so the kernels have no branches.
fn pcg_small(
    sys: &PoissonSystem,
    setup: &PcgSetup,
    b: &[f64],
    x: &mut [f64],
    params: &PressureParams,
    mut stats: SolveStats,
) -> SolveStats {
    let n = sys.len();
    let bnorm = stats.initial_residual;
    let nb = &setup.nb;
    let diag = &sys.diag;
    // A v for a padded vector v (v[n] == 0)
    let apply = |v: &[f64], out: &mut [f64]| -> f64 {
        // returns v . (A v)
        if let Some(p) = &setup.product {
            return p.apply(diag, v, out);
        }
        let mut d = 0.0;
        for r in 0..n {
            let m = &nb[r];
            let s = diag[r] * v[r]
                - (v[m[0] as usize] + v[m[1] as usize])
                - (v[m[2] as usize] + v[m[3] as usize])
                - (v[m[4] as usize] + v[m[5] as usize]);
            out[r] = s;
            d += v[r] * s;
        }
        d
    };
    let target = params.tolerance * bnorm.max(1e-300);
    let mut xp = vec![0.0; n + 1];
    xp[..n].copy_from_slice(x);
    let mut r = vec![0.0; n + 1];
    apply(&xp, &mut r);
    let mut rn = 0.0f64;
    for i in 0..n {
        r[i] = b[i] - r[i];
        rn = rn.max(r[i].abs());
    }
    if settled(&mut stats, x, rn, target) {
        return stats;
    }
    // z = M^-1 r, returns z . r
    let precond = |r: &[f64], z: &mut [f64]| -> f64 {
        match &setup.mic {
            Some(mic) => mic.apply(nb, r, z),
            None => {
                let mut d = 0.0;
                for i in 0..n {
                    z[i] = r[i];
                    d += r[i] * r[i];
                }
                d
            }
        }
    };
    let mut z = vec![0.0; n + 1];
    let mut sigma = precond(&r, &mut z);
    let mut s = z.clone();
    let mut t = vec![0.0; n + 1];
    for it in 1..=params.max_iterations {
        let st = apply(&s, &mut t);
        stats.iterations = it;
        // a finite s . As means a finite As (a non-finite entry times s_i != 0
        // is non-finite, times 0 NaN), so r stays finite and its max-norm,
        // which skips NaN, cannot read a breakdown as convergence
        if st.abs() < 1e-300 || !st.is_finite() {
            break;
        }
        let alpha = sigma / st;
        if !alpha.is_finite() {
            break;
        }
        for i in 0..n {
            xp[i] += alpha * s[i];
            r[i] -= alpha * t[i];
        }
        rn = max_abs_seq(&r[..n]);
        if rn <= target {
            stats.converged = true;
            break;
        }
        let sigma_new = precond(&r, &mut z);
        let beta = sigma_new / sigma;
        for i in 0..n {
            s[i] = z[i] + beta * s[i];
        }
        sigma = sigma_new;
    }
    x.copy_from_slice(&xp[..n]);
    stats.final_residual = rn;
    stats
}

/// Neighbour slots with [`NONE`] replaced by `n`, the index of a padding
/// entry that always holds 0.
fn padded_neighbours(sys: &PoissonSystem) -> Vec<[u32; 6]> {
    let pad = sys.len() as u32;
    sys.nbr
        .iter()
        .map(|r| r.map(|c| if c == NONE { pad } else { c }))
        .collect()
}

/// MIC(0) in a form whose sweeps carry a single multiply-add from one
/// unknown to the next (the single-thread PCG path's preconditioner).
///
/// With `p` the inverse pivots, the sweeps of [`apply_preconditioner`] are
///   forward   z_i = p_i (r_i + sum over lower l of p_l z_l)
///   backward  z_i = p_i (z_i + p_i sum over upper u of z_u).
/// With w_i = p_i z_i after the forward sweep, and since a fluid -x (+x)
/// neighbour is always unknown i - 1 (i + 1) in x-fastest order:
///   forward   w_i = pp_i (r_i + w_-y + w_-z) + fx_i w_(i-1)
///   backward  z_i = w_i + pp_i (z_+y + z_+z) + bx_i z_(i+1)
/// where pp_i = p_i^2 and fx_i (bx_i) is pp_i when the -x (+x) neighbour
/// is fluid, else 0: the same operator, up to rounding, with the x-chain
/// down from three dependent operations per unknown to two.
struct ChainMic {
    pp: Vec<f64>,
    fx: Vec<f64>,
    bx: Vec<f64>,
}

impl ChainMic {
    fn new(sys: &PoissonSystem, p: &[f64]) -> Self {
        debug_assert!(
            sys.nbr.iter().enumerate().all(|(i, nb)| {
                (nb[0] == NONE || nb[0] as usize + 1 == i)
                    && (nb[1] == NONE || nb[1] as usize == i + 1)
            }),
            "x neighbours must be the adjacent unknowns (x-fastest order)"
        );
        let pp: Vec<f64> = p.iter().map(|v| v * v).collect();
        let side = |s: usize| -> Vec<f64> {
            (0..sys.len())
                .map(|i| if sys.nbr[i][s] != NONE { pp[i] } else { 0.0 })
                .collect()
        };
        Self {
            fx: side(0),
            bx: side(1),
            pp,
        }
    }

    /// `z = M^-1 r` for padded vectors (`z[n]` must hold 0, `nb` from
    /// [`padded_neighbours`]); returns `z . r`.
    fn apply(&self, nb: &[[u32; 6]], r: &[f64], z: &mut [f64]) -> f64 {
        let (pp, fx, bx) = (&self.pp, &self.fx, &self.bx);
        let n = pp.len();
        let mut prev = 0.0;
        for i in 0..n {
            let m = &nb[i];
            let wi = pp[i] * (r[i] + (z[m[2] as usize] + z[m[4] as usize])) + fx[i] * prev;
            z[i] = wi;
            prev = wi;
        }
        let mut d = 0.0;
        let mut next = 0.0;
        for i in (0..n).rev() {
            let m = &nb[i];
            let zi = (z[i] + pp[i] * (z[m[3] as usize] + z[m[5] as usize])) + bx[i] * next;
            z[i] = zi;
            next = zi;
            d += zi * r[i];
        }
        d
    }
}

fn pcg_large(
    sys: &PoissonSystem,
    setup: &PcgSetup,
    b: &[f64],
    x: &mut [f64],
    params: &PressureParams,
    mut stats: SolveStats,
) -> SolveStats {
    let n = sys.len();
    let bnorm = stats.initial_residual;
    let target = params.tolerance * bnorm.max(1e-300);
    let mut r = vec![0.0; n];
    sys.apply(x, &mut r);
    zip_apply(&mut r, b, |ri, bi| bi - ri);
    let mut rn = max_abs(&r);
    if settled(&mut stats, x, rn, target) {
        return stats;
    }
    let mut z = vec![0.0; n];
    let precond = |r: &[f64], z: &mut [f64]| match &setup.precon {
        Some(p) => apply_preconditioner(sys, p, r, z),
        None => z.copy_from_slice(r),
    };
    precond(&r, &mut z);
    let mut s = z.clone();
    let mut sigma = dot(&z, &r);
    let mut t = vec![0.0; n];
    for it in 1..=params.max_iterations {
        sys.apply(&s, &mut t);
        let st = dot(&s, &t);
        let alpha = sigma / st;
        // as in `pcg_small`: stop on a breakdown rather than read it as converged
        if st.abs() < 1e-300 || !st.is_finite() || !alpha.is_finite() {
            stats.iterations = it;
            break;
        }
        zip_apply(x, &s, |xi, si| xi + alpha * si);
        zip_apply(&mut r, &t, |ri, ti| ri - alpha * ti);
        rn = max_abs(&r);
        stats.iterations = it;
        if rn <= target {
            stats.converged = true;
            break;
        }
        precond(&r, &mut z);
        let sigma_new = dot(&z, &r);
        let beta = sigma_new / sigma;
        zip_apply(&mut s, &z, |si, zi| zi + beta * si);
        sigma = sigma_new;
    }
    stats.final_residual = rn;
    stats
}

/// `add_gradient`: subtracts the pressure gradient from every face with a
/// fluid side and no solid side (`q = 0` in air and outside an open box).
/// Visits only the faces of fluid cells: each cell's low faces, and its
/// high faces where the neighbour above is not fluid, so every face once.
pub(crate) fn add_gradient(
    grid: &mut MacGrid,
    sys: &PoissonSystem,
    q: &[f64],
    masks: &[Vec<u8>; 3],
) {
    let d = grid.dims;
    for c in 0..3 {
        let fd = face_dims(d, c);
        let fstride = [1, fd[0], fd[0] * fd[1]][c];
        let u = &mut grid.u[c];
        let mask = &masks[c];
        let (mut i, mut j, mut k) = (0usize, 0usize, 0usize);
        let mut last = 0usize;
        for (r, &cell) in sys.cells.iter().enumerate() {
            let cell = cell as usize;
            let step = cell - last;
            last = cell;
            walk(&mut i, &mut j, &mut k, step, d);
            let lo_face = i + fd[0] * (j + fd[1] * k);
            let nb = sys.nbr[r];
            // low face: between the lower neighbour (fluid, air or outside) and r
            if mask[lo_face] == FACE_FLUID {
                let qa = if nb[2 * c] != NONE {
                    q[nb[2 * c] as usize]
                } else {
                    0.0
                };
                u[lo_face] -= q[r] - qa;
            }
            // high face, unless the upper neighbour is fluid (it owns it)
            if nb[2 * c + 1] == NONE {
                let hi_face = lo_face + fstride;
                if mask[hi_face] == FACE_FLUID {
                    u[hi_face] -= 0.0 - q[r];
                }
            }
        }
    }
}

/// Advances the cell coordinates `(i, j, k)` by `step` cells in x-fastest order
/// without dividing (the cell lists are sorted, so steps are small).
fn walk(i: &mut usize, j: &mut usize, k: &mut usize, mut step: usize, dims: [usize; 3]) {
    while step > 0 {
        let room = dims[0] - 1 - *i;
        if step <= room {
            *i += step;
            step = 0;
        } else {
            step -= room + 1;
            *i = 0;
            *j += 1;
            if *j == dims[1] {
                *j = 0;
                *k += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::util::Rng;

    #[test]
    fn chained_sweeps_match_the_textbook_mic0_sweeps() {
        // a small box with solid and air cells scattered through it
        let dims = [7, 5, 4];
        let mut rng = Rng::new(11);
        let cells: Vec<CellType> = (0..dims.iter().product::<usize>())
            .map(|_| match (rng.next_f32() * 10.0) as u32 {
                0 => CellType::Solid,
                1 => CellType::Air,
                _ => CellType::Fluid,
            })
            .collect();
        for closed in [true, false] {
            let sys = PoissonSystem::new(dims, &cells, closed);
            let n = sys.len();
            assert!(n > 80, "{n} unknowns");
            let p = form_preconditioner(&sys, 0.97, 0.25);
            let r: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0) as f64).collect();
            let mut want = vec![0.0; n];
            apply_preconditioner(&sys, &p, &r, &mut want);
            let mut rp = r.clone();
            rp.push(0.0);
            let mut got = vec![0.0; n + 1];
            let d = ChainMic::new(&sys, &p).apply(&padded_neighbours(&sys), &rp, &mut got);
            let scale = max_abs(&want);
            let err = want
                .iter()
                .zip(&got)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            println!("closed={closed}: {n} unknowns, max |difference| {err:e} (of {scale:e})");
            assert!(err <= 1e-12 * scale, "sweeps differ by {err:e}");
            assert_eq!(got[n], 0.0, "padding entry written");
            let d_want: f64 = want.iter().zip(&r).map(|(a, b)| a * b).sum();
            assert!(
                (d - d_want).abs() <= 1e-12 * d_want.abs(),
                "{d} vs {d_want}"
            );
        }
    }
}
