//! The scene data model: plain structs that serde reads from RON.

use std::path::PathBuf;

use glam::{Mat3, Mat4, Vec3};
use serde::{Deserialize, Serialize};

/// A linear RGB colour (not sRGB-encoded). Components are `>= 0`; values
/// above 1 are allowed (HDR).
pub type Color = [f32; 3];

/// A complete scene: camera, lighting and objects.
///
/// Read one with [`Scene::from_ron`], [`Scene::load`], [`Scene::builtin`] or
/// [`Scene::open`]; all of them validate. After editing a scene in code, call
/// [`Scene::validate`] again.
///
/// Equality ignores [`base_dir`](Scene::base_dir).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The viewpoint.
    pub camera: Camera,
    /// Ambient light from the sky.
    #[serde(default)]
    pub sky: Sky,
    /// Optional directional light.
    #[serde(default)]
    pub sun: Option<Sun>,
    /// Point lights.
    #[serde(default)]
    pub lights: Vec<PointLight>,
    /// Homogeneous fog extinction coefficient per world unit (`>= 0`).
    #[serde(default)]
    pub fog_density: f32,
    /// How the lighting volume is fitted to the scene.
    #[serde(default)]
    pub volume: VolumeSettings,
    /// The geometry. A valid scene has at least one object.
    pub objects: Vec<Object>,
    /// Directory that relative OBJ paths are resolved against; `None` means
    /// the current working directory. Set by [`Scene::load`] to the scene
    /// file's directory; never serialised.
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

impl PartialEq for Scene {
    fn eq(&self, other: &Self) -> bool {
        self.camera == other.camera
            && self.sky == other.sky
            && self.sun == other.sun
            && self.lights == other.lights
            && self.fog_density == other.fog_density
            && self.volume == other.volume
            && self.objects == other.objects
    }
}

impl Default for Scene {
    /// A scene with a default camera, default sky and *no objects* (so it does
    /// not validate until objects are added). Handy with struct update
    /// syntax: `Scene { objects, ..Default::default() }`.
    fn default() -> Self {
        Scene {
            camera: Camera::default(),
            sky: Sky::default(),
            sun: None,
            lights: Vec::new(),
            fog_density: 0.0,
            volume: VolumeSettings::default(),
            objects: Vec::new(),
            base_dir: None,
        }
    }
}

fn default_fov() -> f32 {
    45.0
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}

/// A perspective camera: a pinhole, or a thin lens with an `aperture`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Eye position in world space.
    pub position: [f32; 3],
    /// Point the camera looks at; must differ from `position`.
    pub target: [f32; 3],
    /// Vertical field of view in degrees, at least 0.001 and below 180. Default 45.
    #[serde(default = "default_fov")]
    pub fov: f32,
    /// Up hint; must not be parallel to the view direction. Default `+Y`.
    #[serde(default = "default_up")]
    pub up: [f32; 3],
    /// The lens's radius in world units, for depth of field: a point off the focus
    /// plane is spread over a circle of `aperture * |z - focus| / z` on it. Default 0
    /// (a pinhole: everything sharp); at least 0, at most 1000.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub aperture: f32,
    /// The distance in focus, along the view axis; 1e-6 to 1e9. Default `None`: the
    /// distance to `target`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focus: Option<f32>,
    /// The camera's velocity in world units per second while the shutter is open, for
    /// motion blur: over the exposure the camera (its position and target together)
    /// moves by `velocity * t` for `t` from `-shutter / 2` to `shutter / 2`, so the
    /// unblurred frame is the one at `t = 0`. Default `(0, 0, 0)` (still); each
    /// component at most 1e6 in magnitude.
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub velocity: [f32; 3],
    /// How long the shutter is open, in seconds, for the camera's motion blur.
    /// Default 1/60; 0 to 1 (0: no blur).
    #[serde(
        default = "default_shutter",
        skip_serializing_if = "is_default_shutter"
    )]
    pub shutter: f32,
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

fn is_zero3(v: &[f32; 3]) -> bool {
    *v == [0.0; 3]
}

fn default_shutter() -> f32 {
    1.0 / 60.0
}

fn is_default_shutter(v: &f32) -> bool {
    *v == default_shutter()
}

