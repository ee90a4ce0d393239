//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong while reading, checking or tessellating a scene.
///
/// Every variant carries enough context to tell the user *where* the problem
/// is: a `line:column` for syntax errors, a field path such as
/// `lights[3].radius` for semantic errors, and the offending file for I/O and
/// OBJ errors.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The RON text could not be parsed, or did not match the scene schema
    /// (unknown field, missing field, wrong type).
    #[error(
        "scene syntax error at {line}:{column}{}: {message}",
        field.as_deref().map(|f| format!(" in `{f}`")).unwrap_or_default()
    )]
    Syntax {
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// Path of the value being read, e.g. `objects[0].shape.Sphere.radius` (the shape's variant
        /// included), where the text parsed but did not match the schema.
        field: Option<String>,
        /// What the parser expected or found.
        message: String,
    },
    /// The scene parsed but a value is out of range or inconsistent.
    #[error("invalid scene: {field}: {reason}")]
    Invalid {
        /// Path of the offending value, e.g. `objects[1].shape.size`.
        field: String,
        /// Why the value is rejected.
        reason: String,
    },
    /// An OBJ file referenced by a `Mesh` shape is missing, unreadable or
    /// malformed.
    #[error("OBJ error in {field} ({}): {message}", path.display())]
    Obj {
        /// Path of the scene field that references the file, e.g.
        /// `objects[4].shape.path`.
        field: String,
        /// The file as resolved against the scene's directory.
        path: PathBuf,
        /// What is wrong with it (with a line number for parse errors).
        message: String,
    },
    /// A scene file could not be read.
    #[error("cannot read scene file {}: {source}", path.display())]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// [`Scene::builtin`](crate::Scene::builtin) was asked for a name that is
    /// not built in.
    #[error("unknown built-in scene `{name}` (available: {})", available.join(", "))]
    UnknownBuiltin {
        /// The requested name.
        name: String,
        /// The names that do exist.
        available: Vec<String>,
    },
}

impl SceneError {
    /// Shorthand for an [`SceneError::Invalid`] error.
    pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        SceneError::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// Converts a RON parse error (with its position) into a
    /// [`SceneError::Syntax`].
    pub(crate) fn from_ron(err: ron::error::SpannedError) -> Self {
        SceneError::Syntax {
            line: err.span.start.line,
            column: err.span.start.col,
            field: None,
            message: err.code.to_string(),
        }
    }

    /// Like [`SceneError::from_ron`], naming the field being read (the root `.`
    /// and an unknown place `?` name none).
    pub(crate) fn from_ron_at(err: ron::error::SpannedError, field: String) -> Self {
        let mut e = Self::from_ron(err);
        if let SceneError::Syntax { field: f, .. } = &mut e {
            *f = (field != "." && !field.contains('?')).then_some(field);
        }
        e
    }
}
