//! An on-disk cache of reference renders, keyed by a hash of the scene and
//! the settings, in a small binary format that stores every bit of an
//! [`Image`].
//!
//! File layout (little-endian): the magic `VXREF\x01\0\0`; the key's length
//! (u64) and UTF-8 text; width and height (u32); the [`Report`] fields; then
//! `pixels`, `std_error` (3 f32 each per pixel) and `samples` (u32).

use std::io::Write;
use std::path::{Path, PathBuf};

use voxlight_scene::Scene;

use crate::{render, Image, RefError, Report, Settings};

const MAGIC: &[u8; 8] = b"VXREF\x01\0\0";
/// Bump when the renderer's output changes for a reason neither this crate's
/// renderer sources nor the evaluated scene model (see [`cache_key`]) capture,
/// so old cache files miss.
const RENDERER_VERSION: &str = "voxlight-reference render v4";

/// A hash of the sources that decide what a reference image holds, taken at
/// compile time: any change to them gives new keys, so a cache file written by
/// an older renderer is never returned as the truth (a hand-kept version alone
/// was once left unbumped across two changes to transparency).
const SOURCE_HASH: u64 = {
    let sources: [&[u8]; 6] = [
        include_bytes!("render.rs"),
        include_bytes!("bvh.rs"),
        include_bytes!("occluders.rs"),
        include_bytes!("sampling.rs"),
        include_bytes!("settings.rs"),
        include_bytes!("lib.rs"),
    ];
    let mut h = 0xCBF2_9CE4_8422_2325u64;
    let mut f = 0;
    while f < sources.len() {
        h = fnv1a(sources[f], h);
        f += 1;
    }
    h
};

pub(crate) const fn fnv1a(bytes: &[u8], basis: u64) -> u64 {
    let mut h = basis;
    let mut i = 0;
    while i < bytes.len() {
        h = (h ^ bytes[i] as u64).wrapping_mul(0x0100_0000_01B3);
        i += 1;
    }
    h
}

/// The cache key text: renderer version and source hash, settings JSON, scene
/// RON, a hash of the tessellated mesh (so edited OBJ files miss too) and a hash
/// of what the scene crate's light and camera model gives for this scene (so a
/// change to the falloff curve or the view matrix, code outside this crate's
/// sources, misses too).
pub fn cache_key(scene: &Scene, settings: &Settings) -> Result<String, RefError> {
    // the linear pixels do not depend on the exposure: renders that differ only in
    // it share one file
    let keyed = Settings {
        exposure: 1.0,
        ..settings.clone()
    };
    let json = serde_json::to_string(&keyed)
        .map_err(|e| RefError::setting("settings", format!("cannot serialise: {e}")))?;
    let mesh = scene.mesh()?;
    let mut h = 0xCBF2_9CE4_8422_2325u64;
    for v in &mesh.vertices {
        for f in v.position.iter().chain(&v.normal) {
            h = fnv1a(&f.to_le_bytes(), h);
        }
        h = fnv1a(&v.object.to_le_bytes(), h);
    }
    for i in &mesh.indices {
        h = fnv1a(&i.to_le_bytes(), h);
    }
    Ok(format!(
        "{RENDERER_VERSION} (sources {SOURCE_HASH:016x})\nsettings: {json}\nmesh: {h:016x}\nmodel: {:016x}\nscene:\n{}",
        model_hash(scene),
        scene.to_ron()
    ))
}

