//! Particles as shadow casters: ground truth for the frame's particle shadows.
//!
//! Each particle is a ball of extinction of its radius `r`, falling off as `sigma0 (1 -
//! d^2 / r^2)` from its centre, with the optical depth `tau0 = -ln(1 - opacity *
//! alpha)` (at most 10) through the centre, so `sigma0 = 3 tau0 / (4 r)`: the same
//! balls the frame's `particle_volume` node splats, here exact. A shadow ray's
//! transmittance is `exp(-sum tau)` over the balls it crosses, each `tau` in closed
//! form: along the ray, at `b` from the centre, the chord's half length is `c =
//! sqrt(r^2 - b^2)` and the density `sigma0 (c^2 - u^2) / r^2` at `u` from the chord's
//! middle, whose integral over the part of the chord on the ray's segment is a cubic.
//! The balls are binned into a uniform grid the rays walk.

use glam::Vec3;

use crate::render::Particle;
use crate::RefError;

/// The largest optical depth through a particle's centre (transmittance 4.5e-5).
pub const MAX_TAU: f32 = 10.0;

#[derive(Clone, Copy, Debug)]
struct Ball {
    c: Vec3,
    r: f32,
    sigma0: f32,
}

/// Particles' shadows for [`crate::render_with_occluders`] and
/// [`crate::composite_particles`]: extinction balls binned in a grid.
#[derive(Clone, Debug)]
pub struct Occluders {
    balls: Vec<Ball>,
    lo: Vec3,
    cell: Vec3,
    dims: [u32; 3],
    cells: Vec<Vec<u32>>,
    hash: u64,
}

impl Occluders {
    /// The balls of `particles` at `opacity` (the frame's `particle_volume.opacity`,
    /// in [0, 1]). A moving particle casts its shadow from its position (its
    /// mid-exposure one). Errors name the first particle out of range
    /// (`particles[i].field`), or `opacity`.
    pub fn new(particles: &[Particle], opacity: f32) -> Result<Self, RefError> {
        if !(0.0..=1.0).contains(&opacity) {
            return Err(RefError::setting("opacity", "must be in [0, 1]"));
        }
        crate::render::validate_particles(particles)?;
        let balls: Vec<Ball> = particles
            .iter()
            .filter_map(|p| {
                let a = (opacity * p.alpha).clamp(0.0, 1.0);
                let tau0 = (-(1.0 - a).max((-MAX_TAU).exp()).ln()).min(MAX_TAU);
                (tau0 > 0.0).then(|| Ball {
                    c: Vec3::from(p.position),
                    r: p.radius,
                    sigma0: 3.0 * tau0 / (4.0 * p.radius),
                })
            })
            .collect();
        let mut h = 0xCBF2_9CE4_8422_2325u64;
        for b in &balls {
            for v in [b.c.x, b.c.y, b.c.z, b.r, b.sigma0] {
                h = crate::cache::fnv1a(&v.to_le_bytes(), h);
            }
        }
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for b in &balls {
            lo = lo.min(b.c - b.r);
            hi = hi.max(b.c + b.r);
        }
        if balls.is_empty() {
            return Ok(Occluders {
                balls,
                lo: Vec3::ZERO,
                cell: Vec3::ONE,
                dims: [1, 1, 1],
                cells: vec![Vec::new()],
                hash: h,
            });
        }
        // cells about two mean radii wide, at most 128 a side
        let mean_r = balls.iter().map(|b| b.r as f64).sum::<f64>() / balls.len() as f64;
        let size = (hi - lo).max(Vec3::splat(1e-6));
        let dims: [u32; 3] = std::array::from_fn(|a| {
            ((size[a] as f64 / (2.0 * mean_r)).ceil() as u32).clamp(1, 128)
        });
        let cell = size / Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        let mut cells = vec![Vec::new(); (dims[0] * dims[1] * dims[2]) as usize];
        for (i, b) in balls.iter().enumerate() {
            let a = cell_of(lo, cell, dims, b.c - b.r);
            let z = cell_of(lo, cell, dims, b.c + b.r);
            for cz in a[2]..=z[2] {
                for cy in a[1]..=z[1] {
                    for cx in a[0]..=z[0] {
                        cells[(cx + dims[0] * (cy + dims[1] * cz)) as usize].push(i as u32);
                    }
                }
            }
        }
        Ok(Occluders {
            balls,
            lo,
            cell,
            dims,
            cells,
            hash: h,
        })
    }