impl Default for Camera {
    /// At `(0, 0, 10)` looking at the origin, fov 45, up `+Y`.
    fn default() -> Self {
        Camera {
            position: [0.0, 0.0, 10.0],
            target: [0.0; 3],
            fov: default_fov(),
            up: default_up(),
            aperture: 0.0,
            focus: None,
            velocity: [0.0; 3],
            shutter: default_shutter(),
        }
    }
}

impl Camera {
    /// The distance in focus along the view axis: `focus`, or the distance to the
    /// target.
    pub fn focus_distance(&self) -> f32 {
        self.focus
            .unwrap_or_else(|| (Vec3::from(self.target) - Vec3::from(self.position)).length())
    }

    /// Whether the camera moves while the shutter is open (a velocity and a shutter
    /// above 0), so the frame is motion blurred.
    pub fn is_moving(&self) -> bool {
        self.velocity != [0.0; 3] && self.shutter > 0.0
    }

    /// The camera `t` seconds from the middle of the exposure: its position and
    /// target moved by `velocity * t` (the same camera for a still one).
    pub fn moved(&self, t: f32) -> Camera {
        let d = Vec3::from(self.velocity) * t;
        Camera {
            position: (Vec3::from(self.position) + d).to_array(),
            target: (Vec3::from(self.target) + d).to_array(),
            ..*self
        }
    }

    /// Unit view direction (from position towards target).
    pub fn forward(&self) -> Vec3 {
        (Vec3::from(self.target) - Vec3::from(self.position)).normalize_or_zero()
    }

    /// Right-handed world-to-view matrix (the camera looks down its local -Z).
    pub fn view_matrix(&self) -> Mat4 {
        Mat4::look_at_rh(
            Vec3::from(self.position),
            Vec3::from(self.target),
            Vec3::from(self.up),
        )
    }

    /// Right-handed perspective projection with a `[0, 1]` depth range (as
    /// wgpu expects), for the given width/height `aspect` and clip planes.
    pub fn projection_matrix(&self, aspect: f32, near: f32, far: f32) -> Mat4 {
        Mat4::perspective_rh(self.fov.to_radians(), aspect, near, far)
    }
}

fn default_sky_colour() -> Color {
    [0.45, 0.55, 0.7]
}

fn default_sky_intensity() -> f32 {
    0.15
}

/// Ambient sky light, added everywhere light can reach.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sky {
    /// Linear colour. Default `[0.45, 0.55, 0.7]`.
    pub colour: Color,
    /// Multiplier (`>= 0`). Default 0.15.
    pub intensity: f32,
}

impl Default for Sky {
    fn default() -> Self {
        Sky {
            colour: default_sky_colour(),
            intensity: default_sky_intensity(),
        }
    }
}

fn white() -> Color {
    [1.0, 1.0, 1.0]
}

fn one() -> f32 {
    1.0
}

/// A directional light at infinity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sun {
    /// Direction the light travels (from the sun towards the scene). Need not
    /// be normalised; must be non-zero.
    pub direction: [f32; 3],
    /// Linear colour. Default white.
    #[serde(default = "white")]
    pub colour: Color,
    /// Multiplier (`>= 0`). Default 1.
    #[serde(default = "one")]
    pub intensity: f32,
}

impl Sun {
    /// The normalised travel direction (zero if the direction is zero).
    pub fn direction_normalized(&self) -> Vec3 {
        Vec3::from(self.direction).normalize_or_zero()
    }
}

/// A point light with a finite range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointLight {
    /// World-space position.
    pub position: [f32; 3],
    /// Linear colour. Default white.
    #[serde(default = "white")]
    pub colour: Color,
    /// Multiplier (`>= 0`). Default 1.
    #[serde(default = "one")]
    pub intensity: f32,
    /// Distance at which the falloff reaches zero; must be `> 0`. Nothing
    /// beyond it is lit, whatever the [`falloff`](PointLight::falloff) curve.
    pub radius: f32,
    /// The curve of the light's intensity over `d / radius`. Default
    /// [`Falloff::Linear`], the talk's `1 - d`.
    #[serde(default)]
    pub falloff: Falloff,
}

impl PointLight {
    /// The light's falloff factor at distance `d`: its [`Falloff`] curve at
    /// `d / radius`, 0 from `radius` on.
    pub fn falloff(&self, d: f32) -> f32 {
        if self.radius > 0.0 {
            self.falloff.eval(d / self.radius)
        } else {
            0.0
        }
    }
}

