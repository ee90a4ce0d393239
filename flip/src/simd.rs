//! AVX2 versions of four kernels: the grid-to-particle update
//! (`trilerp_velocities` + `update_from_grid`) and the grid velocity at the
//! advection's RK2 midpoints, four particles at a time with one `f64` lane
//! each; the particle-to-grid scatter, two neighbouring samples per
//! 256-bit add; and the Poisson matrix-vector product of the PCG, four
//! rows at a time.
//!
//! The stencils use no gather instructions: a particle's two x-neighbour
//! samples are adjacent in memory, so each stencil row is one plain load
//! per particle, and four such loads are transposed into lanes. The
//! product loads its x neighbours (always the adjacent unknowns) and any
//! run of four consecutive y or z neighbours, and gathers only the rest.
//! On the 2-core AMD EPYC (Zen 3) VM of the benchmark table this made
//! G2P about twice as fast as the gathering version, which was no faster
//! there than the scalar code (flip/README.md).
//!
//! They do the same IEEE operations in the same order as the scalar code
//! (no fused multiply-add, and Rust never contracts the scalar code into
//! one), so their results are bit for bit those of the scalar code: the
//! tests below, `transfer`'s `accumulate` test and `tests/pressure.rs`
//! check that. They run where the CPU has AVX2 (detected at run time) and
//! [`SimParams::simd`](crate::SimParams::simd) is on; elsewhere the scalar
//! code runs.
//!
//! Memory safety does not depend on the values: every lane's sample index
//! is clamped as an integer to the grid's last stencil position; the
//! kernels build the stencil shape from the grid's own dimensions and
//! check, before they start, that every axis has at least two cells, that
//! the face arrays have the lengths those dimensions give and that every
//! index fits an `i32`; the Poisson neighbour indices are checked once per
//! setup; the scatter's raw stores stay inside slices whose lengths are
//! asserted.

use crate::grid::{face_dims, MacGrid, StencilShape};
use crate::transfer::{Local, Padded, Window};

/// Particles per kernel call.
pub(crate) const LANES: usize = 4;

/// Whether this CPU runs the AVX2 kernels (the check is cached by std).
pub(crate) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Panics unless every axis of `dims` has at least two cells (so the last
/// stencil position has a sample after it) and each face array of
/// component `c` has the length `dims` gives it, with indices that fit an
/// `i32`: what keeps the clamped stencil loads in bounds.
fn check_lengths(dims: [usize; 3], lens: [usize; 3]) {
    assert!(
        dims.iter().all(|&d| d >= 2),
        "grid {dims:?}: every axis needs >= 2 cells"
    );
    for c in 0..3 {
        assert!(
            lens[c] <= i32::MAX as usize,
            "face array {c} too long for i32 indices"
        );
        let want: usize = face_dims(dims, c).iter().product();
        assert_eq!(
            lens[c], want,
            "face array {c} has {} samples, the grid shape needs {want}",
            lens[c]
        );
    }
}

/// The grid-to-particle update of the first `LANES * k` particles of a
/// chunk (the largest such count), with the AVX2 kernel; returns how many
/// it did, 0 without AVX2. Same contract as the scalar loop of
/// `transfer::update_from_grid`: `x` are the grid positions, `v` the
/// particle velocities (updated in place), `g` receives the new grid
/// velocity at each particle, per axis.
#[allow(clippy::too_many_arguments)]
pub(crate) fn update_from_grid(
    dims: [usize; 3],
    pairs: &[Vec<[f64; 2]>; 3],
    x: [&[f32]; 3],
    v: [&mut [f32]; 3],
    g: [&mut [f32]; 3],
    blend: f64,
    h: f64,
) -> usize {
    let m = x[0].len();
    assert!(
        x.iter().all(|s| s.len() == m)
            && v.iter().all(|s| s.len() == m)
            && g.iter().all(|s| s.len() == m)
    );
    if !avx2() {
        return 0;
    }
    check_lengths(dims, [pairs[0].len(), pairs[1].len(), pairs[2].len()]);
    let shape = StencilShape::new(dims);
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: AVX2 is present (checked above); the pair arrays have
        // the lengths of `dims`, the shape is built from `dims` (checked
        // above) and every slice has `m` elements.
        unsafe { x86::update_from_grid(&shape, pairs, x, v, g, blend, h) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (shape, v, blend, h);
        0
    }
}

/// Grid velocities (cells/s, as `f32`) of `grid` at `LANES` points, with
/// the AVX2 kernel: `out[a][l]` is component `a` at point `l`, exactly
/// `Stencil::new(shape, q).velocity(grid)` rounded to `f32` (for points
/// that are not NaN).
pub(crate) struct Velocity4<'a> {
    shape: StencilShape,
    grid: &'a MacGrid,
}

