// The split of a frame into the two layers the fog node composited (see src/layers.rs;
// the CPU version is voxlight_lightvol::split_layers): the surface behind, and the
// front layer. What the nodes after the fog added (the input less the fog's layers
// laid together) goes with the surface behind where the front lets LAYER_SPLIT
// through, and with the front elsewhere, so `behind * (1 - front.a) + front.rgb` is
// the input.

@group(0) @binding(0) var input_tex: texture_2d<f32>;
// the front layer (premultiplied colour, what it lets through) and the opaque surface
// behind it: the fog's, or the depth of field's blurred ones
@group(0) @binding(1) var front_tex: texture_2d<f32>;
@group(0) @binding(2) var behind_tex: texture_2d<f32>;

// see LAYER_SPLIT and COVERED in src/layers.rs
const LAYER_SPLIT = 0.25;
const COVERED = 1e-4;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

struct Split {
    // the surface behind (rgb), the input's alpha
    @location(0) behind: vec4<f32>,
    // the front layer: premultiplied colour, coverage
    @location(1) front: vec4<f32>,
}

@fragment
fn fs_split(@builtin(position) pos: vec4<f32>) -> Split {
    let p = vec2<i32>(pos.xy);
    let x = textureLoad(input_tex, p, 0);
    let f = textureLoad(front_tex, p, 0);
    var out: Split;
    if (1.0 - f.a <= COVERED) {
        out.behind = x;
        out.front = vec4<f32>(0.0);
        return out;
    }
    let b = textureLoad(behind_tex, p, 0).rgb;
    let r = x.rgb - (b * f.a + f.rgb);
    if (f.a >= LAYER_SPLIT) {
        // kept within fp16's range (the target would hold inf)
        out.behind = vec4<f32>(clamp(b + r / f.a, vec3<f32>(-65504.0), vec3<f32>(65504.0)), x.a);
        out.front = vec4<f32>(f.rgb, 1.0 - f.a);
    } else {
        out.behind = vec4<f32>(b, x.a);
        out.front = vec4<f32>(f.rgb + r, 1.0 - f.a);
    }
    return out;
}
