// Particles: camera-facing sprites lit from the light volumes (once per sprite, in a
// compute pass), composited front to
// back into a reduced-resolution layer, then laid over the frame (the talk's gas cloud
// particles: "Sample the lighting volumes in the sprite shader", "alpha *= 1-solidness
// of voxel scene at sprite pos", "Upscale and comp it over the main scene"). The CPU
// version is voxlight_lightvol::particle_layers_cpu; see src/particles.rs.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> volume: Volume;
@group(0) @binding(2) var<storage, read> sprites: array<Sprite>;
@group(0) @binding(3) var sh0_tex: texture_3d<f32>;
@group(0) @binding(4) var sh1_tex: texture_3d<f32>;
@group(0) @binding(5) var lin: sampler;
@group(0) @binding(6) var depth_tex: texture_depth_2d;
// [0] x: ambient scale, y: soft-Z strength (read by `soft_z`), zw: the layer's size;
// [1] x, y: the hot sprites' nearest and farthest centre from the eye (the heat
//     layers' split), z: kelvin of hotness 1, w: radiance of hotness 1;
// [2] x: heat haze, pixels per unit hotness, y: the exposure in seconds (motion blur)
@group(0) @binding(7) var<uniform> part: array<vec4<f32>, 3>;
@group(0) @binding(8) var layer_tex: texture_2d<f32>;
@group(0) @binding(9) var hdr_tex: texture_2d<f32>;
// each sprite's lit colour (rgb) and opacity after soft Z (a), written once per sprite
// by `cs_light` and read by every vertex of its square (one buffer, two bindings: a
// vertex shader may not write storage)
@group(0) @binding(11) var<storage, read_write> lit_out: array<vec4<f32>>;
@group(0) @binding(12) var<storage, read> lit_in: array<vec4<f32>>;
// the four heat layers: hotness summed per layer (rgba: near to far)
@group(0) @binding(13) var heat_tex: texture_2d<f32>;
// `fn soft_z(uvw) -> f32` is appended: 1 minus the strength times the scene's coverage
// at the sprite's centre (clamped to [0, 1]), or 1 with soft Z off.

struct SpriteOut {
    @builtin(position) clip: vec4<f32>,
    // position on the sprite's plane, in radii from its centre, x along its motion
    @location(0) disk: vec2<f32>,
    // rgb the lit colour, a the opacity at the centre after soft Z
    @location(1) @interpolate(flat) colour_alpha: vec4<f32>,
    // the hotness in the channel of the sprite's heat layer
    @location(2) @interpolate(flat) heat: vec4<f32>,
    // half the distance the sprite moves on its plane over the exposure, in radii
    @location(3) @interpolate(flat) half: f32,
};

// The sprite's opacity over its plane as a fraction of its centre's, as
// voxlight_lightvol::sprite_coverage: the mean over the exposure of the still disk's
// `1 - r^2` while the centre sweeps from -half to +half radii along x.
fn coverage(p: vec2<f32>, half: f32) -> f32 {
    let w2 = 1.0 - p.y * p.y;
    if (w2 <= 0.0) {
        return 0.0;
    }
    let w = sqrt(w2);
    let a = p.x - half;
    let b = p.x + half;
    if (a >= -w && b <= w) {
        return w2 - p.x * p.x - half * half / 3.0;
    }
    let lo = max(a, -w);
    let hi = min(b, w);
    if (hi <= lo) {
        return 0.0;
    }
    return (hi - lo) / (2.0 * half) * (w2 - (hi * hi + hi * lo + lo * lo) / 3.0);
}

// Lights each sprite once at its centre, as a surface facing every light: SH0 times
// the mean falloff (for one light `intensity * falloff^2`, what the forward pass gives
// a surface turned to it), plus the sky ambient; and fades it by soft Z.
@compute @workgroup_size(64)
fn cs_light(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&lit_out)) {
        return;
    }
    let s = sprites[i];
    let uvw = world_to_uvw(volume, s.position_radius.xyz);
    let inside = f32(in_volume(uvw));
    let sh0 = textureSampleLevel(sh0_tex, lin, uvw, 0.0).rgb * inside;
    let sh1w = textureSampleLevel(sh1_tex, lin, uvw, 0.0).w;
    let lit = s.albedo_alpha.rgb * (sh0 * sh1w + frame.sky.rgb * part[0].x);
    lit_out[i] = vec4<f32>(min(lit, vec3<f32>(65504.0)), s.albedo_alpha.a * soft_z(uvw));
}

