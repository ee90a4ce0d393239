// The skylight volume (the talk's closing aside: "filling in your 'skylight irradiance
// volume' one slice at a time" from the top, then "render scene using resulting skylight
// volume ... sample volume a few times, off the surface, as per the AO"). The volume
// holds how much of the sky above reaches each voxel; it is sampled `fwd[1].z` of its
// voxels off the surface along the normal (outside the volume the sky is open), and
// darkens the sky ambient whatever the normal's direction.

@group(1) @binding(2) var sky_tex: texture_3d<f32>;
@group(1) @binding(3) var sky_sampler: sampler;

fn skylight_visibility(world: vec3<f32>, n: vec3<f32>) -> f32 {
    let dims = vec3<f32>(textureDimensions(sky_tex));
    let uvw = world_to_uvw(volume, world) + n / dims * fwd[1].z;
    var v = 1.0;
    if (in_volume(uvw)) {
        v = textureSampleLevel(sky_tex, sky_sampler, uvw, 0.0).r;
    }
    return v;
}
