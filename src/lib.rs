//! voxlight: the lighting system of *LittleBigPlanet 2* (Evans & Kirczenow, SIGGRAPH
//! 2011) as a render graph of swappable nodes, on wgpu.
//!
//! The standard frame ([`standard_graph`]) is
//! `scene -> voxelize -> pyramid -> shadow (splat + gather) -> forward -> fog -> gloop
//! -> particles -> aa -> dof -> motion_blur -> bloom -> tonemap`, with the particles'
//! shadow volume before `shadow` and the `sky` sweep between `pyramid` and `forward`
//! when `forward.skylight` is on.
//! Each technique's crate provides its nodes (`voxel`: scene and voxelize; `pyramid`;
//! `shadow`: the gather, the smear and the sky sweep; `lightvol`: splat, forward, fog,
//! gloop, particles, aa (MLAA, off by default), dof, motion blur, bloom and tonemap),
//! re-exported here; [`Renderer`] compiles the graph for a GPU and turns
//! frames into images, and [`bench`](mod@bench) times them.

#![warn(missing_docs)]

use std::path::{Path, PathBuf};

pub use voxlight_flip as flip;
pub use voxlight_graph as graph;
pub use voxlight_lightvol as lightvol;
pub use voxlight_pyramid as pyramid;
pub use voxlight_reference as reference;
pub use voxlight_scene as scene;
pub use voxlight_shadow as shadow;
pub use voxlight_voxel as voxel;

use graph::{CompiledGraph, FrameTimings, Gpu, Graph, GraphError, ParamError};
use scene::{Scene, SceneError};

