//! The reference renderer: primary rays, exact direct light, Monte Carlo sky
//! visibility and single-scattered fog, with per-pixel convergence.

use std::f32::consts::PI;

use glam::{Mat4, Vec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use voxlight_scene::{Camera, Material, Scene};

use crate::bvh::Bvh;
use crate::occluders::Occluders;
use crate::sampling::{cosine_hemisphere, pixel_seed, Rng};
use crate::{RefError, Settings};

/// The specular exponent of the pipeline's Blinn-Phong lobe.
pub const SPECULAR_POWER: f32 = 22.0;

/// Summary of a render's convergence.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Mean over Monte Carlo pixels of the achieved relative standard error
    /// of the luminance (`std_error / max(mean, error_floor)`); 0 if no
    /// pixel needed Monte Carlo.
    pub mean_rel_error: f32,
    /// Largest achieved relative standard error.
    pub max_rel_error: f32,
    /// Pixels that needed Monte Carlo (sky or fog contributes).
    pub mc_pixels: u32,
    /// Monte Carlo pixels that stopped at `max_samples` above the target.
    pub unconverged_pixels: u32,
    /// Sum of passes over all pixels.
    pub total_samples: u64,
    /// Triangles in the acceleration structure.
    pub triangles: u32,
}

/// A reference render: linear HDR RGB per pixel with its standard error.
///
/// Pixels are row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear HDR radiance (the pipeline's shading value, before exposure
    /// and tonemapping).
    pub pixels: Vec<[f32; 3]>,
    /// Per-channel standard error of each pixel's mean (0 where the pixel
    /// is deterministic).
    pub std_error: Vec<[f32; 3]>,
    /// Monte Carlo passes used per pixel (0: deterministic, no sampling).
    pub samples: Vec<u32>,
    /// Convergence summary.
    pub report: Report,
}

impl Image {
    /// An image known exactly, not rendered: zero standard error, no samples, an
    /// empty report (a test's ground truth, say). `pixels` should hold `width x
    /// height` values, row 0 at the top; the metrics refuse another count.
    pub fn exact(width: u32, height: u32, pixels: Vec<[f32; 3]>) -> Image {
        let n = pixels.len();
        Image {
            width,
            height,
            pixels,
            std_error: vec![[0.0; 3]; n],
            samples: vec![0; n],
            report: Report::default(),
        }
    }

    /// The pixel at `(x, y)` (row 0 at the top), or `None` outside.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[f32; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.pixels
            .get(y as usize * self.width as usize + x as usize)
            .copied()
    }

    /// The standard error at `(x, y)`, or `None` outside.
    pub fn error(&self, x: u32, y: u32) -> Option<[f32; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        self.std_error
            .get(y as usize * self.width as usize + x as usize)
            .copied()
    }

    /// Tonemapped 8-bit sRGB pixels, exactly as the pipeline displays them
    /// (see [`tonemap`](crate::tonemap)).
    pub fn to_rgb8(&self, exposure: f32) -> Vec<[u8; 3]> {
        self.pixels
            .iter()
            .map(|&p| crate::tonemap(p, exposure))
            .collect()
    }
}

/// The world-space ray through the image point `(px, py)` in pixel units
/// (`(x + 0.5, y + 0.5)` is the centre of pixel `(x, y)`, `y = 0` the top
/// row) of a `width x height` image: `(origin, unit direction)`. The same
/// projection as `camera.view_matrix()` and `camera.projection_matrix()`.
pub fn camera_ray(camera: &Camera, width: u32, height: u32, px: f32, py: f32) -> (Vec3, Vec3) {
    let aspect = width.max(1) as f32 / height.max(1) as f32;
    let tan_half = (camera.fov.to_radians() * 0.5).tan();
    let ndc_x = 2.0 * px / width.max(1) as f32 - 1.0;
    let ndc_y = 1.0 - 2.0 * py / height.max(1) as f32;
    let view_dir = Vec3::new(ndc_x * tan_half * aspect, ndc_y * tan_half, -1.0);
    let inv_view: Mat4 = camera.view_matrix().inverse();
    let dir = inv_view.transform_vector3(view_dir).normalize();
    (Vec3::from(camera.position), dir)
}

/// A camera ray through the thin lens of `camera` (its `aperture` and
/// `focus_distance`): the pinhole ray of [`camera_ray`] for pixel position `(px,
/// py)` meets the focus plane (at the focus distance along the view axis), and the
/// ray leaves the lens at `lens` (a point of the unit disk, in the camera's right and
/// up, times the aperture) toward that point. With an aperture of 0, the pinhole ray.
pub fn lens_ray(
    camera: &Camera,
    width: u32,
    height: u32,
    px: f32,
    py: f32,
    lens: [f32; 2],
) -> (Vec3, Vec3) {
    let (o, d) = camera_ray(camera, width, height, px, py);
    if camera.aperture == 0.0 {
        return (o, d);
    }
    let fwd = camera.forward();
    let p = o + d * (camera.focus_distance() / d.dot(fwd));
    let right = fwd.cross(Vec3::from(camera.up)).normalize();
    let up = right.cross(fwd);
    let o2 = o + (right * lens[0] + up * lens[1]) * camera.aperture;
    (o2, (p - o2).normalize())
}

/// The lens point of stratum `(i, j)` of an `n x n` grid over the lens: the
/// stratum's centre mapped to the unit disk by Shirley and Chiu's concentric map
/// (which keeps strata of equal area).
pub fn lens_point(i: u32, j: u32, n: u32) -> [f32; 2] {
    let a = 2.0 * (i as f32 + 0.5) / n as f32 - 1.0;
    let b = 2.0 * (j as f32 + 0.5) / n as f32 - 1.0;
    if a == 0.0 && b == 0.0 {
        return [0.0, 0.0];
    }
    let (r, phi) = if a.abs() > b.abs() {
        (a, PI / 4.0 * (b / a))
    } else {
        (b, PI / 2.0 - PI / 4.0 * (a / b))
    };
    [r * phi.cos(), r * phi.sin()]
}

/// The lens point pixel `(px, py)` takes for stratum `(i, j)` of `n x n`:
/// [`lens_point`] turned by an angle hashed from the pixel, so neighbouring pixels
/// sample the lens at different points and a strongly defocused edge is spread as
/// noise, not as `n^2` copies of itself.
pub fn pixel_lens_point(px: u32, py: u32, i: u32, j: u32, n: u32) -> [f32; 2] {
    let [x, y] = lens_point(i, j, n);
    let h = (px.wrapping_mul(0x9E37_79B9) ^ py.wrapping_mul(0x85EB_CA6B)).wrapping_mul(0xC2B2_AE35);
    let a = (h >> 8) as f32 / (1u32 << 24) as f32 * 2.0 * PI;
    let (s, c) = a.sin_cos();
    [x * c - y * s, x * s + y * c]
}

/// The strata a side of each pixel of a render: with an aperture, at least
/// [`LENS_GRID`], with a moving camera at least [`MOTION_GRID`] (or the
/// supersampling's, if finer); 1 for a still pinhole camera (and then the
/// supersampling's sub-pixels do not sample a lens or the exposure).
fn sample_grid(scene: &Scene, settings: &Settings) -> u32 {
    let c = &scene.camera;
    let mut n = 1;
    if c.aperture > 0.0 {
        n = n.max(settings.supersample.max(LENS_GRID));
    }
    if scene.has_motion() {
        n = n.max(settings.supersample.max(MOTION_GRID));
    }
    n
}

