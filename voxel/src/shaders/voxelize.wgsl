// Voxelize: one orthographic pass into 4 RGBA targets = 16 coverage slices.
// Each front-facing fragment covers [front - thickness, front] in z (the back is a
// fixed per-object thickness behind the front, the talk's "good enough"). A closed
// surface's back faces add nothing; an open one's (a quad turned away from the
// voxelizing camera) cover [z, z + thickness], its thickness behind it. Box-filtered
// per slice: saturate(zthick - abs(slice - zcen)) * alpha, additively blended, with
// zthick = half the thickness + half a slice, and no slice given more than the
// thickness itself (the exact overlap of the interval with each slice).

@group(0) @binding(0) var<uniform> volume: Volume;
@group(0) @binding(1) var<storage, read> objects: array<ObjectData>;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_z: f32,
    @location(1) @interpolate(flat) object: u32,
};

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>, @location(2) object: u32) -> VsOut {
    var out: VsOut;
    out.clip = volume.voxelize * vec4<f32>(position, 1.0);
    // a front face beyond the volume's depth still covers the slices its
    // thickness reaches (the coverage comes from world_z): keep it from being
    // clipped away (the projection is orthographic, w = 1)
    out.clip.z = clamp(out.clip.z, 0.0, 1.0);
    out.world_z = position.z;
    out.object = object;
    return out;
}

struct FsOut {
    @location(0) s0: vec4<f32>,
    @location(1) s1: vec4<f32>,
    @location(2) s2: vec4<f32>,
    @location(3) s3: vec4<f32>,
};

@fragment
fn fs_main(in: VsOut, @builtin(front_facing) facing: bool) -> FsOut {
    let o = objects[in.object];
    let open = o.thickness.y > 0.5;
    if (!facing && !open) {
        discard;
    }
    // slice units: slice k's centre sits at k
    let scale = f32(volume.coverage_size.z) / volume.extent.z;
    let surface = (in.world_z - volume.origin.z) * scale - 0.5;
    let half_thick = 0.5 * o.thickness.x * scale;
    // the interval lies behind the side the voxelizing camera sees; its ends are cut
    // to the slices' span [-1, 16] (which leaves every slice's coverage as it was),
    // so that a huge thickness does not cancel the fraction out of zcen - k
    let far_end = select(surface + 2.0 * half_thick, surface - 2.0 * half_thick, facing);
    let lo = max(min(surface, far_end), -1.0);
    let hi = min(max(surface, far_end), 16.0);
    let zcen = 0.5 * (lo + hi);
    // +0.5: the box filter of a unit-wide slice turns the interval into a trapezoid;
    // an interval thinner than a slice covers at most its own thickness of any one
    let zthick = vec4<f32>(max(0.5 * (hi - lo), 0.0) + 0.5);
    let most = vec4<f32>(2.0 * half_thick);
    let alpha = o.albedo_alpha.w;
    var out: FsOut;
    out.s0 = min(saturate(zthick - abs(vec4<f32>(0.0, 1.0, 2.0, 3.0) - zcen)), most) * alpha;
    out.s1 = min(saturate(zthick - abs(vec4<f32>(4.0, 5.0, 6.0, 7.0) - zcen)), most) * alpha;
    out.s2 = min(saturate(zthick - abs(vec4<f32>(8.0, 9.0, 10.0, 11.0) - zcen)), most) * alpha;
    out.s3 = min(saturate(zthick - abs(vec4<f32>(12.0, 13.0, 14.0, 15.0) - zcen)), most) * alpha;
    return out;
}
