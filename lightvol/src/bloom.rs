//! The `bloom` node: the frame's brightest light spread around it.
//!
//! The talk blurs its fog "with a separable gaussian blur (also used for bloom)" at
//! 160p, "then we comp it with our bloom buffer". Here the light above `threshold`
//! (`max(c - threshold, 0)` per channel) is averaged down to a buffer `height` rows
//! tall (160, the fog's; at most the frame's), each low pixel the area-weighted mean
//! of the frame over its square (a box filter, which loses and gains no light); blurred there by a separable gaussian; and added back over the
//! frame, `hdr + strength * bloom`, the buffer upsampled bilinearly. The box
//! filter and the bilinear upsampling spread the light too (by about `(s^2 - 1) / 12`
//! and `(s^2 - 1) / 6` of variance beyond the frame's own pixels, `s` frame pixels to
//! a low pixel), so the blur at low resolution has the standard deviation
//! `sqrt(sigma^2 - (s^2 - 1) / 4)` frame pixels (at least `s / 2`), and the whole
//! spreads about as far as a gaussian of `sigma` frame pixels would, where `sigma` is
//! at least about `0.7 s` (a smaller spread cannot be had from so coarse a buffer: a
//! 2160-row frame's default 160 rows spread at least 9.5 frame pixels; raise
//! `height` for a narrower bloom). That gaussian at
//! full resolution is [`bloom_exact`], the ground truth the node's approximation is
//! measured against; [`bloom_cpu`] is the node itself on the CPU. With `strength` 0
//! (the default: bloom is a look, not light the reference renders) the node copies.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Slot, TextureSlot,
};

/// The frame with its bloom (RGBA16F, the input's size).
pub const HDR_BLOOM: TextureSlot = Slot::new("hdr_bloom");

/// The shader (needs nothing before it).
pub const BLOOM_WGSL: &str = include_str!("shaders/bloom.wgsl");

/// Parameters of the bloom (`--set bloom.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BloomParams {
    /// How much of the blurred light is added. Default 0 (off: a copy); [0, 16].
    pub strength: f32,
    /// Light above this, per channel, blooms. Default 1; [0, 1e6].
    pub threshold: f32,
    /// The spread's standard deviation in frame pixels. Default 8; [1, 64].
    pub sigma: f32,
    /// Rows of the low-resolution buffer (at most the frame's, at least a 32nd of
    /// them). Default 160 (the talk's 160p); 1..=8192.
    pub height: u32,
}

impl Default for BloomParams {
    fn default() -> Self {
        BloomParams {
            strength: 0.0,
            threshold: 1.0,
            sigma: 8.0,
            height: 160,
        }
    }
}

impl Params for BloomParams {
    fn validate(&self) -> Result<(), String> {
        if !(self.strength >= 0.0 && self.strength <= 16.0) {
            return Err("strength must be in [0, 16]".into());
        }
        if !(self.threshold >= 0.0 && self.threshold <= 1e6) {
            return Err("threshold must be in [0, 1e6]".into());
        }
        if !(self.sigma >= 1.0 && self.sigma <= 64.0) {
            return Err("sigma must be in [1, 64] pixels".into());
        }
        if !(1..=8192).contains(&self.height) {
            return Err("height must be in 1..=8192 rows".into());
        }
        Ok(())
    }
}

/// The low-resolution buffer of a frame of `size` pixels: `height` rows (at most the
/// frame's, and at least a 32nd of them, so that a low pixel averages at most 32 x 32
/// of the frame's) and as many columns as keep the frame's aspect (at least 1).
pub fn bloom_size(size: [u32; 2], params: &BloomParams) -> [u32; 2] {
    let rows = size[1].max(1);
    let h = params.height.clamp(rows.div_ceil(32), rows);
    let w = ((size[0] as f64 * h as f64 / rows as f64).round() as u32).clamp(1, size[0].max(1));
    [w, h]
}

/// The gaussian's standard deviation and radius in taps at the low resolution
/// `low` of a frame `full` rows tall.
pub fn bloom_kernel(full: u32, low: u32, params: &BloomParams) -> (f32, u32) {
    let s = full as f32 / low as f32;
    let sigma = (params.sigma * params.sigma - (s * s - 1.0) / 4.0)
        .max(s * s / 4.0)
        .sqrt()
        / s;
    (sigma, (3.0 * sigma).ceil() as u32)
}

