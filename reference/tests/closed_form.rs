//! Closed-form checks of the reference renderer. Each test prints what it
//! measured; run with `--nocapture` to see the values.

use glam::Vec3;
use voxlight_reference::{camera_ray, render, Image, Settings, Terms};
use voxlight_scene::Scene;

fn scene(ron: &str) -> Scene {
    Scene::from_ron(ron, None).expect("test scene parses")
}

fn settings(w: u32, h: u32, terms: Terms) -> Settings {
    Settings {
        terms,
        ..Settings::new(w, h)
    }
}

/// The camera ray through the centre of every pixel of `st`, row by row:
/// `(x, y, origin, direction)`.
fn pixel_rays(scene: &Scene, st: &Settings) -> Vec<(u32, u32, Vec3, Vec3)> {
    (0..st.height)
        .flat_map(|y| (0..st.width).map(move |x| (x, y)))
        .map(|(x, y)| {
            let (o, d) = camera_ray(
                &scene.camera,
                st.width,
                st.height,
                x as f32 + 0.5,
                y as f32 + 0.5,
            );
            (x, y, o, d)
        })
        .collect()
}

/// The floor point `(y = 0)` seen through pixel `(x, y)`, with the ray.
fn floor_point(scene: &Scene, img: &Image, x: u32, y: u32) -> Option<(Vec3, Vec3, f32)> {
    let (o, d) = camera_ray(
        &scene.camera,
        img.width,
        img.height,
        x as f32 + 0.5,
        y as f32 + 0.5,
    );
    (d.y < 0.0).then(|| {
        let t = -o.y / d.y;
        (o + d * t, d, t)
    })
}

const PLANE_LIGHT: &str = r#"(
    camera: (position: (0, 8, 0), target: (0, 0, 0), up: (0, 0, -1), fov: 60),
    sky: (intensity: 0),
    lights: [(position: (0.3, 2, -0.2), colour: (1, 0.5, 0.25), intensity: 2, radius: 6,
              falloff: FALLOFF)],
    objects: [(shape: Box(size: (40, 1, 40)), transform: (translation: (0, -0.5, 0)),
               material: (albedo: (ALBEDO, ALBEDO, ALBEDO), specular: SPEC))],
)"#;

fn plane_light(albedo: f32, spec: f32, falloff: &str) -> Scene {
    scene(
        &PLANE_LIGHT
            .replace("ALBEDO", &albedo.to_string())
            .replace("SPEC", &spec.to_string())
            .replace("FALLOFF", falloff),
    )
}

/// (a) A point light at height h over a plane: the shading value
/// `c f² (albedo cos + spec (N·H)^22)` at every visible floor point, for the
/// linear falloff `f = 1 - x` (`x = d / radius`), the smooth `(1 - x^2)^2` and
/// a curve of knots (1, 0.5, 0.4, 0) at x = 0, 1/3, 2/3, 1.
#[test]
fn point_light_over_plane() {
    let curve = |x: f32| -> f32 {
        let k = [1.0f32, 0.5, 0.4, 0.0];
        let t = x * 3.0;
        let i = (t.floor() as usize).min(2);
        k[i] + (k[i + 1] - k[i]) * (t - i as f32)
    };
    type Curve<'a> = &'a dyn Fn(f32) -> f32;
    let cases: [(f32, f32, &str, Curve); 4] = [
        (1.0, 0.0, "Linear", &|x| 1.0 - x),
        (0.5, 1.0, "Linear", &|x| 1.0 - x),
        (1.0, 0.0, "Smooth", &|x| (1.0 - x * x).powi(2)),
        (0.5, 1.0, "Curve([1, 0.5, 0.4, 0])", &curve),
    ];
    for (albedo, spec, falloff, curve) in cases {
        let sc = plane_light(albedo, spec, falloff);
        let img = render(&sc, &settings(24, 16, Terms::DIRECT), None).unwrap();
        let light = sc.lights[0].clone();
        let lp = Vec3::from(light.position);
        let c = Vec3::from(light.colour) * light.intensity;
        let mut worst = 0.0f32;
        let mut checked = 0;
        for y in 0..img.height {
            for x in 0..img.width {
                let (p, d, _) = floor_point(&sc, &img, x, y).unwrap();
                let to = lp - p;
                let dist = to.length();
                let l = to / dist;
                let cos = l.y;
                let u = dist / light.radius;
                let f = if u < 1.0 { curve(u) } else { 0.0 };
                let h = (l - d).normalize();
                let lobe = h.y.max(0.0).powf(22.0);
                let expect = c * f * f * (albedo * cos + spec * lobe);
                let got = Vec3::from(img.pixel(x, y).unwrap());
                assert_eq!(
                    img.samples[(y * img.width + x) as usize],
                    0,
                    "deterministic"
                );
                if expect.x > 0.05 {
                    let rel = ((got - expect) / expect).abs().max_element();
                    worst = worst.max(rel);
                    checked += 1;
                } else {
                    assert!(
                        (got - expect).abs().max_element() < 2e-3,
                        "{got} vs {expect}"
                    );
                }
            }
        }
        println!(
            "plane + point light (albedo {albedo}, specular {spec}, {falloff}): {checked} pixels, worst relative error {worst:.2e}"
        );
        assert!(checked > 100);
        assert!(worst < 0.01, "worst relative error {worst}");
    }
}

/// (a') A glowing rod over a plane: every visible floor point gets `c f² albedo
/// cos` from the rod's nearest point, `f = 1 - d / glow` of the distance to it,
/// unshadowed (the rod's own shadow does not count), and nothing beyond the glow.
#[test]
fn glowing_rod_over_plane() {
    let sc = scene(
        r#"(
        camera: (position: (0, 8, 0), target: (0, 0, 0), up: (0, 0, -1), fov: 60),
        sky: (intensity: 0),
        objects: [
            (shape: Box(size: (40, 1, 40)), transform: (translation: (0, -0.5, 0)),
             material: (albedo: (0.7, 0.7, 0.7), specular: 0)),
            (shape: Box(size: (3, 0.2, 0.2)), transform: (translation: (0.5, 1, 0.3)),
             material: (emissive: (2, 1, 0.5), glow: 2)),
        ],
    )"#,
    );
    let img = render(&sc, &settings(32, 32, Terms::DIRECT), None).unwrap();
    let g = sc.glows()[0];
    let (lo, hi) = (Vec3::new(-1.0, 0.9, 0.2), Vec3::new(2.0, 1.1, 0.4));
    let (mut worst, mut checked, mut dark) = (0.0f32, 0, 0);
    for y in 0..img.height {
        for x in 0..img.width {
            let (p, d, _) = floor_point(&sc, &img, x, y).unwrap();
            // pixels that see the rod (or nearly) are left out
            let o = Vec3::from(sc.camera.position);
            let at = |h: f32| o + d * ((h - o.y) / d.y);
            let over = |q: Vec3| {
                q.x > lo.x - 0.05 && q.x < hi.x + 0.05 && q.z > lo.z - 0.05 && q.z < hi.z + 0.05
            };
            if over(at(hi.y)) || over(at(lo.y)) {
                continue;
            }
            let q = Vec3::from(g.closest_point(p.to_array()));
            let to = q - p;
            let dist = to.length();
            let f = (1.0 - dist / 2.0).max(0.0);
            let expect = Vec3::new(2.0, 1.0, 0.5) * (f * f * 0.7 * (to.y / dist));
            let got = Vec3::from(img.pixel(x, y).unwrap());
            if expect.x > 0.05 {
                let rel = ((got - expect) / expect).abs().max_element();
                worst = worst.max(rel);
                checked += 1;
            } else {
                assert!(
                    (got - expect).abs().max_element() < 2e-3,
                    "({x}, {y}): {got} vs {expect}"
                );
                dark += usize::from(expect.x == 0.0);
            }
        }
    }
    println!("plane + glowing rod: {checked} lit pixels, {dark} beyond the glow, worst relative error {worst:.2e}");
    assert!(checked > 100 && dark > 50, "{checked} {dark}");
    assert!(worst < 0.01, "worst relative error {worst}");
}

