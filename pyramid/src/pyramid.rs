//! The `pyramid` node.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu;
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Size, Slot,
    TextureDesc, TextureNeeds, TextureSlot,
};
use voxlight_voxel::slots::COVERAGE_MRT;

/// Full-resolution coverage, a 3D texture, `r32float` by default or `rgba16float`
/// (`unswizzle.format`) (talk: 360p x 16 greyscale slices),
/// written by [`UnswizzleNode`].
pub const COVERAGE: TextureSlot = Slot::new("coverage");
/// Blurred, downsampled coverage, a 3D texture, `r32float` by default or
/// `rgba16float` (`pyramid.format`), with up to [`LEVELS`] mips
/// (talk: 180p x 16, 90p x 8, 45p x 4): only as many as the running readers
/// state in their `TextureNeeds::min_mips` (all of them where it is a requested
/// output), so a reader that samples level `l` must state `ceil(l) + 1`.
pub const PYRAMID: TextureSlot = Slot::new("pyramid");
/// The most mip levels [`PYRAMID`] has.
pub const LEVELS: u32 = 3;

struct Step {
    bind_group: wgpu::BindGroup,
    groups: [u32; 3],
}

/// Texel format of the coverage volumes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CoverageFormat {
    /// One 32-bit float; trilinear filtering needs `FLOAT32_FILTERABLE`.
    #[default]
    R32float,
    /// RGBA16F with only red used: 2x the memory, filterable everywhere (GL).
    Rgba16float,
}

impl CoverageFormat {
    /// The wgpu format.
    pub fn format(self) -> wgpu::TextureFormat {
        match self {
            CoverageFormat::R32float => wgpu::TextureFormat::R32Float,
            CoverageFormat::Rgba16float => wgpu::TextureFormat::Rgba16Float,
        }
    }
    fn wgsl(self) -> &'static str {
        match self {
            CoverageFormat::R32float => "r32float",
            CoverageFormat::Rgba16float => "rgba16float",
        }
    }
}

/// Parameters of the pyramid node (and of [`UnswizzleNode`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PyramidParams {
    /// Texel format of the volume written (`r32float` or `rgba16float`).
    pub format: CoverageFormat,
}

impl Params for PyramidParams {}

/// Builds the coverage pyramid from the voxelization targets: level 0 is
/// unswizzled, blurred and downsampled in one pass (`level0.wgsl`), levels 1
/// and 2 are blurred and downsampled from the level below (`downsample.wgsl`).
#[derive(Default)]
pub struct PyramidNode {
    params: PyramidParams,
    steps: Vec<(wgpu::ComputePipeline, Step)>,
}

impl PyramidNode {
    /// A new node.
    pub fn new() -> Self {
        Self::default()
    }
}

fn groups(size: wgpu::Extent3d) -> [u32; 3] {
    [
        size.width.div_ceil(8),
        size.height.div_ceil(8),
        size.depth_or_array_layers,
    ]
}

fn mip_view(t: &wgpu::Texture, mip: u32) -> wgpu::TextureView {
    t.create_view(&wgpu::TextureViewDescriptor {
        label: Some("pyramid mip"),
        base_mip_level: mip,
        mip_level_count: Some(1),
        ..Default::default()
    })
}

/// The voxelization's 4 render targets: 4 layers of one RGBA16F 2D texture.
fn read_mrt(d: &mut Declare) {
    d.read_texture(
        COVERAGE_MRT,
        wgpu::TextureUsages::TEXTURE_BINDING,
        TextureNeeds::d2(wgpu::TextureFormat::Rgba16Float),
    );
}

fn volume(format: CoverageFormat, scale: [f32; 3], mips: u32) -> TextureDesc {
    TextureDesc {
        // 4 layers x 4 channels = 16 slices
        size: Size::Relative {
            of: COVERAGE_MRT.name(),
            scale,
        },
        format: format.format(),
        dimension: wgpu::TextureDimension::D3,
        mip_level_count: mips,
        usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
        // the pyramid builds only the levels its readers sample (all of them
        // where it is a requested output)
        mips_as_read: mips > 1,
    }
}

