//! Motion blur against ground truth: a scene lit by its own emission alone (so the
//! frame and the reference agree on every pixel's colour, and differ in how the
//! motion smears it), seen by a camera moving sideways and toward the scene while the
//! shutter is open, or with a box moving across the view, in the standard frame (the
//! `motion_blur` node's smear from the depth buffer and the forward pass's object
//! motion) and in the reference (16 instants of the exposure a pixel, `pixel_time`;
//! for a moving object the scene at 16 instants, `pixel_part`). The motion's change to the frame (against the same camera standing
//! still) follows its change to the reference, which a frame without the blur would
//! miss entirely (ratio 1). Both are rendered 4 x 4 times over and averaged, so their
//! still images agree.

use voxlight::graph::Gpu;
use voxlight::reference::{self, Settings, Terms};
use voxlight::scene::{Object, Scene, Shape, Transform};

const W: u32 = 96;
const H: u32 = 54;

fn glowing(size: [f32; 3], at: [f32; 3], emissive: [f32; 3]) -> Object {
    let mut o = Object::new(Shape::Box { size });
    o.transform = Transform {
        translation: at,
        ..Default::default()
    };
    o.material.albedo = [0.0; 3];
    o.material.specular = 0.0;
    o.material.emissive = emissive;
    o
}

/// A dim wall with bright tiles on it 16 units away, a box 10 away and one 6 away,
/// the camera moving at `velocity` and the near box at `box_velocity` for a tenth of
/// a second.
fn scene(velocity: [f32; 3], box_velocity: [f32; 3]) -> Scene {
    let mut objects = vec![glowing([20.0, 12.0, 0.2], [0.0, 0.0, -6.1], [0.05; 3])];
    for (i, x) in [-5.0f32, -2.5, 0.0, 2.5, 5.0].iter().enumerate() {
        for (j, y) in [-2.0f32, 0.5, 3.0].iter().enumerate() {
            let c = [0.3 + 0.2 * (i % 3) as f32, 0.5, 0.3 + 0.3 * (j % 2) as f32];
            objects.push(glowing([1.0, 1.0, 0.2], [*x, *y, -5.9], c));
        }
    }
    objects.push(glowing([1.5, 1.5, 1.5], [1.0, -0.5, 0.0], [0.2, 0.9, 0.3]));
    objects.push(glowing([1.0, 1.0, 1.0], [-1.5, 0.8, 4.0], [0.9, 0.2, 0.1]));
    objects.last_mut().unwrap().velocity = box_velocity;
    let mut s = Scene {
        objects,
        ..Default::default()
    };
    s.sky.intensity = 0.0;
    s.camera.position = [0.0, 0.0, 10.0];
    s.camera.target = [0.0, 0.0, 0.0];
    s.camera.velocity = velocity;
    s.camera.shutter = 0.1;
    s.validate().unwrap_or_else(|e| panic!("{e}"));
    s
}

/// Frames are rendered at 4 x 4 the size and averaged down, as the reference
/// supersamples, so that the frame's edges are anti-aliased as the reference's are
/// (the motions, in pixels of the larger frame, 4 times as long).
const SS: u32 = 4;

fn frame(gpu: Gpu, scene: &Scene) -> (Vec<f32>, Gpu) {
    let (w, h) = (W * SS, H * SS);
    let mut g = voxlight::standard_graph(scene, w, h).unwrap();
    voxlight::apply_settings(
        &mut g,
        &[
            "motion_blur.max_radius=64".into(),
            "motion_blur.samples=48".into(),
        ],
    )
    .unwrap();
    let mut r = voxlight::Renderer::new(gpu, g, [w, h]).unwrap();
    r.frame().unwrap();
    let big = r.read_hdr().unwrap();
    let mut out = vec![0.0f32; (W * H * 4) as usize];
    for y in 0..h {
        for x in 0..w {
            let (i, o) = (
                ((y * w + x) * 4) as usize,
                (((y / SS) * W + x / SS) * 4) as usize,
            );
            for c in 0..4 {
                out[o + c] += big[i + c] / (SS * SS) as f32;
            }
        }
    }
    (out, r.into_gpu())
}

