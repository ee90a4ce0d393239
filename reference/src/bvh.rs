//! A bounding volume hierarchy over the scene's triangles: binned SAH build,
//! Möller–Trumbore intersection, closest-hit and transmittance queries.

use glam::Vec3;
use voxlight_scene::Mesh;

/// Two hits of one object closer than `SAME_CROSSING * (1 + t)` along a ray are one
/// crossing of its surface (a ray through the shared edge of two triangles); every
/// ray of the reference merges hits with this tolerance.
pub(crate) const SAME_CROSSING: f32 = 1e-5;

/// Triangles per leaf at most.
const MAX_LEAF: usize = 4;
/// Barycentric slack, so that a ray through an edge shared by two
/// triangles never slips between them (transmittance merges the double hit).
const EDGE_EPS: f32 = 1e-6;
/// SAH bins per axis.
const BINS: usize = 12;
/// Depth from which nodes split at the median (bounds the tree depth, and
/// with it the traversal stack).
const MEDIAN_DEPTH: u32 = 40;
/// Traversal stack entries: more than the deepest possible tree
/// (`MEDIAN_DEPTH + log2(2^28)` plus the two children).
const STACK: usize = 128;

/// One triangle, prepared for intersection.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tri {
    pub v0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
    /// Vertex normals (for interpolated shading normals).
    pub n: [Vec3; 3],
    /// Index of the source object.
    pub object: u32,
}

impl Tri {
    /// Unnormalised geometric normal, oriented by the counter-clockwise
    /// winding (points to the front side).
    pub fn geometric_normal(&self) -> Vec3 {
        self.e1.cross(self.e2)
    }

    /// The interpolated vertex normal at barycentrics `(u, v)`.
    pub fn shading_normal(&self, u: f32, v: f32) -> Vec3 {
        let n = self.n[0] * (1.0 - u - v) + self.n[1] * u + self.n[2] * v;
        n.normalize_or(self.geometric_normal().normalize_or(Vec3::Z))
    }

    /// Ray parameter and barycentrics of the hit, if the ray hits in
    /// `(tmin, tmax)`. Both sides count.
    #[inline]
    fn intersect(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<(f32, f32, f32)> {
        let p = d.cross(self.e2);
        let det = self.e1.dot(p);
        if det.abs() < 1e-12 {
            return None;
        }
        let inv = 1.0 / det;
        let s = o - self.v0;
        let u = s.dot(p) * inv;
        if !(-EDGE_EPS..=1.0 + EDGE_EPS).contains(&u) {
            return None;
        }
        let q = s.cross(self.e1);
        let v = d.dot(q) * inv;
        if v < -EDGE_EPS || u + v > 1.0 + EDGE_EPS {
            return None;
        }
        let t = self.e2.dot(q) * inv;
        (t > tmin && t < tmax).then_some((t, u, v))
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        let a = self.v0;
        let b = self.v0 + self.e1;
        let c = self.v0 + self.e2;
        (a.min(b).min(c), a.max(b).max(c))
    }
}

#[derive(Debug, Clone, Copy)]
struct Node {
    min: Vec3,
    max: Vec3,
    /// Leaf: first triangle; interior: index of the left child (the right
    /// child follows it).
    first: u32,
    /// Triangles in a leaf; 0 for an interior node.
    count: u32,
}

/// A closest hit.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Hit {
    pub t: f32,
    pub tri: u32,
    pub u: f32,
    pub v: f32,
}

/// The acceleration structure.
#[derive(Debug, Clone, Default)]
pub(crate) struct Bvh {
    pub tris: Vec<Tri>,
    nodes: Vec<Node>,
}

struct Build {
    centroid: Vec3,
    min: Vec3,
    max: Vec3,
}

fn area(min: Vec3, max: Vec3) -> f32 {
    let e = (max - min).max(Vec3::ZERO);
    e.x * e.y + e.y * e.z + e.z * e.x
}

