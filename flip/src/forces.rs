//! Grid forces: `add_gravity`, buoyancy, `vorticity` and
//! `vorticity_force` (confinement), and the world-to-grid force scaling
//! that keeps forces constant in world units when the grid zooms.

use rayon::prelude::*;

use crate::grid::{cell_index, face_dims, CellType, MacGrid, Region};

/// Converts a world acceleration (units/s^2) to grid units (cells/s^2) for
/// cell size `h`.
///
/// LBP2's grid tracked the camera at a fixed resolution, so zooming changed
/// the world size of a cell; "have to fake it to make gravity appear
/// constant". Here the solver works in cells, so every world force is
/// divided by the current cell size each step: a zoom changes `h` and the
/// grid-unit gravity with it, and the world-space motion is unchanged.
#[inline]
pub fn world_to_grid_accel(a: [f32; 3], h: f32) -> [f64; 3] {
    let ih = 1.0 / h as f64;
    [a[0] as f64 * ih, a[1] as f64 * ih, a[2] as f64 * ih]
}

/// `add_gravity`: uniform acceleration (grid units) on every face of `region`.
pub(crate) fn add_uniform(grid: &mut MacGrid, accel: [f64; 3], dt: f64, region: &Region) {
    let d = grid.dims;
    for c in 0..3 {
        let dv = accel[c] * dt;
        if dv == 0.0 {
            continue;
        }
        let fd = face_dims(d, c);
        let (ri, rj, rk) = (region.faces(c, 0), region.faces(c, 1), region.faces(c, 2));
        for k in rk.clone() {
            for j in rj.clone() {
                let row = fd[0] * (j + fd[1] * k);
                for u in &mut grid.u[c][row + ri.start..row + ri.end] {
                    *u += dv;
                }
            }
        }
    }
}

/// Adds a cell-centred force field `f` (grid units, three components per
/// cell) to the faces between non-solid cells, averaging the two sides.
fn add_centred(grid: &mut MacGrid, cells: &[CellType], f: &[[f64; 3]], dt: f64) {
    let d = grid.dims;
    for c in 0..3 {
        let fd = face_dims(d, c);
        grid.u[c]
            .par_chunks_mut(fd[0])
            .enumerate()
            .for_each(|(row, urow)| {
                let j = row % fd[1];
                let k = row / fd[1];
                for (i, u) in urow.iter_mut().enumerate() {
                    let hi = [i, j, k];
                    let mut acc = 0.0;
                    let mut n = 0.0;
                    if hi[c] > 0 {
                        let mut lo = hi;
                        lo[c] -= 1;
                        let ci = cell_index(d, lo[0], lo[1], lo[2]);
                        if cells[ci] != CellType::Solid {
                            acc += f[ci][c];
                            n += 1.0;
                        }
                    }
                    if hi[c] < d[c] {
                        let ci = cell_index(d, hi[0], hi[1], hi[2]);
                        if cells[ci] != CellType::Solid {
                            acc += f[ci][c];
                            n += 1.0;
                        }
                    }
                    if n > 0.0 {
                        *u += dt * acc / n;
                    }
                }
            });
    }
}

/// Buoyancy `(-alpha * density + beta * (T - T_ambient)) * up`, given in
/// world acceleration and converted to grid units with `h`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn add_buoyancy(
    grid: &mut MacGrid,
    cells: &[CellType],
    temperature: &[f64],
    density: &[f64],
    up: [f32; 3],
    alpha: f32,
    beta: f32,
    ambient: f32,
    h: f32,
    dt: f64,
) {
    let n = crate::util::len3(up).max(1e-12);
    let upg = [up[0] / n, up[1] / n, up[2] / n];
    let ih = 1.0 / h as f64;
    let f: Vec<[f64; 3]> = temperature
        .par_iter()
        .zip(density.par_iter())
        .map(|(&t, &d)| {
            let s = (-(alpha as f64) * d + beta as f64 * (t - ambient as f64)) * ih;
            [s * upg[0] as f64, s * upg[1] as f64, s * upg[2] as f64]
        })
        .collect();
    add_centred(grid, cells, &f, dt);
}

/// Cell-centred velocity (average of the two faces per axis).
fn centred_velocity(grid: &MacGrid, i: usize, j: usize, k: usize) -> [f64; 3] {
    let d = grid.dims;
    let u0 = i + (d[0] + 1) * (j + d[1] * k);
    let v0 = i + d[0] * (j + (d[1] + 1) * k);
    let w0 = i + d[0] * (j + d[1] * k);
    [
        0.5 * (grid.u[0][u0] + grid.u[0][u0 + 1]),
        0.5 * (grid.u[1][v0] + grid.u[1][v0 + d[0]]),
        0.5 * (grid.u[2][w0] + grid.u[2][w0 + d[0] * d[1]]),
    ]
}

