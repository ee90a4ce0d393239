//! A shadow technique of your own in the standard frame, A/B against the talk's
//! gather and measured against the ground truth.
//!
//! `cargo run --release --example custom_shadow -- [SCENE] [OUT.png]`
//! (defaults: `diorama`, `custom_shadow.png`; 160x90, a few seconds on 2 CPU cores
//! under lavapipe; the reference render is cached in `.voxlight-cache`). It never
//! overwrites the PNG.
//!
//! The technique here, `darkest tap`, marches the same rays as the gather but keeps
//! only the densest coverage it meets, `visibility = 1 - max(coverage)`: hard-edged,
//! and blind to several thin occluders in a row. It is a [`Visibility`] term: WGSL
//! for `fn visibility(pos, to_light, light) -> f32` and the parameters it takes;
//! the splat node does the rest. A whole new node works the same way through
//! `Graph::replace`, as long as it writes `sh0` and `sh1` as the readers need them.

use voxlight::graph::params::{self, Params};
use voxlight::graph::{Gpu, ParamError, TextureSlot};
use voxlight::lightvol::{SplatNode, Visibility};
use voxlight::reference::{self, metrics};
use voxlight::{scene::Scene, standard_graph, Renderer};

/// Parameters of the term, settable as `shadow.taps` like any node's.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct DarkestParams {
    /// Taps per ray.
    taps: u32,
}

impl Params for DarkestParams {
    fn validate(&self) -> Result<(), String> {
        if !(1..=128).contains(&self.taps) {
            return Err("taps must be in 1..=128".into());
        }
        Ok(())
    }
}

struct Darkest(DarkestParams);

// `@group(1)` is the term's own: by default (`Visibility::prepare`) the texture of the
// slot `reads` names at binding 0 and a trilinear sampler at binding 1.
const WGSL: &str = r#"
@group(1) @binding(0) var coverage: texture_3d<f32>;
@group(1) @binding(1) var coverage_sampler: sampler;

fn visibility(pos: vec3<f32>, to_light: vec3<f32>, light: u32) -> f32 {
    let taps = max(u32(vis_params.x), 1u);
    // as far as the gather marches: 0.875 of the way, at most 0.875 of the volume
    let reach = to_light * min(0.875, 0.875 / max(length(to_light), 1e-6));
    var darkest = 0.0;
    for (var i = 1u; i <= taps; i++) {
        let p = pos + reach * f32(i) / f32(taps);
        if (all(p >= vec3<f32>(0.0)) && all(p <= vec3<f32>(1.0))) {
            darkest = max(darkest, textureSampleLevel(coverage, coverage_sampler, p, 0.0).r);
        }
    }
    return 1.0 - saturate(darkest);
}
"#;

impl Visibility for Darkest {
    fn technique(&self) -> &str {
        "darkest tap"
    }
    fn wgsl(&self) -> String {
        WGSL.to_string()
    }
    fn uniform(&self) -> [f32; 4] {
        [self.0.taps as f32, 0.0, 0.0, 0.0]
    }
    fn reads(&self) -> Option<TextureSlot> {
        Some(voxlight::pyramid::PYRAMID)
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.0)
    }
    fn set_param(&mut self, prefix: &str, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.0, prefix, key, value)
    }
}

/// Runs two frames of `g` (the first warms up) and prints the shadow node's time and
/// the frame's errors against `truth`; hands the GPU back with the tonemapped pixels.
fn measure(
    gpu: Gpu,
    g: voxlight::graph::Graph,
    truth: &reference::Image,
    [w, h]: [u32; 2],
) -> Result<(Gpu, Vec<u8>), Box<dyn std::error::Error>> {
    let technique = g.node("shadow")?.technique().to_string();
    let mut r = Renderer::new(gpu, g, [w, h])?;
    r.frame()?;
    let t = r.frame()?;
    let hdr: Vec<[f32; 3]> = r
        .read_hdr()?
        .chunks_exact(4)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let m = metrics::compare(truth, &hdr, 1.0)?;
    let shadow_ms = t
        .nodes
        .iter()
        .find(|n| n.label == "shadow")
        .and_then(|n| n.gpu_ms)
        .unwrap_or(f64::NAN);
    println!(
        "{technique:26} shadow node {shadow_ms:7.1} ms   FLIP {:.4}   RMSE {:.4}",
        m.flip_mean, m.rmse
    );
    let png = r.read_output()?;
    Ok((r.into_gpu(), png))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene_name = args.first().map_or("diorama", String::as_str);
    let out = std::path::PathBuf::from(args.get(1).map_or("custom_shadow.png", String::as_str));
    if out.exists() {
        return Err(format!("{} exists; remove it or name another file", out.display()).into());
    }
    let size = [160, 90];
    let scene = Scene::open(scene_name)?;
    // the ground truth at the same size (cached in .voxlight-cache)
    let truth = reference::render_cached(
        &scene,
        &reference::Settings::new(size[0], size[1]),
        ".voxlight-cache".as_ref(),
    )?;
    let gpu = Gpu::new()?;

    // A: the standard frame, the talk's gather
    let (gpu, _) = measure(gpu, standard_graph(&scene, size[0], size[1])?, &truth, size)?;

    // B: the same frame with the shadow node's visibility swapped
    let mut g = standard_graph(&scene, size[0], size[1])?;
    g.replace(
        "shadow",
        SplatNode::new("shadow", Darkest(DarkestParams { taps: 24 })),
    )?;
    // its parameters are the graph's like any other's (`--set shadow.taps=8`)
    g.set_param("shadow.taps", "8")?;
    let (_, png) = measure(gpu, g, &truth, size)?;
    voxlight::write_png(&out, &png, size[0], size[1], false)?;
    println!("wrote {}", out.display());
    Ok(())
}
