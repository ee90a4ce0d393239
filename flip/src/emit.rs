//! `generate`/`generate_vel`/`spawn`: emitters (box, sphere, points on a
//! triangle mesh surface) with an initial velocity made of a rigid-body
//! velocity plus an "explosiveness" along the surface normal, and a
//! jittered lattice fill for initial fluid volumes.

use serde::{Deserialize, Serialize};

use crate::error::{check_finite, check_finite3, check_positive, FlipError, Result};
use crate::particles::{Particle, Particles};
use crate::util::{cross, len3, sub, Rng};

/// Where an emitter places particles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum EmitterShape {
    /// Uniformly inside an axis-aligned box; normal = direction from the centre.
    Box {
        /// Lower corner.
        min: [f32; 3],
        /// Upper corner.
        max: [f32; 3],
    },
    /// Uniformly inside a sphere; normal = radial direction.
    Sphere {
        /// Centre.
        centre: [f32; 3],
        /// Radius (> 0).
        radius: f32,
    },
    /// Uniformly (by area) on a triangle mesh surface; normal = face normal
    /// (right-handed winding).
    Mesh {
        /// Vertex positions.
        positions: Vec<[f32; 3]>,
        /// Triangle list, three indices per triangle.
        indices: Vec<u32>,
    },
}

/// A particle source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Emitter {
    /// Placement.
    pub shape: EmitterShape,
    /// Continuous rate in particles per second of simulated time. 0 makes
    /// the emitter burst-only ([`crate::Sim::emit_burst`]).
    pub rate: f32,
    /// Rigid-body linear velocity (world units/s).
    pub velocity: [f32; 3],
    /// Rigid-body angular velocity (rad/s) about `pivot`.
    pub angular_velocity: [f32; 3],
    /// Pivot of the angular velocity.
    pub pivot: [f32; 3],
    /// Speed along the outward normal added to each particle (world units/s).
    pub explosiveness: f32,
    /// Lifetime range in seconds (uniform), `[INFINITY, INFINITY]` for water.
    pub lifetime: [f32; 2],
    /// Initial temperature.
    pub temperature: f32,
    /// Initial smoke density.
    pub density: f32,
    /// RGBA8 colour.
    pub colour: [u8; 4],
    /// Random seed.
    pub seed: u64,
}

/// The triangle for a uniform `x` in `[0, total]` from cumulative areas:
/// the first whose cumulative area passes `x`; where rounding puts `x` at the
/// total, the last with any area (a zero-area triangle has no normal).
fn pick_triangle(cum: &[f32], x: f32) -> usize {
    let t = cum.partition_point(|&c| c <= x);
    if t < cum.len() {
        return t;
    }
    let total = cum.last().copied().unwrap_or(0.0);
    cum.partition_point(|&c| c < total)
        .min(cum.len().saturating_sub(1))
}

impl Emitter {
    /// An upper bound of the speed of the particles it spawns: the rigid-body
    /// velocity, plus the angular velocity times the farthest the shape reaches
    /// from the pivot, plus the explosiveness.
    pub fn max_speed(&self) -> f32 {
        let reach = |p: [f32; 3]| crate::util::len3(std::array::from_fn(|a| p[a] - self.pivot[a]));
        let far = match &self.shape {
            EmitterShape::Box { min, max } => (0..8)
                .map(|c| {
                    reach(std::array::from_fn(|a| {
                        if c >> a & 1 == 1 {
                            max[a]
                        } else {
                            min[a]
                        }
                    }))
                })
                .fold(0.0, f32::max),
            EmitterShape::Sphere { centre, radius } => reach(*centre) + radius,
            EmitterShape::Mesh { positions, .. } => {
                positions.iter().map(|&p| reach(p)).fold(0.0, f32::max)
            }
        };
        crate::util::len3(self.velocity)
            + crate::util::len3(self.angular_velocity) * far
            + self.explosiveness.abs()
    }

