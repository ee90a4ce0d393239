// Depth of field: a thin lens's circle of confusion per pixel from the depth buffer,
// and a scatter-as-gather blur, of one layer or of two (the transparent layers apart
// from the surface behind them; see src/dof.rs; the CPU versions are
// voxlight_lightvol::dof_cpu and dof_layers_cpu).

@group(0) @binding(0) var hdr_tex: texture_2d<f32>;
@group(0) @binding(1) var depth_tex: texture_depth_2d;
// [0] x: near, y: far, z: focus distance, w: circle of confusion in pixels per unit
//     of `|z - focus| / z` (aperture * (height / 2) / (focus * tan(fov / 2)));
// [1] x: the largest radius in pixels, y: gather taps, z: 1 to blur, 0 to copy;
// [2] x: tan(fov / 2), y: width / height
@group(0) @binding(2) var<uniform> dof: array<vec4<f32>, 3>;
// the largest circle of confusion in each TILE x TILE block of pixels: of the opaque
// surface (r) and of the front layer (g)
@group(0) @binding(3) var tile_tex: texture_2d<f32>;
// the fog's front layer (premultiplied colour, what it lets through) and the opaque
// surface behind it
@group(0) @binding(4) var front_tex: texture_2d<f32>;
@group(0) @binding(5) var behind_tex: texture_2d<f32>;
// the forward pass's transparent distances, weighted by their coverage
@group(0) @binding(6) var distance_tex: texture_2d<f32>;
// the split's two layers (split.wgsl): the surface behind (rgb) and the front layer
// (premultiplied colour, coverage)
@group(0) @binding(7) var split_behind: texture_2d<f32>;
@group(0) @binding(8) var split_front: texture_2d<f32>;

// Two layers (the pipelines of the split frame) or one.
override TWO_LAYERS: bool = false;

const TILE = 8;
const PI = 3.14159265;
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
    return dof[0].x / (1.0 - d * (1.0 - dof[0].x / dof[0].y));
}

// The circle of confusion's radius in pixels at view depth z, at most the largest.
fn coc(z: f32) -> f32 {
    // |1 - focus / z|: finite at an infinite depth (a pane farther than fp16's range)
    return min(dof[0].w * abs(1.0 - dof[0].z / z), dof[1].x);
}

// The area a circle of radius c spreads a pixel over (at least a pixel's circle).
fn disk(c: f32) -> f32 {
    return PI * max(c, 0.5) * max(c, 0.5);
}

// The front layer's circle at pixel p, which it covers by `cover`: its mean distance
// from the eye along the pixel's ray, to the view axis.
fn front_coc(p: vec2<i32>, cover: f32) -> f32 {
    let t = textureLoad(distance_tex, p, 0).r / cover;
    let size = vec2<f32>(textureDimensions(depth_tex));
    let ndc = vec2<f32>((f32(p.x) + 0.5) / size.x * 2.0 - 1.0, 1.0 - (f32(p.y) + 0.5) / size.y * 2.0);
    let s = ndc * vec2<f32>(dof[2].x * dof[2].y, dof[2].x);
    return coc(t / sqrt(1.0 + dot(s, s)));
}

// Tap k of n on a golden-angle spiral filling the unit disk evenly.
fn tap(k: u32, n: u32) -> vec2<f32> {
    let r = sqrt((f32(k) + 0.5) / f32(n));
    let a = f32(k) * 2.39996323;
    return r * vec2<f32>(cos(a), sin(a));
}

// The largest circles of confusion of a block of TILE x TILE pixels: the opaque
// surface's, and (with two layers) the front layer's where it covers a pixel.
@fragment
fn fs_tiles(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(depth_tex));
    let t = vec2<i32>(pos.xy) * TILE;
    var m = vec2<f32>(0.0);
    for (var y = 0; y < TILE; y++) {
        for (var x = 0; x < TILE; x++) {
            let p = min(t + vec2<i32>(x, y), size - 1);
            m.x = max(m.x, coc(view_depth(textureLoad(depth_tex, p, 0))));
            if (TWO_LAYERS) {
                let cover = 1.0 - textureLoad(front_tex, p, 0).a;
                if (cover > COVERED) {
                    m.y = max(m.y, front_coc(p, cover));
                }
            }
        }
    }
    return vec4<f32>(m, 0.0, 0.0);
}

// The search radii at pixel p: the largest circles of the blocks within the largest
// radius of p's (no circle from farther reaches it), of the opaque surface (at least
// `own`) and of the front layer.
fn search(p: vec2<i32>, own: f32) -> vec2<f32> {
    let tiles = vec2<i32>(textureDimensions(tile_tex));
    let reach_tiles = i32(ceil(dof[1].x / f32(TILE)));
    let here = p / TILE;
    var big = vec2<f32>(own, 0.0);
    for (var ty = -reach_tiles; ty <= reach_tiles; ty++) {
        for (var tx = -reach_tiles; tx <= reach_tiles; tx++) {
            let t = clamp(here + vec2<i32>(tx, ty), vec2<i32>(0), tiles - 1);
            big = max(big, textureLoad(tile_tex, t, 0).rg);
        }
    }
    return big;
}

