//! The `aa` node: morphological anti-aliasing of the linear HDR frame (talk: "no MSAA
//! (MLAA instead)"), or a plain copy where it is off.
//!
//! MLAA finds the colour discontinuities of the finished frame, follows each
//! horizontal and vertical edge line to its two ends, reads from the crossing edges
//! there which way the silhouette turns (up, down, or not at all), and draws the
//! line the staircase stands for: from the midpoint of each end's crossing edge to
//! the middle of the edge line. Each pixel along the line then takes, from its
//! neighbour across the edge, the fraction of its area that the line gives to the
//! neighbour's side. Three full-screen passes, as in the CPU version here:
//!
//! 1. **edges** ([`AA_EDGES`]): a pixel's left and top edge are set where the
//!    perceptual luma `sqrt(L / (1 + L))` (`L` the linear luminance) differs from the
//!    left and upper neighbour's by more than `threshold`.
//! 2. **weights** ([`AA_WEIGHTS`]): for a pixel's top edge, the search runs left and
//!    right along the row while the neighbours' top edges are set (at most
//!    `max_search` pixels each way), and the line's height at each end is `+1/2`
//!    where a crossing edge rises into the upper row, `-1/2` where it drops into the
//!    lower one, and 0 where there is none (or both, or the search stopped). A
//!    crossing edge counts only where it is one pixel long, a staircase's step: one
//!    that goes on is a corner of the shape (a box's, say), which stays sharp
//!    instead of being rounded off, as the original split-at-the-middle MLAA does. The
//!    line's exact area over the pixel's span gives two weights: how much of the upper
//!    pixel this one takes (the line below the edge) and how much of this one the
//!    upper takes (the line above it). The left edge likewise, along the column.
//! 3. **blend**: each pixel mixes in its four neighbours by the weights of the edges
//!    between them (scaled down where they add past 1).
//!
//! This is a variant of Reshetov's 2009 MLAA in its split-at-the-middle form: the
//! corner rule above is not in the original, and the area is integrated in the
//! shader instead of read from a precomputed texture.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Slot, TextureDesc,
    TextureSlot,
};

use crate::fullscreen::{pass, pipeline};

/// The anti-aliased linear HDR frame (RGBA16F), what the standard frame tonemaps.
pub const HDR_AA: TextureSlot = Slot::new("hdr_aa");
/// MLAA's edges: r the pixel's left edge, g its top edge (RGBA8, 0 or 1).
pub const AA_EDGES: TextureSlot = Slot::new("aa_edges");
/// MLAA's blend weights per pixel (RGBA16F): r how much of the upper neighbour the
/// pixel takes, g how much of the pixel the upper neighbour takes, b and a the same
/// for the left neighbour.
pub const AA_WEIGHTS: TextureSlot = Slot::new("aa_weights");

/// Rec. 709 luminance weights.
const LUMA: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// Parameters of the MLAA node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlaaParams {
    /// An edge is where the perceptual luma (`sqrt(L / (1 + L))`, 0 to 1) of
    /// neighbours differs by more than this. Default 0.05.
    pub threshold: f32,
    /// Most pixels an edge line is followed each way from a pixel (1..=64). A longer
    /// line is treated as ending there without a turn. Default 16.
    pub max_search: u32,
}

impl Default for MlaaParams {
    fn default() -> Self {
        MlaaParams {
            threshold: 0.05,
            max_search: 16,
        }
    }
}

impl Params for MlaaParams {
    fn validate(&self) -> Result<(), String> {
        if !(self.threshold > 0.0 && self.threshold <= 1.0) {
            return Err("threshold must be in (0, 1]".into());
        }
        if !(1..=64).contains(&self.max_search) {
            return Err("max_search must be in 1..=64".into());
        }
        Ok(())
    }
}

/// The perceptual luma MLAA compares: `sqrt(L / (1 + L))` of the luminance `L`,
/// computed as `sqrt(1 - 1 / (1 + L))` so an infinite `L` gives 1 (negative and NaN
/// luminance count as 0).
pub fn perceptual_luma(c: [f32; 3]) -> f32 {
    let l = c[0] * LUMA[0] + c[1] * LUMA[1] + c[2] * LUMA[2];
    let l = if l > 0.0 { l } else { 0.0 };
    (1.0 - 1.0 / (1.0 + l)).sqrt()
}

