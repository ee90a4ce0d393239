//! Where the volume sits in world space (talk: "but now in world space. world is
//! flat-ish; quantize to stop crawling; clamp maximum size").

use glam::Vec3;
use voxlight_scene::Aabb;

/// Coverage voxels per snapping unit: the voxel of the pyramid's coarsest level
/// (x and y halve three times, z twice: 360p x 16 -> 45p x 4).
pub const SNAP_CELLS: [u32; 3] = [8, 8, 4];

/// The world-space box the coverage and light volumes cover.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Min corner.
    pub origin: Vec3,
    /// Size.
    pub extent: Vec3,
}

impl Placement {
    /// Fits the volume to `bounds` (padded): it covers at most `max_extent` per axis
    /// of them, centred on `anchor` where the scene is larger than that, with the origin snapped
    /// to whole snapping units ([`SNAP_CELLS`] voxels of a `resolution` grid) when `snap`
    /// is set.
    ///
    /// Snapping keeps the voxel lattice fixed in world space while the anchor (the
    /// camera) moves, so the lighting sampled at a world point does not change as the
    /// volume follows the camera. The unit of the snap is [`SNAP_CELLS`] voxels: the
    /// voxel of the coarsest pyramid level, so every level's lattice (and the light
    /// volume's) stays put, not just the finest, when `resolution` is a whole number
    /// of units per axis (640 x 360 x 16 is); other sizes keep only the finest lattice. The extent is one unit larger than
    /// the covered size (`res / (res - SNAP_CELLS)` times it: 640/632 in x at 640
    /// voxels, 16/12 in z at 16 slices) so the snapped box still covers what it must.
    pub fn fit(
        bounds: Aabb,
        padding: f32,
        max_extent: Vec3,
        anchor: Vec3,
        resolution: [u32; 3],
        snap: bool,
    ) -> Placement {
        let b = if bounds.is_empty() {
            Aabb::new(Vec3::splat(-1.0), Vec3::splat(1.0))
        } else {
            bounds.padded(padding)
        };
        let cells = Vec3::new(
            SNAP_CELLS[0] as f32,
            SNAP_CELLS[1] as f32,
            SNAP_CELLS[2] as f32,
        );
        let res = Vec3::new(
            resolution[0] as f32,
            resolution[1] as f32,
            resolution[2] as f32,
        )
        .max(cells * 2.0);
        let needed = b.extent().min(max_extent).max(Vec3::splat(1e-3));
        let voxel = needed / (res - cells);
        let extent = voxel * res;
        let lo = b.min;
        let hi = (b.max - needed).max(lo);
        let mut origin = (anchor - needed * 0.5).clamp(lo, hi);
        if snap {
            let unit = voxel * cells;
            origin = (origin / unit).floor() * unit;
        }
        Placement { origin, extent }
    }

    /// World size of one voxel at `resolution`.
    pub fn voxel_size(&self, resolution: [u32; 3]) -> Vec3 {
        self.extent
            / Vec3::new(
                resolution[0] as f32,
                resolution[1] as f32,
                resolution[2] as f32,
            )
    }

    /// World -> clip of an orthographic camera looking down -z at the box: x to
    /// [-1, 1], y to [1, -1] (flipped, so render-target row 0 holds the volume's min y
    /// and a texel's row agrees with the texture coordinate `(y - origin.y) / extent.y`),
    /// depth 0 at the front (max z) to 1 at the back.
    pub fn voxelize_matrix(&self) -> glam::Mat4 {
        let o = self.origin;
        let e = self.extent;
        glam::Mat4::from_cols(
            glam::Vec4::new(2.0 / e.x, 0.0, 0.0, 0.0),
            glam::Vec4::new(0.0, -2.0 / e.y, 0.0, 0.0),
            glam::Vec4::new(0.0, 0.0, -1.0 / e.z, 0.0),
            glam::Vec4::new(
                -1.0 - 2.0 * o.x / e.x,
                1.0 + 2.0 * o.y / e.y,
                (o.z + e.z) / e.z,
                1.0,
            ),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_small_scenes_and_clamps_large_ones() {
        let b = Aabb::new(Vec3::new(-2.0, 0.0, -1.0), Vec3::new(2.0, 3.0, 1.0));
        let p = Placement::fit(b, 0.0, Vec3::splat(100.0), Vec3::ZERO, [64, 32, 16], false);
        assert!((p.origin - b.min).length() < 1e-6);
        assert!(
            p.extent.x >= 4.0 && p.extent.x < 4.0 * 64.0 / 56.0 + 1e-4,
            "{p:?}"
        );
        let big = Aabb::new(Vec3::splat(-50.0), Vec3::splat(50.0));
        let p = Placement::fit(
            big,
            0.0,
            Vec3::new(10.0, 10.0, 10.0),
            Vec3::new(3.0, 0.0, 0.0),
            [64, 32, 16],
            false,
        );
        assert!((p.origin.x - -2.0).abs() < 1e-5, "{p:?}");
        assert!(p.extent.x <= 10.0 * 64.0 / 56.0 + 1e-4);
    }

    #[test]
    fn snapping_keeps_the_lattice_fixed() {
        let big = Aabb::new(Vec3::splat(-50.0), Vec3::splat(50.0));
        let res = [64, 32, 16];
        let p0 = Placement::fit(big, 0.0, Vec3::splat(10.0), Vec3::ZERO, res, true);
        let v = p0.voxel_size(res);
        let unit = v * Vec3::new(8.0, 8.0, 4.0);
        let mut moves = 0;
        let mut last = p0.origin;
        // the anchor crosses several snapping units (1.43 in x, 2.86 in y)
        for i in 0..20 {
            let a = Vec3::new(i as f32 * 0.37, i as f32 * 0.29, 0.0);
            let p = Placement::fit(big, 0.0, Vec3::splat(10.0), a, res, true);
            let cells = (p.origin - p0.origin) / unit;
            assert!(
                (cells - cells.round()).abs().max_element() < 1e-3,
                "{cells:?}"
            );
            // the snapped box still covers the 10-unit region around the anchor
            let want = a - Vec3::splat(5.0);
            assert!(
                p.origin.cmple(want + 1e-4).all()
                    && (p.origin + p.extent)
                        .cmpge(want + Vec3::splat(10.0) - 1e-4)
                        .all(),
                "anchor {a}: {p:?} does not cover {want} + 10"
            );
            if p.origin != last {
                moves += 1;
                last = p.origin;
            }
        }
        assert!(moves >= 4, "the snapped origin moved {moves} times");
    }

    #[test]
    fn voxelize_matrix_maps_the_box_to_clip_space() {
        let p = Placement {
            origin: Vec3::new(-1.0, 2.0, -3.0),
            extent: Vec3::new(4.0, 2.0, 6.0),
        };
        let m = p.voxelize_matrix();
        let lo = m * glam::Vec4::new(-1.0, 2.0, -3.0, 1.0);
        let hi = m * glam::Vec4::new(3.0, 4.0, 3.0, 1.0);
        assert!(
            (lo - glam::Vec4::new(-1.0, 1.0, 1.0, 1.0)).length() < 1e-5,
            "{lo}"
        );
        assert!(
            (hi - glam::Vec4::new(1.0, -1.0, 0.0, 1.0)).length() < 1e-5,
            "{hi}"
        );
    }
}