/// (b) A light inside a closed box lights nothing outside; with a
/// half-transparent box the floor gets exactly half (one face crossed).
#[test]
fn enclosed_light() {
    let base = r#"(
        camera: (position: (0, 8, 0.5), target: (0, 0, 0), fov: 70),
        sky: (intensity: 0),
        lights: [(position: (0, 1.5, 0), intensity: 2, radius: 10)],
        objects: [
            (shape: Box(size: (40, 1, 40)), transform: (translation: (0, -0.5, 0)),
             material: (albedo: (1, 1, 1), specular: 0.3)),
            BOX
        ],
    )"#;
    let boxed = |alpha: &str| {
        base.replace(
            "BOX",
            &format!(
                "(shape: Box(size: (1, 1, 1)), transform: (translation: (0, 1.5, 0)), material: (alpha: {alpha}))"
            ),
        )
    };
    let st = settings(24, 16, Terms::DIRECT);
    let closed = render(&scene(&boxed("1")), &st, None).unwrap();
    let max = closed
        .pixels
        .iter()
        .flatten()
        .fold(0.0f32, |m, &v| m.max(v));
    println!("light in a closed box: brightest pixel {max}");
    assert_eq!(max, 0.0);

    let open = render(&scene(&base.replace("BOX", "")), &st, None).unwrap();
    let glass = render(&scene(&boxed("0.5")), &st, None).unwrap();
    let open_max = open.pixels.iter().flatten().fold(0.0f32, |m, &v| m.max(v));
    assert!(
        open_max > 0.1,
        "without the box the floor is lit ({open_max})"
    );
    // Compare floor pixels not covered by the box's image.
    let sc = scene(&boxed("0.5"));
    let mut worst = 0.0f32;
    let mut n = 0;
    for y in 0..st.height {
        for x in 0..st.width {
            let (p, _, _) = floor_point(&sc, &glass, x, y).unwrap();
            let (o, d) = camera_ray(
                &sc.camera,
                st.width,
                st.height,
                x as f32 + 0.5,
                y as f32 + 0.5,
            );
            // Skip rays that pass through the box's footprint volume.
            let hits_box = (0..=400).any(|i| {
                let q = o + d * (i as f32 / 400.0) * (p - o).length();
                q.abs().cmple(Vec3::new(0.55, 2.05, 0.55)).all() && q.y > 0.95
            });
            if hits_box {
                continue;
            }
            let a = glass.pixel(x, y).unwrap();
            let b = open.pixel(x, y).unwrap();
            for c in 0..3 {
                if b[c] > 1e-3 {
                    worst = worst.max((a[c] / b[c] - 0.5).abs() / 0.5);
                    n += 1;
                }
            }
        }
    }
    println!("alpha 0.5 box: {n} channel values, worst deviation from 1/2: {worst:.2e} (relative)");
    assert!(n > 100);
    assert!(worst < 1e-4);
}

/// (c) Sky visibility: 1 on an open plane; next to a wall of height H the
/// 2D view factor gives `S(x) = 1 - (1 - x / sqrt(x² + H²)) / 2`
/// (0.5 at the wall, 1 far away).
#[test]
fn sky_visibility() {
    let open = scene(
        r#"(
        camera: (position: (0, 8, 0), target: (0, 0, 0), up: (0, 0, -1), fov: 60),
        sky: (colour: (1, 1, 1), intensity: 1),
        objects: [(shape: Box(size: (40, 1, 40)), transform: (translation: (0, -0.5, 0)),
                   material: (albedo: (1, 1, 1)))],
    )"#,
    );
    let img = render(&open, &settings(16, 12, Terms::SKY), None).unwrap();
    let worst = img
        .pixels
        .iter()
        .flatten()
        .fold(0.0f32, |m, &v| m.max((v - 1.0).abs()));
    println!(
        "open plane: max |S - 1| = {worst:e}, max se = {:e}",
        img.report.max_rel_error
    );
    assert!(worst < 1e-6);

    let h = 2.0f32;
    let corner = scene(
        r#"(
        camera: (position: (0.4, 6, 0), target: (0.4, 0, 0), up: (0, 0, -1), fov: 50),
        sky: (colour: (1, 1, 1), intensity: 1),
        objects: [
            (shape: Box(size: (400, 1, 400)), transform: (translation: (0, -0.5, 0)),
             material: (albedo: (1, 1, 1))),
            (shape: Box(size: (1, 2, 400)), transform: (translation: (-0.5, 1, 0)),
             material: (albedo: (0.2, 0.3, 0.4))),
        ],
    )"#,
    );
    let st = Settings {
        target_rel_error: 0.002,
        ..settings(20, 8, Terms::SKY)
    };
    let img = voxlight_reference::render_sky_visibility(&corner, &st, None).unwrap();
    let mut worst = 0.0f32;
    let mut near_wall = (f32::INFINITY, 0.0, 0.0);
    let mut far = (0.0f32, 0.0, 0.0);
    let mut n = 0;
    for y in 0..st.height {
        for x in 0..st.width {
            let (p, _, _) = floor_point(&corner, &img, x, y).unwrap();
            if p.x <= 0.0 {
                continue;
            }
            let expect = 1.0 - (1.0 - p.x / (p.x * p.x + h * h).sqrt()) / 2.0;
            let got = img.pixel(x, y).unwrap()[0];
            worst = worst.max(((got - expect) / expect).abs());
            n += 1;
            if p.x < near_wall.0 {
                near_wall = (p.x, got, expect);
            }
            if p.x > far.0 {
                far = (p.x, got, expect);
            }
        }
    }
    println!(
        "corner (wall height {h}): {n} pixels, worst relative error {worst:.2e}; nearest the wall x = {:.3}: S = {:.4} (exact {:.4}); farthest x = {:.3}: S = {:.4} (exact {:.4}); mean rel se {:.2e}, {} passes",
        near_wall.0, near_wall.1, near_wall.2, far.0, far.1, far.2,
        img.report.mean_rel_error, img.report.total_samples
    );
    assert!(n > 60);
    assert!(worst < 0.01);
    assert!(near_wall.0 < 0.1, "a pixel right at the wall");
}