/// A compute pipeline from `src` with the volume format substituted, and
/// a bind group of `(input, output)`.
fn step(
    ctx: &PrepareCtx,
    node: &str,
    name: &str,
    src: &str,
    format: CoverageFormat,
    (input, output): (&wgpu::TextureView, &wgpu::TextureView),
    groups: [u32; 3],
) -> Result<(wgpu::ComputePipeline, Step), GraphError> {
    let device = ctx.device;
    let module = create_shader(device, node, name, &src.replace("r32float", format.wgsl()))?;
    let p = voxlight_graph::layout::compute_pipeline(device, name, None, &module, "main");
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(name),
        layout: &p.get_bind_group_layout(0),
        entries: &voxlight_graph::layout::entries([
            wgpu::BindingResource::TextureView(input),
            wgpu::BindingResource::TextureView(output),
        ]),
    });
    Ok((p, Step { bind_group, groups }))
}

fn mrt_view(ctx: &PrepareCtx) -> Result<wgpu::TextureView, GraphError> {
    Ok(ctx
        .res
        .texture(COVERAGE_MRT)?
        .create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        }))
}

fn record_steps(
    ctx: &mut RecordCtx,
    node: &str,
    steps: &[(wgpu::ComputePipeline, Step)],
) -> Result<(), GraphError> {
    if steps.is_empty() {
        return Err(GraphError::NotPrepared { node: node.into() });
    }
    for (p, s) in steps {
        let ts = ctx.compute_timestamps();
        let mut pass = ctx
            .encoder
            .begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(node),
                timestamp_writes: ts,
            });
        pass.set_pipeline(p);
        pass.set_bind_group(0, &s.bind_group, &[]);
        pass.dispatch_workgroups(s.groups[0], s.groups[1], s.groups[2]);
    }
    Ok(())
}

impl Node for PyramidNode {
    fn label(&self) -> &str {
        "pyramid"
    }
    fn technique(&self) -> &str {
        "unswizzle + blur/downsample"
    }
    fn declare(&self, d: &mut Declare) {
        read_mrt(d);
        d.write(PYRAMID, volume(self.params.format, [0.5, 0.5, 4.0], LEVELS));
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let pyramid = ctx.res.texture(PYRAMID)?;
        let fmt = self.params.format;
        let size = |mip| {
            pyramid
                .size()
                .mip_level_size(mip, wgpu::TextureDimension::D3)
        };
        let mut steps = Vec::new();
        // level 0: one invocation per texel and layer, writing the layer's 4 slices
        let s0 = size(0);
        steps.push(step(
            ctx,
            "pyramid",
            "level0.wgsl",
            crate::LEVEL0_WGSL,
            fmt,
            (&mrt_view(ctx)?, &mip_view(pyramid, 0)),
            [
                s0.width.div_ceil(8),
                s0.height.div_ceil(8),
                s0.depth_or_array_layers / 4,
            ],
        )?);
        for mip in 1..pyramid.mip_level_count() {
            steps.push(step(
                ctx,
                "pyramid",
                "downsample.wgsl",
                crate::DOWNSAMPLE_WGSL,
                fmt,
                (&mip_view(pyramid, mip - 1), &mip_view(pyramid, mip)),
                groups(size(mip)),
            )?);
        }
        self.steps = steps;
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        record_steps(ctx, "pyramid", &self.steps)
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "pyramid", key, value)
    }
}

/// Unpacks the voxelization targets into [`COVERAGE`], the full-resolution
/// volume (talk: 360p x 16 greyscale slices), clamped to [0, 1]. The lit frame
/// does not need it, since [`PyramidNode`] reads the targets itself; add this
/// node to a graph that reads `coverage` (a test, a debug view, a technique
/// of your own), and the graph culls it where nothing does.
#[derive(Default)]
pub struct UnswizzleNode {
    params: PyramidParams,
    steps: Vec<(wgpu::ComputePipeline, Step)>,
}

impl UnswizzleNode {
    /// A new node.
    pub fn new() -> Self {
        Self::default()
    }
}

