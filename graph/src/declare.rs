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
pub struct ReadAccess {
    /// Slot name.
    pub slot: &'static str,
    /// What the reader needs.
    pub usage: AnyUsage,
    /// What the reader requires of a texture's format, dimension and mips
    /// (checked against the writer's descriptor when the graph is planned).
    pub needs: TextureNeeds,
}

/// What a reader requires of the texture in a slot beyond its usage, so that a
/// writer swapped in with another format or dimension, or too few mips, is a typed
/// error naming the slot, the reader and the writer, not a bind-group failure deep
/// in `prepare` (or, for a format that binds the same way, no error at all; for a
/// missing mip, a sample clamped to the last level). `None` accepts anything.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TextureNeeds {
    /// The exact texel format.
    pub format: Option<wgpu::TextureFormat>,
    /// 2D or 3D.
    pub dimension: Option<wgpu::TextureDimension>,
    /// At least this many mip levels: a reader that samples level `l` needs
    /// `ceil(l) + 1`. A writer that leaves its mip count to its readers
    /// ([`TextureDesc::mips_as_read`](crate::TextureDesc::mips_as_read)) builds as
    /// many as its running readers need.
    pub min_mips: Option<u32>,
    /// The exact extent (width, height, depth or layers), for a reader that
    /// addresses the texture pixel for pixel at a size of its own (checked once
    /// sizes are resolved: a [`GraphError::SizeMismatch`](crate::GraphError)).
    pub size: Option<[u32; 3]>,
}

impl std::fmt::Display for TextureNeeds {
    /// E.g. "a D3 Rgba16Float texture", "a D3 texture of any format with at least
    /// 3 mips", "any texture".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.dimension, self.format) {
            (Some(d), Some(t)) => write!(f, "a {d:?} {t:?} texture")?,
            (Some(d), None) => write!(f, "a {d:?} texture of any format")?,
            (None, Some(t)) => write!(f, "a {t:?} texture")?,
            (None, None) => f.write_str("any texture")?,
        }
        match self.min_mips {
            Some(m) if m > 1 => write!(f, " with at least {m} mips")?,
            _ => {}
        }
        match self.size {
            Some([w, h, 1]) => write!(f, " of {w}x{h}"),
            Some([w, h, d]) => write!(f, " of {w}x{h}x{d}"),
            None => Ok(()),
        }
    }
}

impl TextureNeeds {
    /// Any texture.
    pub const ANY: Self = Self {
        format: None,
        dimension: None,
        min_mips: None,
        size: None,
    };
    /// A 2D texture of `format`.
    pub const fn d2(format: wgpu::TextureFormat) -> Self {
        Self {
            format: Some(format),
            dimension: Some(wgpu::TextureDimension::D2),
            min_mips: None,
            size: None,
        }
    }
    /// A 3D texture of `format`.
    pub const fn d3(format: wgpu::TextureFormat) -> Self {
        Self {
            format: Some(format),
            dimension: Some(wgpu::TextureDimension::D3),
            min_mips: None,
            size: None,
        }
    }
    /// A texture of `dimension`, any format.
    pub const fn dimension(dimension: wgpu::TextureDimension) -> Self {
        Self {
            format: None,
            dimension: Some(dimension),
            min_mips: None,
            size: None,
        }
    }
    /// These needs, and exactly this extent (a 2D texture's depth is 1).
    pub const fn with_size(mut self, size: [u32; 3]) -> Self {
        self.size = Some(size);
        self
    }
    /// These needs, and at least `mips` mip levels.
    pub const fn with_min_mips(mut self, mips: u32) -> Self {
        self.min_mips = Some(mips);
        self
    }
    /// The mips a reader sampling `level` (fractions blend two levels) needs:
    /// `ceil(level) + 1`.
    pub fn mips_for_level(level: f32) -> u32 {
        (level.max(0.0).ceil() as u32).saturating_add(1)
    }
    /// Whether a texture of `format` and `dimension` with `mips` mip levels
    /// meets these needs.
    pub fn accepts(
        &self,
        format: wgpu::TextureFormat,
        dimension: wgpu::TextureDimension,
        mips: u32,
    ) -> bool {
        self.format.is_none_or(|f| f == format)
            && self.dimension.is_none_or(|d| d == dimension)
            && self.min_mips.is_none_or(|m| mips >= m)
    }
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
    pub reads: Vec<ReadAccess>,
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
    /// The node reads `slot`, needing `usage` of it. A read never writes: a
    /// reader that needs `STORAGE` (`STORAGE_BINDING`) binds the slot read-only
    /// (`var<storage, read>`, `texture_storage_*<_, read>`). The graph orders
    /// readers only after the writer, not among themselves, and cannot see a
    /// binding's access mode, so a reader that wrote would race the others.
    pub fn read<K: SlotKind>(&mut self, slot: Slot<K>, usage: K::Usage) -> &mut Self {
        self.decl.reads.push(ReadAccess {
            slot: slot.name(),
            usage: K::wrap_usage(usage),
            needs: TextureNeeds::ANY,
        });
        self
    }
    /// The node reads texture `slot`, needing `usage` of it and a texture as
    /// `needs` describes ([`GraphError::DescMismatch`](crate::GraphError::DescMismatch)
    /// otherwise).
    pub fn read_texture(
        &mut self,
        slot: Slot<crate::slot::kind::Texture>,
        usage: wgpu::TextureUsages,
        needs: TextureNeeds,
    ) -> &mut Self {
        self.decl.reads.push(ReadAccess {
            slot: slot.name(),
            usage: AnyUsage::Texture(usage),
            needs,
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
