//! `keys`, `alive` and `sort` stages: cell keys per particle, removal of
//! dead particles, and a stable counting sort by cell so that every grid
//! row's particles are contiguous.

use rayon::prelude::*;

use crate::grid::GridFrame;
use crate::particles::Particles;

/// Why a particle was removed in the last `alive` stage (counts).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Removed {
    /// Left the grid box.
    pub outside: usize,
    /// Faster than the speed cap, or not finite.
    pub too_fast: usize,
    /// Found inside a solid cell (solids moved onto it).
    pub in_solid: usize,
    /// Lifetime expired (gas).
    pub expired: usize,
}

impl Removed {
    /// Adds another count.
    pub fn add(&mut self, o: &Removed) {
        self.outside += o.outside;
        self.too_fast += o.too_fast;
        self.in_solid += o.in_solid;
        self.expired += o.expired;
    }

    /// Total removed.
    pub fn total(&self) -> usize {
        self.outside + self.too_fast + self.in_solid + self.expired
    }
}

const DEAD_OUTSIDE: u32 = u32::MAX;
const DEAD_FAST: u32 = u32::MAX - 1;
const DEAD_SOLID: u32 = u32::MAX - 2;
const DEAD_EXPIRED: u32 = u32::MAX - 3;

/// The `keys` + `alive` rule: a particle's linear cell index, or a dead
/// marker when it expired, is too fast (or not finite), left the grid box
/// or sits in a solid cell. Shared by [`keys`] and by the advection stage,
/// which keys each particle right after moving it.
#[derive(Clone, Copy)]
pub(crate) struct KeyRule<'a> {
    origin: [f32; 3],
    inv_h: f32,
    dims: [usize; 3],
    /// `dims` as `f32`, for the range test.
    dims_f: [f32; 3],
    max_speed2: f32,
    solid: &'a [bool],
}

impl<'a> KeyRule<'a> {
    pub(crate) fn new(frame: &GridFrame, solid: &'a [bool], max_speed: f32) -> Self {
        Self {
            origin: frame.origin(),
            inv_h: 1.0 / frame.cell_size,
            dims: frame.dims,
            dims_f: frame.dims.map(|n| n as f32),
            max_speed2: max_speed * max_speed,
            solid,
        }
    }

    /// Key of a particle at world `pos` with velocity `vel`.
    #[inline(always)]
    pub(crate) fn key(&self, pos: [f32; 3], vel: [f32; 3], age: f32, lifetime: f32) -> u32 {
        if age >= lifetime {
            return DEAD_EXPIRED;
        }
        let s2 = vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2];
        if s2.is_nan() || s2 > self.max_speed2 {
            return DEAD_FAST;
        }
        let d = self.dims;
        let mut c = [0usize; 3];
        for a in 0..3 {
            let g = (pos[a] - self.origin[a]) * self.inv_h;
            if !(g >= 0.0 && g < self.dims_f[a]) {
                return DEAD_OUTSIDE;
            }
            c[a] = (g as i32 as usize).min(d[a] - 1);
        }
        let key = c[0] + d[0] * (c[1] + d[1] * c[2]);
        if self.solid[key] {
            return DEAD_SOLID;
        }
        key as u32
    }
}

/// Computes every particle's cell key with [`KeyRule`].
pub(crate) fn keys(p: &Particles, rule: &KeyRule) -> Vec<u32> {
    (0..p.len())
        .into_par_iter()
        .map(|i| {
            rule.key(
                [p.px[i], p.py[i], p.pz[i]],
                [p.vx[i], p.vy[i], p.vz[i]],
                p.age[i],
                p.lifetime[i],
            )
        })
        .collect()
}

/// Stable counting sort by key (`sort`); drops dead particles. Returns the
/// per-cell start offsets (`cell_count + 1` entries) and the removal counts.
pub(crate) fn sort_particles(
    p: &mut Particles,
    keys: &[u32],
    cell_count: usize,
) -> (Vec<u32>, Removed) {
    let mut removed = Removed::default();
    let mut count = vec![0u32; cell_count + 1];
    for &k in keys {
        match k {
            DEAD_OUTSIDE => removed.outside += 1,
            DEAD_FAST => removed.too_fast += 1,
            DEAD_SOLID => removed.in_solid += 1,
            DEAD_EXPIRED => removed.expired += 1,
            _ => count[k as usize + 1] += 1,
        }
    }
    for c in 0..cell_count {
        count[c + 1] += count[c];
    }
    let alive = count[cell_count] as usize;
    let mut perm = vec![0u32; alive];
    let mut next = count.clone();
    let mut sorted = true;
    let mut last = 0u32;
    for (i, &k) in keys.iter().enumerate() {
        if (k as usize) < cell_count {
            let slot = &mut next[k as usize];
            perm[*slot as usize] = i as u32;
            *slot += 1;
            if k < last {
                sorted = false;
            }
            last = k;
        }
    }
    if !(sorted && alive == keys.len()) {
        p.permute(&perm);
    }
    (count, removed)
}
