//! The two layers of a frame with transparent objects, for the nodes that blur them
//! apart (the talk's "dual layer transparency", which made LittleBigPlanet 2's "DOF
//! and motion blur [correct] for the very-common-in-LBP case of a single
//! semi-transparent object in front of solid objects").
//!
//! The fog node composites the forward pass's transparent layers over the opaque
//! surface and, for a scene with transparent objects, hands both on: [`HDR_FRONT`]
//! (the layers' premultiplied, fogged colour; in alpha what they let through) and
//! [`HDR_BEHIND`] (the fogged opaque surface). A node after it (the `dof` node, the
//! `motion_blur` node) reads a frame that later nodes may have changed (particles laid
//! over it, anti-aliasing), so it first splits its input into the two layers again
//! ([`split_layers`], [`Split`]): what was added goes with the surface behind where
//! the front lets at least [`LAYER_SPLIT`] through, else with the front layer, so that
//! `behind * (1 - front.a) + front.rgb` is the input (to the half floats of the
//! split's targets). The `dof` node hands on its blurred layers in the same form
//! ([`crate::HDR_DOF_FRONT`], [`crate::HDR_DOF_BEHIND`]), which the `motion_blur` node
//! after it splits its input against, so that the lens's blur of the front layer stays
//! with that layer.

use voxlight_graph::wgpu;
use voxlight_graph::{create_shader, GraphError, PrepareCtx, RecordCtx, TextureSlot};

pub use crate::fog::{HDR_BEHIND, HDR_FRONT};

/// The shader of the split (needs nothing before it).
pub const SPLIT_WGSL: &str = include_str!("shaders/split.wgsl");

/// The least the front layer must let through for what the nodes after the fog
/// added to a pixel to go with the surface behind it (below, it goes with the front
/// layer: the split divides by what the front lets through).
pub const LAYER_SPLIT: f32 = 0.25;

/// The front layer's coverage (`1 - ` what it lets through) at or below which a
/// pixel has no front layer.
pub const COVERED: f32 = 1e-4;

/// The largest finite half float: the split's surface behind is kept within it (it
/// divides by what the front lets through, and an RGBA16F target would hold inf).
const HALF_MAX: f32 = 65504.0;

/// The two layers of `input` (RGBA per pixel) over the fog's [`HDR_FRONT`] (`front`)
/// and [`HDR_BEHIND`] (`behind`): the surface behind (RGB, the input's alpha) and the
/// front layer (premultiplied RGB, coverage in alpha), so that `behind * (1 -
/// front.a) + front.rgb` is the input.
pub fn split_layers(
    input: &[[f32; 4]],
    front: &[[f32; 4]],
    behind: &[[f32; 4]],
) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    input
        .iter()
        .zip(front)
        .zip(behind)
        .map(|((x, f), b)| {
            let through = f[3];
            if 1.0 - through <= COVERED {
                return (*x, [0.0; 4]);
            }
            let r = [0, 1, 2].map(|c| x[c] - (b[c] * through + f[c]));
            let cover = 1.0 - through;
            if through >= LAYER_SPLIT {
                // kept within fp16's range, as the GPU's target keeps it
                let bh = [0, 1, 2].map(|c| (b[c] + r[c] / through).clamp(-HALF_MAX, HALF_MAX));
                ([bh[0], bh[1], bh[2], x[3]], [f[0], f[1], f[2], cover])
            } else {
                let c = [0, 1, 2].map(|c| f[c] + r[c]);
                ([b[0], b[1], b[2], x[3]], [c[0], c[1], c[2], cover])
            }
        })
        .unzip()
}

/// The split on the GPU: a full-screen pass from a node's input into two RGBA16F
/// textures of the node's own, the surface behind ([`Split::behind`]) and the front
/// layer ([`Split::front`]).
pub(crate) struct Split {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    views: [wgpu::TextureView; 2],
}

