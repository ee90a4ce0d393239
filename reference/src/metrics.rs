//! Image metrics for comparing a pipeline image with its reference.
//!
//! HDR metrics ([`rmse`], [`rel_mse`]) work on linear radiance; display
//! metrics ([`psnr`], [`ssim`], [`flip`]) on tonemapped 8-bit sRGB pixels
//! (use [`tonemap`](crate::tonemap) or [`Image::to_rgb8`]). Pixels are
//! row-major `[r, g, b]`, row 0 at the top.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::{Image, RefError};

/// All metrics of one comparison.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Root-mean-square error of the linear HDR values (over pixels and
    /// channels).
    pub rmse: f32,
    /// Relative MSE: mean of `(test - ref)^2 / (ref^2 + 0.01)`.
    pub rel_mse: f32,
    /// PSNR in dB of the tonemapped `[0, 1]` values (infinite if identical).
    pub psnr: f32,
    /// Mean SSIM of the tonemapped luminance (1 if identical).
    pub ssim: f32,
    /// Mean FLIP error (0 if identical).
    pub flip_mean: f32,
    /// Weighted 95th percentile of the FLIP error, as the FLIP tool reports
    /// it: with the pixels' errors sorted ascending, the error at which their
    /// running sum first passes 95% of the total (not the error of the 95th
    /// percentile pixel).
    pub flip_p95: f32,
    /// Pixels of the test image with a NaN or infinite channel. The display metrics
    /// see them tonemapped (NaN and -inf as black, +inf as white), RMSE and relMSE turn
    /// non-finite: a non-zero count marks the technique as broken there.
    pub non_finite: usize,
}

fn check(what: &str, a: usize, b: usize, width: u32, height: u32) -> Result<(), RefError> {
    let n = width as usize * height as usize;
    if width == 0 || height == 0 {
        return Err(RefError::SizeMismatch(format!(
            "{what}: empty {width}x{height} image"
        )));
    }
    if a != n || b != n {
        return Err(RefError::SizeMismatch(format!(
            "{what}: {a} and {b} pixels for a {width}x{height} image"
        )));
    }
    Ok(())
}

/// Root-mean-square difference of two linear images.
pub fn rmse(reference: &[[f32; 3]], test: &[[f32; 3]]) -> Result<f32, RefError> {
    if reference.len() != test.len() || reference.is_empty() {
        return Err(RefError::SizeMismatch(format!(
            "rmse: {} and {} pixels",
            reference.len(),
            test.len()
        )));
    }
    let sum: f64 = reference
        .iter()
        .zip(test)
        .flat_map(|(r, t)| (0..3).map(move |c| ((t[c] - r[c]) as f64).powi(2)))
        .sum();
    Ok((sum / (3 * reference.len()) as f64).sqrt() as f32)
}

/// Relative mean squared error: the mean over pixels and channels of
/// `(test - ref)^2 / (ref^2 + 0.01)`.
pub fn rel_mse(reference: &[[f32; 3]], test: &[[f32; 3]]) -> Result<f32, RefError> {
    if reference.len() != test.len() || reference.is_empty() {
        return Err(RefError::SizeMismatch(format!(
            "rel_mse: {} and {} pixels",
            reference.len(),
            test.len()
        )));
    }
    let sum: f64 = reference
        .iter()
        .zip(test)
        .flat_map(|(r, t)| {
            (0..3).map(move |c| {
                let (r, t) = (r[c] as f64, t[c] as f64);
                (t - r).powi(2) / (r * r + 0.01)
            })
        })
        .sum();
    Ok((sum / (3 * reference.len()) as f64) as f32)
}

/// Peak signal-to-noise ratio in dB of two 8-bit images taken as `[0, 1]`
/// values; `f32::INFINITY` when they are identical.
pub fn psnr(reference: &[[u8; 3]], test: &[[u8; 3]]) -> Result<f32, RefError> {
    if reference.len() != test.len() || reference.is_empty() {
        return Err(RefError::SizeMismatch(format!(
            "psnr: {} and {} pixels",
            reference.len(),
            test.len()
        )));
    }
    let sum: f64 = reference
        .iter()
        .zip(test)
        .flat_map(|(r, t)| (0..3).map(move |c| ((t[c] as f64 - r[c] as f64) / 255.0).powi(2)))
        .sum();
    let mse = sum / (3 * reference.len()) as f64;
    Ok(if mse == 0.0 {
        f32::INFINITY
    } else {
        (10.0 * (1.0 / mse).log10()) as f32
    })
}

