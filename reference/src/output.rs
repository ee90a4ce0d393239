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
/// limit).
///
/// An existing regular file (reached directly or through symbolic links) is
/// replaced through a temporary file beside it, renamed over it once complete, so a
/// failed write leaves it whole. Where that cannot be done safely it is written in
/// place instead: the directory is not writable, the file is read-only by its
/// mode, has other hard links or another owner, a link on the way passes through
/// `/dev` or `/proc` (`/dev/stdout`), or the rename is refused. A new file, or one
/// written in place, that is then not fully written is removed where it is a
/// regular file at `path` itself, so nothing truncated is left there; a device such
/// as `/dev/stdout` is written directly.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), RefError> {
    if let Some(dest) = replaceable(path) {
        match replace_via_temp(&dest, bytes) {
            Replaced::Done => return Ok(()),
            Replaced::Failed(e) => return Err(RefError::io(path, e)),
            Replaced::InPlace => {}
        }
    }
    write_in_place(path, bytes)
}

/// The existing regular file `path` names, following its links, when it may be
/// replaced by a rename: `None` for a new file, a device, a link through `/dev`
/// or `/proc`, a dangling link, or a file whose replacement would change more than
/// its contents (read-only, hard-linked).
fn replaceable(path: &Path) -> Option<std::path::PathBuf> {
    let mut cur = path.to_path_buf();
    for _ in 0..40 {
        let m = std::fs::symlink_metadata(&cur).ok()?;
        if !m.file_type().is_symlink() {
            let keeps_links = {
                #[cfg(unix)]
                {
                    use std::os::unix::fs::MetadataExt;
                    m.nlink() == 1
                }
                #[cfg(not(unix))]
                {
                    true
                }
            };
            return (m.is_file() && !m.permissions().readonly() && keeps_links).then_some(cur);
        }
        let next = std::fs::read_link(&cur).ok()?;
        let next = if next.is_absolute() {
            next
        } else {
            cur.parent().unwrap_or(Path::new("")).join(next)
        };
        if next.starts_with("/dev") || next.starts_with("/proc") {
            return None;
        }
        cur = next;
    }
    None
}

enum Replaced {
    Done,
    Failed(std::io::Error),
    /// Not replaced, nothing changed: write in place.
    InPlace,
}

/// Writes `bytes` to a new file beside `dest` and renames it over `dest`. The
/// temporary file is removed on every error; the old file is untouched unless the
/// rename succeeded.
fn replace_via_temp(dest: &Path, bytes: &[u8]) -> Replaced {
    use std::io::{ErrorKind, Write};
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let Some(name) = dest.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return Replaced::InPlace;
    };
    let old = match std::fs::metadata(dest) {
        Ok(m) => m,
        Err(_) => return Replaced::InPlace,
    };
    let (tmp, mut f) = loop {
        let tmp = dest.with_file_name(format!(
            ".{name}.{}-{}.tmp",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => break (tmp, f),
            // a stale one of a killed run: the next name
            Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
            // a directory this user cannot write: the file itself may still be
            Err(e) if e.kind() == ErrorKind::PermissionDenied => return Replaced::InPlace,
            // a name too long for a prefix, and the like: in place
            Err(e) if e.kind() == ErrorKind::InvalidFilename => return Replaced::InPlace,
            Err(e) => return Replaced::Failed(e),
        }
    };
    // a file of another owner would change hands with the rename
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if f.metadata().map_or(true, |m| m.uid() != old.uid()) {
            drop(f);
            let _ = std::fs::remove_file(&tmp);
            return Replaced::InPlace;
        }
    }
    let _ = f.set_permissions(old.permissions());
    let written = f.write_all(bytes).and_then(|()| f.sync_all());
    drop(f);
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Replaced::Failed(e);
    }
    match std::fs::rename(&tmp, dest) {
        Ok(()) => Replaced::Done,
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            match e.kind() {
                // a sticky directory, a bind mount: the file itself may be writable
                ErrorKind::PermissionDenied | ErrorKind::ResourceBusy => Replaced::InPlace,
                _ => Replaced::Failed(e),
            }
        }
    }
}

/// Opens `path` truncating (through any links), writes `bytes`, and removes a
/// regular file not fully written. A file that cannot be opened is left as it is.
fn write_in_place(path: &Path, bytes: &[u8]) -> Result<(), RefError> {
    use std::io::Write;
    let mut f = std::fs::File::create(path).map_err(|e| RefError::io(path, e))?;
    let written = f.write_all(bytes).and_then(|()| match f.sync_all() {
        // devices such as /dev/stdout cannot be synced; their writes went through
        Err(e) if e.kind() == std::io::ErrorKind::InvalidInput => Ok(()),
        r => r,
    });
    if let Err(e) = written {
        drop(f);
        // a regular file at `path` itself (not a link, whose removal would lose
        // the link rather than what it points to)
        if std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file()) {
            let _ = std::fs::remove_file(path);
        }
        return Err(RefError::io(path, e));
    }
    Ok(())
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
    let mismatch = || {
        RefError::SizeMismatch(format!(
            "{} bytes for a {width}x{height} RGBA PNG",
            rgba.len()
        ))
    };
    // exactly: `from_raw` would cut a longer buffer short without a word
    if (width as u64 * height as u64).checked_mul(4) != Some(rgba.len() as u64) {
        return Err(mismatch());
    }
    let buf = image::RgbaImage::from_raw(width, height, rgba.to_vec()).ok_or_else(mismatch)?;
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
    fn a_png_gets_exactly_its_pixels_bytes() {
        assert!(encode_rgba8_png(2, 2, &[0; 16]).is_ok());
        for n in [12, 20] {
            let e = encode_rgba8_png(2, 2, &vec![0; n]).unwrap_err();
            assert!(
                e.to_string().contains(&format!("{n} bytes for a 2x2")),
                "{e}"
            );
        }
    }

    #[test]
    fn tonemap_endpoints() {
        assert_eq!(tonemap([0.0, -1.0, f32::NAN], 1.0), [0, 0, 0]);
        assert_eq!(tonemap([1e6, f32::INFINITY, 100.0], 1.0), [255, 255, 255]);
        // x = 0.18: curve = 0.18*(2.51*0.18+0.03)/(0.18*(2.43*0.18+0.59)+0.14)
        // = 0.26690, sRGB-encoded 0.55346, times 255: 141.13 (worked by hand)
        assert_eq!(tonemap([0.18; 3], 1.0), [141; 3]);
        assert_eq!(tonemap([0.09; 3], 2.0), [141; 3]);
    }
}
