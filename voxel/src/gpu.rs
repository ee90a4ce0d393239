//! GPU layouts shared by all nodes; they mirror `shaders/common.wgsl`.

use bytemuck::{Pod, Zeroable};
use voxlight_scene::{Falloff, Scene};

/// Camera and frame constants (uniform `Frame`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameGpu {
    /// World -> clip of the viewing camera.
    pub view_proj: [[f32; 4]; 4],
    /// Camera position (w unused).
    pub camera_pos: [f32; 4],
    /// Sky colour * intensity; w: the scene's fog density (extinction per world unit).
    pub sky: [f32; 4],
    /// x: light count, y: object count.
    pub counts: [u32; 4],
    /// Clip -> world of the viewing camera (the inverse of `view_proj`).
    pub inv_view_proj: [[f32; 4]; 4],
}

/// World placement of the volume (uniform `Volume`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct VolumeGpu {
    /// Min corner.
    pub origin: [f32; 4],
    /// Size.
    pub extent: [f32; 4],
    /// World -> clip of the voxelizing orthographic camera.
    pub voxelize: [[f32; 4]; 4],
    /// Coverage resolution.
    pub coverage_size: [u32; 4],
}

/// A light (storage `Light`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct LightGpu {
    /// Point: position and radius; sun: unit direction toward the sun, 0; glow: the
    /// shape's centre and the glow radius.
    pub position_radius: [f32; 4],
    /// Colour * intensity (a glow's: the emissive colour), and kind ([`KIND_POINT`],
    /// [`KIND_SUN`] or [`KIND_GLOW`]).
    pub radiance_kind: [f32; 4],
    /// The point light's falloff: x its curve ([`FALLOFF_LINEAR`],
    /// [`FALLOFF_SMOOTH`] or [`FALLOFF_CURVE`]), for a curve y its first knot
    /// in the falloff buffer ([`falloff_knots`]) and z its knot count; a glow's
    /// shape in w ([`GLOW_BOX`], [`GLOW_SPHERE`], [`GLOW_CYLINDER`]).
    pub falloff: [u32; 4],
    /// A glow's shape (zero for other lights): its unit world axes in xyz and its
    /// half extents along them in w (see [`voxlight_scene::Glow`]).
    pub axes: [[f32; 4]; 3],
}

/// [`LightGpu::radiance_kind`]`[3]` of a point light.
pub const KIND_POINT: f32 = 0.0;
/// [`LightGpu::radiance_kind`]`[3]` of the sun.
pub const KIND_SUN: f32 = 1.0;
/// [`LightGpu::radiance_kind`]`[3]` of a glow light (an emissive object's).
pub const KIND_GLOW: f32 = 2.0;
/// [`LightGpu::falloff`]`[3]` of a glowing box (or quad).
pub const GLOW_BOX: u32 = 0;
/// [`LightGpu::falloff`]`[3]` of a glowing sphere.
pub const GLOW_SPHERE: u32 = 1;
/// [`LightGpu::falloff`]`[3]` of a glowing cylinder.
pub const GLOW_CYLINDER: u32 = 2;

/// [`LightGpu::falloff`]`[0]` of `Falloff::Linear` (and of the sun, which has none).
pub const FALLOFF_LINEAR: u32 = 0;
/// [`LightGpu::falloff`]`[0]` of `Falloff::Smooth`.
pub const FALLOFF_SMOOTH: u32 = 1;
/// [`LightGpu::falloff`]`[0]` of `Falloff::Curve`: its knots are in the falloff buffer.
pub const FALLOFF_CURVE: u32 = 2;

impl LightGpu {
    /// Whether this is the sun.
    pub fn is_sun(&self) -> bool {
        self.radiance_kind[3] > 0.5 && self.radiance_kind[3] < 1.5
    }

    /// Whether this is a glow light.
    pub fn is_glow(&self) -> bool {
        self.radiance_kind[3] > 1.5
    }