fn bright(c: [f32; 4], threshold: f32) -> [f32; 3] {
    [
        (c[0] - threshold).max(0.0),
        (c[1] - threshold).max(0.0),
        (c[2] - threshold).max(0.0),
    ]
}

/// A separable gaussian of standard deviation `sigma` and radius `r` taps over
/// `img` (`w x h`), its weights renormalised over the taps inside.
fn gaussian(img: &[[f32; 3]], w: usize, h: usize, sigma: f32, r: i64) -> Vec<[f32; 3]> {
    // the weights, as the shader computes each
    let weights: Vec<f32> = (-r..=r)
        .map(|k| (-((k * k) as f32) / (2.0 * sigma * sigma)).exp())
        .collect();
    let pass = |src: &[[f32; 3]], dx: i64, dy: i64| -> Vec<[f32; 3]> {
        let mut out = vec![[0.0f32; 3]; w * h];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let (mut sum, mut ws) = ([0.0f32; 3], 0.0f32);
                for k in -r..=r {
                    let (qx, qy) = (x + dx * k, y + dy * k);
                    if qx < 0 || qy < 0 || qx >= w as i64 || qy >= h as i64 {
                        continue;
                    }
                    let wk = weights[(k + r) as usize];
                    let c = src[qy as usize * w + qx as usize];
                    for ch in 0..3 {
                        sum[ch] += c[ch] * wk;
                    }
                    ws += wk;
                }
                out[y as usize * w + x as usize] = sum.map(|v| v / ws);
            }
        }
        out
    };
    let xs = pass(img, 1, 0);
    pass(&xs, 0, 1)
}

/// The node's bloom on the CPU: `hdr` (RGBA, x fastest, y down) of `size` pixels
/// (`hdr.len()` must be `width * height`).
pub fn bloom_cpu(hdr: &[[f32; 4]], size: [u32; 2], params: &BloomParams) -> Vec<[f32; 4]> {
    if params.strength == 0.0 {
        return hdr.to_vec();
    }
    let [lw, lh] = bloom_size(size, params);
    let (w, h) = (size[0], size[1]);
    let (sx, sy) = (w as f32 / lw as f32, h as f32 / lh as f32);
    let overlap = |x: f32, i: f32, s: f32| ((x + 1.0).min((i + 1.0) * s) - x.max(i * s)).max(0.0);
    let mut low = vec![[0.0f32; 3]; (lw * lh) as usize];
    for j in 0..lh {
        for i in 0..lw {
            let (fi, fj) = (i as f32, j as f32);
            let (x0, x1) = (
                (fi * sx).floor() as u32,
                (((fi + 1.0) * sx).ceil() as u32).min(w),
            );
            let (y0, y1) = (
                (fj * sy).floor() as u32,
                (((fj + 1.0) * sy).ceil() as u32).min(h),
            );
            let mut sum = [0.0f32; 3];
            for y in y0..y1 {
                let wy = overlap(y as f32, fj, sy);
                for x in x0..x1 {
                    let wk = overlap(x as f32, fi, sx) * wy;
                    let b = bright(hdr[(y * w + x) as usize], params.threshold);
                    for c in 0..3 {
                        sum[c] += b[c] * wk;
                    }
                }
            }
            low[(j * lw + i) as usize] = sum.map(|v| v / (sx * sy));
        }
    }
    let (sigma, r) = bloom_kernel(h, lh, params);
    let low = gaussian(&low, lw as usize, lh as usize, sigma, r as i64);
    let at = |x: i64, y: i64| low[(y * lw as i64 + x) as usize];
    let mix = |a: [f32; 3], b: [f32; 3], f: f32| {
        [
            a[0] * (1.0 - f) + b[0] * f,
            a[1] * (1.0 - f) + b[1] * f,
            a[2] * (1.0 - f) + b[2] * f,
        ]
    };
    let mut out = Vec::with_capacity(hdr.len());
    for y in 0..h {
        for x in 0..w {
            let ux = (x as f32 + 0.5) * lw as f32 / w as f32 - 0.5;
            let uy = (y as f32 + 0.5) * lh as f32 / h as f32 - 0.5;
            let (ix, iy) = (ux.floor() as i64, uy.floor() as i64);
            let (fx, fy) = (ux - ux.floor(), uy - uy.floor());
            let (ax, bx) = (ix.clamp(0, lw as i64 - 1), (ix + 1).clamp(0, lw as i64 - 1));
            let (ay, by) = (iy.clamp(0, lh as i64 - 1), (iy + 1).clamp(0, lh as i64 - 1));
            let top = mix(at(ax, ay), at(bx, ay), fx);
            let bottom = mix(at(ax, by), at(bx, by), fx);
            let b = mix(top, bottom, fy);
            let c = hdr[(y * w + x) as usize];
            out.push([
                c[0] + params.strength * b[0],
                c[1] + params.strength * b[1],
                c[2] + params.strength * b[2],
                c[3],
            ]);
        }
    }
    out
}

