//! Semantic checks for scenes.

use glam::Vec3;

use crate::{
    Camera, Falloff, Material, Object, Scene, SceneError, Shape, Transform, MAX_FALLOFF_KNOTS,
};

type Result<T = ()> = std::result::Result<T, SceneError>;

const AXES: [&str; 3] = ["x", "y", "z"];
/// The farthest a camera position or target may lie from the origin along an
/// axis: its distance is squared in f32 (3.4e38) when the view matrix is built.
pub const MAX_CAMERA_COORDINATE: f32 = 1e15;

fn finite(field: &str, v: f32) -> Result {
    if v.is_finite() {
        Ok(())
    } else {
        Err(SceneError::invalid(
            field,
            format!("must be finite (got {v})"),
        ))
    }
}

fn finite_n(field: &str, v: &[f32]) -> Result {
    for (i, c) in v.iter().enumerate() {
        if !c.is_finite() {
            let axis = AXES.get(i).copied().unwrap_or("?");
            return Err(SceneError::invalid(
                field,
                format!("must be finite (component {axis} is {c})"),
            ));
        }
    }
    Ok(())
}

/// A [`Falloff::Curve`] has 2..=MAX_FALLOFF_KNOTS knots, each in [0, 1].
fn check_falloff(field: &str, falloff: &Falloff) -> Result {
    let Falloff::Curve(knots) = falloff else {
        return Ok(());
    };
    if !(2..=MAX_FALLOFF_KNOTS).contains(&knots.len()) {
        return Err(SceneError::invalid(
            field,
            format!(
                "a Curve needs 2 to {MAX_FALLOFF_KNOTS} knots (got {}): the first is the \
                 falloff at the light, the last at its radius",
                knots.len()
            ),
        ));
    }
    for (k, v) in knots.iter().enumerate() {
        if !(0.0..=1.0).contains(v) {
            return Err(SceneError::invalid(
                field,
                format!(
                    "knot {k} is {v}; every knot must lie in [0, 1] (scale the light with \
                     its intensity)"
                ),
            ));
        }
    }
    Ok(())
}

fn positive(field: &str, v: f32) -> Result {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(SceneError::invalid(field, format!("must be > 0 (got {v})")))
    }
}

fn positive_n(field: &str, v: &[f32]) -> Result {
    finite_n(field, v)?;
    for (i, c) in v.iter().enumerate() {
        if *c <= 0.0 {
            let axis = AXES.get(i).copied().unwrap_or("?");
            return Err(SceneError::invalid(
                field,
                format!("every component must be > 0 (component {axis} is {c})"),
            ));
        }
    }
    Ok(())
}

fn non_negative(field: &str, v: f32) -> Result {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(SceneError::invalid(
            field,
            format!("must be >= 0 (got {v})"),
        ))
    }
}

fn unit_interval(field: &str, v: f32) -> Result {
    finite(field, v)?;
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(SceneError::invalid(
            field,
            format!("must be in [0, 1] (got {v})"),
        ))
    }
}

fn colour(field: &str, c: &[f32; 3]) -> Result {
    finite_n(field, c)?;
    for (i, v) in c.iter().enumerate() {
        if *v < 0.0 {
            return Err(SceneError::invalid(
                field,
                format!(
                    "colour components must be >= 0 (component {} is {v})",
                    ["r", "g", "b"][i]
                ),
            ));
        }
    }
    Ok(())
}

fn nonzero_vector(field: &str, v: &[f32; 3]) -> Result {
    finite_n(field, v)?;
    direction(field, v).map(|_| ())
}

/// `v` normalised, as the renderers normalise it; an error naming `field` where
/// that gives no direction: a vector shorter than 1e-6, or one so long that its
/// squared length overflows f32 (about 1.8e19), which normalises to zero.
fn direction(field: &str, v: &[f32; 3]) -> std::result::Result<Vec3, SceneError> {
    let v = Vec3::from(*v);
    if v.length() < 1e-6 {
        return Err(SceneError::invalid(field, "must be a non-zero vector"));
    }
    match v.try_normalize() {
        Some(n) => Ok(n),
        None => Err(SceneError::invalid(
            field,
            format!(
                "is too long to normalise in f32 (length {:.3e}); only its direction counts, so scale it down",
                v.as_dvec3().length()
            ),
        )),
    }
}