/// The area, over `[a, b]`, between the edge line and a silhouette line of height
/// `h(t)` linear from `h(a) = ha` to `h(b) = hb` (one sign on the span): the part
/// above the edge and the part below it.
fn span_area(a: f32, b: f32, ha: f32, hb: f32) -> (f32, f32) {
    let area = 0.5 * (ha + hb) * (b - a);
    if area >= 0.0 {
        (area, 0.0)
    } else {
        (0.0, -area)
    }
}

/// The area above and below the edge line that the silhouette line of an edge of
/// `len` pixels, with heights `h0` and `h1` at its two ends, encloses over the pixel
/// `i` pixels from its first end (`t` in `[i, i + 1]`). The line runs from `(0, h0)`
/// to `(len / 2, 0)` and on to `(len, h1)`.
pub fn edge_area(i: f32, len: f32, h0: f32, h1: f32) -> (f32, f32) {
    let m = 0.5 * len;
    let h = |t: f32| {
        if t < m {
            h0 * (1.0 - t / m)
        } else {
            h1 * (t / m - 1.0)
        }
    };
    let (a, b) = (i, i + 1.0);
    if a < m && m < b {
        let (u0, d0) = span_area(a, m, h(a), 0.0);
        let (u1, d1) = span_area(m, b, 0.0, h(b));
        (u0 + u1, d0 + d1)
    } else {
        span_area(a, b, h(a), h(b))
    }
}

/// What [`mlaa_cpu`] computes, per pixel (x fastest).
#[derive(Clone, Debug, PartialEq)]
pub struct Mlaa {
    /// `[left, top]` edge flags ([`AA_EDGES`]).
    pub edges: Vec<[bool; 2]>,
    /// The blend weights ([`AA_WEIGHTS`]).
    pub weights: Vec<[f32; 4]>,
    /// The blended image ([`HDR_AA`]).
    pub image: Vec<[f32; 4]>,
}

/// MLAA on the CPU, as the node computes it: `image` RGBA, `width x height`, x
/// fastest.
pub fn mlaa_cpu(image: &[[f32; 4]], width: u32, height: u32, params: &MlaaParams) -> Mlaa {
    let (w, h) = (width as i64, height as i64);
    let at = |x: i64, y: i64| (y * w + x) as usize;
    let luma: Vec<f32> = image
        .iter()
        .map(|p| perceptual_luma([p[0], p[1], p[2]]))
        .collect();
    let edges: Vec<[bool; 2]> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let l = luma[at(x, y)];
            let left = x > 0 && (l - luma[at(x - 1, y)]).abs() > params.threshold;
            let top = y > 0 && (l - luma[at(x, y - 1)]).abs() > params.threshold;
            [left, top]
        })
        .collect();
    // edge flag `k` (0 left, 1 top) of pixel (x, y); false outside the image
    let e = |x: i64, y: i64, k: usize| x >= 0 && y >= 0 && x < w && y < h && edges[at(x, y)][k];
    let n = params.max_search as i64;
    let mut weights = vec![[0.0f32; 4]; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let mut out = [0.0f32; 4];
            if e(x, y, 1) {
                // the top edge's line along the row
                let (mut l, mut r) = (0, 0);
                while l < n && e(x - l - 1, y, 1) {
                    l += 1;
                }
                while r < n && e(x + r + 1, y, 1) {
                    r += 1;
                }
                let (x0, x1) = (x - l, x + r);
                // a crossing edge rising into the upper row (+) or dropping into
                // this one (-); none where the search stopped on a longer line
                let turn = |cx: i64, open: bool| -> f32 {
                    if !open {
                        return 0.0;
                    }
                    // a staircase's step is one pixel high; a crossing edge that goes
                    // on is a corner of the shape, kept sharp
                    let up = e(cx, y - 1, 0) && !e(cx, y - 2, 0);
                    let down = e(cx, y, 0) && !e(cx, y + 1, 0);
                    0.5 * (up as i32 - down as i32) as f32
                };
                let h0 = turn(x0, !e(x0 - 1, y, 1));
                let h1 = turn(x1 + 1, !e(x1 + 1, y, 1));
                let (up, down) = edge_area(l as f32, (l + r + 1) as f32, h0, h1);
                // the line below the edge: this pixel takes the upper's colour there
                out[0] = down;
                out[1] = up;
            }
            if e(x, y, 0) {
                // the left edge's line along the column
                let (mut t, mut b) = (0, 0);
                while t < n && e(x, y - t - 1, 0) {
                    t += 1;
                }
                while b < n && e(x, y + b + 1, 0) {
                    b += 1;
                }
                let (y0, y1) = (y - t, y + b);
                // a crossing edge turning into the left column (+) or into this one (-)
                let turn = |cy: i64, open: bool| -> f32 {
                    if !open {
                        return 0.0;
                    }
                    let left = e(x - 1, cy, 1) && !e(x - 2, cy, 1);
                    let right = e(x, cy, 1) && !e(x + 1, cy, 1);
                    0.5 * (left as i32 - right as i32) as f32
                };
                let h0 = turn(y0, !e(x, y0 - 1, 0));
                let h1 = turn(y1 + 1, !e(x, y1 + 1, 0));
                let (left, right) = edge_area(t as f32, (t + b + 1) as f32, h0, h1);
                out[2] = right;
                out[3] = left;
            }
            weights[at(x, y)] = out;
        }
    }
    let wt = |x: i64, y: i64, k: usize| {
        if x >= 0 && y >= 0 && x < w && y < h {
            weights[at(x, y)][k]
        } else {
            0.0
        }
    };
    let px = |x: i64, y: i64| image[at(x.clamp(0, w - 1), y.clamp(0, h - 1))];
    let blended = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let taps = [
                (wt(x, y, 0), px(x, y - 1)),
                (wt(x, y + 1, 1), px(x, y + 1)),
                (wt(x, y, 2), px(x - 1, y)),
                (wt(x + 1, y, 3), px(x + 1, y)),
            ];
            let total: f32 = taps.iter().map(|t| t.0).sum();
            let s = if total > 1.0 { 1.0 / total } else { 1.0 };
            let c = px(x, y);
            let mut out = c.map(|v| v * (1.0 - total * s));
            for (wgt, n) in taps {
                for ch in 0..4 {
                    out[ch] += wgt * s * n[ch];
                }
            }
            out
        })
        .collect();
    Mlaa {
        edges,
        weights,
        image: blended,
    }
}