impl Bvh {
    /// Builds the hierarchy over all triangles of `mesh` (degenerate ones
    /// are dropped).
    pub fn new(mesh: &Mesh) -> Bvh {
        let mut tris = Vec::with_capacity(mesh.triangle_count());
        for [a, b, c] in mesh.triangles() {
            let (pa, pb, pc) = (
                Vec3::from(a.position),
                Vec3::from(b.position),
                Vec3::from(c.position),
            );
            let e1 = pb - pa;
            let e2 = pc - pa;
            let area2 = e1.cross(e2).length_squared();
            if area2.is_nan() || area2 <= 0.0 {
                continue;
            }
            tris.push(Tri {
                v0: pa,
                e1,
                e2,
                n: [a.normal.into(), b.normal.into(), c.normal.into()],
                object: a.object,
            });
        }
        let mut info: Vec<Build> = tris
            .iter()
            .map(|t| {
                let (min, max) = t.bounds();
                Build {
                    centroid: (min + max) * 0.5,
                    min,
                    max,
                }
            })
            .collect();
        let mut order: Vec<u32> = (0..tris.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * tris.len().max(1));
        nodes.push(Node {
            min: Vec3::ZERO,
            max: Vec3::ZERO,
            first: 0,
            count: 0,
        });
        if !tris.is_empty() {
            Self::build(&mut nodes, 0, &mut order, 0, &mut info, 0);
        }
        // Pad every box by a relative epsilon so that rays running in a box's
        // face plane (axis-aligned rays along axis-aligned geometry) are
        // never culled by round-off in the slab test.
        for n in &mut nodes {
            n.min -= (n.min.abs() + Vec3::ONE) * 1e-6;
            n.max += (n.max.abs() + Vec3::ONE) * 1e-6;
        }
        let tris = order.iter().map(|&i| tris[i as usize]).collect();
        Bvh { tris, nodes }
    }

