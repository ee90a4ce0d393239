//! Speed-vs-accuracy charts: frame time against error, one series per technique, the
//! Pareto front marked. Written both as SVG and as PNG (drawn here, text from the
//! `font8x8` bitmap font, so no system fonts are needed).

use std::fmt::Write;

/// One measured run on the chart.
#[derive(Clone, Debug)]
pub struct Point {
    /// Frame time, ms.
    pub x: f64,
    /// Error.
    pub y: f64,
    /// Series (technique) name.
    pub series: String,
    /// Short label (the varied settings).
    pub label: String,
}

/// Axis titles and size.
#[derive(Clone, Debug)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// X axis title, with units.
    pub x_title: String,
    /// Y axis title, with units.
    pub y_title: String,
    /// The runs.
    pub points: Vec<Point>,
}

const W: usize = 800;
const H: usize = 500;
const LEFT: f64 = 90.0;
const RIGHT: f64 = 200.0;
const TOP: f64 = 50.0;
const BOTTOM: f64 = 70.0;
const PALETTE: [[u8; 3]; 6] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [148, 103, 189],
    [255, 127, 14],
    [23, 190, 207],
];

/// Indices of the points on the Pareto front (no other point is both faster and
/// more accurate), sorted by time.
pub fn pareto(points: &[Point]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].x.is_finite() && points[i].y.is_finite())
        .collect();
    idx.sort_by(|&a, &b| {
        points[a]
            .x
            .total_cmp(&points[b].x)
            .then(points[a].y.total_cmp(&points[b].y))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in idx {
        if points[i].y < best {
            best = points[i].y;
            front.push(i);
        }
    }
    front
}

fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + step * 1e-6 {
        out.push(t);
        t += step;
    }
    out
}

fn fmt_tick(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    series: Vec<String>,
}

impl Chart {
    fn frame(&self) -> Frame {
        let finite: Vec<&Point> = self
            .points
            .iter()
            .filter(|p| p.x.is_finite() && p.y.is_finite())
            .collect();
        let (mut x1, mut y1) = (0.0f64, 0.0f64);
        for p in &finite {
            x1 = x1.max(p.x);
            y1 = y1.max(p.y);
        }
        let mut series: Vec<String> = Vec::new();
        for p in &self.points {
            if !series.contains(&p.series) {
                series.push(p.series.clone());
            }
        }
        Frame {
            x0: 0.0,
            x1: if x1 > 0.0 { x1 * 1.1 } else { 1.0 },
            y0: 0.0,
            y1: if y1 > 0.0 { y1 * 1.1 } else { 1.0 },
            series,
        }
    }

    fn to_px(f: &Frame, x: f64, y: f64) -> (f64, f64) {
        let px = LEFT + (x - f.x0) / (f.x1 - f.x0) * (W as f64 - LEFT - RIGHT);
        let py = H as f64 - BOTTOM - (y - f.y0) / (f.y1 - f.y0) * (H as f64 - TOP - BOTTOM);
        (px, py)
    }

