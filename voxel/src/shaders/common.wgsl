// Shared by every voxlight shader (include-only: no entry points).
// Layouts match voxlight_voxel::gpu.

struct Frame {
    view_proj: mat4x4<f32>,
    camera_pos: vec4<f32>,
    // rgb: sky colour * intensity (ambient), w: fog density (extinction per world unit)
    sky: vec4<f32>,
    // x: light count (points + sun), y: object count
    counts: vec4<u32>,
    // clip -> world of the viewing camera
    inv_view_proj: mat4x4<f32>,
};

struct Volume {
    // world-space min corner and size of the box the volumes cover
    origin: vec4<f32>,
    extent: vec4<f32>,
    // world -> clip of the orthographic voxelizing camera (looking down -z)
    voxelize: mat4x4<f32>,
    // coverage resolution: xy of the MRTs, z = 16 slices
    coverage_size: vec4<u32>,
};

struct Light {
    // point: xyz position, w radius; sun: xyz unit direction *toward* the sun, w 0;
    // glow: xyz the shape's centre, w the glow radius
    position_radius: vec4<f32>,
    // rgb colour * intensity (a glow's: the emissive colour), w: 0 point, 1 sun, 2 glow
    radiance_kind: vec4<f32>,
    // point light's falloff: x 0 linear, 1 smooth, 2 a curve of z knots from knot y of
    // the falloff buffer (FALLOFF_* in voxlight_voxel::gpu); w a glow's shape: 0 box,
    // 1 sphere, 2 cylinder (GLOW_*)
    falloff: vec4<u32>,
    // a glow's shape: unit world axes (xyz) and half extents along them (w); for a
    // sphere the radius in axis_x.w, for a cylinder (along axis_y) the radius in
    // axis_x.w and the half height in axis_y.w
    axis_x: vec4<f32>,
    axis_y: vec4<f32>,
    axis_z: vec4<f32>,
};

// radiance_kind.w: 0 point, 1 sun, 2 glow (KIND_* in voxlight_voxel::gpu)
fn light_is_sun(l: Light) -> bool {
    return l.radiance_kind.w > 0.5 && l.radiance_kind.w < 1.5;
}

fn light_is_glow(l: Light) -> bool {
    return l.radiance_kind.w > 1.5;
}

// Whether `p` lies inside (or on) a glow's shape, tested in the shape's axes, as
// voxlight_scene::Glow::contains does.
fn glow_contains(l: Light, p: vec3<f32>) -> bool {
    let d = p - l.position_radius.xyz;
    let q = vec3<f32>(dot(d, l.axis_x.xyz), dot(d, l.axis_y.xyz), dot(d, l.axis_z.xyz));
    let h = vec3<f32>(l.axis_x.w, l.axis_y.w, l.axis_z.w);
    let shape = l.falloff.w;
    if (shape == 1u) {
        return length(q) <= h.x;
    }
    if (shape == 2u) {
        return length(q.xz) <= h.x && abs(q.y) <= h.y;
    }
    return all(abs(q) <= h);
}

// The point of a glow's shape nearest `p` (`p` itself inside it), as
// voxlight_scene::Glow::closest_point computes it.
fn glow_closest_point(l: Light, p: vec3<f32>) -> vec3<f32> {
    let c = l.position_radius.xyz;
    let d = p - c;
    var q = vec3<f32>(dot(d, l.axis_x.xyz), dot(d, l.axis_y.xyz), dot(d, l.axis_z.xyz));
    let h = vec3<f32>(l.axis_x.w, l.axis_y.w, l.axis_z.w);
    let shape = l.falloff.w;
    if (shape == 1u) {
        let len = length(q);
        if (len > h.x) {
            q = q * (h.x / len);
        }
    } else if (shape == 2u) {
        let len = length(q.xz);
        if (len > h.x) {
            q.x = q.x * (h.x / len);
            q.z = q.z * (h.x / len);
        }
        q.y = clamp(q.y, -h.y, h.y);
    } else {
        q = clamp(q, -h, h);
    }
    return c + l.axis_x.xyz * q.x + l.axis_y.xyz * q.y + l.axis_z.xyz * q.z;
}

struct ObjectData {
    albedo_alpha: vec4<f32>,
    emissive_specular: vec4<f32>,
    // x: voxel thickness in world units; y: 1 for an open, single-sided surface (a
    // quad), whose thickness lies behind whichever side faces the voxelizing camera
    thickness: vec4<f32>,
    // xyz: how far the object moves in world units from mid-exposure to the shutter's
    // close (velocity * shutter / 2; 0 with the shutter closed)
    motion: vec4<f32>,
    // xyz: the spin's half chord, the unit axis times sin(half the angle turned over
    // the exposure), so a point p moves by motion + cross(spin, p - centre) from the
    // chord's middle to its end; 0 for an object that does not spin
    spin: vec4<f32>,
    // xyz: the point the object spins about (its translation)
    centre: vec4<f32>,
};

fn world_to_uvw(vol: Volume, p: vec3<f32>) -> vec3<f32> {
    return (p - vol.origin.xyz) / vol.extent.xyz;
}

fn uvw_to_world(vol: Volume, uvw: vec3<f32>) -> vec3<f32> {
    return vol.origin.xyz + uvw * vol.extent.xyz;
}

// Whether a texture-space point lies in the volume, edges included (beyond it the
// clamped samplers would repeat the edge texels).
fn in_volume(uvw: vec3<f32>) -> bool {
    return all(uvw >= vec3<f32>(0.0)) && all(uvw <= vec3<f32>(1.0));
}

// How far towards a sun the splat reaches, in volume extents: its texture-space
// `to_light` is the direction over the extent times this, far past the volume, so a
// march clamped to `max_length` runs its full length (SUN_REACH in voxlight-voxel).
const SUN_REACH: f32 = 1000.0;
