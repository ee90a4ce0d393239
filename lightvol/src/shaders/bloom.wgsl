// Bloom: the frame's light above a threshold, box-filtered down to a low resolution,
// blurred by a separable gaussian there, and added back over the frame, upsampled
// bilinearly (see src/bloom.rs; the CPU version is voxlight_lightvol::bloom_cpu).

// the full-size frame (fs_down, fs_composite)
@group(0) @binding(0) var hdr_tex: texture_2d<f32>;
// a low-resolution buffer (fs_blur_x, fs_blur_y, fs_composite)
@group(0) @binding(1) var src_tex: texture_2d<f32>;
// [0] x: strength, y: threshold, z: the blur's standard deviation in low-resolution
//     pixels, w: its radius in taps;
// [1] x: low width, y: low height, z: 1 to bloom, 0 to copy
@group(0) @binding(2) var<uniform> bl: array<vec4<f32>, 2>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// How much of frame pixel x (the span [x, x + 1)) lies in low pixel i (the span
// [i s, (i + 1) s) of frame pixels).
fn overlap(x: f32, i: f32, s: f32) -> f32 {
    return max(min(x + 1.0, (i + 1.0) * s) - max(x, i * s), 0.0);
}

// The light above the threshold, area-weighted over the frame pixels a low pixel
// covers (an exact box filter of `s` frame pixels a side, so a uniform frame stays
// uniform and no light is gained or lost).
@fragment
fn fs_down(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let full = vec2<f32>(textureDimensions(hdr_tex));
    let s = full / bl[1].xy;
    let i = floor(pos.xy);
    let lo = vec2<i32>(floor(i * s));
    let hi = min(vec2<i32>(ceil((i + 1.0) * s)), vec2<i32>(full));
    var sum = vec3<f32>(0.0);
    for (var y = lo.y; y < hi.y; y++) {
        let wy = overlap(f32(y), i.y, s.y);
        for (var x = lo.x; x < hi.x; x++) {
            let w = overlap(f32(x), i.x, s.x) * wy;
            let c = textureLoad(hdr_tex, vec2<i32>(x, y), 0).rgb;
            sum += max(c - vec3<f32>(bl[0].y), vec3<f32>(0.0)) * w;
        }
    }
    return vec4<f32>(sum / (s.x * s.y), 1.0);
}

// The gaussian along `axis`, its weights renormalised over the taps inside the
// buffer (so its edges do not darken).
fn blur(pos: vec2<f32>, axis: vec2<i32>) -> vec4<f32> {
    let size = vec2<i32>(textureDimensions(src_tex));
    let p = vec2<i32>(pos);
    let r = i32(bl[0].w);
    let s = bl[0].z;
    var sum = vec3<f32>(0.0);
    var wsum = 0.0;
    for (var k = -r; k <= r; k++) {
        let q = p + axis * k;
        if (any(q < vec2<i32>(0)) || any(q >= size)) {
            continue;
        }
        let w = exp(-f32(k * k) / (2.0 * s * s));
        sum += textureLoad(src_tex, q, 0).rgb * w;
        wsum += w;
    }
    return vec4<f32>(sum / wsum, 1.0);
}

@fragment
fn fs_blur_x(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return blur(pos.xy, vec2<i32>(1, 0));
}

@fragment
fn fs_blur_y(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return blur(pos.xy, vec2<i32>(0, 1));
}

// The low-resolution buffer at full-size pixel position c, bilinearly between the
// four nearest low pixel centres (clamped at the edges).
fn upsample(c: vec2<f32>, full: vec2<f32>) -> vec3<f32> {
    let size = vec2<i32>(textureDimensions(src_tex));
    let u = c * vec2<f32>(size) / full - 0.5;
    let i0 = vec2<i32>(floor(u));
    let f = u - floor(u);
    let a = clamp(i0, vec2<i32>(0), size - 1);
    let b = clamp(i0 + 1, vec2<i32>(0), size - 1);
    let top = mix(textureLoad(src_tex, vec2<i32>(a.x, a.y), 0).rgb,
                  textureLoad(src_tex, vec2<i32>(b.x, a.y), 0).rgb, f.x);
    let bottom = mix(textureLoad(src_tex, vec2<i32>(a.x, b.y), 0).rgb,
                     textureLoad(src_tex, vec2<i32>(b.x, b.y), 0).rgb, f.x);
    return mix(top, bottom, f.y);
}

@fragment
fn fs_composite(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let centre = textureLoad(hdr_tex, vec2<i32>(pos.xy), 0);
    if (bl[1].z == 0.0) {
        return centre;
    }
    let full = vec2<f32>(textureDimensions(hdr_tex));
    return vec4<f32>(centre.rgb + bl[0].x * upsample(pos.xy, full), centre.a);
}