/// Most knots a [`Falloff::Curve`] may have.
pub const MAX_FALLOFF_KNOTS: usize = 256;

/// How a point light's intensity falls off with distance: a curve over
/// `x = d / radius` in `[0, 1)`, 0 from `x = 1` on. The talk's "custom falloff
/// textures", baked in when the lights are splatted; the forward pass's
/// `dot(SH1, N)` multiplies it in once more, so a surface sees its square
/// (`(1 - x)^2` for the linear curve).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub enum Falloff {
    /// `1 - x`, the talk's "something like 1 - d".
    #[default]
    Linear,
    /// `(1 - x^2)^2`: flatter near the light, and reaching 0 with zero slope,
    /// so the edge of the light's reach does not show.
    Smooth,
    /// Knots at `x = i / (n - 1)`, `i = 0..n`, joined by straight lines: an
    /// artist's curve, a falloff texture's texels. 2 to [`MAX_FALLOFF_KNOTS`]
    /// knots, each in `[0, 1]`. A last knot above 0 ends the light with a
    /// step at `radius`.
    Curve(Vec<f32>),
}

impl Falloff {
    /// The curve at `x = d / radius` (0 for `x >= 1` or NaN, 1 at `x <= 0`
    /// for [`Falloff::Linear`] and [`Falloff::Smooth`], the first knot for a
    /// [`Falloff::Curve`]).
    pub fn eval(&self, x: f32) -> f32 {
        match self {
            Falloff::Linear => falloff_linear(x),
            Falloff::Smooth => falloff_smooth(x),
            Falloff::Curve(knots) => falloff_curve(knots, x),
        }
    }
}

/// [`Falloff::Linear`] at `x`.
pub fn falloff_linear(x: f32) -> f32 {
    if x < 1.0 {
        (1.0 - x).min(1.0)
    } else {
        0.0
    }
}

/// [`Falloff::Smooth`] at `x`.
pub fn falloff_smooth(x: f32) -> f32 {
    if x < 1.0 {
        let s = 1.0 - x.clamp(0.0, 1.0) * x.clamp(0.0, 1.0);
        s * s
    } else {
        0.0
    }
}

/// A [`Falloff::Curve`] of `knots` at `x`: the straight line between the
/// knots either side of `x (n - 1)`. 0 for fewer than two knots. The splat
/// shader evaluates it with the same operations.
pub fn falloff_curve(knots: &[f32], x: f32) -> f32 {
    let n = knots.len();
    // `x >= 1` or NaN
    if n < 2 || x.partial_cmp(&1.0) != Some(std::cmp::Ordering::Less) {
        return 0.0;
    }
    let t = x.max(0.0) * (n - 1) as f32;
    let i = (t as usize).min(n - 2);
    let f = t - i as f32;
    knots[i] + (knots[i + 1] - knots[i]) * f
}

/// How the lighting volume is placed around the scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VolumeSettings {
    /// Largest world-space size of the volume per axis (each `> 0`).
    /// Default `[48, 27, 12]`.
    pub max_extent: [f32; 3],
    /// World units added around the scene bounds on every side (`>= 0`).
    /// Default 1.
    pub padding: f32,
    /// Whether the volume origin snaps to whole snapping units (8 x 8 x 4 coverage
    /// voxels, a voxel of the coarsest pyramid level). Default `true`.
    pub snap: bool,
}

impl Default for VolumeSettings {
    fn default() -> Self {
        VolumeSettings {
            max_extent: [48.0, 27.0, 12.0],
            padding: 1.0,
            snap: true,
        }
    }
}

/// One piece of geometry with its placement and surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    /// Optional human-readable name (for messages and debugging).
    #[serde(default)]
    pub name: Option<String>,
    /// The geometry in local space.
    pub shape: Shape,
    /// Local-to-world placement.
    #[serde(default)]
    pub transform: Transform,
    /// Surface properties.
    #[serde(default)]
    pub material: Material,
    /// Voxel thickness in world units: how deep (along -Z) the voxelizer
    /// fills behind each front-facing surface. `None` derives it; see
    /// [`Object::thickness`]. Must be `> 0` if given.
    #[serde(default)]
    pub thickness: Option<f32>,
    /// World-space velocity in units per second while the camera's shutter is open,
    /// for motion blur: over the exposure the object moves by `velocity * t`, `t` from
    /// `-shutter / 2` to `shutter / 2` (the scene is drawn at `t = 0`). Default `(0, 0,
    /// 0)`; each component at most 1e6 in magnitude.
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub velocity: [f32; 3],
    /// World-space angular velocity in degrees per second while the camera's shutter
    /// is open, for motion blur: over the exposure the object turns by `|spin| * t`
    /// degrees about the axis `spin` through its `translation` (after its own
    /// rotation). Default `(0, 0, 0)`; each component at most 1e6 in magnitude.
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub spin: [f32; 3],
}

