//! A compiled graph: allocated resources, prepared nodes, ready to run frames.

use std::collections::HashMap;

use crate::declare::AnyDesc;
use crate::error::{GraphError, ParamError};
use crate::gpu::{Gpu, Scopes};
use crate::graph::{declare, usage_union, Plan};
use crate::node::{Access, Node, PassTimer, PrepareCtx, RecordCtx};
use crate::slot::{kind, Slot};
use crate::timing::{FrameTimings, NodeTiming, Timer};
use std::cell::Cell;

enum Resource {
    Texture {
        texture: wgpu::Texture,
        view: wgpu::TextureView,
    },
    Buffer(wgpu::Buffer),
}

/// The physical resources of a compiled graph, one per slot.
pub struct Resources {
    map: HashMap<&'static str, Resource>,
}

impl Resources {
    fn missing(slot: &str, kind: &'static str) -> GraphError {
        GraphError::NotAllocated {
            slot: slot.to_string(),
            kind,
        }
    }
    /// The texture in slot `name`.
    pub fn texture(&self, name: &str) -> Result<&wgpu::Texture, GraphError> {
        match self.map.get(name) {
            Some(Resource::Texture { texture, .. }) => Ok(texture),
            _ => Err(Self::missing(name, "texture")),
        }
    }
    /// A whole-texture view of slot `name`.
    pub fn view(&self, name: &str) -> Result<&wgpu::TextureView, GraphError> {
        match self.map.get(name) {
            Some(Resource::Texture { view, .. }) => Ok(view),
            _ => Err(Self::missing(name, "texture")),
        }
    }
    /// The buffer in slot `name`.
    pub fn buffer(&self, name: &str) -> Result<&wgpu::Buffer, GraphError> {
        match self.map.get(name) {
            Some(Resource::Buffer(b)) => Ok(b),
            _ => Err(Self::missing(name, "buffer")),
        }
    }
}

/// A texture's extent against the device's limits, as a typed error naming the
/// slot, its writer, the limit and its value (wgpu would only say the descriptor
/// is invalid).
fn check_limits(
    limits: &wgpu::Limits,
    slot: &str,
    node: &str,
    dimension: wgpu::TextureDimension,
    size: [u32; 3],
) -> Result<(), GraphError> {
    let checks: [(&str, u32, &str, u32); 3] = match dimension {
        wgpu::TextureDimension::D3 => [
            (
                "width",
                size[0],
                "max_texture_dimension_3d",
                limits.max_texture_dimension_3d,
            ),
            (
                "height",
                size[1],
                "max_texture_dimension_3d",
                limits.max_texture_dimension_3d,
            ),
            (
                "depth",
                size[2],
                "max_texture_dimension_3d",
                limits.max_texture_dimension_3d,
            ),
        ],
        wgpu::TextureDimension::D2 => [
            (
                "width",
                size[0],
                "max_texture_dimension_2d",
                limits.max_texture_dimension_2d,
            ),
            (
                "height",
                size[1],
                "max_texture_dimension_2d",
                limits.max_texture_dimension_2d,
            ),
            (
                "layer count",
                size[2],
                "max_texture_array_layers",
                limits.max_texture_array_layers,
            ),
        ],
        wgpu::TextureDimension::D1 => [
            (
                "width",
                size[0],
                "max_texture_dimension_1d",
                limits.max_texture_dimension_1d,
            ),
            ("height", size[1], "max_texture_dimension_1d", 1),
            ("depth", size[2], "max_texture_dimension_1d", 1),
        ],
    };
    match checks.iter().find(|c| c.1 > c.3) {
        Some((what, v, limit, max)) => Err(GraphError::BadSize {
            slot: slot.to_string(),
            node: node.to_string(),
            why: format!("its {what} {v} is more than this device's {limit} ({max})"),
        }),
        None => Ok(()),
    }
}

