//! GPU tests of the gloop node: with no water an exact copy; one particle's splat
//! against its closed form (the sphere's normal and the weight `(1 - r^2)^2` at each
//! layer pixel's ray through the splat's plane); and a blob of particles' coverage
//! and normals against the ground truth the splat approximates, the iso-surface of the
//! same kernels summed in 3D (`gloop_field`), ray-marched on the CPU.

mod common;

use glam::Vec3;
use voxlight_graph::Gpu;
use voxlight_lightvol::{
    gloop_basis, gloop_field, gloop_kernel, GloopNode, GloopParams, Sprite, GLOOP_COLOUR,
    GLOOP_SURFACE, HDR, HDR_GLOOP,
};
use voxlight_scene::Scene;

const W: u32 = 160;
const H: u32 = 90;

/// The wall of [`common::boxes_before_wall`] alone, 13 units from the camera.
fn scene() -> Scene {
    let mut s = common::boxes_before_wall();
    s.objects.truncate(1);
    s
}

fn sprite(p: [f32; 3], radius: f32) -> Sprite {
    Sprite {
        position: p,
        radius,
        albedo: [0.2, 0.4, 0.9],
        alpha: 1.0,
        ..Default::default()
    }
}

struct Run {
    hdr: Vec<[f32; 4]>,
    surface: Vec<[f32; 4]>,
    colour: Vec<[f32; 4]>,
    out: Vec<[f32; 4]>,
}

fn run(gpu: &Gpu, s: &Scene, sprites: Vec<Sprite>) -> Run {
    let node = GloopNode::reading(s, HDR)
        .with_sprites(sprites)
        .unwrap_or_else(|e| panic!("{e}"));
    let outputs = [
        HDR_GLOOP.name(),
        HDR.name(),
        GLOOP_SURFACE.name(),
        GLOOP_COLOUR.name(),
    ];
    let cg = common::run_post(gpu, s, [W, H], node, &[], &outputs);
    Run {
        hdr: common::read_rgba(gpu, &cg, HDR),
        surface: common::read_rgba(gpu, &cg, GLOOP_SURFACE),
        colour: common::read_rgba(gpu, &cg, GLOOP_COLOUR),
        out: common::read_rgba(gpu, &cg, HDR_GLOOP),
    }
}

/// The layer's pixels (half the frame's size) and each one's eye ray.
fn layer_rays(s: &Scene) -> Vec<(Vec3, Vec3)> {
    let (lw, lh) = (W / 2, H / 2);
    (0..lw * lh)
        .map(|i| {
            let (x, y) = ((i % lw) as f32, (i / lw) as f32);
            common::eye_ray_at(s, [W, H], [(x + 0.5) * 2.0, (y + 0.5) * 2.0])
        })
        .collect()
}

#[test]
fn no_water_copies() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let r = run(&gpu, &scene(), Vec::new());
    assert_eq!(r.out, r.hdr, "no water: a copy");
}