impl Node for UnswizzleNode {
    fn label(&self) -> &str {
        "unswizzle"
    }
    fn declare(&self, d: &mut Declare) {
        read_mrt(d);
        d.write(COVERAGE, volume(self.params.format, [1.0, 1.0, 4.0], 1));
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let coverage = ctx.res.texture(COVERAGE)?;
        self.steps = vec![step(
            ctx,
            "unswizzle",
            "unswizzle.wgsl",
            crate::UNSWIZZLE_WGSL,
            self.params.format,
            (&mrt_view(ctx)?, &coverage.create_view(&Default::default())),
            groups(coverage.size()),
        )?];
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        record_steps(ctx, "unswizzle", &self.steps)
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "unswizzle", key, value)
    }
}

/// CPU unswizzle: `mrt` is RGBA texels of `layers` layers of `w x h`; returns
/// `w x h x 4*layers` coverage, x fastest, clamped to [0, 1].
pub fn unswizzle_cpu(mrt: &[f32], w: usize, h: usize, layers: usize) -> Vec<f32> {
    let mut out = vec![0.0; w * h * layers * 4];
    for z in 0..layers * 4 {
        let (layer, ch) = (z / 4, z % 4);
        for y in 0..h {
            for x in 0..w {
                out[(z * h + y) * w + x] = mrt[((layer * h + y) * w + x) * 4 + ch].clamp(0.0, 1.0);
            }
        }
    }
    out
}

/// CPU blur + downsample of one level, matching `level0.wgsl` (after the
/// unswizzle) and `downsample.wgsl`: `src` is `size` (x fastest); z is reduced when
/// `reduce_z`, which is every level but level 0. Returns the level and its size.
///
/// Level 0 (z kept) halves x and y to `n / 2` rounded to nearest, half up (the
/// graph's relative size 0.5: a coverage 641 wide gives 321); the later levels halve
/// every axis to `n / 2` rounded down, at least 1 (a mip chain). Destination texel
/// `j` of a reduced axis (source `n`, destination `m`) is centred at
/// `(j + 0.5) n / m` source texels, so every level spans the same texture space; the
/// `[1 3 3 1] / 8` taps lie one source texel apart around it, each the linear blend
/// of its two nearest texels (for an even `n` they land on texels `2j - 1 ..= 2j + 2`).
///
/// # Panics
///
/// If a side of `size` is 0 or `src` holds fewer than `size[0] * size[1] * size[2]`
/// values (a mirror for tests, called on volumes the caller made).
pub fn downsample_cpu(src: &[f32], size: [usize; 3], reduce_z: bool) -> (Vec<f32>, [usize; 3]) {
    let half = |n: usize| {
        if reduce_z {
            (n / 2).max(1)
        } else {
            n.div_ceil(2)
        }
    };
    let out_size = [
        half(size[0]),
        half(size[1]),
        if reduce_z { half(size[2]) } else { size[2] },
    ];
    let at = |x: i64, y: i64, z: i64| {
        let c = |v: i64, n: usize| v.clamp(0, n as i64 - 1) as usize;
        src[(c(z, size[2]) * size[1] + c(y, size[1])) * size[0] + c(x, size[0])]
    };
    // per destination texel of an axis: the first source texel and the weights of
    // the (up to) five texels read
    let axis = |n: usize, m: usize| -> Vec<(i64, Vec<f32>)> {
        (0..m)
            .map(|j| {
                let (i0, f) = first_tap(j, n, m);
                let taps = if f > 0.0 { 5 } else { 4 };
                (i0, (0..taps).map(|t| tap_weight(t, f)).collect())
            })
            .collect()
    };
    let ax = axis(size[0], out_size[0]);
    let ay = axis(size[1], out_size[1]);
    let az: Vec<(i64, Vec<f32>)> = if reduce_z {
        axis(size[2], out_size[2])
    } else {
        (0..size[2]).map(|z| (z as i64, vec![1.0])).collect()
    };
    let mut out = vec![0.0; out_size[0] * out_size[1] * out_size[2]];
    for (z, (z0, wz)) in az.iter().enumerate() {
        for (y, (y0, wy)) in ay.iter().enumerate() {
            for (x, (x0, wx)) in ax.iter().enumerate() {
                let mut sum = 0.0;
                for (tz, &cz) in wz.iter().enumerate() {
                    for (ty, &cy) in wy.iter().enumerate() {
                        for (tx, &cx) in wx.iter().enumerate() {
                            sum +=
                                cx * cy * cz * at(x0 + tx as i64, y0 + ty as i64, z0 + tz as i64);
                        }
                    }
                }
                out[(z * out_size[1] + y) * out_size[0] + x] = sum;
            }
        }
    }
    (out, out_size)
}

