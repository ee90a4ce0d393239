// Single scattering (talk: "we ray-march in screenspace rays from eye to z buffer,
// through SH0 volume ... at 160p and we jitter the rays on a 2x2 stratified grid, and
// then blur it out with a separable gaussian blur ... final comp controlled by user
// with 'foginess' slider").
//
// A homogeneous medium of extinction sigma = fog density * foginess, albedo 1 and an
// isotropic phase 1 / 4pi. The light reaching a point is SH0.rgb * SH1.w, the
// volume's estimate of sum(colour * falloff^2 * visibility) that the forward pass
// also shades with (one light: exactly that at voxel centres; between them the
// product of the two trilinear samples). Four passes, all full-screen triangles:
// fs_march (low resolution), fs_blur_x, fs_blur_y, fs_composite (output resolution).

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> volume: Volume;
@group(0) @binding(2) var depth_tex: texture_depth_2d;
@group(0) @binding(3) var sh0_tex: texture_3d<f32>;
@group(0) @binding(4) var sh1_tex: texture_3d<f32>;
@group(0) @binding(5) var lin: sampler;
@group(0) @binding(6) var<uniform> fog: FogParams;
@group(0) @binding(7) var blur_src: texture_2d<f32>;
@group(0) @binding(8) var hdr_tex: texture_2d<f32>;
@group(0) @binding(9) var fog_tex: texture_2d<f32>;
@group(0) @binding(10) var transparent_tex: texture_2d<f32>;
@group(0) @binding(11) var transparent_distance_tex: texture_2d<f32>;

struct FogParams {
    // x: foginess (scales the scene's fog density), y: march steps, z: blur sigma
    // (low-resolution pixels), w: unused
    knobs: vec4<f32>,
    // xy: march resolution, zw: unused (the output resolution is the z buffer's)
    sizes: vec4<f32>,
};

const INV_4PI: f32 = 0.07957747;
// "no surface": rays that hit nothing march to the far side of the volume
const FAR: f32 = 1e30;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

fn sigma() -> f32 {
    return frame.sky.w * fog.knobs.x;
}

// The output resolution: the z buffer's.
fn full_size() -> vec2<f32> {
    return vec2<f32>(textureDimensions(depth_tex));
}

// World position at depth-buffer value `d` of the point `at` of the output image, in
// output pixels (a pixel's centre at its index + 0.5).
fn unproject_at(at: vec2<f32>, d: f32) -> vec3<f32> {
    let full = full_size();
    let ndc = vec2<f32>(at.x / full.x * 2.0 - 1.0, 1.0 - at.y / full.y * 2.0);
    let p = frame.inv_view_proj * vec4<f32>(ndc, d, 1.0);
    return p.xyz / p.w;
}

// World position of output pixel `px`'s centre at depth-buffer value `d`.
fn unproject(px: vec2<i32>, d: f32) -> vec3<f32> {
    return unproject_at(vec2<f32>(px) + 0.5, d);
}

// Distance from the eye along the ray through `at` (output pixels) to the depth that
// output pixel `px` holds (FAR if none).
fn surface_distance_at(at: vec2<f32>, px: vec2<i32>) -> f32 {
    let d = textureLoad(depth_tex, px, 0);
    if (d >= 1.0) {
        return FAR;
    }
    return distance(unproject_at(at, d), frame.camera_pos.xyz);
}

// Distance from the eye to the surface seen through output pixel `px` (FAR if none).
fn surface_distance(px: vec2<i32>) -> f32 {
    return surface_distance_at(vec2<f32>(px) + 0.5, px);
}

// The part `[a, b]` of the eye ray through `at` (output pixels) that the march covers:
// inside the light volume, before the depth output pixel `px` holds.
fn march_interval_at(at: vec2<f32>, px: vec2<i32>) -> vec2<f32> {
    let eye = frame.camera_pos.xyz;
    let dir = normalize(unproject_at(at, 1.0) - eye);
    let t_end = surface_distance_at(at, px);
    let inv = 1.0 / select(dir, vec3<f32>(1e-20), abs(dir) < vec3<f32>(1e-20));
    let ta = (volume.origin.xyz - eye) * inv;
    let tb = (volume.origin.xyz + volume.extent.xyz - eye) * inv;
    let t_in = max(max(min(ta.x, tb.x), min(ta.y, tb.y)), min(ta.z, tb.z));
    let t_out = min(min(max(ta.x, tb.x), max(ta.y, tb.y)), max(ta.z, tb.z));
    return vec2<f32>(max(t_in, 0.0), min(t_out, t_end));
}

// `march_interval_at` for output pixel `px`'s own centre.
fn march_interval(px: vec2<i32>) -> vec2<f32> {
    return march_interval_at(vec2<f32>(px) + 0.5, px);
}

