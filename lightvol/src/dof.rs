//! The `dof` node: depth of field of a thin-lens camera.
//!
//! The talk names "heavy DOF & motion blur" as "the most important techniques to
//! achieve that 'real world mini' look". The scene's camera gives the lens
//! (`Camera::aperture`, its radius in world units, and `Camera::focus_distance`); a
//! point at view depth `z` is spread over a circle of confusion of radius
//! `aperture * |z - focus| / z` on the focus plane, in pixels `aperture * |z - focus| /
//! z * (height / 2) / (focus * tan(fov / 2))`, at most `max_radius`. The blur gathers
//! `samples` taps on a golden-angle spiral over a disk around each pixel (and the
//! pixel itself), its radius the largest circle of the 8 x 8 blocks in the square of
//! blocks reaching `max_radius` around the pixel's (so small circles are sampled as
//! densely as large ones, and a sharp pixel far from any blur is left as it is); each
//! tap adds its colour in proportion to how
//! far its own circle reaches this pixel (`saturate(c - r + 0.5)` at `r` pixels) over
//! the circle's area (scatter as gather), and a tap behind the pixel is cut to the
//! pixel's circle, so a sharp surface does not take the blur of what is behind it.
//!
//! **Two layers.** The talk's "dual layer transparency" made LittleBigPlanet 2's DOF
//! "correct ... for the very-common-in-LBP case of a single semi-transparent object in
//! front of solid objects". A node built [`DofNode::with_layers`] (the standard frame's)
//! does the same for a scene with transparent objects: the fog node hands it the
//! transparent layers apart ([`HDR_FRONT`], what they add and let through, and
//! [`HDR_BEHIND`], the opaque surface), and a first pass splits its input into those
//! two layers. Whatever the nodes between the fog and this one added to the frame
//! (particles, anti-aliasing) goes with the surface behind where the front lets at
//! least [`LAYER_SPLIT`] through, and with the front layer elsewhere, so that the two
//! layers still make up the input exactly. The surface behind is blurred as above, by
//! the depth buffer; the front layer (premultiplied colour and coverage) by the
//! circles of its own mean distance ([`TRANSPARENT_DISTANCE`]), every pixel of it one
//! surface (where it covers nothing, a surface at the largest circle of the front
//! layer in reach); and the blurred front is laid over the blurred surface behind.
//! Particles are blurred with the layer they are split into, and several transparent
//! surfaces over one pixel as one at their mean distance. `dof.layers=1` blurs the
//! input as one layer by the depth buffer alone (the talk's "any technique that reads
//! back the z buffer has issues with transparency"), as a node built without the
//! layers always does. With an aperture of 0 (a pinhole, the default) the node
//! copies its input exactly. [`dof_cpu`] and [`dof_layers_cpu`] are the same on the
//! CPU.

use serde::{Deserialize, Serialize};
use voxlight_graph::params::{self, Params};
use voxlight_graph::wgpu::{self, util::DeviceExt};
use voxlight_graph::{
    create_shader, Declare, GraphError, Node, ParamError, PrepareCtx, RecordCtx, Slot,
    TextureNeeds, TextureSlot,
};
use voxlight_scene::Scene;

use crate::forward::{DEPTH, DISTANCE_FORMAT, TRANSPARENT_DISTANCE};
use crate::layers::{split_layers, Split, COVERED, HDR_BEHIND, HDR_FRONT};

/// The frame through the lens (RGBA16F, the input's size).
pub const HDR_DOF: TextureSlot = Slot::new("hdr_dof");
/// With the two layers, the front layer through the lens, as the fog hands it on
/// ([`HDR_FRONT`]: premultiplied colour, what it lets through); RGBA16F. A pinhole,
/// and one layer (`dof.layers=1`), hand the fog's on (the motion blur's split then
/// takes the one layer's blur as something added after the fog).
pub const HDR_DOF_FRONT: TextureSlot = Slot::new("hdr_dof_front");
/// With the two layers, the surface behind through the lens (RGBA16F): a pinhole's,
/// and one layer's, the fog's [`HDR_BEHIND`].
pub const HDR_DOF_BEHIND: TextureSlot = Slot::new("hdr_dof_behind");

/// The shader (needs nothing before it).
pub const DOF_WGSL: &str = include_str!("shaders/dof.wgsl");

