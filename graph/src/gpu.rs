//! Headless GPU context: hardware adapter first, then Mesa's lavapipe, overridable by
//! `WGPU_BACKEND` (e.g. `vulkan`, `gl`) and `WGPU_ADAPTER_NAME` (a substring).

use std::io::Write as _;

/// Why no usable GPU could be opened.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter at all.
    #[error(
        "no GPU adapter found (backends tried: {backends}). On Debian/Ubuntu install Mesa's \
         software Vulkan driver: `apt-get install mesa-vulkan-drivers` (lavapipe), or run on a machine with a GPU"
    )]
    NoAdapter {
        /// Backends searched.
        backends: String,
    },
    /// `WGPU_ADAPTER_NAME` matched nothing.
    #[error("WGPU_ADAPTER_NAME={name} matches no adapter; available: {}", available.join(", "))]
    NoMatch {
        /// The requested substring.
        name: String,
        /// Adapters present.
        available: Vec<String>,
    },
    /// Device creation failed.
    #[error("could not open device on `{adapter}`: {message}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// The driver's message.
        message: String,
    },
    /// `WGPU_BACKEND` names no backend wgpu knows.
    #[error(
        "WGPU_BACKEND={0:?} names no backend; use vulkan, metal, dx12 or gl (a comma-separated \
         list), or unset it"
    )]
    BadBackend(String),
    /// Reading a resource back failed.
    #[error("GPU readback failed: {0}")]
    Readback(String),
}

/// Features every voxlight frame needs (none beyond WebGPU's core).
pub const REQUIRED_FEATURES: wgpu::Features = wgpu::Features::empty();
/// Features used when present: trilinear filtering of R32Float volumes (without it,
/// nodes fall back to RGBA16F), and per-node GPU timestamps.
pub const OPTIONAL_FEATURES: wgpu::Features =
    wgpu::Features::FLOAT32_FILTERABLE.union(wgpu::Features::TIMESTAMP_QUERY);
/// Features used when present: per-node GPU timestamps.
pub const TIMESTAMP_FEATURES: wgpu::Features = wgpu::Features::TIMESTAMP_QUERY;

/// An opened device and its queue.
pub struct Gpu {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What adapter it is.
    pub info: wgpu::AdapterInfo,
    /// Whether per-node GPU timestamps are available.
    pub timestamps: bool,
    /// The features the device was opened with.
    pub features: wgpu::Features,
}

fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let ty = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    let backend = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    (ty, backend)
}

impl Gpu {
    /// Opens the best adapter and prints which one to stderr.
    pub fn new() -> Result<Gpu, GpuError> {
        let gpu = Self::open()?;
        let _ = writeln!(std::io::stderr(), "voxlight: adapter {}", gpu.describe());
        Ok(gpu)
    }

