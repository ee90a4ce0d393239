//! voxlight's render graph: typed slots, nodes, and a compiler that turns a set of
//! nodes into an ordered, culled, allocated frame.
//!
//! Data moves between nodes only through [`Slot`]s. A node *declares* which slots it
//! reads and writes (pure, no GPU calls); the graph derives every edge from a
//! writer -> reader pair, so declarations are also the only thing that orders nodes.
//! [`Graph::compile`] reads as a list of phases, in the manner of Granite's `bake()`:
//!
//! 1. **declare** every node and index writers by slot (duplicate writers are errors);
//! 2. **validate** every node, culled or not: every read has a producer and kinds agree;
//! 3. **order** all nodes with petgraph's topological sort (a cycle is an error wherever
//!    it is);
//! 4. **cull**: walk back from the requested outputs and drop every node that feeds none;
//! 5. **size**: resolve relative texture sizes (a bad reference is an error);
//! 6. **allocate** one GPU resource per slot, with the union of the usages declared;
//! 7. **prepare** each node (pipelines, bind groups).
//!
//! Phases 1-5 are [`Graph::plan`] (pure, no GPU); [`Graph::compile`] adds 6 and 7.
//!
//! The result, [`CompiledGraph`], runs a frame and returns per-node GPU timestamps.
//! Nothing in this crate knows about lighting. [`Graph::replace`] swaps a node for
//! another that writes the slots others read; [`Gpu`] opens a headless device;
//! every failure is a [`GraphError`] naming the node and slot.
//!
//! A node of one's own: it declares what it writes, builds nothing in `prepare`,
//! and clears its texture each frame. Each pass hands the graph its timestamp writes
//! (`ctx.render_timestamps()` or `ctx.compute_timestamps()`), or the node's time is
//! charged to the next node that passes them (to none, before the first).
//!
//! ```
//! use voxlight_graph::{
//!     wgpu, Declare, Gpu, Graph, GraphError, Node, PrepareCtx, RecordCtx, Slot, TextureDesc,
//!     TextureSlot,
//! };
//!
//! const MASK: TextureSlot = Slot::new("mask");
//!
//! struct Clear;
//!
//! impl Node for Clear {
//!     fn label(&self) -> &str {
//!         "clear"
//!     }
//!     fn declare(&self, d: &mut Declare) {
//!         use wgpu::TextureUsages as T;
//!         d.write(MASK, TextureDesc::d2(64, 64, wgpu::TextureFormat::Rgba8Unorm, T::RENDER_ATTACHMENT));
//!     }
//!     fn prepare(&mut self, _: &PrepareCtx) -> Result<(), GraphError> {
//!         Ok(())
//!     }
//!     fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
//!         let view = ctx.res.view(MASK)?;
//!         let timestamp_writes = ctx.render_timestamps();
//!         ctx.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
//!             label: Some("clear"),
//!             color_attachments: &[Some(wgpu::RenderPassColorAttachment {
//!                 view,
//!                 depth_slice: None,
//!                 resolve_target: None,
//!                 ops: wgpu::Operations {
//!                     load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
//!                     store: wgpu::StoreOp::Store,
//!                 },
//!             })],
//!             depth_stencil_attachment: None,
//!             timestamp_writes,
//!             occlusion_query_set: None,
//!             multiview_mask: None,
//!         });
//!         Ok(())
//!     }
//! }
//!
//! let gpu = Gpu::new()?;
//! let mut g = Graph::new();
//! g.add(Clear)?;
//! let mut frame = g.compile(&gpu, &[MASK.name()])?;
//! let timings = frame.run(&gpu)?;
//! let pixels = frame.read_texture(&gpu, MASK, 0)?;
//! assert_eq!(pixels, vec![255u8; 64 * 64 * 4]);
//! println!("clear took {:?} ms", timings.nodes[0].gpu_ms);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod compiled;
mod declare;
mod dot;
mod error;
mod gpu;
mod graph;
pub mod layout;
mod node;
pub mod params;
mod slot;
pub mod texel;
mod timing;

pub use compiled::{CompiledGraph, Resources};
pub use declare::{AnyDesc, AnyUsage, Declaration, Declare, ReadAccess, TextureNeeds, Write};
pub use error::{GraphError, ParamError};
pub use gpu::{Gpu, GpuError};
pub use graph::{Edge, Graph, Plan};
pub use node::{create_shader, Access as ResourceAccess, Node, PrepareCtx, RecordCtx};
pub use slot::{kind, BufferDesc, BufferSlot, Size, Slot, SlotKind, TextureDesc, TextureSlot};
pub use timing::{FrameTimings, NodeTiming};

/// Re-exported so node crates and users agree on one wgpu.
pub use wgpu;

/// Parses and validates WGSL with naga on the CPU; the error is naga's annotated report.
/// Every crate's shader test calls this on its assembled shaders.
pub fn validate_wgsl(label: &str, source: &str) -> Result<(), String> {
    node::naga_check("validate", label, source).map_err(|e| e.to_string())
}