/// The instant of the exposure that stratum `(i, j)` of `n x n` of pixel `(px, py)`
/// takes, as a fraction of the shutter from its middle, in `[-0.5, 0.5)`: the
/// `n^2` strata take the `n^2` equal parts of the exposure, each once, in an order
/// shuffled by a permutation keyed by the pixel, each part at an offset within it
/// also hashed from the pixel. So an instant is not tied to where in the pixel its
/// ray passes (which would bias a smear along the motion), and neighbouring pixels
/// sample different instants, spreading a long smear as noise rather than as `n^2`
/// copies.
pub fn pixel_time(px: u32, py: u32, i: u32, j: u32, n: u32) -> f32 {
    let parts = n * n;
    let key = pixel_key(px, py);
    let part = shuffle(j * n + i, parts, key);
    // within [0.001, 0.999] of the part, clear of its ends in f32
    let u = 0.001 + 0.998 * (key.rotate_left(11) & 0xFFFF) as f32 / 65536.0;
    (part as f32 + u) / parts as f32 - 0.5
}

/// The part of the exposure (of `n^2`) that [`pixel_time`] gives stratum `(i, j)` of
/// pixel `(px, py)`: `floor((t + 0.5) n^2)` of its instant `t`.
pub fn pixel_part(px: u32, py: u32, i: u32, j: u32, n: u32) -> u32 {
    shuffle(j * n + i, n * n, pixel_key(px, py))
}

fn pixel_key(px: u32, py: u32) -> u32 {
    (px.wrapping_mul(0x2C1B_3C6D) ^ py.wrapping_mul(0x297A_2D39)).wrapping_mul(0x9E37_79B9)
}

/// A permutation of `0..len` keyed by `key`: a bijection of the smallest power of two
/// at least `len` (odd multiplies, xors and right xor-shifts, each invertible there),
/// applied again until the value falls below `len` (cycle walking, which keeps it a
/// bijection of `0..len`).
fn shuffle(k: u32, len: u32, key: u32) -> u32 {
    if len <= 1 {
        return 0;
    }
    let bits = 32 - (len - 1).leading_zeros();
    let mask = if bits == 32 {
        u32::MAX
    } else {
        (1 << bits) - 1
    };
    let shift = bits.div_ceil(2);
    let mut v = k;
    loop {
        v = (v ^ key) & mask;
        v = v.wrapping_mul(0x9E37_79B1) & mask;
        v ^= v >> shift;
        v = v.wrapping_add(key >> 8).wrapping_mul(0x85EB_CA6B | 1) & mask;
        v ^= v >> shift;
        if v < len {
            return v;
        }
    }
}

/// A typed error where `settings`' image at `s x s` rays a pixel (a lens's strata
/// included) passes 2^28 rays, as [`Settings::validate`] bounds `supersample`.
fn check_rays(settings: &Settings, s: u32) -> Result<(), RefError> {
    let rays = settings.width as u64 * settings.height as u64 * (s as u64).pow(2);
    if rays > 1 << 28 {
        return Err(RefError::setting(
            "supersample",
            format!(
                "width * height * {s}^2 rays (a lens takes at least {LENS_GRID}^2 a pixel, a \
                 moving camera {MOTION_GRID}^2) exceeds 2^28 ({} x {})",
                settings.width, settings.height
            ),
        ));
    }
    Ok(())
}

/// Camera rays a pixel along each axis of a render of `scene` with `settings`:
/// `supersample`, or more through a lens ([`LENS_GRID`]) or for a moving camera
/// ([`MOTION_GRID`]).
pub fn rays_a_side(scene: &Scene, settings: &Settings) -> u32 {
    settings.supersample.max(sample_grid(scene, settings))
}

/// A typed error ([`RefError::Unsupported`], naming `camera.velocity` or
/// `objects[].velocity`) where `particles` are to be laid over the image of a moving
/// camera or moving objects, which
/// [`composite_particles`] does not model; callers check before rendering.
pub fn check_particles_camera(scene: &Scene, particles: &[Particle]) -> Result<(), RefError> {
    if particles.is_empty() {
        return Ok(());
    }
    if scene.has_moving_objects() {
        let i = scene
            .objects
            .iter()
            .position(|o| o.is_moving())
            .unwrap_or(0);
        return Err(RefError::Unsupported {
            field: "objects[].velocity",
            reason: format!(
                "particles are composited over still objects only (objects[{i}] moves)"
            ),
        });
    }
    if scene.camera.is_moving() {
        return Err(RefError::Unsupported {
            field: "camera.velocity",
            reason: "particles are composited for a still camera only (the frame smears them \
                     as the surface behind them)"
                .into(),
        });
    }
    Ok(())
}

/// The fewest lens strata a side of a render through a lens (`Camera::aperture` above
/// 0): `LENS_GRID^2` rays a pixel, whatever `supersample` says, if it says fewer.
pub const LENS_GRID: u32 = 4;

/// The fewest strata a side of a render with a moving camera (`Camera::velocity`
/// and `Camera::shutter` above 0): `MOTION_GRID^2` instants of the exposure a pixel,
/// whatever `supersample` says, if it says fewer.
pub const MOTION_GRID: u32 = 4;

/// Camera rays stop compositing once less than this fraction of them is left.
const MIN_TRANSMITTANCE: f32 = 1e-4;
/// The most surfaces one camera ray composites.
const MAX_LAYERS: usize = 64;

/// Everything the per-pixel code needs, prepared once.
struct Ctx<'a> {
    bvh: Bvh,
    alpha: Vec<f32>,
    materials: Vec<Material>,
    scene: &'a Scene,
    settings: &'a Settings,
    sigma: f32,
    fog: bool,
    sky: Vec3,
    /// The emissive objects' glow lights ([`Scene::glows`]).
    glows: Vec<voxlight_scene::Glow>,
    /// For each glow, [`Ctx::alpha`] with its own object's 0: a glow's shadow rays
    /// end on its shape, which does not shadow itself.
    glow_alpha: Vec<Vec<f32>>,
    /// The particles' shadows, if any.
    occluders: Option<&'a Occluders>,
    /// Strata a side over which the pixels of this (supersampled) render sample the
    /// lens and the exposure: pixel `(x, y)` takes stratum `(x % n, y % n)` of pixel
    /// `(x / n, y / n)`; 1 for a still pinhole camera.
    strata: u32,
    /// The instant of the exposure this context's scene stands at (its moving objects
    /// moved there), which the moving camera's rays take too; `None`: each ray's own
    /// ([`pixel_time`]).
    instant: Option<f32>,
}

