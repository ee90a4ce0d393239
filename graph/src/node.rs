//! The node trait: what a technique implements to take part in a frame.

use crate::compiled::Resources;
use crate::declare::{Declaration, Declare};
use crate::error::{GraphError, ParamError};
use crate::slot::{kind, Slot};

/// One pass (or a few tightly coupled passes) of the frame.
///
/// The life of a node: [`declare`](Node::declare) (pure, may run many times),
/// [`prepare`](Node::prepare) after the graph allocated its resources, and again
/// before the next frame whenever [`CompiledGraph::set_param`](crate::CompiledGraph::set_param)
/// changed one of the node's parameters (so it must rebuild whatever it made from
/// them, not add to it), then [`record`](Node::record) once per frame.
pub trait Node: Send {
    /// Unique label within a graph, e.g. `"voxelize"`. Also the prefix of its
    /// parameters: `--set voxelize.width=320`, so [`crate::Graph::add`] refuses one
    /// that is empty or holds a `.`, `=`, `,` or white space.
    fn label(&self) -> &str;

    /// Which technique this node implements (shown in DOT output and reports),
    /// e.g. `"raymarched gather"`. Defaults to the label.
    fn technique(&self) -> &str {
        self.label()
    }

    /// Declare reads and writes. Must not touch the GPU, and must depend only on
    /// the node's parameters.
    fn declare(&self, d: &mut Declare);

    /// Create pipelines and bind groups; the declared resources exist now.
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError>;

    /// Record this frame's commands.
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError>;

    /// The node's parameters as serde data (an object), for reports and `--set`.
    fn params(&self) -> serde_json::Value {
        serde_json::Value::Object(Default::default())
    }

    /// Sets one parameter by its key within this node (without the label prefix).
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        let _ = value;
        Err(ParamError::UnknownKey {
            key: format!("{}.{}", self.label(), key),
            valid: Vec::new(),
        })
    }
}

/// Looks up declared resources on behalf of one node.
pub struct Access<'a> {
    node: &'a str,
    decl: &'a Declaration,
    resources: &'a Resources,
}

impl<'a> Access<'a> {
    pub(crate) fn new(node: &'a str, decl: &'a Declaration, resources: &'a Resources) -> Self {
        Access {
            node,
            decl,
            resources,
        }
    }

    /// The label of the node this access is for (to name it in an error).
    pub fn node(&self) -> &'a str {
        self.node
    }

    fn check(&self, slot: &'static str) -> Result<(), GraphError> {
        if self.decl.touches(slot) {
            Ok(())
        } else {
            Err(GraphError::UndeclaredAccess {
                node: self.node.to_string(),
                slot: slot.to_string(),
            })
        }
    }

    /// The texture in `slot`.
    pub fn texture(&self, slot: Slot<kind::Texture>) -> Result<&'a wgpu::Texture, GraphError> {
        self.check(slot.name())?;
        self.resources.texture(slot.name())
    }

    /// A view of the whole texture in `slot`.
    pub fn view(&self, slot: Slot<kind::Texture>) -> Result<&'a wgpu::TextureView, GraphError> {
        self.check(slot.name())?;
        self.resources.view(slot.name())
    }

    /// The buffer in `slot`.
    pub fn buffer(&self, slot: Slot<kind::Buffer>) -> Result<&'a wgpu::Buffer, GraphError> {
        self.check(slot.name())?;
        self.resources.buffer(slot.name())
    }
}

/// What [`Node::prepare`] gets.
pub struct PrepareCtx<'a> {
    /// Device.
    pub device: &'a wgpu::Device,
    /// Queue, for uploading static data.
    pub queue: &'a wgpu::Queue,
    /// The node's declared resources.
    pub res: Access<'a>,
}

/// What [`Node::record`] gets.
pub struct RecordCtx<'a> {
    /// Device.
    pub device: &'a wgpu::Device,
    /// Queue, for per-frame uniform uploads (they land before this frame's commands).
    pub queue: &'a wgpu::Queue,
    /// The node's own command encoder for this frame (one per node, so an error in
    /// its commands names it; all go in one submit).
    pub encoder: &'a mut wgpu::CommandEncoder,
    /// The node's declared resources.
    pub res: Access<'a>,
    pub(crate) timer: Option<PassTimer<'a>>,
}

/// Timestamp slots of one node: its first pass writes `begin`, every pass `end`.
pub(crate) struct PassTimer<'a> {
    pub query_set: &'a wgpu::QuerySet,
    pub begin: u32,
    pub passes: std::cell::Cell<u32>,
}

impl<'a> PassTimer<'a> {
    fn next(&self) -> (Option<u32>, Option<u32>) {
        let n = self.passes.get();
        self.passes.set(n + 1);
        ((n == 0).then_some(self.begin), Some(self.begin + 1))
    }
}

impl<'a> RecordCtx<'a> {
    /// Timestamp writes for a compute pass: pass it as the descriptor's
    /// `timestamp_writes` so the node's GPU time is measured.
    pub fn compute_timestamps(&self) -> Option<wgpu::ComputePassTimestampWrites<'a>> {
        let t = self.timer.as_ref()?;
        let (b, e) = t.next();
        Some(wgpu::ComputePassTimestampWrites {
            query_set: t.query_set,
            beginning_of_pass_write_index: b,
            end_of_pass_write_index: e,
        })
    }
    /// Timestamp writes for a render pass (see [`RecordCtx::compute_timestamps`]).
    pub fn render_timestamps(&self) -> Option<wgpu::RenderPassTimestampWrites<'a>> {
        let t = self.timer.as_ref()?;
        let (b, e) = t.next();
        Some(wgpu::RenderPassTimestampWrites {
            query_set: t.query_set,
            beginning_of_pass_write_index: b,
            end_of_pass_write_index: e,
        })
    }
}

/// Creates a shader module, checking the WGSL with naga first so a bad shader is a
/// typed error naming the node (with naga's annotated message) rather than an
/// uncaptured wgpu error. The device validates the module again, against its own
/// features, inside the error scopes of `prepare`.
pub fn create_shader(
    device: &wgpu::Device,
    node: &str,
    label: &str,
    source: &str,
) -> Result<wgpu::ShaderModule, GraphError> {
    naga_check(node, label, source)?;
    Ok(device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    }))
}

pub(crate) fn naga_check(node: &str, label: &str, source: &str) -> Result<(), GraphError> {
    // wgpu would panic (uncaptured error) on a bad shader; parse first so the
    // failure is a typed error with naga's annotated message.
    use wgpu::naga::valid::{Capabilities, ValidationFlags, Validator};
    let fail = |message: String| GraphError::Pipeline {
        node: node.to_string(),
        message: format!("shader {label}: {message}"),
    };
    let module =
        wgpu::naga::front::wgsl::parse_str(source).map_err(|e| fail(e.emit_to_string(source)))?;
    // naga's default capabilities, which every WebGPU device has: a shader that
    // needs more (f64, push constants, ...) would run on some adapters only
    Validator::new(ValidationFlags::all(), Capabilities::default())
        .validate(&module)
        .map_err(|e| fail(e.emit_to_string(source)))?;
    Ok(())
}