/// Anything that can go wrong between a scene file and an image.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scene file.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// Graph wiring or GPU setup.
    #[error(transparent)]
    Graph(#[from] GraphError),
    /// A `--set` parameter.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A file could not be written.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The reference renderer.
    #[error(transparent)]
    Reference(#[from] voxlight_reference::RefError),
    /// The fluid solver rejected its setup.
    #[error(transparent)]
    Flip(#[from] voxlight_flip::FlipError),
    /// A particle sprite out of range.
    #[error(transparent)]
    Sprite(#[from] lightvol::SpriteError),
    /// One run of a `compare` sweep failed; the report written so far holds the
    /// runs before it.
    #[error("run {id} ({settings}) failed: {source}; {out} holds the {id} run(s) before it")]
    Run {
        /// The run's index.
        id: usize,
        /// Its settings, `key=value` separated by spaces.
        settings: String,
        /// The report's directory.
        out: PathBuf,
        /// What went wrong.
        source: Box<Error>,
    },
    /// Standard output could not be written (a closed pipe, a full disk).
    #[error("cannot write to standard output: {0}")]
    Stdout(std::io::Error),
    /// An output file exists and overwriting was not asked for.
    #[error("{0} already exists; pass --force to overwrite it")]
    Exists(PathBuf),
    /// A command-line value out of range.
    #[error("invalid {name}: {reason}")]
    Arg {
        /// The argument.
        name: &'static str,
        /// Why.
        reason: String,
    },
}

/// Removes the files directly in `dir` that an earlier run of a command wrote
/// (`ours` matches their names: `run003.png`, `frame_0041.png`), so that a run
/// with `--force` into the same directory leaves no images of the last one beside
/// its own. Other files are kept. Returns how many were removed.
pub fn remove_earlier_outputs(dir: &Path, ours: impl Fn(&str) -> bool) -> Result<usize, Error> {
    let err = |e: std::io::Error| Error::Write {
        path: dir.to_path_buf(),
        message: e.to_string(),
    };
    let mut removed = 0;
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(0);
    };
    for entry in entries {
        let entry = entry.map_err(err)?;
        let is_file = entry.file_type().is_ok_and(|t| t.is_file());
        if is_file && ours(&entry.file_name().to_string_lossy()) {
            std::fs::remove_file(entry.path()).map_err(err)?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// Whether `name` is `prefix`, then at least `digits` decimal digits (a number
/// padded to `digits`, or longer), then one of `rest`.
///
/// ```
/// assert!(voxlight::numbered("run003-heatmap.png", "run", 3, &[".png", "-heatmap.png"]));
/// assert!(voxlight::numbered("run1000.png", "run", 3, &[".png"]));
/// assert!(!voxlight::numbered("run03.png", "run", 3, &[".png"]));
/// assert!(!voxlight::numbered("run003.png.bak", "run", 3, &[".png"]));
/// ```
pub fn numbered(name: &str, prefix: &str, digits: usize, rest: &[&str]) -> bool {
    name.strip_prefix(prefix).is_some_and(|t| {
        let n = t.bytes().take_while(u8::is_ascii_digit).count();
        n >= digits && rest.contains(&&t[n..])
    })
}

/// Output slot of the standard frame.
pub const OUTPUT: graph::TextureSlot = lightvol::LDR;

/// The standard LBP2 frame for `scene` at `width` x `height`.
pub fn standard_graph(scene: &Scene, width: u32, height: u32) -> Result<Graph, Error> {
    for (name, v) in [("--width", width), ("--height", height)] {
        if !(1..=8192).contains(&v) {
            return Err(Error::Arg {
                name,
                reason: format!("{v} must be in 1..=8192 pixels"),
            });
        }
    }
    let mut g = Graph::new();
    g.add(voxel::SceneNode::new(scene, width as f32 / height as f32)?)?;
    g.add(voxel::VoxelizeNode::new(scene))?;
    g.add(pyramid::PyramidNode::new())?;
    // the particles' shadows: none (an empty volume, no march) unless given
    // ([`with_particles`])
    g.add(lightvol::ParticleVolumeNode::new())?;
    g.add(shadow::gather_node(Default::default())?.with_particle_shadows())?;
    // read only with forward.skylight=true, and culled otherwise
    g.add(shadow::SkyNode::new())?;
    g.add(lightvol::ForwardNode::new(width, height))?;
    g.add(lightvol::FogNode::new(scene, width, height))?;
    // water drawn as a liquid surface over the fogged frame: none (a copy) unless
    // given ([`with_fluids`])
    g.add(lightvol::GloopNode::reading(scene, lightvol::FOGGED))?;
    // particles laid over it: none (a copy) unless given ([`with_particles`])
    g.add(lightvol::ParticlesNode::reading(scene, lightvol::HDR_GLOOP))?;
    // anti-aliasing, off by default (a copy); `--set aa.technique=mlaa` swaps MLAA in
    g.add(lightvol::AaOff::reading(lightvol::HDR_PARTICLES))?;
    // depth of field through the scene camera's lens: a copy for a pinhole camera;
    // the transparent layers blurred apart from the surface behind them
    g.add(lightvol::DofNode::reading(scene, lightvol::HDR_AA).with_layers())?;
    // motion blur of the scene camera's and objects' motion over its shutter: a copy
    // for a still scene; the transparent layers smeared by their own motion, split as
    // the depth of field hands them on
    g.add(
        lightvol::MotionBlurNode::reading(scene, lightvol::HDR_DOF)
            .with_layers_of(lightvol::HDR_DOF_FRONT, lightvol::HDR_DOF_BEHIND),
    )?;
    // bloom, off by default (a copy): `--set bloom.strength=0.3` turns it on
    g.add(lightvol::BloomNode::reading(lightvol::HDR_MOTION))?;
    g.add(lightvol::TonemapNode::reading(lightvol::HDR_BLOOM))?;
    Ok(g)
}

/// The standard frame's nodes ([`standard_graph`]) that run by default, in the order
/// the graph runs them (the `sky` node is culled unless `forward.skylight=true`).
pub const STANDARD_NODES: &[&str] = &[
    "scene",
    "voxelize",
    "particle_volume",
    "pyramid",
    "shadow",
    "forward",
    "fog",
    "gloop",
    "particles",
    "aa",
    "dof",
    "motion_blur",
    "bloom",
    "tonemap",
];

/// Puts `sprites` into the standard frame's `particles` node and its
/// `particle_volume` (their shadows): [`with_fluids`] with no water, so it also
/// replaces the `gloop` node with one that draws nothing. Call this before
/// [`apply_settings`], or `particles.*`, `particle_volume.*` and `gloop.*` settings
/// are lost. Seen from `scene`'s camera.
pub fn with_particles(
    g: &mut Graph,
    scene: &Scene,
    sprites: Vec<lightvol::Sprite>,
) -> Result<(), Error> {
    with_fluids(g, scene, Vec::new(), sprites)
}

/// Puts `water` into the standard frame's `gloop` node (drawn as a liquid surface)
/// and `sprites` into its `particles` node (lit alpha sprites), and both into its
/// `particle_volume` (their shadows), replacing the three: call this before
/// [`apply_settings`], or the settings of those nodes are lost. Seen from `scene`'s
/// camera.
pub fn with_fluids(
    g: &mut Graph,
    scene: &Scene,
    water: Vec<lightvol::Sprite>,
    sprites: Vec<lightvol::Sprite>,
) -> Result<(), Error> {
    let all: Vec<lightvol::Sprite> = water.iter().chain(&sprites).copied().collect();
    let shadows = lightvol::ParticleVolumeNode::new().with_sprites(all)?;
    let gloop = lightvol::GloopNode::reading(scene, lightvol::FOGGED).with_sprites(water)?;
    let node =
        lightvol::ParticlesNode::reading(scene, lightvol::HDR_GLOOP).with_sprites(sprites)?;
    g.replace_boxed("gloop", Box::new(gloop))?;
    g.replace_boxed("particles", Box::new(node))?;
    g.replace_boxed("particle_volume", Box::new(shadows))?;
    Ok(())
}

/// The swappable nodes of the standard frame and the techniques each can be:
/// `--set shadow.technique=unshadowed` replaces the node before other settings apply.
pub const TECHNIQUES: &[(&str, &[&str])] = &[
    ("shadow", &["gather", "smear", "unshadowed"]),
    ("aa", &["none", "mlaa"]),
];

/// A default node of technique `name` for the swappable node `label` (see
/// [`TECHNIQUES`]); `None` for an unknown pair.
pub fn technique_node(label: &str, name: &str) -> Option<Box<dyn graph::Node>> {
    match (label, name) {
        ("shadow", "gather") => shadow::gather_node(Default::default())
            .ok()
            .map(|n| Box::new(n.with_particle_shadows()) as Box<dyn graph::Node>),
        ("shadow", "smear") => shadow::smear_node(Default::default())
            .ok()
            .map(|n| Box::new(n.with_particle_shadows()) as Box<dyn graph::Node>),
        ("shadow", "unshadowed") => Some(Box::new(lightvol::SplatNode::unshadowed())),
        ("aa", "none") => Some(Box::new(lightvol::AaOff::reading(lightvol::HDR_PARTICLES))),
        ("aa", "mlaa") => Some(Box::new(lightvol::MlaaNode::reading(
            lightvol::HDR_PARTICLES,
        ))),
        _ => None,
    }
}

/// One `--set` text as its key and value; text without `=` (or without a key) is an
/// error naming `--set`.
pub fn split_set(s: &str) -> Result<(&str, &str), Error> {
    graph::params::split_assignment(s).map_err(|_| Error::Arg {
        name: "--set",
        reason: format!("`{s}` is not of the form KEY=VALUE"),
    })
}

/// Applies `key=value` settings to a graph: first every `LABEL.technique` (which
/// swaps the node), then the node parameters.
pub fn apply_settings(g: &mut Graph, settings: &[String]) -> Result<(), Error> {
    let pairs = settings
        .iter()
        .map(|s| split_set(s))
        .collect::<Result<Vec<_>, _>>()?;
    // an unknown key's error lists every node parameter and technique key
    let with_techniques = |e: ParamError| match e {
        ParamError::UnknownKey { key, mut valid } => {
            valid.extend(technique_keys());
            valid.sort();
            valid.dedup();
            ParamError::UnknownKey { key, valid }
        }
        e => e,
    };
    for (k, v) in pairs.iter().filter(|(k, _)| k.ends_with(".technique")) {
        let label = k.trim_end_matches(".technique");
        let Some((_, names)) = TECHNIQUES.iter().find(|(l, _)| *l == label) else {
            // not a swappable node: a node parameter of that name, if any
            g.set_param(k, v).map_err(with_techniques)?;
            continue;
        };
        // a name may be quoted as JSON, as other string parameters may
        let name = serde_json::from_str::<String>(v).unwrap_or_else(|_| v.to_string());
        let node = technique_node(label, &name).ok_or_else(|| ParamError::InvalidValue {
            key: k.to_string(),
            value: v.to_string(),
            reason: format!("techniques: {}", names.join(", ")),
        })?;
        g.replace_boxed(label, node)?;
    }
    for (k, v) in pairs.iter().filter(|(k, _)| !k.ends_with(".technique")) {
        g.set_param(k, v)
            .map_err(|e| match other_technique_with(g, k) {
                // `shadow.passes` with the gather in place: say which technique has it
                // (only for a key the node in place lacks; a range error of a key it has
                // is its own)
                Some(others) if matches!(e, ParamError::UnknownKey { .. }) => {
                    ParamError::InvalidValue {
                        key: k.to_string(),
                        value: v.to_string(),
                        reason: format!(
                            "a parameter of the {} technique{}, not of {}; set {}.technique={} too",
                            others.join(" and "),
                            if others.len() > 1 { "s" } else { "" },
                            technique_name(g, k.split('.').next().unwrap_or(""))
                                .unwrap_or_default(),
                            k.split('.').next().unwrap_or(""),
                            others.join(" or ")
                        ),
                    }
                }
                _ => with_techniques(e),
            })?;
    }
    Ok(())
}

/// For `LABEL.key` unknown to the node now in `LABEL`: the other techniques of
/// that swappable node that have `key` (`None` if there are none).
fn other_technique_with(g: &Graph, dotted: &str) -> Option<Vec<&'static str>> {
    let (label, key) = dotted.split_once('.')?;
    let now = technique_name(g, label).ok()?;
    let (_, names) = TECHNIQUES.iter().find(|(l, _)| *l == label)?;
    let with: Vec<&'static str> = names
        .iter()
        .copied()
        .filter(|&name| {
            name != now
                && technique_node(label, name).is_some_and(|n| n.params().get(key).is_some())
        })
        .collect();
    (!with.is_empty()).then_some(with)
}

/// The technique name (as `--set LABEL.technique` takes it) of the node now in `label`.
pub fn technique_name(g: &Graph, label: &str) -> Result<String, Error> {
    let current = g.node(label)?.technique().to_string();
    let names = TECHNIQUES
        .iter()
        .find(|(l, _)| *l == label)
        .map(|(_, n)| *n)
        .unwrap_or(&[]);
    Ok(names
        .iter()
        .find(|n| technique_node(label, n).is_some_and(|node| node.technique() == current))
        .map(|n| n.to_string())
        .unwrap_or(current))
}

fn technique_keys() -> Vec<String> {
    let mut keys: Vec<String> = TECHNIQUES
        .iter()
        .map(|(l, _)| format!("{l}.technique"))
        .collect();
    // and the parameters of every technique a swappable node can take
    for (label, names) in TECHNIQUES {
        for name in names.iter() {
            if let Some(serde_json::Value::Object(m)) =
                technique_node(label, name).map(|n| n.params())
            {
                keys.extend(m.keys().map(|k| format!("{label}.{k}")));
            }
        }
    }
    keys
}

/// A compiled standard frame on a GPU.
pub struct Renderer {
    /// The GPU.
    pub gpu: Gpu,
    /// The compiled graph.
    pub graph: CompiledGraph,
    /// Output size.
    pub size: [u32; 2],
}

impl Renderer {
    /// Compiles `g` for the standard output on `gpu`. Where the adapter cannot
    /// filter R32Float (wgpu's GL backend), the coverage volumes switch to RGBA16F
    /// (see [`adapt_to`]).
    /// `size` must be the size of `g`'s output, as it is read back and encoded
    /// at that size; another is an [`Error::Arg`] naming both.
    pub fn new(gpu: Gpu, mut g: Graph, size: [u32; 2]) -> Result<Self, Error> {
        let plan = g.plan(&[OUTPUT.name()])?;
        if let Some(&[w, h, _]) = plan.sizes.get(OUTPUT.name()) {
            if [w, h] != size {
                return Err(Error::Arg {
                    name: "size",
                    reason: format!(
                        "the graph's `{}` slot is {w}x{h}, not the {}x{} asked for",
                        OUTPUT.name(),
                        size[0],
                        size[1]
                    ),
                });
            }
        }
        adapt_to(&gpu, &mut g)?;
        let graph = g.compile(&gpu, &[OUTPUT.name()]).map_err(with_size_keys)?;
        Ok(Renderer { gpu, graph, size })
    }

    /// Runs one frame.
    pub fn frame(&mut self) -> Result<FrameTimings, Error> {
        Ok(self.graph.run(&self.gpu)?)
    }

    /// Reads the tonemapped output as tightly packed sRGB RGBA8.
    pub fn read_output(&self) -> Result<Vec<u8>, Error> {
        Ok(self.graph.read_texture(&self.gpu, OUTPUT, 0)?)
    }

    /// Gives the GPU back (to compile another graph on it).
    pub fn into_gpu(self) -> Gpu {
        self.gpu
    }

    /// Reads the linear HDR image (RGBA f32 per pixel): [`lightvol::HDR_BLOOM`] where
    /// a running node writes it (the `bloom` node of the standard frame), else
    /// [`lightvol::HDR_MOTION`] (the `motion_blur` node), else
    /// [`lightvol::HDR_DOF`] (the `dof` node), else
    /// [`lightvol::HDR_AA`] (the `aa` node), else
    /// [`lightvol::HDR_PARTICLES`] (the particles node), else
    /// [`lightvol::HDR_GLOOP`] (the gloop node), else
    /// [`lightvol::FOGGED`] (the fog node, whatever its label), else the forward pass's
    /// [`lightvol::HDR`]. Either must be
    /// `rgba16float`, as the standard frame's are.
    pub fn read_hdr(&self) -> Result<Vec<f32>, Error> {
        let plan = self.graph.plan();
        let written = |slot: &str| {
            plan.order.iter().find_map(|&i| {
                plan.decls[i]
                    .writes
                    .iter()
                    .find(|w| w.slot == slot)
                    .map(|w| (i, &w.desc))
            })
        };
        let slot = if written(lightvol::HDR_BLOOM.name()).is_some() {
            lightvol::HDR_BLOOM
        } else if written(lightvol::HDR_MOTION.name()).is_some() {
            lightvol::HDR_MOTION
        } else if written(lightvol::HDR_DOF.name()).is_some() {
            lightvol::HDR_DOF
        } else if written(lightvol::HDR_AA.name()).is_some() {
            lightvol::HDR_AA
        } else if written(lightvol::HDR_PARTICLES.name()).is_some() {
            lightvol::HDR_PARTICLES
        } else if written(lightvol::HDR_GLOOP.name()).is_some() {
            lightvol::HDR_GLOOP
        } else if written(lightvol::FOGGED.name()).is_some() {
            lightvol::FOGGED
        } else {
            lightvol::HDR
        };
        if let Some((i, graph::AnyDesc::Texture(d))) = written(slot.name()) {
            if d.format != graph::wgpu::TextureFormat::Rgba16Float {
                return Err(Error::Graph(GraphError::DescMismatch {
                    slot: slot.name().to_string(),
                    reader: "Renderer::read_hdr".to_string(),
                    writer: plan.labels[i].clone(),
                    needs: Box::new(graph::TextureNeeds::d2(
                        graph::wgpu::TextureFormat::Rgba16Float,
                    )),
                    format: d.format,
                    dimension: d.dimension,
                    mips: plan.mips.get(slot.name()).copied().unwrap_or(1),
                }));
            }
        }
        let raw = self.graph.read_texture(&self.gpu, slot, 0)?;
        Ok(graph::texel::decode_f16(&raw))
    }
}

/// The `--set` keys (or flags) that size a slot of the standard frame.
pub fn size_keys(slot: &str) -> Option<&'static str> {
    Some(match slot {
        "coverage_mrt" | "coverage" | "pyramid" => "voxelize.width, voxelize.height",
        "sh0" | "sh1" => "shadow.resolution_scale (of voxelize.width, voxelize.height)",
        "skylight" => "sky.resolution_scale (of voxelize.width, voxelize.height)",
        "particle_density" => {
            "particle_volume.resolution_scale (of voxelize.width, voxelize.height)"
        }
        "scatter" | "scatter_blur" => "fog.height",
        "particle_layer" | "particle_heat" => "particles.resolution_scale (of --width, --height)",
        "gloop_surface" | "gloop_colour" => "gloop.resolution_scale (of --width, --height)",
        "hdr"
        | "depth"
        | "transparent"
        | "transparent_distance"
        | "transparent_velocity"
        | "hdr_fog"
        | "hdr_gloop"
        | "hdr_front"
        | "hdr_behind"
        | "hdr_particles"
        | "hdr_aa"
        | "hdr_dof"
        | "hdr_dof_front"
        | "hdr_dof_behind"
        | "hdr_motion"
        | "hdr_bloom"
        | "velocity"
        | "aa_edges"
        | "aa_weights"
        | "ldr" => "--width, --height",
        _ => return None,
    })
}

/// A slot of the standard frame too large for the device: its error also names the
/// settings that size it.
fn with_size_keys(e: GraphError) -> GraphError {
    match e {
        GraphError::BadSize { slot, node, why } => {
            let why = match size_keys(&slot) {
                Some(keys) => format!("{why} (it is sized by {keys})"),
                None => why,
            };
            GraphError::BadSize { slot, node, why }
        }
        e => e,
    }
}

/// Adjusts parameters the adapter cannot honour: without R32Float filtering the
/// coverage volumes (`pyramid.format`, and `unswizzle.format` where the graph has
/// an `unswizzle` node) switch to RGBA16F, with a warning on standard error for
/// each that was `r32float` (the default, or asked for).
pub fn adapt_to(gpu: &Gpu, g: &mut Graph) -> Result<(), Error> {
    let filterable = gpu
        .features
        .contains(graph::wgpu::Features::FLOAT32_FILTERABLE);
    if !filterable {
        let keys = g.param_keys();
        for key in ["pyramid.format", "unswizzle.format"] {
            if keys.iter().any(|k| k == key) {
                let (label, field) = key.split_once('.').unwrap_or((key, ""));
                let was = g.params()[label][field].clone();
                g.set_param(key, "rgba16float")?;
                if was != "rgba16float" {
                    eprintln!(
                        "voxlight: warning: this adapter cannot filter r32float textures \
                         (no FLOAT32_FILTERABLE); {key} is rgba16float instead of {was}"
                    );
                }
            }
        }
    }
    Ok(())
}

/// Renders one frame of `scene` with `settings` applied; returns RGBA8 sRGB pixels.
pub fn render(
    gpu: Gpu,
    scene: &Scene,
    width: u32,
    height: u32,
    settings: &[String],
) -> Result<Vec<u8>, Error> {
    let mut g = standard_graph(scene, width, height)?;
    apply_settings(&mut g, settings)?;
    let mut r = Renderer::new(gpu, g, [width, height])?;
    r.frame()?;
    r.read_output()
}

/// Writes RGBA8 pixels as a PNG, refusing to replace an existing file unless `force`.
pub fn write_png(
    path: &Path,
    rgba: &[u8],
    width: u32,
    height: u32,
    force: bool,
) -> Result<(), Error> {
    if path.exists() && !force {
        return Err(Error::Exists(path.to_path_buf()));
    }
    let png = reference::encode_rgba8_png(width, height, rgba).map_err(|e| Error::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_bytes(path, &png)
}

/// Writes `bytes` to `path`, reporting every error (a full disk included) and
/// leaving no truncated file behind ([`reference::write_file`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    reference::write_file(path, bytes).map_err(|e| Error::Write {
        path: path.to_path_buf(),
        message: match e {
            reference::RefError::Io { source, .. } => source.to_string(),
            e => e.to_string(),
        },
    })
}

pub mod bench;
pub mod chart;
pub mod compare;
pub mod fluid;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slot_too_large_for_the_device_names_the_settings_that_size_it() {
        let e = with_size_keys(GraphError::BadSize {
            slot: "sh0".into(),
            node: "shadow".into(),
            why: "its width 8192 is more than this device's max_texture_dimension_3d (4096)".into(),
        });
        assert_eq!(
            e.to_string(),
            "slot `sh0` (written by `shadow`) has a bad size: its width 8192 is more than \
             this device's max_texture_dimension_3d (4096) (it is sized by \
             shadow.resolution_scale (of voxelize.width, voxelize.height))"
        );
        // every texture slot of the standard frame has its keys (glass: with the
        // transparent layers the dof and motion_blur nodes read)
        for name in ["fog", "glass"] {
            let mut scene = Scene::builtin(name).unwrap();
            scene.camera.aperture = 0.5;
            scene.camera.velocity = [1.0, 0.0, 0.0];
            let mut g = standard_graph(&scene, 64, 36).unwrap();
            apply_settings(
                &mut g,
                &[
                    "forward.skylight=true".to_string(),
                    "aa.technique=mlaa".to_string(),
                ],
            )
            .unwrap();
            let plan = g.plan(&[OUTPUT.name()]).unwrap();
            for slot in plan.sizes.keys() {
                assert!(size_keys(slot).is_some(), "{slot} has no keys");
            }
            assert_eq!(
                plan.sizes.contains_key("hdr_front"),
                name == "glass",
                "{name}"
            );
        }
        // a slot of another graph keeps its message
        let other = GraphError::BadSize {
            slot: "mine".into(),
            node: "n".into(),
            why: "w".into(),
        };
        assert_eq!(
            with_size_keys(other).to_string(),
            "slot `mine` (written by `n`) has a bad size: w"
        );
    }
}