/// The motion's change to the frame against its change to the reference: (ratio of
/// the RMS missed to the reference's RMS change, frame's RMS change over the
/// reference's).
fn motion_against_the_reference(what: &str, camera: [f32; 3], object: [f32; 3]) -> (f64, f64) {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (moving, still) = (scene(camera, object), scene([0.0; 3], [0.0; 3]));
    let (smeared, gpu) = frame(gpu, &moving);
    let (sharp, _) = frame(gpu, &still);
    // emission alone, 4 x 4 rays a pixel in both: the same sub-pixel positions, the
    // moving camera's taking 16 instants of the exposure
    let st = Settings {
        terms: Terms {
            emissive: true,
            ..Terms::NONE
        },
        supersample: reference::MOTION_GRID,
        ..Settings::new(W, H)
    };
    let truth = reference::render(&moving, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let truth_still = reference::render(&still, &st, None).unwrap_or_else(|e| panic!("{e}"));
    let grey = |p: &[f32]| (p[0] + p[1] + p[2]) as f64 / 3.0;
    let n = (W * H) as usize;
    let d_ref: Vec<f64> = (0..n)
        .map(|i| grey(&truth.pixels[i]) - grey(&truth_still.pixels[i]))
        .collect();
    let d_frame: Vec<f64> = (0..n)
        .map(|i| grey(&smeared[i * 4..i * 4 + 3]) - grey(&sharp[i * 4..i * 4 + 3]))
        .collect();
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let miss: Vec<f64> = d_ref.iter().zip(&d_frame).map(|(a, b)| a - b).collect();
    let ratio = rms(&miss) / rms(&d_ref);
    let changed = d_ref.iter().filter(|d| d.abs() > 0.01).count();
    // the still images themselves: the frame's emission against the reference's
    let base: Vec<f64> = (0..n)
        .map(|i| grey(&sharp[i * 4..i * 4 + 3]) - grey(&truth_still.pixels[i]))
        .collect();
    println!(
        "{what}: change RMS {:.4} in the reference ({changed} pixels by more than 0.01), {:.4} in the frame, missed {:.4} (ratio {ratio:.3}); the still images differ by {:.4} RMS",
        rms(&d_ref),
        rms(&d_frame),
        rms(&miss),
        rms(&base)
    );
    assert!(
        changed > 300,
        "the motion changed {changed} reference pixels"
    );
    // the still frame is the reference's still image (emission, both 4 x 4
    // supersampled): what differs below is the motion alone
    assert!(
        rms(&base) < 1e-3,
        "the still images differ by {}",
        rms(&base)
    );
    (ratio, rms(&d_frame) / rms(&d_ref))
}

#[test]
fn the_cameras_motion_changes_the_frame_as_it_changes_the_reference() {
    let (ratio, scale) = motion_against_the_reference(
        "moving camera (12, 3, -8) over 0.1 s",
        [12.0, 3.0, -8.0],
        [0.0; 3],
    );
    // measured 0.341: the gather from one depth buffer cannot show what the moving
    // camera sees behind a near object's edge
    assert!(
        ratio <= 0.45,
        "the frame's smear misses {ratio:.3} of the reference's"
    );
    assert!(
        (scale - 1.0).abs() <= 0.25,
        "the smear changes the frame {scale:.3} times as much as the reference"
    );
}

/// The near box moving across the still camera's view (the frame: its pixels'
/// object motion from the forward pass; the reference: the scene at 16 instants).
#[test]
fn an_objects_motion_changes_the_frame_as_it_changes_the_reference() {
    let (ratio, scale) = motion_against_the_reference(
        "moving box (-15, 10, 5) over 0.1 s",
        [0.0; 3],
        [-15.0, 10.0, 5.0],
    );
    // measured 0.507: the background the box uncovers is guessed from its edges
    assert!(
        ratio <= 0.6,
        "the frame's smear misses {ratio:.3} of the reference's"
    );
    assert!(
        (scale - 1.0).abs() <= 0.25,
        "the smear changes the frame {scale:.3} times as much as the reference"
    );
}