/// A hash of the scene crate's model evaluated for `scene`: every light's
/// falloff at eight fractions of its radius (between a curve's knots for most
/// knot counts, so a change to the interpolation misses too) and at eight fixed
/// distances, the sun's direction, and the camera's view and
/// projection matrices, its rays through the image corners, whether it moves and
/// its views at the shutter's opening and close, and whether anything moves and the
/// scene ([`Scene::at_instant`]) at both ends of the exposure.
fn model_hash(scene: &Scene) -> u64 {
    let mut h = 0x6C62_272E_07BB_0142u64;
    let mut put = |values: &[f32]| {
        for v in values {
            h = fnv1a(&v.to_le_bytes(), h);
        }
    };
    for light in &scene.lights {
        // eight points of the curve (between a curve's knots for most knot counts),
        // and eight fixed distances, which follow the radius
        let d: Vec<f32> = (0..8)
            .map(|i| light.falloff(light.radius * (i as f32 + 0.5) / 8.0))
            .chain((0..8).map(|i| light.falloff((i as f32 + 0.5) * 1.25)))
            .collect();
        put(&d);
    }
    if let Some(sun) = &scene.sun {
        put(&sun.direction_normalized().to_array());
    }
    // each glow as the scene crate builds it, and its nearest points from a few probes
    for g in scene.glows() {
        put(&g.centre);
        for a in &g.axes {
            put(a);
        }
        put(&g.half);
        put(&[g.radius, g.reach(), g.shape as u8 as f32]);
        let c = glam::Vec3::from(g.centre);
        for probe in [
            glam::Vec3::X,
            glam::Vec3::NEG_Y,
            glam::Vec3::new(0.5, 0.7, -0.9),
        ] {
            let p = c + probe * g.reach();
            put(&g.closest_point(p.to_array()));
            put(&[g.contains(p.to_array()) as u8 as f32]);
        }
    }
    let camera = &scene.camera;
    put(&camera.view_matrix().to_cols_array());
    // whether it moves, and the camera at the shutter's opening and close
    put(&[camera.is_moving() as u8 as f32]);
    for t in [-0.5, 0.5] {
        put(&camera
            .moved(camera.shutter * t)
            .view_matrix()
            .to_cols_array());
    }
    // whether anything moves, and the scene at both ends of the exposure: each
    // object's placement, its glow's centre and the camera
    put(&[
        scene.has_motion() as u8 as f32,
        scene.has_moving_objects() as u8 as f32,
    ]);
    for t in [-0.5, 0.5] {
        let s = scene.at_instant(camera.shutter * t);
        for o in &s.objects {
            put(&o.transform.translation);
            put(&o.transform.rotation);
        }
        for g in s.glows() {
            put(&g.centre);
        }
        put(&s.camera.view_matrix().to_cols_array());
    }
    put(&camera
        .projection_matrix(16.0 / 9.0, 0.1, 100.0)
        .to_cols_array());
    for (x, y) in [(0.0, 0.0), (16.0, 0.0), (0.0, 9.0), (16.0, 9.0), (8.0, 4.5)] {
        let (o, d) = render::camera_ray(camera, 16, 9, x, y);
        put(&o.to_array());
        put(&d.to_array());
    }
    h
}

/// The cache file of this scene and settings inside `cache_dir`: a 128-bit
/// hash of [`cache_key`] as hex, extension `.vxref`.
pub fn cache_path(
    scene: &Scene,
    settings: &Settings,
    cache_dir: &Path,
) -> Result<PathBuf, RefError> {
    let key = cache_key(scene, settings)?;
    Ok(cache_dir.join(key_file(&key)))
}

fn key_file(key: &str) -> String {
    let a = fnv1a(key.as_bytes(), 0xCBF2_9CE4_8422_2325);
    let b = fnv1a(key.as_bytes(), 0x6C62_272E_07BB_0142);
    format!("{a:016x}{b:016x}.vxref")
}

/// Like [`render`], but first looks in `cache_dir` (created if missing) for
/// a render of the same scene and settings and returns it bit for bit; on a
/// miss (or an unreadable or mismatched file) it renders and stores the
/// result. `progress` is only called when rendering.
pub fn render_cached(
    scene: &Scene,
    settings: &Settings,
    cache_dir: &Path,
) -> Result<Image, RefError> {
    render_cached_with_progress(scene, settings, cache_dir, None)
}

/// [`render_cached`] with a progress callback (see [`render`]).
pub fn render_cached_with_progress(
    scene: &Scene,
    settings: &Settings,
    cache_dir: &Path,
    progress: Option<&dyn Fn(f32)>,
) -> Result<Image, RefError> {
    render_cached_with_occluders(scene, settings, None, cache_dir, progress)
}

