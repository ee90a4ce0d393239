// Motion blur of a moving camera and moving objects: each pixel's motion over the
// shutter from the depth buffer, the object motion and the camera's displacement, and
// a scatter-as-gather blur along it, of one layer or of two (the transparent layers
// apart from the surface behind them; see src/motion_blur.rs; the CPU versions are
// voxlight_lightvol::motion_blur_cpu and motion_blur_layers_cpu).

@group(0) @binding(0) var hdr_tex: texture_2d<f32>;
@group(0) @binding(1) var depth_tex: texture_depth_2d;
// [0] x: near, y: far, z: tan(fov / 2), w: aspect (width / height);
// [1] xyz: the camera's view-space displacement from mid-exposure to the shutter's
//     close, w: 1 to blur, 0 to copy;
// [2] x: the longest half motion in pixels, y: gather taps;
// [3], [4], [5] xyz: the view rotation's rows (world to view)
@group(0) @binding(2) var<uniform> mb: array<vec4<f32>, 6>;
// the longest half motion (pixels) in each TILE x TILE block of pixels: of the opaque
// surface (xy) and of the front layer (zw)
@group(0) @binding(3) var tile_tex: texture_2d<f32>;
// each pixel's object motion from mid-exposure to the shutter's close, world units
@group(0) @binding(4) var velocity_tex: texture_2d<f32>;
// each pixel's half motion in pixels, computed once by fs_velocity: of the opaque
// surface (xy) and of the front layer (zw, 0 where it covers nothing)
@group(0) @binding(5) var motion_tex: texture_2d<f32>;
// the split's two layers (split.wgsl): the surface behind (rgb) and the front layer
// (premultiplied colour, coverage)
@group(0) @binding(6) var split_behind: texture_2d<f32>;
@group(0) @binding(7) var split_front: texture_2d<f32>;
// the forward pass's transparent distances and object motion, weighted by coverage
@group(0) @binding(8) var distance_tex: texture_2d<f32>;
@group(0) @binding(9) var front_velocity_tex: texture_2d<f32>;
// the fog's front layer (what it lets through in alpha): the coverage the forward
// pass's distances and motions are weighted by, and where the layer has a motion
@group(0) @binding(10) var coverage_tex: texture_2d<f32>;

// Two layers (the pipelines of the split frame) or one.
override TWO_LAYERS: bool = false;

const TILE = 8;
// see COVERED in src/layers.rs
const COVERED = 1e-4;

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

// The front layer's half motion at p, which it covers by `cover`: its mean distance
// along the pixel's ray, to the view axis, and its mean object motion.
fn front_velocity_at(p: vec2<i32>, cover: f32, size: vec2<f32>) -> vec2<f32> {
    let c = vec2<f32>(p) + 0.5;
    let ndc = vec2<f32>(2.0 * c.x / size.x - 1.0, 1.0 - 2.0 * c.y / size.y);
    let s = ndc * vec2<f32>(mb[0].z * mb[0].w, mb[0].z);
    let z = textureLoad(distance_tex, p, 0).r / cover / sqrt(1.0 + dot(s, s));
    return velocity(c, z, textureLoad(front_velocity_tex, p, 0).xyz / cover, size);
}

// Each pixel's half motion in pixels, once, for the passes below: the opaque
// surface's, and with two layers the front layer's where it covers the pixel.
@fragment
fn fs_velocity(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<f32>(textureDimensions(depth_tex));
    let p = vec2<i32>(pos.xy);
    var front = vec2<f32>(0.0);
    if (TWO_LAYERS) {
        let cover = 1.0 - textureLoad(coverage_tex, p, 0).a;
        if (cover > COVERED) {
            front = front_velocity_at(p, cover, size);
        }
    }
    return vec4<f32>(velocity_at(p, size), front);
}

// The longest half motions of a block of TILE x TILE pixels (the first of equals):
// the opaque surface's and the front layer's.
@fragment
fn fs_tiles(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(motion_tex));
    let t = vec2<i32>(pos.xy) * TILE;
    var m = vec4<f32>(0.0);
    for (var y = 0; y < TILE; y++) {
        for (var x = 0; x < TILE; x++) {
            let p = min(t + vec2<i32>(x, y), size - 1);
            let v = textureLoad(motion_tex, p, 0);
            if (dot(v.xy, v.xy) > dot(m.xy, m.xy)) {
                m = vec4<f32>(v.xy, m.zw);
            }
            if (dot(v.zw, v.zw) > dot(m.zw, m.zw)) {
                m = vec4<f32>(m.xy, v.zw);
            }
        }
    }
    return m;
}

// A pixel's offset of its taps along their line, in [0, 1).
fn jitter(p: vec2<i32>) -> f32 {
    let h = ((u32(p.x) * 0x9E3779B9u) ^ (u32(p.y) * 0x85EBCA6Bu)) * 0xC2B2AE35u;
    return f32(h >> 8u) / 16777216.0;
}

// The longest motions of the blocks within the longest half motion of p's: the
// opaque surface's (at least p's own `vp`) and the front layer's.
fn longest(p: vec2<i32>, vp: vec2<f32>) -> vec4<f32> {
    let tiles = vec2<i32>(textureDimensions(tile_tex));
    let reach_tiles = i32(ceil(mb[2].x / f32(TILE)));
    let here = p / TILE;
    var vn = vec4<f32>(vp, 0.0, 0.0);
    for (var ty = -reach_tiles; ty <= reach_tiles; ty++) {
        for (var tx = -reach_tiles; tx <= reach_tiles; tx++) {
            let t = clamp(here + vec2<i32>(tx, ty), vec2<i32>(0), tiles - 1);
            let v = textureLoad(tile_tex, t, 0);
            if (dot(v.xy, v.xy) > dot(vn.xy, vn.xy)) {
                vn = vec4<f32>(v.xy, vn.zw);
            }
            if (dot(v.zw, v.zw) > dot(vn.zw, vn.zw)) {
                vn = vec4<f32>(vn.xy, v.zw);
            }
        }
    }
    return vn;
}