/// A particle for [`composite_particles`]: a disk facing the eye.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Particle {
    /// World-space centre.
    pub position: [f32; 3],
    /// World-space radius of its disk (> 0).
    pub radius: f32,
    /// Linear albedo (each >= 0).
    pub albedo: [f32; 3],
    /// Opacity at the centre, in [0, 1]; it falls off over the disk as `1 - r^2`.
    pub alpha: f32,
    /// World-space distance the centre moves over the exposure (each component
    /// finite): the particle sweeps from `position - motion / 2` to `position +
    /// motion / 2`, and the composite is the mean of the images at instants along
    /// the sweep (motion blur with a box shutter). Zero for a still particle.
    pub motion: [f32; 3],
}

/// The instants [`composite_particles`] takes over a moving particle's sweep: enough
/// that successive disks lie at most a sixteenth of a radius apart, at most this many.
pub const MAX_MOTION_SAMPLES: u32 = 256;

impl Particle {
    /// The instants its sweep is sampled at (1 when still).
    fn motion_samples(&self) -> u32 {
        let len = Vec3::from(self.motion).length();
        if len == 0.0 {
            1
        } else {
            ((16.0 * len / self.radius).ceil() as u32).clamp(1, MAX_MOTION_SAMPLES)
        }
    }
}

/// Checks `particles`' fields: the first out of range is named (`particles[i].field`).
pub(crate) fn validate_particles(particles: &[Particle]) -> Result<(), RefError> {
    for (i, p) in particles.iter().enumerate() {
        let bad = |field: &'static str, reason: &str| {
            Err(RefError::InvalidParticle {
                index: i,
                field,
                reason: reason.to_string(),
            })
        };
        if !p.position.iter().all(|v| v.is_finite()) {
            return bad("position", "must be finite");
        }
        if !(p.radius.is_finite() && p.radius > 0.0) {
            return bad("radius", "must be finite and above 0");
        }
        if !p.albedo.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return bad("albedo", "must be finite and at least 0");
        }
        if !(0.0..=1.0).contains(&p.alpha) {
            return bad("alpha", "must be in [0, 1]");
        }
        if !p.motion.iter().all(|v| v.is_finite()) {
            return bad("motion", "must be finite");
        }
    }
    Ok(())
}

/// A pixel's result.
struct PixelOut {
    mean: [f32; 3],
    se: [f32; 3],
    samples: u32,
    rel: Option<f32>,
    converged: bool,
}

fn luminance(c: Vec3) -> f64 {
    0.2126 * c.x as f64 + 0.7152 * c.y as f64 + 0.0722 * c.z as f64
}

/// The surface seen by a primary ray.
struct Surface {
    p: Vec3,
    /// Shading normal, flipped with `ng`.
    n: Vec3,
    /// Offset origin for secondary rays.
    origin: Vec3,
    t: f32,
    object: usize,
}

fn offset_eps(p: Vec3) -> f32 {
    2e-4 * (1.0 + p.abs().max_element())
}

impl<'a> Ctx<'a> {
    fn new(
        scene: &'a Scene,
        settings: &'a Settings,
        occluders: Option<&'a Occluders>,
    ) -> Result<Self, RefError> {
        let mesh = scene.mesh()?;
        let sky = if settings.terms.sky {
            Vec3::from(scene.sky.colour) * scene.sky.intensity
        } else {
            Vec3::ZERO
        };
        Ok(Ctx {
            bvh: Bvh::new(&mesh),
            alpha: scene
                .objects
                .iter()
                .map(|o| o.material.alpha.clamp(0.0, 1.0))
                .collect(),
            materials: scene.objects.iter().map(|o| o.material).collect(),
            scene,
            settings,
            sigma: scene.fog_density,
            fog: settings.terms.fog && scene.fog_density > 0.0,
            sky,
            glow_alpha: scene
                .glows()
                .iter()
                .map(|g| {
                    let mut a: Vec<f32> = scene
                        .objects
                        .iter()
                        .map(|o| o.material.alpha.clamp(0.0, 1.0))
                        .collect();
                    a[g.object] = 0.0;
                    a
                })
                .collect(),
            glows: scene.glows(),
            occluders: occluders.filter(|o| !o.is_empty()),
            strata: 1,
            instant: None,
        })
    }

    /// The transmittance from `from` to the point `to` on glow `k`'s shape: the
    /// surfaces' but the glowing object's own, and the particles'.
    fn glow_visibility(&self, from: Vec3, to: Vec3, k: usize) -> f32 {
        let d = to - from;
        let len = d.length();
        // the ray stops short of the shape by the surfaces' offset: a shape standing
        // on a floor has its nearest points in the floor's plane
        let end = len - 2.0 * offset_eps(to);
        if end <= 0.0 {
            return 1.0;
        }
        let v = self
            .bvh
            .transmittance(from, d / len, 0.0, end, &self.glow_alpha[k]);
        match self.occluders {
            Some(o) if v > 0.0 => v * o.transmittance(from, d / len, 0.0, end),
            _ => v,
        }
    }

    /// The transmittance from `from` to a point light at `to`: the surfaces', and the
    /// particles' when they cast shadows.
    fn visibility(&self, from: Vec3, to: Vec3) -> f32 {
        let d = to - from;
        let len = d.length();
        if len <= 0.0 {
            return 1.0;
        }
        let v = self.bvh.transmittance(from, d / len, 0.0, len, &self.alpha);
        match self.occluders {
            Some(o) if v > 0.0 => v * o.transmittance(from, d / len, 0.0, len),
            _ => v,
        }
    }

    /// The transmittance from `o` toward the sun along `l` (unit).
    fn sun_visibility(&self, o: Vec3, l: Vec3) -> f32 {
        let v = self
            .bvh
            .transmittance(o, l, 0.0, f32::INFINITY, &self.alpha);
        match self.occluders {
            Some(occ) if v > 0.0 => v * occ.transmittance(o, l, 0.0, f32::INFINITY),
            _ => v,
        }
    }

    /// The nearest surface on `o + t d` with `t > tmin` that `accept(object,
    /// t)` lets through.
    fn surface(
        &self,
        o: Vec3,
        d: Vec3,
        tmin: f32,
        accept: impl Fn(u32, f32) -> bool,
    ) -> Option<Surface> {
        let hit = self.bvh.closest_where(o, d, tmin, f32::INFINITY, accept)?;
        let tri = &self.bvh.tris[hit.tri as usize];
        let p = tri.v0 + tri.e1 * hit.u + tri.e2 * hit.v;
        let mut ng = tri.geometric_normal().normalize_or(Vec3::Z);
        let mut n = tri.shading_normal(hit.u, hit.v);
        if ng.dot(-d) < 0.0 {
            ng = -ng;
            n = -n;
        }
        Some(Surface {
            p,
            n,
            origin: p + ng * offset_eps(p),
            t: hit.t,
            object: tri.object as usize,
        })
    }

