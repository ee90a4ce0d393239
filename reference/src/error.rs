//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong while rendering, caching, writing or
/// comparing reference images. No function of this crate panics on user
/// input; bad input becomes one of these.
#[derive(Debug, thiserror::Error)]
pub enum RefError {
    /// A [`Settings`](crate::Settings) value is out of range.
    #[error("invalid reference setting `{field}`: {reason}")]
    InvalidSetting {
        /// The offending field, e.g. `width` or `target_rel_error`.
        field: &'static str,
        /// Why it is rejected.
        reason: String,
    },
    /// The scene is invalid (non-finite positions, a degenerate camera: the scene
    /// crate's validation names the field) or could not be tessellated (for
    /// example a missing OBJ file).
    #[error("scene error: {0}")]
    Scene(#[from] voxlight_scene::SceneError),
    /// Reading or writing a file failed.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Encoding an image (PNG, EXR) failed.
    #[error("cannot write image {}: {source}", path.display())]
    Image {
        /// The file being written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: image::ImageError,
    },
    /// A cache file exists but is not a valid reference image.
    #[error("corrupt cache file {}: {reason}", path.display())]
    CorruptCache {
        /// The cache file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A particle given to [`composite_particles`](crate::composite_particles) is out
    /// of range.
    #[error("particles[{index}].{field}: {reason}")]
    InvalidParticle {
        /// Its index in the list given.
        index: usize,
        /// The field at fault.
        field: &'static str,
        /// Why it is rejected.
        reason: String,
    },
    /// The scene asks for something this function does not model (the field says
    /// what).
    #[error("`{field}` is not supported here: {reason}")]
    Unsupported {
        /// The scene's field at fault, e.g. `camera.velocity`.
        field: &'static str,
        /// What is not modelled.
        reason: String,
    },
    /// Two images (or an image and its declared size) do not match.
    #[error("image size mismatch: {0}")]
    SizeMismatch(String),
}

impl RefError {
    pub(crate) fn setting(field: &'static str, reason: impl Into<String>) -> Self {
        RefError::InvalidSetting {
            field,
            reason: reason.into(),
        }
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        RefError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
