// Motion blur of a moving camera: each pixel's motion over the shutter from the depth
// buffer and the camera's displacement, and a scatter-as-gather blur along it (see
// src/motion_blur.rs; the CPU version is voxlight_lightvol::motion_blur_cpu).

@group(0) @binding(0) var hdr_tex: texture_2d<f32>;
@group(0) @binding(1) var depth_tex: texture_depth_2d;
// [0] x: near, y: far, z: tan(fov / 2), w: aspect (width / height);
// [1] xyz: the camera's view-space displacement from mid-exposure to the shutter's
//     close, w: 1 to blur, 0 to copy;
// [2] x: the longest half motion in pixels, y: gather taps;
// [3], [4], [5] xyz: the view rotation's rows (world to view)
@group(0) @binding(2) var<uniform> mb: array<vec4<f32>, 6>;
// the longest half motion (xy, pixels) in each TILE x TILE block of pixels
@group(0) @binding(3) var tile_tex: texture_2d<f32>;
// each pixel's object motion from mid-exposure to the shutter's close, world units
@group(0) @binding(4) var velocity_tex: texture_2d<f32>;
// each pixel's half motion in pixels (xy), computed once by fs_velocity
@group(0) @binding(5) var motion_tex: texture_2d<f32>;

const TILE = 8;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// Distance along the view axis of a depth-buffer value (glam's perspective_rh, [0, 1]).
fn view_depth(d: f32) -> f32 {
    // f n / (f - d (f - n)), without the product f n (past f32's range for a scene
    // 1e19 away)
    return mb[0].x / (1.0 - d * (1.0 - mb[0].x / mb[0].y));
}

// The pixel position of view-space point q (its depth kept at least the near plane's).
fn project(q: vec3<f32>, size: vec2<f32>) -> vec2<f32> {
    let z = max(-q.z, mb[0].x);
    let ndc = vec2<f32>(q.x / (z * mb[0].z * mb[0].w), q.y / (z * mb[0].z));
    return vec2<f32>((ndc.x + 1.0) * 0.5 * size.x, (1.0 - ndc.y) * 0.5 * size.y);
}

// Half the motion over the shutter, in pixels, of the point at view depth z seen at
// pixel position c on an object moving `object` world units from mid-exposure to the
// close: where it is seen at the shutter's close less where at its opening, over 2, at
// most the longest.
fn velocity(c: vec2<f32>, z: f32, object: vec3<f32>, size: vec2<f32>) -> vec2<f32> {
    let ndc = vec2<f32>(2.0 * c.x / size.x - 1.0, 1.0 - 2.0 * c.y / size.y);
    let p = vec3<f32>(ndc.x * mb[0].z * mb[0].w * z, ndc.y * mb[0].z * z, -z);
    // the point's displacement from the camera's, in view space
    let o = vec3<f32>(dot(mb[3].xyz, object), dot(mb[4].xyz, object), dot(mb[5].xyz, object));
    let s = o - mb[1].xyz;
    var v = (project(p + s, size) - project(p - s, size)) * 0.5;
    // a point at an infinite or NaN depth does not move (and takes no NaN into the
    // tiles' maxima)
    if (!(abs(v.x) <= 1e30 && abs(v.y) <= 1e30)) {
        v = vec2<f32>(0.0);
    }
    let l = length(v);
    if (l > mb[2].x) {
        return v * (mb[2].x / l);
    }
    return v;
}

fn velocity_at(p: vec2<i32>, size: vec2<f32>) -> vec2<f32> {
    let z = view_depth(textureLoad(depth_tex, p, 0));
    return velocity(vec2<f32>(p) + 0.5, z, textureLoad(velocity_tex, p, 0).xyz, size);
}

// Each pixel's half motion in pixels, once, for the passes below.
@fragment
fn fs_velocity(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<f32>(textureDimensions(depth_tex));
    return vec4<f32>(velocity_at(vec2<i32>(pos.xy), size), 0.0, 0.0);
}