@vertex
fn vs_sprite(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> SpriteOut {
    let s = sprites[i];
    let c = s.position_radius.xyz;
    let r = s.position_radius.w;
    var out: SpriteOut;
    let to_eye = frame.camera_pos.xyz - c;
    let dist = length(to_eye);
    if (dist <= r) {
        // the eye inside the sprite: nothing drawn (a degenerate triangle)
        out.clip = vec4<f32>(0.0, 0.0, -1.0, 1.0);
        out.disk = vec2<f32>(2.0);
        out.colour_alpha = vec4<f32>(0.0);
        out.heat = vec4<f32>(0.0);
        out.half = 0.0;
        return out;
    }
    // the square faces the eye: right and up span the plane through the centre
    // perpendicular to the direction to the eye
    let f = to_eye / dist;
    var hint = vec3<f32>(0.0, 1.0, 0.0);
    if (abs(f.y) > 0.999) {
        hint = vec3<f32>(1.0, 0.0, 0.0);
    }
    let right = normalize(cross(hint, f));
    // motion blur ("extrude particle along velocity"): the square stretched along the
    // part of the exposure's motion that lies on the plane
    let m = s.heat_velocity.yzw * part[2].y;
    let mp = m - f * dot(m, f);
    let len = length(mp);
    var u = right;
    var half = 0.0;
    if (len > 1e-6 * r) {
        u = mp / len;
        half = 0.5 * len / r;
    }
    let w = cross(f, u);
    let k = corner(v);
    let disk = vec2<f32>(k.x * (1.0 + half), k.y);
    let world = c + (u * disk.x + w * disk.y) * r;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.disk = disk;
    out.half = half;
    out.colour_alpha = lit_in[i];
    // the heat layer of the sprite's centre: the hot sprites' range split in four
    var layer = 0u;
    let near = part[1].x;
    let far = part[1].y;
    if (far > near) {
        layer = u32(clamp(floor(4.0 * (dist - near) / (far - near)), 0.0, 3.0));
    }
    var heat = vec4<f32>(0.0);
    heat[layer] = s.heat_velocity.x;
    out.heat = heat;
    return out;
}

// One sprite fragment, laid under what the layer holds (the sprites are drawn front
// to back): the blend adds `rgb * T` and multiplies the layer's transmittance `T` by
// `1 - a`. Opacity falls off over the plane as `coverage` (the disk's `1 - r^2` when
// still); fragments behind the opaque surface under the layer pixel's centre are
// dropped.
@fragment
fn fs_sprite(in: SpriteOut) -> @location(0) vec4<f32> {
    let k = coverage(in.disk, in.half);
    if (k <= 0.0) {
        discard;
    }
    if (behind_opaque(in.clip)) {
        discard;
    }
    let a = in.colour_alpha.a * k;
    return vec4<f32>(in.colour_alpha.rgb * a, a);
}

// Whether a sprite fragment lies behind the opaque surface under the layer pixel's
// centre.
fn behind_opaque(clip: vec4<f32>) -> bool {
    let full = vec2<f32>(textureDimensions(depth_tex));
    let px = vec2<i32>(min(floor(clip.xy * full / part[0].zw), full - 1.0));
    return clip.z >= textureLoad(depth_tex, px, 0);
}

// The heat layers (talk: "Splat the emissive part of the particle into 4 channel
// texture - split on Z values, additively accumulate grayscale 'hotness' for each of
// 4 layers"): each fragment adds `heat * coverage` to its sprite's layer.
@fragment
fn fs_heat(in: SpriteOut) -> @location(0) vec4<f32> {
    let k = coverage(in.disk, in.half);
    if (k <= 0.0 || behind_opaque(in.clip)) {
        discard;
    }
    return in.heat * k;
}

// The blackbody palette, as voxlight_lightvol::blackbody: hotness `h` at temperature
// `kelvin * h^(1/4)`, Planck's law (in logarithms) at 0.61, 0.55 and 0.465 um,
// luminance `intensity * h`.
fn blackbody(h: f32, kelvin: f32, intensity: f32) -> vec3<f32> {
    if (!(h > 0.0)) {
        return vec3<f32>(0.0);
    }
    let t = kelvin * sqrt(sqrt(h));
    let l = vec3<f32>(0.61, 0.55, 0.465);
    let x = 14388.0 / (l * t);
    let log_b = -5.0 * log(l) - x - log(1.0 - exp(-x));
    let c = exp(log_b - max(max(log_b.x, log_b.y), log_b.z));
    return c * (intensity * h / dot(c, vec3<f32>(0.2126, 0.7152, 0.0722)));
}

// The heat haze's ripple: a unit direction per full-size pixel.
fn haze_direction(p: vec2<f32>) -> vec2<f32> {
    let a = 6.2831853 * (p.x * 0.11 + p.y * 0.07);
    return vec2<f32>(sin(a), cos(a));
}

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// The layers upsampled (bilinear) over the frame: `hdr * T + C`, plus each heat
// layer through the blackbody palette ("adds it on top of smokey particles"); with
// haze, the frame behind is read `haze * total hotness` pixels off (at most 8).
@fragment
fn fs_composite(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<f32>(textureDimensions(hdr_tex));
    let uv = pos.xy / size;
    let layer = textureSampleLevel(layer_tex, lin, uv, 0.0);
    let heat = textureSampleLevel(heat_tex, lin, uv, 0.0);
    let total = heat.x + heat.y + heat.z + heat.w;
    var hdr = textureLoad(hdr_tex, vec2<i32>(pos.xy), 0);
    let shift = min(part[2].x * total, 8.0);
    if (shift > 0.0) {
        let q = pos.xy + shift * haze_direction(floor(pos.xy));
        hdr = textureSampleLevel(hdr_tex, lin, q / size, 0.0);
    }
    var glow = vec3<f32>(0.0);
    for (var k = 0; k < 4; k++) {
        glow += blackbody(heat[k], part[1].z, part[1].w);
    }
    return vec4<f32>(hdr.rgb * layer.a + layer.rgb + min(glow, vec3<f32>(65504.0)), hdr.a);
}
