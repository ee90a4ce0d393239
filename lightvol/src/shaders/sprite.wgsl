// A FLIP particle as the particles and gloop nodes draw it (voxlight_lightvol::Sprite,
// 48 bytes), and the two triangles of the square each is drawn as.

struct Sprite {
    // xyz world centre, w world radius
    position_radius: vec4<f32>,
    // rgb albedo (linear), a opacity at the centre
    albedo_alpha: vec4<f32>,
    // x hotness at the centre, yzw world velocity (units per second)
    heat_velocity: vec4<f32>,
};

// The two triangles of a sprite's square, in radii.
fn corner(v: u32) -> vec2<f32> {
    var c = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    return c[v];
}