    /// The glow as the scene describes it, read back from its GPU form (`None` for
    /// other lights); its `object` is 0.
    pub fn glow(&self) -> Option<voxlight_scene::Glow> {
        if !self.is_glow() {
            return None;
        }
        let a = self.axes;
        Some(voxlight_scene::Glow {
            object: 0,
            centre: [
                self.position_radius[0],
                self.position_radius[1],
                self.position_radius[2],
            ],
            axes: a.map(|r| [r[0], r[1], r[2]]),
            half: [a[0][3], a[1][3], a[2][3]],
            shape: match self.falloff[3] {
                GLOW_SPHERE => voxlight_scene::GlowShape::Sphere,
                GLOW_CYLINDER => voxlight_scene::GlowShape::Cylinder,
                _ => voxlight_scene::GlowShape::Box,
            },
            radius: self.position_radius[3],
            radiance: [
                self.radiance_kind[0],
                self.radiance_kind[1],
                self.radiance_kind[2],
            ],
        })
    }

    /// A point light's falloff at distance `d` (for a glow, `d` from its shape),
    /// read from its GPU form as the splat shader reads it (`knots`: the falloff
    /// buffer, [`falloff_knots`]); 1 for a sun. The same functions as
    /// `PointLight::falloff`.
    pub fn falloff_at(&self, knots: &[f32], d: f32) -> f32 {
        if self.is_sun() {
            return 1.0;
        }
        let x = d / self.position_radius[3];
        match self.falloff[0] {
            FALLOFF_SMOOTH => voxlight_scene::falloff_smooth(x),
            FALLOFF_CURVE => {
                let first = self.falloff[1] as usize;
                let n = self.falloff[2] as usize;
                knots
                    .get(first..first + n)
                    .map_or(0.0, |k| voxlight_scene::falloff_curve(k, x))
            }
            _ => voxlight_scene::falloff_linear(x),
        }
    }
}

/// An object's material (storage `ObjectData`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ObjectGpu {
    /// Albedo, alpha.
    pub albedo_alpha: [f32; 4],
    /// Emissive, specular.
    pub emissive_specular: [f32; 4],
    /// Voxel thickness (x); 1 in y for an open, single-sided surface (a `Quad`),
    /// which the voxelizer fills behind from either side.
    pub thickness: [f32; 4],
    /// How far the object moves in world units from mid-exposure to the shutter's
    /// close: `velocity * shutter / 2` (xyz; 0 with the shutter closed).
    pub motion: [f32; 4],
    /// The spin's half chord (xyz): the unit axis times `sin` of half the angle the
    /// object turns over the exposure, so a point `p` moves by `motion + spin x (p -
    /// centre)` from the middle of its arc's chord to its end (0 without a spin).
    pub spin: [f32; 4],
    /// The point the object spins about: its translation (xyz).
    pub centre: [f32; 4],
}

/// The scene's lights in GPU form: point lights, then the sun if any, then the
/// objects' glows ([`Scene::glows`]). A `Falloff::Curve` light points into
/// [`falloff_knots`].
pub fn lights(scene: &Scene) -> Vec<LightGpu> {
    let mut first = 0u32;
    let mut out: Vec<LightGpu> = scene
        .lights
        .iter()
        .map(|l| {
            let p = l.position;
            let c = l.colour.map(|c| c * l.intensity);
            let falloff = match &l.falloff {
                Falloff::Linear => [FALLOFF_LINEAR, 0, 0, 0],
                Falloff::Smooth => [FALLOFF_SMOOTH, 0, 0, 0],
                Falloff::Curve(k) => {
                    let f = [FALLOFF_CURVE, first, k.len() as u32, 0];
                    first += k.len() as u32;
                    f
                }
            };
            LightGpu {
                position_radius: [p[0], p[1], p[2], l.radius],
                radiance_kind: [c[0], c[1], c[2], KIND_POINT],
                falloff,
                axes: [[0.0; 4]; 3],
            }
        })
        .collect();
    if let Some(sun) = &scene.sun {
        let toward = -sun.direction_normalized();
        let c = sun.colour.map(|c| c * sun.intensity);
        out.push(LightGpu {
            position_radius: [toward.x, toward.y, toward.z, 0.0],
            radiance_kind: [c[0], c[1], c[2], KIND_SUN],
            falloff: [FALLOFF_LINEAR, 0, 0, 0],
            axes: [[0.0; 4]; 3],
        });
    }
    for g in scene.glows() {
        let (c, e) = (g.centre, g.radiance);
        let shape = match g.shape {
            voxlight_scene::GlowShape::Box => GLOW_BOX,
            voxlight_scene::GlowShape::Sphere => GLOW_SPHERE,
            voxlight_scene::GlowShape::Cylinder => GLOW_CYLINDER,
        };
        out.push(LightGpu {
            position_radius: [c[0], c[1], c[2], g.radius],
            radiance_kind: [e[0], e[1], e[2], KIND_GLOW],
            falloff: [FALLOFF_LINEAR, 0, 0, shape],
            axes: std::array::from_fn(|k| [g.axes[k][0], g.axes[k][1], g.axes[k][2], g.half[k]]),
        });
    }
    out
}