/// Parameters of the depth of field (`--set dof.KEY=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DofParams {
    /// The largest circle of confusion, and the gather's radius, in pixels of the
    /// output. Default 12; [1, 64].
    pub max_radius: f32,
    /// Taps of the gather (of each layer). Default 64; 1..=512.
    pub samples: u32,
    /// 2: the transparent layers are blurred apart from the surface behind them
    /// (for a node built [`DofNode::with_layers`], in a scene with transparent
    /// objects); 1: the frame is blurred as one layer by the depth buffer. Default 2.
    pub layers: u32,
}

impl Default for DofParams {
    fn default() -> Self {
        DofParams {
            max_radius: 12.0,
            samples: 64,
            layers: 2,
        }
    }
}

impl Params for DofParams {
    fn validate(&self) -> Result<(), String> {
        crate::fullscreen::check_gather(self.max_radius, self.samples, 512, self.layers)
    }
}

/// The lens as the node sees it: near and far clip distances of the depth buffer, the
/// focus distance, and the circle of confusion in pixels per unit of `|z - focus| / z`
/// for an output `height` pixels tall (0 for a pinhole).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lens {
    /// The depth buffer's near plane.
    pub near: f32,
    /// The depth buffer's far plane.
    pub far: f32,
    /// The distance in focus, along the view axis.
    pub focus: f32,
    /// `aperture * (height / 2) / (focus * tan(fov / 2))`.
    pub coc_scale: f32,
    /// `tan(fov / 2)` of the vertical field of view.
    pub tan_half_fov: f32,
    /// The output's width over its height.
    pub aspect: f32,
}

impl Lens {
    /// The lens of `scene`'s camera for an output of `size` pixels.
    pub fn of(scene: &Scene, size: [u32; 2]) -> Lens {
        let aspect = size[0] as f32 / size[1].max(1) as f32;
        let (near, far) = voxlight_voxel::gpu::clip_planes(scene, aspect);
        let c = &scene.camera;
        let focus = c.focus_distance();
        let t = (c.fov.to_radians() * 0.5).tan();
        Lens {
            near,
            far,
            focus,
            coc_scale: c.aperture * (size[1] as f32 * 0.5) / (focus * t),
            tan_half_fov: t,
            aspect,
        }
    }

    /// The distance along the view axis of a point `distance` from the eye on the
    /// ray through the centre of pixel `p` of an output of `size`.
    pub fn axis_depth(&self, distance: f32, p: [u32; 2], size: [u32; 2]) -> f32 {
        crate::fullscreen::axis_depth(distance, p, size, self.tan_half_fov, self.aspect)
    }

    /// The distance along the view axis of depth-buffer value `d`.
    pub fn view_depth(&self, d: f32) -> f32 {
        crate::fullscreen::view_depth(self.near, self.far, d)
    }

    /// The circle of confusion's radius in pixels at view depth `z`, at most
    /// `max_radius` (`coc_scale * |1 - focus / z|`: finite at an infinite depth).
    pub fn coc(&self, z: f32, max_radius: f32) -> f32 {
        (self.coc_scale * (1.0 - self.focus / z).abs()).min(max_radius)
    }
}

/// The tap `k` of `n` on the gather's golden-angle spiral, in units of its radius.
pub fn dof_tap(k: u32, n: u32) -> [f32; 2] {
    let r = ((k as f32 + 0.5) / n as f32).sqrt();
    let a = k as f32 * 2.399_963_2;
    [r * a.cos(), r * a.sin()]
}

/// The side, in pixels, of the blocks whose largest circle of confusion sets the
/// gather's search radius (the shader's `TILE`).
pub const DOF_TILE: u32 = 8;

/// The area a circle of confusion of radius `c` pixels spreads a pixel over (at
/// least a pixel's own circle).
fn disk(c: f32) -> f32 {
    std::f32::consts::PI * c.max(0.5) * c.max(0.5)
}

/// The gather's search radius at each pixel: the largest of `circle` over the
/// [`DOF_TILE`]-pixel blocks in reach of `max_r` around the pixel's block (and its
/// own `own`).
struct Tiles {
    size: [i64; 2],
    max: Vec<f32>,
    reach: i64,
}

