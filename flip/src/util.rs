//! Small deterministic helpers: a seeded RNG and thread-count independent
//! reductions.

use rayon::prelude::*;

/// SplitMix64: tiny, seedable, reproducible random numbers.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// New generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// Next raw 64-bit value.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }
}

/// Chunk length of the fixed partition used by every parallel sum, so that
/// sums are bit-identical for any number of threads.
pub(crate) const SUM_CHUNK: usize = 2048;

/// Below this many elements vector kernels run on the calling thread
/// (thread hand-off costs more than the work). The choice depends on the
/// length only, never on the thread count, and both paths do the same
/// arithmetic in the same order.
pub const PAR_MIN: usize = 32768;

/// Deterministic dot product: sum of fixed-size chunk sums, in order.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let chunk = |(x, y): (&[f64], &[f64])| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
    if a.len() <= PAR_MIN {
        return a
            .chunks(SUM_CHUNK)
            .zip(b.chunks(SUM_CHUNK))
            .map(chunk)
            .fold(0.0, |s, x| s + x);
    }
    let parts: Vec<f64> = a
        .par_chunks(SUM_CHUNK)
        .zip(b.par_chunks(SUM_CHUNK))
        .map(chunk)
        .collect();
    parts.iter().fold(0.0, |s, x| s + x)
}

/// `y[i] = f(y[i], x[i])`, parallel above [`PAR_MIN`].
pub(crate) fn zip_apply(y: &mut [f64], x: &[f64], f: impl Fn(f64, f64) -> f64 + Sync + Send) {
    if y.len() <= PAR_MIN {
        y.iter_mut().zip(x).for_each(|(a, &b)| *a = f(*a, b));
    } else {
        y.par_iter_mut()
            .zip(x.par_iter())
            .for_each(|(a, &b)| *a = f(*a, b));
    }
}

/// Max-norm (order independent, so plain parallel max is deterministic).
pub(crate) fn max_abs(a: &[f64]) -> f64 {
    if a.len() <= PAR_MIN {
        return max_abs_seq(a);
    }
    a.par_chunks(SUM_CHUNK)
        .map(max_abs_seq)
        .reduce(|| 0.0, f64::max)
}

/// Sequential max-norm in four independent lanes, which the compiler
/// turns into vector max instructions. A maximum does not depend on the
/// order, and NaN entries are skipped as `f64::max` skips them, so the
/// result is that of `fold(0.0, |m, x| m.max(x.abs()))`.
pub(crate) fn max_abs_seq(a: &[f64]) -> f64 {
    let mut m = [0.0f64; 4];
    let mut it = a.chunks_exact(4);
    for c in &mut it {
        for l in 0..4 {
            let x = c[l].abs();
            if x > m[l] {
                m[l] = x;
            }
        }
    }
    for (l, &x) in it.remainder().iter().enumerate() {
        let x = x.abs();
        if x > m[l] {
            m[l] = x;
        }
    }
    m.into_iter().fold(0.0, |a, b| if b > a { b } else { a })
}

#[inline]
pub(crate) fn len3(v: [f32; 3]) -> f32 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[inline]
pub(crate) fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
pub(crate) fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_max_norm_equals_the_sequential_fold() {
        let mut rng = Rng::new(3);
        for n in 0..40 {
            let mut a: Vec<f64> = (0..n).map(|_| rng.range(-5.0, 5.0) as f64).collect();
            if n > 3 {
                a[n / 2] = f64::NAN;
                a[1] = -0.0;
            }
            let want = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert_eq!(max_abs_seq(&a).to_bits(), want.to_bits(), "n {n}");
        }
        assert_eq!(max_abs_seq(&[f64::NAN; 7]), 0.0);
        assert_eq!(
            max_abs_seq(&[-0.0, 3.0, -7.5, f64::NEG_INFINITY]),
            f64::INFINITY
        );
    }
}