/// The size a buffer slot is allocated at: its declared size, at least 16 bytes,
/// rounded up to a multiple of 4, and no more than the device allows.
fn buffer_size(
    limits: &wgpu::Limits,
    slot: &str,
    node: &str,
    declared: u64,
) -> Result<u64, GraphError> {
    let bad = |why: String| GraphError::BadSize {
        slot: slot.to_string(),
        node: node.to_string(),
        why,
    };
    let size = declared
        .max(16)
        .checked_next_multiple_of(4)
        .ok_or_else(|| bad(format!("its size {declared} bytes overflows")))?;
    if size > limits.max_buffer_size {
        return Err(bad(format!(
            "its size {declared} bytes is more than this device's max_buffer_size ({})",
            limits.max_buffer_size
        )));
    }
    Ok(size)
}

/// A graph ready to run: nodes in order, resources allocated, pipelines built.
pub struct CompiledGraph {
    plan: Plan,
    /// Kept nodes, in execution order.
    nodes: Vec<Box<dyn Node>>,
    resources: Resources,
    timer: Option<Timer>,
    /// Nodes to prepare again before the next frame (by index into `nodes`): their
    /// parameters changed since their last prepare, or it failed
    /// before the next frame.
    stale: Vec<bool>,
    /// A node left declaring other resources than were allocated for it (a
    /// refused `set_param` whose old value could not be set back): no more frames.
    broken: Option<String>,
}