impl Object {
    /// Whether the object moves (a velocity or a spin) while the shutter is open.
    pub fn is_moving(&self) -> bool {
        self.velocity != [0.0; 3] || self.spin != [0.0; 3]
    }

    /// The object's placement `t` seconds from mid-exposure: its translation moved by
    /// `velocity * t`, its rotation turned by `spin * t` about world axes.
    pub fn transform_at(&self, t: f32) -> Transform {
        let mut tr = self.transform;
        for (c, v) in tr.translation.iter_mut().zip(self.velocity) {
            *c += v * t;
        }
        let w = Vec3::from(self.spin) * t;
        if w != Vec3::ZERO {
            let turned = Mat3::from_axis_angle(w.normalize(), w.length().to_radians())
                * tr.rotation_matrix();
            let (z, y, x) = glam::Quat::from_mat3(&turned).to_euler(glam::EulerRot::ZYX);
            tr.rotation = [x.to_degrees(), y.to_degrees(), z.to_degrees()];
        }
        tr
    }

    /// An object with the given shape, identity transform, default material
    /// and derived thickness.
    pub fn new(shape: Shape) -> Self {
        Object {
            name: None,
            shape,
            transform: Transform::default(),
            material: Material::default(),
            thickness: None,
            velocity: [0.0; 3],
            spin: [0.0; 3],
        }
    }
}

/// The geometry of an [`Object`], in local space.
///
/// Externally tagged, so RON reads e.g. `Box(size: (2.0, 1.0, 1.0))` or
/// `Sphere(radius: 0.5)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Shape {
    /// A box centred at the origin; `size` holds the full edge lengths (each
    /// `> 0`).
    Box {
        /// Edge lengths along X, Y, Z.
        size: [f32; 3],
    },
    /// A single-sided rectangle in the local XY plane, centred, facing `+Z`.
    Quad {
        /// Width (X) and height (Y), each `> 0`.
        size: [f32; 2],
    },
    /// A UV sphere centred at the origin (32 segments x 16 rings).
    Sphere {
        /// Radius, `> 0`.
        radius: f32,
    },
    /// A capped cylinder centred at the origin with its axis along local Y
    /// (32 segments).
    Cylinder {
        /// Radius, `> 0`.
        radius: f32,
        /// Full height along Y, `> 0`.
        height: f32,
    },
    /// A triangle mesh from a Wavefront OBJ file.
    Mesh {
        /// Path of the OBJ file, relative to the scene file's directory (or
        /// the current directory when the scene has no base directory).
        path: String,
    },
}

impl Shape {
    /// The variant's name as written in RON (`"Box"`, `"Quad"`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Box { .. } => "Box",
            Shape::Quad { .. } => "Quad",
            Shape::Sphere { .. } => "Sphere",
            Shape::Cylinder { .. } => "Cylinder",
            Shape::Mesh { .. } => "Mesh",
        }
    }
}

/// Local-to-world placement: scale, then rotate (Euler X, then Y, then Z),
/// then translate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Transform {
    /// World-space offset. Default zero.
    pub translation: [f32; 3],
    /// Euler angles in degrees, applied about X first, then Y, then Z.
    /// Default zero.
    pub rotation: [f32; 3],
    /// Per-axis scale; each component non-zero (negative mirrors). Default 1.
    pub scale: [f32; 3],
}

impl Default for Transform {
    fn default() -> Self {
        Transform {
            translation: [0.0; 3],
            rotation: [0.0; 3],
            scale: [1.0; 3],
        }
    }
}

impl Transform {
    /// The rotation part, `Rz * Ry * Rx` (so X is applied first).
    pub fn rotation_matrix(&self) -> Mat3 {
        let [x, y, z] = self.rotation.map(f32::to_radians);
        Mat3::from_rotation_z(z) * Mat3::from_rotation_y(y) * Mat3::from_rotation_x(x)
    }

