// The skylight volume (the talk's closing aside: "filling in your 'skylight irradiance
// volume' one slice at a time" from the top, then "render scene using resulting skylight
// volume ... sample volume a few times, off the surface, as per the AO"). The volume
// holds how much of the sky above reaches each voxel; it is sampled `fwd[1].w` times
// (1 to 4), at 1, 3, 7 and 15 times `fwd[1].z` of its voxels off the surface along the
// normal (the AO's spacing; outside the volume the sky is open), and the mean darkens
// the sky ambient whatever the normal's direction.

@group(1) @binding(2) var sky_tex: texture_3d<f32>;
@group(1) @binding(3) var sky_sampler: sampler;

fn skylight_visibility(world: vec3<f32>, n: vec3<f32>) -> f32 {
    let dims = vec3<f32>(textureDimensions(sky_tex));
    let base = world_to_uvw(volume, world);
    let count = u32(fwd[1].w);
    var sum = 0.0;
    var reach = 1.0;
    for (var i = 0u; i < count; i = i + 1u) {
        let uvw = base + n / dims * (fwd[1].z * reach);
        var v = 1.0;
        if (in_volume(uvw)) {
            v = textureSampleLevel(sky_tex, sky_sampler, uvw, 0.0).r;
        }
        sum = sum + v;
        reach = 2.0 * reach + 1.0;
    }
    return sum / f32(max(count, 1u));
}
