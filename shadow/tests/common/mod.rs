//! Helpers shared by the shadow crate's GPU tests.
// each test binary uses its own subset of the helpers
#![allow(dead_code)]

use glam::Vec3;
use voxlight_graph::{texel::decode_f16, wgpu, CompiledGraph, Gpu, Graph, Node};
use voxlight_lightvol::voxel_centre;
use voxlight_pyramid::{PyramidNode, PYRAMID};
use voxlight_scene::Scene;
use voxlight_voxel::gpu::LightGpu;
use voxlight_voxel::{Placement, SceneNode, VoxelizeNode};

/// scene -> voxelize -> pyramid -> `node`, the coverage `width` x `height` (R32F
/// coverage where the adapter filters it, else the RGBA16F fallback), with `settings`
/// set; and the volume's placement.
pub fn graph(
    gpu: &Gpu,
    scene: &Scene,
    node: impl Node + 'static,
    [width, height]: [u32; 2],
    settings: &[(&str, &str)],
) -> (Graph, Placement) {
    let mut g = Graph::new();
    g.add(SceneNode::new(scene, 16.0 / 9.0).unwrap()).unwrap();
    g.add(VoxelizeNode::new(scene)).unwrap();
    g.add(PyramidNode::new()).unwrap();
    g.add(node).unwrap();
    if !gpu.features.contains(wgpu::Features::FLOAT32_FILTERABLE) {
        g.set_param("pyramid.format", "rgba16float").unwrap();
    }
    g.set_param("voxelize.width", &width.to_string()).unwrap();
    g.set_param("voxelize.height", &height.to_string()).unwrap();
    for (k, v) in settings {
        g.set_param(k, v).unwrap_or_else(|e| panic!("{e}"));
    }
    let params = serde_json::from_value(g.params()["voxelize"].clone()).unwrap();
    let placement = VoxelizeNode::new(scene)
        .with_params(params)
        .unwrap()
        .placement();
    (g, placement)
}

/// Pyramid level 0, channel 0, of a graph that ran, with level 0's `size`.
pub fn coverage(cg: &CompiledGraph, gpu: &Gpu, size: [u32; 3]) -> Vec<f32> {
    pyramid_level(cg, gpu, size, 0).0
}

/// Channel 0 of pyramid mip `mip` of a graph that ran, with level 0's `size`; and
/// the mip's size.
pub fn pyramid_level(
    cg: &CompiledGraph,
    gpu: &Gpu,
    size: [u32; 3],
    mip: u32,
) -> (Vec<f32>, [u32; 3]) {
    let s = size.map(|v| (v >> mip).max(1));
    let raw = cg.read_texture(gpu, PYRAMID, mip).unwrap();
    let texels = s.iter().product::<u32>() as usize;
    // R32Float, or RGBA16F where R32F cannot be filtered: take channel 0
    let v = if raw.len() == texels * 4 {
        bytemuck::cast_slice::<u8, f32>(&raw).to_vec()
    } else {
        decode_f16(&raw).chunks_exact(4).map(|c| c[0]).collect()
    };
    assert_eq!(v.len(), texels, "mip {mip}");
    (v, s)
}

/// The visibility of `light` at every light-volume voxel of a `size` volume, recovered
/// from the SH0 read back (RGBA, x fastest): channel `ch` over the light's radiance
/// and falloff there (`LightGpu::falloff_at`; not for a curve, whose knots it does not
/// take). NaN where the falloff is below 0.05 (too faint to measure).
pub fn visibility_from_sh0(
    sh0: &[f32],
    size: [u32; 3],
    placement: &Placement,
    light: &LightGpu,
    ch: usize,
) -> Vec<f32> {
    // a curve's knots are not passed: it would read as falloff 0, every voxel NaN
    assert_ne!(
        light.falloff[0],
        voxlight_voxel::gpu::FALLOFF_CURVE,
        "visibility_from_sh0 takes linear or smooth lights"
    );
    (0..size.iter().product::<u32>())
        .map(|i| {
            let id = [
                i % size[0],
                (i / size[0]) % size[1],
                i / (size[0] * size[1]),
            ];
            let p = voxel_centre(placement, size, id);
            let lp = Vec3::from_slice(&light.position_radius[..3]);
            let falloff = light.falloff_at(&[], (lp - p).length());
            if falloff < 0.05 {
                return f32::NAN;
            }
            sh0[i as usize * 4 + ch] / (light.radiance_kind[ch] * falloff)
        })
        .collect()
}
