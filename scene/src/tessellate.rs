//! CPU tessellation of scene objects into one world-space triangle mesh.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};

use crate::{obj, Aabb, Object, Scene, SceneError, Shape};

/// Segments around the axis for spheres and cylinders.
pub const ROUND_SEGMENTS: u32 = 32;
/// Rings from pole to pole for spheres.
pub const SPHERE_RINGS: u32 = 16;
/// Thickness used for quads (and for flat geometry) when none is given.
pub const DEFAULT_FLAT_THICKNESS: f32 = 0.25;

/// One mesh vertex as uploaded to the GPU (28 bytes, `#[repr(C)]`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// World-space position.
    pub position: [f32; 3],
    /// World-space unit normal.
    pub normal: [f32; 3],
    /// Index of the source object in [`Scene::objects`].
    pub object: u32,
}

/// All scene geometry as one indexed triangle list in world space.
///
/// Front faces wind counter-clockwise when seen from outside (right-handed
/// coordinates); normals are normalised world-space normals.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// The vertices.
    pub vertices: Vec<Vertex>,
    /// Triangle list, three indices per triangle.
    pub indices: Vec<u32>,
    /// World-space bounds of each object, indexed like [`Scene::objects`].
    pub object_bounds: Vec<Aabb>,
}

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Bounds of all vertices (empty for an empty mesh).
    pub fn bounds(&self) -> Aabb {
        self.object_bounds
            .iter()
            .fold(Aabb::empty(), |acc, b| acc.union(b))
    }

    /// Iterates over triangles as triples of vertices (skipping any triangle
    /// with an out-of-range index).
    pub fn triangles(&self) -> impl Iterator<Item = [Vertex; 3]> + '_ {
        self.indices.chunks_exact(3).filter_map(|t| {
            Some([
                *self.vertices.get(t[0] as usize)?,
                *self.vertices.get(t[1] as usize)?,
                *self.vertices.get(t[2] as usize)?,
            ])
        })
    }
}

/// Geometry of one shape in its local space.
#[derive(Default)]
struct LocalMesh {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    indices: Vec<u32>,
}

impl LocalMesh {
    fn push(&mut self, p: Vec3, n: Vec3) -> u32 {
        let i = self.positions.len() as u32;
        self.positions.push(p);
        self.normals.push(n);
        i
    }
}

fn box_mesh(size: [f32; 3]) -> LocalMesh {
    let h = Vec3::from(size) * 0.5;
    let mut m = LocalMesh::default();
    // (normal, u) per face; v = n x u so that (u, v, n) is right-handed and
    // the corners below run counter-clockwise seen from outside.
    let faces = [
        (Vec3::X, Vec3::NEG_Z),
        (Vec3::NEG_X, Vec3::Z),
        (Vec3::Y, Vec3::X),
        (Vec3::NEG_Y, Vec3::X),
        (Vec3::Z, Vec3::X),
        (Vec3::NEG_Z, Vec3::NEG_X),
    ];
    for (n, u) in faces {
        let v = n.cross(u);
        let base = m.positions.len() as u32;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            m.push((n + u * su + v * sv) * h, n);
        }
        m.indices
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    m
}

fn quad_mesh(size: [f32; 2]) -> LocalMesh {
    let h = Vec2::from(size) * 0.5;
    let mut m = LocalMesh::default();
    for (x, y) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        m.push(Vec3::new(x * h.x, y * h.y, 0.0), Vec3::Z);
    }
    m.indices.extend_from_slice(&[0, 1, 2, 0, 2, 3]);
    m
}

/// Unit direction on a sphere: polar angle `theta` from +Y, azimuth `phi`
/// from +Z towards +X.
fn sphere_dir(theta: f32, phi: f32) -> Vec3 {
    Vec3::new(
        theta.sin() * phi.sin(),
        theta.cos(),
        theta.sin() * phi.cos(),
    )
}

fn sphere_mesh(radius: f32) -> LocalMesh {
    let (segs, rings) = (ROUND_SEGMENTS, SPHERE_RINGS);
    let mut m = LocalMesh::default();
    for i in 0..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segs {
            let phi = std::f32::consts::TAU * j as f32 / segs as f32;
            let d = match i {
                0 => Vec3::Y,
                i if i == rings => Vec3::NEG_Y,
                _ => sphere_dir(theta, phi),
            };
            m.push(d * radius, d);
        }
    }
    let row = segs + 1;
    for i in 0..rings {
        for j in 0..segs {
            let a = i * row + j;
            let b = (i + 1) * row + j;
            let c = b + 1;
            let d = a + 1;
            if i != rings - 1 {
                m.indices.extend_from_slice(&[a, b, c]);
            }
            if i != 0 {
                m.indices.extend_from_slice(&[a, c, d]);
            }
        }
    }
    m
}

