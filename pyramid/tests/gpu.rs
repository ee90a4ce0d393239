//! GPU test: the unswizzle and the three pyramid levels against the same math on the
//! CPU.

use voxlight_graph::texel::{decode_f16, decode_f32, f16_to_f32, f32_to_f16};
use voxlight_graph::{
    wgpu, Declare, Gpu, Graph, GraphError, Node, PrepareCtx, RecordCtx, TextureDesc,
};
use voxlight_pyramid::{
    downsample_cpu, unswizzle_cpu, PyramidNode, UnswizzleNode, COVERAGE, LEVELS, PYRAMID,
};
use voxlight_voxel::slots::COVERAGE_MRT;

/// Writes fixed data into `coverage_mrt`, standing in for the voxelizer.
struct Upload {
    w: u32,
    h: u32,
    halves: Vec<u16>,
}

impl Node for Upload {
    fn label(&self) -> &str {
        "upload"
    }
    fn declare(&self, d: &mut Declare) {
        let mut desc = TextureDesc::d2(
            self.w,
            self.h,
            wgpu::TextureFormat::Rgba16Float,
            wgpu::TextureUsages::COPY_DST,
        );
        desc.size = voxlight_graph::Size::Absolute([self.w, self.h, 4]);
        d.write(COVERAGE_MRT, desc);
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let tex = ctx.res.texture(COVERAGE_MRT)?;
        ctx.queue.write_texture(
            tex.as_image_copy(),
            bytemuck::cast_slice(&self.halves),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(self.w * 8),
                rows_per_image: Some(self.h),
            },
            tex.size(),
        );
        Ok(())
    }
    fn record(&mut self, _: &mut RecordCtx) -> Result<(), GraphError> {
        Ok(())
    }
}

#[test]
fn pyramid_matches_cpu() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    // 90x46 -> 45x23 -> 22x11 -> 11x5: odd sizes from level 1 on, where the
    // taps fall between texels and clamp at the edges; 91x47 -> 46x24 ->
    // 23x12 -> 11x6: odd from the start, where level 0 rounds up
    for (w, h, last) in [(90, 46, [11, 5, 4]), (91, 47, [11, 6, 4])] {
        for format in ["r32float", "rgba16float"] {
            check(&gpu, format, w, h, last);
        }
    }
}

fn check(gpu: &Gpu, format: &str, w: u32, h: u32, last: [usize; 3]) {
    println!("format {format}, coverage {w}x{h}");
    let mut seed = 12345u32;
    let mut rnd = || {
        seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
        // values in [-0.25, 1.25] so the clamp in unswizzle is exercised
        (seed >> 8) as f32 / (1u32 << 24) as f32 * 1.5 - 0.25
    };
    let halves: Vec<u16> = (0..w * h * 4 * 4).map(|_| f32_to_f16(rnd())).collect();
    let mrt: Vec<f32> = halves.iter().map(|&x| f16_to_f32(x)).collect();

    let mut g = Graph::new();
    g.add(Upload { w, h, halves }).unwrap();
    g.add(PyramidNode::new()).unwrap();
    g.add(UnswizzleNode::new()).unwrap();
    g.set_param("pyramid.format", format).unwrap();
    g.set_param("unswizzle.format", format).unwrap();
    let mut cg = g
        .compile(gpu, &[PYRAMID.name(), COVERAGE.name()])
        .unwrap_or_else(|e| panic!("{e}"));
    cg.run(gpu).unwrap();

    let cpu_cov = unswizzle_cpu(&mrt, w as usize, h as usize, 4);
    let read = |slot, mip| {
        let raw = cg.read_texture(gpu, slot, mip).unwrap();
        if format == "r32float" {
            decode_f32(&raw)
        } else {
            decode_f16(&raw).chunks_exact(4).map(|t| t[0]).collect()
        }
    };
    // fp16 storage rounds to ~5e-4 relative
    let tol = if format == "r32float" { 1e-5 } else { 2e-3 };
    let gpu_cov = read(COVERAGE, 0);
    let err = max_diff(&cpu_cov, &gpu_cov);
    println!("unswizzle: max |gpu - cpu| = {err:e}");
    assert!(err < tol, "unswizzle differs by {err}");

    let (mut level, mut size) = (cpu_cov, [w as usize, h as usize, 16]);
    for mip in 0..LEVELS {
        let (next, nsize) = downsample_cpu(&level, size, mip > 0);
        let gpu_level = read(PYRAMID, mip);
        assert_eq!(gpu_level.len(), next.len(), "level {mip} size {nsize:?}");
        let err = max_diff(&next, &gpu_level);
        println!("pyramid level {mip} {nsize:?}: max |gpu - cpu| = {err:e}");
        assert!(err < tol, "level {mip} differs by {err}");
        (level, size) = (next, nsize);
    }
    assert_eq!(size, last);
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}
