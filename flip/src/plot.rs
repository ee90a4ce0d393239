//! A tiny orthographic particle plot (RGBA8) for the CLI's per-frame PNGs.

use crate::error::{FlipError, Result};
use crate::grid::CellType;
use crate::particles::fade_alpha;
use crate::sim::Sim;

/// Renders the particles of `sim` looking down -z onto the grid's x-y
/// extent (x right, y up) into a `width x height` RGBA8 buffer (row major,
/// top row first): dark background, solid cells grey, particles blended in
/// their colour (gas alpha fades over the lifetime). Returns an empty
/// buffer for a zero size; more than 2^28 pixels is an error.
pub fn plot_particles(sim: &Sim, width: usize, height: usize) -> Result<Vec<u8>> {
    if width == 0 || height == 0 {
        return Ok(Vec::new());
    }
    let pixels = width
        .checked_mul(height)
        .filter(|&n| n <= 1 << 28)
        .ok_or_else(|| FlipError::InvalidParameter {
            name: "width, height",
            reason: format!("{width} x {height} is more than 2^28 pixels"),
        })?;
    let mut img = vec![0u8; pixels * 4];
    for px in img.chunks_exact_mut(4) {
        px.copy_from_slice(&[16, 18, 24, 255]);
    }
    let f = sim.frame();
    let d = f.dims;
    // solid cells: any solid in the z column
    for y in 0..height {
        let j = ((height - 1 - y) * d[1]) / height;
        for x in 0..width {
            let i = (x * d[0]) / width;
            let solid =
                (0..d[2]).any(|k| sim.cells()[i + d[0] * (j + d[1] * k)] == CellType::Solid);
            if solid {
                img[4 * (y * width + x)..4 * (y * width + x) + 4]
                    .copy_from_slice(&[110, 110, 110, 255]);
            }
        }
    }
    let p = sim.particles();
    let gas = sim.params().gas;
    let sx = width as f32 / d[0] as f32;
    let sy = height as f32 / d[1] as f32;
    for i in 0..p.len() {
        let g = f.to_grid([p.px[i], p.py[i], p.pz[i]]);
        let x = (g[0] * sx) as isize;
        let y = height as isize - 1 - (g[1] * sy) as isize;
        if x < 0 || y < 0 || x >= width as isize || y >= height as isize {
            continue;
        }
        let c = p.colour[i].to_le_bytes();
        let a = (c[3] as f32 / 255.0)
            * fade_alpha(p.age[i], p.lifetime[i], gas.fade_in, gas.fade_out)
            * 0.6;
        let o = 4 * (y as usize * width + x as usize);
        for ch in 0..3 {
            let dst = img[o + ch] as f32;
            img[o + ch] = (dst + (c[ch] as f32 - dst) * a).round().clamp(0.0, 255.0) as u8;
        }
    }
    Ok(img)
}