/// First source texel and blend fraction of destination texel `j` on an axis
/// reduced from `n` to `m` texels (as `first_tap` in `downsample.wgsl`, in f32).
fn first_tap(j: usize, n: usize, m: usize) -> (i64, f32) {
    let c = (j as f32 + 0.5) * n as f32 / m as f32;
    let q = c - 2.0;
    let i0 = q.floor();
    (i0 as i64, q - i0)
}

/// Weight of the `t`-th texel read: the blend of kernel taps `t - 1` and `t`.
fn tap_weight(t: usize, f: f32) -> f32 {
    const W4: [f32; 4] = [0.125, 0.375, 0.375, 0.125];
    let mut w = 0.0;
    if t < 4 {
        w += W4[t] * (1.0 - f);
    }
    if t > 0 {
        w += W4[t - 1] * f;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Texture-space centroid along x of a level of `size`.
    fn centroid_x(v: &[f32], size: [usize; 3]) -> f64 {
        let (mut m, mut mx) = (0.0f64, 0.0f64);
        for (i, &a) in v.iter().enumerate() {
            let x = i % size[0];
            m += a as f64;
            mx += a as f64 * (x as f64 + 0.5) / size[0] as f64;
        }
        mx / m
    }

    #[test]
    fn every_level_keeps_an_impulse_where_it_was_in_texture_space() {
        // odd sizes, where a destination texel's centre falls inside a source texel;
        // an impulse two or more texels from the edges (the clamp moves mass there);
        // level 0 (45 -> 23, rounded up) and the levels above (45 -> 22, rounded down)
        for reduce_z in [false, true] {
            for n in [9usize, 11, 45, 90] {
                let size = [n, 3, 1];
                let mut worst = 0.0f64;
                for k in 2..n - 2 {
                    let mut src = vec![0.0f32; n * 3];
                    src[n + k] = 1.0;
                    let (out, out_size) = downsample_cpu(&src, size, reduce_z);
                    let want = (k as f64 + 0.5) / n as f64;
                    let err = (centroid_x(&out, out_size) - want).abs() * n as f64;
                    worst = worst.max(err);
                }
                // in source texels; destination texels centred on 2j + 1 would drift
                // by up to one source texel towards the far edge (0.94 at n = 45
                // halved to 22)
                assert!(
                    worst < 0.1,
                    "n = {n}, reduce_z {reduce_z}: centroid off by {worst} source texels"
                );
            }
        }
    }

    #[test]
    fn a_constant_level_stays_constant_and_even_sizes_keep_the_four_taps() {
        let size = [45, 23, 5];
        let src = vec![0.625f32; 45 * 23 * 5];
        let (out, out_size) = downsample_cpu(&src, size, true);
        assert_eq!(out_size, [22, 11, 2]);
        assert!(out.iter().all(|&v| (v - 0.625).abs() < 1e-6), "{out:?}");
        // even: destination j reads source 2j - 1 ..= 2j + 2 with [1 3 3 1] / 8
        for j in 0..10 {
            assert_eq!(first_tap(j, 20, 10), (2 * j as i64 - 1, 0.0));
        }
        let w: Vec<f32> = (0..4).map(|t| tap_weight(t, 0.0)).collect();
        assert_eq!(w, [0.125, 0.375, 0.375, 0.125]);
    }
}
