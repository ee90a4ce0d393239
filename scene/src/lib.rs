//! Scene description for voxlight.
//!
//! A scene is a camera, some lights (ambient sky, optional sun, point
//! lights), homogeneous fog, settings for the lighting volume, and a list of
//! objects (boxes, quads, spheres, cylinders and OBJ meshes) with transforms
//! and materials. It is written in [RON](https://github.com/ron-rs/ron) and
//! read with serde into the plain structs of this crate.
//!
//! # Design
//!
//! * **Parse, then validate.** serde does the structural work: every struct
//!   uses `deny_unknown_fields`, so a typo such as `raduis` is an error, and
//!   parse errors (syntax, unknown or missing fields, wrong types) become
//!   [`SceneError::Syntax`] with the `line:column` from RON. A separate pass
//!   ([`Scene::validate`]) then checks the values: everything finite, sizes
//!   and radii positive, colours non-negative, a usable camera, and so on.
//!   Each failure is a [`SceneError::Invalid`] naming the exact field path
//!   (`lights[3].radius`, `objects[1].shape.size`). Loading runs both passes;
//!   code that edits a scene can call `validate` again.
//! * **The `implicit_some` RON extension is on**, so optional values are
//!   written plainly (`sun: (direction: (0, -1, 0))`, `thickness: 0.5`);
//!   `Some(..)` is accepted too. [`Scene::to_ron`] writes pretty RON that
//!   reads back to an equal scene.
//! * **Built-in scenes** are ordinary `.ron` files in `scene/scenes/`,
//!   embedded with `include_str!` ([`BUILTIN`]) and parsed on request, so
//!   they go through exactly the same checks as user files.
//! * **Tessellation on the CPU.** [`Scene::mesh`] turns all objects into one
//!   world-space indexed triangle list ([`Mesh`], [`Vertex`] is `Pod` for
//!   direct upload) with per-object bounds. Transforms apply scale, then
//!   rotation (Euler degrees X, Y, Z), then translation; normals use the
//!   inverse-transpose and mirroring transforms flip the winding, so front
//!   faces are always counter-clockwise seen from outside.
//! * **OBJ** files are read by a small parser in this crate (`v`, `vn`,
//!   polygon `f` with fan triangulation, negative indices); paths are
//!   relative to the scene file's directory ([`Scene::base_dir`]).
//!
//! # Example
//!
//! ```
//! use voxlight_scene::Scene;
//!
//! let scene = Scene::from_ron(r#"(
//!     camera: (position: (0, 4, 12), target: (0, 1, 0), fov: 40),
//!     lights: [(position: (2, 4, 2), colour: (1, 0.8, 0.6), intensity: 2, radius: 8)],
//!     objects: [
//!         (name: "floor", shape: Box(size: (10, 0.5, 4)),
//!          transform: (translation: (0, -0.25, 0))),
//!         (shape: Sphere(radius: 1), transform: (translation: (0, 1, 0)),
//!          material: (albedo: (0.9, 0.2, 0.2))),
//!     ],
//! )"#, None)?;
//! let mesh = scene.mesh()?;
//! assert_eq!(mesh.object_bounds.len(), 2);
//! assert_eq!(scene.objects[0].thickness(), 4.0); // derived: the box's z depth
//! # Ok::<(), voxlight_scene::SceneError>(())
//! ```
//!
//! Coordinates are right-handed, Y up, units about metres; scenes are "2.5D"
//! sets seen by a camera looking roughly down -Z. This crate does not depend
//! on wgpu.

#![warn(missing_docs)]

mod aabb;
mod error;
mod model;
mod obj;
mod tessellate;
mod validate;

use std::path::Path;

pub use aabb::Aabb;
pub use error::SceneError;
pub use model::{
    falloff_curve, falloff_linear, falloff_smooth, Camera, Color, Falloff, Glow, GlowShape,
    Material, Object, PointLight, Scene, Shape, Sky, Sun, Transform, VolumeSettings,
    MAX_FALLOFF_KNOTS,
};
pub use tessellate::{Mesh, Vertex, DEFAULT_FLAT_THICKNESS, ROUND_SEGMENTS, SPHERE_RINGS};
pub use validate::{MAX_CAMERA_COORDINATE, MAX_FOG_DENSITY, MAX_GLOW, MAX_RADIANCE};

