//! The graph on a GPU: wgpu errors in `prepare`, in a frame and in readback come back
//! as typed errors (never through wgpu's default handler, which panics), and a node
//! touching a slot it did not declare is refused.

use voxlight_graph::{
    wgpu, Declare, Gpu, Graph, GraphError, Node, PrepareCtx, RecordCtx, TextureDesc, TextureSlot,
};

const VOL: TextureSlot = TextureSlot::new("vol");

#[derive(Clone, Copy, PartialEq)]
enum Fault {
    None,
    /// `prepare` creates an invalid texture (zero width).
    Prepare,
    /// `prepare` asks for a slot it never declared.
    Undeclared,
    /// `record` copies from a mip level that does not exist.
    Record,
}

struct Volume(Fault);

impl Node for Volume {
    fn label(&self) -> &str {
        "volume"
    }
    fn declare(&self, d: &mut Declare) {
        let mut desc = TextureDesc::d3(
            [8, 8, 4],
            wgpu::TextureFormat::Rgba16Float,
            wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        );
        desc.mip_level_count = 3;
        d.write(VOL, desc);
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        match self.0 {
            Fault::Prepare => {
                let _ = ctx.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some("zero-sized"),
                    size: wgpu::Extent3d {
                        width: 0,
                        height: 4,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: wgpu::TextureFormat::Rgba8Unorm,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                });
            }
            Fault::Undeclared => {
                ctx.res.texture(TextureSlot::new("elsewhere"))?;
            }
            _ => {
                // every mip its own bytes, so a readback of the wrong mip, rows or
                // layers shows
                let t = ctx.res.texture(VOL)?;
                for mip in 0..3 {
                    let bytes = pattern(mip);
                    let [w, h, d] = [8 >> mip, 8 >> mip, 4 >> mip];
                    ctx.queue.write_texture(
                        wgpu::TexelCopyTextureInfo {
                            texture: t,
                            mip_level: mip,
                            origin: wgpu::Origin3d::ZERO,
                            aspect: wgpu::TextureAspect::All,
                        },
                        &bytes,
                        wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(w * 8),
                            rows_per_image: Some(h),
                        },
                        wgpu::Extent3d {
                            width: w,
                            height: h,
                            depth_or_array_layers: d,
                        },
                    );
                }
            }
        }
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        if self.0 == Fault::Record {
            let t = ctx.res.texture(VOL)?;
            ctx.encoder.copy_texture_to_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: t,
                    mip_level: 7,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyTextureInfo {
                    texture: t,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d {
                    width: 1,
                    height: 1,
                    depth_or_array_layers: 1,
                },
            );
        }
        Ok(())
    }
}

/// Mip `mip`'s bytes as uploaded: each byte from its mip and index, so no two
/// mips, rows or layers hold the same bytes.
fn pattern(mip: u32) -> Vec<u8> {
    let texels = [256usize, 32, 4][mip as usize];
    (0..texels * 8)
        .map(|i| (i as u32 * 7 + mip * 101 + i as u32 / 251) as u8)
        .collect()
}

fn compile(gpu: &Gpu, fault: Fault) -> Result<voxlight_graph::CompiledGraph, GraphError> {
    let mut g = Graph::new();
    g.add(Volume(fault)).unwrap();
    g.compile(gpu, &[VOL.name()])
}

#[test]
fn readback_checks_the_mip_and_returns_every_level_it_has() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut cg = compile(&gpu, Fault::None).unwrap_or_else(|e| panic!("{e}"));
    cg.run(&gpu).unwrap_or_else(|e| panic!("{e}"));
    // 8 bytes per RGBA16F texel: 8x8x4, 4x4x2, 2x2x1, each as uploaded in prepare
    for mip in 0..3 {
        let bytes = cg.read_texture(&gpu, VOL, mip).unwrap();
        assert!(
            bytes == pattern(mip),
            "mip {mip}: read back other bytes than uploaded"
        );
    }
    for mip in [3, 40] {
        let e = cg.read_texture(&gpu, VOL, mip).unwrap_err();
        assert!(
            e.to_string()
                .contains(&format!("mip {mip} of a texture with 3 mip levels")),
            "{e}"
        );
    }
}