use crate::MLAA_WGSL;

fn hdr_aa_desc(input: TextureSlot, format: wgpu::TextureFormat) -> TextureDesc {
    crate::fullscreen::same_size(input, format)
}

struct MlaaPrepared {
    edges: (wgpu::RenderPipeline, wgpu::BindGroup),
    weights: (wgpu::RenderPipeline, wgpu::BindGroup),
    blend: (wgpu::RenderPipeline, wgpu::BindGroup),
    uniform: wgpu::Buffer,
}

/// Morphological anti-aliasing of an HDR slot (RGBA16F; the fog node's output in the
/// standard frame) into [`HDR_AA`], through [`AA_EDGES`] and [`AA_WEIGHTS`]. Labelled
/// `aa`, technique `mlaa`; [`AaOff`] stands in for it.
pub struct MlaaNode {
    input: TextureSlot,
    params: MlaaParams,
    prepared: Option<MlaaPrepared>,
}

impl MlaaNode {
    /// MLAA of `input`, with default parameters.
    pub fn reading(input: TextureSlot) -> Self {
        MlaaNode {
            input,
            params: MlaaParams::default(),
            prepared: None,
        }
    }

    fn uniform(&self) -> [f32; 4] {
        [
            self.params.threshold,
            self.params.max_search as f32,
            0.0,
            0.0,
        ]
    }
}

fn bind_group(
    device: &wgpu::Device,
    pipeline: &wgpu::RenderPipeline,
    label: &str,
    entries: &[(u32, wgpu::BindingResource)],
) -> wgpu::BindGroup {
    crate::fullscreen::bind_group(device, &pipeline.get_bind_group_layout(0), label, entries)
}