impl<'a> Velocity4<'a> {
    /// The kernel for `grid`, or `None` without AVX2.
    pub(crate) fn new(grid: &'a MacGrid) -> Option<Self> {
        if !avx2() {
            return None;
        }
        check_lengths(
            grid.dims,
            [grid.u[0].len(), grid.u[1].len(), grid.u[2].len()],
        );
        Some(Self {
            shape: StencilShape::new(grid.dims),
            grid,
        })
    }

    /// The velocity at the points `q[a][l]` (axis `a`, lane `l`, cells).
    #[inline]
    pub(crate) fn at(&self, q: [[f32; LANES]; 3]) -> [[f32; LANES]; 3] {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: `new` checked AVX2, the grid's dimensions and face
            // array lengths, and built the shape from them.
            unsafe { x86::velocity(&self.shape, self.grid, q) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = q;
            unreachable!("Velocity4 is only built where AVX2 exists")
        }
    }
}

/// The particle-to-grid scatter of one cell layer (`Window::scatter`,
/// same contract) with 256-bit adds of two neighbouring samples at once;
/// returns false without AVX2 (then nothing was added). Each sample gets
/// the same terms in the same order as in the scalar scatter.
pub(crate) fn scatter(
    win: &mut Window,
    shape: &Padded,
    k: usize,
    base: usize,
    local: &Local,
    range: std::ops::Range<usize>,
) -> bool {
    if !avx2() {
        return false;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: AVX2 is present (checked above); the kernel's loads and
        // stores are raw-pointer accesses inside slices whose lengths
        // `add_pairs` and `add_weights` assert.
        unsafe { x86::scatter(win, shape, k, base, local, range) };
        true
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (win, shape, k, base, local, range);
        false
    }
}

/// The neighbour lists of a padded Poisson system for the AVX2 product:
/// masks of the x neighbours, which in x-fastest order are the adjacent
/// unknowns (so four rows read them with two plain loads), and one array
/// per y and z slot (-y, +y, -z, +z; a run of four consecutive ones is
/// loaded, the rest gathered), every entry checked to be at most `n` (the
/// padding entry), which keeps the loads in bounds.
pub(crate) struct PoissonProduct {
    n: usize,
    /// All ones where row `r` has a fluid -x (+x) neighbour, which is then
    /// unknown `r - 1` (`r + 1`); 0 where the slot is the padding entry.
    x_mask: [Vec<u64>; 2],
    yz: [Vec<i32>; 4],
    /// Per group of four rows of the kernel (rows `LANES * (g + 1) ..`),
    /// bit `s` set where the four neighbours of y/z slot `s` are
    /// consecutive unknowns, which one plain load reads instead of a
    /// gather (inside runs of fluid rows, most groups).
    runs: Vec<u8>,
}

impl PoissonProduct {
    /// The product for `n` unknowns with padded neighbours `nb` (entries
    /// `<= n`), or `None` without AVX2 or when an x neighbour is not the
    /// adjacent unknown (never for a [`PoissonSystem`](crate::pressure::PoissonSystem)).
    pub(crate) fn new(nb: &[[u32; 6]]) -> Option<Self> {
        if !avx2() {
            return None;
        }
        let n = nb.len();
        assert!(n < i32::MAX as usize);
        let pad = n as u32;
        let mut x_mask = [vec![0u64; n], vec![0u64; n]];
        for (r, m) in nb.iter().enumerate() {
            for (side, want) in [(0, r.wrapping_sub(1)), (1, r + 1)] {
                if m[side] != pad {
                    if m[side] as usize != want {
                        return None;
                    }
                    x_mask[side][r] = u64::MAX;
                }
            }
        }
        let yz: [Vec<i32>; 4] = std::array::from_fn(|s| {
            nb.iter()
                .map(|m| {
                    assert!(m[s + 2] <= pad, "neighbour {} of {n} unknowns", m[s + 2]);
                    m[s + 2] as i32
                })
                .collect()
        });
        let runs = (1..n / LANES)
            .map(|g| {
                let r = g * LANES;
                (0..4).fold(0u8, |bits, s: usize| {
                    let a = &yz[s][r..r + LANES];
                    let run = (1..LANES).all(|l| a[l] == a[0] + l as i32);
                    bits | ((run as u8) << s)
                })
            })
            .collect();
        Some(Self {
            n,
            x_mask,
            yz,
            runs,
        })
    }