impl CompiledGraph {
    pub(crate) fn new(gpu: &Gpu, plan: Plan, all: Vec<Box<dyn Node>>) -> Result<Self, GraphError> {
        // Phase: keep only the nodes that run, in order.
        let mut slots: Vec<Option<Box<dyn Node>>> = all.into_iter().map(Some).collect();
        let nodes: Vec<Box<dyn Node>> = plan
            .order
            .iter()
            .map(|&i| slots[i].take().expect("each index once"))
            .collect();

        // Phase: allocate one resource per slot the kept nodes write, catching
        // limits violations (a texture or buffer too large) and running out
        // of memory as typed errors.
        let limits = gpu.device.limits();
        let mut map = HashMap::new();
        for &i in &plan.order {
            for w in &plan.decls[i].writes {
                let (tu, bu) = usage_union(&plan, w.slot);
                let node = &plan.labels[i];
                // each resource in scopes of its own, so a refusal names its slot
                let scope = Scopes::push(&gpu.device);
                let res = match &w.desc {
                    AnyDesc::Texture(d) => {
                        let s = plan.sizes[w.slot];
                        check_limits(&limits, w.slot, node, d.dimension, s)?;
                        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
                            label: Some(w.slot),
                            size: wgpu::Extent3d {
                                width: s[0],
                                height: s[1],
                                depth_or_array_layers: s[2],
                            },
                            mip_level_count: plan.mips[w.slot],
                            sample_count: 1,
                            dimension: d.dimension,
                            format: d.format,
                            usage: tu.unwrap_or(d.usage) | wgpu::TextureUsages::COPY_SRC,
                            view_formats: &[],
                        });
                        let view = texture.create_view(&Default::default());
                        Resource::Texture { texture, view }
                    }
                    AnyDesc::Buffer(d) => {
                        let size = buffer_size(&limits, w.slot, node, d.size)?;
                        Resource::Buffer(gpu.device.create_buffer(&wgpu::BufferDescriptor {
                            label: Some(w.slot),
                            size,
                            usage: bu.unwrap_or(d.usage) | wgpu::BufferUsages::COPY_SRC,
                            mapped_at_creation: false,
                        }))
                    }
                };
                if let Some(e) = scope.pop() {
                    return Err(GraphError::Allocation {
                        what: w.slot.to_string(),
                        node: node.clone(),
                        message: e.to_string(),
                    });
                }
                map.insert(w.slot, res);
            }
        }
        // the timestamp queries and their buffers
        let scope = Scopes::push(&gpu.device);
        let timer = gpu
            .timestamps
            .then(|| Timer::new(&gpu.device, &gpu.queue, nodes.len()));
        if let Some(e) = scope.pop() {
            return Err(GraphError::Allocation {
                what: "the timestamp queries".to_string(),
                node: "(the graph's own)".to_string(),
                message: e.to_string(),
            });
        }
        let resources = Resources { map };

        let mut g = CompiledGraph {
            stale: vec![true; nodes.len()],
            broken: None,
            timer,
            plan,
            nodes,
            resources,
        };
        // Phase: prepare nodes, catching wgpu errors as typed errors.
        for k in 0..g.nodes.len() {
            g.prepare(gpu, k)?;
        }
        Ok(g)
    }

    /// Prepares node `k` (again), catching wgpu errors as typed errors.
    fn prepare(&mut self, gpu: &Gpu, k: usize) -> Result<(), GraphError> {
        let decl = &self.plan.decls[self.plan.order[k]];
        let node = &mut self.nodes[k];
        let label = node.label().to_string();
        // until it succeeds the node stays stale: a failed prepare may have
        // replaced part of what it had built
        self.stale[k] = true;
        let guard = Scopes::push(&gpu.device);
        let res = node.prepare(&PrepareCtx {
            device: &gpu.device,
            queue: &gpu.queue,
            res: Access::new(&label, decl, &self.resources),
        });
        let scope = guard.pop();
        res?;
        if let Some(e) = scope {
            return Err(GraphError::Pipeline {
                node: label,
                message: e.to_string(),
            });
        }
        self.stale[k] = false;
        Ok(())
    }

    /// The plan this graph was compiled from.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Labels of the nodes that run, in order.
    pub fn order(&self) -> Vec<String> {
        self.nodes.iter().map(|n| n.label().to_string()).collect()
    }

    /// Records, submits and waits for one frame; returns its timings. Nodes whose
    /// parameters changed since they were prepared are prepared again first; if
    /// that fails, the error comes back and the next frame tries again (set the
    /// parameter back to recover). After a refused [`CompiledGraph::set_param`] whose
    /// old value could not be set back, every frame is an error: compile the graph
    /// again.
    pub fn run(&mut self, gpu: &Gpu) -> Result<FrameTimings, GraphError> {
        if let Some(node) = &self.broken {
            return Err(GraphError::Frame {
                node: Some(node.clone()),
                message: "a parameter change was refused and could not be undone, so the \
                          node no longer matches its resources; compile the graph again"
                    .to_string(),
            });
        }
        for k in 0..self.nodes.len() {
            if self.stale[k] {
                self.prepare(gpu, k)?;
            }
        }
        // one command buffer per node, finished in scopes of its own, so an error in
        // a node's commands names the node; all of them go in one submit
        let mut buffers = Vec::with_capacity(self.nodes.len() + 1);
        let mut passes = Vec::with_capacity(self.nodes.len());
        for (k, node) in self.nodes.iter_mut().enumerate() {
            let decl = &self.plan.decls[self.plan.order[k]];
            let label = node.label().to_string();
            let guard = Scopes::push(&gpu.device);
            let mut encoder = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some(&label),
                });
            let mut ctx = RecordCtx {
                device: &gpu.device,
                queue: &gpu.queue,
                encoder: &mut encoder,
                res: Access::new(&label, decl, &self.resources),
                timer: self.timer.as_ref().map(|t| PassTimer {
                    query_set: &t.query_set,
                    begin: 2 * k as u32,
                    passes: Cell::new(0),
                }),
            };
            let recorded = node.record(&mut ctx);
            passes.push(ctx.timer.map_or(0, |t| t.passes.get()));
            buffers.push(encoder.finish());
            let scope = guard.pop();
            recorded?;
            if let Some(e) = scope {
                return Err(GraphError::Frame {
                    node: Some(label),
                    message: e.to_string(),
                });
            }
        }
        let guard = Scopes::push(&gpu.device);
        if let Some(t) = &self.timer {
            let mut encoder = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("timestamp resolve"),
                });
            encoder.resolve_query_set(&t.query_set, 0..t.count, &t.resolve, 0);
            buffers.push(encoder.finish());
        }
        let start = std::time::Instant::now();
        gpu.queue.submit(buffers);
        gpu.wait()?;
        let wall_ms = start.elapsed().as_secs_f64() * 1e3;
        if let Some(e) = guard.pop() {
            return Err(GraphError::Frame {
                node: None,
                message: e.to_string(),
            });
        }
        let labels = self.order();
        let (nodes, gpu_ms) = match &self.timer {
            Some(t) => {
                let bytes = gpu.read_buffer(&t.resolve)?;
                t.decode(&bytes, &labels, &passes)
            }
            None => (
                labels
                    .into_iter()
                    .map(|label| NodeTiming {
                        label,
                        gpu_ms: None,
                    })
                    .collect(),
                None,
            ),
        };
        Ok(FrameTimings {
            nodes,
            gpu_ms,
            wall_ms,
        })
    }

    /// The texture in `slot` (any slot of a node that ran).
    pub fn texture(&self, slot: Slot<kind::Texture>) -> Result<&wgpu::Texture, GraphError> {
        self.resources.texture(slot.name())
    }

    /// The buffer in `slot`.
    pub fn buffer(&self, slot: Slot<kind::Buffer>) -> Result<&wgpu::Buffer, GraphError> {
        self.resources.buffer(slot.name())
    }

    /// Reads back one mip of a texture slot, rows tightly packed.
    pub fn read_texture(
        &self,
        gpu: &Gpu,
        slot: Slot<kind::Texture>,
        mip: u32,
    ) -> Result<Vec<u8>, GraphError> {
        Ok(gpu.read_texture(self.texture(slot)?, mip)?)
    }

    /// Sets a parameter between frames. A parameter that would change the node's
    /// declaration (a size, say, or the mips it reads, so another allocation) is
    /// refused, and the node gets its old value back: set it before compiling. (Where
    /// the old value cannot be set back, the error says so and the graph runs no more
    /// frames.) So is a
    /// key of a node culled at compile time, which does not run. A node whose parameters changed is prepared again before
    /// the next frame, so a parameter its pipelines or draw lists were built from
    /// takes effect too.
    pub fn set_param(&mut self, dotted: &str, value: &str) -> Result<(), ParamError> {
        let (label, key) = dotted.split_once('.').unwrap_or((dotted, ""));
        let find = |nodes: &[Box<dyn Node>]| nodes.iter().position(|n| n.label() == label);
        // a parameter's value as JSON text, which set_param parses back to the same
        // value (a string parameter `"16"` stays a string)
        let value_of = |n: &dyn Node| n.params().get(key).map(|v| v.to_string());
        let before = find(&self.nodes).map(|i| {
            let n = self.nodes[i].as_ref();
            (declare(n), value_of(n))
        });
        if before.is_none() && self.plan.culled.iter().any(|c| c == label) {
            return Err(ParamError::InvalidValue {
                key: dotted.to_string(),
                value: value.to_string(),
                reason: format!(
                    "node `{label}` was culled when the graph was compiled (nothing it \
                     writes is read) and does not run; set it before compiling"
                ),
            });
        }
        crate::graph::set_param(&mut self.nodes, dotted, value)?;
        let (Some(i), Some((decl, old))) = (find(&self.nodes), before) else {
            return Ok(());
        };
        if decl != declare(self.nodes[i].as_ref()) {
            let restored = old.is_some_and(|old| self.nodes[i].set_param(key, &old).is_ok())
                && decl == declare(self.nodes[i].as_ref());
            let mut reason =
                "changes what the node reads or writes (a size, a format, the mips it \
                              samples); set it before the graph is compiled"
                    .to_string();
            if !restored {
                // the node no longer matches what was allocated for it: it must not run
                self.broken = Some(label.to_string());
                reason += "; the old value could not be set back, so this graph no longer \
                           runs: compile it again";
            }
            return Err(ParamError::InvalidValue {
                key: dotted.to_string(),
                value: value.to_string(),
                reason,
            });
        }
        // a changed node is prepared again before the next frame (`run`)
        if value_of(self.nodes[i].as_ref()) != old {
            self.stale[i] = true;
        }
        Ok(())
    }

    /// Parameters of every running node.
    pub fn params(&self) -> serde_json::Value {
        crate::graph::params(&self.nodes)
    }

    /// The graph in Graphviz DOT.
    pub fn dot(&self) -> String {
        crate::dot::to_dot(&self.plan)
    }
}