/// `vorticity`: cell-centred curl of the velocity (1/s, central
/// differences of centred velocities, one-sided at the grid edges and beside
/// a solid cell, whose centred velocity is the wall's, not the fluid's).
pub fn vorticity(grid: &MacGrid, cells: &[CellType]) -> Vec<[f64; 3]> {
    let d = grid.dims;
    let n = d[0] * d[1] * d[2];
    let cv: Vec<[f64; 3]> = (0..n)
        .into_par_iter()
        .map(|c| {
            let i = c % d[0];
            let j = (c / d[0]) % d[1];
            let k = c / (d[0] * d[1]);
            centred_velocity(grid, i, j, k)
        })
        .collect();
    (0..n)
        .into_par_iter()
        .map(|c| {
            let q = [c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1])];
            let open = |a: usize, at: usize| {
                let mut qa = q;
                qa[a] = at;
                cells[cell_index(d, qa[0], qa[1], qa[2])] != CellType::Solid
            };
            // derivative of component comp along axis a
            let deriv = |comp: usize, a: usize| -> f64 {
                let lo = if q[a] > 0 && open(a, q[a] - 1) {
                    q[a] - 1
                } else {
                    q[a]
                };
                let hi = if q[a] + 1 < d[a] && open(a, q[a] + 1) {
                    q[a] + 1
                } else {
                    q[a]
                };
                let mut ql = q;
                ql[a] = lo;
                let mut qh = q;
                qh[a] = hi;
                let span = (hi - lo) as f64;
                if span == 0.0 {
                    return 0.0;
                }
                (cv[cell_index(d, qh[0], qh[1], qh[2])][comp]
                    - cv[cell_index(d, ql[0], ql[1], ql[2])][comp])
                    / span
            };
            [
                deriv(2, 1) - deriv(1, 2),
                deriv(0, 2) - deriv(2, 0),
                deriv(1, 0) - deriv(0, 1),
            ]
        })
        .collect()
}

/// Total enstrophy `sum |omega|^2` over non-solid cells (grid units, 1/s^2
/// per cell).
pub fn enstrophy(grid: &MacGrid, cells: &[CellType]) -> f64 {
    let w = vorticity(grid, cells);
    let parts: Vec<f64> = w
        .par_chunks(crate::util::SUM_CHUNK)
        .zip(cells.par_chunks(crate::util::SUM_CHUNK))
        .map(|(w, c)| {
            w.iter()
                .zip(c)
                .filter(|(_, &t)| t != CellType::Solid)
                .map(|(o, _)| o[0] * o[0] + o[1] * o[1] + o[2] * o[2])
                .sum::<f64>()
        })
        .collect();
    parts.iter().sum()
}

/// `vorticity_force`: confinement `epsilon * (N x omega)` in grid units
/// (cells/s^2) with `N = grad|omega| / |grad|omega||` (Fedkiw, Stam & Jensen
/// 2001); the caller turns the world form `epsilon * h * (N x omega)` into
/// grid units. `|omega|` and its gradient are taken over the non-solid cells
/// only: a solid cell's velocity is the wall's, not the gas's.
/// Returns the largest vorticity magnitude it met in a non-solid cell (1/s),
/// 0 when `epsilon` is 0.
pub(crate) fn add_vorticity_confinement(
    grid: &mut MacGrid,
    cells: &[CellType],
    epsilon: f64,
    dt: f64,
) -> f64 {
    if epsilon <= 0.0 {
        return 0.0;
    }
    let w = vorticity(grid, cells);
    let (f, max) = confinement_force(grid.dims, cells, &w, epsilon);
    add_centred(grid, cells, &f, dt);
    max
}

