//! Particle/grid transfer stages: `barify` (grid-local coordinates),
//! `accumulate` (particle-to-grid over sorted particles, without atomics),
//! `save_velocities`/`get_velocity_update` and `update_from_grid`
//! (grid-to-particle FLIP/PIC blend via `trilerp_velocities`).

use rayon::prelude::*;

use crate::grid::{ffloor, GridFrame, MacGrid, Stencil, StencilShape};
use crate::particles::Particles;

/// Grid-local particle coordinates (cells) and velocities (cells/s), in the
/// sorted particle order.
#[derive(Debug, Clone, Default)]
pub(crate) struct Local {
    pub x: [Vec<f32>; 3],
    pub v: [Vec<f32>; 3],
}

impl Local {
    /// The positions and velocities of the particles `range`, per axis.
    pub(crate) fn run(&self, range: std::ops::Range<usize>) -> ([&[f32]; 3], [&[f32]; 3]) {
        let (x, v) = (&self.x, &self.v);
        (
            [0, 1, 2].map(|c| &x[c][range.clone()]),
            [0, 1, 2].map(|c| &v[c][range.clone()]),
        )
    }
}

/// Particles per task of the streaming stages that touch many arrays
/// at once (one parallel region for all of them).
pub(crate) const STREAM_CHUNK: usize = 4096;

/// Particles per task of the per-particle stencil stages (G2P, advection):
/// small enough that a worker that wakes late still finds a fair share
/// (16 tasks for the talk's 16384 particles).
pub(crate) const PARTICLE_CHUNK: usize = 1024;

/// `barify`: world to grid-local coordinates and grid-unit velocities (one
/// parallel pass over fixed chunks writing all six streams).
pub(crate) fn barify(p: &Particles, frame: &GridFrame) -> Local {
    let o = frame.origin();
    let ih = 1.0 / frame.cell_size;
    let n = p.len();
    let mut out: [Vec<f32>; 6] = std::array::from_fn(|_| vec![0.0f32; n]);
    let src: [(&[f32], f32); 6] = [
        (&p.px, o[0]),
        (&p.py, o[1]),
        (&p.pz, o[2]),
        (&p.vx, 0.0),
        (&p.vy, 0.0),
        (&p.vz, 0.0),
    ];
    let mut pieces: Vec<Vec<&mut [f32]>> =
        (0..n.div_ceil(STREAM_CHUNK)).map(|_| Vec::new()).collect();
    for v in out.iter_mut() {
        for (k, c) in v.chunks_mut(STREAM_CHUNK).enumerate() {
            pieces[k].push(c);
        }
    }
    pieces.into_par_iter().enumerate().for_each(|(k, mut dst)| {
        let at = k * STREAM_CHUNK;
        for (d, (s, off)) in dst.iter_mut().zip(src.iter()) {
            let len = d.len();
            for (y, &x) in d.iter_mut().zip(&s[at..at + len]) {
                *y = (x - off) * ih;
            }
        }
    });
    let [x0, x1, x2, v0, v1, v2] = out;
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
                    let w = corner_weights(tx, ty, wz);
                    let o = j0 * px_n + i0;
                    add_corners(&mut wacc, o, px_n, w, None);
                    for c in 0..N {
                        add_corners(&mut acc[c], o, px_n, w, Some(ch[c][p] as f64));
                    }
                }
            }
            let w = crop(&mut wacc, px_n, py_n, nx, ny, clamp);
            let a: [Vec<f64>; N] =
                std::array::from_fn(|c| crop(&mut acc[c], px_n, py_n, nx, ny, clamp));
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

/// The bilinear weights of the samples (0,0), (1,0), (0,1), (1,1) for
/// fractions `tx`, `ty`, times the z weight `wz`.
#[inline(always)]
fn corner_weights(tx: f64, ty: f64, wz: f32) -> [f64; 4] {
    let wz = wz as f64;
    [
        (1.0 - tx) * (1.0 - ty) * wz,
        tx * (1.0 - ty) * wz,
        (1.0 - tx) * ty * wz,
        tx * ty * wz,
    ]
}