#[allow(clippy::too_many_arguments)] // the classic recursive form
fn simpson(
    f: &dyn Fn(f64) -> f64,
    a: f64,
    b: f64,
    fa: f64,
    fm: f64,
    fb: f64,
    whole: f64,
    eps: f64,
    depth: u32,
) -> f64 {
    let m = 0.5 * (a + b);
    let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
    let (flm, frm) = (f(lm), f(rm));
    let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
    let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
    if depth == 0 || (left + right - whole).abs() <= 15.0 * eps {
        left + right + (left + right - whole) / 15.0
    } else {
        simpson(f, a, m, fa, flm, fm, left, eps / 2.0, depth - 1)
            + simpson(f, m, b, fm, frm, fb, right, eps / 2.0, depth - 1)
    }
}

/// Adaptive Simpson over `[a, b]`, split first into 64 panels so that no
/// compact feature is missed.
fn integrate(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let panels = 64;
    (0..panels)
        .map(|i| {
            let x0 = a + (b - a) * i as f64 / panels as f64;
            let x1 = a + (b - a) * (i + 1) as f64 / panels as f64;
            let (f0, fm, f1) = (f(x0), f(0.5 * (x0 + x1)), f(x1));
            let whole = (x1 - x0) / 6.0 * (f0 + 4.0 * fm + f1);
            simpson(f, x0, x1, f0, fm, f1, whole, 1e-9, 30)
        })
        .sum()
}

/// (d) Single scattering past a point light (no occluders) against an
/// independent 1D quadrature; also `all = exp(-sigma t) direct + fog`.
#[test]
fn fog_single_scattering() {
    let sc = scene(
        r#"(
        camera: (position: (0, 1.5, 8), target: (0, 1, 0), fov: 40),
        sky: (intensity: 0),
        fog_density: 0.3,
        lights: [(position: (0.5, 1.5, 0), colour: (1, 0.5, 0.25), intensity: 3, radius: 4)],
        objects: [(shape: Box(size: (40, 1, 40)), transform: (translation: (0, -0.5, 0)),
                   material: (albedo: (0.7, 0.7, 0.7), specular: 0))],
    )"#,
    );
    let st = Settings {
        target_rel_error: 0.002,
        error_floor: 1e-4,
        ..settings(24, 16, Terms::FOG)
    };
    let img = render(&sc, &st, None).unwrap();
    let light = sc.lights[0].clone();
    let lp = Vec3::from(light.position).as_dvec3();
    let sigma = sc.fog_density as f64;
    let c = light.colour[0] as f64 * light.intensity as f64;
    let mut worst = 0.0f64;
    let (mut n, mut hits) = (0, 0);
    let mut zsum = 0.0;
    for y in 0..st.height {
        for x in 0..st.width {
            let (o, d) = camera_ray(
                &sc.camera,
                st.width,
                st.height,
                x as f32 + 0.5,
                y as f32 + 0.5,
            );
            let (o, d) = (o.as_dvec3(), d.as_dvec3());
            let t_end = if d.y < 0.0 { -o.y / d.y } else { 60.0 };
            hits += (d.y < 0.0) as u32;
            let g = |s: f64| {
                let dist = (o + d * s - lp).length();
                let f = (1.0 - dist / light.radius as f64).clamp(0.0, 1.0);
                (-sigma * s).exp() * sigma / (4.0 * std::f64::consts::PI) * c * f * f
            };
            let expect = integrate(&g, 0.0, t_end);
            let got = img.pixel(x, y).unwrap()[0] as f64;
            if expect > 1e-3 {
                let rel = ((got - expect) / expect).abs();
                worst = worst.max(rel);
                zsum += (got - expect) / img.error(x, y).unwrap()[0] as f64;
                n += 1;
            } else {
                assert!((got - expect).abs() < 1e-4, "{got} vs {expect}");
            }
        }
    }
    println!(
        "fog: {n} pixels ({hits} hit the floor), worst relative error vs Simpson {worst:.2e}; mean rel se {:.2e}, mean passes {:.1}",
        img.report.mean_rel_error,
        img.report.total_samples as f64 / img.report.mc_pixels.max(1) as f64
    );
    println!("fog: mean (got - exact) / se = {:.3}", zsum / n as f64);
    assert!(n > 200);
    assert!(worst < 0.01);

    // Composition: with the medium, surfaces are attenuated by exp(-sigma t).
    let direct = render(&sc, &settings(24, 16, Terms::DIRECT), None).unwrap();
    let all = render(
        &sc,
        &Settings {
            terms: Terms {
                direct: true,
                fog: true,
                ..Terms::NONE
            },
            ..st.clone()
        },
        None,
    )
    .unwrap();
    let (mut worst, mut compared) = (0.0f32, 0usize);
    for y in 0..st.height {
        for x in 0..st.width {
            let (_, _, t) = match floor_point(&sc, &img, x, y) {
                Some(v) => v,
                None => continue,
            };
            let i = (y * st.width + x) as usize;
            let expect = direct.pixels[i][0] * (-sc.fog_density * t).exp() + img.pixels[i][0];
            if expect > 1e-2 {
                worst = worst.max(((all.pixels[i][0] - expect) / expect).abs());
                compared += 1;
            }
        }
    }
    println!("fog composition: {compared} floor pixels, worst relative deviation {worst:.2e}");
    assert!(
        compared > 40,
        "{compared} floor pixels compared (53 at this size)"
    );
    assert!(worst < 0.01);
}

/// (e) Two seeds agree within their standard errors; one seed is
/// reproducible bit for bit on any number of threads.
#[test]
fn seeds_agree_and_threads_do_not_matter() {
    let mut sc = Scene::builtin("cornell").unwrap();
    sc.fog_density = 0.05;
    sc.sky.intensity = 0.3;
    let st = Settings {
        target_rel_error: 0.01,
        ..settings(24, 18, Terms::ALL)
    };
    let a = render(&sc, &st, None).unwrap();
    let b = render(
        &sc,
        &Settings {
            seed: 12345,
            ..st.clone()
        },
        None,
    )
    .unwrap();
    let mut ok = 0;
    let mut worst_z = 0.0f32;
    for i in 0..a.pixels.len() {
        let good = (0..3).all(|c| {
            let diff = (a.pixels[i][c] - b.pixels[i][c]).abs();
            let se = (a.std_error[i][c].powi(2) + b.std_error[i][c].powi(2)).sqrt();
            if se > 0.0 {
                worst_z = worst_z.max(diff / se);
            }
            diff <= 4.0 * se + 1e-6 * a.pixels[i][c].abs()
        });
        if !good {
            println!(
                "  pixel {i}: a {:?} ± {:?} ({} passes), b {:?} ± {:?} ({} passes)",
                a.pixels[i],
                a.std_error[i],
                a.samples[i],
                b.pixels[i],
                b.std_error[i],
                b.samples[i]
            );
        }
        ok += good as usize;
    }
    let frac = ok as f32 / a.pixels.len() as f32;
    println!(
        "two seeds: {:.2}% of pixels within 4 sigma (largest |a-b|/se = {worst_z:.2}); report {:?}",
        100.0 * frac,
        a.report
    );
    assert!(frac >= 0.99);

    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let c = one.install(|| render(&sc, &st, None)).unwrap();
    assert_eq!(a, c, "thread count must not change the image");
}