// The longest half motion of a block of TILE x TILE pixels (the first of equals).
@fragment
fn fs_tiles(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(motion_tex));
    let t = vec2<i32>(pos.xy) * TILE;
    var m = vec2<f32>(0.0);
    for (var y = 0; y < TILE; y++) {
        for (var x = 0; x < TILE; x++) {
            let p = min(t + vec2<i32>(x, y), size - 1);
            let v = textureLoad(motion_tex, p, 0).xy;
            if (dot(v, v) > dot(m, m)) {
                m = v;
            }
        }
    }
    return vec4<f32>(m, 0.0, 0.0);
}

// A pixel's offset of its taps along their line, in [0, 1).
fn jitter(p: vec2<i32>) -> f32 {
    let h = ((u32(p.x) * 0x9E3779B9u) ^ (u32(p.y) * 0x85EBCA6Bu)) * 0xC2B2AE35u;
    return f32(h >> 8u) / 16777216.0;
}

// Taps on a line through the pixel as long as the longest motion reaching it (of the
// blocks within the longest half motion of this one's), odd taps along the pixel's
// own motion where it has one. A tap in front of the pixel is smeared over its own
// motion: it reaches this pixel by `saturate(v - r + 0.5)` at `r` pixels, over a
// length `max(2 v, 1)`; a tap behind (or level with) the pixel shows through the
// pixel's own smear, so reaches by the pixel's motion. The taps in front cover the
// pixel by the sum of their weights (at most 1), and the rest is the mean of the
// pixel and the taps behind it.
@fragment
fn fs_blur(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let isize = vec2<i32>(textureDimensions(hdr_tex));
    let size = vec2<f32>(isize);
    let p = vec2<i32>(pos.xy);
    let centre = textureLoad(hdr_tex, p, 0);
    if (mb[1].w == 0.0) {
        return centre;
    }
    let zp = view_depth(textureLoad(depth_tex, p, 0));
    let vp = textureLoad(motion_tex, p, 0).xy;
    let lp = length(vp);
    let tiles = vec2<i32>(textureDimensions(tile_tex));
    let reach_tiles = i32(ceil(mb[2].x / f32(TILE)));
    let here = p / TILE;
    var vn = vp;
    for (var ty = -reach_tiles; ty <= reach_tiles; ty++) {
        for (var tx = -reach_tiles; tx <= reach_tiles; tx++) {
            let t = clamp(here + vec2<i32>(tx, ty), vec2<i32>(0), tiles - 1);
            let v = textureLoad(tile_tex, t, 0).xy;
            if (dot(v, v) > dot(vn, vn)) {
                vn = v;
            }
        }
    }
    let len = length(vn);
    if (len < 0.5) {
        // nothing moves as much as half a pixel here
        return centre;
    }
    let dn = vn / len;
    var dp = dn;
    if (lp >= 0.5) {
        dp = vp / lp;
    }
    let n = u32(mb[2].y);
    let spacing = 2.0 * len / f32(n);
    let j = jitter(p);
    let w0 = 1.0 / max(2.0 * lp, 1.0);
    var back = centre.rgb * w0;
    var back_w = w0;
    var front = vec3<f32>(0.0);
    var front_w = 0.0;
    for (var k = 0u; k < n; k++) {
        let t = -1.0 + 2.0 * (f32(k) + j) / f32(n);
        var d = dn;
        if ((k & 1u) == 1u) {
            d = dp;
        }
        let o = d * (t * len);
        let q = clamp(vec2<i32>(floor(pos.xy + o)), vec2<i32>(0), isize - 1);
        let zq = view_depth(textureLoad(depth_tex, q, 0));
        let is_front = zq < zp;
        var v = lp;
        if (is_front) {
            v = length(textureLoad(motion_tex, q, 0).xy);
        }
        let reach = saturate(v - abs(t) * len + 0.5);
        if (reach <= 0.0) {
            continue;
        }
        let wk = spacing * reach / max(2.0 * v, 1.0);
        let c = textureLoad(hdr_tex, q, 0).rgb;
        if (is_front) {
            front += c * wk;
            front_w += wk;
        } else {
            back += c * wk;
            back_w += wk;
        }
    }
    let a = min(front_w, 1.0);
    var out = back / back_w * (1.0 - a);
    if (front_w > 0.0) {
        out += front / front_w * a;
    }
    return vec4<f32>(out, centre.a);
}
