// Unpack 4 RGBA layers (slice = 4 * layer + channel) into a 3D coverage texture.
@group(0) @binding(0) var mrt: texture_2d_array<f32>;
@group(0) @binding(1) var coverage: texture_storage_3d<r32float, write>;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(coverage);
    if (any(id >= size)) {
        return;
    }
    let texel = textureLoad(mrt, id.xy, i32(id.z / 4u), 0);
    // overlapping objects add up; coverage is a fraction of the voxel
    textureStore(coverage, id, vec4<f32>(saturate(texel[id.z % 4u]), 0.0, 0.0, 0.0));
}