@fragment
fn fs_march(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let s = sigma();
    if (s <= 0.0) {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    // the ray through this march pixel's centre (in output pixels), where the
    // composite's bilinear upsampling reads it back; it ends at the depth of the
    // output pixel under that point
    let full = full_size();
    let at = pos.xy / fog.sizes.xy * full;
    let px = vec2<i32>(min(floor(at), full - 1.0));
    let eye = frame.camera_pos.xyz;
    let dir = normalize(unproject_at(at, 1.0) - eye);
    let ab = march_interval_at(at, px);
    let a = ab.x;
    let b = ab.y;
    if (b <= a) {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    let n = max(u32(fog.knobs.y), 1u);
    let step = (b - a) / f32(n);
    // 2x2 stratified jitter of the sample points: each pixel of a 2x2 block samples
    // its own quarter of every step; the blur averages the four
    let q = vec2<u32>(pos.xy) & vec2<u32>(1u);
    let jitter = (f32(q.x + 2u * q.y) + 0.5) * 0.25;
    var sum = vec3<f32>(0.0);
    var t0 = exp(-s * a);
    for (var k = 0u; k < n; k++) {
        let s0 = a + f32(k) * step;
        let t1 = exp(-s * (s0 + step));
        let uvw = world_to_uvw(volume, eye + dir * (s0 + jitter * step));
        let sh0 = textureSampleLevel(sh0_tex, lin, uvw, 0.0).rgb;
        let sh1 = textureSampleLevel(sh1_tex, lin, uvw, 0.0);
        // exact integral of sigma * exp(-sigma t) over the step
        sum += (t0 - t1) * sh0 * sh1.w;
        t0 = t1;
    }
    return vec4<f32>(sum * INV_4PI, 1.0);
}

// One axis of the separable gaussian blur of the march result.
fn blur(pos: vec4<f32>, axis: vec2<i32>) -> vec4<f32> {
    let p = vec2<i32>(pos.xy);
    let sig = fog.knobs.z;
    let r = i32(clamp(ceil(3.0 * sig), 0.0, 12.0));
    if (r == 0) {
        return textureLoad(blur_src, p, 0);
    }
    let last = vec2<i32>(textureDimensions(blur_src)) - 1;
    var sum = vec3<f32>(0.0);
    var wsum = 0.0;
    for (var k = -r; k <= r; k++) {
        let w = exp(-f32(k * k) / (2.0 * sig * sig));
        sum += w * textureLoad(blur_src, clamp(p + k * axis, vec2<i32>(0), last), 0).rgb;
        wsum += w;
    }
    return vec4<f32>(sum / wsum, 1.0);
}

@fragment
fn fs_blur_x(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return blur(pos, vec2<i32>(1, 0));
}

@fragment
fn fs_blur_y(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return blur(pos, vec2<i32>(0, 1));
}

// The surface seen through the fog, plus the in-scattered light (bilinear from the
// blurred low-resolution result); then the transparent surfaces laid over it, dimmed
// by the fog to their mean distance `t`, with the light scattered in front of them,
// which is the march's times the fraction of its extinction integral before `t`
// (exact where the scattered light is uniform along the ray).
// The frame, and the two layers it is made of (for the nodes that treat them apart):
// `frame = behind * front.a + front.rgb`.
struct Composite {
    @location(0) frame: vec4<f32>,
    // the transparent layers, fogged: premultiplied colour, and what they let through
    @location(1) front: vec4<f32>,
    // the opaque surface, fogged
    @location(2) behind: vec4<f32>,
}

fn layers(behind: vec3<f32>, front: vec4<f32>, a: f32) -> Composite {
    var out: Composite;
    out.frame = vec4<f32>(behind * front.a + front.rgb, a);
    out.front = front;
    out.behind = vec4<f32>(behind, a);
    return out;
}

fn composite(pos: vec4<f32>) -> Composite {
    let p = vec2<i32>(pos.xy);
    let c = textureLoad(hdr_tex, p, 0);
    let tr = textureLoad(transparent_tex, p, 0);
    let s = sigma();
    if (s <= 0.0) {
        return layers(c.rgb, tr, c.a);
    }
    let t_surface = surface_distance(p);
    let transmittance = select(exp(-s * t_surface), 0.0, t_surface >= FAR);
    let scattered = textureSampleLevel(fog_tex, lin, pos.xy / full_size(), 0.0).rgb;
    let opaque = c.rgb * transmittance + scattered;
    let cover = 1.0 - tr.a;
    if (cover <= 0.0) {
        return layers(opaque, vec4<f32>(0.0, 0.0, 0.0, 1.0), c.a);
    }
    let t = textureLoad(transparent_distance_tex, p, 0).r / cover;
    let ab = march_interval(p);
    let ea = exp(-s * ab.x);
    let eb = exp(-s * ab.y);
    let et = exp(-s * clamp(t, ab.x, max(ab.y, ab.x)));
    let before = select(0.0, (ea - et) / (ea - eb), ea - eb > 1e-6);
    let front = tr.rgb * exp(-s * t) + cover * scattered * before;
    return layers(opaque, vec4<f32>(front, tr.a), c.a);
}

@fragment
fn fs_composite(@builtin(position) pos: vec4<f32>) -> Composite {
    return composite(pos);
}

// The frame alone (a scene without transparent objects: no layers to hand on).
@fragment
fn fs_composite_frame(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return composite(pos).frame;
}
