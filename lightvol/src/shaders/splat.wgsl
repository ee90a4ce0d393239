// Splat: every light into SH0 (rgb intensity x falloff x visibility) and SH1
// (monochrome direction), one thread per light-volume voxel. The visibility term
// `fn visibility(pos_uvw, to_light_uvw, light_index) -> f32` is appended by the technique.

@group(0) @binding(0) var<uniform> volume: Volume;
@group(0) @binding(1) var<uniform> frame: Frame;
@group(0) @binding(2) var<storage, read> lights: array<Light>;
@group(0) @binding(3) var sh0_out: texture_storage_3d<rgba16float, write>;
@group(0) @binding(4) var sh1_out: texture_storage_3d<rgba16float, write>;
// technique parameters (the gather: samples, max_length, strength, pyramid level)
@group(0) @binding(5) var<uniform> vis_params: vec4<f32>;

const LUMA = vec3<f32>(0.2126, 0.7152, 0.0722);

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
    for (var i = 0u; i < frame.counts.x; i++) {
        let light = lights[i];
        var falloff = 1.0;
        var to_light_world: vec3<f32>;
        var to_light_uvw: vec3<f32>;
        if (light.radiance_kind.w > 0.5) {
            // sun: a direction; the march length is clamped by the technique
            to_light_world = light.position_radius.xyz;
            to_light_uvw = light.position_radius.xyz / volume.extent.xyz * 1000.0;
        } else {
            let d = light.position_radius.xyz - p;
            let dist = length(d);
            // custom falloff "something like 1 - d", baked in at splat time
            falloff = saturate(1.0 - dist / light.position_radius.w);
            if (falloff <= 0.0) {
                continue;
            }
            to_light_world = d / max(dist, 1e-6);
            to_light_uvw = world_to_uvw(volume, light.position_radius.xyz) - uvw;
        }
        let a = falloff * visibility(uvw, to_light_uvw, i);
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
    }
    var sh1 = vec4<f32>(0.0);
    if (wsum > 1e-8) {
        sh1 = vec4<f32>(dir / wsum, fsum / wsum);
    }
    textureStore(sh0_out, id, vec4<f32>(sh0, 1.0));
    textureStore(sh1_out, id, sh1);
}