/// One particle 8 units from the camera: at each layer pixel whose ray crosses the
/// splat's plane well inside the disk, the summed weight is `(1 - r^2)^2`, the
/// blended normal the sphere's, the albedo the particle's and the mean distance the
/// sphere's front's; outside the disk nothing; the composite is finite, and far from
/// the splat the frame is left as it was.
#[test]
fn one_splat_matches_its_closed_form() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let (c, radius) = (Vec3::new(0.3, -0.2, 2.0), 0.6);
    let r = run(&gpu, &s, vec![sprite(c.to_array(), radius)]);
    let rs = radius * GloopParams::default().radius_scale;
    let eye = Vec3::from(s.camera.position);
    let (right, up) = gloop_basis(c, eye);
    let f = right.cross(up);
    let (mut inside, mut worst_w, mut worst_n, mut worst_d) = (0, 0.0f32, 0.0f32, 0.0f32);
    // the splat's distances are stored over the farthest splat's reach
    let far = (c - eye).length() + rs;
    for (i, (o, d)) in layer_rays(&s).into_iter().enumerate() {
        // the ray through the splat's plane
        let t = (c - o).dot(f) / d.dot(f);
        let q = o + d * t - c;
        let (x, y) = (q.dot(right) / rs, q.dot(up) / rs);
        let r2 = x * x + y * y;
        let got = r.surface[i];
        if r2 < 0.9 {
            let want = gloop_kernel(r2);
            let n = (right * x + up * y + f * (1.0 - r2).sqrt()).normalize();
            let gn = Vec3::new(got[0], got[1], got[2]).normalize();
            worst_w = worst_w.max((got[3] - want).abs());
            worst_n = worst_n.max(gn.angle_between(n));
            let col = r.colour[i];
            let dist = (c + n * rs - eye).length();
            worst_d = worst_d.max((col[3] * far / got[3] - dist).abs() / dist);
            for k in 0..3 {
                let albedo = [0.2, 0.4, 0.9][k];
                assert!((col[k] / got[3] - albedo).abs() < 4e-3, "albedo {:?}", col);
            }
            inside += 1;
        } else if r2 > 1.1 {
            assert_eq!(got, [0.0; 4], "layer pixel {i} outside the disk");
        }
    }
    println!(
        "gloop, one splat: {inside} layer pixels inside; weight within {worst_w:.1e}, normal within {worst_n:.1e} rad, distance within {worst_d:.1e} (relative)"
    );
    assert!(worst_d <= 2e-3, "distance off by {worst_d} (relative)");
    assert!(
        r.out.iter().all(|p| p.iter().all(|v| v.is_finite())),
        "a pixel is not finite"
    );
    assert!(inside > 50, "{inside} pixels inside the splat");
    assert!(worst_w <= 2e-3, "weight off by {worst_w}");
    assert!(worst_n <= 5e-3, "normal off by {worst_n} rad");
    // the frame's corners are far from the splat: as they were
    for i in [0, (W - 1) as usize, (W * H - 1) as usize] {
        assert_eq!(r.out[i], r.hdr[i]);
    }
    // the middle is covered: the water's colour, not the wall's
    let m = ((H / 2) * W + W / 2) as usize;
    assert_ne!(r.out[m], r.hdr[m]);
}

/// A particle half behind the wall (its centre 1 unit behind the wall's face):
/// its sphere's front shows where it lies in front of the face, `sqrt(1 - r^2) >
/// 1 / rs`, and its splat is dropped where the sphere lies behind.
#[test]
fn the_splat_is_dropped_behind_the_opaque_surface() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    // the wall's face toward the camera
    let face = -2.9f32;
    let (c, radius) = (Vec3::new(0.3, -0.2, face - 1.0), 1.0);
    let r = run(&gpu, &s, vec![sprite(c.to_array(), radius)]);
    let rs = radius * GloopParams::default().radius_scale;
    let eye = Vec3::from(s.camera.position);
    let (right, up) = gloop_basis(c, eye);
    let f = right.cross(up);
    let (mut shown, mut hidden) = (0, 0);
    for (i, (o, d)) in layer_rays(&s).into_iter().enumerate() {
        let t = (c - o).dot(f) / d.dot(f);
        let q = o + d * t - c;
        let (x, y) = (q.dot(right) / rs, q.dot(up) / rs);
        let r2 = x * x + y * y;
        if r2 >= 0.98 {
            continue;
        }
        let p = c + (right * x + up * y + f * (1.0 - r2).sqrt()) * rs;
        let w = r.surface[i][3];
        if p.z > face + 0.03 {
            assert!(
                w > 0.0,
                "layer pixel {i}: the sphere's front at z {} shows",
                p.z
            );
            shown += 1;
        } else if p.z < face - 0.03 {
            assert_eq!(
                w, 0.0,
                "layer pixel {i}: the sphere's front at z {} is hidden",
                p.z
            );
            hidden += 1;
        }
    }
    println!("gloop behind a wall: {shown} layer pixels shown, {hidden} dropped");
    assert!(shown > 20 && hidden > 20, "{shown} shown, {hidden} dropped");
}

