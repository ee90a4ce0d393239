// Blur + 2:1 downsample of pyramid level 1 from level 0, or 2 from 1 (taps.wgsl is
// prepended): the [1 3 3 1]/8 kernel on all three axes, its four taps one source
// texel apart around the destination texel's centre.
@group(0) @binding(0) var src: texture_3d<f32>;
@group(0) @binding(1) var dst: texture_storage_3d<r32float, write>;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (any(id >= size)) {
        return;
    }
    let ssize = vec3<i32>(textureDimensions(src));
    let tx0 = first_tap(id.x, ssize.x, size.x);
    let ty0 = first_tap(id.y, ssize.y, size.y);
    let tz0 = first_tap(id.z, ssize.z, size.z);
    // five texels where the taps fall between texels, else four
    let nx = select(4, 5, tx0.y > 0.0);
    let ny = select(4, 5, ty0.y > 0.0);
    let nz = select(4, 5, tz0.y > 0.0);
    var sum = 0.0;
    for (var tz = 0; tz < nz; tz++) {
        let z = clamp(i32(tz0.x) + tz, 0, ssize.z - 1);
        let wz = tap_weight(tz, tz0.y);
        for (var ty = 0; ty < ny; ty++) {
            let y = clamp(i32(ty0.x) + ty, 0, ssize.y - 1);
            let wy = tap_weight(ty, ty0.y);
            for (var tx = 0; tx < nx; tx++) {
                let x = clamp(i32(tx0.x) + tx, 0, ssize.x - 1);
                sum += tap_weight(tx, tx0.y) * wy * wz * textureLoad(src, vec3<i32>(x, y, z), 0).r;
            }
        }
    }
    textureStore(dst, id, vec4<f32>(sum, 0.0, 0.0, 0.0));
}