/// The knots of every `Falloff::Curve` light, in light order (the falloff
/// buffer; [`LightGpu::falloff`] gives each light's range of it). Empty when
/// no light has a curve.
pub fn falloff_knots(scene: &Scene) -> Vec<f32> {
    scene
        .lights
        .iter()
        .filter_map(|l| match &l.falloff {
            Falloff::Curve(k) => Some(k.as_slice()),
            _ => None,
        })
        .flatten()
        .copied()
        .collect()
}

/// The scene's materials in GPU form, indexed like `scene.objects`.
pub fn objects(scene: &Scene) -> Vec<ObjectGpu> {
    scene
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let m = &o.material;
            ObjectGpu {
                albedo_alpha: [m.albedo[0], m.albedo[1], m.albedo[2], m.alpha],
                emissive_specular: [m.emissive[0], m.emissive[1], m.emissive[2], m.specular],
                // resolves OBJ paths against the scene file's directory
                thickness: [
                    scene.object_thickness(i).unwrap_or_else(|| o.thickness()),
                    f32::from(matches!(o.shape, voxlight_scene::Shape::Quad { .. })),
                    0.0,
                    0.0,
                ],
                motion: if scene.camera.shutter > 0.0 {
                    let h = scene.camera.shutter * 0.5;
                    [o.velocity[0] * h, o.velocity[1] * h, o.velocity[2] * h, 0.0]
                } else {
                    [0.0; 4]
                },
                spin: {
                    // half the angle turned over the exposure
                    let w = glam::Vec3::from(o.spin) * (scene.camera.shutter * 0.5);
                    if w == glam::Vec3::ZERO {
                        [0.0; 4]
                    } else {
                        (w.normalize() * w.length().to_radians().sin())
                            .extend(0.0)
                            .to_array()
                    }
                },
                centre: [
                    o.transform.translation[0],
                    o.transform.translation[1],
                    o.transform.translation[2],
                    0.0,
                ],
            }
        })
        .collect()
}

/// Frame constants for a camera rendering at `aspect` (width / height).
pub fn frame(scene: &Scene, aspect: f32, light_count: u32) -> FrameGpu {
    let (near, far) = clip_planes(scene, aspect);
    let vp = scene.camera.projection_matrix(aspect, near, far) * scene.camera.view_matrix();
    let c = scene.camera.position;
    let s = scene.sky.colour.map(|v| v * scene.sky.intensity);
    FrameGpu {
        view_proj: vp.to_cols_array_2d(),
        camera_pos: [c[0], c[1], c[2], 1.0],
        sky: [s[0], s[1], s[2], scene.fog_density],
        counts: [light_count, scene.objects.len() as u32, 0, 0],
        inv_view_proj: vp.inverse().to_cols_array_2d(),
    }
}

/// Near and far planes that enclose the scene as seen from the camera, rendering at
/// `aspect` (width / height).
///
/// Nothing lies nearer to the camera than its distance `d` to the scene's bounding
/// box, and a point of the view frustum at distance `d` lies at least `d / sqrt(1 +
/// t^2 (1 + aspect^2))` deep, `t = tan(fov / 2)` (at a corner of the frame). The near
/// plane is 0.9 of that depth for half the distance, `0.45 d / sqrt(...)` (the half
/// keeps a margin for geometry on the box's faces), and never below 0.05: a fixed 0.05 left a camera 10^6
/// units away every surface's depth rounded to 1.0, the cleared depth, so that
/// nothing was drawn.
pub fn clip_planes(scene: &Scene, aspect: f32) -> (f32, f32) {
    let b = scene.bounds();
    let cam = glam::DVec3::from(scene.camera.position.map(f64::from));
    // in f64: an object 1e20 away squares past f32's range, which made `far`
    // infinite and clipped the whole frame away
    let (near, far) = if b.is_empty() {
        (0.0, 100.0)
    } else {
        let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
        let outside = (lo - cam).max(cam - hi).max(glam::DVec3::ZERO).length();
        (
            0.5 * outside,
            ((lo + hi) * 0.5 - cam).length() + (hi - lo).length(),
        )
    };
    let t = ((scene.camera.fov as f64).to_radians() * 0.5).tan();
    let a = aspect as f64;
    let corner = (1.0 + t * t * (1.0 + a * a)).sqrt();
    let near = if near.is_finite() && corner.is_finite() {
        0.9 * near / corner
    } else {
        0.0
    };
    let far = (far.max(1.0) * 1.5).min(f32::MAX as f64 / 4.0);
    (near.clamp(0.05, far * 0.5) as f32, far as f32)
}