/// Adds the weights `w` (or `w * value`) to the 2x2 samples starting at
/// `o` of a padded layer `px_n` samples wide.
#[inline(always)]
fn add_corners(buf: &mut [f64], o: usize, px_n: usize, w: [f64; 4], value: Option<f64>) {
    let c = &mut buf[o..o + px_n + 2];
    match value {
        None => {
            c[0] += w[0];
            c[1] += w[1];
            c[px_n] += w[2];
            c[px_n + 1] += w[3];
        }
        Some(v) => {
            c[0] += w[0] * v;
            c[1] += w[1] * v;
            c[px_n] += w[2] * v;
            c[px_n + 1] += w[3] * v;
        }
    }
}

/// Folds (with `clamp`) or drops the ghost ring of a padded `px_n`-wide
/// layer buffer and returns the `nx * ny` samples inside.
fn crop(buf: &mut [f64], px_n: usize, py_n: usize, nx: usize, ny: usize, clamp: bool) -> Vec<f64> {
    let mut out = vec![0.0; nx * ny];
    crop_into(buf, px_n, py_n, nx, ny, clamp, &mut out);
    out
}

/// [`crop`] into `out` (`nx * ny` samples).
fn crop_into(
    buf: &mut [f64],
    px_n: usize,
    py_n: usize,
    nx: usize,
    ny: usize,
    clamp: bool,
    out: &mut [f64],
) {
    if clamp {
        for j in 0..py_n {
            let r = j * px_n;
            buf[r + 1] += buf[r];
            buf[r + nx] += buf[r + nx + 1];
        }
        for i in 0..px_n {
            buf[px_n + i] += buf[i];
            buf[ny * px_n + i] += buf[(ny + 1) * px_n + i];
        }
    }
    for (j, o) in (1..=ny).zip(out.chunks_exact_mut(nx)) {
        o.copy_from_slice(&buf[j * px_n + 1..j * px_n + 1 + nx]);
    }
}

