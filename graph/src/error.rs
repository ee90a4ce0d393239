//! Errors of graph building, compilation and parameters. Every variant names the node
//! and slot concerned.

/// Something wrong with a graph's wiring or its GPU setup.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    /// Nodes form a cycle through their slots.
    #[error("cycle in the frame graph through nodes: {}", nodes.join(" -> "))]
    Cycle {
        /// Labels of nodes on the cycle (at least one).
        nodes: Vec<String>,
    },
    /// A node reads a slot nobody writes.
    #[error("node `{reader}` reads slot `{slot}`, but no node writes it")]
    MissingProducer {
        /// Slot name.
        slot: String,
        /// Reading node.
        reader: String,
    },
    /// Two nodes write the same slot.
    #[error("slot `{slot}` is written by both `{first}` and `{second}`")]
    DuplicateWriter {
        /// Slot name.
        slot: String,
        /// First writer.
        first: String,
        /// Second writer.
        second: String,
    },
    /// No node has this label.
    #[error("no node labelled `{label}` (nodes: {})", available.join(", "))]
    UnknownLabel {
        /// Requested label.
        label: String,
        /// Labels present.
        available: Vec<String>,
    },
    /// A label that `--set label.key=value` could not address: empty, or holding a
    /// `.`, `=`, `,` or white space.
    #[error("node label `{label}` cannot be used: {why}")]
    BadLabel {
        /// The label.
        label: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// Two nodes share a label.
    #[error("a node labelled `{label}` is already in the graph")]
    DuplicateLabel {
        /// The label.
        label: String,
    },
    /// A replacement no longer writes a slot that another node reads.
    #[error("replacing `{label}`: the new node `{new_label}` does not write slot `{slot}`, which `{reader}` reads")]
    InterfaceMismatch {
        /// Replaced node.
        label: String,
        /// The replacement's label.
        new_label: String,
        /// The slot no longer written.
        slot: String,
        /// A node that reads it.
        reader: String,
    },
    /// A requested output is not written by any node.
    #[error("requested output `{slot}` is not written by any node")]
    UnknownOutput {
        /// Slot name.
        slot: String,
    },
    /// Reader and writer disagree on what a slot holds.
    #[error("node `{node}` uses slot `{slot}` as a {found}, but `{writer}` writes a {expected}")]
    KindMismatch {
        /// Slot.
        slot: String,
        /// The node using it wrongly.
        node: String,
        /// The writer.
        writer: String,
        /// Kind written.
        expected: &'static str,
        /// Kind used.
        found: &'static str,
    },
    /// One node declares the same slot twice among its writes.
    #[error("node `{node}` declares slot `{slot}` twice among its writes")]
    WrittenTwice {
        /// Slot.
        slot: String,
        /// The node.
        node: String,
    },
    /// A texture's declared size is empty, its relative scale is not a positive
    /// finite number, or its extent is past the device's texture limits.
    #[error("slot `{slot}` (written by `{node}`) has a bad size: {why}")]
    BadSize {
        /// Slot.
        slot: String,
        /// Writer.
        node: String,
        /// What is wrong with it.
        why: String,
    },
    /// A reader requires another format or dimension, or more mips, than the
    /// writer declares.
    #[error("node `{reader}` reads slot `{slot}` as {needs}, but `{writer}` writes a {dimension:?} {format:?} texture{}", mips_note(.needs, *.mips))]
    DescMismatch {
        /// Slot.
        slot: String,
        /// The reader.
        reader: String,
        /// The writer.
        writer: String,
        /// What the reader requires (boxed: it keeps every `GraphError` small).
        needs: Box<crate::TextureNeeds>,
        /// The format the writer declares.
        format: wgpu::TextureFormat,
        /// The dimension the writer declares.
        dimension: wgpu::TextureDimension,
        /// The most mips the writer declares.
        mips: u32,
    },
    /// A reader requires another extent than the writer's texture resolves to.
    #[error("node `{reader}` reads slot `{slot}` at {}, but `{writer}` writes it at {}", extent(.needs), extent(.size))]
    SizeMismatch {
        /// Slot.
        slot: String,
        /// The reader.
        reader: String,
        /// The writer.
        writer: String,
        /// The extent the reader requires.
        needs: [u32; 3],
        /// The extent the writer's texture resolves to.
        size: [u32; 3],
    },
    /// A relative texture size refers to an unknown, non-texture or circular slot.
    #[error("slot `{slot}` (written by `{node}`) sizes itself relative to `{of}`, which {why}")]
    BadRelativeSize {
        /// Slot.
        slot: String,
        /// Writer.
        node: String,
        /// The slot referred to.
        of: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// A slot has no resource in the compiled graph: its writer was culled, or nothing
    /// writes it, or it holds the other kind.
    #[error("slot `{slot}` has no {kind} in the compiled graph (is it an output, or read by a node that runs?)")]
    NotAllocated {
        /// Slot.
        slot: String,
        /// "texture" or "buffer".
        kind: &'static str,
    },
    /// A node was asked to record before it was prepared (a bug in the caller: only a
    /// compiled graph runs nodes).
    #[error("node `{node}` recorded before it was prepared")]
    NotPrepared {
        /// Node.
        node: String,
    },
    /// A node touched a slot it did not declare.
    #[error("node `{node}` accessed slot `{slot}` without declaring it")]
    UndeclaredAccess {
        /// Node.
        node: String,
        /// Slot.
        slot: String,
    },
    /// A node's shader or pipeline failed to build.
    #[error("node `{node}`: {message}")]
    Pipeline {
        /// Node.
        node: String,
        /// The validation message from wgpu or naga.
        message: String,
    },
    /// The device refused a resource: a slot's texture or buffer, or one a node
    /// sizes for itself.
    #[error("allocating `{what}` for node `{node}`: {message}")]
    Allocation {
        /// What was being allocated: a slot's name, or the resource's own.
        what: String,
        /// The node it is for (the slot's writer).
        node: String,
        /// The validation message from wgpu, or why it cannot be allocated.
        message: String,
    },
    /// The device reported an error in a frame: in the commands one node recorded,
    /// or at submit.
    #[error("running the frame{}: {message}", match .node { Some(n) => format!(", in the commands of node `{n}`"), None => " (at submit)".to_string() })]
    Frame {
        /// The node whose commands the device refused; `None` for an error at
        /// submit (outside any node's commands).
        node: Option<String>,
        /// The validation message from wgpu (it names the pass or resource).
        message: String,
    },
    /// A node parameter was rejected.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The GPU could not be set up.
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
}

/// A rejected `--set key=value`.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ParamError {
    /// The key names no parameter.
    #[error("unknown parameter `{key}`; valid parameters: {}", valid.join(", "))]
    UnknownKey {
        /// The key given.
        key: String,
        /// All valid keys.
        valid: Vec<String>,
    },
    /// The value does not parse or is out of range.
    #[error("parameter `{key}`: invalid value `{value}`: {reason}")]
    InvalidValue {
        /// The key.
        key: String,
        /// The value given.
        value: String,
        /// Why it was rejected.
        reason: String,
    },
    /// `--set` text without `=`.
    #[error("`{0}` is not of the form key=value")]
    Malformed(String),
}

/// " with N mip(s)" where the reader asks for more mips than that, else nothing.
fn mips_note(needs: &crate::TextureNeeds, mips: u32) -> String {
    match needs.min_mips {
        Some(m) if m > mips => format!(" with {mips} mip{}", if mips == 1 { "" } else { "s" }),
        _ => String::new(),
    }
}

/// "640x360" for a 2D extent, "320x180x8" for a 3D one.
fn extent(s: &[u32; 3]) -> String {
    match s {
        [w, h, 1] => format!("{w}x{h}"),
        [w, h, d] => format!("{w}x{h}x{d}"),
    }
}
