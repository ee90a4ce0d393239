//! The raymarched gather visibility.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::{wgpu, ParamError, TextureNeeds, TextureSlot};
use voxlight_lightvol::{SplatNode, Visibility};
use voxlight_pyramid::{LEVELS, PYRAMID};

/// Parameters of the gather (`--set shadow.KEY=VALUE`), defaults from the talk's code.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GatherParams {
    /// Samples of the march toward the light, counting the one at the voxel itself:
    /// `samples - 1` coverage taps (talk: `const int samples = 24`).
    pub samples: u32,
    /// Longest march, in volume texture space (talk: `const float max_length = .875`).
    pub max_length: f32,
    /// Darkening per unit of occlusion (talk: `env *= saturate(1 - occ * .75)`).
    pub strength: f32,
    /// Pyramid level sampled (0 = 180p x 16); a fractional level blends the two
    /// nearest, as `textureSampleLevel` does.
    pub level: f32,
}

impl Default for GatherParams {
    fn default() -> Self {
        GatherParams {
            samples: 24,
            max_length: 0.875,
            strength: 0.75,
            level: 0.0,
        }
    }
}

impl Params for GatherParams {
    fn validate(&self) -> Result<(), String> {
        if !(2..=256).contains(&self.samples) {
            return Err("samples must be in 2..=256".into());
        }
        if !(self.max_length > 0.0 && self.max_length <= 2.0) {
            return Err("max_length must be in (0, 2]".into());
        }
        if !(self.strength >= 0.0 && self.strength <= 4.0) {
            return Err("strength must be in [0, 4]".into());
        }
        if !(self.level >= 0.0 && self.level <= (LEVELS - 1) as f32) {
            return Err(format!("level must be in [0, {}]", LEVELS - 1));
        }
        Ok(())
    }
}

/// The talk's raymarched gather through the coverage pyramid.
#[derive(Clone, Debug, Default)]
pub struct Gather {
    params: GatherParams,
}

impl Gather {
    /// The gather with `params`, checked (`samples` in 2..=256, `max_length` in
    /// (0, 2], `strength` in [0, 4], `level` in [0, 2]).
    pub fn new(params: GatherParams) -> Result<Self, ParamError> {
        params::check("shadow", &params)?;
        Ok(Gather { params })
    }

    /// Its parameters (change them with `set_param`, which checks them).
    pub fn params(&self) -> &GatherParams {
        &self.params
    }
}

impl Visibility for Gather {
    fn technique(&self) -> &str {
        "raymarched gather"
    }
    fn wgsl(&self) -> String {
        crate::GATHER_WGSL.to_string()
    }
    fn uniform(&self) -> [f32; 4] {
        let p = &self.params;
        [p.samples as f32, p.max_length, p.strength, p.level]
    }
    fn reads(&self) -> Option<TextureSlot> {
        Some(PYRAMID)
    }
    fn needs(&self) -> TextureNeeds {
        TextureNeeds::dimension(wgpu::TextureDimension::D3)
            .with_min_mips(TextureNeeds::mips_for_level(self.params.level))
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, prefix: &str, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, prefix, key, value)
    }
}

/// The `shadow` node: lights splatted into `sh0`/`sh1` with the gather as
/// visibility; `params` are checked as [`Gather::new`] does.
pub fn gather_node(params: GatherParams) -> Result<SplatNode, ParamError> {
    Ok(SplatNode::new("shadow", Gather::new(params)?))
}

/// The gather on the CPU: `sample(uvw)` is the coverage at a texture-space point
/// (trilinear, as the GPU's sampler), `pos` and `to_light` as in the shader; taps
/// outside the volume (texture space beyond [0, 1]) count as empty.
pub fn gather_cpu(
    params: &GatherParams,
    pos: [f32; 3],
    to_light: [f32; 3],
    sample: impl Fn([f32; 3]) -> f32,
) -> f32 {
    let l = (to_light[0].powi(2) + to_light[1].powi(2) + to_light[2].powi(2)).sqrt();
    let lscale = params.max_length.min(params.max_length / l.max(1e-6));
    let ff = to_light.map(|v| v * lscale);
    let n = params.samples as i32;
    let (mut occ, mut last) = (0.0f32, 0.0f32);
    for i in (2..=n).rev() {
        let t = i as f32 / n as f32;
        let p = [pos[0] + ff[0] * t, pos[1] + ff[1] * t, pos[2] + ff[2] * t];
        // beyond the volume there is no coverage
        let inside = p.iter().all(|v| (0.0..=1.0).contains(v));
        let s = if inside { sample(p) } else { 0.0 };
        occ += (s - last).clamp(0.0, 1.0);
        last = s;
    }
    (1.0 - occ * params.strength).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gather_node_checks_its_parameters() {
        for (params, field) in [
            (
                GatherParams {
                    samples: 0,
                    ..Default::default()
                },
                "samples",
            ),
            (
                GatherParams {
                    samples: 1,
                    ..Default::default()
                },
                "samples",
            ),
            (
                GatherParams {
                    max_length: f32::NAN,
                    ..Default::default()
                },
                "max_length",
            ),
            (
                GatherParams {
                    strength: -1.0,
                    ..Default::default()
                },
                "strength",
            ),
            (
                GatherParams {
                    level: 2.5,
                    ..Default::default()
                },
                "level",
            ),
        ] {
            match gather_node(params) {
                Err(ParamError::InvalidValue { key, reason, .. }) => {
                    assert_eq!(key, "shadow");
                    assert!(reason.contains(field), "{reason}");
                }
                Err(e) => panic!("{field}: {e}"),
                Ok(_) => panic!("{field}: accepted"),
            }
        }
        assert!(gather_node(GatherParams::default()).is_ok());
    }
}
