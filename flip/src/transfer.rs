//! Particle/grid transfer stages: `barify` (grid-local coordinates),
//! `accumulate` (particle-to-grid as a gather over sorted particles),
//! `save_velocities`/`get_velocity_update` and `update_from_grid`
//! (grid-to-particle FLIP/PIC blend via `trilerp_velocities`).

use rayon::prelude::*;

use crate::grid::{face_dims, ffloor, GridFrame, MacGrid, Stencil};
use crate::particles::Particles;

/// Grid-local particle coordinates (cells) and velocities (cells/s), in the
/// sorted particle order.
#[derive(Debug, Clone, Default)]
pub(crate) struct Local {
    pub x: [Vec<f32>; 3],
    pub v: [Vec<f32>; 3],
}

/// `barify`: world to grid-local coordinates and grid-unit velocities.
pub(crate) fn barify(p: &Particles, frame: &GridFrame) -> Local {
    let o = frame.origin();
    let ih = 1.0 / frame.cell_size;
    let conv =
        |src: &[f32], off: f32| -> Vec<f32> { src.par_iter().map(|&x| (x - off) * ih).collect() };
    let ((x0, x1), (x2, (v0, (v1, v2)))) = rayon::join(
        || rayon::join(|| conv(&p.px, o[0]), || conv(&p.py, o[1])),
        || {
            rayon::join(
                || conv(&p.pz, o[2]),
                || {
                    rayon::join(
                        || conv(&p.vx, 0.0),
                        || rayon::join(|| conv(&p.vy, 0.0), || conv(&p.vz, 0.0)),
                    )
                },
            )
        },
    );
    Local {
        x: [x0, x1, x2],
        v: [v0, v1, v2],
    }
}

/// Layer-wise gather of particle quantities onto sample points with a
/// trilinear (tent) kernel.
///
/// Samples lie at `index + offset` along each axis, on a grid of
/// `out_dims`. Each output z-layer of samples is owned by one task, which
/// reads the (contiguous, because sorted) runs of particles of the cell
/// layers that can reach it, in a fixed order, and accumulates them into
/// its own layer; no atomics, bit-identical for any thread count. With
/// `clamp`, weight that would fall on samples outside the grid is added to
/// the nearest sample inside (mass conserving at the walls). Returns the
/// weighted sums per channel and the weight sums.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gather<const N: usize>(
    dims: [usize; 3],
    out_dims: [usize; 3],
    offset: [f32; 3],
    clamp: bool,
    cell_start: &[u32],
    x: &[Vec<f32>; 3],
    channels: [&[f32]; N],
) -> ([Vec<f64>; N], Vec<f64>) {
    let (nx, ny, nz) = (out_dims[0], out_dims[1], out_dims[2]);
    let layer = nx * ny;
    let cells_per_layer = dims[0] * dims[1];
    // padded layer buffers: one ghost sample on each side in x and y, so
    // the inner loop needs no bounds checks
    let px_n = nx + 2;
    let py_n = ny + 2;
    let per_layer: Vec<(Vec<f64>, [Vec<f64>; N])> = (0..nz)
        .into_par_iter()
        .map(|fk| {
            let mut wacc = vec![0.0f64; px_n * py_n];
            let mut acc: [Vec<f64>; N] = std::array::from_fn(|_| vec![0.0f64; px_n * py_n]);
            let pz = fk as f32 + offset[2];
            let klo = (ffloor(pz - 1.0) as isize).max(0);
            let khi = (-ffloor(-(pz + 1.0)) as isize - 1).min(dims[2] as isize - 1);
            let zlo = clamp && fk == 0;
            let zhi = clamp && fk + 1 == nz;
            let tent = |d: f32| (1.0 - d.abs()).max(0.0);
            for k in klo..=khi {
                let k = k as usize;
                let s = cell_start[k * cells_per_layer] as usize;
                let e = cell_start[(k + 1) * cells_per_layer] as usize;
                let xs = &x[0][s..e];
                let ys = &x[1][s..e];
                let zs = &x[2][s..e];
                let ch: [&[f32]; N] = std::array::from_fn(|c| &channels[c][s..e]);
                for p in 0..xs.len() {
                    let mut wz = tent(zs[p] - pz);
                    if zlo {
                        wz += tent(zs[p] - (pz - 1.0));
                    }
                    if zhi {
                        wz += tent(zs[p] - (pz + 1.0));
                    }
                    if wz <= 0.0 {
                        continue;
                    }
                    // +1: padded coordinates; particles are inside the grid,
                    // so the values are positive and truncation is floor
                    let xf = xs[p] - offset[0] + 1.0;
                    let yf = ys[p] - offset[1] + 1.0;
                    let i0 = (xf as i32 as usize).min(px_n - 2);
                    let j0 = (yf as i32 as usize).min(py_n - 2);
                    let tx = (xf - i0 as f32) as f64;
                    let ty = (yf - j0 as f32) as f64;
                    let wz = wz as f64;
                    let w00 = (1.0 - tx) * (1.0 - ty) * wz;
                    let w10 = tx * (1.0 - ty) * wz;
                    let w01 = (1.0 - tx) * ty * wz;
                    let w11 = tx * ty * wz;
                    let o = j0 * px_n + i0;
                    let cell = &mut wacc[o..o + px_n + 2];
                    cell[0] += w00;
                    cell[1] += w10;
                    cell[px_n] += w01;
                    cell[px_n + 1] += w11;
                    for c in 0..N {
                        let v = ch[c][p] as f64;
                        let a = &mut acc[c][o..o + px_n + 2];
                        a[0] += w00 * v;
                        a[1] += w10 * v;
                        a[px_n] += w01 * v;
                        a[px_n + 1] += w11 * v;
                    }
                }
            }
            // fold (clamp) or drop the ghost samples
            let crop = |buf: &mut Vec<f64>| -> Vec<f64> {
                if clamp {
                    for j in 0..py_n {
                        let r = j * px_n;
                        buf[r + 1] += buf[r];
                        buf[r + px_n - 2] += buf[r + px_n - 1];
                    }
                    for i in 0..px_n {
                        buf[px_n + i] += buf[i];
                        buf[(py_n - 2) * px_n + i] += buf[(py_n - 1) * px_n + i];
                    }
                }
                let mut out = Vec::with_capacity(nx * ny);
                for j in 1..=ny {
                    out.extend_from_slice(&buf[j * px_n + 1..j * px_n + 1 + nx]);
                }
                out
            };
            let w = crop(&mut wacc);
            let a: [Vec<f64>; N] = std::array::from_fn(|c| crop(&mut acc[c]));
            (w, a)
        })
        .collect();
    let mut w_out = Vec::with_capacity(layer * nz);
    let mut outs: [Vec<f64>; N] = std::array::from_fn(|_| Vec::with_capacity(layer * nz));
    for (w, a) in per_layer {
        w_out.extend_from_slice(&w);
        for c in 0..N {
            outs[c].extend_from_slice(&a[c]);
        }
    }
    (outs, w_out)
}