/// `accumulate`: particle velocities to the MAC grid (normalised weighted
/// average per face; faces without weight get 0) and, with `density`, the
/// clamped cell-centred weight sums of [`accumulate_centres`] (up to
/// rounding) in the same pass.
///
/// The particles of cell layer `k` (sorted, so contiguous) reach the u, v
/// and density samples at centre heights `k - 1`, `k`, `k + 1` and the w
/// samples at face heights `k`, `k + 1`. So a block of two layers
/// `(2b, 2b + 1)` reaches centre heights `2b - 1 ..= 2b + 2`, and blocks
/// two apart never touch the same sample. The scatter runs in two phases,
/// even blocks then odd blocks: each task of a phase owns one block,
/// visits each of its particles once and adds its trilinear weights
/// straight into the padded output sums (a window of four centre layers
/// and three face layers that no other task of the phase touches). A
/// second pass normalises each output layer (and, for the density, folds
/// the weight that fell outside the grid back onto the wall samples). No
/// atomics: every sample receives its terms in the same order (by phase,
/// then by layer, then by particle) for any thread count, so the sums are
/// bit-identical. On the talk's 8 layers each phase is two equal tasks.
///
/// Precondition (what `barify` of particles keyed by `KeyRule` gives):
/// every particle of cell layer `k` lies inside the grid with
/// `k <= z < k + 1`.
pub(crate) fn accumulate(
    dims: [usize; 3],
    cell_start: &[u32],
    local: &Local,
    density: bool,
    simd: bool,
) -> (MacGrid, Option<Vec<f64>>) {
    let shape = Padded::new(dims);
    let [nx, ny, nz] = dims;
    let plen = shape.len();
    // padded z: centre heights m = -1..=nz at layer m + 1, face heights
    // m = 0..=nz at layer m
    let mut u = vec![[0.0f64; 2]; (nz + 2) * plen];
    let mut v = vec![[0.0f64; 2]; (nz + 2) * plen];
    let mut rho = vec![0.0f64; if density { (nz + 2) * plen } else { 0 }];
    let mut w = vec![[0.0f64; 2]; (nz + 1) * plen];
    for phase in 0..2 {
        // the blocks of this phase: layers (2b, 2b + 1) for b = phase,
        // phase + 2, ...
        let blocks: Vec<(usize, usize)> = (2 * phase..nz)
            .step_by(4)
            .map(|k0| (k0, (k0 + 2).min(nz)))
            .collect();
        let centre: Vec<(usize, usize)> = blocks.iter().map(|&(a, b)| (a, b - a + 2)).collect();
        let face: Vec<(usize, usize)> = blocks.iter().map(|&(a, b)| (a, b - a + 1)).collect();
        let us = windows_mut(&mut u, plen, &centre);
        let vs = windows_mut(&mut v, plen, &centre);
        let rs = if density {
            windows_mut(&mut rho, plen, &centre)
        } else {
            blocks.iter().map(|_| <&mut [f64]>::default()).collect()
        };
        let ws = windows_mut(&mut w, plen, &face);
        blocks
            .into_par_iter()
            .zip(us)
            .zip(vs)
            .zip(rs)
            .zip(ws)
            .for_each(|(((((k0, k1), u), v), rho), w)| {
                let mut win = Window { u, v, rho, w };
                for k in k0..k1 {
                    let s = cell_start[k * nx * ny] as usize;
                    let e = cell_start[(k + 1) * nx * ny] as usize;
                    win.scatter(&shape, k, (k - k0) * plen, local, s..e, simd);
                }
            });
    }
    // normalise each output layer straight into the grid's arrays
    let mut grid = MacGrid::new(dims);
    let mut rho_out = vec![0.0; if density { nx * ny * nz } else { 0 }];
    let [gu, gv, gw] = &mut grid.u;
    let outs = layered(gu, (nx + 1) * ny, nz + 1)
        .into_iter()
        .zip(layered(gv, nx * (ny + 1), nz + 1))
        .zip(layered(&mut rho_out, nx * ny, nz + 1))
        .zip(gw.chunks_mut(nx * ny))
        .map(|(((u, v), r), w)| OutputLayer { u, v, rho: r, w })
        .collect::<Vec<_>>();
    outs.into_par_iter()
        .enumerate()
        .for_each(|(m, mut out)| out.normalise(&shape, m, &u, &v, &rho, &w));
    (grid, density.then_some(rho_out))
}

/// `count` layers of `len` samples of `a`: the layers `a` has, then `None`.
fn layered(a: &mut [f64], len: usize, count: usize) -> Vec<Option<&mut [f64]>> {
    let mut l: Vec<_> = a.chunks_mut(len).map(Some).collect();
    l.resize_with(count, || None);
    l
}

/// Disjoint windows of `buf`, in layers of `plen` samples: one per
/// `(first layer, depth)` of `windows` (increasing, not overlapping).
fn windows_mut<'a, T>(
    mut buf: &'a mut [T],
    plen: usize,
    windows: &[(usize, usize)],
) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(windows.len());
    let mut at = 0;
    for &(k, depth) in windows {
        let (_, rest) = std::mem::take(&mut buf).split_at_mut(k * plen - at);
        let (win, rest) = rest.split_at_mut(depth * plen);
        out.push(win);
        buf = rest;
        at = (k + depth) * plen;
    }
    out
}

/// The padded z-layer shape every component shares in [`accumulate`]:
/// sample `(i, j)` at `(i + 1, j + 1)`, with room for the `nx + 1` / `ny + 1`
/// face samples and a ghost ring for the cell-centred stencils.
pub(crate) struct Padded {
    pub(crate) dims: [usize; 3],
    /// Row length.
    pub(crate) px_n: usize,
    /// Rows.
    pub(crate) py_n: usize,
}

impl Padded {
    fn new(dims: [usize; 3]) -> Self {
        Self {
            dims,
            px_n: dims[0] + 3,
            py_n: dims[1] + 3,
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.px_n * self.py_n
    }
}

/// The output sums one task of [`accumulate`] owns for the block of
/// particle layers `k0..k1`: `[weighted value, weight]` of u and v and the
/// density weight at centre heights `k0 - 1 + l` (`l` in
/// `0..k1 - k0 + 2`), and `[weighted value, weight]` of w at face heights
/// `k0 + l` (`l` in `0..k1 - k0 + 1`), each a padded layer.
pub(crate) struct Window<'a> {
    pub(crate) u: &'a mut [[f64; 2]],
    pub(crate) v: &'a mut [[f64; 2]],
    /// Empty without the density.
    pub(crate) rho: &'a mut [f64],
    pub(crate) w: &'a mut [[f64; 2]],
}