impl Tiles {
    fn new(size: [u32; 2], max_r: f32, circle: impl Fn(usize) -> f32) -> Tiles {
        let (w, h, t) = (size[0] as i64, size[1] as i64, DOF_TILE as i64);
        let (tw, th) = ((w + t - 1) / t, (h + t - 1) / t);
        let mut max = vec![0.0f32; (tw * th) as usize];
        for y in 0..h {
            for x in 0..w {
                let k = ((y / t) * tw + x / t) as usize;
                max[k] = max[k].max(circle((y * w + x) as usize));
            }
        }
        Tiles {
            size: [tw, th],
            max,
            reach: (max_r / DOF_TILE as f32).ceil() as i64,
        }
    }

    fn search(&self, x: i64, y: i64, own: f32) -> f32 {
        let (t, [tw, th]) = (DOF_TILE as i64, self.size);
        let mut big = own;
        for ty in -self.reach..=self.reach {
            for tx in -self.reach..=self.reach {
                let kx = (x / t + tx).clamp(0, tw - 1);
                let ky = (y / t + ty).clamp(0, th - 1);
                big = big.max(self.max[(ky * tw + kx) as usize]);
            }
        }
        big
    }
}

/// One gather of the blur at pixel `(x, y)` over a disk of radius `big`: the pixel
/// with its circle `own` and `taps` scaled by `big`, each tap `q` spread over the
/// circle `circle(q)` and weighted by how far that reaches the pixel over its area.
/// The weighted mean of `value` (all four channels).
fn gather(
    [x, y]: [i64; 2],
    [w, h]: [i64; 2],
    taps: &[[f32; 2]],
    big: f32,
    own: f32,
    value: impl Fn(usize) -> [f32; 4],
    circle: impl Fn(usize) -> f32,
) -> [f32; 4] {
    let area = std::f32::consts::PI * big * big / taps.len() as f32;
    let w0 = (own + 0.5).clamp(0.0, 1.0) / disk(own);
    let v0 = value((y * w + x) as usize);
    let mut sum = v0.map(|v| v * w0);
    let mut wsum = w0;
    for t in taps {
        let o = [t[0] * big, t[1] * big];
        let qx = ((x as f32 + 0.5 + o[0]).floor() as i64).clamp(0, w - 1);
        let qy = ((y as f32 + 0.5 + o[1]).floor() as i64).clamp(0, h - 1);
        let q = (qy * w + qx) as usize;
        let c = circle(q);
        let reach = (c - (o[0] * o[0] + o[1] * o[1]).sqrt() + 0.5).clamp(0.0, 1.0);
        if reach <= 0.0 {
            continue;
        }
        let wk = area * reach / disk(c);
        let v = value(q);
        for ch in 0..4 {
            sum[ch] += v[ch] * wk;
        }
        wsum += wk;
    }
    sum.map(|v| v / wsum)
}

/// The opaque layer's gather at pixel `i` (`x`, `y`) of `hdr`: circles from the depth
/// buffer, a tap behind the pixel cut to the pixel's circle. `None` where no circle
/// reaches past the pixel.
#[allow(clippy::too_many_arguments)]
fn gather_opaque(
    hdr: &[[f32; 4]],
    depth: &[f32],
    size: [i64; 2],
    lens: &Lens,
    max_r: f32,
    taps: &[[f32; 2]],
    tiles: &Tiles,
    [x, y]: [i64; 2],
) -> Option<[f32; 3]> {
    let i = (y * size[0] + x) as usize;
    let zc = lens.view_depth(depth[i]);
    let cc = lens.coc(zc, max_r);
    let big = tiles.search(x, y, cc);
    if big < 0.5 {
        return None;
    }
    let circle = |q: usize| {
        let z = lens.view_depth(depth[q]);
        let c = lens.coc(z, max_r);
        if z > zc {
            c.min(cc)
        } else {
            c
        }
    };
    let s = gather([x, y], size, taps, big, cc, |q| hdr[q], circle);
    Some([s[0], s[1], s[2]])
}