/// `accumulate`: particle velocities to the MAC grid (normalised weighted
/// average per face; faces without weight get 0).
pub(crate) fn accumulate(dims: [usize; 3], cell_start: &[u32], local: &Local) -> MacGrid {
    let mut grid = MacGrid::new(dims);
    for c in 0..3 {
        let mut off = [0.5f32; 3];
        off[c] = 0.0;
        let ([sum], w) = gather(
            dims,
            face_dims(dims, c),
            off,
            false,
            cell_start,
            &local.x,
            [&local.v[c]],
        );
        grid.u[c] = sum
            .par_iter()
            .zip(w.par_iter())
            .map(|(&s, &w)| if w > 1e-9 { s / w } else { 0.0 })
            .collect();
    }
    grid
}

/// Weight sums per cell and, for gas, (temperature, density) per cell.
pub(crate) type Centres = (Vec<f64>, Option<(Vec<f64>, Vec<f64>)>);

/// Cell-centred gather with clamped (mass-conserving) stencils: returns the
/// weight sum per cell (particle count density) and, for gas, the weighted
/// average temperature and smoke density (ambient / 0 where no particle
/// reaches).
pub(crate) fn accumulate_centres(
    dims: [usize; 3],
    cell_start: &[u32],
    local: &Local,
    p: &Particles,
    ambient: Option<f32>,
) -> Centres {
    match ambient {
        None => {
            let ([], w) = gather::<0>(dims, dims, [0.5; 3], true, cell_start, &local.x, []);
            (w, None)
        }
        Some(ambient) => {
            let ([t, d], w) = gather(
                dims,
                dims,
                [0.5; 3],
                true,
                cell_start,
                &local.x,
                [&p.temperature, &p.density],
            );
            let t = t
                .par_iter()
                .zip(w.par_iter())
                .map(|(&s, &w)| if w > 1e-9 { s / w } else { ambient as f64 })
                .collect();
            let d = d
                .par_iter()
                .zip(w.par_iter())
                .map(|(&s, &w)| if w > 1e-9 { s / w } else { 0.0 })
                .collect();
            (w, Some((t, d)))
        }
    }
}

/// `get_velocity_update`: `new - old` per face.
pub(crate) fn velocity_update(new: &MacGrid, old: &MacGrid) -> MacGrid {
    let mut d = MacGrid::new(new.dims);
    for c in 0..3 {
        d.u[c] = new.u[c]
            .par_iter()
            .zip(old.u[c].par_iter())
            .map(|(a, b)| a - b)
            .collect();
    }
    d
}

/// `update_from_grid`: FLIP/PIC blend of the particle velocities with
/// `trilerp_velocities` of the new grid and of its change. Returns the new
/// grid velocity at each particle (cells/s), the first RK2 sample of the
/// advection.
pub(crate) fn update_from_grid(
    p: &mut Particles,
    local: &Local,
    new: &MacGrid,
    delta: &MacGrid,
    blend: f32,
    cell_size: f32,
) -> Vec<[f32; 3]> {
    let h = cell_size as f64;
    let b = blend as f64;
    let (lx, ly, lz) = (&local.x[0], &local.x[1], &local.x[2]);
    let mut gv = vec![[0f32; 3]; p.len()];
    p.vx.par_iter_mut()
        .zip(p.vy.par_iter_mut())
        .zip(p.vz.par_iter_mut())
        .zip(gv.par_iter_mut())
        .enumerate()
        .for_each(|(i, (((vx, vy), vz), g))| {
            let st = Stencil::new(new.dims, [lx[i], ly[i], lz[i]]);
            let un = st.velocity(new);
            let du = st.velocity(delta);
            let old = [*vx as f64, *vy as f64, *vz as f64];
            let mut out = [0f32; 3];
            for a in 0..3 {
                out[a] = (b * (old[a] + du[a] * h) + (1.0 - b) * un[a] * h) as f32;
            }
            *vx = out[0];
            *vy = out[1];
            *vz = out[2];
            *g = [un[0] as f32, un[1] as f32, un[2] as f32];
        });
    gv
}