fn check_camera(c: &Camera) -> Result {
    finite_n("camera.position", &c.position)?;
    finite_n("camera.target", &c.target)?;
    finite("camera.fov", c.fov)?;
    finite_n("camera.up", &c.up)?;
    // the view matrix squares these distances in f32
    for (field, p) in [
        ("camera.position", &c.position),
        ("camera.target", &c.target),
    ] {
        if let Some(i) = (0..3).find(|&i| p[i].abs() > MAX_CAMERA_COORDINATE) {
            return Err(SceneError::invalid(
                field,
                format!(
                    "component {} is {:e}, farther than {MAX_CAMERA_COORDINATE:e} from the origin (the view math squares it in f32)",
                    AXES[i], p[i]
                ),
            ));
        }
    }
    let dir = Vec3::from(c.target) - Vec3::from(c.position);
    if dir.length() < 1e-6 {
        return Err(SceneError::invalid(
            "camera.target",
            "equals the camera position (the camera needs a view direction)",
        ));
    }
    // a field of view of 1e-38 degrees gives cot(fov / 2) past f32's range and NaN
    // matrices; below a thousandth of a degree (cot about 1e5) the view is a
    // needle whose depth and texel precision is already gone
    if !(c.fov >= 1e-3 && c.fov < 180.0) {
        return Err(SceneError::invalid(
            "camera.fov",
            format!(
                "must be a vertical angle in degrees, at least 0.001 and below 180 (got {})",
                c.fov
            ),
        ));
    }
    if !(c.aperture >= 0.0 && c.aperture <= 1e3) {
        return Err(SceneError::invalid(
            "camera.aperture",
            format!(
                "must be a lens radius in world units, at least 0 and at most 1000 (got {})",
                c.aperture
            ),
        ));
    }
    if let Some(f) = c.focus {
        if !(f.is_finite() && (1e-6..=1e9).contains(&f)) {
            return Err(SceneError::invalid(
                "camera.focus",
                format!("must be a distance in [1e-6, 1e9] (got {f})"),
            ));
        }
    }
    finite_n("camera.velocity", &c.velocity)?;
    if let Some(i) = (0..3).find(|&i| c.velocity[i].abs() > 1e6) {
        return Err(SceneError::invalid(
            "camera.velocity",
            format!(
                "component {} is {:e}; at most 1e6 world units per second",
                AXES[i], c.velocity[i]
            ),
        ));
    }
    if !(c.shutter >= 0.0 && c.shutter <= 1.0) {
        return Err(SceneError::invalid(
            "camera.shutter",
            format!(
                "must be an exposure in seconds, at least 0 and at most 1 (got {})",
                c.shutter
            ),
        ));
    }
    let up = direction("camera.up", &c.up)?;
    let dir = direction("camera.target", &dir.to_array())?;
    if dir.cross(up).length() < 1e-4 {
        return Err(SceneError::invalid(
            "camera.up",
            "is parallel to the view direction (camera.target - camera.position)",
        ));
    }
    Ok(())
}

fn check_transform(prefix: &str, t: &Transform) -> Result {
    finite_n(&format!("{prefix}.translation"), &t.translation)?;
    finite_n(&format!("{prefix}.rotation"), &t.rotation)?;
    let field = format!("{prefix}.scale");
    finite_n(&field, &t.scale)?;
    for (i, s) in t.scale.iter().enumerate() {
        if s.abs() < 1e-12 {
            return Err(SceneError::invalid(
                field,
                format!(
                    "components must be non-zero, at least 1e-12 in size (component {} is {s:e})",
                    AXES[i]
                ),
            ));
        }
    }
    Ok(())
}

/// The largest radiance (`colour * intensity`, per channel) a light or the sky may
/// have: the renderers add up lights' luminance-weighted directions in f32, which
/// a few lights near f32's largest value (3.4e38) would take to infinity, and NaN.
pub const MAX_RADIANCE: f32 = 1e30;

/// The largest glow radius ([`crate::Material::glow`]), in world units.
pub const MAX_GLOW: f32 = 1e6;

/// The largest `fog_density` (per world unit): the fog node multiplies it by a
/// foginess of up to 1000 and by distances, which must stay finite in f32.
pub const MAX_FOG_DENSITY: f32 = 1e6;

/// `colour * intensity` stays finite and at most [`MAX_RADIANCE`] (each is checked
/// on its own first): an infinite radiance would turn into NaN in any renderer.
fn radiance(field: &str, c: &[f32; 3], intensity: f32) -> Result {
    if !c.iter().all(|v| (v * intensity).is_finite()) {
        return Err(SceneError::invalid(
            field,
            format!("colour {c:?} times intensity {intensity:e} overflows f32"),
        ));
    }
    if c.iter().any(|v| v * intensity > MAX_RADIANCE) {
        return Err(SceneError::invalid(
            field,
            format!(
                "colour {c:?} times intensity {intensity:e} is more than {MAX_RADIANCE:e} \
                 (sums of such lights overflow f32)"
            ),
        ));
    }
    Ok(())
}

fn check_material(prefix: &str, m: &Material) -> Result {
    colour(&format!("{prefix}.albedo"), &m.albedo)?;
    unit_interval(&format!("{prefix}.specular"), m.specular)?;
    colour(&format!("{prefix}.emissive"), &m.emissive)?;
    unit_interval(&format!("{prefix}.alpha"), m.alpha)?;
    Ok(())
}