fn cylinder_mesh(radius: f32, height: f32) -> LocalMesh {
    let segs = ROUND_SEGMENTS;
    let hy = height * 0.5;
    let mut m = LocalMesh::default();
    let dir = |j: u32| {
        let phi = std::f32::consts::TAU * (j % segs) as f32 / segs as f32;
        Vec3::new(phi.sin(), 0.0, phi.cos())
    };
    // Side: pairs (bottom, top) per column, with a duplicated seam column.
    for j in 0..=segs {
        let d = dir(j);
        m.push(d * radius - Vec3::Y * hy, d);
        m.push(d * radius + Vec3::Y * hy, d);
    }
    for j in 0..segs {
        let (b0, t0, b1, t1) = (2 * j, 2 * j + 1, 2 * j + 2, 2 * j + 3);
        m.indices.extend_from_slice(&[b0, b1, t1, b0, t1, t0]);
    }
    // Caps.
    for (y, n) in [(hy, Vec3::Y), (-hy, Vec3::NEG_Y)] {
        let centre = m.push(Vec3::new(0.0, y, 0.0), n);
        let first = m.positions.len() as u32;
        for j in 0..segs {
            m.push(dir(j) * radius + Vec3::new(0.0, y, 0.0), n);
        }
        for j in 0..segs {
            let r0 = first + j;
            let r1 = first + (j + 1) % segs;
            if y > 0.0 {
                m.indices.extend_from_slice(&[centre, r0, r1]);
            } else {
                m.indices.extend_from_slice(&[centre, r1, r0]);
            }
        }
    }
    m
}

/// The most vertices a tessellated scene may hold (2^26: 1.9 GB of vertices).
pub const MAX_SCENE_VERTICES: usize = 1 << 26;

fn obj_mesh(data: obj::ObjMesh) -> LocalMesh {
    let indices = (0..data.positions.len() as u32).collect();
    LocalMesh {
        positions: data.positions,
        normals: data.normals,
        indices,
    }
}

/// Resolves a `Mesh` path against an optional base directory.
pub(crate) fn resolve_path(base_dir: Option<&Path>, path: &str) -> PathBuf {
    let p = Path::new(path);
    match base_dir {
        Some(base) if p.is_relative() => base.join(p),
        _ => p.to_path_buf(),
    }
}

/// Reads and parses an OBJ file, mapping every failure to
/// [`SceneError::Obj`] for the given field.
pub(crate) fn load_obj(field: &str, path: &Path) -> Result<obj::ObjMesh, SceneError> {
    let err = |message: String| SceneError::Obj {
        field: field.to_string(),
        path: path.to_path_buf(),
        message,
    };
    let src = crate::read_text(path, crate::MAX_OBJ_BYTES)
        .map_err(|e| err(format!("cannot read file: {e}")))?;
    obj::parse(&src).map_err(err)
}

fn local_mesh(
    object: &Object,
    index: usize,
    base_dir: Option<&Path>,
) -> Result<LocalMesh, SceneError> {
    Ok(match &object.shape {
        Shape::Box { size } => box_mesh(*size),
        Shape::Quad { size } => quad_mesh(*size),
        Shape::Sphere { radius } => sphere_mesh(*radius),
        Shape::Cylinder { radius, height } => cylinder_mesh(*radius, *height),
        Shape::Mesh { path } => {
            let field = format!("objects[{index}].shape.path");
            obj_mesh(load_obj(&field, &resolve_path(base_dir, path))?)
        }
    })
}

/// Transforms one object into world space and appends it to `out`; returns
/// its world bounds.
fn append_object(
    out: &mut Mesh,
    object: &Object,
    index: usize,
    base_dir: Option<&Path>,
) -> Result<Aabb, SceneError> {
    let local = local_mesh(object, index, base_dir)?;
    let m = object.transform.matrix();
    let nm = object.transform.normal_matrix();
    let flip = object.transform.mirrors();
    // checked before this object's vertices are made: past MAX_SCENE_VERTICES
    // (1.9 GB of vertices) the scene is refused rather than run out of memory,
    // and the frame's 32-bit indices always fit
    check_vertex_total(
        index,
        out.vertices.len().saturating_add(local.positions.len()),
    )?;
    let base = out.vertices.len() as u32;
    let mut bounds = Aabb::empty();
    for (p, n) in local.positions.iter().zip(&local.normals) {
        let wp = m.transform_point3(*p);
        let wn = (nm * *n).normalize_or(*n);
        bounds = bounds.including(wp);
        out.vertices.push(Vertex {
            position: wp.to_array(),
            normal: wn.to_array(),
            object: index as u32,
        });
    }
    // a transform can carry finite values past f32's range (a huge scale or
    // translation); later stages take differences of these bounds
    let finite =
        bounds.min.is_finite() && bounds.max.is_finite() && (bounds.max - bounds.min).is_finite();
    if !finite && !local.positions.is_empty() {
        return Err(SceneError::invalid(
            format!("objects[{index}]"),
            "its world-space geometry is not finite: translation, scale or size too large",
        ));
    }
    for t in local.indices.chunks_exact(3) {
        if flip {
            out.indices
                .extend_from_slice(&[base + t[0], base + t[2], base + t[1]]);
        } else {
            out.indices
                .extend_from_slice(&[base + t[0], base + t[1], base + t[2]]);
        }
    }
    Ok(bounds)
}