    /// Deterministic surface radiance: direct light and emission.
    fn direct(&self, s: &Surface, v: Vec3) -> Vec3 {
        let m = &self.materials[s.object];
        let albedo = Vec3::from(m.albedo);
        let mut out = Vec3::ZERO;
        let terms = self.settings.terms;
        if terms.direct {
            // toward a point light (`Some(Some(point))`), the sun (`Some(None)`) or a
            // glow (`None`: the caller's visibility, `vis`)
            let mut shade =
                |l: Vec3, radiance: Vec3, f: f32, target: Option<Option<Vec3>>, glow_vis: f32| {
                    let ndl = s.n.dot(l);
                    if ndl <= 0.0 || f <= 0.0 || radiance == Vec3::ZERO {
                        return;
                    }
                    let vis = match target {
                        Some(Some(t)) => self.visibility(s.origin, t),
                        Some(None) => self.sun_visibility(s.origin, l),
                        None => glow_vis,
                    };
                    if vis <= 0.0 {
                        return;
                    }
                    let h = (l + v).normalize_or_zero();
                    let spec = s.n.dot(h).max(0.0).powf(SPECULAR_POWER);
                    out +=
                        radiance * (f * f * vis) * (albedo * ndl + Vec3::splat(m.specular * spec));
                };
            for light in &self.scene.lights {
                let lp = Vec3::from(light.position);
                let to = lp - s.p;
                let d = to.length();
                if d <= 0.0 {
                    continue;
                }
                let f = light.falloff(d).clamp(0.0, 1.0);
                let c = Vec3::from(light.colour) * light.intensity;
                shade(to / d, c, f, Some(Some(lp)), 1.0);
            }
            if let Some(sun) = &self.scene.sun {
                let l = -sun.direction_normalized();
                shade(
                    l,
                    Vec3::from(sun.colour) * sun.intensity,
                    1.0,
                    Some(None),
                    1.0,
                );
            }
            // each glow from its shape's nearest point, shadowed by everything but the
            // glowing object; not on the glowing object itself
            for (k, g) in self
                .glows
                .iter()
                .enumerate()
                .filter(|(_, g)| g.object != s.object)
            {
                let q = Vec3::from(g.closest_point(s.p.to_array()));
                let to = q - s.p;
                let d = to.length();
                if d <= 0.0 {
                    continue;
                }
                let f = voxlight_scene::falloff_linear(d / g.radius);
                // no shadow ray where the glow cannot light the surface anyway
                if f <= 0.0 || s.n.dot(to / d) <= 0.0 {
                    continue;
                }
                let vis = self.glow_visibility(s.origin, q, k);
                shade(to / d, Vec3::from(g.radiance), f, None, vis);
            }
        }
        if terms.emissive {
            out += Vec3::from(m.emissive);
        }
        out
    }

    /// Whether the sky term of this surface is non-zero.
    fn sky_radiance(&self, s: &Surface) -> Vec3 {
        if !self.settings.terms.sky {
            return Vec3::ZERO;
        }
        Vec3::from(self.materials[s.object].albedo) * self.sky
    }

    /// One stratified estimate of the sky visibility `S`.
    fn sky_visibility(&self, s: &Surface, rng: &mut Rng) -> f32 {
        let m = self.settings.sky_strata;
        let inv = 1.0 / m as f32;
        let mut sum = 0.0f32;
        for i in 0..m {
            for j in 0..m {
                let u1 = (i as f32 + rng.next_f32()) * inv;
                let u2 = (j as f32 + rng.next_f32()) * inv;
                let dir = cosine_hemisphere(s.n, u1.min(0.999_999), u2);
                sum += self
                    .bvh
                    .transmittance(s.origin, dir, 0.0, f32::INFINITY, &self.alpha);
            }
        }
        sum * inv * inv
    }

    /// The surfaces the camera ray `o + t d` sees, nearest first, each with its
    /// weight in the pixel: its alpha times the product of `1 - alpha` over the
    /// surfaces in front of it. The list ends at the first opaque surface, at a
    /// miss, or once less than [`MIN_TRANSMITTANCE`] of the ray is left. Also
    /// returns the fraction of the ray that passes every listed surface (0 after
    /// an opaque one).
    fn layers(&self, o: Vec3, d: Vec3) -> (Vec<(Surface, f32)>, f32) {
        let mut out = Vec::new();
        let mut through = 1.0f32;
        // the distance of the last surface, and the hits (object, distance) met
        // within `eps` of it: a surface of another object at the same distance (a
        // face lying on another) is still met, and so is another surface of one
        // already met (the far side of a pane thinner than `eps`); a second
        // triangle of one object at the same distance (a ray through a shared
        // edge) is not. "The same distance" is the tolerance the shadow, sky and
        // fog rays merge crossings with, so every ray counts a pane's sides alike.
        let (mut t_at, mut eps, mut met) = (0.0f32, 0.0f32, Vec::<(u32, f32)>::new());
        let same_crossing = |met: &[(u32, f32)], object: u32, t: f32| {
            met.iter().any(|&(m, tm)| {
                m == object && (t - tm).abs() <= crate::bvh::SAME_CROSSING * (1.0 + t)
            })
        };
        let mut first = true;
        loop {
            let tmin = if first { 0.0 } else { t_at - eps };
            let s = self.surface(o, d, tmin, |object, t| {
                first || t > t_at + eps || !same_crossing(&met, object, t)
            });
            let Some(s) = s else { break };
            if first || s.t > t_at + eps {
                (t_at, eps) = (s.t, offset_eps(s.p));
                met.clear();
            }
            first = false;
            met.push((s.object as u32, s.t));
            let alpha = self.alpha[s.object];
            if alpha <= 0.0 {
                continue;
            }
            let w = through * alpha;
            through *= 1.0 - alpha;
            out.push((s, w));
            if through < MIN_TRANSMITTANCE || out.len() >= MAX_LAYERS {
                // what is left of the ray is dropped
                through = 0.0;
                break;
            }
        }
        (out, through)
    }

    /// One stratified estimate of the single-scattered radiance along the
    /// camera ray `o + s d`, `s` in `[t_start, t_end]` (`t_end` may be infinite).
    fn fog(&self, o: Vec3, d: Vec3, t_start: f32, t_end: f32, rng: &mut Rng) -> Vec3 {
        let sigma = self.sigma;
        let k = self.settings.fog_strata;
        let phase = 1.0 / (4.0 * PI);
        let mut out = Vec3::ZERO;
        // Samples s in [a, b] with density proportional to exp(-sigma s),
        // stratified in the CDF; `weight` = (exp(-sigma a) - exp(-sigma b)).
        let mut march = |a: f32, b: f32, h: &mut dyn FnMut(Vec3) -> Vec3| {
            if a.is_nan() || b.is_nan() || b <= a {
                return;
            }
            let span = b - a;
            let w = if span.is_finite() {
                -(-sigma * span).exp_m1()
            } else {
                1.0
            };
            let weight = (-sigma * a).exp() * w;
            let mut sum = Vec3::ZERO;
            for i in 0..k {
                let u = ((i as f32 + rng.next_f32()) / k as f32).min(0.999_999);
                let s = a - (-u * w).ln_1p() / sigma;
                let s = s.clamp(a, if span.is_finite() { b } else { f32::MAX });
                sum += h(o + d * s);
            }
            out += sum * (weight / k as f32) * phase;
        };
        for light in &self.scene.lights {
            let c = Vec3::from(light.colour) * light.intensity;
            if c == Vec3::ZERO {
                continue;
            }
            let lp = Vec3::from(light.position);
            // The ray's interval inside the light's sphere of influence.
            let oc = o - lp;
            let b = oc.dot(d);
            let disc = b * b - (oc.length_squared() - light.radius * light.radius);
            if disc <= 0.0 {
                continue;
            }
            let r = disc.sqrt();
            let (t0, t1) = ((-b - r).max(t_start), (-b + r).min(t_end));
            march(t0, t1, &mut |x: Vec3| {
                let f = light.falloff((lp - x).length());
                if f <= 0.0 {
                    return Vec3::ZERO;
                }
                c * (f * f * self.visibility(x, lp))
            });
        }
        for (k, g) in self.glows.iter().enumerate() {
            let c = Vec3::from(g.radiance);
            let centre = Vec3::from(g.centre);
            // the ray's interval inside the sphere the glow reaches
            let reach = g.reach();
            let oc = o - centre;
            let b = oc.dot(d);
            let disc = b * b - (oc.length_squared() - reach * reach);
            if disc <= 0.0 {
                continue;
            }
            let r = disc.sqrt();
            let (t0, t1) = ((-b - r).max(t_start), (-b + r).min(t_end));
            march(t0, t1, &mut |x: Vec3| {
                let q = Vec3::from(g.closest_point(x.to_array()));
                let f = voxlight_scene::falloff_linear(q.distance(x) / g.radius);
                if f <= 0.0 {
                    return Vec3::ZERO;
                }
                c * (f * f * self.glow_visibility(x, q, k))
            });
        }
        if let Some(sun) = &self.scene.sun {
            let c = Vec3::from(sun.colour) * sun.intensity;
            if c != Vec3::ZERO {
                let l = -sun.direction_normalized();
                march(t_start, t_end, &mut |x: Vec3| c * self.sun_visibility(x, l));
            }
        }
        out
    }