fn check_shape(prefix: &str, s: &Shape) -> Result {
    match s {
        Shape::Box { size } => positive_n(&format!("{prefix}.size"), size),
        Shape::Quad { size } => positive_n(&format!("{prefix}.size"), size),
        Shape::Sphere { radius } => positive(&format!("{prefix}.radius"), *radius),
        Shape::Cylinder { radius, height } => {
            positive(&format!("{prefix}.radius"), *radius)?;
            positive(&format!("{prefix}.height"), *height)
        }
        Shape::Mesh { path } => {
            if path.trim().is_empty() {
                Err(SceneError::invalid(
                    format!("{prefix}.path"),
                    "must name an OBJ file",
                ))
            } else {
                Ok(())
            }
        }
    }
}

fn check_object(i: usize, o: &Object) -> Result {
    let prefix = format!("objects[{i}]");
    check_shape(&format!("{prefix}.shape"), &o.shape)?;
    check_transform(&format!("{prefix}.transform"), &o.transform)?;
    check_material(&format!("{prefix}.material"), &o.material)?;
    for (name, v, unit) in [
        ("velocity", &o.velocity, "world units"),
        ("spin", &o.spin, "degrees"),
    ] {
        let field = format!("{prefix}.{name}");
        finite_n(&field, v)?;
        if let Some(k) = (0..3).find(|&k| v[k].abs() > 1e6) {
            return Err(SceneError::invalid(
                &field,
                format!(
                    "component {} is {:e}; at most 1e6 {unit} per second",
                    AXES[k], v[k]
                ),
            ));
        }
    }
    let glow = o.material.glow;
    let field = format!("{prefix}.material.glow");
    finite(&field, glow)?;
    if !(0.0..=MAX_GLOW).contains(&glow) {
        return Err(SceneError::invalid(
            &field,
            format!("must be in [0, {MAX_GLOW:e}] world units (got {glow})"),
        ));
    }
    if glow > 0.0 {
        if o.material.emissive.iter().all(|&c| c == 0.0) {
            return Err(SceneError::invalid(
                &field,
                "a glow lights with the object's emissive colour, which is black; \
                 give the material an emissive colour or leave glow at 0"
                    .to_string(),
            ));
        }
        if matches!(o.shape, Shape::Mesh { .. }) {
            return Err(SceneError::invalid(
                &field,
                "glows are cast by box, quad, sphere and cylinder objects, not meshes".to_string(),
            ));
        }
    }
    if let Some(t) = o.thickness {
        positive(&format!("{prefix}.thickness"), t)?;
    }
    Ok(())
}

impl Scene {
    /// Checks every value in the scene (without touching the file system).
    /// [`Scene::validate`] runs this and then checks OBJ files.
    pub fn validate_values(&self) -> Result {
        check_camera(&self.camera)?;
        colour("sky.colour", &self.sky.colour)?;
        non_negative("sky.intensity", self.sky.intensity)?;
        radiance("sky.intensity", &self.sky.colour, self.sky.intensity)?;
        if let Some(sun) = &self.sun {
            nonzero_vector("sun.direction", &sun.direction)?;
            colour("sun.colour", &sun.colour)?;
            non_negative("sun.intensity", sun.intensity)?;
            radiance("sun.intensity", &sun.colour, sun.intensity)?;
        }
        for (i, l) in self.lights.iter().enumerate() {
            finite_n(&format!("lights[{i}].position"), &l.position)?;
            colour(&format!("lights[{i}].colour"), &l.colour)?;
            non_negative(&format!("lights[{i}].intensity"), l.intensity)?;
            radiance(&format!("lights[{i}].intensity"), &l.colour, l.intensity)?;
            positive(&format!("lights[{i}].radius"), l.radius)?;
            check_falloff(&format!("lights[{i}].falloff"), &l.falloff)?;
        }
        non_negative("fog_density", self.fog_density)?;
        if self.fog_density > MAX_FOG_DENSITY {
            return Err(SceneError::invalid(
                "fog_density",
                format!(
                    "{:e} is more than {MAX_FOG_DENSITY:e} per unit (light is gone within \
                     a millionth of a unit; the fog's products would overflow f32)",
                    self.fog_density
                ),
            ));
        }
        positive_n("volume.max_extent", &self.volume.max_extent)?;
        non_negative("volume.padding", self.volume.padding)?;
        if self.objects.is_empty() {
            return Err(SceneError::invalid(
                "objects",
                "a scene needs at least one object",
            ));
        }
        for (i, o) in self.objects.iter().enumerate() {
            check_object(i, o)?;
        }
        Ok(())
    }

    /// Runs every check: all values (finite, in range, consistent camera,
    /// at least one object), for `Mesh` shapes that the OBJ file exists
    /// and parses with at least one face, and that every object stays
    /// finite once transformed into world space. Returns the first problem
    /// found.
    pub fn validate(&self) -> Result {
        self.validate_values()?;
        // every OBJ file loads, every object's world-space geometry is finite once
        // transformed, and the whole scene fits `mesh()`'s vertex cap
        let mut total = 0usize;
        for (i, o) in self.objects.iter().enumerate() {
            let (_, vertices) =
                crate::tessellate::object_bounds_and_vertices(o, i, self.base_dir.as_deref())?;
            total = total.saturating_add(vertices);
            crate::tessellate::check_vertex_total(i, total)?;
        }
        Ok(())
    }
}
