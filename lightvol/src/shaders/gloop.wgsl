// Gloop: FLIP water particles drawn as a liquid surface (the talk's "render normals &
// unlit color to 1/2 res RTs", "careful thresholding of alpha channel to give
// art-directed balance of soft/hard edge & rim light"). Each particle splats a
// sphere's normal and its unlit colour, weighted by `(1 - r^2)^2`, into two
// reduced-resolution targets; the composite thresholds the summed weight into
// coverage and lights the blended normal from the light volumes. See src/gloop.rs.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> volume: Volume;
@group(0) @binding(2) var<storage, read> sprites: array<Sprite>;
@group(0) @binding(3) var sh0_tex: texture_3d<f32>;
@group(0) @binding(4) var sh1_tex: texture_3d<f32>;
@group(0) @binding(5) var lin: sampler;
@group(0) @binding(6) var depth_tex: texture_depth_2d;
// [0] x: the splat's radius over the sprite's, y: threshold, z: softness, w: ambient;
// [1] x: rim strength, y: rim power, z: specular power, w: the distance scale (the
//     splat stores distance times it, so the sums stay well inside fp16's range);
// [2] xy: the layer's size
@group(0) @binding(7) var<uniform> gl: array<vec4<f32>, 3>;
// the splat: xyz the summed weighted normal, w the summed weight
@group(0) @binding(8) var surface_tex: texture_2d<f32>;
// the splat: rgb the summed weighted albedo, a the summed weighted distance from the eye
@group(0) @binding(9) var colour_tex: texture_2d<f32>;
@group(0) @binding(10) var hdr_tex: texture_2d<f32>;

struct SplatOut {
    @builtin(position) clip: vec4<f32>,
    // position on the splat's square, in its radii
    @location(0) disk: vec2<f32>,
    @location(1) @interpolate(flat) centre: vec3<f32>,
    @location(2) @interpolate(flat) right: vec3<f32>,
    @location(3) @interpolate(flat) up: vec3<f32>,
    @location(4) @interpolate(flat) albedo_radius: vec4<f32>,
};

// The basis of the plane through c facing the eye: right, up (see gloop_basis in
// src/gloop.rs).
fn basis(c: vec3<f32>) -> mat2x3<f32> {
    let f = normalize(frame.camera_pos.xyz - c);
    var hint = vec3<f32>(0.0, 1.0, 0.0);
    if (abs(f.y) > 0.999) {
        hint = vec3<f32>(1.0, 0.0, 0.0);
    }
    let right = normalize(cross(hint, f));
    return mat2x3<f32>(right, cross(f, right));
}