/// Vertex attributes of `voxlight_scene::Vertex`: position, normal, object index.
pub const VERTEX_ATTRIBUTES: [voxlight_graph::wgpu::VertexAttribute; 3] =
    voxlight_graph::wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32];

/// The vertex buffer layout every scene-drawing pipeline uses.
pub fn vertex_layout() -> voxlight_graph::wgpu::VertexBufferLayout<'static> {
    voxlight_graph::wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<voxlight_scene::Vertex>() as u64,
        step_mode: voxlight_graph::wgpu::VertexStepMode::Vertex,
        attributes: &VERTEX_ATTRIBUTES,
    }
}

/// One of the scene's indexed indirect draws, each at its own offset in the `draw`
/// slot. The scene node orders the index buffer so that the opaque objects'
/// triangles come first, in scene order, and the transparent ones (alpha < 1) after
/// them, sorted back to front ([`draw_order`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneDraw {
    /// Every triangle (the voxelization).
    All,
    /// The triangles of objects with alpha 1.
    Opaque,
    /// The triangles of objects with alpha < 1, farthest from the camera first.
    Transparent,
}

impl SceneDraw {
    /// Number of draws in the `draw` slot.
    pub const COUNT: usize = 3;

    /// Index of this draw's arguments in the `draw` slot.
    pub fn index(self) -> usize {
        match self {
            SceneDraw::All => 0,
            SceneDraw::Opaque => 1,
            SceneDraw::Transparent => 2,
        }
    }
}

/// The scene's triangles in draw order and the index range of each [`SceneDraw`].
#[derive(Clone, Debug, PartialEq)]
pub struct DrawOrder {
    /// Triangle list, three indices per triangle: opaque triangles in mesh order, then
    /// transparent ones by decreasing distance of their centroid from the camera
    /// (ties keep mesh order).
    pub indices: Vec<u32>,
    /// `(first_index, index_count)` per draw, indexed by [`SceneDraw::index`].
    pub ranges: [(u32, u32); SceneDraw::COUNT],
}

/// Orders `mesh` (the tessellation of `scene`) for drawing from the scene's camera.
///
/// Blending the transparent triangles back to front composites each surface over
/// what lies behind it (one sort per triangle, so the far side of a transparent box
/// is drawn before its near side). Intersecting transparent triangles can still come
/// out in the wrong order, as with any sort by centroid.
pub fn draw_order(scene: &Scene, mesh: &voxlight_scene::Mesh) -> DrawOrder {
    let eye = glam::Vec3::from(scene.camera.position);
    let transparent = |tri: &[u32]| {
        let object = mesh.vertices[tri[0] as usize].object as usize;
        scene
            .objects
            .get(object)
            .is_some_and(|o| o.material.alpha < 1.0)
    };
    let mut opaque = Vec::with_capacity(mesh.indices.len());
    let mut sorted: Vec<(f32, [u32; 3])> = Vec::new();
    for tri in mesh.indices.chunks_exact(3) {
        if transparent(tri) {
            let c = tri
                .iter()
                .map(|&i| glam::Vec3::from(mesh.vertices[i as usize].position))
                .sum::<glam::Vec3>()
                / 3.0;
            sorted.push(((c - eye).length_squared(), [tri[0], tri[1], tri[2]]));
        } else {
            opaque.extend_from_slice(tri);
        }
    }
    // stable: equal distances keep mesh order
    sorted.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (n_all, n_opaque) = (mesh.indices.len() as u32, opaque.len() as u32);
    let mut indices = opaque;
    indices.extend(sorted.iter().flat_map(|t| t.1));
    DrawOrder {
        indices,
        ranges: [(0, n_all), (0, n_opaque), (n_opaque, n_all - n_opaque)],
    }
}

