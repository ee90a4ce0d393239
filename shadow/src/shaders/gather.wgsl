// Raymarched gather toward a light through the coverage pyramid, in texture space.
// vis_params: x samples, y max_length, z strength, w pyramid level.

@group(1) @binding(0) var coverage_tex: texture_3d<f32>;
@group(1) @binding(1) var coverage_sampler: sampler;

fn visibility(pos: vec3<f32>, to_light: vec3<f32>, light: u32) -> f32 {
    let samples = i32(vis_params.x);
    let max_length = vis_params.y;
    let l = length(to_light);
    // the talk's lscale: max_length of the way to a light less than one texture
    // unit away (the last 1 - max_length of the path, next to the light, is not
    // sampled), and max_length texture units towards a farther one
    let lscale = min(max_length, max_length / max(l, 1e-6));
    let ff = to_light * lscale;
    var occ = 0.0;
    var last = 0.0;
    // from the light end toward the voxel, stopping short of the voxel itself
    for (var i = samples; i > 1; i--) {
        // one division per tap, as gather_cpu computes it
        let p = pos + ff * (f32(i) / f32(samples));
        // beyond the volume there is no coverage (the sampler would repeat the edge)
        let inside = in_volume(p);
        let samp = select(0.0, textureSampleLevel(coverage_tex, coverage_sampler, p, vis_params.w).r, inside);
        occ += saturate(samp - last);
        // The talk's snippet never updates `last`, which would count every tap's
        // coverage; its evident intent is to count only where coverage rises.
        last = samp;
        // occ never falls: once it darkens fully, the rest of the march cannot matter
        if (occ * vis_params.z >= 1.0) {
            break;
        }
    }
    return saturate(1.0 - occ * vis_params.z);
}
