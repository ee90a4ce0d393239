//! Building a graph and compiling it into a [`Plan`] (pure) and a [`CompiledGraph`] (GPU).

use std::collections::{BTreeSet, HashMap};

use petgraph::graph::{DiGraph, NodeIndex};

use crate::compiled::CompiledGraph;
use crate::declare::{AnyDesc, AnyUsage, Declaration, Declare};
use crate::error::{GraphError, ParamError};
use crate::gpu::Gpu;
use crate::node::Node;
use crate::slot::{Size, TextureDesc};

/// An uncompiled set of nodes.
#[derive(Default)]
pub struct Graph {
    nodes: Vec<Box<dyn Node>>,
}

/// An edge of the compiled graph: `from` writes `slot`, `to` reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct Edge {
    /// Writer's index in [`Plan::labels`].
    pub from: usize,
    /// Reader's index.
    pub to: usize,
    /// The slot carried.
    pub slot: &'static str,
}

/// The result of the pure phases of compilation: what runs, in which order, on what.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Labels of all nodes, by index.
    pub labels: Vec<String>,
    /// Techniques of all nodes, by index.
    pub techniques: Vec<String>,
    /// Declarations, by index.
    pub decls: Vec<Declaration>,
    /// Indices of the nodes that run, in execution order.
    pub order: Vec<usize>,
    /// Labels of the nodes culled because they feed no output.
    pub culled: Vec<String>,
    /// Writer -> reader edges among all nodes.
    pub edges: Vec<Edge>,
    /// Resolved extent of every texture slot.
    pub sizes: HashMap<&'static str, [u32; 3]>,
    /// Mip levels of every texture slot: the writer's count, or for one left to
    /// the readers ([`crate::TextureDesc::mips_as_read`]) as many as they need.
    pub mips: HashMap<&'static str, u32>,
    /// The requested outputs.
    pub outputs: Vec<&'static str>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Graph::default()
    }

    /// Adds a node; its label must be new.
    pub fn add(&mut self, node: impl Node + 'static) -> Result<&mut Self, GraphError> {
        self.add_boxed(Box::new(node))
    }

    /// Adds a boxed node; its label must be new.
    pub fn add_boxed(&mut self, node: Box<dyn Node>) -> Result<&mut Self, GraphError> {
        check_label(node.label())?;
        if self.index(node.label()).is_some() {
            return Err(GraphError::DuplicateLabel {
                label: node.label().to_string(),
            });
        }
        self.nodes.push(node);
        Ok(self)
    }

    /// Labels in insertion order.
    pub fn labels(&self) -> Vec<String> {
        self.nodes.iter().map(|n| n.label().to_string()).collect()
    }

    fn index(&self, label: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.label() == label)
    }

    fn unknown(&self, label: &str) -> GraphError {
        GraphError::UnknownLabel {
            label: label.to_string(),
            available: self.labels(),
        }
    }

    /// The node labelled `label`.
    pub fn node(&self, label: &str) -> Result<&dyn Node, GraphError> {
        match self.index(label) {
            Some(i) => Ok(self.nodes[i].as_ref()),
            None => Err(self.unknown(label)),
        }
    }

    /// Swaps the node labelled `label` for `node` (a different technique for the same
    /// job), returning the old one. The new node must still write every slot of the old
    /// one that another node reads.
    pub fn replace(
        &mut self,
        label: &str,
        node: impl Node + 'static,
    ) -> Result<Box<dyn Node>, GraphError> {
        self.replace_boxed(label, Box::new(node))
    }

    /// [`Graph::replace`] for a boxed node.
    pub fn replace_boxed(
        &mut self,
        label: &str,
        node: Box<dyn Node>,
    ) -> Result<Box<dyn Node>, GraphError> {
        let i = self.index(label).ok_or_else(|| self.unknown(label))?;
        check_label(node.label())?;
        if let Some(j) = self.index(node.label()) {
            if j != i {
                return Err(GraphError::DuplicateLabel {
                    label: node.label().to_string(),
                });
            }
        }
        let old = declare(self.nodes[i].as_ref());
        let new = declare(node.as_ref());
        for w in &old.writes {
            if new.writes.iter().any(|n| n.slot == w.slot) {
                continue;
            }
            for (k, other) in self.nodes.iter().enumerate() {
                if k != i
                    && declare(other.as_ref())
                        .reads
                        .iter()
                        .any(|r| r.slot == w.slot)
                {
                    return Err(GraphError::InterfaceMismatch {
                        label: label.to_string(),
                        new_label: node.label().to_string(),
                        slot: w.slot.to_string(),
                        reader: other.label().to_string(),
                    });
                }
            }
        }
        Ok(std::mem::replace(&mut self.nodes[i], node))
    }

    /// Sets `label.key` to `value`. An unknown label or key lists every valid key.
    pub fn set_param(&mut self, dotted: &str, value: &str) -> Result<(), ParamError> {
        set_param(&mut self.nodes, dotted, value)
    }

    /// Every valid parameter key, `label.key`.
    pub fn param_keys(&self) -> Vec<String> {
        param_keys(&self.nodes)
    }

    /// Parameters of every node, `{label: {key: value}}`.
    pub fn params(&self) -> serde_json::Value {
        params(&self.nodes)
    }

    /// The pure phases of compilation: declare, validate, cull, order, size.
    pub fn plan(&self, outputs: &[&'static str]) -> Result<Plan, GraphError> {
        // Phase 1: declare, and index writers by slot.
        let decls: Vec<Declaration> = self.nodes.iter().map(|n| declare(n.as_ref())).collect();
        let labels = self.labels();
        let mut writer: HashMap<&'static str, usize> = HashMap::new();
        for (i, d) in decls.iter().enumerate() {
            for w in &d.writes {
                if let Some(&first) = writer.get(w.slot) {
                    if first == i {
                        return Err(GraphError::WrittenTwice {
                            slot: w.slot.to_string(),
                            node: labels[i].clone(),
                        });
                    }
                    return Err(GraphError::DuplicateWriter {
                        slot: w.slot.to_string(),
                        first: labels[first].clone(),
                        second: labels[i].clone(),
                    });
                }
                writer.insert(w.slot, i);
            }
        }

        // Phase 2: validate reads (every node, culled or not: bad wiring is an error
        // even where it does not run).
        let mut edges = Vec::new();
        for (i, d) in decls.iter().enumerate() {
            for r in &d.reads {
                let Some(&w) = writer.get(r.slot) else {
                    return Err(GraphError::MissingProducer {
                        slot: r.slot.to_string(),
                        reader: labels[i].clone(),
                    });
                };
                let desc = &decls[w]
                    .writes
                    .iter()
                    .find(|x| x.slot == r.slot)
                    .expect("writer index is consistent")
                    .desc;
                if desc.kind_name() != r.usage.kind_name() {
                    return Err(GraphError::KindMismatch {
                        slot: r.slot.to_string(),
                        node: labels[i].clone(),
                        writer: labels[w].clone(),
                        expected: desc.kind_name(),
                        found: r.usage.kind_name(),
                    });
                }
                if let AnyDesc::Texture(t) = desc {
                    // against the most mips the writer may have: a count left to
                    // the readers is at most that, and meets every running one
                    if !r.needs.accepts(t.format, t.dimension, t.mip_level_count) {
                        return Err(GraphError::DescMismatch {
                            slot: r.slot.to_string(),
                            reader: labels[i].clone(),
                            writer: labels[w].clone(),
                            needs: Box::new(r.needs),
                            format: t.format,
                            dimension: t.dimension,
                            mips: t.mip_level_count,
                        });
                    }
                }
                if w != i {
                    edges.push(Edge {
                        from: w,
                        to: i,
                        slot: r.slot,
                    });
                }
            }
        }
        for o in outputs {
            if !writer.contains_key(o) {
                return Err(GraphError::UnknownOutput {
                    slot: o.to_string(),
                });
            }
        }

        // Phase 3: order all nodes (a cycle is an error wherever it is).
        let mut g: DiGraph<usize, &'static str> = DiGraph::new();
        let ids: Vec<NodeIndex> = (0..self.nodes.len()).map(|i| g.add_node(i)).collect();
        for e in &edges {
            g.add_edge(ids[e.from], ids[e.to], e.slot);
        }
        let sorted = petgraph::algo::toposort(&g, None).map_err(|cycle| {
            let start = cycle.node_id();
            let scc = petgraph::algo::tarjan_scc(&g)
                .into_iter()
                .find(|c| c.contains(&start))
                .unwrap_or_else(|| vec![start]);
            GraphError::Cycle {
                nodes: scc.iter().rev().map(|n| labels[g[*n]].clone()).collect(),
            }
        })?;

        // Phase 4: cull, walking back from the outputs.
        let mut keep = vec![false; self.nodes.len()];
        let mut stack: Vec<usize> = outputs.iter().map(|o| writer[o]).collect();
        while let Some(i) = stack.pop() {
            if std::mem::replace(&mut keep[i], true) {
                continue;
            }
            for r in &decls[i].reads {
                stack.push(writer[r.slot]);
            }
        }
        let order: Vec<usize> = sorted.iter().map(|n| g[*n]).filter(|&i| keep[i]).collect();
        let culled = (0..self.nodes.len())
            .filter(|&i| !keep[i])
            .map(|i| labels[i].clone())
            .collect();

        // Phase 5: resolve texture sizes, and the mip counts left to the readers
        // (those of the nodes that run, or all of them for a requested output).
        let mut sizes = HashMap::new();
        let mut mips = HashMap::new();
        for d in &decls {
            for w in &d.writes {
                if let AnyDesc::Texture(t) = &w.desc {
                    let s = resolve_size(w.slot, &decls, &writer, &labels, &mut BTreeSet::new())?;
                    check_mips(t, s).map_err(|why| GraphError::BadSize {
                        slot: w.slot.to_string(),
                        node: labels[writer[w.slot]].clone(),
                        why,
                    })?;
                    sizes.insert(w.slot, s);
                    let n = if !t.mips_as_read || outputs.contains(&w.slot) {
                        t.mip_level_count
                    } else {
                        order
                            .iter()
                            .flat_map(|&i| decls[i].reads.iter())
                            .filter(|r| r.slot == w.slot)
                            .filter_map(|r| r.needs.min_mips)
                            .fold(1, u32::max)
                            .min(t.mip_level_count)
                    };
                    mips.insert(w.slot, n);
                }
            }
        }
        // readers that address a texture at a size of their own (every node,
        // culled or not, as the other needs)
        for (i, d) in decls.iter().enumerate() {
            for r in &d.reads {
                if let (Some(needs), Some(&size)) = (r.needs.size, sizes.get(r.slot)) {
                    if needs != size {
                        return Err(GraphError::SizeMismatch {
                            slot: r.slot.to_string(),
                            reader: labels[i].clone(),
                            writer: labels[writer[r.slot]].clone(),
                            needs,
                            size,
                        });
                    }
                }
            }
        }

        Ok(Plan {
            labels,
            techniques: self
                .nodes
                .iter()
                .map(|n| n.technique().to_string())
                .collect(),
            decls,
            order,
            culled,
            edges,
            sizes,
            mips,
            outputs: outputs.to_vec(),
        })
    }

    /// Compiles for `gpu`: plans, allocates every slot the kept nodes use, and prepares
    /// each kept node. Culled nodes are dropped.
    pub fn compile(self, gpu: &Gpu, outputs: &[&'static str]) -> Result<CompiledGraph, GraphError> {
        let plan = self.plan(outputs)?;
        CompiledGraph::new(gpu, plan, self.nodes)
    }
}

/// Union of the usages every node declares for `slot`, plus the writer's own.
pub(crate) fn usage_union(
    plan: &Plan,
    slot: &str,
) -> (Option<wgpu::TextureUsages>, Option<wgpu::BufferUsages>) {
    let mut t = None::<wgpu::TextureUsages>;
    let mut b = None::<wgpu::BufferUsages>;
    for &i in &plan.order {
        for r in plan.decls[i].reads.iter().filter(|r| r.slot == slot) {
            match r.usage {
                AnyUsage::Texture(u) => *t.get_or_insert(u) |= u,
                AnyUsage::Buffer(u) => *b.get_or_insert(u) |= u,
            }
        }
        for w in plan.decls[i].writes.iter().filter(|w| w.slot == slot) {
            match &w.desc {
                AnyDesc::Texture(d) => *t.get_or_insert(d.usage) |= d.usage,
                AnyDesc::Buffer(d) => *b.get_or_insert(d.usage) |= d.usage,
            }
        }
    }
    (t, b)
}

/// A label must be one `label.key=value` can name: not empty, and without `.`
/// (which ends the label), `=` (which ends the key), `,` (which separates the
/// values of `compare --vary`) or white space.
fn check_label(label: &str) -> Result<(), GraphError> {
    let why = if label.is_empty() {
        "it is empty"
    } else if label.contains('.') {
        "it holds a `.`, which would end the label in `label.key`"
    } else if label.contains('=') {
        "it holds a `=`, which would end the key in `label.key=value`"
    } else if label.contains(',') {
        "it holds a `,`, which separates the values of `--vary`"
    } else if label.chars().any(char::is_whitespace) {
        "it holds white space"
    } else {
        return Ok(());
    };
    Err(GraphError::BadLabel {
        label: label.to_string(),
        why,
    })
}

/// Why a texture of extent `size` cannot have the mips `t` declares: none, or more
/// than its largest extent halves to 1 in (depth counts for 3D textures only).
fn check_mips(t: &TextureDesc, size: [u32; 3]) -> Result<(), String> {
    let largest = match t.dimension {
        wgpu::TextureDimension::D1 => size[0],
        wgpu::TextureDimension::D2 => size[0].max(size[1]),
        wgpu::TextureDimension::D3 => size[0].max(size[1]).max(size[2]),
    };
    let most = u32::BITS - largest.max(1).leading_zeros();
    match t.mip_level_count {
        0 => Err("it declares 0 mip levels (at least 1)".to_string()),
        n if n > most => Err(format!(
            "it declares {n} mip levels, but a texture of extent {size:?} has at most {most}"
        )),
        _ => Ok(()),
    }
}

/// The size of `slot`, following relative sizes back through their writers; an error
/// names the node that declared the bad relative size.
fn resolve_size(
    slot: &'static str,
    decls: &[Declaration],
    writer: &HashMap<&'static str, usize>,
    labels: &[String],
    visiting: &mut BTreeSet<&'static str>,
) -> Result<[u32; 3], GraphError> {
    let w = writer[slot];
    let node = &labels[w];
    let desc = match &decls[w]
        .writes
        .iter()
        .find(|x| x.slot == slot)
        .expect("writer index is consistent")
        .desc
    {
        AnyDesc::Texture(d) => d.clone(),
        AnyDesc::Buffer(_) => unreachable!("only texture slots are sized"),
    };
    let d2 = desc.dimension == wgpu::TextureDimension::D2;
    match desc.size {
        Size::Absolute(s) => {
            if let Some(axis) = (0..3).find(|&k| s[k] == 0) {
                return Err(GraphError::BadSize {
                    slot: slot.to_string(),
                    node: node.to_string(),
                    why: format!("its {} is 0", ["width", "height", "depth"][axis]),
                });
            }
            Ok(s)
        }
        Size::Relative { of, scale } => {
            let bad = |why| GraphError::BadRelativeSize {
                slot: slot.to_string(),
                node: node.to_string(),
                of: of.to_string(),
                why,
            };
            if let Some(k) = (0..3).find(|&k| !(scale[k].is_finite() && scale[k] > 0.0)) {
                return Err(GraphError::BadSize {
                    slot: slot.to_string(),
                    node: node.to_string(),
                    why: format!(
                        "its {} scale relative to `{of}` is {} (it must be finite and > 0)",
                        ["width", "height", "depth"][k],
                        scale[k]
                    ),
                });
            }
            let Some(&ow) = writer.get(of) else {
                return Err(bad("no node writes"));
            };
            if !matches!(
                decls[ow]
                    .writes
                    .iter()
                    .find(|x| x.slot == of)
                    .map(|x| &x.desc),
                Some(AnyDesc::Texture(_))
            ) {
                return Err(bad("is not a texture"));
            }
            if !visiting.insert(slot) {
                return Err(bad("leads back to itself"));
            }
            let base = resolve_size(of, decls, writer, labels, visiting)?;
            let mut s = [0, 1, 2].map(|k| {
                // f32 -> u32 saturates, so a huge scale lands at u32::MAX, which
                // the allocation then refuses as a typed error
                ((base[k] as f64 * scale[k] as f64).round() as u32).max(1)
            });
            // a 2D texture sized from a 3D one is one layer, not an array
            if d2 {
                s[2] = 1;
            }
            Ok(s)
        }
    }
}

pub(crate) fn declare(node: &dyn Node) -> Declaration {
    let mut d = Declare::default();
    node.declare(&mut d);
    d.finish()
}

pub(crate) fn set_param(
    nodes: &mut [Box<dyn Node>],
    dotted: &str,
    value: &str,
) -> Result<(), ParamError> {
    let valid = param_keys(nodes);
    let unknown = || ParamError::UnknownKey {
        key: dotted.to_string(),
        valid: valid.clone(),
    };
    let (label, key) = dotted.split_once('.').ok_or_else(unknown)?;
    let node = nodes
        .iter_mut()
        .find(|n| n.label() == label)
        .ok_or_else(unknown)?;
    match node.set_param(key, value) {
        Err(ParamError::UnknownKey { .. }) => Err(unknown()),
        other => other,
    }
}

pub(crate) fn param_keys(nodes: &[Box<dyn Node>]) -> Vec<String> {
    let mut keys = Vec::new();
    for n in nodes {
        if let serde_json::Value::Object(m) = n.params() {
            keys.extend(m.keys().map(|k| format!("{}.{k}", n.label())));
        }
    }
    keys
}

pub(crate) fn params(nodes: &[Box<dyn Node>]) -> serde_json::Value {
    serde_json::Value::Object(
        nodes
            .iter()
            .map(|n| (n.label().to_string(), n.params()))
            .collect(),
    )
}