/// The confinement force per cell (grid units) from the vorticity `w`, and the
/// largest `|omega|` of a non-solid cell: the part of
/// [`add_vorticity_confinement`] after the curl.
fn confinement_force(
    d: [usize; 3],
    cells: &[CellType],
    w: &[[f64; 3]],
    epsilon: f64,
) -> (Vec<[f64; 3]>, f64) {
    let mag: Vec<f64> = w
        .par_iter()
        .map(|o| (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt())
        .collect();
    let n = d[0] * d[1] * d[2];
    let eps = epsilon;
    let f: Vec<[f64; 3]> = (0..n)
        .into_par_iter()
        .map(|c| {
            if cells[c] == CellType::Solid {
                return [0.0; 3];
            }
            let q = [c % d[0], (c / d[0]) % d[1], c / (d[0] * d[1])];
            let mut g = [0.0f64; 3];
            for a in 0..3 {
                // central where both neighbours are gas, one-sided beside a
                // solid cell or the grid's edge
                let open = |at: usize| {
                    let mut qa = q;
                    qa[a] = at;
                    cells[cell_index(d, qa[0], qa[1], qa[2])] != CellType::Solid
                };
                let lo = if q[a] > 0 && open(q[a] - 1) {
                    q[a] - 1
                } else {
                    q[a]
                };
                let hi = if q[a] + 1 < d[a] && open(q[a] + 1) {
                    q[a] + 1
                } else {
                    q[a]
                };
                if hi == lo {
                    continue;
                }
                let mut ql = q;
                ql[a] = lo;
                let mut qh = q;
                qh[a] = hi;
                g[a] = (mag[cell_index(d, qh[0], qh[1], qh[2])]
                    - mag[cell_index(d, ql[0], ql[1], ql[2])])
                    / (hi - lo) as f64;
            }
            let gl = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
            if gl < 1e-9 {
                return [0.0; 3];
            }
            let nn = [g[0] / gl, g[1] / gl, g[2] / gl];
            let o = w[c];
            [
                eps * (nn[1] * o[2] - nn[2] * o[1]),
                eps * (nn[2] * o[0] - nn[0] * o[2]),
                eps * (nn[0] * o[1] - nn[1] * o[0]),
            ]
        })
        .collect();
    let max = mag
        .iter()
        .zip(cells)
        .filter(|(_, &t)| t != CellType::Solid)
        .map(|(&m, _)| m)
        .fold(0.0, f64::max);
    (f, max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vorticity_beside_a_solid_cell_ignores_the_solids_velocity() {
        // a shear flow u_x = j (1/s) on a 6x6x3 grid, so curl_z = -du_x/dy = -1,
        // with a solid cell at (3, 3, 1) whose faces are the wall's, 0
        let d = [6usize, 6, 3];
        let mut grid = MacGrid::new(d);
        for k in 0..d[2] {
            for j in 0..d[1] {
                for i in 0..=d[0] {
                    grid.u[0][i + (d[0] + 1) * (j + d[1] * k)] = j as f64;
                }
            }
        }
        let (ux, s) = (
            |i: usize, j: usize, k: usize| i + (d[0] + 1) * (j + d[1] * k),
            [3, 3, 1],
        );
        grid.u[0][ux(s[0], s[1], s[2])] = 0.0;
        grid.u[0][ux(s[0] + 1, s[1], s[2])] = 0.0;
        let mut cells = vec![CellType::Fluid; d[0] * d[1] * d[2]];
        cells[cell_index(d, s[0], s[1], s[2])] = CellType::Solid;
        let w = vorticity(&grid, &cells);
        let curl_z = |i, j, k| w[cell_index(d, i, j, k)][2];
        // below and above the solid: one-sided differences through the gas give
        // the shear's -1; central ones through the wall's 0 gave +0.5 and -2.5
        assert_eq!(curl_z(3, 2, 1), -1.0);
        assert_eq!(curl_z(3, 4, 1), -1.0);
        // beside it in x, and away from it, central differences as before
        assert_eq!(curl_z(2, 3, 1), -1.0);
        assert_eq!(curl_z(4, 3, 1), -1.0);
        assert_eq!(curl_z(1, 2, 0), -1.0);
        // the same grid with that cell counted as gas: the central difference
        // reads the zeroed faces, as one through the solid did before
        let open = vorticity(&grid, &vec![CellType::Fluid; d[0] * d[1] * d[2]]);
        assert_eq!(open[cell_index(d, 3, 2, 1)][2], 0.5);
    }

    #[test]
    fn confinement_skips_solid_cells_in_its_gradient_and_its_maximum() {
        // omega = (0, 0, 1 + i) on a 5x4x3 grid: |omega| grows along x, so N = +x
        // and N x omega = (0, -(1 + i), 0), times epsilon 2
        let d = [5usize, 4, 3];
        let n = d[0] * d[1] * d[2];
        let mut w: Vec<[f64; 3]> = (0..n)
            .map(|c| [0.0, 0.0, 1.0 + (c % d[0]) as f64])
            .collect();
        let mut cells = vec![CellType::Fluid; n];
        let s = cell_index(d, 2, 1, 1);
        cells[s] = CellType::Solid;
        let (f, max) = confinement_force(d, &cells, &w, 2.0);
        for (c, fc) in f.iter().enumerate() {
            let want = if c == s {
                [0.0; 3]
            } else {
                [0.0, -2.0 * (1.0 + (c % d[0]) as f64), 0.0]
            };
            assert_eq!(*fc, want, "cell {c}");
        }
        assert_eq!(max, 5.0);
        // a solid cell's |omega|, 0 (against the slope) or huge, changes neither
        // the force beside it nor the maximum
        for ws in [0.0, -1e6] {
            w[s] = [0.0, 0.0, ws];
            assert_eq!(confinement_force(d, &cells, &w, 2.0), (f.clone(), max));
        }
        // the same cell counted as gas: at 0 the central gradient beside it turns
        // N to -x and the force over; at 1e6 it is the maximum
        cells[s] = CellType::Fluid;
        w[s] = [0.0; 3];
        let (open, _) = confinement_force(d, &cells, &w, 2.0);
        assert_eq!(open[cell_index(d, 1, 1, 1)], [0.0, 4.0, 0.0]);
        w[s] = [0.0, 0.0, -1e6];
        assert_eq!(confinement_force(d, &cells, &w, 2.0).1, 1e6);
    }
}
