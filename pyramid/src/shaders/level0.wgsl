// Pyramid level 0 straight from the voxelization's render targets: the talk's
// "unswizzle, blur and downsample" in one pass (taps.wgsl is prepended). Layer L of
// `mrt` holds slices 4L .. 4L + 3 in its four channels; one invocation reads the
// [1 3 3 1]/8 footprint of a layer once, clamps each texel's coverage to [0, 1]
// (overlapping objects add up), and writes the four slices. x and y are halved,
// z is kept: level 0 has the 16 slices of the coverage.
@group(0) @binding(0) var mrt: texture_2d_array<f32>;
@group(0) @binding(1) var dst: texture_storage_3d<r32float, write>;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    let layers = textureNumLayers(mrt);
    if (id.x >= size.x || id.y >= size.y || id.z >= layers) {
        return;
    }
    let ssize = vec2<i32>(textureDimensions(mrt));
    let tx0 = first_tap(id.x, ssize.x, size.x);
    let ty0 = first_tap(id.y, ssize.y, size.y);
    // five texels where the taps fall between texels, else four
    let nx = select(4, 5, tx0.y > 0.0);
    let ny = select(4, 5, ty0.y > 0.0);
    // a kept axis: weight 1, as downsample_cpu multiplies it in
    let wz = 1.0;
    var sum = vec4<f32>(0.0);
    for (var ty = 0; ty < ny; ty++) {
        let y = clamp(i32(ty0.x) + ty, 0, ssize.y - 1);
        let wy = tap_weight(ty, ty0.y);
        for (var tx = 0; tx < nx; tx++) {
            let x = clamp(i32(tx0.x) + tx, 0, ssize.x - 1);
            let texel = saturate(textureLoad(mrt, vec2<i32>(x, y), i32(id.z), 0));
            sum += tap_weight(tx, tx0.y) * wy * wz * texel;
        }
    }
    for (var c = 0u; c < 4u; c++) {
        textureStore(dst, vec3<u32>(id.xy, 4u * id.z + c), vec4<f32>(sum[c], 0.0, 0.0, 0.0));
    }
}
