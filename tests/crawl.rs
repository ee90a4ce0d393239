//! The talk's "quantize to stop crawling": as the volume follows the camera in
//! sub-voxel steps, the lighting at fixed world points stays constant when the volume
//! origin is snapped, and visibly changes when it is not.

use glam::Vec3;
use voxlight::graph::{texel::decode_f16, Gpu, Graph};
use voxlight::lightvol::SH0;
use voxlight::scene::Scene;
use voxlight::voxel::{Placement, VoxelParams, VoxelizeNode};

/// Trilinear sample of an RGBA volume (x fastest) at texture coordinate `uvw`.
fn trilinear(v: &[f32], size: [u32; 3], uvw: Vec3, channel: usize) -> f32 {
    let s = Vec3::new(size[0] as f32, size[1] as f32, size[2] as f32);
    let t = (uvw * s - 0.5).clamp(Vec3::ZERO, s - 1.0);
    let i0 = t.floor();
    let f = t - i0;
    let at = |x: u32, y: u32, z: u32| {
        let (x, y, z) = (x.min(size[0] - 1), y.min(size[1] - 1), z.min(size[2] - 1));
        v[(((z * size[1] + y) * size[0] + x) * 4) as usize + channel]
    };
    let (x, y, z) = (i0.x as u32, i0.y as u32, i0.z as u32);
    let mut acc = 0.0;
    for dz in 0..2 {
        for dy in 0..2 {
            for dx in 0..2 {
                let w = (if dx == 1 { f.x } else { 1.0 - f.x })
                    * (if dy == 1 { f.y } else { 1.0 - f.y })
                    * (if dz == 1 { f.z } else { 1.0 - f.z });
                acc += w * at(x + dx, y + dy, z + dz);
            }
        }
    }
    acc
}

/// Largest change, over 10 sub-voxel anchor steps, of SH0 (green) sampled at fixed
/// world points, relative to the largest value seen.
fn crawl(gpu: &Gpu, snap: bool) -> f32 {
    let mut scene = Scene::builtin("diorama").unwrap();
    // smaller than the set, so the volume must follow its anchor
    scene.volume.max_extent = [14.0, 8.0, 9.0];
    scene.volume.snap = snap;
    let mut g = Graph::new();
    g.add(voxlight::voxel::SceneNode::new(&scene, 16.0 / 9.0).unwrap())
        .unwrap();
    g.add(VoxelizeNode::new(&scene)).unwrap();
    g.add(voxlight::pyramid::PyramidNode::new()).unwrap();
    g.add(voxlight::shadow::gather_node(Default::default()).unwrap())
        .unwrap();
    g.set_param("voxelize.width", "160").unwrap();
    g.set_param("voxelize.height", "90").unwrap();
    let base: VoxelParams = serde_json::from_value(g.params()["voxelize"].clone()).unwrap();
    let size = g.plan(&[SH0.name()]).unwrap().sizes["sh0"];
    let mut cg = g
        .compile(gpu, &[SH0.name()])
        .unwrap_or_else(|e| panic!("{e}"));
    let voxel = VoxelizeNode::new(&scene)
        .with_params(base.clone())
        .unwrap()
        .placement()
        .voxel_size([160, 90, 16]);

    // fixed world points in the middle of the set, well inside every placement
    let points: Vec<Vec3> = (0..6)
        .flat_map(|i| {
            (0..4).map(move |j| Vec3::new(-3.0 + i as f32 * 1.1, 2.0 + j as f32 * 1.3, 0.5))
        })
        .collect();
    let mut samples: Vec<Vec<f32>> = Vec::new();
    let mut origins = Vec::new();
    for step in 0..10 {
        // sub-voxel steps that add up to more than one snapping unit (8 voxels), so the
        // snapped origin does jump once along x
        let shift = [
            step as f32 * 0.93 * voxel.x,
            step as f32 * 0.37 * voxel.y,
            0.0,
        ];
        let params = VoxelParams {
            anchor_shift: shift,
            ..base.clone()
        };
        cg.set_param(
            "voxelize.anchor_shift",
            &serde_json::to_string(&shift).unwrap(),
        )
        .unwrap();
        let placement: Placement = VoxelizeNode::new(&scene)
            .with_params(params)
            .unwrap()
            .placement();
        origins.push(placement.origin);
        cg.run(gpu).unwrap();
        let sh0 = decode_f16(&cg.read_texture(gpu, SH0, 0).unwrap());
        samples.push(
            points
                .iter()
                .map(|p| trilinear(&sh0, size, (*p - placement.origin) / placement.extent, 1))
                .collect(),
        );
    }
    let moved = origins.iter().filter(|o| **o != origins[0]).count();
    println!("snap {snap}: volume origin differs from the first in {moved} of 10 steps");
    assert!(moved > 0, "the volume must move");
    let peak = samples.iter().flatten().cloned().fold(0.0f32, f32::max);
    assert!(peak > 0.05, "the sample points must be lit (peak {peak})");
    let change = samples
        .iter()
        .flat_map(|s| s.iter().zip(&samples[0]).map(|(a, b)| (a - b).abs()))
        .fold(0.0f32, f32::max);
    change / peak
}

#[test]
fn snapping_stops_crawling() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let snapped = crawl(&gpu, true);
    let unsnapped = crawl(&gpu, false);
    println!("max relative change of lighting at fixed world points over 10 sub-voxel steps: snapped {snapped:.2e}, unsnapped {unsnapped:.2e}");
    // a snapped lattice stays put, so the same world points read the same texels
    // with the same weights: only f32 rounding of the shifted coordinates is left
    // (measured 2e-7); a lattice shift of a fraction of a voxel changes the weights
    // by far more than 1e-5
    assert!(snapped < 1e-5, "snapped volume crawls: {snapped}");
    assert!(
        unsnapped > 1e-2,
        "unsnapped volume should visibly crawl: {unsnapped}"
    );
}
