//! GPU layouts shared by all nodes; they mirror `shaders/common.wgsl`.

use bytemuck::{Pod, Zeroable};
use voxlight_scene::Scene;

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
    /// Point: position and radius; sun: unit direction toward the sun, 0.
    pub position_radius: [f32; 4],
    /// Colour * intensity, and kind (0 point, 1 sun).
    pub radiance_kind: [f32; 4],
}

/// An object's material (storage `ObjectData`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ObjectGpu {
    /// Albedo, alpha.
    pub albedo_alpha: [f32; 4],
    /// Emissive, specular.
    pub emissive_specular: [f32; 4],
    /// Voxel thickness (x).
    pub thickness: [f32; 4],
}

/// The scene's lights in GPU form: point lights, then the sun if any.
pub fn lights(scene: &Scene) -> Vec<LightGpu> {
    let mut out: Vec<LightGpu> = scene
        .lights
        .iter()
        .map(|l| {
            let p = l.position;
            let c = l.colour.map(|c| c * l.intensity);
            LightGpu {
                position_radius: [p[0], p[1], p[2], l.radius],
                radiance_kind: [c[0], c[1], c[2], 0.0],
            }
        })
        .collect();
    if let Some(sun) = &scene.sun {
        let toward = -sun.direction_normalized();
        let c = sun.colour.map(|c| c * sun.intensity);
        out.push(LightGpu {
            position_radius: [toward.x, toward.y, toward.z, 0.0],
            radiance_kind: [c[0], c[1], c[2], 1.0],
        });
    }
    out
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
                    0.0,
                    0.0,
                    0.0,
                ],
            }
        })
        .collect()
}

/// Frame constants for a camera rendering at `aspect` (width / height).
pub fn frame(scene: &Scene, aspect: f32, light_count: u32) -> FrameGpu {
    let (near, far) = clip_planes(scene);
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

/// Near and far planes that enclose the scene as seen from the camera.
pub fn clip_planes(scene: &Scene) -> (f32, f32) {
    let b = scene.bounds();
    let cam = glam::Vec3::from(scene.camera.position);
    let far = if b.is_empty() {
        100.0
    } else {
        (b.center() - cam).length() + b.extent().length()
    };
    (0.05, far.max(1.0) * 1.5)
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

/// Draws the whole scene mesh (`vertices`, `indices`, `draw` slots) in `pass`, with
/// whatever pipeline and bind groups are set.
pub fn draw_scene(
    pass: &mut voxlight_graph::wgpu::RenderPass<'_>,
    res: &voxlight_graph::ResourceAccess<'_>,
) -> Result<(), voxlight_graph::GraphError> {
    use crate::slots::{DRAW, INDICES, VERTICES};
    pass.set_vertex_buffer(0, res.buffer(VERTICES)?.slice(..));
    pass.set_index_buffer(
        res.buffer(INDICES)?.slice(..),
        voxlight_graph::wgpu::IndexFormat::Uint32,
    );
    pass.draw_indexed_indirect(res.buffer(DRAW)?, 0);
    Ok(())
}
