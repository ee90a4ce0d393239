//! The talk's known failures, measured against the reference: each test asserts that
//! the failure is there, as the talk describes it, and prints by how much. A change
//! that removes one fails its test, which then has to be rewritten as a regression test.

use voxlight::graph::Gpu;
use voxlight::reference::{self, Settings, Terms};
use voxlight::scene::Scene;

mod common;
use common::glow;

const W: u32 = 160;
const H: u32 = 90;

/// "Duelling lights": a red light front-left and a blue one front-right of a shiny
/// sphere. Their luminances are equal, so SH1's luminance-weighted mean direction
/// points between them.
const DUEL: &str = r#"(
    camera: (position: (0.0, 0.0, 8.0), target: (0.0, 0.0, 0.0), fov: 30.0),
    sky: (colour: (1.0, 1.0, 1.0), intensity: 0.0),
    volume: (max_extent: (12.0, 8.0, 8.0), padding: 1.0, snap: true),
    lights: [
        (position: (-3.0, 0.0, 3.0), colour: (1.0, 0.0, 0.0), intensity: 1.0, radius: 9.0),
        (position: (3.0, 0.0, 3.0), colour: (0.0, 0.0, 1.0), intensity: 2.9446, radius: 9.0),
    ],
    objects: [
        (
            name: "ball",
            shape: Sphere(radius: 1.5),
            material: (albedo: (0.02, 0.02, 0.02), specular: 1.0),
        ),
    ],
)"#;

/// The x (pixels) of the centroid of channel `c`'s light over the image, and the total.
fn centroid(img: &[[f32; 3]], c: usize) -> (f32, f32) {
    let (mut sum, mut sx) = (0.0f64, 0.0f64);
    for (i, p) in img.iter().enumerate() {
        let v = p[c].max(0.0) as f64;
        sum += v;
        sx += v * (i as u32 % W) as f64;
    }
    ((sx / sum.max(1e-12)) as f32, sum as f32)
}

#[test]
fn duelling_lights_merge_into_one_highlight() {
    let scene = Scene::from_ron(DUEL, None).unwrap_or_else(|e| panic!("{e}"));
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let (frame, _) = hdr_frame(gpu, &scene);
    let mut settings = Settings::new(W, H);
    settings.terms = Terms {
        fog: false,
        ..Terms::ALL
    };
    let truth = reference::render(&scene, &settings, None).unwrap_or_else(|e| panic!("{e}"));
    let split = |img: &[[f32; 3]]| {
        let (red, r_sum) = centroid(img, 0);
        let (blue, b_sum) = centroid(img, 2);
        assert!(r_sum > 1.0 && b_sum > 1.0, "too dark: {r_sum} {b_sum}");
        blue - red
    };
    let (want, got) = (split(&truth.pixels), split(&frame));
    println!(
        "duelling lights: blue light's centroid right of the red one's by {want:.1} px in the reference, {got:.1} px in the frame"
    );
    // the reference keeps the two highlights apart, red on the left
    assert!(want > 8.0, "reference separation {want} px");
    // SH1's one direction and SH0's one colour put both lights in the same place
    assert!(
        got.abs() < 0.25 * want,
        "the frame separates the lights by {got} px of the reference's {want}"
    );
}

/// A floor under a point light, seen from the front and above, with `objects`
/// (RON object entries) on it.
fn stage(objects: &str) -> Scene {
    let ron = format!(
        r#"(
    camera: (position: (0.0, 3.0, 9.0), target: (0.0, 0.0, 0.0), fov: 40.0),
    sky: (colour: (1.0, 1.0, 1.0), intensity: 0.0),
    lights: [
        (position: (3.0, 1.8, 1.5), colour: (1.0, 1.0, 1.0), intensity: 3.0, radius: 10.0),
    ],
    objects: [
        (name: "floor", shape: Box(size: (10.0, 0.2, 8.0)), transform: (translation: (0.0, -0.1, 0.0))),
        {objects}
    ],
)"#
    );
    Scene::from_ron(&ron, None).unwrap_or_else(|e| panic!("{e}"))
}

/// The frame's linear HDR pixels (RGB).
fn hdr_frame(gpu: Gpu, scene: &Scene) -> (Vec<[f32; 3]>, Gpu) {
    let g = voxlight::standard_graph(scene, W, H).unwrap();
    let mut r = voxlight::Renderer::new(gpu, g, [W, H]).unwrap();
    r.frame().unwrap();
    let px = r
        .read_hdr()
        .unwrap()
        .chunks_exact(4)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    (px, r.into_gpu())
}

fn truth(scene: &Scene) -> Vec<[f32; 3]> {
    let mut st = Settings::new(W, H);
    st.terms = Terms {
        fog: false,
        ..Terms::ALL
    };
    reference::render(scene, &st, None)
        .unwrap_or_else(|e| panic!("{e}"))
        .pixels
}

/// How an occluder `object` shades the floor: over the pixels the reference puts in
/// its shadow (below half their light without it), the mean fraction of the light the
/// frame takes away there (1 = as dark as the reference's hard shadow; the talk's
/// strength 0.75 keeps a quarter of the light behind any occluder). `extra` objects
/// are in both scenes.
fn shading(gpu: Gpu, object: &str, extra: &str) -> (f32, Gpu) {
    let without = stage(extra);
    let with = stage(&format!("{object}\n{extra}"));
    let (t0, t1) = (truth(&without), truth(&with));
    let (f0, gpu) = hdr_frame(gpu, &without);
    let (f1, gpu) = hdr_frame(gpu, &with);
    let lum = |p: &[f32; 3]| p[0] + p[1] + p[2];
    let (mut dark, mut n_shadow) = (0.0f32, 0usize);
    for i in 0..t0.len() {
        // floor pixels lit well enough to measure, in both images
        if lum(&t0[i]) < 0.05 || lum(&f0[i]) < 0.05 {
            continue;
        }
        let (rt, rf) = (lum(&t1[i]) / lum(&t0[i]), lum(&f1[i]) / lum(&f0[i]));
        if rt < 0.5 {
            dark += 1.0 - rf.min(1.0);
            n_shadow += 1;
        }
    }
    assert!(n_shadow > 10, "{n_shadow} shadow pixels");
    (dark / n_shadow as f32, gpu)
}

