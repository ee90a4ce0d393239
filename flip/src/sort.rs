//! `keys`, `alive` and `sort` stages: cell keys per particle, removal of
//! dead particles, and a stable counting sort by cell so that every grid
//! row's particles are contiguous.

use rayon::prelude::*;

use crate::grid::{CellType, GridFrame};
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

/// Computes each particle's cell key (`keys` + `alive`): the linear cell
/// index, or a dead marker.
pub(crate) fn keys(
    p: &Particles,
    frame: &GridFrame,
    cells: &[CellType],
    max_speed: f32,
) -> Vec<u32> {
    let o = frame.origin();
    let ih = 1.0 / frame.cell_size;
    let d = frame.dims;
    let ms2 = max_speed * max_speed;
    (0..p.len())
        .into_par_iter()
        .map(|i| {
            if p.age[i] >= p.lifetime[i] {
                return DEAD_EXPIRED;
            }
            let s2 = p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i];
            if s2.is_nan() || s2 > ms2 {
                return DEAD_FAST;
            }
            let g = [
                (p.px[i] - o[0]) * ih,
                (p.py[i] - o[1]) * ih,
                (p.pz[i] - o[2]) * ih,
            ];
            let mut c = [0usize; 3];
            for a in 0..3 {
                if !(g[a] >= 0.0 && g[a] < d[a] as f32) {
                    return DEAD_OUTSIDE;
                }
                c[a] = (g[a] as i32 as usize).min(d[a] - 1);
            }
            let key = c[0] + d[0] * (c[1] + d[1] * c[2]);
            if cells[key] == CellType::Solid {
                return DEAD_SOLID;
            }
            key as u32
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
