//! The talk's known failures, measured against the reference: each test asserts that
//! the failure is there, as the talk describes it, and prints by how much. A change
//! that removes one fails its test, which then has to be rewritten as a regression test.

use voxlight::graph::Gpu;
use voxlight::reference::{self, Settings, Terms};
use voxlight::scene::Scene;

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

fn gpu_hdr(gpu: Gpu, scene: &Scene) -> Vec<[f32; 3]> {
    let g = voxlight::standard_graph(scene, W, H).unwrap();
    let mut r = voxlight::Renderer::new(gpu, g, [W, H]).unwrap();
    r.frame().unwrap();
    r.read_hdr()
        .unwrap()
        .chunks_exact(4)
        .map(|p| [p[0], p[1], p[2]])
        .collect()
}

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
    let frame = gpu_hdr(gpu, &scene);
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