/// A sunlit floor in fog, nothing above it.
const SUN_IN_FOG: &str = r#"(
    camera: (position: (0, 1.5, 8), target: (0, 1, 0), fov: 40),
    sky: (intensity: 0),
    sun: (direction: (0.3, -1, -0.4), colour: (1, 0.9, 0.8), intensity: 1.5),
    fog_density: 0.2,
    objects: [(shape: Box(size: (400, 1, 400)), transform: (translation: (0, -0.5, 0)),
               material: (albedo: (0.6, 0.6, 0.6), specular: 0.5))],
)"#;

/// (p) Particle shadows in the sun and the fog: a dense ball of particles above the
/// set shadows the floor under it and the fog below it (the sun's in-scattering on
/// rays that miss every surface included); without occluders the render is the
/// plain one, bit for bit.
#[test]
fn particle_shadows_dim_the_sun_on_surfaces_and_in_fog() {
    use voxlight_reference::{render_with_occluders, Occluders, Particle};
    let sc = scene(SUN_IN_FOG);
    let st = Settings {
        target_rel_error: 0.01,
        ..settings(
            24,
            16,
            Terms {
                direct: true,
                fog: true,
                ..Terms::NONE
            },
        )
    };
    let plain = render(&sc, &st, None).unwrap();
    assert_eq!(
        render_with_occluders(&sc, &st, None, None).unwrap().pixels,
        plain.pixels
    );
    let ball = Particle {
        position: [0.0, 4.0, 0.0],
        radius: 2.5,
        albedo: [1.0; 3],
        alpha: 1.0,
        motion: [0.0; 3],
    };
    let occ = Occluders::new(&[ball], 1.0).unwrap();
    let shaded = render_with_occluders(&sc, &st, Some(&occ), None).unwrap();
    let (mut darker, mut sky_darker) = (0, 0);
    for y in 0..st.height {
        for x in 0..st.width {
            let i = (y * st.width + x) as usize;
            let (a, b) = (plain.pixels[i][0], shaded.pixels[i][0]);
            assert!(
                b <= a * (1.0 + 1e-5),
                "pixel ({x}, {y}) brighter: {b} > {a}"
            );
            let (_, d) = camera_ray(
                &sc.camera,
                st.width,
                st.height,
                x as f32 + 0.5,
                y as f32 + 0.5,
            );
            if b < 0.9 * a {
                darker += 1;
                // a ray that meets no surface: only its fog is shadowed
                sky_darker += usize::from(d.y >= 0.0);
            }
        }
    }
    println!("particle shadows: {darker} of 384 pixels darkened by over 10%, {sky_darker} of them fog alone");
    assert!(darker > 20 && sky_darker > 5, "{darker} {sky_darker}");
}

/// (f) The sun: direct `c cos` on a plane (plus its specular lobe), and in
/// fog with nothing above the camera ray the in-scattering has the closed
/// form `c / (4π) (1 - exp(-sigma t))` (`c / 4π` for rays that miss).
#[test]
fn sun_direct_and_fog() {
    let sc = scene(SUN_IN_FOG);
    let sun = sc.sun.unwrap();
    let c = Vec3::from(sun.colour) * sun.intensity;
    let l = -sun.direction_normalized();
    let sigma = sc.fog_density;
    let st = Settings {
        target_rel_error: 0.002,
        ..settings(
            20,
            14,
            Terms {
                direct: true,
                fog: true,
                ..Terms::NONE
            },
        )
    };
    let img = render(&sc, &st, None).unwrap();
    let (mut worst, mut n) = (0.0f32, 0);
    for y in 0..st.height {
        for x in 0..st.width {
            let (o, d) = camera_ray(
                &sc.camera,
                st.width,
                st.height,
                x as f32 + 0.5,
                y as f32 + 0.5,
            );
            let scatter = c / (4.0 * std::f32::consts::PI);
            let expect = if d.y < 0.0 {
                let t = -o.y / d.y;
                let h = (l - d).normalize();
                let surface = c * (0.6 * l.y + 0.5 * h.y.max(0.0).powf(22.0));
                surface * (-sigma * t).exp() + scatter * (1.0 - (-sigma * t).exp())
            } else {
                scatter
            };
            let got = Vec3::from(img.pixel(x, y).unwrap());
            worst = worst.max(((got - expect) / expect).abs().max_element());
            n += 1;
        }
    }
    println!(
        "sun + fog: {n} pixels, worst relative error {worst:.2e}; {:?}",
        img.report
    );
    assert!(worst < 0.01);
}

/// (c') Sky visibility under a floating sphere (radius R, centre height h >
/// R, so it is above every floor point's horizon): the sphere blocks the
/// view factor `F = h R² / D³`, `D` the distance to the centre, so
/// `S = 1 - F` (the tessellated sphere is slightly smaller). Under a huge
/// overhead sheet of alpha 0.5 every sky ray is halved: `S = 0.5`.
#[test]
fn sky_under_sphere_and_sheet() {
    let (r, h) = (1.0f32, 2.0f32);
    let sc = scene(
        r#"(
        camera: (position: (0, 9, 0), target: (0, 0, 0), up: (0, 0, -1), fov: 50),
        objects: [
            (shape: Box(size: (40, 1, 40)), transform: (translation: (0, -0.5, 0))),
            (shape: Sphere(radius: 1), transform: (translation: (0, 2, 0))),
        ],
    )"#,
    );
    let st = Settings {
        target_rel_error: 0.002,
        ..settings(16, 12, Terms::SKY)
    };
    let img = voxlight_reference::render_sky_visibility(&sc, &st, None).unwrap();
    let centre = Vec3::new(0.0, h, 0.0);
    let (mut worst, mut n, mut min_s) = (0.0f32, 0, 1.0f32);
    for y in 0..st.height {
        for x in 0..st.width {
            let (p, d, _) = floor_point(&sc, &img, x, y).unwrap();
            // Skip floor points hidden behind the sphere from the camera.
            let (o, _) = camera_ray(
                &sc.camera,
                st.width,
                st.height,
                x as f32 + 0.5,
                y as f32 + 0.5,
            );
            let oc = o - centre;
            let b = oc.dot(d);
            if b * b - (oc.length_squared() - r * r) > 0.0 {
                continue;
            }
            let dist = (centre - p).length();
            let expect = 1.0 - h * r * r / dist.powi(3);
            let got = img.pixel(x, y).unwrap()[0];
            worst = worst.max(((got - expect) / expect).abs());
            min_s = min_s.min(expect);
            n += 1;
        }
    }
    println!("floor under a sphere: {n} pixels (exact S down to {min_s:.3}), worst relative error {worst:.2e}");
    assert!(n > 100);
    assert!(worst < 0.01);

    let sheet = scene(
        r#"(
        camera: (position: (0, 2, 0), target: (0, 0, 0), up: (0, 0, -1), fov: 50),
        objects: [
            (shape: Box(size: (40, 1, 40)), transform: (translation: (0, -0.5, 0))),
            (shape: Quad(size: (100000, 100000)), material: (alpha: 0.5),
             transform: (translation: (0, 3, 0), rotation: (90, 0, 0))),
        ],
    )"#,
    );
    // Seen from below the sheet, looking away from it: the camera sees only the floor.
    let img = voxlight_reference::render_sky_visibility(&sheet, &settings(8, 6, Terms::SKY), None)
        .unwrap();
    let worst = img
        .pixels
        .iter()
        .fold(0.0f32, |m, p| m.max((p[0] - 0.5).abs()));
    println!("under an alpha-0.5 sheet: max |S - 0.5| = {worst:.2e}");
    assert!(worst < 1e-3, "{worst}");
}