impl Window<'_> {
    /// Adds the particles `range` of cell layer `k`, whose lowest sample
    /// layer starts `base` samples into the window. With `simd`, the AVX2
    /// version (`simd::scatter`, bit-identical) runs where the CPU has it.
    fn scatter(
        &mut self,
        shape: &Padded,
        k: usize,
        base: usize,
        local: &Local,
        range: std::ops::Range<usize>,
        simd: bool,
    ) {
        debug_assert!(
            local.x[2][range.clone()]
                .iter()
                .all(|&z| z >= k as f32 && z < k as f32 + 1.0),
            "a particle of cell layer {k} lies outside it"
        );
        if simd && crate::simd::scatter(self, shape, k, base, local, range.clone()) {
            return;
        }
        let (px_n, plen) = (shape.px_n, shape.len());
        let density = !self.rho.is_empty();
        let ([xs, ys, zs], [us, vs, ws]) = local.run(range);
        for p in 0..xs.len() {
            let Taps {
                x,
                y,
                lo,
                tz_c,
                tz_f,
                o_u,
                o_v,
                o_c,
            } = Taps::at([xs[p], ys[p], zs[p]], k, base, shape);
            let zw_c = [(lo, 1.0 - tz_c), (lo + plen, tz_c)];
            let zw_f = [(base, 1.0 - tz_f), (base + plen, tz_f)];
            let xy_u = bilinear(x.face.1, y.centre.1);
            let xy_v = bilinear(x.centre.1, y.face.1);
            let xy_c = bilinear(x.centre.1, y.centre.1);
            let (u, v, w) = (us[p] as f64, vs[p] as f64, ws[p] as f64);
            for (lz, wz) in zw_c {
                add_pairs(&mut self.u[lz + o_u..], px_n, xy_u, wz, u);
                add_pairs(&mut self.v[lz + o_v..], px_n, xy_v, wz, v);
                if density {
                    add_weights(&mut self.rho[lz + o_c..], px_n, xy_c, wz);
                }
            }
            for (lz, wz) in zw_f {
                add_pairs(&mut self.w[lz + o_c..], px_n, xy_c, wz, w);
            }
        }
    }
}

/// One output z-layer of [`accumulate`], slices of the grid's arrays: u, v
/// and density at cell-centre height `m + 0.5` (`None` for the top layer
/// `m == nz`, and the density also without it), w at face height `m`.
struct OutputLayer<'a> {
    u: Option<&'a mut [f64]>,
    v: Option<&'a mut [f64]>,
    rho: Option<&'a mut [f64]>,
    w: &'a mut [f64],
}

impl OutputLayer<'_> {
    /// Normalises output layer `m` of the padded sums into the layer.
    fn normalise(
        &mut self,
        shape: &Padded,
        m: usize,
        u: &[[f64; 2]],
        v: &[[f64; 2]],
        rho: &[f64],
        w: &[[f64; 2]],
    ) {
        let [nx, ny, nz] = shape.dims;
        let (px_n, len) = (shape.px_n, shape.len());
        if let Some(out) = self.rho.as_deref_mut() {
            // the weight below the floor and above the top (centre
            // heights -1 and nz) folds onto the first and last layers
            let mut acc = rho[(m + 1) * len..(m + 2) * len].to_vec();
            for ghost in [(m == 0).then_some(0), (m + 1 == nz).then_some(nz + 1)]
                .into_iter()
                .flatten()
            {
                let g = &rho[ghost * len..(ghost + 1) * len];
                acc.iter_mut().zip(g).for_each(|(a, b)| *a += b);
            }
            crop_into(&mut acc, px_n, shape.py_n, nx, ny, true, out);
        }
        if let Some(out) = self.u.as_deref_mut() {
            normalise_pairs(&u[(m + 1) * len..(m + 2) * len], px_n, nx + 1, ny, out);
        }
        if let Some(out) = self.v.as_deref_mut() {
            normalise_pairs(&v[(m + 1) * len..(m + 2) * len], px_n, nx, ny + 1, out);
        }
        normalise_pairs(&w[m * len..(m + 1) * len], px_n, nx, ny, self.w);
    }
}