    /// "name (backend, type)".
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.info.name, self.info.backend, self.info.device_type
        )
    }

    /// Opens the best adapter without printing.
    pub fn open() -> Result<Gpu, GpuError> {
        // WGPU_BACKEND picks the backends; otherwise the native ones (Vulkan, Metal,
        // DX12). wgpu's GL backend is not used unless asked for: on Mesa's llvmpipe
        // it runs every node but the splat's 3D storage writes land in the wrong voxels.
        let forced = wgpu::Backends::from_env();
        if let (Some(b), Ok(text)) = (forced, std::env::var("WGPU_BACKEND")) {
            // wgpu reads an unknown name as no backend at all
            if b.is_empty() {
                return Err(GpuError::BadBackend(text));
            }
        }
        let tries = match forced {
            Some(b) => vec![b],
            None => vec![wgpu::Backends::PRIMARY],
        };
        let mut adapters = Vec::new();
        for backends in &tries {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle().with_env();
            desc.backends = *backends;
            let instance = wgpu::Instance::new(desc);
            adapters = pollster::block_on(instance.enumerate_adapters(*backends));
            if !adapters.is_empty() {
                break;
            }
        }
        if adapters.is_empty() {
            return Err(GpuError::NoAdapter {
                backends: tries
                    .iter()
                    .map(|b| format!("{b:?}"))
                    .collect::<Vec<_>>()
                    .join(", then "),
            });
        }
        if let Ok(name) = std::env::var("WGPU_ADAPTER_NAME") {
            let available: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
            let needle = name.to_lowercase();
            adapters.retain(|a| a.get_info().name.to_lowercase().contains(&needle));
            if adapters.is_empty() {
                return Err(GpuError::NoMatch { name, available });
            }
        }
        adapters.sort_by_key(|a| rank(&a.get_info()));
        let adapter = adapters.swap_remove(0);
        if adapter.get_info().backend == wgpu::Backend::Gl {
            let _ = writeln!(std::io::stderr(), "voxlight: warning: the GL backend is experimental; on llvmpipe the light volumes come out wrong and the fog pass's pipeline is refused");
        }
        let info = adapter.get_info();
        let timestamps = adapter.features().contains(TIMESTAMP_FEATURES);
        let features = REQUIRED_FEATURES | (adapter.features() & OPTIONAL_FEATURES);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("voxlight"),
            required_features: features,
            required_limits: adapter.limits(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::Device {
            adapter: info.name.clone(),
            message: e.to_string(),
        })?;
        Ok(Gpu {
            device,
            queue,
            info,
            timestamps,
            features,
        })
    }

    /// Blocks until all submitted work is done.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Readback(e.to_string()))
    }

    /// Reads a whole buffer (it must have `COPY_SRC`).
    pub fn read_buffer(&self, buffer: &wgpu::Buffer) -> Result<Vec<u8>, GpuError> {
        if !buffer.usage().contains(wgpu::BufferUsages::COPY_SRC) {
            return Err(GpuError::Readback(
                "the buffer was not created with COPY_SRC".into(),
            ));
        }
        let size = buffer.size();
        let scopes = Scopes::push(&self.device);
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
        self.queue.submit([enc.finish()]);
        if let Some(e) = scopes.pop() {
            return Err(GpuError::Readback(e.to_string()));
        }
        self.map(&staging, size)
    }

    fn map(&self, staging: &wgpu::Buffer, size: u64) -> Result<Vec<u8>, GpuError> {
        let slice = staging.slice(..size);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .to_vec();
        staging.unmap();
        Ok(data)
    }

    /// Reads one mip level of a texture (it must have `COPY_SRC`), all depth slices or
    /// layers, rows tightly packed.
    pub fn read_texture(&self, texture: &wgpu::Texture, mip: u32) -> Result<Vec<u8>, GpuError> {
        if mip >= texture.mip_level_count() {
            return Err(GpuError::Readback(format!(
                "mip {mip} of a texture with {} mip levels",
                texture.mip_level_count()
            )));
        }
        if !texture.usage().contains(wgpu::TextureUsages::COPY_SRC) {
            return Err(GpuError::Readback(
                "the texture was not created with COPY_SRC".into(),
            ));
        }
        let texel = texture.format().block_copy_size(None).ok_or_else(|| {
            GpuError::Readback(format!("format {:?} cannot be copied", texture.format()))
        })?;
        let scopes = Scopes::push(&self.device);
        let size = texture.size().mip_level_size(mip, texture.dimension());
        let depth = match texture.dimension() {
            wgpu::TextureDimension::D3 => size.depth_or_array_layers,
            _ => size.depth_or_array_layers,
        };
        let row = size.width * texel;
        let padded =
            row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let total = padded as u64 * size.height as u64 * depth as u64;
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("texture readback"),
            size: total,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: mip,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &staging,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(size.height),
                },
            },
            wgpu::Extent3d {
                width: size.width,
                height: size.height,
                depth_or_array_layers: depth,
            },
        );
        self.queue.submit([enc.finish()]);
        if let Some(e) = scopes.pop() {
            return Err(GpuError::Readback(e.to_string()));
        }
        let raw = self.map(&staging, total)?;
        // in usize: 32768-byte rows x 8192 x 16 is 2^32
        let mut out = Vec::with_capacity(row as usize * size.height as usize * depth as usize);
        for chunk in raw.chunks(padded as usize) {
            out.extend_from_slice(&chunk[..row as usize]);
        }
        Ok(out)
    }
}

/// Error scopes for all three of wgpu's filters (validation, out of memory,
/// internal), so that no error of a compile phase, a frame or a readback reaches wgpu's
/// uncaptured-error handler, which panics. Scopes pop in reverse order of
/// their pushes, also when dropped on an early return.
pub(crate) struct Scopes(Vec<wgpu::ErrorScopeGuard>);

impl Scopes {
    pub(crate) fn push(device: &wgpu::Device) -> Self {
        Self(vec![
            device.push_error_scope(wgpu::ErrorFilter::Internal),
            device.push_error_scope(wgpu::ErrorFilter::OutOfMemory),
            device.push_error_scope(wgpu::ErrorFilter::Validation),
        ])
    }

    /// Pops every scope; returns the error one caught (validation first).
    pub(crate) fn pop(mut self) -> Option<wgpu::Error> {
        let mut first = None;
        while let Some(g) = self.0.pop() {
            let e = pollster::block_on(g.pop());
            first = first.or(e);
        }
        first
    }
}

impl Drop for Scopes {
    fn drop(&mut self) {
        while let Some(g) = self.0.pop() {
            drop(g);
        }
    }
}
