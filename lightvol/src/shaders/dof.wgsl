// Depth of field: a thin lens's circle of confusion per pixel from the depth buffer,
// and a scatter-as-gather blur (see src/dof.rs; the CPU version is
// voxlight_lightvol::dof_cpu).

@group(0) @binding(0) var hdr_tex: texture_2d<f32>;
@group(0) @binding(1) var depth_tex: texture_depth_2d;
// [0] x: near, y: far, z: focus distance, w: circle of confusion in pixels per unit
//     of `|z - focus| / z` (aperture * (height / 2) / (focus * tan(fov / 2)));
// [1] x: the largest radius in pixels, y: gather taps, z: 1 to blur, 0 to copy
@group(0) @binding(2) var<uniform> dof: array<vec4<f32>, 2>;
// the largest circle of confusion in each TILE x TILE block of pixels
@group(0) @binding(3) var tile_tex: texture_2d<f32>;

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
    return dof[0].x / (1.0 - d * (1.0 - dof[0].x / dof[0].y));
}

// The circle of confusion's radius in pixels at view depth z, at most the largest.
fn coc(z: f32) -> f32 {
    return min(dof[0].w * abs(z - dof[0].z) / z, dof[1].x);
}

// Tap k of n on a golden-angle spiral filling the unit disk evenly.
fn tap(k: u32, n: u32) -> vec2<f32> {
    let r = sqrt((f32(k) + 0.5) / f32(n));
    let a = f32(k) * 2.39996323;
    return r * vec2<f32>(cos(a), sin(a));
}

// The largest circle of confusion of a block of TILE x TILE pixels.
@fragment
fn fs_tiles(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(depth_tex));
    let t = vec2<i32>(pos.xy) * TILE;
    var m = 0.0;
    for (var y = 0; y < TILE; y++) {
        for (var x = 0; x < TILE; x++) {
            let p = min(t + vec2<i32>(x, y), size - 1);
            m = max(m, coc(view_depth(textureLoad(depth_tex, p, 0))));
        }
    }
    return vec4<f32>(m, 0.0, 0.0, 0.0);
}

// Each tap, at `r` pixels, spreads its colour over its own circle (radius `c`): it
// reaches this pixel by `saturate(c - r + 0.5)`, over an area `pi max(c, 0.5)^2`, and
// stands for `pi R^2 / n` pixels of the search disk (the pixel itself for 1). The
// search radius R is the largest circle of the blocks within the largest radius of
// this pixel's (no circle from farther reaches it), so small circles get the taps as
// densely as large ones. A tap behind this pixel is cut to this pixel's circle, so a
// sharp foreground does not take the blur of what lies behind it.
@fragment
fn fs_dof(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(hdr_tex));
    let p = vec2<i32>(pos.xy);
    let centre = textureLoad(hdr_tex, p, 0);
    if (dof[1].z == 0.0) {
        return centre;
    }
    let zc = view_depth(textureLoad(depth_tex, p, 0));
    let cc = coc(zc);
    let tiles = vec2<i32>(textureDimensions(tile_tex));
    let reach_tiles = i32(ceil(dof[1].x / f32(TILE)));
    let here = p / TILE;
    var big = cc;
    for (var ty = -reach_tiles; ty <= reach_tiles; ty++) {
        for (var tx = -reach_tiles; tx <= reach_tiles; tx++) {
            let t = clamp(here + vec2<i32>(tx, ty), vec2<i32>(0), tiles - 1);
            big = max(big, textureLoad(tile_tex, t, 0).r);
        }
    }
    if (big < 0.5) {
        // no circle reaches past this pixel
        return centre;
    }
    let n = u32(dof[1].y);
    let area = 3.14159265 * big * big / f32(n);
    var w = 1.0 / (3.14159265 * max(cc, 0.5) * max(cc, 0.5)) * saturate(cc + 0.5);
    var sum = centre.rgb * w;
    var wsum = w;
    for (var k = 0u; k < n; k++) {
        let o = tap(k, n) * big;
        let q = clamp(vec2<i32>(floor(pos.xy + o)), vec2<i32>(0), size - 1);
        let z = view_depth(textureLoad(depth_tex, q, 0));
        var c = coc(z);
        if (z > zc) {
            c = min(c, cc);
        }
        let reach = saturate(c - length(o) + 0.5);
        if (reach <= 0.0) {
            continue;
        }
        let wk = area * reach / (3.14159265 * max(c, 0.5) * max(c, 0.5));
        sum += textureLoad(hdr_tex, q, 0).rgb * wk;
        wsum += wk;
    }
    return vec4<f32>(sum / wsum, centre.a);
}