    /// `out[r] = diag[r] v[r] - (v[-x] + v[+x]) - (v[-y] + v[+y]) -
    /// (v[-z] + v[+z])` for every unknown, as the scalar product computes
    /// it, and the dot product `v . out`, summed in unknown order. The
    /// padding entry `v[n]` must be +0.0 (the masked x neighbours are +0.0,
    /// so a -0.0 padding could change the sign of a zero row).
    pub(crate) fn apply(&self, diag: &[f64], v: &[f64], out: &mut [f64]) -> f64 {
        let n = self.n;
        assert!(diag.len() == n && v.len() > n && out.len() >= n);
        assert_eq!(v[n].to_bits(), 0, "the padding entry must be +0.0");
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: built only where AVX2 exists; every y/z neighbour
            // index is <= n < v.len() (checked in `new`), so is the last of
            // a run of four consecutive ones (`runs`), every row index
            // < n <= the lengths of diag, v and out (asserted above), and
            // the kernel reads x neighbours `r - 1 >= 0` and `r + 1 <= n`
            // only for rows whose group lies inside `1..n`.
            unsafe { x86::poisson(&self.x_mask, &self.yz, &self.runs, diag, v, &mut out[..n]) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = (diag, v, out);
            unreachable!("PoissonProduct is only built where AVX2 exists")
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::LANES;
    use crate::grid::{MacGrid, StencilShape};
    use crate::transfer::{Local, Padded, Taps, Window};

    /// The bilinear weights of `transfer::bilinear` for fractions `tx`,
    /// `ty`, each doubled: `[w00, w00, w10, w10]` (row 0) and
    /// `[w01, w01, w11, w11]` (row 1), to scale `[value, 1]` pairs.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn pair_rows(tx: f64, ty: f64) -> [__m256d; 2] {
        // lanes (low first) 1 - tx, 1 - tx, tx, tx
        let a = _mm256_set_pd(tx, tx, 1.0 - tx, 1.0 - tx);
        [
            _mm256_mul_pd(a, _mm256_set1_pd(1.0 - ty)),
            _mm256_mul_pd(a, _mm256_set1_pd(ty)),
        ]
    }

    /// `[w00, w10]` and `[w01, w11]`, for plain weight sums.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn weight_rows(tx: f64, ty: f64) -> [__m128d; 2] {
        let a = _mm_set_pd(tx, 1.0 - tx);
        [
            _mm_mul_pd(a, _mm_set1_pd(1.0 - ty)),
            _mm_mul_pd(a, _mm_set1_pd(ty)),
        ]
    }