    /// No particle casts a shadow.
    pub fn is_empty(&self) -> bool {
        self.balls.is_empty()
    }

    /// A hash of the balls (for the cache key).
    pub fn hash(&self) -> u64 {
        self.hash
    }

    /// The transmittance along `o + t d` (`d` a unit vector) for `t` in `[t0, t1]`
    /// (`t1` may be infinite).
    pub fn transmittance(&self, o: Vec3, d: Vec3, t0: f32, t1: f32) -> f32 {
        if self.balls.is_empty() {
            return 1.0;
        }
        // the segment inside the grid's box
        let hi = self.lo
            + self.cell
                * Vec3::new(
                    self.dims[0] as f32,
                    self.dims[1] as f32,
                    self.dims[2] as f32,
                );
        let (mut a, mut b) = (t0, t1);
        for k in 0..3 {
            if d[k].abs() < 1e-12 {
                if o[k] < self.lo[k] || o[k] > hi[k] {
                    return 1.0;
                }
            } else {
                let ta = (self.lo[k] - o[k]) / d[k];
                let tb = (hi[k] - o[k]) / d[k];
                a = a.max(ta.min(tb));
                b = b.min(ta.max(tb));
            }
        }
        if b.partial_cmp(&a) != Some(std::cmp::Ordering::Greater) {
            return 1.0;
        }
        // the cells the segment crosses (a 3D DDA), their balls each counted once
        let mut cand: Vec<u32> = Vec::new();
        let start = o + d * a;
        let mut c = cell_of(self.lo, self.cell, self.dims, start);
        let mut step = [0i32; 3];
        let mut next = [f32::INFINITY; 3];
        let mut delta = [f32::INFINITY; 3];
        for k in 0..3 {
            if d[k] > 1e-12 {
                step[k] = 1;
                next[k] = (self.lo[k] + (c[k] + 1) as f32 * self.cell[k] - o[k]) / d[k];
                delta[k] = self.cell[k] / d[k];
            } else if d[k] < -1e-12 {
                step[k] = -1;
                next[k] = (self.lo[k] + c[k] as f32 * self.cell[k] - o[k]) / d[k];
                delta[k] = -self.cell[k] / d[k];
            }
        }
        loop {
            let idx = (c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])) as usize;
            cand.extend_from_slice(&self.cells[idx]);
            let k = if next[0] <= next[1] && next[0] <= next[2] {
                0
            } else if next[1] <= next[2] {
                1
            } else {
                2
            };
            if next[k] > b {
                break;
            }
            let n = c[k] as i64 + step[k] as i64;
            if n < 0 || n >= self.dims[k] as i64 {
                break;
            }
            c[k] = n as u32;
            next[k] += delta[k];
        }
        cand.sort_unstable();
        cand.dedup();
        let mut tau = 0.0f64;
        for i in cand {
            tau += ball_depth(&self.balls[i as usize], o, d, t0, t1);
        }
        (-tau).exp() as f32
    }
}