    /// The chart as SVG text.
    pub fn svg(&self) -> String {
        let f = self.frame();
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(s, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="25" font-size="15">{}</text>"#,
            LEFT,
            esc(&self.title)
        );
        let (ax0, ay0) = Self::to_px(&f, f.x0, f.y0);
        let (ax1, ay1) = Self::to_px(&f, f.x1, f.y1);
        let _ = writeln!(
            s,
            r#"<path d="M{ax0},{ay1} L{ax0},{ay0} L{ax1},{ay0}" stroke="black" fill="none"/>"#
        );
        for t in nice_ticks(f.x0, f.x1) {
            let (x, y) = Self::to_px(&f, t, f.y0);
            let _ = writeln!(
                s,
                r#"<line x1="{x}" y1="{y}" x2="{x}" y2="{}" stroke="black"/><text x="{x}" y="{}" text-anchor="middle">{}</text>"#,
                y + 5.0,
                y + 20.0,
                fmt_tick(t)
            );
        }
        for t in nice_ticks(f.y0, f.y1) {
            let (x, y) = Self::to_px(&f, f.x0, t);
            let _ = writeln!(
                s,
                r#"<line x1="{}" y1="{y}" x2="{x}" y2="{y}" stroke="black"/><text x="{}" y="{}" text-anchor="end">{}</text>"#,
                x - 5.0,
                x - 8.0,
                y + 4.0,
                fmt_tick(t)
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            (ax0 + ax1) / 2.0,
            H as f64 - 25.0,
            esc(&self.x_title)
        );
        let _ = writeln!(
            s,
            r#"<text transform="translate(22,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
            (ay0 + ay1) / 2.0,
            esc(&self.y_title)
        );
        let front = pareto(&self.points);
        if front.len() > 1 {
            let d: Vec<String> = front
                .iter()
                .map(|&i| {
                    let (x, y) = Self::to_px(&f, self.points[i].x, self.points[i].y);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="black" stroke-dasharray="5,4"/>"#,
                d.join(" ")
            );
        }
        for (i, p) in self.points.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                continue;
            }
            let (x, y) = Self::to_px(&f, p.x, p.y);
            let c =
                PALETTE[f.series.iter().position(|s| *s == p.series).unwrap_or(0) % PALETTE.len()];
            let ring = if front.contains(&i) {
                r#" stroke="black" stroke-width="2""#
            } else {
                ""
            };
            let _ = writeln!(
                s,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="5" fill="rgb({},{},{})"{ring}><title>{}</title></circle>"#,
                c[0],
                c[1],
                c[2],
                esc(&p.label)
            );
        }
        for (k, name) in f.series.iter().enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            let y = TOP + 20.0 * k as f64;
            let _ = writeln!(
                s,
                r#"<circle cx="{}" cy="{y}" r="5" fill="rgb({},{},{})"/><text x="{}" y="{}">{}</text>"#,
                W as f64 - RIGHT + 20.0,
                c[0],
                c[1],
                c[2],
                W as f64 - RIGHT + 32.0,
                y + 4.0,
                esc(name)
            );
        }
        let y = TOP + 20.0 * f.series.len() as f64;
        let _ = writeln!(
            s,
            r#"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="black" stroke-dasharray="5,4"/><text x="{}" y="{}">Pareto front</text>"#,
            W as f64 - RIGHT + 12.0,
            W as f64 - RIGHT + 28.0,
            W as f64 - RIGHT + 32.0,
            y + 4.0
        );
        s.push_str("</svg>\n");
        s
    }

    /// The chart as a `W x H` RGB8 image, returned with its size.
    pub fn png_pixels(&self) -> (Vec<u8>, u32, u32) {
        let f = self.frame();
        let mut c = Canvas {
            px: vec![255; W * H * 3],
        };
        c.text(LEFT, 6.0, &self.title, [0, 0, 0], 2);
        let (ax0, ay0) = Self::to_px(&f, f.x0, f.y0);
        let (ax1, ay1) = Self::to_px(&f, f.x1, f.y1);
        c.line(ax0, ay1, ax0, ay0, [0, 0, 0], false);
        c.line(ax0, ay0, ax1, ay0, [0, 0, 0], false);
        for t in nice_ticks(f.x0, f.x1) {
            let (x, y) = Self::to_px(&f, t, f.y0);
            c.line(x, y, x, y + 5.0, [0, 0, 0], false);
            let label = fmt_tick(t);
            c.text(x - 4.0 * label.len() as f64, y + 10.0, &label, [0, 0, 0], 1);
        }
        for t in nice_ticks(f.y0, f.y1) {
            let (x, y) = Self::to_px(&f, f.x0, t);
            c.line(x - 5.0, y, x, y, [0, 0, 0], false);
            let label = fmt_tick(t);
            c.text(
                x - 10.0 - 8.0 * label.len() as f64,
                y - 4.0,
                &label,
                [0, 0, 0],
                1,
            );
        }
        c.text(
            (ax0 + ax1) / 2.0 - 4.0 * self.x_title.len() as f64,
            H as f64 - 30.0,
            &self.x_title,
            [0, 0, 0],
            1,
        );
        c.text(LEFT - 80.0, TOP - 14.0, &self.y_title, [0, 0, 0], 1);
        let front = pareto(&self.points);
        for w in front.windows(2) {
            let (a, b) = (&self.points[w[0]], &self.points[w[1]]);
            let (x0, y0) = Self::to_px(&f, a.x, a.y);
            let (x1, y1) = Self::to_px(&f, b.x, b.y);
            c.line(x0, y0, x1, y1, [0, 0, 0], true);
        }
        for (i, p) in self.points.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                continue;
            }
            let (x, y) = Self::to_px(&f, p.x, p.y);
            let col =
                PALETTE[f.series.iter().position(|s| *s == p.series).unwrap_or(0) % PALETTE.len()];
            if front.contains(&i) {
                c.disc(x, y, 7.0, [0, 0, 0]);
            }
            c.disc(x, y, 5.0, col);
        }
        for (k, name) in f.series.iter().enumerate() {
            let y = TOP + 20.0 * k as f64;
            c.disc(W as f64 - RIGHT + 20.0, y, 5.0, PALETTE[k % PALETTE.len()]);
            c.text(W as f64 - RIGHT + 32.0, y - 4.0, name, [0, 0, 0], 1);
        }
        let y = TOP + 20.0 * f.series.len() as f64;
        c.line(
            W as f64 - RIGHT + 12.0,
            y,
            W as f64 - RIGHT + 28.0,
            y,
            [0, 0, 0],
            true,
        );
        c.text(
            W as f64 - RIGHT + 32.0,
            y - 4.0,
            "Pareto front",
            [0, 0, 0],
            1,
        );
        (c.px, W as u32, H as u32)
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