/// The bloom the node approximates, at full resolution: `hdr + strength * G(sigma) *
/// max(hdr - threshold, 0)`, `G` the gaussian of `sigma` frame pixels out to 3 sigma,
/// renormalised at the frame's edges. `hdr` is RGB, x fastest, y down, `width *
/// height` of them.
pub fn bloom_exact(hdr: &[[f32; 3]], size: [u32; 2], params: &BloomParams) -> Vec<[f32; 3]> {
    if params.strength == 0.0 {
        return hdr.to_vec();
    }
    let b: Vec<[f32; 3]> = hdr
        .iter()
        .map(|&c| bright([c[0], c[1], c[2], 1.0], params.threshold))
        .collect();
    let r = (3.0 * params.sigma).ceil() as i64;
    let g = gaussian(&b, size[0] as usize, size[1] as usize, params.sigma, r);
    hdr.iter()
        .zip(&g)
        .map(|(c, g)| {
            [
                c[0] + params.strength * g[0],
                c[1] + params.strength * g[1],
                c[2] + params.strength * g[2],
            ]
        })
        .collect()
}

/// Adds the bloom of an HDR slot (RGBA16F; the motion-blurred frame in the standard
/// one) into [`HDR_BLOOM`]. Labelled `bloom`.
pub struct BloomNode {
    input: TextureSlot,
    params: BloomParams,
    prepared: Option<Prepared>,
}

struct Prepared {
    full: [u32; 2],
    low: [u32; 2],
    down: (wgpu::RenderPipeline, wgpu::BindGroup),
    blur_x: (wgpu::RenderPipeline, wgpu::BindGroup),
    blur_y: (wgpu::RenderPipeline, wgpu::BindGroup),
    composite: (wgpu::RenderPipeline, wgpu::BindGroup),
    a: wgpu::TextureView,
    b: wgpu::TextureView,
    uniform: wgpu::Buffer,
}

impl BloomNode {
    /// The bloom of `input`.
    pub fn reading(input: TextureSlot) -> Self {
        BloomNode {
            input,
            params: BloomParams::default(),
            prepared: None,
        }
    }

    fn uniform(&self, full: [u32; 2], low: [u32; 2]) -> [f32; 8] {
        let (sigma, r) = bloom_kernel(full[1], low[1], &self.params);
        [
            self.params.strength,
            self.params.threshold,
            sigma,
            r as f32,
            low[0] as f32,
            low[1] as f32,
            if self.params.strength > 0.0 { 1.0 } else { 0.0 },
            0.0,
        ]
    }
}