/// The optical depth of `ball` along `o + t d` (`d` unit) for `t` in `[t0, t1]`.
fn ball_depth(ball: &Ball, o: Vec3, d: Vec3, t0: f32, t1: f32) -> f64 {
    let oc = ball.c - o;
    let tc = oc.dot(d) as f64;
    let b2 = (oc.length_squared() as f64 - tc * tc).max(0.0);
    let r2 = (ball.r as f64).powi(2);
    if b2 >= r2 {
        return 0.0;
    }
    let c = (r2 - b2).sqrt();
    // u from the chord's middle
    let ua = (t0 as f64 - tc).max(-c);
    let ub = (t1 as f64 - tc).min(c);
    if ub <= ua {
        return 0.0;
    }
    let f = |u: f64| c * c * u - u * u * u / 3.0;
    ball.sigma0 as f64 * (f(ub) - f(ua)) / r2
}

fn cell_of(lo: Vec3, cell: Vec3, dims: [u32; 3], p: Vec3) -> [u32; 3] {
    std::array::from_fn(|k| {
        let v = ((p[k] - lo[k]) / cell[k]).floor();
        (v.max(0.0) as u32).min(dims[k] - 1)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn particle(p: [f32; 3], r: f32, alpha: f32) -> Particle {
        Particle {
            position: p,
            radius: r,
            albedo: [1.0; 3],
            alpha,
            motion: [0.0; 3],
        }
    }

    /// A ray through a ball's centre gets `1 - opacity * alpha`; one at `b` from it
    /// `exp(-tau0 (1 - b^2/r^2)^1.5)`; half the chord half the depth; many balls
    /// multiply, walked through the grid as summed one by one.
    #[test]
    fn transmittance_through_balls_is_their_closed_form() {
        let o = Occluders::new(&[particle([0.0; 3], 0.5, 0.8)], 0.5).unwrap();
        let t = o.transmittance(Vec3::new(-3.0, 0.0, 0.0), Vec3::X, 0.0, f32::INFINITY);
        assert!((t - 0.6).abs() < 1e-5, "{t}");
        let t = o.transmittance(Vec3::new(-3.0, 0.3, 0.0), Vec3::X, 0.0, 10.0);
        let want = (-(-(0.6f64).ln()) * (1.0 - 0.36f64).powf(1.5)).exp();
        assert!((t as f64 - want).abs() < 1e-5, "{t} vs {want}");
        let t = o.transmittance(Vec3::new(-3.0, 0.0, 0.0), Vec3::X, 0.0, 3.0);
        assert!((t as f64 - 0.6f64.sqrt()).abs() < 1e-5, "{t}");
        assert_eq!(
            o.transmittance(Vec3::new(-3.0, 0.6, 0.0), Vec3::X, 0.0, 10.0),
            1.0
        );
        // a cloud: the grid walk against every ball summed
        let ps: Vec<Particle> = (0..400)
            .map(|k| {
                let t = k as f32;
                particle(
                    [
                        (t * 0.37).fract() * 4.0,
                        (t * 0.61).fract() * 2.0,
                        (t * 0.83).fract() * 3.0,
                    ],
                    0.1 + 0.2 * (t * 0.29).fract(),
                    (t * 0.53).fract(),
                )
            })
            .collect();
        let cloud = Occluders::new(&ps, 0.7).unwrap();
        let mut shadowed = 0;
        for k in 0..200 {
            let t = k as f32;
            let o = Vec3::new(-1.0, (t * 0.13).fract() * 2.0, (t * 0.71).fract() * 3.0);
            let d = Vec3::new(
                1.0,
                0.3 * ((t * 0.47).fract() - 0.5),
                0.5 * ((t * 0.19).fract() - 0.5),
            )
            .normalize();
            let got = cloud.transmittance(o, d, 0.5, 5.0);
            let tau: f64 = cloud
                .balls
                .iter()
                .map(|b| ball_depth(b, o, d, 0.5, 5.0))
                .sum();
            let want = (-tau).exp() as f32;
            assert!((got - want).abs() < 1e-6, "ray {k}: {got} vs {want}");
            shadowed += usize::from(want < 0.9);
        }
        assert!(shadowed > 50, "{shadowed}");
        assert!(Occluders::new(&ps, 1.5).is_err());
    }
}