    fn pixel(&self, x: u32, y: u32) -> PixelOut {
        let st = self.settings;
        let n = self.strata;
        let camera = &self.scene.camera;
        let (o, d) = lens_ray(
            camera,
            st.width,
            st.height,
            x as f32 + 0.5,
            y as f32 + 0.5,
            pixel_lens_point(x / n, y / n, x % n, y % n, n),
        );
        // a moving camera only translates: its ray at an instant is the still one's
        // moved by `velocity * t` (added to the origin, not to the camera's position,
        // so a small motion far from the origin is not rounded away)
        let o = if camera.is_moving() {
            let t = self
                .instant
                .unwrap_or_else(|| pixel_time(x / n, y / n, x % n, y % n, n) * camera.shutter);
            o + Vec3::from(camera.velocity) * t
        } else {
            o
        };
        let (layers, through) = self.layers(o, d);
        let cam_trans = |t: f32| {
            if self.fog {
                (-self.sigma * t).exp()
            } else {
                1.0
            }
        };
        // per surface: its weight in the pixel times the camera ray's fog
        // transmittance to it, and its sky radiance
        let weights: Vec<f32> = layers.iter().map(|(s, w)| w * cam_trans(s.t)).collect();
        let skies: Vec<Vec3> = layers.iter().map(|(s, _)| self.sky_radiance(s)).collect();
        let mut base = Vec3::ZERO;
        for ((s, _), w) in layers.iter().zip(&weights) {
            base += self.direct(s, -d) * *w;
        }
        // fog segments: camera to the first surface, between surfaces, and past
        // the last one if the ray goes on; each weighted by what the surfaces in
        // front let through
        let mut segments = Vec::with_capacity(layers.len() + 1);
        let (mut t_prev, mut left) = (0.0f32, 1.0f32);
        for (s, _) in &layers {
            segments.push((t_prev, s.t, left));
            t_prev = s.t;
            left *= 1.0 - self.alpha[s.object];
        }
        if through > 0.0 || layers.is_empty() {
            segments.push((t_prev, f32::INFINITY, through));
        }
        let fog_light = self.fog
            && (!self.scene.lights.is_empty()
                || self.scene.sun.is_some()
                || !self.glows.is_empty());
        let needs_sky = skies.iter().any(|&k| k != Vec3::ZERO);
        if !needs_sky && !fog_light {
            return PixelOut {
                mean: base.to_array(),
                se: [0.0; 3],
                samples: 0,
                rel: None,
                converged: true,
            };
        }
        let mut rng = Rng::new(pixel_seed(st.seed, x, y));
        // Welford accumulators (f64) per channel and for the luminance.
        let mut n = 0u32;
        let mut mean = [0.0f64; 4];
        let mut m2 = [0.0f64; 4];
        let floor = st.error_floor as f64;
        loop {
            for _ in 0..st.batch {
                let mut v = base;
                if needs_sky {
                    for (((s, _), w), sky) in layers.iter().zip(&weights).zip(&skies) {
                        if *sky != Vec3::ZERO {
                            v += *sky * (self.sky_visibility(s, &mut rng) * *w);
                        }
                    }
                }
                if fog_light {
                    for &(a, b, left) in &segments {
                        if left > 0.0 {
                            v += self.fog(o, d, a, b, &mut rng) * left;
                        }
                    }
                }
                n += 1;
                let vals = [v.x as f64, v.y as f64, v.z as f64, luminance(v)];
                for c in 0..4 {
                    let delta = vals[c] - mean[c];
                    mean[c] += delta / n as f64;
                    m2[c] += delta * (vals[c] - mean[c]);
                }
                if n >= st.max_samples {
                    break;
                }
            }
            let se = |c: usize| (m2[c] / (n as f64 - 1.0) / n as f64).max(0.0).sqrt();
            let rel = se(3) / mean[3].max(floor);
            let converged = rel <= st.target_rel_error as f64;
            if (n >= st.min_samples && converged) || n >= st.max_samples {
                return PixelOut {
                    mean: [mean[0] as f32, mean[1] as f32, mean[2] as f32],
                    se: [se(0) as f32, se(1) as f32, se(2) as f32],
                    samples: n,
                    rel: Some(rel as f32),
                    converged,
                };
            }
        }
    }
}

/// Renders the sky visibility `S` itself (the ground truth of an ambient
/// occlusion node): the [`Terms::SKY`](crate::Terms::SKY) image of a copy of
/// `scene` whose albedos and sky are white with intensity 1, so every
/// channel of a pixel that meets an opaque surface is its `S` in `[0, 1]`
/// (0 for background pixels). Through transparent surfaces a pixel is their
/// composite, as in [`render`]: a pane of alpha `a` over the background gives
/// `a S`. `settings.terms` is ignored.
pub fn render_sky_visibility(
    scene: &Scene,
    settings: &Settings,
    progress: Option<&dyn Fn(f32)>,
) -> Result<Image, RefError> {
    let mut white = scene.clone();
    white.sky.colour = [1.0; 3];
    white.sky.intensity = 1.0;
    for o in &mut white.objects {
        o.material.albedo = [1.0; 3];
    }
    let settings = settings.clone().with_terms(crate::Terms::SKY);
    render(&white, &settings, progress)
}