impl Node for MlaaNode {
    fn label(&self) -> &str {
        "aa"
    }
    fn technique(&self) -> &str {
        "MLAA"
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::TextureFormat as F;
        d.read_texture(
            self.input,
            wgpu::TextureUsages::TEXTURE_BINDING,
            crate::HDR_TARGET,
        );
        d.write(AA_EDGES, hdr_aa_desc(self.input, F::Rgba8Unorm))
            .write(AA_WEIGHTS, hdr_aa_desc(self.input, F::Rgba16Float))
            .write(HDR_AA, hdr_aa_desc(self.input, F::Rgba16Float));
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        use wgpu::BindingResource as R;
        use wgpu::TextureFormat as F;
        let device = ctx.device;
        let module = create_shader(device, "aa", "mlaa.wgsl", MLAA_WGSL)?;
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("aa params"),
            contents: bytemuck::cast_slice(&self.uniform()),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let hdr = ctx.res.view(self.input)?;
        let edges_view = ctx.res.view(AA_EDGES)?;
        let weights_view = ctx.res.view(AA_WEIGHTS)?;
        let p_edges = pipeline(device, &module, "fs_edges", F::Rgba8Unorm);
        let p_weights = pipeline(device, &module, "fs_weights", F::Rgba16Float);
        let p_blend = pipeline(device, &module, "fs_blend", F::Rgba16Float);
        let u = || R::Buffer(uniform.as_entire_buffer_binding());
        let g_edges = bind_group(
            device,
            &p_edges,
            "aa edges",
            &[(0, R::TextureView(hdr)), (3, u())],
        );
        let g_weights = bind_group(
            device,
            &p_weights,
            "aa weights",
            &[
                (0, R::TextureView(hdr)),
                (1, R::TextureView(edges_view)),
                (3, u()),
            ],
        );
        let g_blend = bind_group(
            device,
            &p_blend,
            "aa blend",
            &[(0, R::TextureView(hdr)), (2, R::TextureView(weights_view))],
        );
        self.prepared = Some(MlaaPrepared {
            edges: (p_edges, g_edges),
            weights: (p_weights, g_weights),
            blend: (p_blend, g_blend),
            uniform,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared { node: "aa".into() });
        };
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::cast_slice(&self.uniform()));
        pass(ctx, "aa edges", AA_EDGES, &p.edges.0, &p.edges.1)?;
        pass(ctx, "aa weights", AA_WEIGHTS, &p.weights.0, &p.weights.1)?;
        pass(ctx, "aa blend", HDR_AA, &p.blend.0, &p.blend.1)
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "aa", key, value)
    }
}

/// The `aa` node switched off (technique `none`): copies its input to [`HDR_AA`]
/// unchanged, in one full-screen pass.
pub struct AaOff {
    input: TextureSlot,
    prepared: Option<(wgpu::RenderPipeline, wgpu::BindGroup)>,
}

impl AaOff {
    /// A copy of `input` into [`HDR_AA`].
    pub fn reading(input: TextureSlot) -> Self {
        AaOff {
            input,
            prepared: None,
        }
    }
}