// The pixel tap k of n lands on: along d at t of len, t = -1 + 2 (k + j) / n.
fn tap_at(pos: vec2<f32>, t: f32, d: vec2<f32>, len: f32, isize: vec2<i32>) -> vec2<i32> {
    return clamp(vec2<i32>(floor(pos + d * (t * len))), vec2<i32>(0), isize - 1);
}

// Taps on a line through the pixel as long as the longest motion reaching it, `vn`
// (at least half a pixel), odd taps along the pixel's own motion `vp` where it has
// one. A tap in front of the pixel is smeared over its own motion: it reaches this
// pixel by `saturate(v - r + 0.5)` at `r` pixels, over a length `max(2 v, 1)`; a tap
// behind (or level with) the pixel shows through the pixel's own smear, so reaches
// by the pixel's motion. The taps in front cover the pixel by the sum of their
// weights (at most 1), and the rest is the mean of the pixel and the taps behind it.
fn smear_opaque(src: texture_2d<f32>, pos: vec2<f32>, vp: vec2<f32>, vn: vec2<f32>) -> vec3<f32> {
    let isize = vec2<i32>(textureDimensions(src));
    let p = vec2<i32>(pos);
    let zp = view_depth(textureLoad(depth_tex, p, 0));
    let lp = length(vp);
    let len = length(vn);
    let dn = vn / len;
    var dp = dn;
    if (lp >= 0.5) {
        dp = vp / lp;
    }
    let n = u32(mb[2].y);
    let spacing = 2.0 * len / f32(n);
    let j = jitter(p);
    let w0 = 1.0 / max(2.0 * lp, 1.0);
    var back = textureLoad(src, p, 0).rgb * w0;
    var back_w = w0;
    var front = vec3<f32>(0.0);
    var front_w = 0.0;
    for (var k = 0u; k < n; k++) {
        let t = -1.0 + 2.0 * (f32(k) + j) / f32(n);
        var d = dn;
        if ((k & 1u) == 1u) {
            d = dp;
        }
        let q = tap_at(pos, t, d, len, isize);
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
        let c = textureLoad(src, q, 0).rgb;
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
    return out;
}

// The front layer's motion at q: its own where the transparent surfaces cover q,
// else (a hole, or only a blurred front's halo) the longest in reach `vn`: it moves
// with the layer around it.
fn front_motion(q: vec2<i32>, vn: vec2<f32>) -> vec2<f32> {
    if (1.0 - textureLoad(coverage_tex, q, 0).a > COVERED) {
        return textureLoad(motion_tex, q, 0).zw;
    }
    return vn;
}

// The front layer's smear (premultiplied colour and coverage) along its longest
// motion in reach `vn` (at least half a pixel): as the opaque one, one surface, each
// tap smeared over its own motion.
fn smear_front(pos: vec2<f32>, vn: vec2<f32>) -> vec4<f32> {
    let isize = vec2<i32>(textureDimensions(split_front));
    let p = vec2<i32>(pos);
    let own = textureLoad(split_front, p, 0);
    let vp = front_motion(p, vn);
    let lp = length(vp);
    let len = length(vn);
    let dn = vn / len;
    var dp = dn;
    if (lp >= 0.5) {
        dp = vp / lp;
    }
    let n = u32(mb[2].y);
    let spacing = 2.0 * len / f32(n);
    let j = jitter(p);
    let w0 = 1.0 / max(2.0 * lp, 1.0);
    var sum = own * w0;
    var wsum = w0;
    for (var k = 0u; k < n; k++) {
        let t = -1.0 + 2.0 * (f32(k) + j) / f32(n);
        var d = dn;
        if ((k & 1u) == 1u) {
            d = dp;
        }
        let q = tap_at(pos, t, d, len, isize);
        let c = textureLoad(split_front, q, 0);
        let v = length(front_motion(q, vn));
        let reach = saturate(v - abs(t) * len + 0.5);
        if (reach <= 0.0) {
            continue;
        }
        let wk = spacing * reach / max(2.0 * v, 1.0);
        sum += c * wk;
        wsum += wk;
    }
    return sum / wsum;
}

@fragment
fn fs_blur(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(pos.xy);
    let centre = textureLoad(hdr_tex, p, 0);
    if (mb[1].w == 0.0) {
        return centre;
    }
    let vp = textureLoad(motion_tex, p, 0).xy;
    let vn = longest(p, vp);
    let moves = length(vn.xy) >= 0.5;
    if (!TWO_LAYERS) {
        if (!moves) {
            // nothing moves as much as half a pixel here
            return centre;
        }
        return vec4<f32>(smear_opaque(hdr_tex, pos.xy, vp, vn.xy), centre.a);
    }
    let front_moves = length(vn.zw) >= 0.5;
    if (!moves && !front_moves) {
        return centre;
    }
    var behind = textureLoad(split_behind, p, 0).rgb;
    if (moves) {
        behind = smear_opaque(split_behind, pos.xy, vp, vn.xy);
    }
    var front = textureLoad(split_front, p, 0);
    if (front_moves) {
        front = smear_front(pos.xy, vn.zw);
    }
    return vec4<f32>(behind * (1.0 - front.a) + front.rgb, centre.a);
}
