//! Motion blur against ground truth: a scene lit by its own emission alone (so the
//! frame and the reference agree on every pixel's colour, and differ in how the
//! motion smears it), seen by a camera moving sideways and toward the scene while the
//! shutter is open, or with a box moving across the view, in the standard frame (the
//! `motion_blur` node's smear from the depth buffer and the forward pass's object
//! motion) and in the reference (16 instants of the exposure a pixel, `pixel_time`;
//! for a moving object the scene at 16 instants, `pixel_part`). The motion's change to
//! the frame (against the same scene standing still) follows its change to the
//! reference, which a frame without the blur would miss entirely (ratio 1). Both are
//! rendered 4 x 4 times over and averaged, so their still images agree.

mod common;

use voxlight::graph::Gpu;
use voxlight::reference;
use voxlight::scene::Scene;

const W: u32 = 96;
const H: u32 = 54;

/// [`common::glowing_stage`] (its tiles 16 units away, boxes 10 and 6 away), the camera
/// moving at `velocity` and the near box at `box_velocity`, turning at `box_spin`
/// degrees a second, for a tenth of a second.
fn scene(velocity: [f32; 3], box_velocity: [f32; 3], box_spin: [f32; 3]) -> Scene {
    let mut s = common::glowing_stage();
    s.objects.last_mut().unwrap().velocity = box_velocity;
    s.objects.last_mut().unwrap().spin = box_spin;
    s.camera.velocity = velocity;
    s.camera.shutter = 0.1;
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// Frames are rendered at 4 x 4 the size and averaged down, as the reference
/// supersamples, so that the frame's edges are anti-aliased as the reference's are
/// (the motions, in pixels of the larger frame, 4 times as long).
const SS: u32 = 4;

/// The motion's change to the frame against its change to the reference.
fn motion_against_the_reference(what: &str, moving: Scene) -> common::Change {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let still = scene([0.0; 3], [0.0; 3], [0.0; 3]);
    let set = [
        "motion_blur.max_radius=64".to_string(),
        "motion_blur.samples=48".to_string(),
    ];
    let (smeared, gpu) = common::supersampled_frame(gpu, &moving, [W, H], SS, &set);
    let (sharp, _) = common::supersampled_frame(gpu, &still, [W, H], SS, &set);
    // emission alone, 4 x 4 rays a pixel in both: the same sub-pixel positions, the
    // moving scene's taking 16 instants of the exposure
    let st = common::emission_only(W, H, reference::MOTION_GRID);
    let truth = reference::render(&moving, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let truth_still = reference::render(&still, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let c = common::change(&smeared, &sharp, &truth, &truth_still);
    println!(
        "{what}: change RMS {:.4} in the reference ({} pixels by more than 0.01), {:.4} in the frame, missed {:.4} (ratio {:.3}); the still images differ by {:.4} RMS",
        c.reference,
        c.changed,
        c.frame,
        c.missed,
        c.ratio(),
        c.base
    );
    assert!(
        c.changed > 100,
        "the motion changed {} reference pixels",
        c.changed
    );
    // the still frame is the reference's still image (emission, both 4 x 4
    // supersampled): what differs is the motion alone
    assert!(c.base < 1e-3, "the still images differ by {}", c.base);
    assert!(
        (c.frame / c.reference - 1.0).abs() <= 0.25,
        "the smear changes the frame by {:.4} RMS, the reference by {:.4}",
        c.frame,
        c.reference
    );
    c
}

#[test]
fn the_cameras_motion_changes_the_frame_as_it_changes_the_reference() {
    let c = motion_against_the_reference(
        "moving camera (12, 3, -8) over 0.1 s",
        scene([12.0, 3.0, -8.0], [0.0; 3], [0.0; 3]),
    );
    // measured 0.341: the gather from one depth buffer cannot show what the moving
    // camera sees behind a near object's edge
    assert!(
        c.ratio() <= 0.45,
        "the frame's smear misses {:.3} of the reference's",
        c.ratio()
    );
}

/// The near box moving across the still camera's view (the frame: its pixels'
/// object motion from the forward pass; the reference: the scene at 16 instants).
#[test]
fn an_objects_motion_changes_the_frame_as_it_changes_the_reference() {
    let c = motion_against_the_reference(
        "moving box (-15, 10, 5) over 0.1 s",
        scene([0.0; 3], [-15.0, 10.0, 5.0], [0.0; 3]),
    );
    // measured 0.507: the background the box uncovers is guessed from its edges
    assert!(
        c.ratio() <= 0.6,
        "the frame's smear misses {:.3} of the reference's",
        c.ratio()
    );
}

/// The near box spinning about the view axis before the still camera, a quarter turn
/// over the exposure (the frame: each pixel smeared along its arc's chord; the
/// reference: the box turned at 16 instants). The frame follows it poorly.
#[test]
fn an_objects_spin_changes_the_frame_as_it_changes_the_reference() {
    let c = motion_against_the_reference(
        "spinning box (0, 0, 900) deg/s over 0.1 s",
        scene([0.0; 3], [0.0; 3], [0.0, 0.0, 900.0]),
    );
    // measured 0.873: a quarter turn over the exposure sweeps the box's square into
    // a disk, which no smear along each point's straight chord can give (the frame's
    // change is as large as the reference's, mostly in other pixels)
    assert!(
        c.ratio() <= 0.95,
        "the frame's smear misses {:.3} of the reference's",
        c.ratio()
    );
}

/// [`scene`] with the camera moving at `velocity`, and a glowing glass pane (alpha
/// 0.5, two faces) 4.5 units from the camera, before the wall's tiles and the red box,
/// moving at `pane_velocity`.
fn pane_scene(velocity: [f32; 3], pane_velocity: [f32; 3]) -> Scene {
    let mut s = scene(velocity, [0.0; 3], [0.0; 3]);
    let mut pane = common::glowing([2.5, 2.0, 0.05], [-1.0, 0.5, 5.5], [0.1, 0.2, 0.8]);
    pane.material.alpha = 0.5;
    pane.velocity = pane_velocity;
    s.objects.push(pane);
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// Two layers' and one layer's change to the frame, against the reference's, for
/// `moving` over `still`.
fn layers_against_the_reference(what: &str, moving: &Scene, still: &Scene) -> [common::Change; 2] {
    let set = [
        "motion_blur.max_radius=64".to_string(),
        "motion_blur.samples=48".to_string(),
    ];
    let [c2, c1] = common::layers_change(
        moving,
        still,
        "motion_blur",
        &set,
        [W, H],
        [SS, reference::MOTION_GRID],
    );
    println!(
        "{what}: change RMS {:.4} in the reference ({} pixels by more than 0.01); two layers {:.4}, missed {:.4} (ratio {:.3}); one layer {:.4}, missed {:.4} (ratio {:.3}); the still images differ by {:.4} RMS",
        c2.reference,
        c2.changed,
        c2.frame,
        c2.missed,
        c2.ratio(),
        c1.frame,
        c1.missed,
        c1.ratio(),
        c2.base
    );
    assert!(
        c2.changed > 100,
        "the motion changed {} reference pixels",
        c2.changed
    );
    assert!(c2.base < 1e-3, "the still images differ by {}", c2.base);
    assert!(
        (c2.frame / c2.reference - 1.0).abs() <= 0.25,
        "two layers change the frame by {:.4} RMS, the reference by {:.4}",
        c2.frame,
        c2.reference
    );
    [c2, c1]
}

/// The talk's "dual layer transparency" for motion blur: a glass pane sliding across
/// the view. With the transparent layers smeared by their own motion
/// (`motion_blur.layers=2`, the default) the frame's change follows the reference's;
/// smeared as one layer (`motion_blur.layers=1`) the pane writes no motion and stays
/// sharp, so the frame misses all of it.
#[test]
fn a_moving_pane_is_smeared_by_its_own_motion() {
    let [c2, c1] = layers_against_the_reference(
        "moving pane (15, 0, 0) over 0.1 s",
        &pane_scene([0.0; 3], [15.0, 0.0, 0.0]),
        &pane_scene([0.0; 3], [0.0; 3]),
    );
    // measured 0.108 and 1.000
    assert!(c2.ratio() <= 0.2, "two layers miss {:.3}", c2.ratio());
    assert!(c1.ratio() >= 0.9, "one layer misses only {:.3}", c1.ratio());
}

/// A camera moving past a still pane: with two layers the pane is smeared by its own
/// depth's parallax, with one by that of the surface behind it.
#[test]
fn a_pane_seen_by_a_moving_camera_is_smeared_at_its_own_depth() {
    let [c2, c1] = layers_against_the_reference(
        "still pane, moving camera (8, 0, 0) over 0.1 s",
        &pane_scene([8.0, 0.0, 0.0], [0.0; 3]),
        &pane_scene([0.0; 3], [0.0; 3]),
    );
    // measured 0.273 and 0.620
    assert!(c2.ratio() <= 0.35, "two layers miss {:.3}", c2.ratio());
    assert!(
        c2.ratio() <= 0.8 * c1.ratio(),
        "two layers miss {:.3}, one {:.3}",
        c2.ratio(),
        c1.ratio()
    );
}

/// The depth of field and the motion blur together: the pane sliding across the view
/// seen through a lens focused on the stage behind it (the reference: lens rays at
/// instants of the exposure). The motion blur splits the depth of field's output
/// against its blurred layers, so the pane's lens blur is smeared with the pane.
#[test]
fn a_moving_pane_through_a_lens_is_blurred_and_smeared() {
    let mut moving = pane_scene([0.0; 3], [15.0, 0.0, 0.0]);
    moving.camera.aperture = 0.4;
    let mut still = pane_scene([0.0; 3], [0.0; 3]);
    still.camera.aperture = 0.0;
    let [c2, c1] = layers_against_the_reference(
        "moving pane (15, 0, 0) over 0.1 s through a lens of radius 0.4",
        &moving,
        &still,
    );
    // measured 0.337 and 0.728 (the motion blur's layers=1; the depth of field's 2)
    assert!(c2.ratio() <= 0.45, "two layers miss {:.3}", c2.ratio());
    assert!(
        c2.ratio() <= 0.8 * c1.ratio(),
        "two layers miss {:.3}, one {:.3}",
        c2.ratio(),
        c1.ratio()
    );
}