/// [`render`] at `supersample` times the size, each block of `supersample^2`
/// sub-pixels averaged into its pixel (their standard errors combined as those of
/// a mean of independent estimates; `samples` summed; the report counts sub-pixels).
fn supersampled(
    scene: &Scene,
    settings: &Settings,
    occluders: Option<&Occluders>,
    strata: u32,
    progress: Option<&dyn Fn(f32)>,
) -> Result<Image, RefError> {
    // the lens's and the exposure's strata are the sub-pixels: as many as the finer of the two, within
    // the rays a render may take
    let s = settings.supersample.max(strata);
    check_rays(settings, s)?;
    // the mean of s^2 sub-pixels has about 1/s of their relative error
    let fine = Settings {
        width: settings.width * s,
        height: settings.height * s,
        supersample: 1,
        target_rel_error: (settings.target_rel_error * s as f32).min(1.0),
        ..settings.clone()
    };
    let img = render_pixels(
        scene,
        &fine,
        occluders,
        if strata > 1 { s } else { 1 },
        progress,
    )?;
    let (w, h) = (settings.width, settings.height);
    let n = (s * s) as f32;
    let mut pixels = vec![[0.0f32; 3]; (w * h) as usize];
    let mut var = vec![[0.0f32; 3]; (w * h) as usize];
    let mut samples = vec![0u32; (w * h) as usize];
    for fy in 0..fine.height {
        for fx in 0..fine.width {
            let src = (fy * fine.width + fx) as usize;
            let dst = ((fy / s) * w + fx / s) as usize;
            for c in 0..3 {
                pixels[dst][c] += img.pixels[src][c] / n;
                var[dst][c] += (img.std_error[src][c] / n).powi(2);
            }
            samples[dst] += img.samples[src];
        }
    }
    Ok(Image {
        width: w,
        height: h,
        pixels,
        std_error: var.iter().map(|v| v.map(f32::sqrt)).collect(),
        samples,
        report: img.report,
    })
}

/// Renders the reference image of `scene` with `settings`.
///
/// `progress`, if given, is called from the calling thread with the
/// fraction of rows done (0 to 1). The result depends only on the scene and
/// the settings (not on the thread count).
pub fn render(
    scene: &Scene,
    settings: &Settings,
    progress: Option<&dyn Fn(f32)>,
) -> Result<Image, RefError> {
    render_with_occluders(scene, settings, None, progress)
}

/// [`render`] with particles casting shadows ([`Occluders`]): every shadow ray (to
/// point lights and the sun, from surfaces and through the fog) is also attenuated by
/// the particles it crosses. The particles themselves are not drawn: lay them over
/// the result with [`composite_particles`].
pub fn render_with_occluders(
    scene: &Scene,
    settings: &Settings,
    occluders: Option<&Occluders>,
    progress: Option<&dyn Fn(f32)>,
) -> Result<Image, RefError> {
    settings.validate()?;
    scene.validate_values()?;
    let strata = sample_grid(scene, settings);
    if settings.supersample > 1 || strata > 1 {
        return supersampled(scene, settings, occluders, strata, progress);
    }
    render_pixels(scene, settings, occluders, 1, progress)
}

/// The render itself, its pixels sampling the lens and the exposure in `strata`
/// a side.
fn render_pixels(
    scene: &Scene,
    settings: &Settings,
    occluders: Option<&Occluders>,
    strata: u32,
    progress: Option<&dyn Fn(f32)>,
) -> Result<Image, RefError> {
    let (w, h) = (settings.width, settings.height);
    // moving objects: the scene at the middle of each of the n^2 parts of the
    // exposure, its objects standing still there (the camera keeps moving: its rays'
    // origins are offset by the same instant), each pixel's ray traced through the
    // one of its part (`pixel_part`); else the scene itself. So n^2 scenes are built,
    // their triangles and BVHs (16 by default, 64 at `supersample` 8)
    let n = strata;
    let slices = if scene.has_moving_objects() && n > 1 {
        n * n
    } else {
        1
    };
    let instant = |k: u32| ((k as f32 + 0.5) / slices as f32 - 0.5) * scene.camera.shutter;
    let scenes: Vec<Scene> = if slices > 1 {
        (0..slices)
            .map(|k| {
                let mut s = scene.at_instant(instant(k));
                s.camera = scene.camera;
                s
            })
            .collect()
    } else {
        Vec::new()
    };
    let mut ctxs: Vec<Ctx> = if scenes.is_empty() {
        vec![Ctx::new(scene, settings, occluders)?]
    } else {
        scenes
            .par_iter()
            .map(|s| Ctx::new(s, settings, occluders))
            .collect::<Result<_, _>>()?
    };
    for (k, c) in ctxs.iter_mut().enumerate() {
        c.strata = strata;
        if slices > 1 {
            c.instant = Some(instant(k as u32));
        }
    }
    let pixel = |i: u32| {
        let (x, y) = (i % w, i / w);
        let k = if slices > 1 {
            pixel_part(x / n, y / n, x % n, y % n, n) as usize
        } else {
            0
        };
        ctxs[k].pixel(x, y)
    };
    let rows_per_chunk = (h / 32).max(1);
    let mut outs: Vec<PixelOut> = Vec::with_capacity((w * h) as usize);
    let mut row = 0;
    while row < h {
        let end = (row + rows_per_chunk).min(h);
        let chunk: Vec<PixelOut> = (row * w..end * w).into_par_iter().map(pixel).collect();
        outs.extend(chunk);
        row = end;
        if let Some(p) = progress {
            p(row as f32 / h as f32);
        }
    }
    let rels: Vec<f32> = outs.iter().filter_map(|o| o.rel).collect();
    let report = Report {
        mean_rel_error: if rels.is_empty() {
            0.0
        } else {
            (rels.iter().map(|&r| r as f64).sum::<f64>() / rels.len() as f64) as f32
        },
        max_rel_error: rels.iter().copied().fold(0.0, f32::max),
        mc_pixels: rels.len() as u32,
        unconverged_pixels: outs.iter().filter(|o| !o.converged).count() as u32,
        total_samples: outs.iter().map(|o| o.samples as u64).sum(),
        triangles: ctxs[0].bvh.tris.len() as u32,
    };
    Ok(Image {
        width: w,
        height: h,
        pixels: outs.iter().map(|o| o.mean).collect(),
        std_error: outs.iter().map(|o| o.se).collect(),
        samples: outs.iter().map(|o| o.samples).collect(),
        report,
    })
}

impl Ctx<'_> {
    /// The light reaching a particle's centre, as reaching a surface turned towards
    /// each light: `sum c f^2 v` over the point lights (shadow rays to each), the sun
    /// (`f = 1`) and the glows (shadow rays to their shapes' nearest points), plus the
    /// sky, unoccluded.
    fn particle_light(&self, p: Vec3) -> Vec3 {
        let mut out = self.sky;
        if !self.settings.terms.direct {
            return out;
        }
        for light in &self.scene.lights {
            let lp = Vec3::from(light.position);
            let f = light.falloff(lp.distance(p)).clamp(0.0, 1.0);
            if f > 0.0 {
                out +=
                    Vec3::from(light.colour) * light.intensity * (f * f * self.visibility(p, lp));
            }
        }
        if let Some(sun) = &self.scene.sun {
            let l = -sun.direction_normalized();
            let v = self.sun_visibility(p, l);
            out += Vec3::from(sun.colour) * sun.intensity * v;
        }
        for (k, g) in self.glows.iter().enumerate() {
            let q = Vec3::from(g.closest_point(p.to_array()));
            let f = voxlight_scene::falloff_linear(q.distance(p) / g.radius);
            if f > 0.0 {
                out += Vec3::from(g.radiance) * (f * f * self.glow_visibility(p, q, k));
            }
        }
        out
    }

    /// The distance along `o + t d` to the first opaque surface (infinite if none).
    fn opaque_distance(&self, o: Vec3, d: Vec3) -> f32 {
        self.bvh
            .closest_where(o, d, 0.0, f32::INFINITY, |object, _| {
                self.alpha[object as usize] >= 1.0
            })
            .map_or(f32::INFINITY, |h| h.t)
    }
}

