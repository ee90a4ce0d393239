// MLAA: edges, blend weights and blending, three full-screen passes over the linear
// HDR frame (the same steps as voxlight_lightvol::mlaa_cpu; see src/mlaa.rs).

@group(0) @binding(0) var hdr: texture_2d<f32>;
@group(0) @binding(1) var edges_tex: texture_2d<f32>;
@group(0) @binding(2) var weights_tex: texture_2d<f32>;
// x: threshold, y: max_search
@group(0) @binding(3) var<uniform> aa: vec4<f32>;

const LUMA = vec3<f32>(0.2126, 0.7152, 0.0722);

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

fn size() -> vec2<i32> {
    return vec2<i32>(textureDimensions(hdr));
}

fn inside(p: vec2<i32>) -> bool {
    let s = size();
    return all(p >= vec2<i32>(0)) && all(p < s);
}

// sqrt(L / (1 + L)), written so an infinite L gives 1; negative (and, where the
// comparison sees it, NaN) luminance counts as 0
fn luma(p: vec2<i32>) -> f32 {
    let d = dot(textureLoad(hdr, p, 0).rgb, LUMA);
    let l = select(0.0, d, d > 0.0);
    return sqrt(1.0 - 1.0 / (1.0 + l));
}

// 1. edges: r the pixel's left edge, g its top edge
@fragment
fn fs_edges(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(pos.xy);
    let l = luma(p);
    var e = vec2<f32>(0.0);
    if (p.x > 0 && abs(l - luma(p - vec2<i32>(1, 0))) > aa.x) {
        e.x = 1.0;
    }
    if (p.y > 0 && abs(l - luma(p - vec2<i32>(0, 1))) > aa.x) {
        e.y = 1.0;
    }
    return vec4<f32>(e, 0.0, 0.0);
}

// edge flag k (0 left, 1 top) of pixel p; false outside the image
fn edge(p: vec2<i32>, k: u32) -> bool {
    if (!inside(p)) {
        return false;
    }
    return textureLoad(edges_tex, p, 0)[k] > 0.5;
}

fn b2f(b: bool) -> f32 {
    return select(0.0, 1.0, b);
}

// the area above (x) and below (y) the edge line of a line linear from ha at a to
// hb at b (one sign on the span)
fn span_area(a: f32, b: f32, ha: f32, hb: f32) -> vec2<f32> {
    let area = 0.5 * (ha + hb) * (b - a);
    if (area >= 0.0) {
        return vec2<f32>(area, 0.0);
    }
    return vec2<f32>(0.0, -area);
}

fn height(t: f32, m: f32, h0: f32, h1: f32) -> f32 {
    if (t < m) {
        return h0 * (1.0 - t / m);
    }
    return h1 * (t / m - 1.0);
}

// the area above and below the edge line over the pixel i pixels from the first end
// of an edge of len pixels, the line from (0, h0) to (len / 2, 0) to (len, h1)
fn edge_area(i: f32, len: f32, h0: f32, h1: f32) -> vec2<f32> {
    let m = 0.5 * len;
    let a = i;
    let b = i + 1.0;
    if (a < m && m < b) {
        return span_area(a, m, height(a, m, h0, h1), 0.0)
            + span_area(m, b, 0.0, height(b, m, h0, h1));
    }
    return span_area(a, b, height(a, m, h0, h1), height(b, m, h0, h1));
}

// The height, at the end on the left boundary of column cx, of the silhouette of a
// horizontal edge line above row y: +1/2 where a crossing edge rises into row y - 1,
// -1/2 where it drops into row y, 0 for neither or both. A staircase's step is one
// pixel high; a crossing edge that goes on is a corner of the shape, kept sharp.
fn turn_row(cx: i32, y: i32) -> f32 {
    let up = edge(vec2<i32>(cx, y - 1), 0u) && !edge(vec2<i32>(cx, y - 2), 0u);
    let down = edge(vec2<i32>(cx, y), 0u) && !edge(vec2<i32>(cx, y + 1), 0u);
    return 0.5 * (b2f(up) - b2f(down));
}

