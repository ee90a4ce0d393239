//! Typed slots: a `&'static str` name plus a phantom kind, and resource descriptors.

use std::marker::PhantomData;

/// Marker kinds for [`Slot`].
pub mod kind {
    /// A slot holding a `wgpu::Texture`.
    #[derive(Debug)]
    pub enum Texture {}
    /// A slot holding a `wgpu::Buffer`.
    #[derive(Debug)]
    pub enum Buffer {}
}

/// The kind of resource a slot holds, with its descriptor and usage types.
pub trait SlotKind: 'static {
    /// How a writer describes the resource.
    type Desc: Clone + std::fmt::Debug;
    /// How a reader says what it needs of it.
    type Usage: Copy + std::fmt::Debug;
    /// "texture" or "buffer", for messages.
    const NAME: &'static str;
    /// Wraps a descriptor for storage in a declaration.
    fn wrap_desc(desc: Self::Desc) -> crate::declare::AnyDesc;
    /// Wraps a usage for storage in a declaration.
    fn wrap_usage(usage: Self::Usage) -> crate::declare::AnyUsage;
}

impl SlotKind for kind::Texture {
    type Desc = TextureDesc;
    type Usage = wgpu::TextureUsages;
    const NAME: &'static str = "texture";
    fn wrap_desc(desc: TextureDesc) -> crate::declare::AnyDesc {
        crate::declare::AnyDesc::Texture(desc)
    }
    fn wrap_usage(usage: wgpu::TextureUsages) -> crate::declare::AnyUsage {
        crate::declare::AnyUsage::Texture(usage)
    }
}

impl SlotKind for kind::Buffer {
    type Desc = BufferDesc;
    type Usage = wgpu::BufferUsages;
    const NAME: &'static str = "buffer";
    fn wrap_desc(desc: BufferDesc) -> crate::declare::AnyDesc {
        crate::declare::AnyDesc::Buffer(desc)
    }
    fn wrap_usage(usage: wgpu::BufferUsages) -> crate::declare::AnyUsage {
        crate::declare::AnyUsage::Buffer(usage)
    }
}

/// A named, typed place where one node leaves a resource for others.
///
/// Slots are `const`-constructible so technique crates can publish them:
/// `pub const SH0: TextureSlot = Slot::new("sh0");`
pub struct Slot<K> {
    name: &'static str,
    _kind: PhantomData<fn() -> K>,
}

impl<K> Slot<K> {
    /// A slot with this name.
    pub const fn new(name: &'static str) -> Self {
        Slot {
            name,
            _kind: PhantomData,
        }
    }
    /// The slot's name, unique within a graph.
    pub const fn name(&self) -> &'static str {
        self.name
    }
}

impl<K> Clone for Slot<K> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<K> Copy for Slot<K> {}
impl<K> std::fmt::Debug for Slot<K> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Slot({})", self.name)
    }
}

/// A slot holding a texture.
pub type TextureSlot = Slot<kind::Texture>;
/// A slot holding a buffer.
pub type BufferSlot = Slot<kind::Buffer>;

/// A texture extent, absolute or relative to another texture slot (Granite-style).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Size {
    /// Exactly this width, height, depth (or array layers).
    Absolute([u32; 3]),
    /// `round(size(of) * scale)` per axis, at least 1; every scale must be finite
    /// and > 0. A 2D texture takes only width and height (one layer).
    Relative {
        /// The texture slot whose size this follows.
        of: &'static str,
        /// Per-axis factor (0.5 = half).
        scale: [f32; 3],
    },
}

/// Describes a texture a node writes.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureDesc {
    /// Extent.
    pub size: Size,
    /// Texel format.
    pub format: wgpu::TextureFormat,
    /// 2D or 3D.
    pub dimension: wgpu::TextureDimension,
    /// Mip levels (1 = no chain); with `mips_as_read`, the most there may be.
    pub mip_level_count: u32,
    /// Usages the writer needs; readers' usages are added at allocation.
    pub usage: wgpu::TextureUsages,
    /// Leaves the mip count to the readers: the graph allocates as many mips
    /// as the running readers need ([`TextureNeeds::min_mips`](crate::TextureNeeds)),
    /// at least 1 and at most `mip_level_count`, and all `mip_level_count`
    /// where the slot is a requested output. The writer builds the mips the
    /// allocated texture has. [`Plan::mips`](crate::Plan) holds the count.
    pub mips_as_read: bool,
}

impl TextureDesc {
    /// A 2D texture of an absolute size.
    pub fn d2(
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> Self {
        TextureDesc {
            size: Size::Absolute([width, height, 1]),
            format,
            dimension: wgpu::TextureDimension::D2,
            mip_level_count: 1,
            usage,
            mips_as_read: false,
        }
    }
    /// A 3D texture of an absolute size.
    pub fn d3(size: [u32; 3], format: wgpu::TextureFormat, usage: wgpu::TextureUsages) -> Self {
        TextureDesc {
            size: Size::Absolute(size),
            format,
            dimension: wgpu::TextureDimension::D3,
            mip_level_count: 1,
            usage,
            mips_as_read: false,
        }
    }
    /// With a mip chain of `levels`.
    pub fn with_mips(mut self, levels: u32) -> Self {
        self.mip_level_count = levels;
        self
    }
    /// With a mip chain of up to `levels`, as many as the readers need (see
    /// [`TextureDesc::mips_as_read`]).
    pub fn with_mips_as_read(mut self, levels: u32) -> Self {
        self.mip_level_count = levels;
        self.mips_as_read = true;
        self
    }
}

/// Describes a buffer a node writes.
#[derive(Clone, Debug, PartialEq)]
pub struct BufferDesc {
    /// Size in bytes (rounded up to 4 at allocation, at least 16; one past the
    /// device's `max_buffer_size` is a [`crate::GraphError::BadSize`] at compile).
    pub size: u64,
    /// Usages the writer needs; readers' usages are added at allocation.
    pub usage: wgpu::BufferUsages,
}
