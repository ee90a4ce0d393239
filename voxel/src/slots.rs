//! Slots produced by the scene and voxelize nodes.

use voxlight_graph::{BufferSlot, Slot, TextureSlot};

/// Scene vertices (`voxlight_scene::Vertex`: position, normal, object index).
pub const VERTICES: BufferSlot = Slot::new("vertices");
/// Triangle indices (u32).
pub const INDICES: BufferSlot = Slot::new("indices");
/// Per-object material data (`gpu::ObjectGpu`).
pub const OBJECTS: BufferSlot = Slot::new("objects");
/// Point lights and the sun (`gpu::LightGpu`).
pub const LIGHTS: BufferSlot = Slot::new("lights");
/// The knots of the lights' falloff curves (f32; `gpu::falloff_knots`), at least
/// one zero when no light has a curve.
pub const FALLOFF: BufferSlot = Slot::new("falloff");
/// Indexed indirect draw arguments: the whole scene mesh, its opaque part and its
/// transparent part (`gpu::SceneDraw`).
pub const DRAW: BufferSlot = Slot::new("draw");
/// Camera and frame constants (`gpu::FrameGpu`, uniform).
pub const FRAME: BufferSlot = Slot::new("frame");
/// World-space placement of the volume (`gpu::VolumeGpu`, uniform).
pub const PLACEMENT: BufferSlot = Slot::new("placement");
/// 4 RGBA16F layers = 16 coverage slices at the voxelization resolution.
pub const COVERAGE_MRT: TextureSlot = Slot::new("coverage_mrt");