/// The node's blur on the CPU, one layer: `hdr` (RGBA, x fastest, y down) and `depth`
/// (the depth buffer) of `size` pixels through `lens` with `params`.
pub fn dof_cpu(
    hdr: &[[f32; 4]],
    depth: &[f32],
    size: [u32; 2],
    lens: &Lens,
    params: &DofParams,
) -> Vec<[f32; 4]> {
    let (w, h) = (size[0] as i64, size[1] as i64);
    let max_r = params.max_radius;
    let taps: Vec<[f32; 2]> = (0..params.samples)
        .map(|k| dof_tap(k, params.samples))
        .collect();
    let tiles = Tiles::new(size, max_r, |i| lens.coc(lens.view_depth(depth[i]), max_r));
    let mut out = Vec::with_capacity(hdr.len());
    for y in 0..h {
        for x in 0..w {
            let centre = hdr[(y * w + x) as usize];
            if lens.coc_scale == 0.0 {
                out.push(centre);
                continue;
            }
            match gather_opaque(hdr, depth, [w, h], lens, max_r, &taps, &tiles, [x, y]) {
                Some(c) => out.push([c[0], c[1], c[2], centre[3]]),
                None => out.push(centre),
            }
        }
    }
    out
}

/// The node's blur on the CPU with the two layers ([`DofNode::with_layers`]): `hdr`,
/// `depth` as [`dof_cpu`] takes them, and the fog's [`HDR_FRONT`] (`front`),
/// [`HDR_BEHIND`] (`behind`) and the forward pass's [`TRANSPARENT_DISTANCE`]
/// (`distance`, channel 0). The surface behind and the front layer are split
/// ([`split_layers`]) and their GPU targets' half floats are not modelled.
#[allow(clippy::too_many_arguments)]
pub fn dof_layers_cpu(
    hdr: &[[f32; 4]],
    depth: &[f32],
    front: &[[f32; 4]],
    behind: &[[f32; 4]],
    distance: &[f32],
    size: [u32; 2],
    lens: &Lens,
    params: &DofParams,
) -> Layered {
    let (w, h) = (size[0] as i64, size[1] as i64);
    let max_r = params.max_radius;
    let taps: Vec<[f32; 2]> = (0..params.samples)
        .map(|k| dof_tap(k, params.samples))
        .collect();
    if lens.coc_scale == 0.0 {
        // a pinhole: the frame, and the fog's layers handed on
        return Layered {
            frame: hdr.to_vec(),
            front: front.to_vec(),
            behind: behind.to_vec(),
        };
    }
    let (back, near) = split_layers(hdr, front, behind);
    // the front layer's circle where it covers the pixel
    let front_coc = |i: usize| -> Option<f32> {
        let cover = 1.0 - front[i][3];
        (cover > COVERED).then(|| {
            let p = [(i as i64 % w) as u32, (i as i64 / w) as u32];
            lens.coc(lens.axis_depth(distance[i] / cover, p, size), max_r)
        })
    };
    let tiles = Tiles::new(size, max_r, |i| lens.coc(lens.view_depth(depth[i]), max_r));
    let front_tiles = Tiles::new(size, max_r, |i| front_coc(i).unwrap_or(0.0));
    let mut out = Layered {
        frame: Vec::with_capacity(hdr.len()),
        front: Vec::with_capacity(hdr.len()),
        behind: Vec::with_capacity(hdr.len()),
    };
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let opaque = gather_opaque(&back, depth, [w, h], lens, max_r, &taps, &tiles, [x, y]);
            let big_f = front_tiles.search(x, y, 0.0);
            let b = opaque.unwrap_or([back[i][0], back[i][1], back[i][2]]);
            let f = if big_f < 0.5 {
                near[i]
            } else {
                let circle = |q: usize| front_coc(q).unwrap_or(big_f);
                gather([x, y], [w, h], &taps, big_f, circle(i), |q| near[q], circle)
            };
            if opaque.is_none() && big_f < 0.5 {
                out.frame.push(hdr[i]);
            } else {
                let c = [0, 1, 2].map(|c| b[c] * (1.0 - f[3]) + f[c]);
                out.frame.push([c[0], c[1], c[2], hdr[i][3]]);
            }
            out.front.push([f[0], f[1], f[2], 1.0 - f[3]]);
            out.behind.push([b[0], b[1], b[2], hdr[i][3]]);
        }
    }
    out
}

