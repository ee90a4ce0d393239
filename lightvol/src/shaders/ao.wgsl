// World-space AO (talk: "sample the pyramid at increasing distance from
// the surface ... summing at all levels of the hierarchy. instant AO!", and its
// `DynamicAO`). Four samples of the coverage pyramid along the normal bent towards the
// sky (+y): the first step is one level-0 voxel (in texture space, per axis), each
// further step twice the one before, so the samples lie 1, 3, 7 and 15 steps out;
// they read levels 0, 0, 1, 2 (the talk's `tex`, then `tex_lo` with the mip level
// in w rising by one per step). Samples outside the volume count as empty. The
// snippet doubles `iNormal` but adds `aoNormal`;
// the evident intent, doubling the step, is what runs here.
//
// The step is one voxel per axis, as the talk's "say, 1 voxel", not a fixed world
// length. The volume is 16 slices deep over the whole scene, so its voxels are far
// deeper than wide (about 0.71 by 0.082 world units at level 0 in `diorama`) and a
// +z normal reaches about 8.6 times farther in world units than an x or y one. A step of the
// x/y voxel's world length in every direction would leave the first samples of a
// z-facing surface inside the trilinear footprint of its own voxel, and the surface
// would occlude itself.
//
// The bend (`aoNormal.y += 0.75`) is taken in world space, relative to that step: the
// step goes `bend` times its own world length up, so a step along any horizontal
// normal is pushed towards the sky by the same angle, atan(bend) (one along a floor's
// normal lengthens, one along a ceiling's shortens). Added in y-voxels, it would tilt
// an x-facing step by atan(0.75) but a z-facing one, 8.6 times longer, by a ninth of
// that.

@group(1) @binding(0) var ao_tex: texture_3d<f32>;
@group(1) @binding(1) var ao_sampler: sampler;

fn ao_visibility(world: vec3<f32>, n: vec3<f32>) -> f32 {
    let strength = fwd[1].x;
    let bend = fwd[1].y;
    let dims = vec3<f32>(textureDimensions(ao_tex, 0));
    let last = f32(textureNumLevels(ao_tex) - 1u);
    let along = n * volume.extent.xyz / dims;
    var step = (along + vec3<f32>(0.0, bend * length(along), 0.0)) / volume.extent.xyz;
    var uvw = world_to_uvw(volume, world) + step;
    var ao = 0.0;
    for (var i = 0; i < 4; i++) {
        // outside the volume nothing occludes (the sampler would repeat its border)
        let inside = f32(in_volume(uvw));
        ao += inside * textureSampleLevel(ao_tex, ao_sampler, uvw, min(f32(max(i - 1, 0)), last)).r;
        step *= 2.0;
        uvw += step;
    }
    return saturate(1.0 - ao * strength);
}