/// (h) Transparency: a camera ray composites every surface it meets, nearest
/// first, each with weight `alpha * (product of 1 - alpha in front)`. A
/// quad (one surface) of alpha 0.5 in front of a thin box (two surfaces) of
/// alpha 0.25 in front of an opaque wall, all emissive only: through both
/// panes a pixel is `0.5 R + 0.5 (0.25 G + 0.75 (0.25 G + 0.75 B))`, through
/// the box alone `0.25 G + 0.75 (0.25 G + 0.75 B)`, through the quad alone
/// `0.5 R + 0.5 B`. The near pane is listed first, so scene order is not
/// draw order. Measured: error 0.
#[test]
fn transparent_surfaces_composite_front_to_back() {
    let sc = scene(
        r#"(
        camera: (position: (0, 0, 10), target: (0, 0, 0), fov: 40),
        sky: (intensity: 0),
        objects: [
            (shape: Quad(size: (4, 4)), transform: (translation: (-1, 0, 2)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (1, 0, 0), alpha: 0.5)),
            (shape: Box(size: (4, 4, 0.2)), transform: (translation: (1, 0, 1)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (0, 1, 0), alpha: 0.25)),
            (shape: Box(size: (40, 40, 1)), transform: (translation: (0, 0, -0.5)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (0, 0, 1))),
        ],
    )"#,
    );
    let st = settings(32, 18, Terms::ALL);
    let img = render(&sc, &st, None).unwrap();
    let (r, g, b) = (Vec3::X, Vec3::Y, Vec3::Z);
    let behind_box = g * 0.25 + (g * 0.25 + b * 0.75) * 0.75;
    let (mut counts, mut worst) = ([0usize; 4], 0.0f32);
    for (x, y, o, d) in pixel_rays(&sc, &st) {
        // where the ray meets each pane's plane, with a margin at the edges
        let at = |z: f32| o + d * ((z - o.z) / d.z);
        let inside = |p: Vec3, cx: f32, m: f32| (p.x - cx).abs() < 2.0 - m && p.y.abs() < 2.0 - m;
        let (q, bf, bb) = (at(2.0), at(1.1), at(0.9));
        let on_quad = inside(q, -1.0, 0.1);
        let on_box = inside(bf, 1.0, 0.1) && inside(bb, 1.0, 0.1);
        let off_quad = !inside(q, -1.0, -0.1);
        let off_box = !inside(bf, 1.0, -0.1) && !inside(bb, 1.0, -0.1);
        let (kind, expect) = match (on_quad, on_box, off_quad, off_box) {
            (true, true, _, _) => (0, r * 0.5 + behind_box * 0.5),
            (true, _, _, true) => (1, r * 0.5 + b * 0.5),
            (_, true, true, _) => (2, behind_box),
            (_, _, true, true) => (3, b),
            _ => continue,
        };
        let got = Vec3::from(img.pixel(x, y).unwrap());
        worst = worst.max((got - expect).abs().max_element());
        counts[kind] += 1;
    }
    println!(
        "transparent panes: {counts:?} pixels (both, quad, box, wall), worst error {worst:.2e}"
    );
    assert!(
        counts.iter().all(|&n| n > 0),
        "every case must be seen: {counts:?}"
    );
    assert!(worst < 1e-5, "compositing off by {worst:e}");
}

/// (h, thin) A pane thinner than the camera ray's surface tolerance (the offset
/// `2e-4 (1 + |p|)`, 2.2e-3 at 10 units from the origin) still has two sides, as
/// it has for the shadow and sky rays: a box 0.002 thick of alpha 0.5, emissive
/// green, at z = 10 before an emissive blue wall gives `0.5 G + 0.25 G + 0.25 B`
/// (its far side merged into the near one gave `0.5 G + 0.5 B`).
#[test]
fn a_pane_thinner_than_the_surface_tolerance_has_two_sides() {
    let sc = scene(
        r#"(
        camera: (position: (0, 0, 30), target: (0, 0, 0), fov: 20),
        sky: (intensity: 0),
        objects: [
            (shape: Box(size: (4, 4, 0.002)), transform: (translation: (0, 0, 10)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (0, 1, 0), alpha: 0.5)),
            (shape: Box(size: (40, 40, 1)), transform: (translation: (0, 0, -0.5)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (0, 0, 1))),
        ],
    )"#,
    );
    let st = settings(16, 16, Terms::ALL);
    let img = render(&sc, &st, None).unwrap();
    let expect = Vec3::Y * 0.75 + Vec3::Z * 0.25;
    let (mut n, mut worst) = (0usize, 0.0f32);
    for (x, y, o, d) in pixel_rays(&sc, &st) {
        let p = o + d * ((10.0 - o.z) / d.z);
        if p.x.abs() < 1.8 && p.y.abs() < 1.8 {
            let got = Vec3::from(img.pixel(x, y).unwrap());
            worst = worst.max((got - expect).abs().max_element());
            n += 1;
        }
    }
    println!("thin pane: {n} pixels, worst error {worst:.2e}");
    assert!(n > 20, "{n} pixels on the pane");
    assert!(worst < 1e-5, "compositing off by {worst:e}");
}

