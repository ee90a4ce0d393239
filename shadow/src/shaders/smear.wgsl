// Smear propagation: the occlusion toward each light, built by doubling.
//
// For light-volume voxel x and light l, with unit direction w (texture space) toward
// the light, step s and a skipped distance `bias`, the occlusion is the combination
// (max, or sum for absorption) of the coverage samples at x + (bias + i s) w for
// i = 1 .. 2^passes, those closer than the light and inside the volume. With max, a
// sample t out counts coverage - fade * t (never below 0). The `base` pass
// takes the first sample; pass k combines each voxel's value with the value at
// x + 2^(k-1) s w, which holds the next 2^(k-1) samples of the same ray (a point on the
// ray toward a light has the same ray), so `passes` dispatches reach 2^passes samples.
//
// The values live in f32 storage buffers, light l's volume after light l - 1's
// (x fastest), one invocation per voxel looping over the lights. The doubling filters
// trilinearly by hand (8 loads, clamped to the edge), exact on every adapter. Voxels
// farther from a point light than its radius plus one voxel diagonal are skipped
// (stored 0): the splat gives them no light. The margin keeps every voxel the splat
// lights from filtering a skipped one (a filter point lies nearer the light than its
// voxel, and its 8 texels within a diagonal of it), which matters for a falloff curve
// that is still bright at the radius.

struct Smear {
    // x: step s (texture-space length), y: this pass's offset in steps (2^(k-1)),
    // z: bias (texture-space length), w: pyramid level of the coverage
    a: vec4<f32>,
    // xyz: light-volume size, w: 1 to sum (absorption) instead of max
    b: vec4<u32>,
    // x: coverage lost per unit of texture-space distance (max only; the talk's
    // "biased by the smear distance")
    c: vec4<f32>,
};

@group(0) @binding(0) var<uniform> volume: Volume;
@group(0) @binding(1) var<uniform> frame: Frame;
@group(0) @binding(2) var<storage, read> lights: array<Light>;
@group(0) @binding(3) var<uniform> smear: Smear;
@group(0) @binding(4) var<storage, read> src: array<f32>;
@group(0) @binding(5) var<storage, read_write> dst: array<f32>;
@group(0) @binding(6) var coverage_tex: texture_3d<f32>;
@group(0) @binding(7) var linear_clamp: sampler;

struct Ray {
    // unit texture-space direction toward the light
    dir: vec3<f32>,
    // distance to it in texture space (huge for the sun)
    dist: f32,
    // false beyond a point light's radius plus one voxel diagonal
    lit: bool,
};

// The ray toward light `l` from `uvw`, as the splat measures it.
fn toward(l: u32, uvw: vec3<f32>) -> Ray {
    let light = lights[l];
    var r: Ray;
    var v: vec3<f32>;
    r.lit = true;
    if (light_is_sun(light)) {
        v = light.position_radius.xyz / volume.extent.xyz * SUN_REACH;
    } else {
        v = world_to_uvw(volume, light.position_radius.xyz) - uvw;
        let diagonal = length(volume.extent.xyz / vec3<f32>(smear.b.xyz));
        // the smear does not shadow a glow: its occlusion stays 0 (visibility 1)
        r.lit = length(v * volume.extent.xyz) < light.position_radius.w + diagonal
            && !light_is_glow(light);
    }
    r.dist = length(v);
    r.dir = v / max(r.dist, 1e-12);
    return r;
}

fn inside(q: vec3<f32>) -> bool {
    return in_volume(q);
}

fn index(l: u32, c: vec3<u32>) -> u32 {
    let n = smear.b.xyz;
    return ((l * n.z + c.z) * n.y + c.y) * n.x + c.x;
}

// Trilinear filtering of light `l`'s volume in `src` at `q` (texel centres, clamped).
fn filtered(l: u32, q: vec3<f32>) -> f32 {
    let n = smear.b.xyz;
    let x = clamp(q * vec3<f32>(n) - 0.5, vec3<f32>(0.0), vec3<f32>(n - 1u));
    let lo = vec3<u32>(x);
    let hi = min(lo + 1u, n - 1u);
    let t = x - vec3<f32>(lo);
    var c: array<f32, 4>;
    for (var i = 0u; i < 4u; i++) {
        let y = select(lo.y, hi.y, (i & 1u) == 1u);
        let z = select(lo.z, hi.z, (i & 2u) == 2u);
        let a = src[index(l, vec3<u32>(lo.x, y, z))];
        let b = src[index(l, vec3<u32>(hi.x, y, z))];
        c[i] = a + (b - a) * t.x;
    }
    let c0 = c[0] + (c[1] - c[0]) * t.y;
    let c1 = c[2] + (c[3] - c[2]) * t.y;
    return c0 + (c1 - c0) * t.z;
}

fn centre(id: vec3<u32>) -> vec3<f32> {
    return (vec3<f32>(id) + 0.5) / vec3<f32>(smear.b.xyz);
}

@compute @workgroup_size(4, 4, 4)
fn base(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id >= smear.b.xyz)) {
        return;
    }
    let uvw = centre(id);
    let step = smear.a.x;
    let at = smear.a.z + step;
    for (var l = 0u; l < frame.counts.x; l++) {
        let r = toward(l, uvw);
        let q = uvw + r.dir * at;
        var occ = 0.0;
        if (r.lit && at < r.dist && inside(q)) {
            occ = textureSampleLevel(coverage_tex, linear_clamp, q, smear.a.w).r;
            if (smear.b.w == 1u) {
                // absorption: coverage times the step's world length, in widths of a
                // light-volume voxel (x), so a medium absorbs alike along every axis
                // although the voxels are deeper than wide
                let width = volume.extent.x / f32(smear.b.x);
                occ *= length(r.dir * step * volume.extent.xyz) / width;
            } else {
                occ = max(occ - smear.c.x * at, 0.0);
            }
        }
        dst[index(l, id)] = occ;
    }
}

@compute @workgroup_size(4, 4, 4)
fn double(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id >= smear.b.xyz)) {
        return;
    }
    let uvw = centre(id);
    let off = smear.a.y * smear.a.x;
    for (var l = 0u; l < frame.counts.x; l++) {
        let r = toward(l, uvw);
        var e = 0.0;
        if (r.lit) {
            e = src[index(l, id)];
            let q = uvw + r.dir * off;
            if (off < r.dist && inside(q)) {
                let far = filtered(l, q);
                if (smear.b.w == 1u) {
                    e += far;
                } else {
                    // the far voxel's samples lie `off` farther from this one
                    e = max(e, far - smear.c.x * off);
                }
            }
        }
        dst[index(l, id)] = e;
    }
}