struct Canvas {
    px: Vec<u8>,
}

impl Canvas {
    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < W && (y as usize) < H {
            let i = (y as usize * W + x as usize) * 3;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }
    fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: [u8; 3], dashed: bool) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as i64).max(1);
        for i in 0..=n {
            if dashed && (i / 5) % 2 == 1 {
                continue;
            }
            let t = i as f64 / n as f64;
            self.set(
                (x0 + (x1 - x0) * t).round() as i64,
                (y0 + (y1 - y0) * t).round() as i64,
                c,
            );
        }
    }
    fn disc(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
        let ri = r.ceil() as i64;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                if ((dx * dx + dy * dy) as f64) <= r * r {
                    self.set(cx.round() as i64 + dx, cy.round() as i64 + dy, c);
                }
            }
        }
    }
    /// Text with its top-left corner at (x, y), 8x8 glyphs scaled by `scale`.
    fn text(&mut self, x: f64, y: f64, s: &str, c: [u8; 3], scale: i64) {
        use font8x8::UnicodeFonts;
        for (k, ch) in s.chars().enumerate() {
            let Some(glyph) = font8x8::BASIC_FONTS.get(ch) else {
                continue;
            };
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        for sy in 0..scale {
                            for sx in 0..scale {
                                self.set(
                                    x as i64 + (k as i64 * 8 + col) * scale + sx,
                                    y as i64 + row as i64 * scale + sy,
                                    c,
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64, s: &str) -> Point {
        Point {
            x,
            y,
            series: s.into(),
            label: format!("{x},{y}"),
        }
    }

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let pts = vec![
            p(1.0, 0.5, "a"),
            p(2.0, 0.3, "a"),
            p(3.0, 0.4, "a"),
            p(4.0, 0.1, "b"),
            p(0.5, 0.9, "b"),
        ];
        assert_eq!(pareto(&pts), vec![4, 0, 1, 3]);
    }

    #[test]
    fn svg_and_png_have_every_point_and_the_titles() {
        let c = Chart {
            title: "t".into(),
            x_title: "frame time (ms)".into(),
            y_title: "FLIP".into(),
            points: vec![p(1.0, 0.5, "gather"), p(2.0, 0.2, "unshadowed")],
        };
        let svg = c.svg();
        assert_eq!(svg.matches("<circle").count(), 2 + 2);
        assert!(svg.contains("frame time (ms)") && svg.contains("Pareto front"));
        let (px, w, h) = c.png_pixels();
        assert_eq!(px.len(), (w * h * 3) as usize);
        assert!(px.chunks(3).any(|c| c == PALETTE[0]) && px.chunks(3).any(|c| c == PALETTE[1]));
    }
}