fn luma(p: &[u8; 3]) -> f64 {
    (0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64) / 255.0
}

/// Mean structural similarity of the luminance (Rec. 709 weights on the
/// encoded `[0, 1]` values) of two 8-bit images: an 11x11 Gaussian window
/// (sigma 1.5), `C1 = 0.01^2`, `C2 = 0.03^2`. At the borders the window is
/// cut off and its weights renormalised, so tiny images work.
pub fn ssim(
    reference: &[[u8; 3]],
    test: &[[u8; 3]],
    width: u32,
    height: u32,
) -> Result<f32, RefError> {
    check("ssim", reference.len(), test.len(), width, height)?;
    let (w, h) = (width as i64, height as i64);
    let a: Vec<f64> = reference.iter().map(luma).collect();
    let b: Vec<f64> = test.iter().map(luma).collect();
    let g: Vec<f64> = (-5..=5)
        .map(|i: i64| (-(i * i) as f64 / (2.0 * 1.5 * 1.5)).exp())
        .collect();
    let (c1, c2) = (0.01f64.powi(2), 0.03f64.powi(2));
    let mut total = 0.0;
    for y in 0..h {
        for x in 0..w {
            let (mut sw, mut ma, mut mb, mut saa, mut sbb, mut sab) =
                (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
            for dy in -5..=5i64 {
                let yy = y + dy;
                if yy < 0 || yy >= h {
                    continue;
                }
                for dx in -5..=5i64 {
                    let xx = x + dx;
                    if xx < 0 || xx >= w {
                        continue;
                    }
                    let wt = g[(dy + 5) as usize] * g[(dx + 5) as usize];
                    let i = (yy * w + xx) as usize;
                    sw += wt;
                    ma += wt * a[i];
                    mb += wt * b[i];
                    saa += wt * a[i] * a[i];
                    sbb += wt * b[i] * b[i];
                    sab += wt * a[i] * b[i];
                }
            }
            let (ma, mb) = (ma / sw, mb / sw);
            let va = (saa / sw - ma * ma).max(0.0);
            let vb = (sbb / sw - mb * mb).max(0.0);
            let cov = sab / sw - ma * mb;
            total += ((2.0 * ma * mb + c1) * (2.0 * cov + c2))
                / ((ma * ma + mb * mb + c1) * (va + vb + c2));
        }
    }
    Ok((total / (w * h) as f64) as f32)
}

/// FLIP (LDR) statistics and the per-pixel error map.
#[derive(Debug, Clone, PartialEq)]
pub struct FlipResult {
    /// Mean error.
    pub mean: f32,
    /// 95th percentile (weighted, as in the FLIP tool).
    pub p95: f32,
    /// Per-pixel error in `[0, 1]`, row-major.
    pub errors: Vec<f32>,
}

/// LDR FLIP of two 8-bit sRGB images at the default viewing distance
/// (`nv_flip::DEFAULT_PIXELS_PER_DEGREE`).
pub fn flip(
    reference: &[[u8; 3]],
    test: &[[u8; 3]],
    width: u32,
    height: u32,
) -> Result<FlipResult, RefError> {
    check("flip", reference.len(), test.len(), width, height)?;
    let to_flip = |p: &[[u8; 3]]| {
        let data: Vec<u8> = p.iter().flatten().copied().collect();
        nv_flip::FlipImageRgb8::with_data(width, height, &data)
    };
    let err = nv_flip::flip(
        to_flip(reference),
        to_flip(test),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let mut pool = nv_flip::FlipPool::from_image(&err);
    Ok(FlipResult {
        mean: pool.mean(),
        p95: pool.get_percentile(0.95, true),
        errors: err.to_vec(),
    })
}

/// Every metric of `test` against `reference` (linear HDR, same size),
/// display metrics after tonemapping both at `exposure`.
pub fn compare(reference: &Image, test: &[[f32; 3]], exposure: f32) -> Result<Metrics, RefError> {
    let (w, h) = (reference.width, reference.height);
    check("compare", reference.pixels.len(), test.len(), w, h)?;
    if !(exposure.is_finite() && exposure > 0.0) {
        return Err(RefError::setting(
            "exposure",
            format!("must be finite and > 0, got {exposure}"),
        ));
    }
    let r8 = reference.to_rgb8(exposure);
    let t8: Vec<[u8; 3]> = test.iter().map(|&p| crate::tonemap(p, exposure)).collect();
    let f = flip(&r8, &t8, w, h)?;
    Ok(Metrics {
        rmse: rmse(&reference.pixels, test)?,
        rel_mse: rel_mse(&reference.pixels, test)?,
        psnr: psnr(&r8, &t8)?,
        ssim: ssim(&r8, &t8, w, h)?,
        flip_mean: f.mean,
        flip_p95: f.p95,
        non_finite: test
            .iter()
            .filter(|p| !p.iter().all(|c| c.is_finite()))
            .count(),
    })
}

/// Colours per-pixel errors with the magma colour map: `errors[i] / scale`
/// clamped to `[0, 1]` (0 black, 1 light yellow). NaN counts as 1.
pub fn heatmap(
    errors: &[f32],
    width: u32,
    height: u32,
    scale: f32,
) -> Result<Vec<[u8; 3]>, RefError> {
    check("heatmap", errors.len(), errors.len(), width, height)?;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(RefError::setting(
            "scale",
            format!("heatmap scale must be finite and > 0, got {scale}"),
        ));
    }
    let norm: Vec<f32> = errors
        .iter()
        .map(|&e| {
            if e.is_nan() {
                1.0
            } else {
                (e / scale).clamp(0.0, 1.0)
            }
        })
        .collect();
    let img = nv_flip::FlipImageFloat::with_data(width, height, &norm);
    let rgb = img.apply_color_lut(&nv_flip::magma_lut()).to_vec();
    Ok(rgb.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// Writes a [`heatmap`] PNG of per-pixel errors.
/// Replaces an existing file, as `std::fs::write` does: callers that must not
/// (the CLI, the example) check first.
pub fn write_heatmap(
    path: &Path,
    errors: &[f32],
    width: u32,
    height: u32,
    scale: f32,
) -> Result<(), RefError> {
    let rgb = heatmap(errors, width, height, scale)?;
    crate::write_rgb8(path, width, height, &rgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: u32, h: u32) -> Vec<[f32; 3]> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                [x / w as f32, y / h as f32, 0.5 * (x + y) / (w + h) as f32]
            })
            .collect()
    }

    fn image(pixels: Vec<[f32; 3]>, w: u32, h: u32) -> Image {
        Image::exact(w, h, pixels)
    }

    #[test]
    fn identical_images() {
        let (w, h) = (24, 16);
        let a = image(ramp(w, h), w, h);
        let m = compare(&a, &a.pixels, 1.0).unwrap();
        println!("identical: {m:?}");
        assert_eq!(m.rmse, 0.0);
        assert_eq!(m.rel_mse, 0.0);
        assert_eq!(m.psnr, f32::INFINITY);
        assert!((m.ssim - 1.0).abs() < 1e-6, "{}", m.ssim);
        assert_eq!(m.flip_mean, 0.0);
        assert_eq!(m.flip_p95, 0.0);
        assert_eq!(m.non_finite, 0);
        // a NaN and an infinite pixel are counted, whatever the tonemap makes of them
        let mut bad = a.pixels.clone();
        bad[3][1] = f32::NAN;
        bad[7] = [f32::INFINITY; 3];
        assert_eq!(compare(&a, &bad, 1.0).unwrap().non_finite, 2);
    }

    #[test]
    fn constant_offset() {
        let (w, h) = (20, 10);
        let a = ramp(w, h);
        let b: Vec<[f32; 3]> = a.iter().map(|p| p.map(|c| c + 0.25)).collect();
        let r = rmse(&a, &b).unwrap();
        assert!((r - 0.25).abs() < 1e-6, "{r}");
        // Relative MSE of a zero reference and a constant 0.1: 0.01 / 0.01.
        let zero = vec![[0.0; 3]; 8];
        let tenth = vec![[0.1; 3]; 8];
        assert!((rel_mse(&zero, &tenth).unwrap() - 1.0).abs() < 1e-6);
        // PSNR of an 8-bit offset of 51 (0.2): 10 log10(1 / 0.04).
        let p8 = vec![[100u8; 3]; 16];
        let q8 = vec![[151u8; 3]; 16];
        let p = psnr(&p8, &q8).unwrap();
        assert!((p - 13.979_4).abs() < 1e-3, "{p}");
        // SSIM of flat images differing in mean: (2ab + C1) / (a^2 + b^2 + C1).
        let s = ssim(&p8, &q8, 4, 4).unwrap();
        let (x, y) = (100.0f64 / 255.0, 151.0f64 / 255.0);
        let expect = (2.0 * x * y + 1e-4) / (x * x + y * y + 1e-4);
        assert!((s as f64 - expect).abs() < 1e-5, "{s} vs {expect}");
        // FLIP of flat images: the same error at every pixel, so the mean and the
        // 95th percentile are that error; none for an image against itself, and a
        // larger one for a larger offset
        let f = flip(&p8, &q8, 4, 4).unwrap();
        let e0 = f.errors[0];
        assert!(
            e0 > 0.0 && f.errors.iter().all(|&e| (e - e0).abs() < 1e-6),
            "{f:?}"
        );
        assert!(
            (f.mean - e0).abs() < 1e-6 && (f.p95 - e0).abs() < 1e-6,
            "{f:?}"
        );
        assert_eq!(flip(&p8, &p8, 4, 4).unwrap().mean, 0.0);
        let far = flip(&p8, &[[220u8; 3]; 16], 4, 4).unwrap();
        assert!(far.mean > f.mean, "{} against {}", far.mean, f.mean);
    }

    #[test]
    fn ssim_structure_and_contrast_terms() {
        // A one-pixel black/white checkerboard has a local mean of 1/2 and a local
        // standard deviation of 1/2 in every window. Against its inverse the means
        // and contrasts agree and the correlation is -1, so SSIM is
        // (-1/4 + C2/2) / (1/4 + C2/2) with C2 = 0.03^2.
        let (w, h) = (32u32, 24u32);
        let board: Vec<[u8; 3]> = (0..w * h)
            .map(|i| {
                if (i % w + i / w) % 2 == 0 {
                    [0; 3]
                } else {
                    [255; 3]
                }
            })
            .collect();
        let inverse: Vec<[u8; 3]> = board.iter().map(|p| p.map(|c| 255 - c)).collect();
        let c3 = 0.03f64 * 0.03 / 2.0;
        let expect = (-0.25 + c3) / (0.25 + c3);
        let s = ssim(&board, &inverse, w, h).unwrap() as f64;
        assert!((s - expect).abs() < 1e-3, "{s} vs {expect}");
        assert!((ssim(&board, &board, w, h).unwrap() - 1.0).abs() < 1e-6);
        // Against a flat grey of about the same mean only the contrast and structure
        // terms fall: SSIM is the luminance term times C2 / (1/4 + C2), about 0.0036.
        let grey = vec![[128u8; 3]; (w * h) as usize];
        let s = ssim(&board, &grey, w, h).unwrap() as f64;
        let (mx, my) = (0.5f64, 128.0 / 255.0);
        let c2 = 0.03f64 * 0.03;
        let expect = (2.0 * mx * my + 1e-4) / (mx * mx + my * my + 1e-4) * c2 / (0.25 + c2);
        assert!((s - expect).abs() < 1e-3, "{s} vs {expect}");
    }

    #[test]
    fn size_errors_not_panics() {
        assert!(rmse(&[[0.0; 3]], &[]).is_err());
        assert!(ssim(&[[0; 3]; 3], &[[0; 3]; 3], 2, 2).is_err());
        assert!(flip(&[], &[], 0, 0).is_err());
        assert!(heatmap(&[0.5; 4], 2, 2, 0.0).is_err());
        let hm = heatmap(&[0.0, 0.5, 1.0, f32::NAN], 2, 2, 1.0).unwrap();
        assert_eq!(hm[2], hm[3]);
        assert_ne!(hm[0], hm[2]);
    }
}
