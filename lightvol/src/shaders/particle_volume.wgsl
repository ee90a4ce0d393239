// Particle shadows: the sprites' extinction splatted into a volume over the light
// volume's box, which the splat marches toward each light (see src/particle_volume.rs;
// the CPU version is voxlight_lightvol::particle_density_cpu).

struct Sprite {
    position_radius: vec4<f32>,
    albedo_alpha: vec4<f32>,
    heat_velocity: vec4<f32>,
};

@group(0) @binding(0) var<uniform> volume: Volume;
@group(0) @binding(1) var<storage, read> sprites: array<Sprite>;
// each voxel's optical depth across its mean width, fixed point (SCALE per unit)
@group(0) @binding(2) var<storage, read_write> acc: array<atomic<u32>>;
// x: the opacity of a sprite's shadow per unit of its alpha; yzw: the volume's size
@group(0) @binding(3) var<uniform> pv: vec4<f32>;
@group(0) @binding(4) var density_out: texture_storage_3d<rgba16float, write>;

const SCALE = 65536.0;
// the largest optical depth through a sprite's centre (transmittance 4.5e-5)
const MAX_TAU = 10.0;
// the widest kernel, in voxels from its centre (a wider sprite is cut to it)
const MAX_EXTENT = 32.0;
const PI = 3.14159265;

fn voxel_size() -> vec3<f32> {
    return volume.extent.xyz / pv.yzw;
}

// A sprite as extinction: a ball of radius r whose density falls off as 1 - d^2/r^2,
// with the optical depth `tau0 = -ln(1 - opacity * alpha)` through its centre, so
// its mass (density integrated over the ball) is `tau0 * 3 / (4 r) * 8 pi r^3 / 15`.
// It is spread over the voxels within an ellipsoid of radii `re = max(r, 1.5 voxel
// sides)` per axis around its centre, with weights `1 - |d / re|^2`, normalised to
// keep the mass.
@compute @workgroup_size(64)
fn cs_splat(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&sprites)) {
        return;
    }
    let s = sprites[i];
    let vox = voxel_size();
    let r = s.position_radius.w;
    let re = min(max(vec3<f32>(r), 1.5 * vox), MAX_EXTENT * vox);
    let a = clamp(pv.x * s.albedo_alpha.a, 0.0, 1.0);
    let tau0 = min(-log(max(1.0 - a, exp(-MAX_TAU))), MAX_TAU);
    if (tau0 <= 0.0) {
        return;
    }
    // 3 tau0 / (4 r) * 8 pi r^3 / 15, without the r^3 that overflows for tiny radii
    let mass = tau0 * 0.4 * PI * r * r;
    // the centre in continuous voxel indices (voxel k's centre at k)
    let c = (s.position_radius.xyz - volume.origin.xyz) / vox - 0.5;
    let ext = re / vox;
    let size = vec3<i32>(pv.yzw);
    let lo = vec3<i32>(ceil(c - ext));
    let hi = vec3<i32>(floor(c + ext));
    let clo = max(lo, vec3<i32>(0));
    let chi = min(hi, size - 1);
    if (any(clo > chi)) {
        return;
    }
    // the weights' sum over the whole kernel, in the volume or not
    var sum = 0.0;
    for (var z = lo.z; z <= hi.z; z++) {
        for (var y = lo.y; y <= hi.y; y++) {
            for (var x = lo.x; x <= hi.x; x++) {
                let d = (vec3<f32>(f32(x), f32(y), f32(z)) - c) / ext;
                sum += max(0.0, 1.0 - dot(d, d));
            }
        }
    }
    if (sum <= 0.0) {
        return;
    }
    let vbar = pow(vox.x * vox.y * vox.z, 1.0 / 3.0);
    // optical depth across a voxel's mean width per unit weight
    let per = mass / sum / (vox.x * vox.y * vox.z) * vbar;
    for (var z = clo.z; z <= chi.z; z++) {
        for (var y = clo.y; y <= chi.y; y++) {
            for (var x = clo.x; x <= chi.x; x++) {
                let d = (vec3<f32>(f32(x), f32(y), f32(z)) - c) / ext;
                let w = max(0.0, 1.0 - dot(d, d));
                let add = u32(min(per * w * SCALE + 0.5, 4.0e9));
                if (add == 0u) {
                    continue;
                }
                let k = u32(x) + u32(size.x) * (u32(y) + u32(size.y) * u32(z));
                // saturating: an add that wraps sets the largest value
                let old = atomicAdd(&acc[k], add);
                if (old > 0xffffffffu - add) {
                    atomicMax(&acc[k], 0xffffffffu);
                }
            }
        }
    }
}

// Each voxel's extinction per world unit, from its fixed-point optical depth.
@compute @workgroup_size(4, 4, 4)
fn cs_resolve(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = vec3<u32>(pv.yzw);
    if (any(id >= size)) {
        return;
    }
    let vox = voxel_size();
    let vbar = pow(vox.x * vox.y * vox.z, 1.0 / 3.0);
    let k = id.x + size.x * (id.y + size.y * id.z);
    let sigma = f32(atomicLoad(&acc[k])) / SCALE / vbar;
    textureStore(density_out, id, vec4<f32>(min(sigma, 65504.0), 0.0, 0.0, 0.0));
}
