// No AO: the whole sky ambient reaches every surface.

fn sky_visibility(world: vec3<f32>, n: vec3<f32>) -> f32 {
    return 1.0;
}
