// The sky sweep (the talk's closing aside): fill a skylight volume one slice at a time
// from the top. The top slice is open sky, darkened by its own coverage; each slice
// below takes the slice above, blurred and faded a little, and darkens it by its own
// coverage. One dispatch per slice (the row of volume y, over x and z), then one that
// stores the result into the filterable skylight texture.
//
// The blur is a 3x3 kernel over x and z with weights (a, 1 - 2a, a) per axis, a =
// spread^2 / 2 in voxels of that axis per slice height (clamped to 1/3), so the light
// spreads by `spread` slice heights per slice in world units whatever the voxels'
// shape. Beyond the volume's sides the sky is open (1).

struct Sweep {
    // x: spread, y: strength, z: fade per slice, w: pyramid level
    a: vec4<f32>,
    // xyz: the volume's size
    b: vec4<u32>,
};

@group(0) @binding(0) var<uniform> volume: Volume;
@group(0) @binding(1) var<uniform> sweep: Sweep;
@group(0) @binding(2) var<storage, read_write> vis: array<f32>;
@group(0) @binding(3) var coverage_tex: texture_3d<f32>;
@group(0) @binding(4) var linear_clamp: sampler;
@group(0) @binding(5) var out_tex: texture_storage_3d<rgba16float, write>;
// x: the slice (volume y) this dispatch fills (a dynamic offset per slice)
@group(1) @binding(0) var<uniform> slice: vec4<u32>;

fn index(x: u32, y: u32, z: u32) -> u32 {
    let n = sweep.b.xyz;
    return (z * n.y + y) * n.x + x;
}

// The slice above's value at (x, y, z), open sky beyond the sides.
fn above(x: i32, y: u32, z: i32) -> f32 {
    let n = vec3<i32>(sweep.b.xyz);
    if (x < 0 || x >= n.x || z < 0 || z >= n.z) {
        return 1.0;
    }
    return vis[index(u32(x), y, u32(z))];
}

// The blur weight of one side tap along an axis with voxels `size` wide, for slices
// `height` tall.
fn side(size: f32, height: f32) -> f32 {
    let sigma = sweep.a.x * height / size;
    return min(0.5 * sigma * sigma, 1.0 / 3.0);
}

@compute @workgroup_size(8, 1, 8)
fn fill(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = sweep.b.xyz;
    let y = slice.x;
    if (id.x >= n.x || id.z >= n.z) {
        return;
    }
    let uvw = (vec3<f32>(f32(id.x), f32(y), f32(id.z)) + 0.5) / vec3<f32>(n);
    let cov = textureSampleLevel(coverage_tex, linear_clamp, uvw, sweep.a.w).r;
    var sky = 1.0;
    if (y + 1u < n.y) {
        let voxel = volume.extent.xyz / vec3<f32>(n);
        let ax = side(voxel.x, voxel.y);
        let az = side(voxel.z, voxel.y);
        let wx = array<f32, 3>(ax, 1.0 - 2.0 * ax, ax);
        let wz = array<f32, 3>(az, 1.0 - 2.0 * az, az);
        sky = 0.0;
        for (var k = 0; k < 3; k++) {
            for (var i = 0; i < 3; i++) {
                sky += wx[i] * wz[k] * above(i32(id.x) + i - 1, y + 1u, i32(id.z) + k - 1);
            }
        }
    }
    vis[index(id.x, y, id.z)] = sky * saturate(1.0 - sweep.a.y * cov) * (1.0 - sweep.a.z);
}

@compute @workgroup_size(4, 4, 4)
fn store(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id >= sweep.b.xyz)) {
        return;
    }
    textureStore(out_tex, id, vec4<f32>(vis[index(id.x, id.y, id.z)], 0.0, 0.0, 1.0));
}