/// A blob of about 1400 particles (a jittered lattice in a ball 3 units across, 8
/// units from the camera): the layer's coverage (summed weight at least the threshold)
/// against the iso-surface of the 3D field at the same threshold, ray-marched per
/// layer pixel, and the blended normals against the field's gradient where both
/// cover. The screen-space sum adds the kernels of particles one behind another,
/// which the 3D field does not, so the splat covers more than the iso-surface.
#[test]
fn a_blobs_coverage_follows_the_iso_surface() {
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let s = scene();
    let hash = |i: u32, k: u32| {
        let h =
            (i.wrapping_mul(0x9E37_79B9) ^ k.wrapping_mul(0x85EB_CA6B)).wrapping_mul(0xC2B2_AE35);
        (h >> 8) as f32 / 16_777_216.0 - 0.5
    };
    let (centre, radius, spacing) = (Vec3::new(0.0, 0.0, 2.0), 0.15, 0.2);
    let mut sprites = Vec::new();
    let n = 15i32;
    for (i, (a, b, c)) in (0..n)
        .flat_map(|a| (0..n).flat_map(move |b| (0..n).map(move |c| (a, b, c))))
        .enumerate()
    {
        let j = Vec3::new(hash(i as u32, 0), hash(i as u32, 1), hash(i as u32, 2)) * spacing * 0.5;
        let p = Vec3::new(a as f32, b as f32, c as f32) - Vec3::splat((n - 1) as f32 / 2.0);
        let p = p * spacing + j;
        if p.length() <= 1.5 {
            sprites.push(sprite((centre + p).to_array(), radius));
        }
    }
    let params = GloopParams::default();
    let r = run(&gpu, &s, sprites.clone());
    let rs = radius * params.radius_scale;
    let (mut both, mut either, mut splat_only, mut field_only) = (0, 0, 0, 0);
    let mut angles = Vec::new();
    for (i, (o, d)) in layer_rays(&s).into_iter().enumerate() {
        let t0 = (centre - o).dot(d) - 1.8;
        // the particles whose kernels the ray passes through
        let near: Vec<Sprite> = sprites
            .iter()
            .filter(|p| {
                let q = Vec3::from(p.position) - o;
                (q - d * q.dot(d)).length() < rs
            })
            .copied()
            .collect();
        // march the ray through the blob's ball in steps of a tenth of a kernel
        let mut hit = None;
        let mut t = t0;
        while t < t0 + 3.6 && !near.is_empty() {
            let p = o + d * t;
            if gloop_field(&near, params.radius_scale, p) >= params.threshold {
                hit = Some(p);
                break;
            }
            t += rs * 0.1;
        }
        let splat = r.surface[i][3] >= params.threshold;
        match (splat, hit) {
            (true, Some(p)) => {
                both += 1;
                // the field's normal: minus its gradient
                let e = rs * 0.05;
                let g = |v: Vec3| gloop_field(&sprites, params.radius_scale, p + v);
                let grad = Vec3::new(
                    g(Vec3::X * e) - g(-Vec3::X * e),
                    g(Vec3::Y * e) - g(-Vec3::Y * e),
                    g(Vec3::Z * e) - g(-Vec3::Z * e),
                );
                let s4 = r.surface[i];
                let n = Vec3::new(s4[0], s4[1], s4[2]).normalize();
                angles.push(n.angle_between(-grad.normalize()));
            }
            (true, None) => splat_only += 1,
            (false, Some(_)) => field_only += 1,
            (false, None) => continue,
        }
        either += 1;
    }
    let iou = both as f64 / either as f64;
    angles.sort_by(f32::total_cmp);
    let median = angles[angles.len() / 2].to_degrees();
    let mean = angles.iter().sum::<f32>() / angles.len() as f32;
    println!(
        "gloop, a blob of {} particles: coverage IoU {iou:.3} against the 3D iso-surface ({both} both, {splat_only} the splat alone, {field_only} the field alone); normals off by {median:.1} deg median, {:.1} deg mean",
        sprites.len(),
        mean.to_degrees()
    );
    // measured IoU 0.956 and normals off by 32.3 deg median: the blended normals of
    // the particles over a pixel lean toward the eye (those deep in the blob, whose
    // splats' middles cover the pixel, face it), where the iso-surface's turn away
    // toward the silhouette
    assert!(both > 300, "{both} layer pixels covered by both");
    assert!(iou >= 0.9, "coverage IoU {iou:.3}");
    assert!(median <= 40.0, "normals off by {median:.1} deg median");
}
