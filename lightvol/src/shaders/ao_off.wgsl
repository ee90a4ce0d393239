// No AO: nothing near the surface darkens the sky ambient.

fn ao_visibility(world: vec3<f32>, n: vec3<f32>) -> f32 {
    return 1.0;
}