    /// The linear part `R * S` (no translation).
    pub fn linear_matrix(&self) -> Mat3 {
        self.rotation_matrix() * Mat3::from_diagonal(Vec3::from(self.scale))
    }

    /// The full local-to-world matrix `T * R * S`.
    pub fn matrix(&self) -> Mat4 {
        Mat4::from_translation(Vec3::from(self.translation)) * Mat4::from_mat3(self.linear_matrix())
    }

    /// The matrix that maps local normals to world normals: the
    /// inverse-transpose of the linear part, i.e. `R * S^-1`. Results still
    /// need normalising.
    pub fn normal_matrix(&self) -> Mat3 {
        let inv = Vec3::from(self.scale).recip();
        self.rotation_matrix() * Mat3::from_diagonal(inv)
    }

    /// Whether the transform mirrors space (an odd number of negative scale
    /// components), which reverses triangle winding.
    pub fn mirrors(&self) -> bool {
        self.scale.iter().filter(|s| **s < 0.0).count() % 2 == 1
    }
}

fn default_albedo() -> Color {
    [0.8, 0.8, 0.8]
}

/// Surface properties of an object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// Diffuse reflectance (linear, components `>= 0`). Default 0.8 grey.
    pub albedo: Color,
    /// Specular strength in `[0, 1]`. Default 0.2.
    pub specular: f32,
    /// Emitted light (linear, components `>= 0`). Default black.
    pub emissive: Color,
    /// Opacity in `[0, 1]`. Default 1.
    pub alpha: f32,
    /// Radius, in world units, of the local light the object casts with its
    /// `emissive` colour (the talk's "hot objects splat their shape into the light
    /// volume textures to create local 'glow' lights"; see [`Glow`]). Default 0: no
    /// glow. A glow needs a non-zero `emissive` and a box, quad, sphere or cylinder.
    pub glow: f32,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            albedo: default_albedo(),
            specular: 0.2,
            emissive: [0.0; 3],
            alpha: 1.0,
            glow: 0.0,
        }
    }
}

/// The shape a [`Glow`] falls off from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GlowShape {
    /// A box (a quad is a box of no depth): `half` its half extents.
    Box,
    /// A sphere of radius `half[0]`.
    Sphere,
    /// A cylinder along the second axis: radius `half[0]`, half height `half[1]`.
    Cylinder,
}

/// The local light of an emissive object with a `glow` radius: its `emissive`
/// colour, falling off linearly, `1 - d / radius`, with the distance `d` from the
/// object's shape (so the light takes the shape's form, as the talk's glow lights
/// "splat their shape"), from the direction of the shape's closest point, and
/// shadowed by the renderers (the frame's `shadow.glow_shadows`) but not by the object
/// itself. The shape is the object's, placed by its transform: a box (or quad)
/// exactly; a sphere or cylinder scaled unevenly is taken with its radius times the
/// larger scale of its round axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Glow {
    /// The object (index into [`Scene::objects`]).
    pub object: usize,
    /// World-space centre of the shape.
    pub centre: [f32; 3],
    /// Unit world-space axes of the shape (the rotation's columns).
    pub axes: [[f32; 3]; 3],
    /// Half extents along the axes; see [`GlowShape`].
    pub half: [f32; 3],
    /// The shape's kind.
    pub shape: GlowShape,
    /// How far the light reaches from the shape.
    pub radius: f32,
    /// Its colour: the object's emissive colour.
    pub radiance: [f32; 3],
}

impl Glow {
    /// The point of the shape nearest `p` (`p` itself inside it).
    pub fn closest_point(&self, p: [f32; 3]) -> [f32; 3] {
        let d = Vec3::from(p) - Vec3::from(self.centre);
        let a = self.axes.map(Vec3::from);
        let mut l = Vec3::new(d.dot(a[0]), d.dot(a[1]), d.dot(a[2]));
        let h = Vec3::from(self.half);
        match self.shape {
            GlowShape::Box => l = l.clamp(-h, h),
            GlowShape::Sphere => {
                let len = l.length();
                if len > h.x {
                    l *= h.x / len;
                }
            }
            GlowShape::Cylinder => {
                let radial = glam::Vec2::new(l.x, l.z);
                let len = radial.length();
                if len > h.x {
                    l.x *= h.x / len;
                    l.z *= h.x / len;
                }
                l.y = l.y.clamp(-h.y, h.y);
            }
        }
        (Vec3::from(self.centre) + a[0] * l.x + a[1] * l.y + a[2] * l.z).to_array()
    }