    /// An emitter of `shape` with zero velocity, infinite lifetime, rate 0.
    pub fn new(shape: EmitterShape) -> Self {
        Self {
            shape,
            rate: 0.0,
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            pivot: [0.0; 3],
            explosiveness: 0.0,
            lifetime: [f32::INFINITY, f32::INFINITY],
            temperature: 0.0,
            density: 0.0,
            colour: [64, 128, 255, 255],
            seed: 1,
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check_finite("emitter.rate", self.rate)?;
        if self.rate < 0.0 {
            return Err(FlipError::InvalidParameter {
                name: "emitter.rate",
                reason: format!("must be >= 0, got {}", self.rate),
            });
        }
        check_finite3("emitter.velocity", self.velocity)?;
        check_finite3("emitter.angular_velocity", self.angular_velocity)?;
        check_finite3("emitter.pivot", self.pivot)?;
        check_finite("emitter.explosiveness", self.explosiveness)?;
        check_finite("emitter.temperature", self.temperature)?;
        check_finite("emitter.density", self.density)?;
        let [l0, l1] = self.lifetime;
        if l0.is_nan() || l1.is_nan() || l0 <= 0.0 || l1 < l0 {
            return Err(FlipError::InvalidParameter {
                name: "emitter.lifetime",
                reason: format!("need 0 < min <= max, got {:?}", self.lifetime),
            });
        }
        match &self.shape {
            EmitterShape::Box { min, max } => {
                check_finite3("emitter.box.min", *min)?;
                check_finite3("emitter.box.max", *max)?;
                if (0..3).any(|a| max[a] <= min[a]) {
                    return Err(FlipError::InvalidParameter {
                        name: "emitter.box",
                        reason: format!("max {max:?} must exceed min {min:?}"),
                    });
                }
            }
            EmitterShape::Sphere { centre, radius } => {
                check_finite3("emitter.sphere.centre", *centre)?;
                check_positive("emitter.sphere.radius", *radius)?;
            }
            EmitterShape::Mesh { positions, indices } => {
                if indices.is_empty() || indices.len() % 3 != 0 {
                    return Err(FlipError::InvalidParameter {
                        name: "emitter.mesh.indices",
                        reason: format!("need a non-empty multiple of 3, got {}", indices.len()),
                    });
                }
                if let Some(&bad) = indices.iter().find(|&&i| i as usize >= positions.len()) {
                    return Err(FlipError::InvalidParameter {
                        name: "emitter.mesh.indices",
                        reason: format!("index {bad} out of range ({} vertices)", positions.len()),
                    });
                }
                for p in positions {
                    check_finite3("emitter.mesh.positions", *p)?;
                }
                if mesh_areas(positions, indices).iter().sum::<f32>() <= 0.0 {
                    return Err(FlipError::InvalidParameter {
                        name: "emitter.mesh",
                        reason: "total area is zero".into(),
                    });
                }
            }
        }
        Ok(())
    }

    /// Samples `count` particles (position, normal) deterministically from
    /// `rng` and builds them with the emitter's velocity and attributes.
    pub(crate) fn sample(&self, rng: &mut Rng, count: usize, out: &mut Vec<Particle>) {
        let cum = match &self.shape {
            EmitterShape::Mesh { positions, indices } => {
                let a = mesh_areas(positions, indices);
                let mut c = Vec::with_capacity(a.len());
                let mut s = 0.0;
                for x in a {
                    s += x;
                    c.push(s);
                }
                c
            }
            _ => Vec::new(),
        };
        for _ in 0..count {
            let (pos, nrm) = match &self.shape {
                EmitterShape::Box { min, max } => {
                    let p = [
                        rng.range(min[0], max[0]),
                        rng.range(min[1], max[1]),
                        rng.range(min[2], max[2]),
                    ];
                    let c = [
                        0.5 * (min[0] + max[0]),
                        0.5 * (min[1] + max[1]),
                        0.5 * (min[2] + max[2]),
                    ];
                    (p, normalize(sub(p, c)))
                }
                EmitterShape::Sphere { centre, radius } => {
                    // rejection sample the unit ball
                    let mut d;
                    loop {
                        d = [
                            rng.range(-1.0, 1.0),
                            rng.range(-1.0, 1.0),
                            rng.range(-1.0, 1.0),
                        ];
                        let l2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                        if l2 <= 1.0 && l2 > 1e-8 {
                            break;
                        }
                    }
                    let p = [
                        centre[0] + radius * d[0],
                        centre[1] + radius * d[1],
                        centre[2] + radius * d[2],
                    ];
                    (p, normalize(d))
                }
                EmitterShape::Mesh { positions, indices } => {
                    let total = *cum.last().unwrap_or(&0.0);
                    let x = rng.next_f32() * total;
                    let t = pick_triangle(&cum, x);
                    let a = positions[indices[3 * t] as usize];
                    let b = positions[indices[3 * t + 1] as usize];
                    let c = positions[indices[3 * t + 2] as usize];
                    let (mut r1, mut r2) = (rng.next_f32(), rng.next_f32());
                    if r1 + r2 > 1.0 {
                        r1 = 1.0 - r1;
                        r2 = 1.0 - r2;
                    }
                    let e1 = sub(b, a);
                    let e2 = sub(c, a);
                    let p = [
                        a[0] + r1 * e1[0] + r2 * e2[0],
                        a[1] + r1 * e1[1] + r2 * e2[1],
                        a[2] + r1 * e1[2] + r2 * e2[2],
                    ];
                    (p, normalize(cross(e1, e2)))
                }
            };
            let rv = cross(self.angular_velocity, sub(pos, self.pivot));
            let v = [
                self.velocity[0] + rv[0] + self.explosiveness * nrm[0],
                self.velocity[1] + rv[1] + self.explosiveness * nrm[1],
                self.velocity[2] + rv[2] + self.explosiveness * nrm[2],
            ];
            let life = if self.lifetime[0].is_finite() {
                rng.range(self.lifetime[0], self.lifetime[1].min(1e30))
            } else {
                f32::INFINITY
            };
            out.push(Particle {
                position: pos,
                velocity: v,
                age: 0.0,
                lifetime: life,
                temperature: self.temperature,
                density: self.density,
                colour: self.colour,
            });
        }
    }
}

fn normalize(v: [f32; 3]) -> [f32; 3] {
    let l = len3(v);
    if l > 1e-12 {
        [v[0] / l, v[1] / l, v[2] / l]
    } else {
        [0.0; 3]
    }
}

fn mesh_areas(positions: &[[f32; 3]], indices: &[u32]) -> Vec<f32> {
    indices
        .chunks_exact(3)
        .map(|t| {
            let g = |i: u32| positions.get(i as usize).copied().unwrap_or([0.0; 3]);
            let (a, b, c) = (g(t[0]), g(t[1]), g(t[2]));
            0.5 * len3(cross(sub(b, a), sub(c, a)))
        })
        .collect()
}

/// Fills the box `[min, max)` with a jittered lattice of
/// `counts[0] x counts[1] x counts[2]` particles (one per lattice cell, at a
/// uniformly random point of it when `jitter` is 1, at its centre when 0),
/// all sharing `template`'s velocity and attributes.
pub fn fill_box_lattice(
    min: [f32; 3],
    max: [f32; 3],
    counts: [usize; 3],
    jitter: f32,
    seed: u64,
    template: Particle,
) -> Result<Particles> {
    check_finite3("min", min)?;
    check_finite3("max", max)?;
    crate::error::check_range("jitter", jitter, 0.0, 1.0)?;
    if (0..3).any(|a| max[a] <= min[a] || counts[a] == 0) {
        return Err(FlipError::InvalidParameter {
            name: "fill_box_lattice",
            reason: format!("need max > min and counts > 0, got {min:?} {max:?} {counts:?}"),
        });
    }
    // no more than a simulation can hold (`SimParams::max_particles` <= 2^31)
    if counts
        .iter()
        .try_fold(1usize, |n, &c| n.checked_mul(c))
        .is_none_or(|n| n > 1 << 31)
    {
        return Err(FlipError::InvalidParameter {
            name: "fill_box_lattice",
            reason: format!("{counts:?} is more than 2^31 particles"),
        });
    }
    let mut rng = Rng::new(seed);
    let mut out = Particles::default();
    let sp = [
        (max[0] - min[0]) / counts[0] as f32,
        (max[1] - min[1]) / counts[1] as f32,
        (max[2] - min[2]) / counts[2] as f32,
    ];
    for k in 0..counts[2] {
        for j in 0..counts[1] {
            for i in 0..counts[0] {
                let mut p = template;
                let idx = [i, j, k];
                for a in 0..3 {
                    let r = 0.5 + jitter * (rng.next_f32() - 0.5) * 0.999;
                    p.position[a] = min[a] + (idx[a] as f32 + r) * sp[a];
                }
                out.push(p);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pick_triangle_skips_zero_area_triangles() {
        // areas 1, 0, 2, 0: cumulative 1, 1, 3, 3
        let cum = [1.0, 1.0, 3.0, 3.0];
        assert_eq!(pick_triangle(&cum, 0.0), 0);
        assert_eq!(pick_triangle(&cum, 0.999), 0);
        assert_eq!(pick_triangle(&cum, 1.0), 2);
        assert_eq!(pick_triangle(&cum, 2.5), 2);
        // x at the total by rounding: the last triangle with area, not the
        // zero-area one after it
        assert_eq!(pick_triangle(&cum, 3.0), 2);
        assert_eq!(pick_triangle(&[2.0], 2.0), 0);
    }
}