/// Sample indices and fractions of grid coordinate `x` on an axis of `n`
/// cells, in padded coordinates (sample `i` at `i + 1`).
pub(crate) struct AxisSamples {
    /// Lower face sample (faces at integer positions) and the fraction
    /// towards the next.
    pub(crate) face: (usize, f64),
    /// Lower cell-centred sample (centres at +0.5) and the fraction.
    pub(crate) centre: (usize, f64),
}

impl AxisSamples {
    /// Particles are inside the grid, so the padded coordinates are
    /// positive and truncation is floor.
    #[inline(always)]
    fn at(x: f32, n: usize) -> Self {
        let xf = x + 1.0;
        let xc = (x - 0.5) + 1.0;
        let i_f = (xf as i32 as usize).min(n + 1);
        let i_c = (xc as i32 as usize).min(n);
        Self {
            face: (i_f, (xf - i_f as f32) as f64),
            centre: (i_c, (xc - i_c as f32) as f64),
        }
    }
}

/// Where one particle of cell layer `k` lands in a [`Window`] whose
/// lowest sample layer starts at `base` (shared by the scalar and the AVX2
/// scatter, so both find the same samples and fractions).
pub(crate) struct Taps {
    /// Samples and fractions along x and y.
    pub(crate) x: AxisSamples,
    pub(crate) y: AxisSamples,
    /// Window index of the lower of the two centre-height layers the
    /// particle reaches (the upper one is a layer, `plen` samples, later).
    pub(crate) lo: usize,
    /// Fractions towards the upper centre-height and face-height layers.
    pub(crate) tz_c: f64,
    pub(crate) tz_f: f64,
    /// In-layer offsets of the u (face in x), v (face in y) and
    /// cell-centred (w, density) stencils.
    pub(crate) o_u: usize,
    pub(crate) o_v: usize,
    pub(crate) o_c: usize,
}

impl Taps {
    /// The taps of a particle at grid position `p` in cell layer `k`.
    #[inline(always)]
    pub(crate) fn at(p: [f32; 3], k: usize, base: usize, shape: &Padded) -> Self {
        let [nx, ny, _] = shape.dims;
        let (px_n, plen) = (shape.px_n, shape.len());
        let x = AxisSamples::at(p[0], nx);
        let y = AxisSamples::at(p[1], ny);
        // z: the particle sits in layer k; from `base`, the centre-height
        // samples of the next three window layers lie at k - 0.5, k + 0.5,
        // k + 1.5, the face samples of the next two at k, k + 1
        let kf = k as f32;
        let zc = p[2] - kf + 0.5;
        let lc = (zc as i32 as usize).min(1);
        Self {
            lo: base + lc * plen,
            tz_c: (zc - lc as f32) as f64,
            tz_f: (p[2] - kf) as f64,
            o_u: y.centre.0 * px_n + x.face.0,
            o_v: y.face.0 * px_n + x.centre.0,
            o_c: y.centre.0 * px_n + x.centre.0,
            x,
            y,
        }
    }
}

/// The bilinear weights of the samples (0,0), (1,0), (0,1), (1,1) for
/// fractions `tx`, `ty`.
#[inline(always)]
fn bilinear(tx: f64, ty: f64) -> [f64; 4] {
    [
        (1.0 - tx) * (1.0 - ty),
        tx * (1.0 - ty),
        (1.0 - tx) * ty,
        tx * ty,
    ]
}