impl Split {
    /// The split of slot `input` (`size` pixels) over the layers in `layers` (front,
    /// behind: the fog's [`HDR_FRONT`] and [`HDR_BEHIND`], or the depth of field's
    /// blurred ones), for the node `node`.
    pub(crate) fn new(
        ctx: &PrepareCtx,
        node: &str,
        input: TextureSlot,
        layers: [TextureSlot; 2],
        size: [u32; 2],
    ) -> Result<Split, GraphError> {
        use wgpu::BindingResource as R;
        let device = ctx.device;
        let hdr = wgpu::TextureFormat::Rgba16Float;
        let module = create_shader(device, node, "split.wgsl", SPLIT_WGSL)?;
        let pipeline =
            crate::fullscreen::pipeline_targets(device, &module, "fs_split", &[hdr, hdr]);
        let bind_group = crate::fullscreen::bind_group(
            device,
            &pipeline.get_bind_group_layout(0),
            "split",
            &[
                (0, R::TextureView(ctx.res.view(input)?)),
                (1, R::TextureView(ctx.res.view(layers[0])?)),
                (2, R::TextureView(ctx.res.view(layers[1])?)),
            ],
        );
        let views = ["split behind", "split front"]
            .map(|l| crate::fullscreen::own_target(device, l, size, hdr));
        Ok(Split {
            pipeline,
            bind_group,
            views,
        })
    }

    /// The surface behind: RGB, the input's alpha.
    pub(crate) fn behind(&self) -> &wgpu::TextureView {
        &self.views[0]
    }

    /// The front layer: premultiplied RGB, coverage in alpha.
    pub(crate) fn front(&self) -> &wgpu::TextureView {
        &self.views[1]
    }

    /// Records the split.
    pub(crate) fn record(&self, ctx: &mut RecordCtx) {
        let views = [&self.views[0], &self.views[1]];
        crate::fullscreen::pass_into_targets(
            ctx,
            "split",
            &views,
            &self.pipeline,
            &self.bind_group,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The split gives back the input laid together: what came after the fog goes
    /// with the surface behind where the front lets a quarter through, else with the
    /// front; uncovered pixels are the surface alone.
    #[test]
    fn the_split_makes_up_the_input() {
        let behind = [[0.5, 0.25, 1.0, 1.0]; 3];
        let front = [
            [0.0, 0.0, 0.0, 1.0],
            [0.2, 0.1, 0.3, 0.5],
            [0.6, 0.5, 0.4, 0.1],
        ];
        // the fog's layers laid together, then particles added 0.05
        let input: Vec<[f32; 4]> = (0..3)
            .map(|i| {
                let c = [0, 1, 2].map(|c| behind[i][c] * front[i][3] + front[i][c] + 0.05);
                [c[0], c[1], c[2], 1.0]
            })
            .collect();
        let (b, f) = split_layers(&input, &front, &behind);
        for i in 0..3 {
            for c in 0..3 {
                let made = b[i][c] * (1.0 - f[i][3]) + f[i][c];
                assert!(
                    (made - input[i][c]).abs() < 1e-6,
                    "{i}: {made} != {}",
                    input[i][c]
                );
            }
        }
        // uncovered: the input itself; half through: the addition behind (0.05 / 0.5);
        // a tenth through: with the front
        assert_eq!(b[0], input[0]);
        assert_eq!(f[0], [0.0; 4]);
        assert!(
            (b[1][0] - 0.6).abs() < 1e-6 && f[1][0] == 0.2,
            "{:?} {:?}",
            b[1],
            f[1]
        );
        assert!(
            b[2][0] == 0.5 && (f[2][0] - 0.65).abs() < 1e-6,
            "{:?} {:?}",
            b[2],
            f[2]
        );
        assert!((f[2][3] - 0.9).abs() < 1e-6);
    }

    /// The shaders' copies of the constants are the constants.
    #[test]
    fn the_shaders_constants_are_these() {
        let split = format!("const LAYER_SPLIT = {LAYER_SPLIT:?};");
        let covered = format!("const COVERED = {COVERED:e};");
        assert!(SPLIT_WGSL.contains(&split), "split.wgsl lacks `{split}`");
        for (name, src) in [
            ("split.wgsl", SPLIT_WGSL),
            ("dof.wgsl", crate::DOF_WGSL),
            ("motion_blur.wgsl", crate::MOTION_BLUR_WGSL),
        ] {
            assert!(src.contains(&covered), "{name} lacks `{covered}`");
        }
    }
}