/// World-space bounds of one object (tessellated), resolving OBJ paths
/// against `base_dir`.
pub(crate) fn object_bounds(
    object: &Object,
    index: usize,
    base_dir: Option<&Path>,
) -> Result<Aabb, SceneError> {
    object_bounds_and_vertices(object, index, base_dir).map(|(b, _)| b)
}

/// [`object_bounds`], and how many vertices the object tessellates to.
pub(crate) fn object_bounds_and_vertices(
    object: &Object,
    index: usize,
    base_dir: Option<&Path>,
) -> Result<(Aabb, usize), SceneError> {
    let mut scratch = Mesh::default();
    let bounds = append_object(&mut scratch, object, index, base_dir)?;
    Ok((bounds, scratch.vertices.len()))
}

/// The error for a scene whose vertices up to object `index` number `total`,
/// past [`MAX_SCENE_VERTICES`].
pub(crate) fn check_vertex_total(index: usize, total: usize) -> Result<(), SceneError> {
    if total > MAX_SCENE_VERTICES {
        return Err(SceneError::invalid(
            format!("objects[{index}]"),
            format!("the scene would hold {total} vertices, more than {MAX_SCENE_VERTICES} (2^26)"),
        ));
    }
    Ok(())
}

/// Resolved thickness given a way to get the object's world bounds.
pub(crate) fn resolve_thickness(object: &Object, bounds: impl FnOnce() -> Option<Aabb>) -> f32 {
    if let Some(t) = object.thickness {
        return t;
    }
    if let Shape::Quad { .. } = object.shape {
        return DEFAULT_FLAT_THICKNESS;
    }
    match bounds() {
        Some(b) => {
            let z = b.extent().z;
            if z.is_finite() && z > 1e-6 {
                z
            } else {
                DEFAULT_FLAT_THICKNESS
            }
        }
        None => DEFAULT_FLAT_THICKNESS,
    }
}

impl Object {
    /// The voxel thickness to use: the explicit [`thickness`](Object::thickness)
    /// if set; otherwise 0.25 for a `Quad`, and for every other shape the
    /// world-space z-extent of its bounding box (falling back to 0.25 for
    /// flat geometry).
    ///
    /// A `Mesh` shape's OBJ path is resolved against the current directory
    /// here (the object does not know the scene's directory); if the file
    /// cannot be read the result is 0.25. Prefer
    /// [`Scene::object_thickness`], which uses the scene's base directory.
    pub fn thickness(&self) -> f32 {
        resolve_thickness(self, || object_bounds(self, 0, None).ok())
    }

    /// World-space bounds of this object. `Mesh` paths are resolved against
    /// `base_dir` (or the current directory).
    pub fn bounds(&self, base_dir: Option<&Path>) -> Result<Aabb, SceneError> {
        object_bounds(self, 0, base_dir)
    }
}

impl Scene {
    /// Tessellates every object into one world-space mesh (loading OBJ
    /// files relative to [`base_dir`](Scene::base_dir)).
    ///
    /// Does not validate; call [`Scene::validate`] first for scenes built in
    /// code. Boxes give 12 triangles, quads 2, spheres 32 segments x 16
    /// rings (960 triangles), cylinders 32 segments with caps (128).
    pub fn mesh(&self) -> Result<Mesh, SceneError> {
        let mut out = Mesh::default();
        for (i, object) in self.objects.iter().enumerate() {
            let b = append_object(&mut out, object, i, self.base_dir.as_deref())?;
            out.object_bounds.push(b);
        }
        Ok(out)
    }

    /// World-space bounds of all objects, from their tessellation. Objects
    /// whose OBJ file cannot be loaded are skipped; a scene without objects
    /// gives [`Aabb::empty`]. Never panics.
    pub fn bounds(&self) -> Aabb {
        self.objects
            .iter()
            .enumerate()
            .filter_map(|(i, o)| object_bounds(o, i, self.base_dir.as_deref()).ok())
            .fold(Aabb::empty(), |acc, b| acc.union(b))
    }

    /// The resolved thickness of `objects[index]` (see [`Object::thickness`]),
    /// resolving OBJ paths against the scene's base directory. `None` if the
    /// index is out of range.
    pub fn object_thickness(&self, index: usize) -> Option<f32> {
        let object = self.objects.get(index)?;
        Some(resolve_thickness(object, || {
            object_bounds(object, index, self.base_dir.as_deref()).ok()
        }))
    }
}