/// (h') Fog behind a transparent surface: under a sun from straight above,
/// whose shadow rays run parallel to a pane of alpha 0.4 (so nothing shadows
/// the fog), the scattered light in front of the pane counts whole and the
/// light behind it, up to the opaque wall, by `1 - alpha`; the pane's and the
/// wall's emission are dimmed by the fog to each and weighted 0.4 and 0.6:
/// `c / 4π ((1 - e^-σt_p) + 0.6 (e^-σt_p - e^-σt_w)) + 0.4 E_p e^-σt_p +
/// 0.6 E_w e^-σt_w`. The wall covers only the left half, so on the right
/// the fog behind the pane runs to infinity: `c / 4π ((1 - e^-σt_p) + 0.6
/// e^-σt_p) + 0.4 E_p e^-σt_p`. A constant integrand makes every fog sample
/// exact. Measured: 8e-8 relative.
#[test]
fn fog_behind_a_transparent_surface_is_dimmed_by_it() {
    let sc = scene(
        r#"(
        camera: (position: (0, 0, 10), target: (0, 0, 0), fov: 30),
        sky: (intensity: 0),
        sun: (direction: (0, -1, 0), colour: (1, 1, 1), intensity: 2),
        fog_density: 0.15,
        objects: [
            (shape: Quad(size: (3, 3)), transform: (translation: (0, 0, 4)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (0.5, 0.2, 0), alpha: 0.4)),
            (shape: Box(size: (30, 60, 1)), transform: (translation: (-15, 0, -0.5)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (0, 0.1, 0.3))),
        ],
    )"#,
    );
    let sigma = sc.fog_density;
    let st = settings(16, 12, Terms::ALL);
    let img = render(&sc, &st, None).unwrap();
    let scatter = Vec3::splat(2.0) / (4.0 * std::f32::consts::PI);
    let (ep, ew) = (Vec3::new(0.5, 0.2, 0.0), Vec3::new(0.0, 0.1, 0.3));
    let (mut worst, mut n) = (0.0f32, [0usize; 2]);
    for (x, y, o, d) in pixel_rays(&sc, &st) {
        let (tp, tw) = ((4.0 - o.z) / d.z, -o.z / d.z);
        let (p, w) = (o + d * tp, o + d * tw);
        if p.x.abs() > 1.4 || p.y.abs() > 1.4 || w.x.abs() < 0.1 {
            continue;
        }
        let fp = (-sigma * tp).exp();
        // behind the pane: the wall (left), or nothing (right)
        let fw = if w.x < 0.0 { (-sigma * tw).exp() } else { 0.0 };
        let expect = scatter * ((1.0 - fp) + 0.6 * (fp - fw)) + ep * (0.4 * fp) + ew * (0.6 * fw);
        let got = Vec3::from(img.pixel(x, y).unwrap());
        worst = worst.max(((got - expect) / expect.max_element()).abs().max_element());
        n[usize::from(w.x > 0.0)] += 1;
    }
    println!(
        "fog behind a pane: {n:?} pixels (the wall behind, nothing behind), worst relative error {worst:.2e}"
    );
    assert!(
        n.iter().all(|&k| k > 10),
        "too few pixels behind the pane: {n:?}"
    );
    assert!(worst < 1e-4, "off by {worst:e}");
}

/// (h'') A transparent block standing on an opaque floor: its bottom face and
/// the floor's top are one plane. Seen from above through the block (top face
/// alpha 0.5, emissive red, no diffuse), the floor under it must be the lit
/// floor top, not the floor's shadowed underside: the pixel is
/// `0.5 R + 0.25 R + 0.25 D` if the ray meets the block's bottom before the
/// floor, or `0.5 R + 0.5 D` if it meets the floor first (the two orders of
/// coincident surfaces), with `D = c f² cos · 0.5` the floor's direct light
/// through the block's top face. Measured: 6e-8. (Skipping every surface
/// within the secondary-ray offset of the last one, which shades the floor's
/// shadowed underside instead, failed it by 9.4e-2.)
#[test]
fn a_transparent_block_on_a_floor_shows_the_lit_floor() {
    let sc = scene(
        r#"(
        camera: (position: (0, 10, 0.001), target: (0, 0, 0), fov: 12),
        sky: (intensity: 0),
        lights: [(position: (0, 6, 0), colour: (1, 1, 1), intensity: 3, radius: 12)],
        objects: [
            (shape: Box(size: (20, 1, 20)), transform: (translation: (0, -0.5, 0)),
             material: (albedo: (1, 1, 1), specular: 0)),
            (shape: Box(size: (2, 2, 2)), transform: (translation: (0, 1, 0)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (1, 0, 0), alpha: 0.5)),
        ],
    )"#,
    );
    let st = settings(12, 12, Terms::ALL);
    let img = render(&sc, &st, None).unwrap();
    let light = sc.lights[0].clone();
    let lp = Vec3::from(light.position);
    let (mut n, mut worst) = (0, 0.0f32);
    for y in 0..st.height {
        for x in 0..st.width {
            let Some((p, _, _)) = floor_point(&sc, &img, x, y) else {
                continue;
            };
            if p.x.abs() > 0.9 || p.z.abs() > 0.9 {
                continue;
            }
            let to = lp - p;
            let dist = to.length();
            let f = light.falloff(dist);
            let lit = light.intensity * f * f * (to.y / dist) * 0.5;
            let a = Vec3::new(0.75, 0.0, 0.0) + Vec3::splat(0.25 * lit);
            let b = Vec3::new(0.5, 0.0, 0.0) + Vec3::splat(0.5 * lit);
            let got = Vec3::from(img.pixel(x, y).unwrap());
            let e = (got - a)
                .abs()
                .max_element()
                .min((got - b).abs().max_element());
            worst = worst.max(e);
            n += 1;
        }
    }
    println!("transparent block on a floor: {n} pixels, worst error {worst:.2e} (lit floor {:.3} under it)", {
        let d = 6.0f32;
        let f = light.falloff(d);
        light.intensity * f * f * 0.5
    });
    assert!(n >= 16, "too few pixels under the block: {n}");
    assert!(worst < 1e-4, "off by {worst:e}");
}

