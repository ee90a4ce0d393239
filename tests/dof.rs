//! Depth of field against ground truth: a scene lit by its own emission alone (so the
//! frame and the reference agree on every pixel's colour, and differ in how the lens
//! spreads it), through a thin lens, in the standard frame (the `dof` node's blur from
//! the depth buffer) and in the reference (16 lens rays a pixel, `lens_ray`). The
//! lens's change to the frame (against the same camera as a pinhole) follows its
//! change to the reference, which a frame without the blur would miss entirely
//! (ratio 1). Both are rendered 4 x 4 times over and averaged, so their pinhole images
//! agree.

mod common;

use voxlight::graph::Gpu;
use voxlight::reference;
use voxlight::scene::Scene;

const W: u32 = 96;
const H: u32 = 54;

/// [`common::glowing_stage`] (its tiles 6 units behind the focus, a box in focus and
/// one 4 units in front of it) through a lens of `aperture`, in focus at 10.
fn scene(aperture: f32) -> Scene {
    let mut s = common::glowing_stage();
    s.camera.aperture = aperture;
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// Frames are rendered at 4 x 4 the size and averaged down, as the reference
/// supersamples, so that the frame's edges are anti-aliased as the reference's are
/// (the circles of confusion, in pixels of the larger frame, 4 times as wide).
const SS: u32 = 4;

#[test]
fn a_lens_changes_the_frame_as_it_changes_the_reference() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (lens, pin) = (scene(0.6), scene(0.0));
    let set = ["dof.max_radius=40".to_string()];
    let (blurred, gpu) = common::supersampled_frame(gpu, &lens, [W, H], SS, &set);
    let (sharp, _) = common::supersampled_frame(gpu, &pin, [W, H], SS, &set);
    // emission alone, 4 x 4 rays a pixel in both: the same sub-pixel positions, the
    // lens's taking 16 points of the lens
    let st = common::emission_only(W, H, reference::LENS_GRID);
    let truth = reference::render(&lens, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let truth_pin = reference::render(&pin, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let c = common::change(&blurred, &sharp, &truth, &truth_pin);
    let ratio = c.ratio();
    println!(
        "through a lens (aperture 0.6, focus 10): change RMS {:.4} in the reference ({} pixels by more than 0.01), {:.4} in the frame, missed {:.4} (ratio {ratio:.3}); the pinhole images differ by {:.4} RMS",
        c.reference, c.changed, c.frame, c.missed, c.base
    );
    assert!(
        c.changed > 300,
        "the lens changed {} reference pixels",
        c.changed
    );
    // the pinhole frame is the reference's pinhole image (emission, both 4 x 4
    // supersampled): what differs below is the lens alone
    assert!(c.base < 1e-3, "the pinhole images differ by {}", c.base);
    // measured 0.471: the gather from one depth buffer cannot show what the true lens
    // sees around a near object's edge
    assert!(
        ratio <= 0.6,
        "the frame's blur misses {ratio:.3} of the reference's"
    );
    assert!(
        (c.frame / c.reference - 1.0).abs() <= 0.25,
        "the blur changes the frame by {:.4} RMS, the reference by {:.4}",
        c.frame,
        c.reference
    );
}

/// [`scene`] with two glowing glass panes (alpha 0.5, two faces each): a blue one 4.5
/// units from the camera (out of focus, before the wall and the red box) and an amber
/// one at the focus distance before the tiles (in focus, the tiles behind it not).
fn panes(aperture: f32) -> Scene {
    let mut s = scene(aperture);
    let mut near = common::glowing([2.5, 2.0, 0.05], [-3.0, -1.2, 5.5], [0.1, 0.2, 0.8]);
    near.material.alpha = 0.5;
    let mut focused = common::glowing([3.0, 2.5, 0.05], [3.6, 1.6, 0.0], [0.8, 0.6, 0.1]);
    focused.material.alpha = 0.5;
    s.objects.extend([near, focused]);
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// The talk's "dual layer transparency": with the transparent layers blurred apart
/// from the surface behind them (`dof.layers=2`, the default), the lens's change to
/// the frame follows the reference's more closely than when the frame is blurred as
/// one layer by the depth buffer (`dof.layers=1`), which leaves the near pane sharp
/// and blurs the focused pane with the tiles behind it.
#[test]
fn transparent_panes_are_blurred_at_their_own_depth() {
    let (lens, pin) = (panes(0.6), panes(0.0));
    let set = ["dof.max_radius=40".to_string()];
    let [c2, c1] =
        common::layers_change(&lens, &pin, "dof", &set, [W, H], [SS, reference::LENS_GRID]);
    println!(
        "panes through a lens (aperture 0.6, focus 10): change RMS {:.4} in the reference; two layers {:.4}, missed {:.4} (ratio {:.3}); one layer {:.4}, missed {:.4} (ratio {:.3}); the pinhole images differ by {:.4} RMS",
        c2.reference,
        c2.frame,
        c2.missed,
        c2.ratio(),
        c1.frame,
        c1.missed,
        c1.ratio(),
        c2.base
    );
    assert!(c2.base < 1e-3, "the pinhole images differ by {}", c2.base);
    // measured 0.417 with two layers, 0.590 with one
    assert!(c2.ratio() <= 0.5, "two layers miss {:.3}", c2.ratio());
    assert!(
        c2.ratio() <= 0.8 * c1.ratio(),
        "two layers miss {:.3}, one {:.3}",
        c2.ratio(),
        c1.ratio()
    );
}