// The opaque surface's gather over `src` (the input, or the split's surface behind)
// at a pixel of depth zc and circle cc, over a disk of radius `big`. Each tap, at `r`
// pixels, spreads its colour over its own circle (radius `c`): it reaches this pixel
// by `saturate(c - r + 0.5)`, over an area `pi max(c, 0.5)^2`, and stands for
// `pi R^2 / n` pixels of the search disk (the pixel itself for 1), so small circles
// get the taps as densely as large ones. A tap behind this pixel is cut to this
// pixel's circle, so a sharp foreground does not take the blur of what lies behind it.
fn gather_opaque(src: texture_2d<f32>, pos: vec2<f32>, zc: f32, cc: f32, big: f32) -> vec3<f32> {
    let size = vec2<i32>(textureDimensions(src));
    let n = u32(dof[1].y);
    let area = PI * big * big / f32(n);
    let w = saturate(cc + 0.5) / disk(cc);
    var sum = textureLoad(src, vec2<i32>(pos), 0).rgb * w;
    var wsum = w;
    for (var k = 0u; k < n; k++) {
        let o = tap(k, n) * big;
        let q = clamp(vec2<i32>(floor(pos + o)), vec2<i32>(0), size - 1);
        let z = view_depth(textureLoad(depth_tex, q, 0));
        var c = coc(z);
        if (z > zc) {
            c = min(c, cc);
        }
        let reach = saturate(c - length(o) + 0.5);
        if (reach <= 0.0) {
            continue;
        }
        let wk = area * reach / disk(c);
        sum += textureLoad(src, q, 0).rgb * wk;
        wsum += wk;
    }
    return sum / wsum;
}

// The front layer's circle at q: its own where it covers q, else `hole` (a surface
// at the largest circle of the front layer in reach).
fn front_circle(q: vec2<i32>, v: vec4<f32>, hole: f32) -> f32 {
    if (v.a > COVERED) {
        return front_coc(q, v.a);
    }
    return hole;
}

// The front layer's gather (premultiplied colour and coverage) over a disk of radius
// `big`: as the opaque one, one surface, no tap cut.
fn gather_front(pos: vec2<f32>, big: f32) -> vec4<f32> {
    let size = vec2<i32>(textureDimensions(split_front));
    let n = u32(dof[1].y);
    let area = PI * big * big / f32(n);
    let p = vec2<i32>(pos);
    let own = textureLoad(split_front, p, 0);
    let c0 = front_circle(p, own, big);
    let w = saturate(c0 + 0.5) / disk(c0);
    var sum = own * w;
    var wsum = w;
    for (var k = 0u; k < n; k++) {
        let o = tap(k, n) * big;
        let q = clamp(vec2<i32>(floor(pos + o)), vec2<i32>(0), size - 1);
        let v = textureLoad(split_front, q, 0);
        let c = front_circle(q, v, big);
        let reach = saturate(c - length(o) + 0.5);
        if (reach <= 0.0) {
            continue;
        }
        let wk = area * reach / disk(c);
        sum += v * wk;
        wsum += wk;
    }
    return sum / wsum;
}

// The frame through the lens, and its two layers blurred (the front as the fog hands
// it on: premultiplied colour, what it lets through).
struct Blurred {
    frame: vec4<f32>,
    front: vec4<f32>,
    behind: vec4<f32>,
}

// The blur proper (a lens, not a pinhole): one layer, or with TWO_LAYERS the split's
// two, each blurred by its own circles and laid together.
fn blur(pos: vec4<f32>) -> Blurred {
    let p = vec2<i32>(pos.xy);
    let centre = textureLoad(hdr_tex, p, 0);
    let zc = view_depth(textureLoad(depth_tex, p, 0));
    let cc = coc(zc);
    let big = search(p, cc);
    var out: Blurred;
    if (!TWO_LAYERS) {
        // no circle reaches past this pixel below half a pixel
        out.frame = centre;
        if (big.x >= 0.5) {
            out.frame = vec4<f32>(gather_opaque(hdr_tex, pos.xy, zc, cc, big.x), centre.a);
        }
        // no layers of its own (fs_dof_layers hands the fog's on)
        out.front = vec4<f32>(0.0, 0.0, 0.0, 1.0);
        out.behind = out.frame;
        return out;
    }
    var behind = textureLoad(split_behind, p, 0).rgb;
    if (big.x >= 0.5) {
        behind = gather_opaque(split_behind, pos.xy, zc, cc, big.x);
    }
    var front = textureLoad(split_front, p, 0);
    if (big.y >= 0.5) {
        front = gather_front(pos.xy, big.y);
    }
    out.frame = centre;
    if (big.x >= 0.5 || big.y >= 0.5) {
        out.frame = vec4<f32>(behind * (1.0 - front.a) + front.rgb, centre.a);
    }
    out.front = vec4<f32>(front.rgb, 1.0 - front.a);
    out.behind = vec4<f32>(behind, centre.a);
    return out;
}

@fragment
fn fs_dof(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    if (dof[1].z == 0.0) {
        return textureLoad(hdr_tex, vec2<i32>(pos.xy), 0);
    }
    return blur(pos).frame;
}

struct DofOut {
    @location(0) frame: vec4<f32>,
    @location(1) front: vec4<f32>,
    @location(2) behind: vec4<f32>,
}

// The frame and its two layers, for the nodes after (the motion blur splits its
// input against them). A pinhole hands the fog's layers on as they are.
@fragment
fn fs_dof_layers(@builtin(position) pos: vec4<f32>) -> DofOut {
    let p = vec2<i32>(pos.xy);
    var out: DofOut;
    if (dof[1].z == 0.0) {
        out.frame = textureLoad(hdr_tex, p, 0);
        out.front = textureLoad(front_tex, p, 0);
        out.behind = textureLoad(behind_tex, p, 0);
        return out;
    }
    let b = blur(pos);
    out.frame = b.frame;
    if (TWO_LAYERS) {
        out.front = b.front;
        out.behind = b.behind;
    } else {
        // one layer: the fog's layers handed on, so the motion blur's split takes the
        // blur as something added after them
        out.front = textureLoad(front_tex, p, 0);
        out.behind = textureLoad(behind_tex, p, 0);
    }
    return out;
}