/// The side of the screen tiles [`composite_particles`] bins the particles into.
const TILE: u32 = 8;

/// For each `TILE`-pixel tile of a `w x h` image (row by row), the particles (indices
/// into `lit`, in its front-to-back order) whose disk's square facing the eye
/// projects onto it (for a moving particle, the box around its sweep, a radius wider
/// each way); a particle with a corner behind the eye is in every tile.
fn particle_tiles(camera: &Camera, w: u32, h: u32, lit: &[(Particle, Vec3)]) -> Vec<Vec<u32>> {
    let (tx, ty) = (w.div_ceil(TILE), h.div_ceil(TILE));
    let mut tiles = vec![Vec::new(); (tx * ty) as usize];
    let vp = camera.projection_matrix(w as f32 / h as f32, 1e-3, 1e6) * camera.view_matrix();
    let eye = Vec3::from(camera.position);
    for (k, (p, _)) in lit.iter().enumerate() {
        let c = Vec3::from(p.position);
        let m = Vec3::from(p.motion);
        let corners: Vec<glam::Vec4> = if m == Vec3::ZERO {
            let to_eye = eye - c;
            let len = to_eye.length();
            if len <= p.radius {
                continue;
            }
            let f = to_eye / len;
            let hint = if f.y.abs() > 0.999 { Vec3::X } else { Vec3::Y };
            let right = hint.cross(f).normalize() * p.radius;
            let up = f.cross(right.normalize()) * p.radius;
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .map(|(a, b)| vp * (c + right * a + up * b).extend(1.0))
                .to_vec()
        } else {
            // every disk of the sweep lies in the box around it a radius wider
            let lo = (c - 0.5 * m).min(c + 0.5 * m) - Vec3::splat(p.radius);
            let hi = (c - 0.5 * m).max(c + 0.5 * m) + Vec3::splat(p.radius);
            (0..8)
                .map(|i| {
                    let pick = |bit: usize, a: f32, b: f32| if i & bit == 0 { a } else { b };
                    let q = Vec3::new(
                        pick(1, lo.x, hi.x),
                        pick(2, lo.y, hi.y),
                        pick(4, lo.z, hi.z),
                    );
                    vp * q.extend(1.0)
                })
                .collect()
        };
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        // through a lens, a particle reaches as far again as its circle of confusion
        // at its nearest (the pixels' lens rays spread over it)
        let pad = if camera.aperture > 0.0 {
            let fwd = camera.forward();
            let mid = (c - eye).dot(fwd);
            let f = camera.focus_distance();
            let t = (camera.fov.to_radians() * 0.5).tan();
            let coc = |z: f32| {
                let z = z.max(1e-3);
                camera.aperture * (z - f).abs() / z * (h as f32 * 0.5) / (f * t)
            };
            // the circle at the particle's nearest and its farthest
            let reach = p.radius + m.length();
            coc(mid - reach).max(coc(mid + reach)) + 1.0
        } else {
            0.0
        };
        // wholly behind the eye: no camera ray meets it
        if corners.iter().all(|q| q.w <= 0.0) {
            continue;
        }
        let mut everywhere = false;
        for q in corners.iter() {
            if q.w <= 1e-6 {
                // across the eye's plane: in every tile
                everywhere = true;
                break;
            }
            let px = [
                (q.x / q.w * 0.5 + 0.5) * w as f32,
                (0.5 - q.y / q.w * 0.5) * h as f32,
            ];
            for i in 0..2 {
                lo[i] = lo[i].min(px[i] - pad);
                hi[i] = hi[i].max(px[i] + pad);
            }
        }
        let span = |lo: f32, hi: f32, n: u32| -> (u32, u32) {
            let a = (lo.floor().max(0.0) as u32 / TILE).min(n);
            let b = ((hi.ceil().max(0.0) as u32).div_ceil(TILE)).min(n);
            (a, b)
        };
        let ((x0, x1), (y0, y1)) = if everywhere {
            ((0, tx), (0, ty))
        } else {
            (
                span(lo[0] - 1.0, hi[0] + 1.0, tx),
                span(lo[1] - 1.0, hi[1] + 1.0, ty),
            )
        };
        for y in y0..y1 {
            for x in x0..x1 {
                tiles[(y * tx + x) as usize].push(k as u32);
            }
        }
    }
    tiles
}

