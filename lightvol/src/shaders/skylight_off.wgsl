// No skylight volume: the sky ambient is not occluded from afar.

fn skylight_visibility(world: vec3<f32>, n: vec3<f32>) -> f32 {
    return 1.0;
}
