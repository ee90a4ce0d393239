// The sky sweep (the talk's closing aside): fill a skylight volume one layer at a time
// from the top (a layer is a row of the volume in y; the talk's "slice"). The top layer
// is open sky darkened by its own coverage; each layer below takes the layer above,
// blurred and faded a little, and darkens it by its own coverage. One dispatch per
// layer, then one that stores the result into the filterable skylight texture.
//
// The blur is separable over x and z, three taps per axis: weights (a, 1 - 2a, a) at
// offsets (-d, 0, d) voxels of that axis. For a standard deviation of `sigma` voxels
// (`spread` layer heights in world units), a = sigma^2 / 2 and d = 1 up to
// sigma^2 = 2/3, and beyond that a = 1/3 and d = sigma * sqrt(3/2), the taps filtered
// linearly between voxels. Beyond the volume's sides the sky is open (1).

struct Sweep {
    // x: spread, y: strength, z: fade per layer, w: pyramid level
    a: vec4<f32>,
    // xyz: the volume's size
    b: vec4<u32>,
};

@group(0) @binding(0) var<uniform> volume: Volume;
@group(0) @binding(1) var<uniform> sweep: Sweep;
@group(0) @binding(2) var<storage, read_write> skylight: array<f32>;
@group(0) @binding(3) var coverage_tex: texture_3d<f32>;
@group(0) @binding(4) var linear_clamp: sampler;
@group(0) @binding(5) var out_tex: texture_storage_3d<rgba16float, write>;
// x: the layer (volume y) this dispatch fills: a dynamic offset per layer, since the
// layers must run one after another, each in its own dispatch
@group(1) @binding(0) var<uniform> layer: vec4<u32>;

fn index(x: u32, y: u32, z: u32) -> u32 {
    let n = sweep.b.xyz;
    return (z * n.y + y) * n.x + x;
}

// Layer y's value at voxel (x, z), open sky beyond the sides.
fn at(x: i32, y: u32, z: i32) -> f32 {
    let n = vec3<i32>(sweep.b.xyz);
    if (x < 0 || x >= n.x || z < 0 || z >= n.z) {
        return 1.0;
    }
    return skylight[index(u32(x), y, u32(z))];
}

// Layer y's value at fractional voxel position (x, z), filtered bilinearly.
fn filtered(x: f32, y: u32, z: f32) -> f32 {
    let x0 = floor(x);
    let z0 = floor(z);
    let t = vec2<f32>(x - x0, z - z0);
    let i = i32(x0);
    let k = i32(z0);
    let a = mix(at(i, y, k), at(i + 1, y, k), t.x);
    let b = mix(at(i, y, k + 1), at(i + 1, y, k + 1), t.x);
    return mix(a, b, t.y);
}

// The blur along an axis with voxels `size` wide, for layers `height` tall: the side
// taps' weight (x) and offset in voxels (y).
fn kernel(size: f32, height: f32) -> vec2<f32> {
    let sigma = sweep.a.x * height / size;
    let v = sigma * sigma;
    if (v <= 2.0 / 3.0) {
        return vec2<f32>(0.5 * v, 1.0);
    }
    return vec2<f32>(1.0 / 3.0, sigma * sqrt(1.5));
}

@compute @workgroup_size(8, 1, 8)
fn fill(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = sweep.b.xyz;
    let y = layer.x;
    if (id.x >= n.x || id.z >= n.z) {
        return;
    }
    let uvw = (vec3<f32>(f32(id.x), f32(y), f32(id.z)) + 0.5) / vec3<f32>(n);
    let cov = textureSampleLevel(coverage_tex, linear_clamp, uvw, sweep.a.w).r;
    var sky = 1.0;
    if (y + 1u < n.y) {
        let voxel = volume.extent.xyz / vec3<f32>(n);
        let kx = kernel(voxel.x, voxel.y);
        let kz = kernel(voxel.z, voxel.y);
        let wx = array<f32, 3>(kx.x, 1.0 - 2.0 * kx.x, kx.x);
        let wz = array<f32, 3>(kz.x, 1.0 - 2.0 * kz.x, kz.x);
        sky = 0.0;
        for (var k = 0; k < 3; k++) {
            for (var i = 0; i < 3; i++) {
                let x = f32(id.x) + f32(i - 1) * kx.y;
                let z = f32(id.z) + f32(k - 1) * kz.y;
                sky += wx[i] * wz[k] * filtered(x, y + 1u, z);
            }
        }
    }
    skylight[index(id.x, y, id.z)] = sky * saturate(1.0 - sweep.a.y * cov) * (1.0 - sweep.a.z);
}

@compute @workgroup_size(4, 4, 4)
fn store(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id >= sweep.b.xyz)) {
        return;
    }
    textureStore(out_tex, id, vec4<f32>(skylight[index(id.x, id.y, id.z)], 0.0, 0.0, 1.0));
}