@vertex
fn vs_splat(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> SplatOut {
    let s = sprites[i];
    let c = s.position_radius.xyz;
    let r = s.position_radius.w * gl[0].x;
    var out: SplatOut;
    if (distance(frame.camera_pos.xyz, c) <= r) {
        // the eye inside the splat: nothing drawn (a degenerate triangle)
        out.clip = vec4<f32>(0.0, 0.0, -1.0, 1.0);
        out.disk = vec2<f32>(2.0);
        return out;
    }
    let b = basis(c);
    let k = corner(v);
    out.clip = frame.view_proj * vec4<f32>(c + (b[0] * k.x + b[1] * k.y) * r, 1.0);
    out.disk = k;
    out.centre = c;
    out.right = b[0];
    out.up = b[1];
    out.albedo_radius = vec4<f32>(s.albedo_alpha.rgb, r);
    return out;
}

struct Splat {
    @location(0) surface: vec4<f32>,
    @location(1) colour: vec4<f32>,
}

// One splat fragment, added into the layer: the sphere's normal at this point of the
// disk and the albedo, each times the weight `(1 - r^2)^2`, the weight, and the
// weighted distance of the sphere's front from the eye. Fragments whose sphere point
// lies behind the opaque surface under the layer pixel's centre are dropped.
@fragment
fn fs_splat(in: SplatOut) -> Splat {
    let r2 = dot(in.disk, in.disk);
    if (r2 >= 1.0) {
        discard;
    }
    let f = cross(in.right, in.up);
    let n = in.right * in.disk.x + in.up * in.disk.y + f * sqrt(1.0 - r2);
    let p = in.centre + n * in.albedo_radius.w;
    let clip = frame.view_proj * vec4<f32>(p, 1.0);
    let full = vec2<f32>(textureDimensions(depth_tex));
    let px = vec2<i32>(min(floor(in.clip.xy * full / gl[2].xy), full - 1.0));
    if (clip.z / clip.w >= textureLoad(depth_tex, px, 0)) {
        discard;
    }
    let w = (1.0 - r2) * (1.0 - r2);
    var out: Splat;
    out.surface = vec4<f32>(n * w, w);
    out.colour = vec4<f32>(in.albedo_radius.rgb * w, distance(p, frame.camera_pos.xyz) * gl[1].w * w);
    return out;
}

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// No water: the input as it is.
@fragment
fn fs_copy(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(hdr_tex, vec2<i32>(pos.xy), 0);
}

// The surface's coverage from the summed weight (see gloop_coverage in src/gloop.rs).
fn coverage(w: f32) -> f32 {
    let lo = max(gl[0].y - gl[0].z, 0.0);
    let hi = gl[0].y + gl[0].z;
    if (hi <= lo) {
        return select(0.0, 1.0, w >= gl[0].y);
    }
    let t = saturate((w - lo) / (hi - lo));
    return t * t * (3.0 - 2.0 * t);
}

// The layer upsampled (bilinear) and laid over the frame: where the summed weight
// passes the threshold, the blended normal lit as the forward pass lights a surface
// (one trilinear sample of SH0/SH1 at the surface's mean distance along the eye ray:
// diffuse, the sky ambient, the specular lobe about SH1's direction), plus a rim of
// the light reaching the point, strongest where the normal turns from the eye.
@fragment
fn fs_composite(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<f32>(textureDimensions(hdr_tex));
    let hdr = textureLoad(hdr_tex, vec2<i32>(pos.xy), 0);
    let uv = pos.xy / size;
    let s = textureSampleLevel(surface_tex, lin, uv, 0.0);
    let a = coverage(s.w);
    if (a <= 0.0 || s.w < 1e-6 || dot(s.xyz, s.xyz) < 1e-12) {
        return hdr;
    }
    let c = textureSampleLevel(colour_tex, lin, uv, 0.0);
    let n = normalize(s.xyz);
    let albedo = c.rgb / s.w;
    // the point: the weights' mean distance along this pixel's eye ray
    let ndc = vec2<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
    let far = frame.inv_view_proj * vec4<f32>(ndc, 1.0, 1.0);
    let eye = frame.camera_pos.xyz;
    let dir = normalize(far.xyz / far.w - eye);
    let p = eye + dir * (c.a / (s.w * gl[1].w));
    let uvw = world_to_uvw(volume, p);
    let inside = f32(in_volume(uvw));
    let sh0 = textureSampleLevel(sh0_tex, lin, uvw, 0.0).rgb * inside;
    let sh1 = textureSampleLevel(sh1_tex, lin, uvw, 0.0);
    let v = -dir;
    var colour = albedo * (sh0 * max(dot(sh1.xyz, n), 0.0) + frame.sky.rgb * gl[0].w);
    // the specular lobe, as the forward pass's: none for a light behind the surface
    let len = length(sh1.xyz);
    if (len > 1e-6) {
        let l = sh1.xyz / len;
        let hv = l + v;
        let hl = length(hv);
        if (hl > 1e-6 && dot(n, l) > 0.0) {
            colour += sh0 * sh1.w * pow(max(dot(n, hv / hl), 0.0), gl[1].z);
        }
    }
    let rim = gl[1].x * pow(1.0 - saturate(dot(n, v)), gl[1].y);
    colour += rim * (sh0 * sh1.w + frame.sky.rgb * gl[0].w);
    return vec4<f32>(hdr.rgb * (1.0 - a) + min(colour, vec3<f32>(65504.0)) * a, hdr.a);
}
