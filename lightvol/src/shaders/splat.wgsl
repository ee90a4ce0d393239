// Splat: every light (points, the sun, and the glows of emissive objects) into SH0
// (rgb intensity x falloff x visibility; a glow's toward its shape's nearest point,
// unless GLOW_SHADOWS is off) and SH1
// (monochrome direction), one thread per light-volume voxel. The visibility term
// `fn visibility(pos_uvw, to_light_uvw, light_index) -> f32` is appended by the technique,
// and `fn particle_transmittance(pos_uvw, to_light_uvw) -> f32`, the particles' shadow
// (1 without particle shadows).

@group(0) @binding(0) var<uniform> volume: Volume;
@group(0) @binding(1) var<uniform> frame: Frame;
@group(0) @binding(2) var<storage, read> lights: array<Light>;
@group(0) @binding(3) var sh0_out: texture_storage_3d<rgba16float, write>;
@group(0) @binding(4) var sh1_out: texture_storage_3d<rgba16float, write>;
// technique parameters (the gather: samples, max_length, strength, pyramid level)
@group(0) @binding(5) var<uniform> vis_params: vec4<f32>;
// the knots of the lights' falloff curves (Light.falloff.yz: first, count)
@group(0) @binding(6) var<storage, read> falloff_knots: array<f32>;

const LUMA = vec3<f32>(0.2126, 0.7152, 0.0722);
// weight of the lights' unshadowed mean direction in SH1 (see the end of `main`)
const UNSHADOWED = 1e-4;

// The talk's "custom falloff textures, something like 1 - d", baked in at splat
// time, at x = distance / radius: linear 1 - x, smooth (1 - x^2)^2, or a curve of
// knots at x = i / (n - 1) joined by straight lines, as its 1D texture would be
// filtered (the same operations as voxlight_scene::falloff_curve). 0 from x = 1.
fn light_falloff(light: Light, x: f32) -> f32 {
    if (!(x < 1.0)) {
        return 0.0;
    }
    let mode = light.falloff.x;
    if (mode == 1u) {
        let c = max(x, 0.0);
        let s = 1.0 - c * c;
        return s * s;
    }
    if (mode == 2u) {
        let n = light.falloff.z;
        if (n < 2u) {
            return 0.0;
        }
        let t = max(x, 0.0) * f32(n - 1u);
        let i = min(u32(t), n - 2u);
        let f = t - f32(i);
        let k0 = falloff_knots[light.falloff.y + i];
        let k1 = falloff_knots[light.falloff.y + i + 1u];
        return k0 + (k1 - k0) * f;
    }
    return min(1.0 - x, 1.0);
}

// Whether glows are shadowed (SplatParams::glow_shadows), and how far short of the
// glowing shape their march stops, in light-volume voxels (GLOW_GAP).
override GLOW_SHADOWS: bool = true;
override GLOW_GAP: f32 = 1.5;

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(sh0_out);
    if (any(id >= size)) {
        return;
    }
    let uvw = (vec3<f32>(id) + 0.5) / vec3<f32>(size);
    let p = uvw_to_world(volume, uvw);
    var sh0 = vec3<f32>(0.0);
    var dir = vec3<f32>(0.0);
    var wsum = 0.0;
    var fsum = 0.0;
    // the same means without visibility, for a voxel every light's shadow blacks out
    var dir_u = vec3<f32>(0.0);
    var wsum_u = 0.0;
    var fsum_u = 0.0;
    for (var i = 0u; i < frame.counts.x; i++) {
        let light = lights[i];
        var falloff = 1.0;
        var to_light_world: vec3<f32>;
        var to_light_uvw: vec3<f32>;
        let glow = light_is_glow(light);
        var inside = false;
        if (light_is_sun(light)) {
            // sun: a direction; the march length is clamped by the technique
            to_light_world = light.position_radius.xyz;
            to_light_uvw = light.position_radius.xyz / volume.extent.xyz * SUN_REACH;
        } else {
            // a point light, or a glow from the nearest point of its object's shape
            var lp = light.position_radius.xyz;
            if (glow) {
                inside = glow_contains(light, p);
                lp = select(glow_closest_point(light, p), p, inside);
            }
            let d = lp - p;
            let dist = length(d);
            falloff = light_falloff(light, dist / light.position_radius.w);
            if (falloff <= 0.0) {
                continue;
            }
            to_light_world = d / max(dist, 1e-6);
            to_light_uvw = world_to_uvw(volume, lp) - uvw;
            if (inside) {
                // inside the glowing shape: toward its centre, as from just outside
                // it, rather than no direction, which would dilute SH1 beside it
                let c = light.position_radius.xyz - p;
                to_light_world = c / max(length(c), 1e-6);
            }
        }
        var vis = 1.0;
        if (!glow) {
            vis = visibility(uvw, to_light_uvw, i) * particle_transmittance(uvw, to_light_uvw);
        } else if (GLOW_SHADOWS && !inside) {
            // a glow toward the nearest point of its shape, the march stopped GLOW_GAP
            // voxels short of it: the shape's own blurred coverage lies about that far
            // out (nothing can stand between in less)
            // the march's length in light-volume voxels (the slices are much deeper
            // than the voxels are wide: the gap is counted along the march)
            let steps = length(to_light_uvw * vec3<f32>(size));
            if (steps > GLOW_GAP) {
                let short = to_light_uvw * (1.0 - GLOW_GAP / steps);
                let v = visibility(uvw, short, i) * particle_transmittance(uvw, short);
                // faded in over a second gap: a short march's taps all lie by the
                // voxel and would count its own coverage, with a step at the gap
                vis = mix(1.0, v, saturate((steps - GLOW_GAP) / GLOW_GAP));
            }
        }
        let a = falloff * vis;
        let radiance = light.radiance_kind.rgb;
        sh0 += radiance * a;
        // SH1: luminance-weighted mean of falloff x direction, so one light gives
        // exactly falloff * L and SH0 * dot(SH1, N) = radiance * falloff^2 * cos
        let w = dot(radiance, LUMA) * a;
        // to_light_world is already unit (or zero for a light on the voxel centre,
        // where normalize would give NaN)
        dir += w * falloff * to_light_world;
        wsum += w;
        fsum += w * falloff;
        let wu = dot(radiance, LUMA) * falloff;
        dir_u += wu * falloff * to_light_world;
        wsum_u += wu;
        fsum_u += wu * falloff;
    }
    // Where every light is fully shadowed SH0 is 0, but SH1 still gets the lights'
    // direction: the forward pass multiplies trilinear samples of the two, and a zero
    // SH1 would make the light fall off as (1 - t)^2 instead of (1 - t) between a lit
    // voxel and this one. So the means without visibility are blended in at 1e-4 of
    // their weight: they take over smoothly as the visibility goes to 0, and leave a
    // lit voxel's SH1 as it was (exactly, for one light).
    var sh1 = vec4<f32>(0.0);
    let wt = wsum + UNSHADOWED * wsum_u;
    if (wt > 1e-12) {
        sh1 = vec4<f32>(dir + UNSHADOWED * dir_u, fsum + UNSHADOWED * fsum_u) / wt;
    }
    // RGBA16F saturates at 65504; past it the store would give inf, and inf times a
    // zero weight in the filtering or a zero dot product NaN
    sh0 = min(sh0, vec3<f32>(65504.0));
    textureStore(sh0_out, id, vec4<f32>(sh0, 1.0));
    textureStore(sh1_out, id, sh1);
}