/// Lays `particles` over `image` (a reference render of `scene` with `settings`), as
/// ground truth for the frame's particles node: each particle is a disk facing the
/// eye with opacity `alpha * (1 - r^2)`, lit once at its centre with exact shadow rays
/// (`albedo * (sum c f^2 v + sky)`, see the crate docs' direct term), composited front
/// to back over the pixel along each camera ray and cut by the first opaque surface
/// (no soft Z). With `settings.supersample` at `s`, each pixel averages `s x s`
/// sub-pixel rays' particle layers over its colour. A moving particle
/// ([`Particle::motion`]) is lit at its position (mid-exposure) and composited at
/// instants spread evenly over its sweep, at most a sixteenth of its radius apart (at
/// most [`MAX_MOTION_SAMPLES`]), the layers of every instant averaged. The particles are laid over the
/// pixel unfogged and in front of any transparent surface, as the frame does.
/// Errors name the first particle out of range (`particles[i].field`).
pub fn composite_particles(
    scene: &Scene,
    settings: &Settings,
    image: &Image,
    particles: &[Particle],
    occluders: Option<&Occluders>,
) -> Result<Image, RefError> {
    settings.validate()?;
    scene.validate_values()?;
    if (image.width, image.height) != (settings.width, settings.height) {
        return Err(RefError::SizeMismatch(format!(
            "the image is {}x{}, the settings {}x{}",
            image.width, image.height, settings.width, settings.height
        )));
    }
    validate_particles(particles)?;
    check_particles_camera(scene, particles)?;
    let ctx = Ctx::new(scene, settings, occluders)?;
    let eye = Vec3::from(scene.camera.position);
    // front to back from the eye, lit at their centres
    let mut order: Vec<usize> = (0..particles.len()).collect();
    let dist = |i: usize| Vec3::from(particles[i].position).distance_squared(eye);
    order.sort_by(|&a, &b| dist(a).total_cmp(&dist(b)));
    let lit: Vec<(Particle, Vec3)> = order
        .par_iter()
        .map(|&i| {
            let p = particles[i];
            (
                p,
                Vec3::from(p.albedo) * ctx.particle_light(Vec3::from(p.position)),
            )
        })
        .collect();
    let strata = sample_grid(scene, settings);
    let (w, h, s) = (
        settings.width,
        settings.height,
        settings.supersample.max(strata),
    );
    check_rays(settings, s)?;
    if particles.is_empty() {
        return Ok(image.clone());
    }
    let tiles = particle_tiles(&scene.camera, w, h, &lit);
    let tiles_x = w.div_ceil(TILE);
    let pixels: Vec<[f32; 3]> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let tile = &tiles[((y / TILE) * tiles_x + x / TILE) as usize];
            // the instants: enough for the tile's fastest particle
            let instants = tile
                .iter()
                .map(|&k| lit[k as usize].0.motion_samples())
                .max()
                .unwrap_or(1);
            let (mut c, mut t) = (Vec3::ZERO, 0.0f32);
            for sy in 0..s {
                for sx in 0..s {
                    let at = |k: u32| (k as f32 + 0.5) / s as f32;
                    let lens_at = if strata > 1 {
                        pixel_lens_point(x, y, sx, sy, s)
                    } else {
                        [0.0; 2]
                    };
                    let (o, d) = lens_ray(
                        &scene.camera,
                        w,
                        h,
                        x as f32 + at(sx),
                        y as f32 + at(sy),
                        lens_at,
                    );
                    let far = ctx.opaque_distance(o, d);
                    // summed over the instants, then divided (a still pixel stays
                    // exactly itself)
                    let (mut rc, mut rt) = (Vec3::ZERO, 0.0f32);
                    for j in 0..instants {
                        let time = (j as f32 + 0.5) / instants as f32 - 0.5;
                        let (mut sc, mut st) = (Vec3::ZERO, 1.0f32);
                        for &k in tile {
                            let (p, colour) = &lit[k as usize];
                            let centre = Vec3::from(p.position) + Vec3::from(p.motion) * time;
                            let to_eye = eye - centre;
                            let len = to_eye.length();
                            if len <= p.radius {
                                continue;
                            }
                            let n = to_eye / len;
                            let denom = d.dot(n);
                            if denom.abs() < 1e-12 {
                                continue;
                            }
                            let along = (centre - o).dot(n) / denom;
                            if !(along > 0.0 && along < far) {
                                continue;
                            }
                            let r2 =
                                (o + d * along - centre).length_squared() / (p.radius * p.radius);
                            if r2 >= 1.0 {
                                continue;
                            }
                            let a = p.alpha * (1.0 - r2);
                            sc += st * a * *colour;
                            st *= 1.0 - a;
                        }
                        rc += sc;
                        rt += st;
                    }
                    c += rc / instants as f32;
                    t += rt / instants as f32;
                }
            }
            let n = (s * s) as f32;
            let base = Vec3::from(image.pixels[i as usize]);
            (base * (t / n) + c / n).to_array()
        })
        .collect();
    Ok(Image {
        pixels,
        ..image.clone()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each pixel's strata take each of the `n^2` equal parts of the exposure once,
    /// in `[-0.5, 0.5)`, and neighbouring pixels take them in different orders.
    #[test]
    fn a_pixels_instants_cover_the_exposure_once() {
        for n in [1u32, 2, 4, 5] {
            for (px, py) in [(0u32, 0u32), (1, 0), (17, 33), (1000, 7)] {
                let mut seen = vec![false; (n * n) as usize];
                for j in 0..n {
                    for i in 0..n {
                        let t = pixel_time(px, py, i, j, n);
                        assert!((-0.5..0.5).contains(&t), "{t}");
                        let part = ((t + 0.5) * (n * n) as f32).floor() as usize;
                        assert!(!seen[part], "n {n}: part {part} twice");
                        seen[part] = true;
                    }
                }
            }
        }
        let order = |px| {
            (0..16)
                .map(|k| pixel_time(px, 3, k % 4, k / 4, 4))
                .collect::<Vec<_>>()
        };
        assert_ne!(order(0), order(1));
    }

    /// Every lens ray of a pixel passes through the point its pinhole ray meets the
    /// focus plane (at the focus distance along the view axis), and leaves the lens
    /// within the aperture; the lens points fill the disk evenly (mean 0, mean
    /// squared radius 1/2, as a uniform disk's).
    #[test]
    fn lens_rays_meet_on_the_focus_plane() {
        let camera = Camera {
            position: [1.0, 2.0, 9.0],
            target: [0.0, 1.0, 0.0],
            aperture: 0.4,
            focus: Some(7.0),
            ..Default::default()
        };
        let fwd = camera.forward();
        let (mut mean, mut r2) = ([0.0f64; 2], 0.0f64);
        let n = 8;
        for (px, py) in [(3.5f32, 4.5f32), (40.2, 20.7), (0.5, 26.5)] {
            let (o, d) = camera_ray(&camera, 48, 27, px, py);
            let focus = o + d * (7.0 / d.dot(fwd));
            for i in 0..n {
                for j in 0..n {
                    let l = lens_point(i, j, n);
                    let (lo, ld) = lens_ray(&camera, 48, 27, px, py, l);
                    assert!(lo.distance(o) <= 0.4 + 1e-5);
                    let t = (focus - lo).dot(ld);
                    assert!((lo + ld * t).distance(focus) < 1e-4, "{px} {py} {l:?}");
                    mean[0] += l[0] as f64;
                    mean[1] += l[1] as f64;
                    r2 += (l[0] * l[0] + l[1] * l[1]) as f64;
                }
            }
        }
        let k = (3 * n * n) as f64;
        assert!(
            mean[0].abs() / k < 1e-6 && mean[1].abs() / k < 1e-6,
            "{mean:?}"
        );
        assert!((r2 / k - 0.5).abs() < 0.02, "{}", r2 / k);
        // a pinhole: the camera ray
        let pin = Camera {
            aperture: 0.0,
            ..camera
        };
        assert_eq!(
            lens_ray(&pin, 48, 27, 3.5, 4.5, [0.7, 0.1]),
            camera_ray(&pin, 48, 27, 3.5, 4.5)
        );
    }

    /// `camera_ray` inverts the pipeline's view-projection: points along the
    /// ray of pixel `(x, y)` project to that pixel's centre.
    #[test]
    fn camera_ray_matches_projection() {
        let camera = Camera {
            position: [1.0, 3.0, 9.0],
            target: [-0.5, 1.0, 0.0],
            fov: 38.0,
            up: [0.0, 1.0, 0.0],
            ..Default::default()
        };
        let (w, h) = (48u32, 27u32);
        let vp = camera.projection_matrix(w as f32 / h as f32, 0.1, 100.0) * camera.view_matrix();
        for (x, y) in [(0u32, 0u32), (47, 0), (0, 26), (47, 26), (20, 13), (5, 17)] {
            let (o, d) = camera_ray(&camera, w, h, x as f32 + 0.5, y as f32 + 0.5);
            for t in [1.0, 7.5, 40.0] {
                let clip = vp * (o + d * t).extend(1.0);
                let ndc = clip.truncate() / clip.w;
                let px = (ndc.x + 1.0) * 0.5 * w as f32;
                let py = (1.0 - ndc.y) * 0.5 * h as f32;
                assert!((px - (x as f32 + 0.5)).abs() < 1e-3, "x {x}: {px}");
                assert!((py - (y as f32 + 0.5)).abs() < 1e-3, "y {y}: {py}");
                assert!((0.0..=1.0).contains(&ndc.z));
            }
        }
    }
}