impl Node for BloomNode {
    fn label(&self) -> &str {
        "bloom"
    }
    fn technique(&self) -> &str {
        if self.params.strength > 0.0 {
            "threshold, low-resolution separable gaussian"
        } else {
            "off, a copy"
        }
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::TextureUsages as T;
        d.read_texture(self.input, T::TEXTURE_BINDING, crate::HDR_TARGET)
            .write(
                HDR_BLOOM,
                crate::fullscreen::same_size(self.input, wgpu::TextureFormat::Rgba16Float),
            );
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        use wgpu::BindingResource as R;
        let device = ctx.device;
        let t = ctx.res.texture(HDR_BLOOM)?;
        let full = [t.width(), t.height()];
        let low = bloom_size(full, &self.params);
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("bloom params"),
            contents: bytemuck::cast_slice(&self.uniform(full, low)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let module = create_shader(device, "bloom", "bloom.wgsl", BLOOM_WGSL)?;
        // the low-resolution buffers: RGBA32F, so they hold the CPU's sums exactly
        let buffer = |label: &str| {
            crate::fullscreen::own_target(device, label, low, wgpu::TextureFormat::Rgba32Float)
        };
        let (a, b) = (buffer("bloom a"), buffer("bloom b"));
        let low_fmt = wgpu::TextureFormat::Rgba32Float;
        let input = ctx.res.view(self.input)?;
        let make = |entry: &str, format, entries: &[(u32, R)]| {
            let p = crate::fullscreen::pipeline(device, &module, entry, format);
            let g =
                crate::fullscreen::bind_group(device, &p.get_bind_group_layout(0), entry, entries);
            (p, g)
        };
        let u = || uniform.as_entire_binding();
        let down = make("fs_down", low_fmt, &[(0, R::TextureView(input)), (2, u())]);
        let blur_x = make("fs_blur_x", low_fmt, &[(1, R::TextureView(&a)), (2, u())]);
        let blur_y = make("fs_blur_y", low_fmt, &[(1, R::TextureView(&b)), (2, u())]);
        let composite = make(
            "fs_composite",
            wgpu::TextureFormat::Rgba16Float,
            &[
                (0, R::TextureView(input)),
                (1, R::TextureView(&a)),
                (2, u()),
            ],
        );
        self.prepared = Some(Prepared {
            full,
            low,
            down,
            blur_x,
            blur_y,
            composite,
            a,
            b,
            uniform,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared {
                node: "bloom".into(),
            });
        };
        // a changed parameter prepares the node again (the buffers' size with it)
        let v = self.uniform(p.full, p.low);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::cast_slice(&v));
        if self.params.strength > 0.0 {
            use crate::fullscreen::pass_into;
            pass_into(ctx, "bloom down", &p.a, &p.down.0, &p.down.1);
            pass_into(ctx, "bloom blur x", &p.b, &p.blur_x.0, &p.blur_x.1);
            pass_into(ctx, "bloom blur y", &p.a, &p.blur_y.0, &p.blur_y.1);
        }
        crate::fullscreen::pass(ctx, "bloom", HDR_BLOOM, &p.composite.0, &p.composite.1)
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "bloom", key, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bright points on a dark frame: the node's low-resolution bloom adds the same
    /// light as the full-resolution gaussian (the blur keeps it), spread about as
    /// far, and close to it pixel by pixel; below the threshold nothing blooms.
    #[test]
    fn the_low_resolution_bloom_follows_the_full_gaussian() {
        let (w, h) = (160u32, 90u32);
        let mut hdr = vec![[0.2f32, 0.2, 0.2, 1.0]; (w * h) as usize];
        for (x, y, v) in [(40u32, 30u32, 40.0f32), (100, 50, 25.0), (120, 20, 60.0)] {
            for dy in 0..2 {
                for dx in 0..2 {
                    hdr[((y + dy) * w + x + dx) as usize] = [v, v * 0.5, v * 0.25, 1.0];
                }
            }
        }
        let params = BloomParams {
            strength: 0.5,
            threshold: 1.0,
            sigma: 6.0,
            height: 40,
        };
        let got = bloom_cpu(&hdr, [w, h], &params);
        let rgb: Vec<[f32; 3]> = hdr.iter().map(|c| [c[0], c[1], c[2]]).collect();
        let want = bloom_exact(&rgb, [w, h], &params);
        let (mut added_got, mut added_want, mut err2, mut ref2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for i in 0..hdr.len() {
            let g = (got[i][0] - hdr[i][0]) as f64;
            let e = (want[i][0] - rgb[i][0]) as f64;
            added_got += g;
            added_want += e;
            err2 += (g - e) * (g - e);
            ref2 += e * e;
        }
        let rel = (err2 / ref2).sqrt();
        println!(
            "bloom: adds {added_got:.2} against the gaussian's {added_want:.2}; relative RMS difference {rel:.3}"
        );
        assert!((added_got / added_want - 1.0).abs() < 5e-3);
        assert!(rel < 0.05, "{rel}");
        // nothing above the threshold: nothing added
        let dim = vec![[0.9f32, 0.5, 0.1, 1.0]; (w * h) as usize];
        assert_eq!(bloom_cpu(&dim, [w, h], &params), dim);
        // strength 0 copies
        let off = BloomParams {
            strength: 0.0,
            ..params
        };
        assert_eq!(bloom_cpu(&hdr, [w, h], &off), hdr);
        // the buffer keeps the frame's aspect; a frame smaller than it is not upsized
        assert_eq!(bloom_size([640, 360], &BloomParams::default()), [284, 160]);
        assert_eq!(bloom_size([64, 36], &BloomParams::default()), [64, 36]);
    }
}
