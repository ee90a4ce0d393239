//! Display transform and image writers.

use std::path::Path;

use crate::{Image, RefError};

/// The pipeline's filmic curve (Narkowicz's ACES fit) on one channel, after
/// exposure: display-referred linear in `[0, 1]`.
pub fn filmic(x: f32, exposure: f32) -> f32 {
    // NaN maps to 0 (`max`), and the input is clamped far above where the curve
    // reaches 1 (x = 7.24): no inf / inf
    #[allow(clippy::manual_clamp)]
    let x = (x * exposure).max(0.0).min(1e4);
    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
}

/// The sRGB transfer function (linear `[0, 1]` to encoded `[0, 1]`).
pub fn srgb_encode(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Linear HDR to display 8-bit sRGB exactly as the pipeline's tonemap node
/// does: multiply by `exposure`, apply [`filmic`] per channel, then
/// sRGB-encode and round to 8 bits. NaN maps to 0.
pub fn tonemap(linear: [f32; 3], exposure: f32) -> [u8; 3] {
    linear.map(|c| {
        let c = if c.is_nan() { 0.0 } else { c };
        (srgb_encode(filmic(c, exposure)) * 255.0 + 0.5).floor() as u8
    })
}

fn check_len(image: &Image) -> Result<(), RefError> {
    let n = image.width as usize * image.height as usize;
    if image.pixels.len() != n || image.width == 0 || image.height == 0 {
        return Err(RefError::SizeMismatch(format!(
            "{} pixels for a {}x{} image",
            image.pixels.len(),
            image.width,
            image.height
        )));
    }
    Ok(())
}

/// Writes `bytes` to `path`, reporting every error (a full disk, a file-size
/// limit). A regular file (new, or replaced) is written to a temporary file beside
/// it and renamed over it once complete, so a failed write leaves the old file as it
/// was and nothing truncated behind; through a symbolic link, the file it points to
/// is the one replaced. `path` may also be a device such as `/dev/stdout`, written
/// directly.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), RefError> {
    use std::io::Write;
    // where a regular file goes: the path itself, or the file a link points to
    let dest = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => std::fs::canonicalize(path).ok().or_else(|| {
            let link = std::fs::read_link(path).ok()?;
            Some(path.parent().unwrap_or(Path::new("")).join(link))
        }),
        Ok(m) if m.is_file() => Some(path.to_path_buf()),
        Ok(_) => None,
        Err(_) => Some(path.to_path_buf()),
    };
    // a link to a device, or a device: written in place; so is a read-only file, which
    // a rename would replace without asking for its permission
    let dest = dest.filter(|d| {
        std::fs::metadata(d).map_or(true, |m| m.is_file() && !m.permissions().readonly())
    });
    if let Some(dest) = dest {
        if let Some(r) = replace_via_temp(&dest, bytes) {
            return r.map_err(|e| RefError::io(path, e));
        }
    }
    // a file that cannot be opened (read-only, say) is left as it is
    let mut f = std::fs::File::create(path).map_err(|e| RefError::io(path, e))?;
    // what was opened and truncated, and then not fully written, goes
    let written = f.write_all(bytes).and_then(|()| match f.sync_all() {
        // devices such as /dev/stdout cannot be synced; their writes went through
        Err(e) if e.kind() == std::io::ErrorKind::InvalidInput => Ok(()),
        r => r,
    });
    if let Err(e) = written {
        drop(f);
        if std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file()) {
            let _ = std::fs::remove_file(path);
        }
        return Err(RefError::io(path, e));
    }
    Ok(())
}

/// Writes `bytes` to a new file beside `dest` and renames it over `dest`. `None`
/// when no file can be created there (a directory that is not writable), so the
/// caller writes in place; otherwise the outcome, the temporary file removed on
/// an error.
fn replace_via_temp(dest: &Path, bytes: &[u8]) -> Option<std::io::Result<()>> {
    use std::io::Write;
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let name = dest.file_name()?.to_string_lossy().into_owned();
    let tmp = dest.with_file_name(format!(
        ".{name}.{}-{}.tmp",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .ok()?;
    // an existing file keeps its permissions
    if let Ok(m) = std::fs::metadata(dest) {
        let _ = f.set_permissions(m.permissions());
    }
    let done = f
        .write_all(bytes)
        .and_then(|()| f.sync_all())
        .and_then(|()| {
            drop(f);
            std::fs::rename(&tmp, dest)
        });
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    Some(done)
}

/// Encodes `image` as `format` in memory, then [`write_file`]s it: an encoder
/// writing straight to the file can drop the error of its last flush.
fn write_encoded(
    path: &Path,
    image: &image::DynamicImage,
    format: image::ImageFormat,
) -> Result<(), RefError> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, format)
        .map_err(|source| RefError::Image {
            path: path.to_path_buf(),
            source,
        })?;
    write_file(path, bytes.get_ref())
}

