// Smear visibility: the splat reads the occlusion propagated for its own voxel and
// light (smear.wgsl: light l's volume after light l - 1's, x fastest).
// vis_params: x strength, y 1 for absorption (exp(-strength * occ)), else the smear's
// max (saturate(1 - strength * occ)).

@group(1) @binding(0) var<storage, read> smear_occ: array<f32>;

fn visibility(pos: vec3<f32>, to_light: vec3<f32>, light: u32) -> f32 {
    // the splat's own volume size: its voxels are the smear's
    let n = textureDimensions(sh0_out);
    let c = min(vec3<u32>(pos * vec3<f32>(n)), n - 1u);
    let occ = smear_occ[((light * n.z + c.z) * n.y + c.y) * n.x + c.x];
    if (vis_params.y > 0.5) {
        return exp(-vis_params.x * occ);
    }
    return saturate(1.0 - vis_params.x * occ);
}