    /// Whether `p` lies inside (or on) the shape, tested in the shape's own axes (so
    /// not by the rounding of [`Glow::closest_point`]'s way back to world space).
    pub fn contains(&self, p: [f32; 3]) -> bool {
        let d = Vec3::from(p) - Vec3::from(self.centre);
        let a = self.axes.map(Vec3::from);
        let l = Vec3::new(d.dot(a[0]), d.dot(a[1]), d.dot(a[2]));
        let h = Vec3::from(self.half);
        match self.shape {
            GlowShape::Box => l.abs().cmple(h).all(),
            GlowShape::Sphere => l.length() <= h.x,
            GlowShape::Cylinder => glam::Vec2::new(l.x, l.z).length() <= h.x && l.y.abs() <= h.y,
        }
    }

    /// The farthest from the centre the light reaches: the shape's bounding radius
    /// plus the glow's radius.
    pub fn reach(&self) -> f32 {
        let h = Vec3::from(self.half);
        let bound = match self.shape {
            GlowShape::Box => h.length(),
            GlowShape::Sphere => h.x,
            GlowShape::Cylinder => (h.x * h.x + h.y * h.y).sqrt(),
        };
        bound + self.radius
    }
}

impl Scene {
    /// Whether anything moves while the shutter is open (the camera or an object has
    /// a velocity, and `camera.shutter` is above 0), so the frame is motion blurred.
    pub fn has_motion(&self) -> bool {
        self.camera.shutter > 0.0
            && (self.camera.velocity != [0.0; 3] || self.objects.iter().any(Object::is_moving))
    }

    /// Whether an object is transparent (`material.alpha` below 1): the frame then has
    /// a layer of transparent surfaces over the opaque ones.
    pub fn has_transparency(&self) -> bool {
        self.objects.iter().any(|o| o.material.alpha < 1.0)
    }

    /// Whether an object moves (or spins) while the shutter is open.
    pub fn has_moving_objects(&self) -> bool {
        self.camera.shutter > 0.0 && self.objects.iter().any(Object::is_moving)
    }

    /// The scene `t` seconds from the middle of the exposure, standing still: the
    /// camera ([`Camera::moved`]) and each object ([`Object::transform_at`]) moved by
    /// its velocity (and turned by its spin) times `t`, and every velocity and spin 0.
    pub fn at_instant(&self, t: f32) -> Scene {
        let mut s = self.clone();
        s.camera = self.camera.moved(t);
        s.camera.velocity = [0.0; 3];
        for o in &mut s.objects {
            o.transform = o.transform_at(t);
            o.velocity = [0.0; 3];
            o.spin = [0.0; 3];
        }
        s
    }

    /// The glow lights of the objects with a `glow` radius and an emissive colour,
    /// in object order.
    pub fn glows(&self) -> Vec<Glow> {
        self.objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.material.glow > 0.0 && o.material.emissive.iter().any(|&c| c > 0.0))
            .filter_map(|(i, o)| {
                let t = &o.transform;
                let r = t.rotation_matrix();
                let s = Vec3::from(t.scale).abs();
                let (shape, half) = match o.shape {
                    Shape::Box { size } => (GlowShape::Box, Vec3::from(size) * 0.5 * s),
                    Shape::Quad { size } => (
                        GlowShape::Box,
                        Vec3::new(size[0] * 0.5 * s.x, size[1] * 0.5 * s.y, 0.0),
                    ),
                    Shape::Sphere { radius } => {
                        (GlowShape::Sphere, Vec3::splat(radius * s.max_element()))
                    }
                    Shape::Cylinder { radius, height } => (
                        GlowShape::Cylinder,
                        Vec3::new(
                            radius * s.x.max(s.z),
                            0.5 * height * s.y,
                            radius * s.x.max(s.z),
                        ),
                    ),
                    Shape::Mesh { .. } => return None,
                };
                Some(Glow {
                    object: i,
                    centre: t.translation,
                    axes: [
                        r.x_axis.to_array(),
                        r.y_axis.to_array(),
                        r.z_axis.to_array(),
                    ],
                    half: half.to_array(),
                    shape,
                    radius: o.material.glow,
                    radiance: o.material.emissive,
                })
            })
            .collect()
    }
}