    /// `transfer::add_pairs` on two z-layers at once: adds `[w * value, w]`
    /// with `w = row * wz[layer]` to the samples 0, 1 (row 0) and `px_n`,
    /// `px_n + 1` (row 1) of each layer, the second layer `plen` samples
    /// after the first; `val` is `[value, 1, value, 1]`. One bounds check
    /// for all eight samples.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn add_pairs(
        c: &mut [[f64; 2]],
        px_n: usize,
        plen: usize,
        rows: &[__m256d; 2],
        wz: [f64; 2],
        val: __m256d,
    ) {
        assert!(c.len() >= plen + px_n + 2);
        let p = c.as_mut_ptr() as *mut f64;
        for (layer, &wz) in wz.iter().enumerate() {
            let wz = _mm256_set1_pd(wz);
            for (r, row) in rows.iter().enumerate() {
                // SAFETY: sample layer * plen + r * px_n plus 2 is at most
                // plen + px_n + 2 <= c.len() (asserted above)
                let q = p.add(2 * (layer * plen + r * px_n));
                let w = _mm256_mul_pd(*row, wz);
                _mm256_storeu_pd(q, _mm256_add_pd(_mm256_loadu_pd(q), _mm256_mul_pd(w, val)));
            }
        }
    }

    /// `transfer::add_weights` on two z-layers: adds `row * wz[layer]` to
    /// the samples 0, 1 and `px_n`, `px_n + 1` of each layer.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn add_weights(
        c: &mut [f64],
        px_n: usize,
        plen: usize,
        rows: &[__m128d; 2],
        wz: [f64; 2],
    ) {
        assert!(c.len() >= plen + px_n + 2);
        let p = c.as_mut_ptr();
        for (layer, &wz) in wz.iter().enumerate() {
            let wz = _mm_set1_pd(wz);
            for (r, row) in rows.iter().enumerate() {
                // SAFETY: as in `add_pairs`
                let q = p.add(layer * plen + r * px_n);
                _mm_storeu_pd(q, _mm_add_pd(_mm_loadu_pd(q), _mm_mul_pd(*row, wz)));
            }
        }
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn scatter(
        win: &mut Window,
        shape: &Padded,
        k: usize,
        base: usize,
        local: &Local,
        range: std::ops::Range<usize>,
    ) {
        let (px_n, plen) = (shape.px_n, shape.len());
        let density = !win.rho.is_empty();
        let ([xs, ys, zs], [us, vs, ws]) = local.run(range);
        for p in 0..xs.len() {
            // samples and fractions exactly as the scalar scatter; the two
            // centre-height layers from `lo`, the two face-height layers
            // from `base` (both `plen` apart)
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
            let wz_c = [1.0 - tz_c, tz_c];
            let wz_f = [1.0 - tz_f, tz_f];
            let xy_u = pair_rows(x.face.1, y.centre.1);
            let xy_v = pair_rows(x.centre.1, y.face.1);
            let xy_c = pair_rows(x.centre.1, y.centre.1);
            let val = |v: f32| _mm256_set_pd(1.0, v as f64, 1.0, v as f64);
            let reach = plen + px_n + 2;
            add_pairs(
                &mut win.u[lo + o_u..][..reach],
                px_n,
                plen,
                &xy_u,
                wz_c,
                val(us[p]),
            );
            add_pairs(
                &mut win.v[lo + o_v..][..reach],
                px_n,
                plen,
                &xy_v,
                wz_c,
                val(vs[p]),
            );
            if density {
                let xy_r = weight_rows(x.centre.1, y.centre.1);
                add_weights(&mut win.rho[lo + o_c..][..reach], px_n, plen, &xy_r, wz_c);
            }
            add_pairs(
                &mut win.w[base + o_c..][..reach],
                px_n,
                plen,
                &xy_c,
                wz_f,
                val(ws[p]),
            );
        }
    }

    /// Four lanes' trilinear stencils of the three components: base sample
    /// index and the three fractions (as in `Stencil`).
    struct Stencil4 {
        base: [__m128i; 3],
        t: [[__m256d; 3]; 3],
    }

    /// Index and fraction per lane on one axis (the scalar
    /// `axis_weights`): clamp to `[0, max]`, truncate, cap at `last`.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn axis(x: __m128, max: f32, last: i32) -> (__m128i, __m256d) {
        // max(0, x) keeps -0.0 as `f32::clamp` does (and maps NaN to max,
        // where the scalar cast gives 0; NaN never reaches the kernels, the
        // keys stage removes such particles)
        let xf = _mm_min_ps(_mm_max_ps(_mm_setzero_ps(), x), _mm_set1_ps(max));
        let i = _mm_cvttps_epi32(xf);
        // the integer clamp is what keeps every stencil load in bounds
        let i = _mm_max_epi32(_mm_min_epi32(i, _mm_set1_epi32(last)), _mm_setzero_si128());
        let frac = _mm_sub_ps(xf, _mm_cvtepi32_ps(i));
        (i, _mm256_cvtps_pd(frac))
    }

    /// [`axis`] on four plain lanes (for the tests).
    #[cfg(test)]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn axis_lanes(
        x: [f32; LANES],
        max: f32,
        last: i32,
    ) -> ([i32; LANES], [f64; LANES]) {
        let (i, f) = axis(_mm_loadu_ps(x.as_ptr()), max, last);
        let (mut io, mut fo) = ([0i32; LANES], [0f64; LANES]);
        _mm_storeu_si128(io.as_mut_ptr() as *mut __m128i, i);
        _mm256_storeu_pd(fo.as_mut_ptr(), f);
        (io, fo)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn stencil(s: &StencilShape, q: [__m128; 3]) -> Stencil4 {
        let mut face = [(_mm_setzero_si128(), _mm256_setzero_pd()); 3];
        let mut cent = face;
        for a in 0..3 {
            face[a] = axis(q[a], s.face_max[a], s.face_last[a]);
            cent[a] = axis(
                _mm_sub_ps(q[a], _mm_set1_ps(0.5)),
                s.cent_max[a],
                s.cent_last[a],
            );
        }
        let mut st = Stencil4 {
            base: [_mm_setzero_si128(); 3],
            t: [[_mm256_setzero_pd(); 3]; 3],
        };
        for c in 0..3 {
            let pick = |a: usize| if a == c { face[a] } else { cent[a] };
            let ((i, tx), (j, ty), (k, tz)) = (pick(0), pick(1), pick(2));
            let sy = _mm_set1_epi32(s.sy[c] as i32);
            let sz = _mm_set1_epi32(s.sz[c] as i32);
            st.base[c] = _mm_add_epi32(
                _mm_add_epi32(i, _mm_mullo_epi32(sy, j)),
                _mm_mullo_epi32(sz, k),
            );
            st.t[c] = [tx, ty, tz];
        }
        st
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn lerp(p: __m256d, q: __m256d, t: __m256d) -> __m256d {
        // p + (q - p) * t, as the scalar code
        _mm256_add_pd(p, _mm256_mul_pd(_mm256_sub_pd(q, p), t))
    }

    /// `a[idx[l]]` per lane `l`, `idx` counted in `f64` elements.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn gather(a: *const f64, idx: __m128i) -> __m256d {
        _mm256_i32gather_pd::<8>(a, idx)
    }

    /// The four lanes of `idx`, lane 0 first.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn lanes(idx: __m128i) -> [i32; LANES] {
        let mut o = [0i32; LANES];
        _mm_storeu_si128(o.as_mut_ptr() as *mut __m128i, idx);
        o
    }

    /// Trilinear interpolation of a plain face array (`Stencil::apply`).
    /// Each lane's two x-neighbours are adjacent, so every stencil row is
    /// four 128-bit loads regrouped into the lanes' lower and upper
    /// samples (no gathers: the same elements, in the same lanes).
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn apply(a: &[f64], base: __m128i, sy: i32, sz: i32, t: [__m256d; 3]) -> __m256d {
        let p = a.as_ptr();
        let b = lanes(base);
        let row = |o: i32| {
            // SAFETY: the samples `b[l] + o` and `b[l] + o + 1`, in bounds
            // because the stencil's base index is clamped to the last
            // stencil position of the checked grid shape
            let l = |k: usize| _mm_loadu_pd(p.add((b[k] + o) as usize));
            // [lo0, hi0 | lo2, hi2] and [lo1, hi1 | lo3, hi3]
            let y0 = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(l(0)), l(2));
            let y1 = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(l(1)), l(3));
            lerp(_mm256_unpacklo_pd(y0, y1), _mm256_unpackhi_pd(y0, y1), t[0])
        };
        let c00 = row(0);
        let c10 = row(sy);
        let c01 = row(sz);
        let c11 = row(sz + sy);
        let c0 = lerp(c00, c10, t[1]);
        let c1 = lerp(c01, c11, t[1]);
        lerp(c0, c1, t[2])
    }

    /// Both halves of an interleaved pair array (`Stencil::apply_pair`).
    /// A lane's two x-neighbour pairs are one 256-bit load; four of them,
    /// transposed, give the lanes' lower and upper values and changes.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn apply_pair(
        a: &[[f64; 2]],
        base: __m128i,
        sy: i32,
        sz: i32,
        t: [__m256d; 3],
    ) -> [__m256d; 2] {
        let p = a.as_ptr() as *const f64;
        let b = lanes(base);
        let row = |o: i32| {
            // SAFETY: the pairs `b[l] + o` and `b[l] + o + 1`, in bounds
            // as in `apply`
            let r = |k: usize| _mm256_loadu_pd(p.add(2 * (b[k] + o) as usize));
            // r(k) holds [value0, change0, value1, change1] of lane k
            let (r0, r1, r2, r3) = (r(0), r(1), r(2), r(3));
            let t0 = _mm256_unpacklo_pd(r0, r1);
            let t1 = _mm256_unpackhi_pd(r0, r1);
            let t2 = _mm256_unpacklo_pd(r2, r3);
            let t3 = _mm256_unpackhi_pd(r2, r3);
            [
                lerp(
                    _mm256_permute2f128_pd::<0x20>(t0, t2),
                    _mm256_permute2f128_pd::<0x31>(t0, t2),
                    t[0],
                ),
                lerp(
                    _mm256_permute2f128_pd::<0x20>(t1, t3),
                    _mm256_permute2f128_pd::<0x31>(t1, t3),
                    t[0],
                ),
            ]
        };
        let c00 = row(0);
        let c10 = row(sy);
        let c01 = row(sz);
        let c11 = row(sz + sy);
        let mut out = [_mm256_setzero_pd(); 2];
        for h in 0..2 {
            let c0 = lerp(c00[h], c10[h], t[1]);
            let c1 = lerp(c01[h], c11[h], t[1]);
            out[h] = lerp(c0, c1, t[2]);
        }
        out
    }

    /// Four `f64` lanes rounded to `f32`, lane 0 first.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn to_f32(v: __m256d) -> [f32; LANES] {
        let mut o = [0f32; LANES];
        _mm_storeu_ps(o.as_mut_ptr(), _mm256_cvtpd_ps(v));
        o
    }

    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn update_from_grid(
        shape: &StencilShape,
        pairs: &[Vec<[f64; 2]>; 3],
        x: [&[f32]; 3],
        v: [&mut [f32]; 3],
        g: [&mut [f32]; 3],
        blend: f64,
        h: f64,
    ) -> usize {
        let m = x[0].len() / LANES * LANES;
        let [g0, g1, g2] = g;
        let gs = [g0, g1, g2];
        let [vx, vy, vz] = v;
        let vel = [vx, vy, vz];
        let (b, hv) = (_mm256_set1_pd(blend), _mm256_set1_pd(h));
        let pic = _mm256_set1_pd(1.0 - blend);
        for i in (0..m).step_by(LANES) {
            let q = [0, 1, 2].map(|a| _mm_loadu_ps(x[a][i..i + LANES].as_ptr()));
            let st = stencil(shape, q);
            for c in 0..3 {
                let (sy, sz) = (shape.sy[c] as i32, shape.sz[c] as i32);
                let [un, du] = apply_pair(&pairs[c], st.base[c], sy, sz, st.t[c]);
                let old = _mm256_cvtps_pd(_mm_loadu_ps(vel[c][i..i + LANES].as_ptr()));
                // b * (old + du * h) + (1 - b) * un * h
                let flip = _mm256_mul_pd(b, _mm256_add_pd(old, _mm256_mul_pd(du, hv)));
                let new = _mm256_add_pd(flip, _mm256_mul_pd(_mm256_mul_pd(pic, un), hv));
                _mm_storeu_ps(vel[c][i..i + LANES].as_mut_ptr(), _mm256_cvtpd_ps(new));
                _mm_storeu_ps(gs[c][i..i + LANES].as_mut_ptr(), _mm256_cvtpd_ps(un));
            }
        }
        m
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn poisson(
        x_mask: &[Vec<u64>; 2],
        yz: &[Vec<i32>; 4],
        runs: &[u8],
        diag: &[f64],
        v: &[f64],
        out: &mut [f64],
    ) -> f64 {
        let n = out.len();
        let p = v.as_ptr();
        let mut d = 0.0f64;
        // the four rows' neighbours of slot `s`: one load for a run of
        // consecutive unknowns (`bits` of the group), else a gather
        let at = |s: usize, r: usize, bits: u8| {
            if bits & (1 << s) != 0 {
                // SAFETY: yz[s][r] + 3 = yz[s][r + 3] <= n < v.len()
                _mm256_loadu_pd(p.add(yz[s][r] as usize))
            } else {
                let idx = _mm_loadu_si128(yz[s][r..r + LANES].as_ptr() as *const __m128i);
                gather(p, idx)
            }
        };
        let mask = |side: usize, r: usize| {
            _mm256_castsi256_pd(_mm256_loadu_si256(
                x_mask[side][r..r + LANES].as_ptr() as *const __m256i
            ))
        };
        // the scalar formula for one row (the slots hold the padding
        // index `n`, where v is 0, for missing neighbours)
        let scalar = |r: usize, d: &mut f64, out: &mut [f64]| {
            let nb = |s: usize| v[yz[s][r] as usize];
            let xm = if x_mask[0][r] != 0 { v[r - 1] } else { v[n] };
            let xp = if x_mask[1][r] != 0 { v[r + 1] } else { v[n] };
            let s = diag[r] * v[r] - (xm + xp) - (nb(0) + nb(1)) - (nb(2) + nb(3));
            out[r] = s;
            *d += v[r] * s;
        };
        // rows 0..LANES by the scalar formula (row 0 has no r - 1), then
        // groups of four while r + LANES <= n (so r + 1 .. r + LANES + 1
        // stays within v, whose entry n is the padding)
        let head = n.min(LANES);
        for r in 0..head {
            scalar(r, &mut d, out);
        }
        let m = head + (n - head) / LANES * LANES;
        for r in (head..m).step_by(LANES) {
            let bits = runs[r / LANES - 1];
            let vr = _mm256_loadu_pd(v[r..r + LANES].as_ptr());
            // SAFETY: r >= LANES >= 1, and r + LANES <= n, so the loads end
            // at r + LANES <= n < v.len()
            let lo = _mm256_and_pd(_mm256_loadu_pd(p.add(r - 1)), mask(0, r));
            let hi = _mm256_and_pd(_mm256_loadu_pd(p.add(r + 1)), mask(1, r));
            let mut s = _mm256_mul_pd(_mm256_loadu_pd(diag[r..r + LANES].as_ptr()), vr);
            s = _mm256_sub_pd(s, _mm256_add_pd(lo, hi));
            for a in 0..2 {
                s = _mm256_sub_pd(s, _mm256_add_pd(at(2 * a, r, bits), at(2 * a + 1, r, bits)));
            }
            _mm256_storeu_pd(out[r..r + LANES].as_mut_ptr(), s);
            let mut prod = [0f64; LANES];
            _mm256_storeu_pd(prod.as_mut_ptr(), _mm256_mul_pd(vr, s));
            for q in prod {
                d += q;
            }
        }
        for r in m..n {
            scalar(r, &mut d, out);
        }
        d
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn velocity(
        shape: &StencilShape,
        grid: &MacGrid,
        q: [[f32; LANES]; 3],
    ) -> [[f32; LANES]; 3] {
        let q = q.map(|a| _mm_loadu_ps(a.as_ptr()));
        let st = stencil(shape, q);
        let mut out = [[0f32; LANES]; 3];
        for c in 0..3 {
            let (sy, sz) = (shape.sy[c] as i32, shape.sz[c] as i32);
            out[c] = to_f32(apply(&grid.u[c], st.base[c], sy, sz, st.t[c]));
        }
        out
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::grid::Stencil;
    use crate::util::Rng;

    fn grid(dims: [usize; 3], rng: &mut Rng) -> MacGrid {
        let mut g = MacGrid::new(dims);
        for c in 0..3 {
            for (n, x) in g.u[c].iter_mut().enumerate() {
                // a few exact zeros of both signs among random values
                *x = match n % 17 {
                    0 => 0.0,
                    1 => -0.0,
                    _ => rng.range(-40.0, 40.0) as f64 * 1.000_000_1,
                };
            }
        }
        g
    }

    /// Random points inside and around a grid, with some on faces, on the
    /// clamp limits and at -0.0.
    fn points(dims: [usize; 3], n: usize, rng: &mut Rng) -> [Vec<f32>; 3] {
        std::array::from_fn(|a| {
            (0..n)
                .map(|i| match i % 11 {
                    0 => (i % (dims[a] + 1)) as f32,
                    1 => -0.0,
                    2 => dims[a] as f32 - 0.5,
                    3 => rng.range(-2.0, 0.0),
                    4 => dims[a] as f32 + rng.range(0.0, 2.0),
                    _ => rng.range(0.0, dims[a] as f32),
                })
                .collect()
        })
    }

    #[test]
    fn velocity_kernel_is_bit_identical_to_the_scalar_stencil() {
        assert!(
            avx2(),
            "this x86-64 CPU has no AVX2, so the AVX2 kernels cannot be checked here"
        );
        let mut rng = Rng::new(3);
        for dims in [[64, 32, 8], [5, 4, 2], [2, 2, 2]] {
            let g = grid(dims, &mut rng);
            let shape = StencilShape::new(dims);
            let k = Velocity4::new(&g).expect("AVX2 present");
            let p = points(dims, 4000, &mut rng);
            for i in (0..4000).step_by(LANES) {
                let q = [0, 1, 2].map(|a| std::array::from_fn(|l| p[a][i + l]));
                let got = k.at(q);
                for l in 0..LANES {
                    let want = Stencil::new(&shape, [q[0][l], q[1][l], q[2][l]]).velocity(&g);
                    for a in 0..3 {
                        assert_eq!(
                            got[a][l].to_bits(),
                            (want[a] as f32).to_bits(),
                            "{dims:?}: component {a} at {:?}",
                            [q[0][l], q[1][l], q[2][l]]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn grid_to_particle_kernel_is_bit_identical_to_the_scalar_loop() {
        assert!(
            avx2(),
            "this x86-64 CPU has no AVX2, so the AVX2 kernels cannot be checked here"
        );
        let mut rng = Rng::new(4);
        for dims in [[64, 32, 8], [5, 4, 2]] {
            let new = grid(dims, &mut rng);
            let old = grid(dims, &mut rng);
            let pairs = crate::transfer::velocity_update(&new, &old);
            // 4001 particles: chunks of 1024 and a last one of 929, so
            // every chunk ends with a particle for the scalar tail
            let n = 4001;
            let local = crate::transfer::Local {
                x: points(dims, n, &mut rng),
                v: Default::default(),
            };
            let mut parts = crate::Particles::default();
            for _ in 0..n {
                parts.push(crate::Particle {
                    velocity: [0, 1, 2].map(|_| rng.range(-5.0, 5.0)),
                    ..Default::default()
                });
            }
            let run = |simd: bool| {
                let mut p = parts.clone();
                let g = crate::transfer::update_from_grid(
                    &mut p, &local, &pairs, dims, 0.95, 0.005, simd,
                );
                (p, g)
            };
            let ((pa, ga), (pb, gb)) = (run(true), run(false));
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            for (a, b) in [(&pa.vx, &pb.vx), (&pa.vy, &pb.vy), (&pa.vz, &pb.vz)] {
                assert_eq!(bits(a), bits(b), "{dims:?}: particle velocities");
            }
            for c in 0..3 {
                assert_eq!(bits(&ga[c]), bits(&gb[c]), "{dims:?}: grid velocity {c}");
            }
            assert_ne!(bits(&pa.vx), bits(&parts.vx), "the update changed nothing");
        }
    }

    #[test]
    fn axis_weights_match_the_scalar_clamp_at_the_edges() {
        // the scalar `axis_weights` against the kernel's, bit for bit, on
        // signed zeros, the clamp limits, one ulp either side, negative,
        // huge and infinite coordinates
        assert!(
            avx2(),
            "this x86-64 CPU has no AVX2, so the AVX2 kernels cannot be checked here"
        );
        let (max, last) = (8.0f32, 7);
        let up = |x: f32| f32::from_bits(x.to_bits() + 1);
        let down = |x: f32| f32::from_bits(x.to_bits() - 1);
        let xs = [
            0.0,
            -0.0,
            max,
            up(max),
            down(max),
            up(0.0),
            -up(0.0),
            0.5,
            3.999_999_8,
            7.5,
            -3.0,
            1e30,
            -1e30,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for q in xs.chunks(LANES) {
            let mut l = [0f32; LANES];
            l[..q.len()].copy_from_slice(q);
            // SAFETY: AVX2 is present (asserted above)
            let (i, f) = unsafe { x86::axis_lanes(l, max, last) };
            for (k, &x) in q.iter().enumerate() {
                let (wi, wf) = crate::grid::axis_weights(x, max, last);
                assert_eq!(
                    (i[k] as usize, f[k].to_bits()),
                    (wi, wf.to_bits()),
                    "x = {x:e}"
                );
            }
        }
    }

    #[test]
    fn poisson_product_is_bit_identical_to_the_scalar_product() {
        // random padded systems of 0 to 9 unknowns (every tail length) and
        // of 103, against the scalar row formula of `pcg_small`
        assert!(
            avx2(),
            "this x86-64 CPU has no AVX2, so the AVX2 kernels cannot be checked here"
        );
        let mut rng = Rng::new(6);
        // 100 and 104: groups whose run of neighbours ends at the padding
        let sizes = (0..10).chain([100, 103, 104]);
        for (n, structured) in sizes
            .clone()
            .map(|n: usize| (n, false))
            .chain(sizes.map(|n| (n, true)))
        {
            // x neighbours: the adjacent unknown or the padding, at
            // random; y and z neighbours: any unknown or the padding, or
            // (`structured`) mostly runs of consecutive unknowns, as in a
            // grid, so that the kernel's plain loads run too
            let pad = n as u32;
            let nb: Vec<[u32; 6]> = (0..n)
                .map(|r| {
                    let mut m: [u32; 6] = std::array::from_fn(|s| {
                        let any = (rng.next_f32() * (n + 1) as f32) as u32 % (pad + 1);
                        let step = [0, 0, 5, 5, 11, 11][s];
                        let q = if s % 2 == 0 {
                            r.checked_sub(step)
                        } else {
                            Some(r + step)
                        };
                        match q {
                            Some(q) if structured && q < n && rng.next_f32() < 0.9 => q as u32,
                            _ if structured => pad,
                            _ => any,
                        }
                    });
                    let coin = |rng: &mut Rng| rng.next_f32() < 0.7;
                    m[0] = if r > 0 && coin(&mut rng) {
                        r as u32 - 1
                    } else {
                        pad
                    };
                    m[1] = if r + 1 < n && coin(&mut rng) {
                        r as u32 + 1
                    } else {
                        pad
                    };
                    m
                })
                .collect();
            let diag: Vec<f64> = (0..n).map(|_| rng.range(0.0, 6.0) as f64).collect();
            let mut v: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0) as f64 * 1.1).collect();
            v.push(0.0);
            let k = PoissonProduct::new(&nb).expect("AVX2 present");
            if structured && n >= 100 {
                assert!(
                    k.runs.iter().any(|&b| b != 0),
                    "no run of consecutive neighbours"
                );
            }
            if structured && n == 104 {
                let ends_at_pad = (1..n / LANES).any(|g| {
                    (0..4).any(|s| {
                        k.runs[g - 1] & (1 << s) != 0 && k.yz[s][g * LANES + 3] == pad as i32
                    })
                });
                assert!(ends_at_pad, "no run ending at the padding entry");
            }
            let mut out = vec![0.0; n + 1];
            let d = k.apply(&diag, &v, &mut out);
            let mut want_d = 0.0f64;
            for r in 0..n {
                let m = nb[r].map(|q| v[q as usize]);
                let s = diag[r] * v[r] - (m[0] + m[1]) - (m[2] + m[3]) - (m[4] + m[5]);
                assert_eq!(out[r].to_bits(), s.to_bits(), "n {n}, row {r}");
                want_d += v[r] * s;
            }
            assert_eq!(d.to_bits(), want_d.to_bits(), "n {n}: dot product");
            assert_eq!(out[n], 0.0, "n {n}: padding written");
        }
        // an x neighbour that is not the adjacent unknown has no AVX2
        // product (the scalar one runs)
        let nb = vec![[2, 4, 4, 4, 4, 4], [0, 2, 4, 4, 4, 4], [4; 6], [4; 6]];
        assert!(PoissonProduct::new(&nb).is_none());
    }
}