    fn build(
        nodes: &mut Vec<Node>,
        node: usize,
        order: &mut [u32],
        first: usize,
        info: &mut [Build],
        depth: u32,
    ) {
        let (mut min, mut max) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        let (mut cmin, mut cmax) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for &i in order.iter() {
            let b = &info[i as usize];
            min = min.min(b.min);
            max = max.max(b.max);
            cmin = cmin.min(b.centroid);
            cmax = cmax.max(b.centroid);
        }
        nodes[node] = Node {
            min,
            max,
            first: first as u32,
            count: order.len() as u32,
        };
        if order.len() <= MAX_LEAF {
            return;
        }
        if depth >= MEDIAN_DEPTH {
            // Deep in a lopsided tree: split at the median centroid on the
            // widest axis, which bounds the depth by MEDIAN_DEPTH + log2(n).
            let axis = (cmax - cmin).max_position();
            let mid = order.len() / 2;
            order.select_nth_unstable_by(mid, |&a, &b| {
                let (ca, cb) = (
                    info[a as usize].centroid[axis],
                    info[b as usize].centroid[axis],
                );
                ca.total_cmp(&cb)
            });
            Self::split(nodes, node, order, first, info, depth, mid);
            return;
        }
        // Binned SAH on all three axes; keep the cheapest split.
        let mut best: Option<(f32, usize, usize)> = None; // (cost, axis, bin)
        let leaf_cost = order.len() as f32 * area(min, max);
        for axis in 0..3 {
            let lo = cmin[axis];
            let hi = cmax[axis];
            if hi.is_nan() || lo.is_nan() || hi <= lo {
                continue;
            }
            let scale = BINS as f32 / (hi - lo);
            let mut bins = [(0usize, Vec3::INFINITY, Vec3::NEG_INFINITY); BINS];
            for &i in order.iter() {
                let b = &info[i as usize];
                let k = (((b.centroid[axis] - lo) * scale) as usize).min(BINS - 1);
                bins[k].0 += 1;
                bins[k].1 = bins[k].1.min(b.min);
                bins[k].2 = bins[k].2.max(b.max);
            }
            // Sweep from the right, then from the left.
            let mut right = [0.0f32; BINS];
            let (mut n, mut bmin, mut bmax) = (0usize, Vec3::INFINITY, Vec3::NEG_INFINITY);
            for k in (1..BINS).rev() {
                n += bins[k].0;
                bmin = bmin.min(bins[k].1);
                bmax = bmax.max(bins[k].2);
                right[k] = if n > 0 {
                    n as f32 * area(bmin, bmax)
                } else {
                    0.0
                };
            }
            let (mut n, mut bmin, mut bmax) = (0usize, Vec3::INFINITY, Vec3::NEG_INFINITY);
            for k in 0..BINS - 1 {
                n += bins[k].0;
                bmin = bmin.min(bins[k].1);
                bmax = bmax.max(bins[k].2);
                if n == 0 || n == order.len() {
                    continue;
                }
                let cost = n as f32 * area(bmin, bmax) + right[k + 1];
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, k));
                }
            }
        }
        let mid = match best {
            Some((cost, axis, k)) if cost < leaf_cost || order.len() > 2 * MAX_LEAF => {
                let lo = cmin[axis];
                let scale = BINS as f32 / (cmax[axis] - lo);
                let mut mid = 0;
                for j in 0..order.len() {
                    let c = info[order[j] as usize].centroid[axis];
                    let bin = (((c - lo) * scale) as usize).min(BINS - 1);
                    if bin <= k {
                        order.swap(j, mid);
                        mid += 1;
                    }
                }
                mid
            }
            Some(_) => return,
            None => {
                // All centroids coincide: split in the middle of the list.
                order.len() / 2
            }
        };
        if mid == 0 || mid == order.len() {
            return;
        }
        Self::split(nodes, node, order, first, info, depth, mid);
    }

    /// Makes `node` an interior node over `order[..mid]` and `order[mid..]`.
    fn split(
        nodes: &mut Vec<Node>,
        node: usize,
        order: &mut [u32],
        first: usize,
        info: &mut [Build],
        depth: u32,
        mid: usize,
    ) {
        let left = nodes.len();
        let placeholder = nodes[node];
        nodes.push(placeholder);
        nodes.push(placeholder);
        nodes[node].first = left as u32;
        nodes[node].count = 0;
        let (l, r) = order.split_at_mut(mid);
        Self::build(nodes, left, l, first, info, depth + 1);
        Self::build(nodes, left + 1, r, first + mid, info, depth + 1);
    }

    #[inline]
    fn slab(node: &Node, o: Vec3, inv: Vec3, tmin: f32, tmax: f32) -> Option<f32> {
        let t0 = (node.min - o) * inv;
        let t1 = (node.max - o) * inv;
        let near = t0.min(t1).max_element().max(tmin);
        let far = t0.max(t1).min_element().min(tmax);
        (near <= far).then_some(near)
    }

    /// Visits, in front-to-back order where cheap, every leaf whose box the
    /// ray segment `(tmin, tmax)` crosses; `f` gets the triangle range and
    /// returns the new `tmax` (or `None` to stop).
    #[inline]
    fn traverse(
        &self,
        o: Vec3,
        d: Vec3,
        tmin: f32,
        mut tmax: f32,
        mut f: impl FnMut(std::ops::Range<usize>, f32) -> Option<f32>,
    ) {
        if self.tris.is_empty() {
            return;
        }
        // Keep the reciprocal finite so that `0 * inv` is never NaN for a
        // ray that starts on a slab plane and runs parallel to it.
        let safe = |c: f32| {
            if c.abs() < 1e-30 {
                1e-30f32.copysign(c)
            } else {
                c
            }
        };
        let inv = Vec3::new(safe(d.x), safe(d.y), safe(d.z)).recip();
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        if Self::slab(&self.nodes[0], o, inv, tmin, tmax).is_none() {
            return;
        }
        stack[sp] = 0;
        sp += 1;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            if Self::slab(node, o, inv, tmin, tmax).is_none() {
                continue;
            }
            if node.count > 0 {
                let r = node.first as usize..(node.first + node.count) as usize;
                match f(r, tmax) {
                    Some(t) => tmax = t,
                    None => return,
                }
                continue;
            }
            let a = node.first as usize;
            let b = a + 1;
            let ta = Self::slab(&self.nodes[a], o, inv, tmin, tmax);
            let tb = Self::slab(&self.nodes[b], o, inv, tmin, tmax);
            // Push the farther child first so the nearer is visited first.
            let (first, second) = match (ta, tb) {
                (Some(x), Some(y)) if x <= y => (Some(b), Some(a)),
                (Some(_), Some(_)) => (Some(a), Some(b)),
                (Some(_), None) => (None, Some(a)),
                (None, Some(_)) => (None, Some(b)),
                (None, None) => (None, None),
            };
            for c in [first, second].into_iter().flatten() {
                if sp < stack.len() {
                    stack[sp] = c as u32;
                    sp += 1;
                }
            }
        }
    }

    /// The nearest hit along `o + t d` with `t` in `(tmin, tmax)`.
    #[cfg(test)]
    pub fn closest(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<Hit> {
        self.closest_where(o, d, tmin, tmax, |_, _| true)
    }

    /// The nearest hit along `o + t d` with `t` in `(tmin, tmax)` for which
    /// `accept(object, t)` holds.
    pub fn closest_where(
        &self,
        o: Vec3,
        d: Vec3,
        tmin: f32,
        tmax: f32,
        accept: impl Fn(u32, f32) -> bool,
    ) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        self.traverse(o, d, tmin, tmax, |range, tmax| {
            let mut tmax = tmax;
            for i in range {
                if let Some((t, u, v)) = self.tris[i]
                    .intersect(o, d, tmin, tmax)
                    .filter(|&(t, _, _)| accept(self.tris[i].object, t))
                {
                    tmax = t;
                    best = Some(Hit {
                        t,
                        tri: i as u32,
                        u,
                        v,
                    });
                }
            }
            Some(tmax)
        });
        best
    }

    /// The product of `1 - alpha` over every surface the segment
    /// `(tmin, tmax)` crosses; `alpha` maps an object index to its opacity.
    /// Hits of one object at the same distance (a shared edge) count once.
    /// Stops early at zero.
    pub fn transmittance(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32, alpha: &[f32]) -> f32 {
        let mut trans = 1.0f32;
        // Recent crossings (object, t): a ray through the shared edge of two
        // triangles of one object crosses one surface, not two.
        let mut seen = [(u32::MAX, 0.0f32); 16];
        let mut next = 0usize;
        self.traverse(o, d, tmin, tmax, |range, tmax| {
            for i in range {
                let tri = &self.tris[i];
                if let Some((t, _, _)) = tri.intersect(o, d, tmin, tmax) {
                    let dup = seen.iter().any(|&(obj, s)| {
                        obj == tri.object && (s - t).abs() <= SAME_CROSSING * (1.0 + t)
                    });
                    if dup {
                        continue;
                    }
                    seen[next % seen.len()] = (tri.object, t);
                    next += 1;
                    let a = alpha.get(tri.object as usize).copied().unwrap_or(1.0);
                    trans *= 1.0 - a;
                    if trans <= 0.0 {
                        trans = 0.0;
                        return None;
                    }
                }
            }
            Some(tmax)
        });
        trans
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxlight_scene::{Object, Scene, Shape, Transform};

    fn spheres() -> Bvh {
        let objects = (0..5)
            .map(|i| Object {
                transform: Transform {
                    translation: [i as f32 * 3.0, 0.0, 0.0],
                    ..Default::default()
                },
                ..Object::new(Shape::Sphere { radius: 1.0 })
            })
            .collect();
        let scene = Scene {
            objects,
            ..Default::default()
        };
        Bvh::new(&scene.mesh().unwrap())
    }

    #[test]
    fn closest_matches_brute_force() {
        let bvh = spheres();
        let mut rng = crate::sampling::Rng::new(7);
        for _ in 0..2000 {
            let o = Vec3::new(rng.next_f32() * 16.0 - 2.0, rng.next_f32() * 6.0 - 3.0, 5.0);
            let d = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, -1.0).normalize();
            let fast = bvh.closest(o, d, 0.0, f32::INFINITY).map(|h| h.t);
            let slow = bvh
                .tris
                .iter()
                .filter_map(|t| t.intersect(o, d, 0.0, f32::INFINITY).map(|h| h.0))
                .fold(None, |m: Option<f32>, t| Some(m.map_or(t, |m| m.min(t))));
            assert_eq!(fast, slow);
        }
    }

    #[test]
    fn axis_parallel_ray_on_a_box_plane() {
        // A ray running exactly in the plane of a box face must still find
        // the box it reaches.
        let scene = Scene {
            objects: vec![Object::new(Shape::Box {
                size: [2.0, 2.0, 2.0],
            })],
            ..Default::default()
        };
        let bvh = Bvh::new(&scene.mesh().unwrap());
        let o = Vec3::new(-5.0, 1.0, 0.3);
        let hit = bvh.closest(o, Vec3::X, 0.0, f32::INFINITY);
        assert!(hit.is_some_and(|h| (h.t - 4.0).abs() < 1e-5), "{hit:?}");
        let hit = bvh.closest(Vec3::new(-5.0, 0.2, 0.3), Vec3::X, 0.0, f32::INFINITY);
        assert!(hit.is_some_and(|h| (h.t - 4.0).abs() < 1e-5));
    }

    #[test]
    fn transmittance_counts_each_surface() {
        let bvh = spheres();
        let o = Vec3::new(-5.0, 0.01, 0.02);
        // Through all five spheres: ten surfaces of alpha 0.5.
        let t = bvh.transmittance(o, Vec3::X, 0.0, 100.0, &[0.5; 5]);
        assert!((t - 0.5f32.powi(10)).abs() < 1e-6, "{t}");
        let t = bvh.transmittance(o, Vec3::X, 0.0, 100.0, &[1.0; 5]);
        assert_eq!(t, 0.0);
        let t = bvh.transmittance(o, Vec3::Y, 0.0, 100.0, &[1.0; 5]);
        assert_eq!(t, 1.0);
    }
}