/// Draws one part of the scene mesh (`vertices`, `indices`, `draw` slots) in `pass`,
/// with whatever pipeline and bind groups are set.
pub fn draw_scene(
    pass: &mut voxlight_graph::wgpu::RenderPass<'_>,
    res: &voxlight_graph::ResourceAccess<'_>,
    which: SceneDraw,
) -> Result<(), voxlight_graph::GraphError> {
    use crate::slots::{DRAW, INDICES, VERTICES};
    pass.set_vertex_buffer(0, res.buffer(VERTICES)?.slice(..));
    pass.set_index_buffer(
        res.buffer(INDICES)?.slice(..),
        voxlight_graph::wgpu::IndexFormat::Uint32,
    );
    let stride = std::mem::size_of::<voxlight_graph::wgpu::util::DrawIndexedIndirectArgs>();
    pass.draw_indexed_indirect(res.buffer(DRAW)?, (which.index() * stride) as u64);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxlight_scene::{Object, Shape, Transform};

    #[test]
    fn gpu_lights_point_at_their_own_knots_and_evaluate_the_scene_curve() {
        use voxlight_scene::{Falloff, PointLight};
        let light = |falloff| PointLight {
            position: [0.0; 3],
            colour: [1.0; 3],
            intensity: 1.0,
            radius: 2.0,
            falloff,
        };
        let mut scene = Scene {
            lights: vec![
                light(Falloff::Curve(vec![1.0, 0.5, 0.0])),
                light(Falloff::Linear),
                light(Falloff::Curve(vec![0.2, 0.9])),
                light(Falloff::Smooth),
            ],
            objects: vec![Object::new(Shape::Box { size: [1.0; 3] })],
            ..Default::default()
        };
        scene.camera.position = [0.0, 0.0, 5.0];
        let gl = lights(&scene);
        let knots = falloff_knots(&scene);
        assert_eq!(knots, [1.0, 0.5, 0.0, 0.2, 0.9]);
        let f: Vec<[u32; 4]> = gl.iter().map(|l| l.falloff).collect();
        assert_eq!(
            f,
            [
                [FALLOFF_CURVE, 0, 3, 0],
                [FALLOFF_LINEAR, 0, 0, 0],
                [FALLOFF_CURVE, 3, 2, 0],
                [FALLOFF_SMOOTH, 0, 0, 0],
            ]
        );
        for (g, l) in gl.iter().zip(&scene.lights) {
            for i in 0..=24 {
                let d = i as f32 / 10.0;
                assert_eq!(
                    g.falloff_at(&knots, d),
                    l.falloff(d),
                    "{:?} at {d}",
                    l.falloff
                );
            }
        }
        // a sun has no falloff
        scene.sun = Some(voxlight_scene::Sun {
            direction: [0.0, -1.0, 0.0],
            colour: [1.0; 3],
            intensity: 1.0,
        });
        let sun = *lights(&scene).last().unwrap();
        assert_eq!(sun.falloff_at(&knots, 100.0), 1.0);
    }

    fn quad_at(z: f32, alpha: f32) -> Object {
        let mut o = Object::new(Shape::Quad { size: [1.0, 1.0] });
        o.transform = Transform {
            translation: [0.0, 0.0, z],
            ..Default::default()
        };
        o.material.alpha = alpha;
        o
    }

    #[test]
    fn clip_planes_stay_finite_for_an_object_far_away() {
        // the squared distance of an object 1e20 away is past f32's range
        let mut scene = Scene {
            objects: vec![quad_at(0.0, 1.0), quad_at(0.0, 1.0)],
            ..Default::default()
        };
        scene.objects[1].transform.translation = [1e20, 0.0, -50.0];
        scene.camera.position = [0.0, 2.0, 10.0];
        let (near, far) = clip_planes(&scene, 16.0 / 9.0);
        assert!(far.is_finite() && far > 1e20, "far {far}");
        let f = frame(&scene, 16.0 / 9.0, 0);
        let vp = glam::Mat4::from_cols_array_2d(&f.view_proj);
        // the near quad's centre lands inside the clip volume
        let c = vp * glam::Vec4::new(0.0, 0.0, 0.0, 1.0);
        let ndc = c.truncate() / c.w;
        assert!(
            ndc.abs().max_element() < 1.0 && ndc.z > 0.0,
            "near {near}, far {far}: the quad at the origin is at {ndc} in clip space"
        );
    }

    #[test]
    fn a_camera_far_from_the_scene_keeps_its_depths_apart() {
        // two quads 5000 apart seen from 1e6 away: with the near plane at 0.05 every
        // depth rounded to 1.0, the cleared depth, and the frame was empty
        let mut scene = Scene {
            objects: vec![quad_at(0.0, 1.0), quad_at(-5000.0, 1.0)],
            ..Default::default()
        };
        scene.camera.position = [0.0, 0.0, 1e6];
        scene.camera.target = [0.0, 0.0, 0.0];
        let (near, far) = clip_planes(&scene, 16.0 / 9.0);
        assert!(near > 1e5 && near < 1e6 - 5000.0, "near {near}, far {far}");
        let f = frame(&scene, 16.0 / 9.0, 0);
        let vp = glam::Mat4::from_cols_array_2d(&f.view_proj);
        let depth = |z: f32| {
            let c = vp * glam::Vec4::new(0.0, 0.0, z, 1.0);
            c.z / c.w
        };
        let (front, back) = (depth(0.0), depth(-5000.0));
        println!("near {near}, far {far}: depths {front} and {back}");
        assert!(front > 0.0 && front < back && back < 1.0, "{front} {back}");
        // a camera inside the scene keeps the 0.05 near plane
        scene.camera.position = [0.0, 0.0, -10.0];
        assert_eq!(clip_planes(&scene, 16.0 / 9.0).0, 0.05);
    }

    #[test]
    fn a_wide_view_keeps_geometry_beside_the_camera() {
        // a wall along the view, 3 to the camera's left, reaching to 1 in front of
        // it: at fov 120 and 16:9 its near end shows at the frame's left edge, 1 deep,
        // nearer than half the camera's distance to the scene (3.2)
        let mut wall = Object::new(Shape::Box {
            size: [0.1, 100.0, 100.0],
        });
        wall.transform.translation = [-3.0, 0.0, -46.0];
        let mut scene = Scene {
            objects: vec![wall],
            ..Default::default()
        };
        scene.camera.position = [0.0, 0.0, 5.0];
        scene.camera.target = [0.0, 0.0, 0.0];
        scene.camera.fov = 120.0;
        let aspect = 16.0 / 9.0;
        let f = frame(&scene, aspect, 0);
        let vp = glam::Mat4::from_cols_array_2d(&f.view_proj);
        let c = vp * glam::Vec4::new(-2.95, 0.0, 4.0, 1.0);
        let ndc = c.truncate() / c.w;
        let (near, _) = clip_planes(&scene, aspect);
        println!("near {near}: the wall's near end at {ndc}");
        assert!(
            ndc.x.abs() < 1.0 && ndc.z > 0.0 && ndc.z < 1.0,
            "near {near}: the wall's near end is clipped ({ndc})"
        );
    }

    #[test]
    fn draw_order_puts_opaque_first_and_transparent_back_to_front() {
        // camera on +z: the quad at z = 3 is nearest
        let mut scene = Scene {
            objects: vec![
                quad_at(3.0, 0.5),
                quad_at(0.0, 1.0),
                quad_at(-2.0, 0.3),
                quad_at(1.0, 1.0),
                quad_at(2.0, 0.9),
            ],
            ..Default::default()
        };
        scene.camera.position = [0.0, 0.0, 10.0];
        scene.camera.target = [0.0, 0.0, 0.0];
        let mesh = scene.mesh().unwrap();
        let order = draw_order(&scene, &mesh);
        let objects: Vec<u32> = order
            .indices
            .chunks_exact(3)
            .map(|t| mesh.vertices[t[0] as usize].object)
            .collect();
        // two triangles a quad: opaque 1, 3 in scene order, then 2, 4, 0 far to near
        assert_eq!(objects, [1, 1, 3, 3, 2, 2, 4, 4, 0, 0]);
        assert_eq!(order.ranges[SceneDraw::All.index()], (0, 30));
        assert_eq!(order.ranges[SceneDraw::Opaque.index()], (0, 12));
        assert_eq!(order.ranges[SceneDraw::Transparent.index()], (12, 18));
        // the same triangles, each once
        let mut a = order.indices.clone();
        let mut b = mesh.indices.clone();
        a.sort_unstable();
        b.sort_unstable();
        assert_eq!(a, b);
        // without transparency the index buffer is the mesh's own
        for o in &mut scene.objects {
            o.material.alpha = 1.0;
        }
        let order = draw_order(&scene, &mesh);
        assert_eq!(order.indices, mesh.indices);
        assert_eq!(order.ranges[SceneDraw::Transparent.index()], (30, 0));
    }
}