/// The built-in scenes as `(name, RON source)` pairs; the first is the
/// default. The sources are the files in `scene/scenes/`.
pub const BUILTIN: &[(&str, &str)] = &[
    ("diorama", include_str!("../scenes/diorama.ron")),
    ("cornell", include_str!("../scenes/cornell.ron")),
    ("single_box", include_str!("../scenes/single_box.ron")),
    ("slab", include_str!("../scenes/slab.ron")),
    ("fog", include_str!("../scenes/fog.ron")),
    ("glass", include_str!("../scenes/glass.ron")),
];

/// Name of the default built-in scene.
pub const DEFAULT_SCENE: &str = "diorama";

/// The names of all built-in scenes, in [`BUILTIN`] order.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(name, _)| *name).collect()
}

fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

impl Scene {
    /// Parses and validates a scene from RON text. Relative OBJ paths are
    /// resolved against `base_dir` (the current directory if `None`), and
    /// the OBJ files are checked to exist and parse.
    pub fn from_ron(src: &str, base_dir: Option<&Path>) -> Result<Scene, SceneError> {
        // Tolerate a UTF-8 byte-order mark left by some editors.
        let src = src.strip_prefix('\u{feff}').unwrap_or(src);
        let mut de = ron::Deserializer::from_str_with_options(src, &ron_options())
            .map_err(SceneError::from_ron)?;
        // the path of the value being read, so a type error names its field
        let mut scene: Scene = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let field = e.path().to_string();
            let err = de.span_error(e.into_inner());
            SceneError::from_ron_at(err, field)
        })?;
        de.end()
            .map_err(|e| SceneError::from_ron(de.span_error(e)))?;
        scene.base_dir = base_dir.map(Path::to_path_buf);
        scene.validate()?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file; OBJ paths are relative to
    /// the file's directory.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let src = read_text(path, MAX_SCENE_BYTES).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let base = path.parent().unwrap_or_else(|| Path::new(""));
        Scene::from_ron(&src, Some(base))
    }

    /// Parses one of the [`BUILTIN`] scenes by name.
    pub fn builtin(name: &str) -> Result<Scene, SceneError> {
        let src = BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, src)| *src)
            .ok_or_else(|| SceneError::UnknownBuiltin {
                name: name.to_string(),
                available: builtin_names().into_iter().map(String::from).collect(),
            })?;
        Scene::from_ron(src, None)
    }

    /// A built-in scene if `name_or_path` names one, otherwise a scene file.
    ///
    /// A string that is neither a built-in name nor an existing file, and
    /// does not look like a path (no separator, no `.ron` extension), gives
    /// [`SceneError::UnknownBuiltin`]; otherwise loading errors are reported
    /// as by [`Scene::load`].
    pub fn open(name_or_path: &str) -> Result<Scene, SceneError> {
        if BUILTIN.iter().any(|(n, _)| *n == name_or_path) {
            return Scene::builtin(name_or_path);
        }
        let path = Path::new(name_or_path);
        let looks_like_path = name_or_path.contains(['/', '\\'])
            || path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("ron"));
        if path.exists() || looks_like_path {
            Scene::load(path)
        } else {
            Scene::builtin(name_or_path)
        }
    }

    /// Serialises the scene as pretty RON (with the `implicit_some`
    /// extension) that [`Scene::from_ron`] reads back to an equal scene.
    /// [`base_dir`](Scene::base_dir) is not written.
    pub fn to_ron(&self) -> String {
        let config = ron::ser::PrettyConfig::new()
            .extensions(ron::extensions::Extensions::IMPLICIT_SOME)
            .struct_names(false);
        ron::ser::to_string_pretty(self, config)
            .unwrap_or_else(|e| format!("// the scene could not be serialised: {e}\n"))
    }

    /// Sets [`base_dir`](Scene::base_dir) (builder style).
    pub fn with_base_dir(mut self, base_dir: Option<&Path>) -> Scene {
        self.base_dir = base_dir.map(Path::to_path_buf);
        self
    }
}

/// The largest scene file read (64 MiB): a path such as `/dev/zero` would
/// otherwise be read until memory runs out.
pub const MAX_SCENE_BYTES: u64 = 64 << 20;
/// The largest OBJ file read (1 GiB).
pub const MAX_OBJ_BYTES: u64 = 1 << 30;

/// Reads a UTF-8 text file of at most `limit` bytes; a longer one (or an endless
/// device) is an `InvalidData` error saying so.
pub(crate) fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_end(&mut bytes)?;
    // the size first: a file cut at the limit may end inside a character
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {} MiB", limit >> 20),
        ));
    }
    String::from_utf8(bytes)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()))
}
