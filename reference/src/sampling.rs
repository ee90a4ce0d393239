//! Random numbers and sample warps (all deterministic, no global state).

use glam::Vec3;

/// SplitMix64 finaliser: a good 64-bit mixing function.
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of pixel `(x, y)`'s random stream: a hash of the render seed and
/// the pixel, so results do not depend on thread count or scheduling.
pub(crate) fn pixel_seed(seed: u64, x: u32, y: u32) -> u64 {
    mix64(mix64(seed ^ 0x05EE_D0F0_B1A5) ^ (((y as u64) << 32) | x as u64))
}

/// A small, fast generator (PCG-XSH-RR 64/32).
#[derive(Debug, Clone)]
pub(crate) struct Rng {
    state: u64,
}

impl Rng {
    const MUL: u64 = 6_364_136_223_846_793_005;
    const INC: u64 = 1_442_695_040_888_963_407;

    pub fn new(seed: u64) -> Rng {
        let mut r = Rng {
            state: mix64(seed).wrapping_add(Self::INC),
        };
        r.next_u32();
        r
    }

    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(Self::MUL).wrapping_add(Self::INC);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in `[0, 1)`.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }
}

/// An orthonormal basis `(t, b)` completing the unit vector `n`
/// (Duff et al. 2017).
pub(crate) fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// Cosine-weighted direction about `n` from `(u1, u2)` in `[0, 1)^2`
/// (Malley's method: a uniform disc point lifted to the hemisphere).
pub(crate) fn cosine_hemisphere(n: Vec3, u1: f32, u2: f32) -> Vec3 {
    let r = u1.sqrt();
    let phi = std::f32::consts::TAU * u2;
    let (t, b) = basis(n);
    let z = (1.0 - u1).max(0.0).sqrt();
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * z).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.5, 0.8).normalize(),
        ] {
            let (t, b) = basis(n);
            assert!(t.dot(n).abs() < 1e-6 && b.dot(n).abs() < 1e-6 && t.dot(b).abs() < 1e-6);
            assert!((t.length() - 1.0).abs() < 1e-5 && (b.length() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn cosine_mean() {
        // E[cos] under the cosine-weighted density is 2/3.
        let mut rng = Rng::new(1);
        let n = Vec3::new(0.2, 0.9, -0.1).normalize();
        let m: f64 = (0..200_000)
            .map(|_| cosine_hemisphere(n, rng.next_f32(), rng.next_f32()).dot(n) as f64)
            .sum::<f64>()
            / 200_000.0;
        assert!((m - 2.0 / 3.0).abs() < 3e-3, "{m}");
    }
}
