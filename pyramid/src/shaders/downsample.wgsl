// Blur + 2:1 downsample of one pyramid level. Reduced axes: 4 taps [1 3 3 1]/8 around
// the pair of source texels; a kept axis (z of the first level): the source texel.
@group(0) @binding(0) var src: texture_3d<f32>;
@group(0) @binding(1) var dst: texture_storage_3d<r32float, write>;

const W4 = array<f32, 4>(0.125, 0.375, 0.375, 0.125);

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (any(id >= size)) {
        return;
    }
    let ssize = vec3<i32>(textureDimensions(src));
    let reduce_z = ssize.z > i32(size.z);
    let zt = select(1, 4, reduce_z);
    var sum = 0.0;
    for (var tz = 0; tz < zt; tz++) {
        var z = i32(id.z);
        var wz = 1.0;
        if (reduce_z) {
            z = 2 * i32(id.z) - 1 + tz;
            wz = W4[tz];
        }
        z = clamp(z, 0, ssize.z - 1);
        for (var ty = 0; ty < 4; ty++) {
            let y = clamp(2 * i32(id.y) - 1 + ty, 0, ssize.y - 1);
            for (var tx = 0; tx < 4; tx++) {
                let x = clamp(2 * i32(id.x) - 1 + tx, 0, ssize.x - 1);
                sum += W4[tx] * W4[ty] * wz * textureLoad(src, vec3<i32>(x, y, z), 0).r;
            }
        }
    }
    textureStore(dst, id, vec4<f32>(sum, 0.0, 0.0, 0.0));
}