/// The depth of field's output with the two layers: the frame, and its layers
/// blurred, in the form the fog hands them on ([`HDR_FRONT`]: premultiplied colour,
/// what the layer lets through; [`HDR_BEHIND`]), which the node writes to
/// [`HDR_DOF_FRONT`] and [`HDR_DOF_BEHIND`].
#[derive(Clone, Debug, PartialEq)]
pub struct Layered {
    /// The frame through the lens ([`HDR_DOF`]).
    pub frame: Vec<[f32; 4]>,
    /// The front layer blurred ([`HDR_DOF_FRONT`]).
    pub front: Vec<[f32; 4]>,
    /// The surface behind blurred ([`HDR_DOF_BEHIND`]).
    pub behind: Vec<[f32; 4]>,
}

/// Blurs an HDR slot (RGBA16F; the anti-aliased frame in the standard one) by the
/// scene camera's lens into [`HDR_DOF`]. Labelled `dof`.
pub struct DofNode {
    input: TextureSlot,
    scene: Scene,
    /// Built [`DofNode::with_layers`].
    layered: bool,
    params: DofParams,
    prepared: Option<Prepared>,
}

struct Prepared {
    /// The lens for the output's size, taken once (the scene's bounds decide its clip
    /// planes, and an OBJ object's bounds are read from its file).
    lens: Lens,
    /// The two layers' split (with the layers).
    split: Option<Split>,
    /// The tile maxima and the blur, of one layer and (with the layers) of two.
    passes: [Option<Passes>; 2],
    tile_view: wgpu::TextureView,
    uniform: wgpu::Buffer,
}

struct Passes {
    tiles: (wgpu::RenderPipeline, wgpu::BindGroup),
    blur: (wgpu::RenderPipeline, wgpu::BindGroup),
}

impl DofNode {
    /// Depth of field of `scene`'s camera over `input`, one layer.
    pub fn reading(scene: &Scene, input: TextureSlot) -> Self {
        DofNode {
            input,
            scene: scene.clone(),
            layered: false,
            params: DofParams::default(),
            prepared: None,
        }
    }

    /// With the transparent layers blurred apart from the surface behind them, when
    /// the scene has transparent objects: the node also reads the fog node's
    /// [`HDR_FRONT`] and [`HDR_BEHIND`] and the forward pass's
    /// [`TRANSPARENT_DISTANCE`] (all at the input's size).
    pub fn with_layers(mut self) -> Self {
        self.layered = true;
        self
    }

    fn open(&self) -> bool {
        self.scene.camera.aperture > 0.0
    }

    /// Whether the node reads the two layers: built with them, for a scene with
    /// transparent objects.
    fn reads_layers(&self) -> bool {
        self.layered && self.scene.has_transparency()
    }

    /// Whether this frame blurs two layers.
    fn two_layers(&self) -> bool {
        self.open() && self.reads_layers() && self.params.layers == 2
    }

    fn uniform(&self, l: &Lens) -> [f32; 12] {
        [
            l.near,
            l.far,
            l.focus,
            l.coc_scale,
            self.params.max_radius,
            self.params.samples as f32,
            if self.open() { 1.0 } else { 0.0 },
            0.0,
            l.tan_half_fov,
            l.aspect,
            0.0,
            0.0,
        ]
    }
}

