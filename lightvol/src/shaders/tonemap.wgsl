// Tonemap: exposure, then a filmic curve (Narkowicz's fit of the ACES RRT+ODT), into
// an sRGB target (the hardware encodes sRGB on store).

@group(0) @binding(0) var hdr: texture_2d<f32>;
// x: exposure multiplier
@group(0) @binding(1) var<uniform> tone: vec4<f32>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// The curve reaches 1 at x = 7.24; x is clamped far above that (1e4) so that x * x
// cannot overflow into inf / inf for a huge exposure or pixel.
fn filmic(c: vec3<f32>) -> vec3<f32> {
    let x = min(c, vec3<f32>(1e4));
    return saturate((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14));
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let c = textureLoad(hdr, vec2<i32>(pos.xy), 0).rgb * tone.x;
    return vec4<f32>(filmic(max(c, vec3<f32>(0.0))), 1.0);
}