// The same for a vertical edge line left of column x, at the end on the top boundary
// of row cy: +1/2 turning into column x - 1, -1/2 into column x.
fn turn_column(x: i32, cy: i32) -> f32 {
    let left = edge(vec2<i32>(x - 1, cy), 1u) && !edge(vec2<i32>(x - 2, cy), 1u);
    let right = edge(vec2<i32>(x, cy), 1u) && !edge(vec2<i32>(x + 1, cy), 1u);
    return 0.5 * (b2f(left) - b2f(right));
}

// 2. weights: r how much of the upper pixel this one takes, g how much of this one the
// upper takes, b and a the same with the left pixel
@fragment
fn fs_weights(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(pos.xy);
    let n = i32(aa.y);
    var out = vec4<f32>(0.0);
    if (edge(p, 1u)) {
        var l = 0;
        var r = 0;
        while (l < n && edge(p + vec2<i32>(-l - 1, 0), 1u)) {
            l++;
        }
        while (r < n && edge(p + vec2<i32>(r + 1, 0), 1u)) {
            r++;
        }
        let x0 = p.x - l;
        let x1 = p.x + r;
        var h0 = 0.0;
        if (!edge(vec2<i32>(x0 - 1, p.y), 1u)) {
            h0 = turn_row(x0, p.y);
        }
        var h1 = 0.0;
        if (!edge(vec2<i32>(x1 + 1, p.y), 1u)) {
            h1 = turn_row(x1 + 1, p.y);
        }
        let ud = edge_area(f32(l), f32(l + r + 1), h0, h1);
        out.x = ud.y;
        out.y = ud.x;
    }
    if (edge(p, 0u)) {
        var t = 0;
        var b = 0;
        while (t < n && edge(p + vec2<i32>(0, -t - 1), 0u)) {
            t++;
        }
        while (b < n && edge(p + vec2<i32>(0, b + 1), 0u)) {
            b++;
        }
        let y0 = p.y - t;
        let y1 = p.y + b;
        var h0 = 0.0;
        if (!edge(vec2<i32>(p.x, y0 - 1), 0u)) {
            h0 = turn_column(p.x, y0);
        }
        var h1 = 0.0;
        if (!edge(vec2<i32>(p.x, y1 + 1), 0u)) {
            h1 = turn_column(p.x, y1 + 1);
        }
        let lr = edge_area(f32(t), f32(t + b + 1), h0, h1);
        out.z = lr.y;
        out.w = lr.x;
    }
    return out;
}

fn weight(p: vec2<i32>, k: u32) -> f32 {
    if (!inside(p)) {
        return 0.0;
    }
    return textureLoad(weights_tex, p, 0)[k];
}

fn colour(p: vec2<i32>) -> vec4<f32> {
    return textureLoad(hdr, clamp(p, vec2<i32>(0), size() - 1), 0);
}

// 3. blend: the pixel mixes in its four neighbours by the weights of the edges between
@fragment
fn fs_blend(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(pos.xy);
    let w = vec4<f32>(
        weight(p, 0u),
        weight(p + vec2<i32>(0, 1), 1u),
        weight(p, 2u),
        weight(p + vec2<i32>(1, 0), 3u),
    );
    let total = w.x + w.y + w.z + w.w;
    var s = 1.0;
    if (total > 1.0) {
        s = 1.0 / total;
    }
    var out = colour(p) * (1.0 - total * s);
    out += colour(p - vec2<i32>(0, 1)) * (w.x * s);
    out += colour(p + vec2<i32>(0, 1)) * (w.y * s);
    out += colour(p - vec2<i32>(1, 0)) * (w.z * s);
    out += colour(p + vec2<i32>(1, 0)) * (w.w * s);
    return out;
}

// the node switched off: the input unchanged
@fragment
fn fs_copy(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(hdr, vec2<i32>(pos.xy), 0);
}