impl Node for DofNode {
    fn label(&self) -> &str {
        "dof"
    }
    fn technique(&self) -> &str {
        match (self.open(), self.two_layers()) {
            (false, _) => "pinhole, a copy",
            (true, false) => "thin lens, scatter-as-gather",
            (true, true) => "thin lens, scatter-as-gather, two layers",
        }
    }
    fn declare(&self, d: &mut Declare) {
        use wgpu::TextureUsages as T;
        d.read_texture(self.input, T::TEXTURE_BINDING, crate::HDR_TARGET)
            .read_texture(
                DEPTH,
                T::TEXTURE_BINDING,
                TextureNeeds::d2(wgpu::TextureFormat::Depth32Float),
            )
            .write(
                HDR_DOF,
                crate::fullscreen::same_size(self.input, wgpu::TextureFormat::Rgba16Float),
            );
        if self.reads_layers() {
            for slot in [HDR_DOF_FRONT, HDR_DOF_BEHIND] {
                d.write(
                    slot,
                    crate::fullscreen::same_size(self.input, wgpu::TextureFormat::Rgba16Float),
                );
            }
            d.read_texture(HDR_FRONT, T::TEXTURE_BINDING, crate::HDR_TARGET)
                .read_texture(HDR_BEHIND, T::TEXTURE_BINDING, crate::HDR_TARGET)
                .read_texture(
                    TRANSPARENT_DISTANCE,
                    T::TEXTURE_BINDING,
                    TextureNeeds::d2(DISTANCE_FORMAT),
                );
        }
    }
    fn prepare(&mut self, ctx: &PrepareCtx) -> Result<(), GraphError> {
        use wgpu::BindingResource as R;
        let device = ctx.device;
        let mut reads = vec![self.input, DEPTH];
        if self.reads_layers() {
            reads.extend([HDR_FRONT, HDR_BEHIND, TRANSPARENT_DISTANCE]);
        }
        let size = crate::fullscreen::one_size(ctx, "dof", &reads)?;
        let lens = Lens::of(&self.scene, size);
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("dof params"),
            contents: bytemuck::cast_slice(&self.uniform(&lens)),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let module = create_shader(device, "dof", "dof.wgsl", DOF_WGSL)?;
        let hdr = wgpu::TextureFormat::Rgba16Float;
        let layers = self.reads_layers();
        let stand_in = crate::fullscreen::own_target(device, "dof stand-in", [1, 1], hdr);
        let input = ctx.res.view(self.input)?;
        let split = if layers {
            Some(Split::new(
                ctx,
                "dof",
                self.input,
                [HDR_FRONT, HDR_BEHIND],
                size,
            )?)
        } else {
            None
        };
        // the split layers, the front layer's coverage and its distance where the
        // layers are read; 1 x 1 stand-ins (never read) otherwise
        let (front, behind, distance, split_behind, split_front) = match &split {
            Some(sp) => (
                ctx.res.view(HDR_FRONT)?,
                ctx.res.view(HDR_BEHIND)?,
                ctx.res.view(TRANSPARENT_DISTANCE)?,
                sp.behind(),
                sp.front(),
            ),
            None => (&stand_in, &stand_in, &stand_in, &stand_in, &stand_in),
        };
        // the blocks' largest circles, of the opaque surface and of the front layer:
        // f32, so the search radius is the CPU's exactly
        let tile_view = crate::fullscreen::own_target(
            device,
            "dof tiles",
            [size[0].div_ceil(DOF_TILE), size[1].div_ceil(DOF_TILE)],
            wgpu::TextureFormat::Rg32Float,
        );
        // one layer, and (where the layers are read) two: pipelines specialised by
        // the shader's TWO_LAYERS
        let depth = ctx.res.view(DEPTH)?;
        let make = |two: bool| {
            let constants = [("TWO_LAYERS", if two { 1.0 } else { 0.0 })];
            let pipeline = |entry: &str, formats: &[wgpu::TextureFormat]| {
                crate::fullscreen::pipeline_with(device, &module, entry, formats, &constants)
            };
            let tp = pipeline("fs_tiles", &[wgpu::TextureFormat::Rg32Float]);
            let tg = crate::fullscreen::bind_group(
                device,
                &tp.get_bind_group_layout(0),
                "dof tiles",
                &[
                    (1, R::TextureView(depth)),
                    (2, uniform.as_entire_binding()),
                    (4, R::TextureView(front)),
                    (6, R::TextureView(distance)),
                ],
            );
            // with the layers the blur also writes them, for the motion blur after
            let mut entries = vec![
                (0, R::TextureView(input)),
                (1, R::TextureView(depth)),
                (2, uniform.as_entire_binding()),
                (3, R::TextureView(&tile_view)),
                (6, R::TextureView(distance)),
                (7, R::TextureView(split_behind)),
                (8, R::TextureView(split_front)),
            ];
            let p = if layers {
                entries.extend([(4, R::TextureView(front)), (5, R::TextureView(behind))]);
                pipeline("fs_dof_layers", &[hdr; 3])
            } else {
                pipeline("fs_dof", &[hdr])
            };
            let g =
                crate::fullscreen::bind_group(device, &p.get_bind_group_layout(0), "dof", &entries);
            Passes {
                tiles: (tp, tg),
                blur: (p, g),
            }
        };
        let passes = [Some(make(false)), layers.then(|| make(true))];
        self.prepared = Some(Prepared {
            lens,
            split,
            passes,
            tile_view,
            uniform,
        });
        Ok(())
    }
    fn record(&mut self, ctx: &mut RecordCtx) -> Result<(), GraphError> {
        let Some(p) = &self.prepared else {
            return Err(GraphError::NotPrepared { node: "dof".into() });
        };
        // the parameters may change between frames; the lens does not
        let v = self.uniform(&p.lens);
        ctx.queue
            .write_buffer(&p.uniform, 0, bytemuck::cast_slice(&v));
        let two = self.two_layers();
        let Some(passes) = &p.passes[usize::from(two)] else {
            return Err(GraphError::NotPrepared { node: "dof".into() });
        };
        if self.open() {
            if let (true, Some(split)) = (two, &p.split) {
                split.record(ctx);
            }
            let (tp, tg) = &passes.tiles;
            crate::fullscreen::pass_into(ctx, "dof tiles", &p.tile_view, tp, tg);
        }
        let targets: &[TextureSlot] = if p.split.is_some() {
            &[HDR_DOF, HDR_DOF_FRONT, HDR_DOF_BEHIND]
        } else {
            &[HDR_DOF]
        };
        crate::fullscreen::pass_targets(ctx, "dof", targets, &passes.blur.0, &passes.blur.1)
    }
    fn params(&self) -> serde_json::Value {
        params::to_value(&self.params)
    }
    fn set_param(&mut self, key: &str, value: &str) -> Result<(), ParamError> {
        params::set(&mut self.params, "dof", key, value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The depth buffer's value of a point at view depth z inverts to z, and the
    /// circle of confusion is 0 at the focus and grows away from it.
    #[test]
    fn view_depth_inverts_the_projection_and_the_circle_grows_off_focus() {
        let mut s = Scene::default();
        s.camera.aperture = 0.1;
        s.camera.focus = Some(8.0);
        let lens = Lens::of(&s, [160, 90]);
        let proj = s
            .camera
            .projection_matrix(160.0 / 90.0, lens.near, lens.far);
        for z in [lens.near * 1.5, 1.0, 7.5, 30.0, lens.far * 0.9] {
            let clip = proj * glam::Vec4::new(0.0, 0.0, -z, 1.0);
            let d = clip.z / clip.w;
            let back = lens.view_depth(d);
            assert!((back - z).abs() <= 1e-3 * z, "{z}: {back}");
        }
        assert_eq!(lens.coc(8.0, 64.0), 0.0);
        assert!(lens.coc(4.0, 64.0) > lens.coc(6.0, 64.0));
        assert!(lens.coc(30.0, 64.0) > lens.coc(12.0, 64.0));
        // 0.1 * |4 - 8| / 4 = 0.1 on the focus plane, whose 2 * 8 * tan(22.5 deg)
        // spans 90 pixels
        let want = 0.1 * 45.0 / (8.0 * (22.5f32).to_radians().tan());
        assert!((lens.coc(4.0, 64.0) - want).abs() < 1e-4);
        // the taps fill the unit disk
        for k in 0..64 {
            let t = dof_tap(k, 64);
            assert!(t[0].hypot(t[1]) <= 1.0);
        }
    }

    /// The distance along a pixel's ray is its view depth over the ray's cosine.
    #[test]
    fn axis_depth_follows_the_ray() {
        let mut s = Scene::default();
        s.camera.aperture = 0.1;
        let size = [160, 90];
        let lens = Lens::of(&s, size);
        // the centre pixels look almost along the axis
        assert!((lens.axis_depth(10.0, [80, 45], size) - 10.0).abs() < 1e-3);
        // a corner pixel's ray
        let (x, y) = (
            (0.5 / 160.0 * 2.0 - 1.0) * lens.tan_half_fov * lens.aspect,
            (1.0 - 0.5 / 90.0 * 2.0) * lens.tan_half_fov,
        );
        let want = 10.0 / (1.0f32 + x * x + y * y).sqrt();
        assert!((lens.axis_depth(10.0, [0, 0], size) - want).abs() < 1e-5);
        assert!(want < 9.5);
    }
}