/// Adds `[w * value, w]` with `w = xy[c] * wz` to the 2x2 samples at the
/// start of `buf` (rows `px_n` apart).
#[inline(always)]
fn add_pairs(buf: &mut [[f64; 2]], px_n: usize, xy: [f64; 4], wz: f64, value: f64) {
    let c = &mut buf[..px_n + 2];
    for (o, w) in [(0, xy[0]), (1, xy[1]), (px_n, xy[2]), (px_n + 1, xy[3])] {
        let w = w * wz;
        c[o][0] += w * value;
        c[o][1] += w;
    }
}

/// Adds the weights `xy[c] * wz` to the 2x2 samples at the start of `buf`.
#[inline(always)]
fn add_weights(buf: &mut [f64], px_n: usize, xy: [f64; 4], wz: f64) {
    let c = &mut buf[..px_n + 2];
    for (o, w) in [(0, xy[0]), (1, xy[1]), (px_n, xy[2]), (px_n + 1, xy[3])] {
        c[o] += w * wz;
    }
}

/// Weighted averages of the `mx * my` samples inside a padded pair layer
/// (`sum / weight`, 0 where no weight reaches), into `out`.
fn normalise_pairs(buf: &[[f64; 2]], px_n: usize, mx: usize, my: usize, out: &mut [f64]) {
    for (j, o) in (1..=my).zip(out.chunks_exact_mut(mx)) {
        for (x, &[s, w]) in o.iter_mut().zip(&buf[j * px_n + 1..j * px_n + 1 + mx]) {
            *x = if w > 1e-9 { s / w } else { 0.0 };
        }
    }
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

/// `get_velocity_update`: per face the pair `[new, new - old]`,
/// interleaved so that `trilerp_velocities` reads both through one stencil.
pub(crate) fn velocity_update(new: &MacGrid, old: &MacGrid) -> [Vec<[f64; 2]>; 3] {
    std::array::from_fn(|c| {
        new.u[c]
            .par_iter()
            .zip(old.u[c].par_iter())
            .map(|(&a, &b)| [a, a - b])
            .collect()
    })
}

/// `update_from_grid`: FLIP/PIC blend of the particle velocities with
/// `trilerp_velocities` of the new grid and of its change (`pairs`, from
/// [`velocity_update`]). Returns the new grid velocity at each particle
/// (cells/s, one stream per axis), the first RK2 sample of the advection.
/// With `simd`, runs the AVX2 kernel where the CPU has it (bit-identical,
/// see `simd`).
pub(crate) fn update_from_grid(
    p: &mut Particles,
    local: &Local,
    pairs: &[Vec<[f64; 2]>; 3],
    dims: [usize; 3],
    blend: f32,
    cell_size: f32,
    simd: bool,
) -> [Vec<f32>; 3] {
    let h = cell_size as f64;
    let b = blend as f64;
    let shape = StencilShape::new(dims);
    let mut gv: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0f32; p.len()]);
    const C: usize = PARTICLE_CHUNK;
    let [g0, g1, g2] = &mut gv;
    (
        p.vx.par_chunks_mut(C),
        p.vy.par_chunks_mut(C),
        p.vz.par_chunks_mut(C),
        g0.par_chunks_mut(C),
        g1.par_chunks_mut(C),
        g2.par_chunks_mut(C),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(t, (vx, vy, vz, g0, g1, g2))| {
            let m = g0.len();
            let r = t * C..t * C + m;
            let (lx, ly, lz) = (
                &local.x[0][r.clone()],
                &local.x[1][r.clone()],
                &local.x[2][r],
            );
            let (vx, vy, vz) = (&mut vx[..m], &mut vy[..m], &mut vz[..m]);
            let done = if simd {
                crate::simd::update_from_grid(
                    dims,
                    pairs,
                    [lx, ly, lz],
                    [&mut *vx, &mut *vy, &mut *vz],
                    [&mut *g0, &mut *g1, &mut *g2],
                    b,
                    h,
                )
            } else {
                0
            };
            for i in done..m {
                let st = Stencil::new(&shape, [lx[i], ly[i], lz[i]]);
                let [u0, d0] = st.apply_pair(0, &pairs[0]);
                let [u1, d1] = st.apply_pair(1, &pairs[1]);
                let [u2, d2] = st.apply_pair(2, &pairs[2]);
                let (un, du) = ([u0, u1, u2], [d0, d1, d2]);
                let old = [vx[i] as f64, vy[i] as f64, vz[i] as f64];
                let mut out = [0f32; 3];
                for a in 0..3 {
                    out[a] = (b * (old[a] + du[a] * h) + (1.0 - b) * un[a] * h) as f32;
                }
                vx[i] = out[0];
                vy[i] = out[1];
                vz[i] = out[2];
                g0[i] = un[0] as f32;
                g1[i] = un[1] as f32;
                g2[i] = un[2] as f32;
            }
        });
    gv
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::face_dims;
    use crate::util::Rng;

    fn tent(d: f64) -> f64 {
        (1.0 - d.abs()).max(0.0)
    }

    /// Random particles in grid coordinates, y in `ys`, z in the cell
    /// layers `layers`, sorted by cell, with the per-cell start offsets.
    fn sorted_particles(
        dims: [usize; 3],
        n: usize,
        seed: u64,
        ys: (f32, f32),
        layers: &[usize],
    ) -> (Local, Vec<u32>) {
        let mut rng = Rng::new(seed);
        let cell = |p: [f32; 3]| {
            let c = [0, 1, 2].map(|a| (p[a] as usize).min(dims[a] - 1));
            c[0] + dims[0] * (c[1] + dims[1] * c[2])
        };
        let mut ps: Vec<([f32; 3], [f32; 3])> = (0..n)
            .map(|i| {
                let k = layers[i % layers.len()] as f32;
                let x = [
                    rng.range(0.0, dims[0] as f32),
                    rng.range(ys.0, ys.1),
                    rng.range(k, k + 1.0).min(k + 0.999),
                ];
                let v = [0, 1, 2].map(|_| rng.range(-3.0, 3.0));
                (x, v)
            })
            .collect();
        ps.sort_by_key(|p| cell(p.0));
        let mut start = vec![0u32; dims.iter().product::<usize>() + 1];
        for p in &ps {
            start[cell(p.0) + 1] += 1;
        }
        for c in 1..start.len() {
            start[c] += start[c - 1];
        }
        let local = Local {
            x: [0, 1, 2].map(|a| ps.iter().map(|p| p.0[a]).collect()),
            v: [0, 1, 2].map(|a| ps.iter().map(|p| p.1[a]).collect()),
        };
        (local, start)
    }

    /// Checks [`accumulate`] against a direct sum over all particles and
    /// samples, and its bit-identity on 1 and 2 threads and without the
    /// density.
    fn check_accumulate(name: &str, dims: [usize; 3], local: &Local, start: &[u32]) {
        let n = local.x[0].len();
        let pos = |p: usize| [0, 1, 2].map(|a| local.x[a][p] as f64);
        // faces: weighted average of the particle velocity component
        let (grid, rho) = accumulate(dims, start, local, true, true);
        let mut worst = 0.0f64;
        for c in 0..3 {
            let fd = face_dims(dims, c);
            for k in 0..fd[2] {
                for j in 0..fd[1] {
                    for i in 0..fd[0] {
                        let s = [i, j, k].map(|q| q as f64);
                        let at = [0, 1, 2].map(|a| s[a] + if a == c { 0.0 } else { 0.5 });
                        let (mut sum, mut wsum) = (0.0, 0.0);
                        for p in 0..n {
                            let x = pos(p);
                            let w: f64 = (0..3).map(|a| tent(x[a] - at[a])).product();
                            sum += w * local.v[c][p] as f64;
                            wsum += w;
                        }
                        let want = if wsum > 1e-9 { sum / wsum } else { 0.0 };
                        let got = grid.u[c][i + fd[0] * (j + fd[1] * k)];
                        worst = worst.max((got - want).abs());
                    }
                }
            }
        }
        // cell centres: weight sums, weight outside the grid folded onto
        // the nearest cell inside
        let rho = rho.expect("density requested");
        let mut want = vec![0.0f64; rho.len()];
        for p in 0..n {
            let x = pos(p);
            let axis = |a: usize| {
                let t = x[a] - 0.5;
                let i0 = t.floor();
                let f = t - i0;
                let clampi = |i: f64| (i.max(0.0) as usize).min(dims[a] - 1);
                [(clampi(i0), 1.0 - f), (clampi(i0 + 1.0), f)]
            };
            for (i, wx) in axis(0) {
                for (j, wy) in axis(1) {
                    for (k, wz) in axis(2) {
                        want[i + dims[0] * (j + dims[1] * k)] += wx * wy * wz;
                    }
                }
            }
        }
        let worst_rho = want
            .iter()
            .zip(&rho)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let total: f64 = rho.iter().sum();
        println!(
            "{name}: max face error {worst:e}, max density error {worst_rho:e}, density total {total} for {n} particles"
        );
        // the transfer takes the fractions from f32 positions (a few cells,
        // so ~5e-7 of a cell): allow 1e-5 on speeds up to 3 cells/s and on
        // weight sums of a few particles
        assert!(worst < 1e-5, "{name}: face velocities differ by {worst:e}");
        assert!(
            worst_rho < 1e-5,
            "{name}: densities differ by {worst_rho:e}"
        );
        assert!(
            (total - n as f64).abs() < 1e-9,
            "{name}: density does not conserve mass"
        );
        // the same sums, bit for bit, on one and on two threads, with the
        // scalar scatter in place of the AVX2 one, and the same velocities
        // without the density
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let run = |threads: usize, density: bool, simd: bool| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| accumulate(dims, start, local, density, simd))
        };
        let (g1, r1) = run(1, true, true);
        let (g2, r2) = run(2, true, true);
        let (gs, rs) = run(2, true, false);
        let (g0, r0) = run(2, false, true);
        assert!(r0.is_none());
        assert_eq!(
            bits(rs.as_ref().unwrap()),
            bits(r1.as_ref().unwrap()),
            "{name}: scalar density"
        );
        for c in 0..3 {
            assert_eq!(
                bits(&gs.u[c]),
                bits(&grid.u[c]),
                "{name}: scalar component {c}"
            );
        }
        for c in 0..3 {
            assert_eq!(bits(&g1.u[c]), bits(&g2.u[c]), "{name}: component {c}");
            assert_eq!(bits(&g1.u[c]), bits(&grid.u[c]), "{name}: component {c}");
            assert_eq!(bits(&g0.u[c]), bits(&grid.u[c]), "{name}: component {c}");
        }
        assert_eq!(bits(&r1.unwrap()), bits(&r2.unwrap()), "{name}: density");
    }

    #[test]
    fn accumulate_matches_a_direct_trilinear_sum_for_any_thread_count() {
        // the AVX2 scatter against the scalar one needs AVX2 to mean anything
        #[cfg(target_arch = "x86_64")]
        assert!(
            crate::simd::avx2(),
            "this x86-64 CPU has no AVX2, so the AVX2 scatter cannot be checked here"
        );
        let dims = [6, 5, 4];
        let (local, start) = sorted_particles(dims, 400, 7, (0.0, 5.0), &[0, 1, 2, 3]);
        check_accumulate("filled box", dims, &local, &start);
        // a thin band of rows (most rows of each layer get nothing) and
        // empty layers 1 and 3
        let dims = [6, 9, 4];
        let (local, start) = sorted_particles(dims, 200, 8, (4.2, 5.6), &[0, 2]);
        check_accumulate("thin band, empty layers", dims, &local, &start);
        // seven layers: two blocks in each phase, the last one a single
        // layer
        let dims = [5, 4, 7];
        let (local, start) = sorted_particles(dims, 350, 10, (0.0, 4.0), &[0, 1, 2, 3, 4, 5, 6]);
        check_accumulate("seven layers", dims, &local, &start);
        // a single layer: both density folds land on it
        let dims = [5, 4, 1];
        let (local, start) = sorted_particles(dims, 150, 9, (0.0, 4.0), &[0]);
        check_accumulate("one layer", dims, &local, &start);
        // no particles at all
        let (local, start) = sorted_particles(dims, 0, 9, (0.0, 4.0), &[0]);
        check_accumulate("empty", dims, &local, &start);
    }
}