/// (p) Particles over a plane under one point light: a particle's centre pixel is
/// `base (1 - alpha) + alpha albedo c f²` (lit as a surface turned to the light), a
/// pixel past its disk keeps its colour, a particle under the floor changes nothing,
/// and one in a closed box's shadow gets only the sky (none here).
#[test]
fn particles_over_a_plane() {
    use voxlight_reference::{composite_particles, Particle};
    let sc = scene(
        r#"(
        camera: (position: (0, 8, 0), target: (0, 0, 0), up: (0, 0, -1), fov: 60),
        sky: (intensity: 0),
        lights: [(position: (0, 3, 0), colour: (1, 0.5, 0.25), intensity: 2, radius: 6)],
        objects: [
            (shape: Box(size: (40, 1, 40)), transform: (translation: (0, -0.5, 0)),
             material: (albedo: (0.5, 0.5, 0.5), specular: 0)),
            (shape: Box(size: (0.5, 0.5, 0.5)), transform: (translation: (1, 3.6, 0))),
        ],
    )"#,
    );
    let st = settings(33, 33, Terms::DIRECT);
    let base = render(&sc, &st, None).unwrap();
    let particle = |p: [f32; 3], alpha| Particle {
        position: p,
        radius: 0.5,
        albedo: [0.8, 0.8, 0.8],
        alpha,
        motion: [0.0; 3],
    };
    // one lit; one on the line from the light through the box's centre, beyond it
    let lit = particle([-1.5, 1.0, 1.0], 0.6);
    let shaded = particle([2.0, 4.2, 0.0], 1.0);
    let buried = particle([1.5, -0.8, -1.5], 1.0);
    let out = composite_particles(&sc, &st, &base, &[lit, shaded, buried], None).unwrap();
    let centre_pixel = |p: [f32; 3]| {
        // the camera looks down -y with up -z: x to the right, z down the image
        let (o, _) = (Vec3::from(sc.camera.position), ());
        let ndc = |v: f32, depth: f32| v / (depth * (30.0f32).to_radians().tan());
        let depth = o.y - p[1];
        let px = ((ndc(p[0], depth) * 0.5 + 0.5) * 33.0) as u32;
        let py = ((ndc(p[2], depth) * 0.5 + 0.5) * 33.0) as u32;
        (py * 33 + px) as usize
    };
    let light = Vec3::new(1.0, 0.5, 0.25) * 2.0;
    let f = 1.0 - Vec3::from(lit.position).distance(Vec3::new(0.0, 3.0, 0.0)) / 6.0;
    let i = centre_pixel(lit.position);
    let b = Vec3::from(base.pixels[i]);
    let got = Vec3::from(out.pixels[i]);
    // the pixel centre is within a few hundredths of a radius of the disk's centre
    let want = b * (1.0 - 0.6) + Vec3::splat(0.8 * 0.6) * light * (f * f);
    let rel = ((got - want) / want).abs().max_element();
    println!("particle over a plane: {got} against {want} (relative {rel:.2e})");
    assert!(rel < 0.02, "{got} vs {want}");
    let i = centre_pixel(shaded.position);
    assert!(
        Vec3::from(out.pixels[i]).max_element() < 1e-4,
        "the shadowed particle is lit: {:?}",
        out.pixels[i]
    );
    // away from the particles, and over the buried one, nothing changed
    let buried_px = centre_pixel(buried.position);
    assert_eq!(out.pixels[buried_px], base.pixels[buried_px]);
    assert_eq!(out.pixels[0], base.pixels[0]);
    let changed = out
        .pixels
        .iter()
        .zip(&base.pixels)
        .filter(|(a, b)| a != b)
        .count();
    assert!(changed > 10 && changed < 200, "{changed} pixels changed");
    // a bad particle is named
    let e = composite_particles(
        &sc,
        &st,
        &base,
        &[
            lit,
            Particle {
                radius: -1.0,
                ..lit
            },
        ],
        None,
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("particles[1].radius: "), "{e}");
    let e = composite_particles(
        &sc,
        &st,
        &base,
        &[Particle {
            motion: [0.0, f32::NAN, 0.0],
            ..lit
        }],
        None,
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("particles[0].motion: "), "{e}");
}

/// (p) A moving black particle, seen from above against a lit floor, is smeared over its
/// sweep: a pixel's change is the particle's opacity averaged over the exposure. Under
/// the centre of a disk of radius 0.5 swept 2 units, that is the mean of `1 - r^2`
/// over the sweep, `(2/3 * 2 * 0.5) / 2 = 1/3` of its opacity; past the still disk's
/// rim, within the sweep, the pixel still changes, and past the sweep it does not.
#[test]
fn a_moving_particle_is_averaged_over_its_sweep() {
    use voxlight_reference::{composite_particles, Particle};
    let sc = scene(
        r#"(
        camera: (position: (0, 8, 0), target: (0, 0, 0), up: (0, 0, -1), fov: 60),
        sky: (intensity: 0),
        lights: [(position: (0, 6, 0), colour: (1, 1, 1), intensity: 2, radius: 30)],
        objects: [
            (shape: Box(size: (40, 1, 40)), transform: (translation: (0, -0.5, 0)),
             material: (albedo: (0.5, 0.5, 0.5), specular: 0)),
        ],
    )"#,
    );
    let st = settings(65, 65, Terms::DIRECT);
    let base = render(&sc, &st, None).unwrap();
    let p = Particle {
        position: [0.0, 1.0, 0.0],
        radius: 0.5,
        albedo: [0.0; 3],
        alpha: 0.6,
        motion: [2.0, 0.0, 0.0],
    };
    let out = composite_particles(&sc, &st, &base, &[p], None).unwrap();
    let still = composite_particles(
        &sc,
        &st,
        &base,
        &[Particle {
            motion: [0.0; 3],
            ..p
        }],
        None,
    )
    .unwrap();
    // the pixel whose ray passes through world x at the particle's depth (7 below
    // the eye), on the row through its centre
    let pixel = |x: f32| {
        let ndc = x / (7.0 * 30.0f32.to_radians().tan());
        let px = ((ndc * 0.5 + 0.5) * 65.0) as u32;
        (32 * 65 + px) as usize
    };
    // the fraction of the particle's opacity a pixel shows: a black particle leaves
    // base (1 - a)
    let shown = |img: &voxlight_reference::Image, i: usize| {
        let (b, got) = (base.pixels[i][1], img.pixels[i][1]);
        assert!(b > 0.01, "a lit floor: {b}");
        (1.0 - got / b) / 0.6
    };
    let centre = shown(&out, pixel(0.0));
    let still_centre = shown(&still, pixel(0.0));
    println!(
        "moving particle: {centre:.4} of its opacity under its centre (1/3 wanted), {still_centre:.4} still (1)"
    );
    assert!((still_centre - 1.0).abs() < 0.01, "{still_centre}");
    assert!((centre - 1.0 / 3.0).abs() < 0.01, "{centre}");
    // 0.8 from the centre: past the still rim, inside the sweep (1.5); 1.8: past it
    let (inside, outside) = (pixel(0.8), pixel(1.8));
    assert_eq!(still.pixels[inside], base.pixels[inside]);
    assert!(shown(&out, inside) > 0.1, "{}", shown(&out, inside));
    assert_eq!(out.pixels[outside], base.pixels[outside]);
}

/// How a red/green render `img` of `sc` with `st` follows `red`, the exposure's
/// fraction of red along a sub-pixel ray at mid-exposure (`origin, direction`),
/// averaged over each pixel's `MOTION_GRID^2` sub-pixels: (worst pixel's error, mean
/// error and bias over the pixels partly red, pixels partly red). Red and green must
/// sum to 1 in every pixel.
fn exposure_errors(
    sc: &Scene,
    st: &Settings,
    img: &Image,
    red: impl Fn(Vec3, Vec3) -> f32,
) -> (f32, f32, f32, usize) {
    let n = voxlight_reference::MOTION_GRID;
    let (mut worst, mut sum, mut bias, mut ramp) = (0.0f32, 0.0f32, 0.0f32, 0usize);
    for y in 0..st.height {
        for x in 0..st.width {
            let mut want = 0.0f32;
            for i in 0..n {
                for j in 0..n {
                    let (o, d) = camera_ray(
                        &sc.camera,
                        st.width * n,
                        st.height * n,
                        (x * n + i) as f32 + 0.5,
                        (y * n + j) as f32 + 0.5,
                    );
                    want += red(o, d) / (n * n) as f32;
                }
            }
            let got = img.pixel(x, y).unwrap();
            assert!((got[0] + got[1] - 1.0).abs() < 1e-4, "{got:?}");
            let err = (got[0] - want).abs();
            worst = worst.max(err);
            if want > 0.0 && want < 1.0 {
                ramp += 1;
                sum += err;
                bias += got[0] - want;
            }
        }
    }
    (worst, sum / ramp as f32, bias / ramp as f32, ramp)
}

