//! Render settings.

use serde::{Deserialize, Serialize};

use crate::RefError;

/// Which lighting terms a render includes. Each can be rendered alone so
/// that every pipeline node can be compared with its own ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Terms {
    /// Point lights and the sun: diffuse plus specular, with exact
    /// (deterministic) shadow rays.
    pub direct: bool,
    /// Sky/ambient light `albedo * sky * S`, with `S` the cosine-weighted
    /// sky visibility (Monte Carlo).
    pub sky: bool,
    /// The homogeneous medium: attenuation `exp(-sigma t)` of the surface
    /// radiance and single-scattered light of the point lights and the sun
    /// (Monte Carlo). Off means no medium at all.
    pub fog: bool,
    /// Emitted light of surfaces.
    pub emissive: bool,
}

impl Default for Terms {
    /// All terms on.
    fn default() -> Self {
        Terms::ALL
    }
}

impl Terms {
    /// Every term.
    pub const ALL: Terms = Terms {
        direct: true,
        sky: true,
        fog: true,
        emissive: true,
    };
    /// No term (renders black).
    pub const NONE: Terms = Terms {
        direct: false,
        sky: false,
        fog: false,
        emissive: false,
    };
    /// Only the direct light of point lights and the sun.
    pub const DIRECT: Terms = Terms {
        direct: true,
        ..Terms::NONE
    };
    /// Only the sky/ambient term.
    pub const SKY: Terms = Terms {
        sky: true,
        ..Terms::NONE
    };
    /// Only the fog's in-scattered light.
    pub const FOG: Terms = Terms {
        fog: true,
        ..Terms::NONE
    };
    /// Only emission.
    pub const EMISSIVE: Terms = Terms {
        emissive: true,
        ..Terms::NONE
    };
}

/// Everything that controls a reference render. Serialised as JSON into the
/// cache key, so two renders with equal settings and scene are identical.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Image width in pixels (`>= 1`).
    pub width: u32,
    /// Image height in pixels (`>= 1`).
    pub height: u32,
    /// The lighting terms to include.
    pub terms: Terms,
    /// Per-pixel convergence target: sampling stops once the relative
    /// standard error of the pixel's luminance,
    /// `std_error / max(mean, error_floor)`, is at or below this. In
    /// `(0, 1]`; default 0.01.
    pub target_rel_error: f32,
    /// Absolute luminance floor of the relative error, so that black pixels
    /// converge (`> 0`, default 1e-3).
    pub error_floor: f32,
    /// Fewest Monte Carlo passes per pixel (`>= 2`, so a variance can be
    /// estimated reliably; the stopping rule underestimates errors when this
    /// is small). Default 32.
    pub min_samples: u32,
    /// Most Monte Carlo passes per pixel (`>= min_samples`). Default 4096.
    pub max_samples: u32,
    /// Passes between convergence checks (`>= 1`). Default 4.
    pub batch: u32,
    /// One pass traces `sky_strata^2` stratified cosine-weighted sky rays
    /// (`>= 1`). Default 8.
    pub sky_strata: u32,
    /// One pass marches `fog_strata` jittered strata per light (`>= 1`).
    /// Default 16.
    pub fog_strata: u32,
    /// Seed of the per-pixel random streams.
    pub seed: u64,
    /// Camera rays per pixel along each axis (1..=8): each pixel is the mean of
    /// `supersample^2` sub-pixels on a regular grid over its area, the box-filtered
    /// image an anti-aliasing node aims at. Each sub-pixel samples to
    /// `supersample` times `target_rel_error` (at most 1), so that the pixel, their
    /// mean, meets about the target: the Monte Carlo work stays about that of one
    /// ray per pixel. Default 1, one ray through the pixel centre (a lens or a moving
    /// camera takes more, [`rays_a_side`](crate::rays_a_side)).
    pub supersample: u32,
    /// Exposure multiplier (`> 0`) for the tonemapped 8-bit images; not applied
    /// to the linear data, and not read by [`write_png`](crate::write_png) or
    /// [`Image::to_rgb8`](crate::Image::to_rgb8), which take it as an argument:
    /// callers pass it on (as the `reference` command does). Not part of the cache
    /// key. Default 1.
    pub exposure: f32,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            width: 320,
            height: 180,
            terms: Terms::ALL,
            target_rel_error: 0.01,
            error_floor: 1e-3,
            min_samples: 32,
            max_samples: 4096,
            batch: 4,
            sky_strata: 8,
            fog_strata: 16,
            seed: 0,
            supersample: 1,
            exposure: 1.0,
        }
    }
}

impl Settings {
    /// Default settings at the given size.
    pub fn new(width: u32, height: u32) -> Self {
        Settings {
            width,
            height,
            ..Settings::default()
        }
    }

    /// The same settings with other terms (builder style).
    pub fn with_terms(mut self, terms: Terms) -> Self {
        self.terms = terms;
        self
    }

    /// Checks every value; the error names the first bad field.
    pub fn validate(&self) -> Result<(), RefError> {
        if self.width == 0 {
            return Err(RefError::setting("width", "must be at least 1"));
        }
        if self.height == 0 {
            return Err(RefError::setting("height", "must be at least 1"));
        }
        if !(1..=8).contains(&self.supersample) {
            return Err(RefError::setting(
                "supersample",
                format!("must be in 1..=8, got {}", self.supersample),
            ));
        }
        let pixels = (self.width as u64) * (self.height as u64);
        if pixels > 1 << 28 {
            return Err(RefError::setting(
                "width",
                "width * height exceeds 2^28 pixels",
            ));
        }
        let s = self.supersample as u64;
        if pixels * s * s > 1 << 28 {
            return Err(RefError::setting(
                "supersample",
                format!(
                    "width * height * supersample^2 exceeds 2^28 rays ({} x {} x {s}^2)",
                    self.width, self.height
                ),
            ));
        }
        let t = self.target_rel_error;
        if !(t.is_finite() && t > 0.0 && t <= 1.0) {
            return Err(RefError::setting(
                "target_rel_error",
                format!("must be in (0, 1], got {t}"),
            ));
        }
        let f = self.error_floor;
        if !(f.is_finite() && f > 0.0) {
            return Err(RefError::setting(
                "error_floor",
                format!("must be finite and > 0, got {f}"),
            ));
        }
        if self.min_samples < 2 {
            return Err(RefError::setting("min_samples", "must be at least 2"));
        }
        if self.max_samples < self.min_samples {
            return Err(RefError::setting(
                "max_samples",
                format!(
                    "must be >= min_samples ({}), got {}",
                    self.min_samples, self.max_samples
                ),
            ));
        }
        if self.batch == 0 {
            return Err(RefError::setting("batch", "must be at least 1"));
        }
        if self.sky_strata == 0 || self.sky_strata > 64 {
            return Err(RefError::setting("sky_strata", "must be in 1..=64"));
        }
        if self.fog_strata == 0 || self.fog_strata > 4096 {
            return Err(RefError::setting("fog_strata", "must be in 1..=4096"));
        }
        let e = self.exposure;
        if !(e.is_finite() && e > 0.0) {
            return Err(RefError::setting(
                "exposure",
                format!("must be finite and > 0, got {e}"),
            ));
        }
        Ok(())
    }
}