/// [`render_cached_with_progress`] of [`crate::render_with_occluders`]: the cache key
/// also holds a hash of the particles' shadows (none for `None` or no particles, so
/// such a render shares [`render_cached`]'s file).
pub fn render_cached_with_occluders(
    scene: &Scene,
    settings: &Settings,
    occluders: Option<&crate::Occluders>,
    cache_dir: &Path,
    progress: Option<&dyn Fn(f32)>,
) -> Result<Image, RefError> {
    settings.validate()?;
    let occluders = occluders.filter(|o| !o.is_empty());
    let mut key = cache_key(scene, settings)?;
    if let Some(o) = occluders {
        key.push_str(&format!("\nparticle shadows: {:016x}", o.hash()));
    }
    let path = cache_dir.join(key_file(&key));
    if path.exists() {
        if let Ok((stored, image)) = read_file(&path) {
            if stored == key {
                return Ok(image);
            }
        }
    }
    let image = crate::render_with_occluders(scene, settings, occluders, progress)?;
    // a render that cannot be stored is still returned: the cache only saves time
    if let Err(e) = store(cache_dir, &path, &key, &image) {
        let _ = writeln!(
            std::io::stderr(),
            "voxlight-reference: warning: could not cache the render: {e}"
        );
    }
    Ok(image)
}

/// Writes to a temporary name unique to this process and call, then renames, so
/// readers never see a partial file and concurrent writers of one key do not
/// share a temporary file.
fn store(cache_dir: &Path, path: &Path, key: &str, image: &Image) -> Result<(), RefError> {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    std::fs::create_dir_all(cache_dir).map_err(|e| RefError::io(cache_dir, e))?;
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = cache_dir.join(format!(".{}.tmp{}-{n}", key_file(key), std::process::id()));
    let written = write_file(&tmp, key, image)
        .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| RefError::io(path, e)));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Writes `image` in the cache's binary format (with an empty key).
/// Replaces an existing file, as `std::fs::write` does: callers that must not
/// (the CLI, the example) check first.
pub fn write_image(path: &Path, image: &Image) -> Result<(), RefError> {
    write_file(path, "", image)
}

/// Reads a file written by [`write_image`] or the cache.
pub fn read_image(path: &Path) -> Result<Image, RefError> {
    read_file(path).map(|(_, image)| image)
}

fn write_file(path: &Path, key: &str, image: &Image) -> Result<(), RefError> {
    let n = image.width as usize * image.height as usize;
    if image.pixels.len() != n || image.std_error.len() != n || image.samples.len() != n {
        return Err(RefError::SizeMismatch(format!(
            "image {}x{} with {} pixels, {} errors, {} sample counts",
            image.width,
            image.height,
            image.pixels.len(),
            image.std_error.len(),
            image.samples.len()
        )));
    }
    let mut buf = Vec::with_capacity(64 + key.len() + n * 28);
    buf.extend_from_slice(MAGIC);
    buf.extend_from_slice(&(key.len() as u64).to_le_bytes());
    buf.extend_from_slice(key.as_bytes());
    buf.extend_from_slice(&image.width.to_le_bytes());
    buf.extend_from_slice(&image.height.to_le_bytes());
    let r = &image.report;
    buf.extend_from_slice(&r.mean_rel_error.to_le_bytes());
    buf.extend_from_slice(&r.max_rel_error.to_le_bytes());
    buf.extend_from_slice(&r.mc_pixels.to_le_bytes());
    buf.extend_from_slice(&r.unconverged_pixels.to_le_bytes());
    buf.extend_from_slice(&r.total_samples.to_le_bytes());
    buf.extend_from_slice(&r.triangles.to_le_bytes());
    for p in image.pixels.iter().chain(&image.std_error) {
        for c in p {
            buf.extend_from_slice(&c.to_le_bytes());
        }
    }
    for s in &image.samples {
        buf.extend_from_slice(&s.to_le_bytes());
    }
    crate::output::write_file(path, &buf)
}