/// Writes the linear HDR pixels as an OpenEXR file (RGB, 32-bit float).
/// Replaces an existing file, as `std::fs::write` does: callers that must not
/// (the CLI, the example) check first.
pub fn write_exr(path: &Path, image: &Image) -> Result<(), RefError> {
    check_len(image)?;
    let data: Vec<f32> = image.pixels.iter().flatten().copied().collect();
    let buf = image::Rgb32FImage::from_raw(image.width, image.height, data)
        .ok_or_else(|| RefError::SizeMismatch("EXR buffer".into()))?;
    write_encoded(
        path,
        &image::DynamicImage::ImageRgb32F(buf),
        image::ImageFormat::OpenExr,
    )
}

/// Writes the tonemapped image ([`tonemap`] at `exposure`) as an 8-bit
/// sRGB PNG.
/// Replaces an existing file, as `std::fs::write` does: callers that must not
/// (the CLI, the example) check first.
pub fn write_png(path: &Path, image: &Image, exposure: f32) -> Result<(), RefError> {
    check_len(image)?;
    if !(exposure.is_finite() && exposure > 0.0) {
        return Err(RefError::setting(
            "exposure",
            format!("must be finite and > 0, got {exposure}"),
        ));
    }
    write_rgb8(path, image.width, image.height, &image.to_rgb8(exposure))
}

/// Writes 8-bit RGB pixels (row-major, row 0 at the top) as a PNG.
/// Replaces an existing file, as `std::fs::write` does: callers that must not
/// (the CLI, the example) check first.
pub fn write_rgb8(path: &Path, width: u32, height: u32, rgb: &[[u8; 3]]) -> Result<(), RefError> {
    if rgb.len() != width as usize * height as usize {
        return Err(RefError::SizeMismatch(format!(
            "{} pixels for a {width}x{height} PNG",
            rgb.len()
        )));
    }
    let data: Vec<u8> = rgb.iter().flatten().copied().collect();
    let buf = image::RgbImage::from_raw(width, height, data)
        .ok_or_else(|| RefError::SizeMismatch("PNG buffer".into()))?;
    write_encoded(
        path,
        &image::DynamicImage::ImageRgb8(buf),
        image::ImageFormat::Png,
    )
}

/// Encodes 8-bit RGBA pixels (row-major, row 0 at the top) as PNG bytes.
pub fn encode_rgba8_png(width: u32, height: u32, rgba: &[u8]) -> Result<Vec<u8>, RefError> {
    let buf = image::RgbaImage::from_raw(width, height, rgba.to_vec()).ok_or_else(|| {
        RefError::SizeMismatch(format!(
            "{} bytes for a {width}x{height} RGBA PNG",
            rgba.len()
        ))
    })?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageRgba8(buf)
        .write_to(&mut bytes, image::ImageFormat::Png)
        .map_err(|source| RefError::Image {
            path: Default::default(),
            source,
        })?;
    Ok(bytes.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tonemap_endpoints() {
        assert_eq!(tonemap([0.0, -1.0, f32::NAN], 1.0), [0, 0, 0]);
        assert_eq!(tonemap([1e6, f32::INFINITY, 100.0], 1.0), [255, 255, 255]);
        // x = 0.18: curve = 0.18*(2.51*0.18+0.03)/(0.18*(2.43*0.18+0.59)+0.14)
        let c = 0.18f32 * (2.51 * 0.18 + 0.03) / (0.18 * (2.43 * 0.18 + 0.59) + 0.14);
        let expect = (srgb_encode(c) * 255.0 + 0.5).floor() as u8;
        assert_eq!(tonemap([0.18; 3], 1.0), [expect; 3]);
        assert_eq!(tonemap([0.09; 3], 2.0), [expect; 3]);
    }
}
