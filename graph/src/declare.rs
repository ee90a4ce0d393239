//! What a node says it reads and writes.

use crate::slot::{BufferDesc, Slot, SlotKind, TextureDesc};

/// A stored descriptor of either kind.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyDesc {
    /// Texture descriptor.
    Texture(TextureDesc),
    /// Buffer descriptor.
    Buffer(BufferDesc),
}

impl AnyDesc {
    /// "texture" or "buffer".
    pub fn kind_name(&self) -> &'static str {
        match self {
            AnyDesc::Texture(_) => "texture",
            AnyDesc::Buffer(_) => "buffer",
        }
    }
}

/// A stored usage of either kind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyUsage {
    /// Texture usage.
    Texture(wgpu::TextureUsages),
    /// Buffer usage.
    Buffer(wgpu::BufferUsages),
}

impl AnyUsage {
    /// "texture" or "buffer".
    pub fn kind_name(&self) -> &'static str {
        match self {
            AnyUsage::Texture(_) => "texture",
            AnyUsage::Buffer(_) => "buffer",
        }
    }
}

/// One read access.
#[derive(Clone, Debug, PartialEq)]
pub struct Access {
    /// Slot name.
    pub slot: &'static str,
    /// What the reader needs.
    pub usage: AnyUsage,
}

/// One write, with the descriptor of the resource it creates.
#[derive(Clone, Debug, PartialEq)]
pub struct Write {
    /// Slot name.
    pub slot: &'static str,
    /// Descriptor.
    pub desc: AnyDesc,
}

/// A node's complete declaration.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Declaration {
    /// Slots read.
    pub reads: Vec<Access>,
    /// Slots written.
    pub writes: Vec<Write>,
}

impl Declaration {
    /// Whether the node touches the slot at all.
    pub fn touches(&self, slot: &str) -> bool {
        self.reads.iter().any(|r| r.slot == slot) || self.writes.iter().any(|w| w.slot == slot)
    }
}

/// Builder handed to [`crate::Node::declare`].
#[derive(Default, Debug)]
pub struct Declare {
    pub(crate) decl: Declaration,
}

impl Declare {
    /// The node reads `slot`, needing `usage` of it.
    pub fn read<K: SlotKind>(&mut self, slot: Slot<K>, usage: K::Usage) -> &mut Self {
        self.decl.reads.push(Access {
            slot: slot.name(),
            usage: K::wrap_usage(usage),
        });
        self
    }
    /// The node produces `slot`, described by `desc`.
    pub fn write<K: SlotKind>(&mut self, slot: Slot<K>, desc: K::Desc) -> &mut Self {
        self.decl.writes.push(Write {
            slot: slot.name(),
            desc: K::wrap_desc(desc),
        });
        self
    }
    /// The finished declaration.
    pub fn finish(self) -> Declaration {
        self.decl
    }
}
