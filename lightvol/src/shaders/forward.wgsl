// Forward shading: rasterize the scene and sample the light volumes once per pixel.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> volume: Volume;
@group(0) @binding(2) var<storage, read> objects: array<ObjectData>;
@group(0) @binding(3) var sh0_tex: texture_3d<f32>;
@group(0) @binding(4) var sh1_tex: texture_3d<f32>;
@group(0) @binding(5) var lin: sampler;
// [0] x: specular power, y: normal offset (light-volume voxels), z: ambient scale;
// [1] x: AO strength, y: AO bend towards the sky (read by `ao_visibility`),
//     z: skylight lookup offset (skylight-volume voxels)
@group(0) @binding(6) var<uniform> fwd: array<vec4<f32>, 2>;
// Two terms are appended: `fn ao_visibility(world, n) -> f32` (the talk's world-space
// AO, or 1) and `fn skylight_visibility(world, n) -> f32` (the skylight volume, or 1).

// The fraction of the sky ambient that reaches the surface.
fn sky_visibility(world: vec3<f32>, n: vec3<f32>) -> f32 {
    return ao_visibility(world, n) * skylight_visibility(world, n);
}

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) @interpolate(flat) object: u32,
};

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>, @location(2) object: u32) -> VsOut {
    var out: VsOut;
    out.clip = frame.view_proj * vec4<f32>(position, 1.0);
    out.world = position;
    out.normal = normal;
    out.object = object;
    return out;
}

// The shaded colour (rgb) and the object's alpha.
fn shade(in: VsOut, front: bool) -> vec4<f32> {
    let o = objects[in.object];
    var n = normalize(in.normal);
    if (!front) {
        n = -n;
    }
    let v = normalize(frame.camera_pos.xyz - in.world);
    // sample a little off the surface, so the voxel holding the surface itself does
    // not shadow it
    let voxel = volume.extent.xyz / vec3<f32>(textureDimensions(sh0_tex));
    let uvw = world_to_uvw(volume, in.world + n * voxel * fwd[0].y);
    let inside = f32(in_volume(uvw));
    let sh0 = textureSampleLevel(sh0_tex, lin, uvw, 0.0).rgb * inside;
    let sh1 = textureSampleLevel(sh1_tex, lin, uvw, 0.0);
    let diffuse = sh0 * max(dot(sh1.xyz, n), 0.0);
    var specular = vec3<f32>(0.0);
    let len = length(sh1.xyz);
    if (len > 1e-5) {
        let l = sh1.xyz / len;
        // l + v is 0 where the light is exactly behind the surface from the eye:
        // normalize would give NaN there, and NaN times the dot(n, l) gate stays NaN
        let hv = l + v;
        let hl = length(hv);
        if (hl > 1e-6 && dot(n, l) > 0.0) {
            let h = hv / hl;
            // sh1.w: the lights' mean falloff, so one light gives sh0 * falloff * lobe
            specular = sh0 * sh1.w * pow(max(dot(n, h), 0.0), fwd[0].x);
        }
    }
    let albedo = o.albedo_alpha.rgb;
    let colour = albedo * (diffuse + frame.sky.rgb * fwd[0].z * sky_visibility(in.world, n)) + o.emissive_specular.w * specular + o.emissive_specular.rgb;
    // RGBA16F saturates at 65504: past it the target would hold inf, and the fog's
    // composite multiplies by transmittances that reach 0 (inf x 0 = NaN)
    return vec4<f32>(min(colour, vec3<f32>(65504.0)), o.albedo_alpha.a);
}

// The object's motion at the fragment from mid-exposure to the shutter's close, kept
// within fp16's range (past 65504 the target would hold inf), its direction kept.
fn motion(in: VsOut) -> vec3<f32> {
    let o = objects[in.object];
    let m = o.motion.xyz + cross(o.spin.xyz, in.world - o.centre.xyz);
    return m * min(1.0, 60000.0 / max(length(m), 1e-30));
}

struct OpaqueOut {
    // the shaded colour; alpha 1
    @location(0) colour: vec4<f32>,
    // the object's motion from mid-exposure to the shutter's close, in world units
    @location(1) motion: vec4<f32>,
};

// The opaque draw.
@fragment
fn fs_main(in: VsOut, @builtin(front_facing) front: bool) -> OpaqueOut {
    var out: OpaqueOut;
    out.colour = vec4<f32>(shade(in, front).rgb, 1.0);
    out.motion = vec4<f32>(motion(in), 1.0);
    return out;
}

struct TransparentOut {
    // the colour, laid over the layers behind with weight alpha
    @location(0) colour: vec4<f32>,
    // the distance from the eye, weighted the same way
    @location(1) distance: vec4<f32>,
    // the object's motion, weighted the same way
    @location(2) motion: vec4<f32>,
};

// The transparent draw: alpha is the blend weight.
@fragment
fn fs_transparent(in: VsOut, @builtin(front_facing) front: bool) -> TransparentOut {
    let c = shade(in, front);
    var out: TransparentOut;
    out.colour = c;
    out.distance = vec4<f32>(distance(in.world, frame.camera_pos.xyz), 0.0, 0.0, c.a);
    out.motion = vec4<f32>(motion(in), c.a);
    return out;
}