/// Five posts 0.2 wide (in x), 1.2 tall and 0.6 deep, side by side in depth and
/// staggered in x (so their edges fall at different places in the voxels), whose
/// shadows the light at the side throws across the floor.
fn posts() -> String {
    (0..5)
        .map(|k| {
            format!(
                r#"(shape: Box(size: (0.2, 1.2, 0.6)), transform: (translation: ({x}, 0.6, {z}))),"#,
                x = -0.6 + 0.37 * k as f32,
                z = -2.4 + 1.2 * k as f32
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// "Super lo-res if the scene gets large": the volume is fitted to the scene, so two
/// specks far off screen (at x = +-30, y = +-14) stretch its voxels 4 times in x and 12
/// in y, up to `max_extent`, and the posts' shadows, a voxel or two wide at the normal
/// size, blur away. The reference's shadows are the same in both scenes.
#[test]
fn a_scene_grown_large_blurs_small_shadows_away() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let specks = r#"(shape: Box(size: (0.1, 0.1, 0.1)), transform: (translation: (-30.0, 14.0, -3.0))),
        (shape: Box(size: (0.1, 0.1, 0.1)), transform: (translation: (30.0, -14.0, 3.0))),"#;
    let extent = |extra: &str| {
        let p = voxlight::voxel::VoxelizeNode::new(&stage(extra)).placement();
        p.extent
    };
    let (small, large) = (extent(""), extent(specks));
    let (normal, gpu) = shading(gpu, &posts(), "");
    let (grown, _) = shading(gpu, &posts(), specks);
    println!(
        "posts' shadows: {normal:.3} of the reference's in a volume {small:?} wide, {grown:.3} in one {large:?} wide"
    );
    assert!(
        large.x > 3.5 * small.x && large.y > 10.0 * small.y,
        "{small} {large}"
    );
    // measured 0.384 and 0.296
    assert!(
        grown < 0.85 * normal,
        "the large scene's shadows ({grown}) should be weaker than the normal one's ({normal})"
    );
}

/// Orientation: the coverage is taken in slices along the view, each as deep as a
/// sixteenth of the volume (0.83 here), so a wall 0.1 thick facing the camera fills
/// an eighth of a slice and casts almost no shadow, while the same wall turned 60
/// degrees spans several slices and casts a strong one; the reference's shadow is
/// hard at every angle. (voxlight's form of the talk's "aliasing at oblique angles".)
#[test]
fn a_thin_wall_casts_a_shadow_only_when_turned_from_the_view() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let wall = |yaw: f32| {
        format!(
            r#"(shape: Box(size: (3.0, 1.2, 0.1)), transform: (translation: (0.0, 0.6, 0.5), rotation: (0.0, {yaw}, 0.0))),"#
        )
    };
    let (facing, gpu) = shading(gpu, &wall(0.0), "");
    let (turned, _) = shading(gpu, &wall(60.0), "");
    println!(
        "a wall 0.1 thick: its shadow {facing:.3} of the reference's facing the camera, {turned:.3} turned 60 degrees"
    );
    // measured 0.071 and 0.647
    assert!(facing < 0.2, "the wall facing the camera shades {facing}");
    assert!(turned > 0.4, "the turned wall shades only {turned}");
}

/// A glow hugging a wall: `diorama`'s sign, a quad 0.05 in front of the back wall,
/// given a glow of 3. The reference lights the wall around the sign from the sign's
/// nearest point, at grazing angles that grow towards its edges; the light volume is
/// far coarser than that gap (8 slices over the scene's depth), and its one SH
/// direction per voxel takes the glow's sideways and downward directions from the
/// voxels the wall shares with the sign, so the wall gains less than it should beside
/// the sign and even loses light above it, where the other lights' shared direction
/// is turned away from the wall. The frame's change misses more of the reference's
/// than it gets right (a frame without the glow would score 1).
#[test]
fn a_glow_against_a_wall_is_lost_in_the_light_volume() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let plain = Scene::builtin("diorama").unwrap();
    let mut glowing = plain.clone();
    let sign = glowing
        .objects
        .iter_mut()
        .find(|o| o.name.as_deref() == Some("sign"))
        .expect("diorama has its sign");
    sign.material.glow = 3.0;
    glowing.validate().unwrap_or_else(|e| panic!("{e}"));
    let (c, _) = glow::glow_change(gpu, "diorama, the sign's glow", &plain, &glowing);
    // measured 0.964, mean changes +0.0013 (reference) and -0.0002 (frame); 0.925 and
    // -0.0000 with the glow's shadows off
    assert!(
        c.lit > 100,
        "the sign's glow lights {} pixels of the reference",
        c.lit
    );
    assert!(
        c.ratio > 0.8,
        "the frame follows the sign's glow (ratio {:.3}): make this a regression test",
        c.ratio
    );
    assert!(
        c.mean_frame < 0.5 * c.mean_truth,
        "the frame gains {} on average against the reference's {}",
        c.mean_frame,
        c.mean_truth
    );
}