#[test]
fn wgpu_errors_in_prepare_and_in_a_frame_are_typed() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    match compile(&gpu, Fault::Prepare) {
        Err(GraphError::Pipeline { node, message }) => {
            assert_eq!(node, "volume");
            println!("prepare: {message}");
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("an invalid texture in prepare compiled"),
    }
    match compile(&gpu, Fault::Undeclared) {
        Err(GraphError::UndeclaredAccess { node, slot }) => {
            assert_eq!((node.as_str(), slot.as_str()), ("volume", "elsewhere"));
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("an undeclared slot was handed out"),
    }
    let mut cg = compile(&gpu, Fault::Record).unwrap_or_else(|e| panic!("{e}"));
    match cg.run(&gpu) {
        Err(GraphError::Frame { node, message }) => {
            // the device's error is traced to the node whose commands it refused
            assert_eq!(node.as_deref(), Some("volume"), "{message}");
            println!("frame: {message}");
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("a copy from a missing mip ran"),
    }
    // the device is still usable afterwards
    let mut ok = compile(&gpu, Fault::None).unwrap_or_else(|e| panic!("{e}"));
    ok.run(&gpu).unwrap_or_else(|e| panic!("{e}"));
}

/// Writes a 3D texture of `0`'s extent.
struct Big([u32; 3]);

impl Node for Big {
    fn label(&self) -> &str {
        "big"
    }
    fn declare(&self, d: &mut Declare) {
        d.write(
            VOL,
            TextureDesc::d3(
                self.0,
                wgpu::TextureFormat::R8Unorm,
                wgpu::TextureUsages::TEXTURE_BINDING,
            ),
        );
    }
    fn prepare(&mut self, _: &PrepareCtx) -> Result<(), GraphError> {
        Ok(())
    }
    fn record(&mut self, _: &mut RecordCtx) -> Result<(), GraphError> {
        Ok(())
    }
}

#[test]
fn a_texture_past_the_device_limits_names_slot_writer_and_limit() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let max = gpu.device.limits().max_texture_dimension_3d;
    let mut g = Graph::new();
    g.add(Big([4, max + 1, 4])).unwrap();
    match g.compile(&gpu, &[VOL.name()]) {
        Err(e @ GraphError::BadSize { .. }) => assert_eq!(
            e.to_string(),
            format!(
                "slot `vol` (written by `big`) has a bad size: its height {} is more than this device's max_texture_dimension_3d ({max})",
                max + 1
            )
        ),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("a texture past the limit was allocated"),
    }
}

const BUF: voxlight_graph::BufferSlot = voxlight_graph::BufferSlot::new("buf");

/// Writes a buffer of `0` bytes.
struct BigBuffer(u64);

impl Node for BigBuffer {
    fn label(&self) -> &str {
        "bigbuffer"
    }
    fn declare(&self, d: &mut Declare) {
        d.write(
            BUF,
            voxlight_graph::BufferDesc {
                size: self.0,
                usage: wgpu::BufferUsages::STORAGE,
            },
        );
    }
    fn prepare(&mut self, _: &PrepareCtx) -> Result<(), GraphError> {
        Ok(())
    }
    fn record(&mut self, _: &mut RecordCtx) -> Result<(), GraphError> {
        Ok(())
    }
}

#[test]
fn a_buffer_past_the_device_limit_or_u64_names_slot_and_writer() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let max = gpu.device.limits().max_buffer_size;
    for (size, why) in [
        (
            max + 1,
            format!(
                "its size {} bytes is more than this device's max_buffer_size ({max})",
                max + 1
            ),
        ),
        (
            u64::MAX - 1,
            format!("its size {} bytes overflows", u64::MAX - 1),
        ),
    ] {
        let mut g = Graph::new();
        g.add(BigBuffer(size)).unwrap();
        match g.compile(&gpu, &[BUF.name()]) {
            Err(GraphError::BadSize { slot, node, why: w }) => {
                assert_eq!((slot.as_str(), node.as_str(), w), ("buf", "bigbuffer", why))
            }
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("a buffer of {size} bytes was allocated"),
        }
    }
}

/// Writes `vol` at the width its string parameter gives.
struct Sized {
    p: SizedParams,
}

#[derive(Clone, serde::Serialize, serde::Deserialize)]
struct SizedParams {
    width: String,
}

impl voxlight_graph::params::Params for SizedParams {
    fn validate(&self) -> Result<(), String> {
        self.width
            .parse::<u32>()
            .map(|_| ())
            .map_err(|e| format!("width: {e}"))
    }
}

impl Node for Sized {
    fn label(&self) -> &str {
        "sized"
    }
    fn declare(&self, d: &mut Declare) {
        let w = self.p.width.parse().unwrap_or(1);
        d.write(
            VOL,
            TextureDesc::d2(
                w,
                4,
                wgpu::TextureFormat::Rgba8Unorm,
                wgpu::TextureUsages::TEXTURE_BINDING,
            ),
        );
    }
    fn prepare(&mut self, _: &PrepareCtx) -> Result<(), GraphError> {
        Ok(())
    }
    fn record(&mut self, _: &mut RecordCtx) -> Result<(), GraphError> {
        Ok(())
    }
    fn params(&self) -> serde_json::Value {
        voxlight_graph::params::to_value(&self.p)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), voxlight_graph::ParamError> {
        voxlight_graph::params::set(&mut self.p, "sized", key, value)
    }
}

#[test]
fn a_refused_change_after_compile_sets_a_string_parameter_back() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut g = Graph::new();
    g.add(Sized {
        p: SizedParams { width: "16".into() },
    })
    .unwrap();
    let mut cg = g
        .compile(&gpu, &[VOL.name()])
        .unwrap_or_else(|e| panic!("{e}"));
    // "16" as a bare word would parse as the number 16, which a string field refuses:
    // the old value must go back as the string it was
    let e = cg.set_param("sized.width", "\"8\"").unwrap_err();
    assert!(
        e.to_string()
            .contains("set it before the graph is compiled"),
        "{e}"
    );
    assert!(!e.to_string().contains("could not be set back"), "{e}");
    assert_eq!(cg.params()["sized"]["width"], "16");
    cg.run(&gpu).unwrap_or_else(|e| panic!("{e}"));
}
