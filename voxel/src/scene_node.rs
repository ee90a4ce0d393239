//! The `scene` node: uploads the tessellated scene (opaque triangles first, then the
//! transparent ones back to front: [`gpu::draw_order`]), materials, lights and camera.

use voxlight_graph::wgpu::{self, util::DrawIndexedIndirectArgs};
use voxlight_graph::{BufferDesc, Declare, GraphError, Node, PrepareCtx, RecordCtx};
use voxlight_scene::{Scene, SceneError};

use crate::gpu::{self, FrameGpu, LightGpu, ObjectGpu, SceneDraw};
use crate::slots::{DRAW, FALLOFF, FRAME, INDICES, LIGHTS, OBJECTS, VERTICES};

/// Writes the scene's GPU buffers once, at prepare time.
pub struct SceneNode {
    vertices: Vec<u8>,
    indices: Vec<u32>,
    /// `(first_index, index_count)` of each [`SceneDraw`].
    ranges: [(u32, u32); SceneDraw::COUNT],
    objects: Vec<ObjectGpu>,
    lights: Vec<LightGpu>,
    /// The falloff curves' knots ([`gpu::falloff_knots`]).
    knots: Vec<f32>,
    frame: FrameGpu,
}

impl SceneNode {
    /// Tessellates `scene` for a view of `aspect` = width / height.
    pub fn new(scene: &Scene, aspect: f32) -> Result<Self, SceneError> {
        let mesh = scene.mesh()?;
        let lights = gpu::lights(scene);
        let order = gpu::draw_order(scene, &mesh);
        Ok(SceneNode {
            vertices: bytemuck::cast_slice(&mesh.vertices).to_vec(),
            indices: order.indices,
            ranges: order.ranges,
            objects: gpu::objects(scene),
            frame: gpu::frame(scene, aspect, lights.len() as u32),
            lights,
            knots: gpu::falloff_knots(scene),
        })
    }

    /// Number of lights uploaded (points and sun).
    pub fn light_count(&self) -> usize {
        self.lights.len()
    }
}

fn bytes_of_at_least_one<T: bytemuck::Pod + bytemuck::Zeroable>(v: &[T]) -> Vec<u8> {
    if v.is_empty() {
        bytemuck::bytes_of(&T::zeroed()).to_vec()
    } else {
        bytemuck::cast_slice(v).to_vec()
    }
}

impl Node for SceneNode {
    fn label(&self) -> &str {
        "scene"
    }
    fn technique(&self) -> &str {
        "scene upload"
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::BufferUsages as U;
        let sz = |n: usize| (n as u64).max(16);
        d.write(
            VERTICES,
            BufferDesc {
                size: sz(self.vertices.len()),
                usage: U::VERTEX | U::COPY_DST,
            },
        );
        d.write(
            INDICES,
            BufferDesc {
                size: sz(self.indices.len() * 4),
                usage: U::INDEX | U::COPY_DST,
            },
        );
        d.write(
            OBJECTS,
            BufferDesc {
                size: sz(bytes_of_at_least_one(&self.objects).len()),
                usage: U::STORAGE | U::COPY_DST,
            },
        );
        d.write(
            LIGHTS,
            BufferDesc {
                size: sz(bytes_of_at_least_one(&self.lights).len()),
                usage: U::STORAGE | U::COPY_DST,
            },
        );
        d.write(
            FALLOFF,
            BufferDesc {
                size: sz(bytes_of_at_least_one(&self.knots).len()),
                usage: U::STORAGE | U::COPY_DST,
            },
        );
        d.write(
            FRAME,
            BufferDesc {
                size: std::mem::size_of::<FrameGpu>() as u64,
                usage: U::UNIFORM | U::COPY_DST,
            },
        );
        d.write(
            DRAW,
            BufferDesc {
                size: (SceneDraw::COUNT * std::mem::size_of::<DrawIndexedIndirectArgs>()) as u64,
                usage: U::INDIRECT | U::COPY_DST,
            },
        );
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let q = ctx.queue;
        q.write_buffer(ctx.res.buffer(VERTICES)?, 0, &self.vertices);
        q.write_buffer(
            ctx.res.buffer(INDICES)?,
            0,
            bytemuck::cast_slice(&self.indices),
        );
        q.write_buffer(
            ctx.res.buffer(OBJECTS)?,
            0,
            &bytes_of_at_least_one(&self.objects),
        );
        q.write_buffer(
            ctx.res.buffer(LIGHTS)?,
            0,
            &bytes_of_at_least_one(&self.lights),
        );
        q.write_buffer(
            ctx.res.buffer(FALLOFF)?,
            0,
            &bytes_of_at_least_one(&self.knots),
        );
        q.write_buffer(ctx.res.buffer(FRAME)?, 0, bytemuck::bytes_of(&self.frame));
        let args: Vec<u8> = self
            .ranges
            .iter()
            .flat_map(|&(first_index, index_count)| {
                DrawIndexedIndirectArgs {
                    index_count,
                    instance_count: 1,
                    first_index,
                    base_vertex: 0,
                    first_instance: 0,
                }
                .as_bytes()
                .to_vec()
            })
            .collect();
        q.write_buffer(ctx.res.buffer(DRAW)?, 0, &args);
        Ok(())
    }
    fn record(&mut self, _ctx: &mut RecordCtx) -> Result<(), GraphError> {
        Ok(())
    }
}