impl Node for AaOff {
    fn label(&self) -> &str {
        "aa"
    }
    fn technique(&self) -> &str {
        "off, a copy"
    }
    fn declare(&self, d: &mut Declare) {
        d.read_texture(
            self.input,
            wgpu::TextureUsages::TEXTURE_BINDING,
            crate::HDR_TARGET,
        );
        d.write(
            HDR_AA,
            hdr_aa_desc(self.input, wgpu::TextureFormat::Rgba16Float),
        );
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        let device = ctx.device;
        let module = create_shader(device, "aa", "mlaa.wgsl", MLAA_WGSL)?;
        let p = pipeline(device, &module, "fs_copy", wgpu::TextureFormat::Rgba16Float);
        let g = bind_group(
            device,
            &p,
            "aa copy",
            &[(
                0,
                wgpu::BindingResource::TextureView(ctx.res.view(self.input)?),
            )],
        );
        self.prepared = Some((p, g));
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some((p, g)) = &self.prepared else {
            return Err(GraphError::NotPrepared { node: "aa".into() });
        };
        pass(ctx, "aa copy", HDR_AA, p, g)
    }
    fn params(&self) -> serde_json::Value {
        serde_json::Value::Object(Default::default())
    }
    fn set_param(&mut self, key: &str, _value: &str) -> Result<(), ParamError> {
        Err(ParamError::UnknownKey {
            key: format!("aa.{key}"),
            valid: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A white half-plane under the line `y = y0 + slope x` (image y down) on black,
    /// `w x h`: sampled at pixel centres (aliased), and as the exact fraction of each
    /// pixel under the line (64 x 64 samples per pixel).
    fn half_plane(w: u32, h: u32, y0: f32, slope: f32) -> (Vec<[f32; 4]>, Vec<f32>) {
        let inside = |x: f32, y: f32| y > y0 + slope * x;
        let mut aliased = Vec::new();
        let mut exact = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let (fx, fy) = (x as f32, y as f32);
                let c = inside(fx + 0.5, fy + 0.5) as u32 as f32;
                aliased.push([c, c, c, 1.0]);
                let n = 64;
                let mut hit = 0;
                for j in 0..n {
                    for i in 0..n {
                        let sx = fx + (i as f32 + 0.5) / n as f32;
                        let sy = fy + (j as f32 + 0.5) / n as f32;
                        hit += inside(sx, sy) as u32;
                    }
                }
                exact.push(hit as f32 / (n * n) as f32);
            }
        }
        (aliased, exact)
    }

    fn rmse(a: &[[f32; 4]], b: &[f32]) -> f32 {
        let s: f32 = a.iter().zip(b).map(|(p, t)| (p[0] - t).powi(2)).sum();
        (s / a.len() as f32).sqrt()
    }

    #[test]
    fn edge_area_integrates_the_split_line() {
        // an L of 4 pixels rising by 1/2 at its first end: the line from (0, 0.5) to
        // (2, 0), triangles of area 0.5 * 2 * 0.5 = 0.5 in all
        let areas: Vec<(f32, f32)> = (0..4).map(|i| edge_area(i as f32, 4.0, 0.5, 0.0)).collect();
        assert_eq!(areas, [(0.375, 0.0), (0.125, 0.0), (0.0, 0.0), (0.0, 0.0)]);
        // a Z of 3 pixels: up at one end, down at the other, the middle pixel split
        let mid = edge_area(1.0, 3.0, 0.5, -0.5);
        assert!((mid.0 - 1.0 / 24.0).abs() < 1e-7 && (mid.1 - 1.0 / 24.0).abs() < 1e-7);
        // no turn at either end: nothing to blend
        assert_eq!(edge_area(2.0, 5.0, 0.0, 0.0), (0.0, 0.0));
    }

    /// Measured: MLAA leaves 0.14 to 0.54 of the aliased RMSE over eight slopes.
    #[test]
    fn mlaa_brings_aliased_edges_to_their_pixel_coverage() {
        let p = MlaaParams::default();
        for (y0, slope) in [
            (20.5, 0.125),
            (10.3, 0.3),
            (5.2, -0.2),
            (15.2, 0.2),
            (25.1, -0.3),
            (-40.0, 3.0),
            (70.0, -5.0),
            (-60.0, 4.0),
        ] {
            let (w, h) = (48, 40);
            let (aliased, exact) = half_plane(w, h, y0, slope);
            let aa = mlaa_cpu(&aliased, w, h, &p).image;
            let (before, after) = (rmse(&aliased, &exact), rmse(&aa, &exact));
            println!(
                "slope {slope}: RMSE against pixel coverage {before:.4} aliased, {after:.4} with MLAA"
            );
            assert!(
                after <= 0.7 * before,
                "slope {slope}: {after} against {before}"
            );
        }
    }

    #[test]
    fn straight_edges_along_the_pixel_grid_are_left_alone() {
        // a band across the whole image, each way: every edge line runs to the image's
        // border without turning, so nothing blends (only a one-pixel crossing edge,
        // a staircase's step, turns a line; longer ones are corners, kept sharp)
        let (w, h) = (16u32, 12u32);
        for across in [true, false] {
            let img: Vec<[f32; 4]> = (0..w * h)
                .map(|i| {
                    let (x, y) = (i % w, i / w);
                    let on = if across {
                        (2..7).contains(&y)
                    } else {
                        (3..9).contains(&x)
                    };
                    let c = on as u32 as f32;
                    [c, 0.5 * c, 0.0, 1.0]
                })
                .collect();
            let Mlaa {
                edges, image: aa, ..
            } = mlaa_cpu(&img, w, h, &MlaaParams::default());
            let want = if across { 2 * w } else { 2 * h } as usize;
            assert_eq!(edges.iter().filter(|e| e[0] || e[1]).count(), want);
            let changed = aa.iter().zip(&img).filter(|(a, b)| a != b).count();
            assert_eq!(changed, 0, "band across {across}: {changed} pixels changed");
        }
    }
}