/// (m) A moving camera: each pixel is the mean over the exposure of the camera moved
/// by `velocity * t`, `t` in `[-shutter / 2, shutter / 2]`. The camera slides along x
/// at 30 units/s for 0.2 s in front of a wall lit by its own emission, red for x < 0
/// and green for x > 0: the pixel whose ray meets the wall at `x` (at mid-exposure)
/// sees red for `clamp(0.5 - x / 6, 0, 1)` of the exposure, averaged over the
/// pixel's 4 x 4 sub-pixels, each taking one of 16 instants (so a pixel is off by
/// about a 16th at most: its sub-pixels' own offsets blur the strata). Over the
/// ramp the errors average out (no bias), and red and green sum to 1.
/// Measured: worst pixel 0.078 off, mean 0.0275, bias 0.0025, over 14 pixels a row.
#[test]
fn a_moving_camera_averages_the_exposure() {
    let sc = scene(
        r#"(
        camera: (position: (0, 0, 10), target: (0, 0, 0), fov: 40,
                 velocity: (30, 0, 0), shutter: 0.2),
        sky: (intensity: 0),
        objects: [
            (shape: Box(size: (12, 20, 1)), transform: (translation: (-6, 0, -0.5)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (1, 0, 0))),
            (shape: Box(size: (12, 20, 1)), transform: (translation: (6, 0, -0.5)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (0, 1, 0))),
        ],
    )"#,
    );
    let st = settings(32, 16, Terms::ALL);
    let img = render(&sc, &st, None).unwrap();
    // the wall point of each sub-pixel's ray at mid-exposure
    let (worst, mean, bias, ramp) = exposure_errors(&sc, &st, &img, |o, d| {
        let wx = o.x + d.x * (-o.z / d.z);
        (0.5 - wx / 6.0).clamp(0.0, 1.0)
    });
    println!(
        "moving camera: worst pixel {worst:.3} off, mean {mean:.4}, bias {bias:.4}, over {} ramp pixels a row",
        ramp as u32 / st.height
    );
    assert!(
        ramp as u32 / st.height >= 10,
        "the smear spans {ramp} pixels"
    );
    assert!(worst < 0.12, "{worst}");
    assert!(mean < 0.04, "{mean}");
    assert!(bias.abs() < 0.01, "{bias}");
}

/// (m, objects) A moving object: each pixel is the mean over the exposure of the
/// scene with the object moved by `velocity * t`. A thin red block, lit by its own
/// emission, slides along x at 20 units/s for 0.2 s (4 units, twice its width) before
/// a green wall, the camera still: the pixel whose ray meets the block's plane at `x`
/// sees red while `|x - 20 t| < 1`, for `clamp(...)` of the exposure, averaged over its
/// 4 x 4 sub-pixels, each taking the middle of one of 16 parts of the exposure. Red
/// and green sum to 1. Measured: worst pixel 0.110 off, mean 0.0301, bias 0.0046.
#[test]
fn a_moving_object_averages_the_exposure() {
    let sc = scene(
        r#"(
        camera: (position: (0, 0, 10), target: (0, 0, 0), fov: 40, shutter: 0.2),
        sky: (intensity: 0),
        objects: [
            (shape: Box(size: (2, 20, 0.1)), transform: (translation: (0, 0, 1)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (1, 0, 0)),
             velocity: (20, 0, 0)),
            (shape: Box(size: (40, 40, 1)), transform: (translation: (0, 0, -0.5)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (0, 1, 0))),
        ],
    )"#,
    );
    let st = settings(32, 16, Terms::ALL);
    let img = render(&sc, &st, None).unwrap();
    // the fraction of t in [-0.1, 0.1] with |x - 20 t| < 1, x on the block's front face
    let covered = |x: f32| {
        let (lo, hi) = (((x - 1.0) / 20.0).max(-0.1), ((x + 1.0) / 20.0).min(0.1));
        ((hi - lo) / 0.2).clamp(0.0, 1.0)
    };
    let (worst, mean, bias, ramp) = exposure_errors(&sc, &st, &img, |o, d| {
        covered(o.x + d.x * ((1.05 - o.z) / d.z))
    });
    println!(
        "moving object: worst pixel {worst:.3} off, mean {mean:.4}, bias {bias:.4}, over {ramp} pixels"
    );
    assert!(
        ramp as u32 / st.height >= 10,
        "the smear spans {ramp} pixels"
    );
    assert!(worst < 0.15, "{worst}");
    assert!(mean < 0.05, "{mean}");
    assert!(bias.abs() < 0.015, "{bias}");
}

/// (m, together) The camera and an object moving at the same velocity: the object
/// stands still on screen, sharp, while the wall behind it (uniform, so unchanged)
/// slides. The block's pixels are red throughout the exposure and only its edge
/// pixels are partly red (measured: 32, two a row). A sign error between the camera's
/// motion and the object's would smear the block over twice its motion.
#[test]
fn an_object_moving_with_the_camera_stays_sharp() {
    let ron = |v: &str| {
        format!(
            r#"(
        camera: (position: (0, 0, 10), target: (0, 0, 0), fov: 40, velocity: {v}, shutter: 0.2),
        sky: (intensity: 0),
        objects: [
            (shape: Box(size: (2, 20, 0.1)), transform: (translation: (0, 0, 1)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (1, 0, 0)),
             velocity: {v}),
            (shape: Box(size: (60, 40, 1)), transform: (translation: (0, 0, -0.5)),
             material: (albedo: (0, 0, 0), specular: 0, emissive: (0, 1, 0))),
        ],
    )"#
        )
    };
    let st = settings(32, 16, Terms::ALL);
    let partial = |img: &Image| {
        (0..st.height)
            .flat_map(|y| (0..st.width).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let r = img.pixel(x, y).unwrap()[0];
                r > 0.02 && r < 0.98
            })
            .count()
    };
    let moving = render(&scene(&ron("(20, 0, 0)")), &st, None).unwrap();
    let still = render(&scene(&ron("(0, 0, 0)")), &st, None).unwrap();
    let (pm, ps) = (partial(&moving), partial(&still));
    println!("moving together: {pm} partly red pixels, {ps} with nothing moving");
    // the block's two edges, about a pixel each a row (the still render, one ray a
    // pixel, has none); a block smeared by twice its motion would have about 35 a row
    assert!(pm <= 3 * st.height as usize, "{pm} partly red pixels");
    let centre = moving.pixel(st.width / 2, st.height / 2).unwrap();
    assert!(centre[0] > 0.999, "{centre:?}");
}