struct Reader<'a> {
    data: &'a [u8],
    path: &'a Path,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], RefError> {
        if self.data.len() < n {
            return Err(RefError::CorruptCache {
                path: self.path.to_path_buf(),
                reason: "truncated".into(),
            });
        }
        let (a, b) = self.data.split_at(n);
        self.data = b;
        Ok(a)
    }
    fn u32(&mut self) -> Result<u32, RefError> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().unwrap_or([0; 4]),
        ))
    }
    fn u64(&mut self) -> Result<u64, RefError> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or([0; 8]),
        ))
    }
    fn f32(&mut self) -> Result<f32, RefError> {
        Ok(f32::from_bits(self.u32()?))
    }
}

fn read_file(path: &Path) -> Result<(String, Image), RefError> {
    let data = std::fs::read(path).map_err(|e| RefError::io(path, e))?;
    let corrupt = |reason: &str| RefError::CorruptCache {
        path: path.to_path_buf(),
        reason: reason.into(),
    };
    let mut r = Reader { data: &data, path };
    if r.take(8)? != MAGIC {
        return Err(corrupt("not a voxlight reference file (bad magic)"));
    }
    let key_len = r.u64()? as usize;
    let key =
        String::from_utf8(r.take(key_len)?.to_vec()).map_err(|_| corrupt("key is not UTF-8"))?;
    let width = r.u32()?;
    let height = r.u32()?;
    let report = Report {
        mean_rel_error: r.f32()?,
        max_rel_error: r.f32()?,
        mc_pixels: r.u32()?,
        unconverged_pixels: r.u32()?,
        total_samples: r.u64()?,
        triangles: r.u32()?,
    };
    let n = width as usize * height as usize;
    if n.checked_mul(28) != Some(r.data.len()) {
        return Err(corrupt("pixel data does not match the image size"));
    }
    let rgb = |r: &mut Reader| -> Result<Vec<[f32; 3]>, RefError> {
        (0..n).map(|_| Ok([r.f32()?, r.f32()?, r.f32()?])).collect()
    };
    let pixels = rgb(&mut r)?;
    let std_error = rgb(&mut r)?;
    let samples = (0..n).map(|_| r.u32()).collect::<Result<_, _>>()?;
    Ok((
        key,
        Image {
            width,
            height,
            pixels,
            std_error,
            samples,
            report,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::model_hash;
    use voxlight_scene::Scene;

    #[test]
    fn the_model_hash_follows_the_lights_the_sun_and_the_camera() {
        let base = Scene::builtin("diorama").unwrap();
        let h = model_hash(&base);
        assert_eq!(
            model_hash(&base.clone()),
            h,
            "the same scene, the same hash"
        );
        // what the model evaluates: a light's falloff (its radius), the sun's
        // direction, the camera's matrices and rays
        let mut changed = Vec::new();
        let mut s = base.clone();
        s.lights[0].radius *= 1.5;
        changed.push(("a light's radius", s));
        let mut s = base.clone();
        s.lights[0].falloff = voxlight_scene::Falloff::Smooth;
        changed.push(("a light's falloff curve", s));
        let mut s = base.clone();
        s.camera.fov += 1.0;
        changed.push(("the field of view", s));
        let mut s = base.clone();
        s.camera.position[0] += 0.5;
        changed.push(("the camera position", s));
        let mut s = base.clone();
        s.sun = Some(voxlight_scene::Sun {
            direction: [0.3, -1.0, 0.2],
            colour: [1.0; 3],
            intensity: 1.0,
        });
        changed.push(("the sun", s));
        for (what, s) in &changed {
            assert_ne!(model_hash(s), h, "{what} left the model hash as it was");
        }
        // what it does not evaluate (the RON text in the key covers that)
        let mut s = base.clone();
        s.objects[0].material.albedo = [0.1, 0.2, 0.3];
        assert_eq!(model_hash(&s), h);
    }
}
