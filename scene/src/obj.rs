//! A minimal Wavefront OBJ reader.
//!
//! Understands `v` (positions), `vn` (normals) and `f` (faces, any polygon,
//! triangulated as a fan). Face corners may be written `v`, `v/vt`, `v//vn`
//! or `v/vt/vn`, with 1-based or negative (relative) indices. Every other
//! statement (`vt`, `o`, `g`, `s`, `usemtl`, `mtllib`, `l`, ...) and `#`
//! comments are ignored. Faces whose corners lack normals get a flat face
//! normal.

use glam::Vec3;

/// A parsed OBJ: one triangle soup in the file's own (local) space.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct ObjMesh {
    /// Corner positions, three per triangle.
    pub positions: Vec<Vec3>,
    /// Corner normals (unit length), matching `positions`.
    pub normals: Vec<Vec3>,
}

/// A face corner before index resolution: position index and optional normal
/// index, both already converted to 0-based (or out of range, checked later).
struct Corner {
    v: i64,
    vn: Option<i64>,
}

struct Face {
    line: usize,
    corners: Vec<Corner>,
}

/// Parses OBJ text. Errors are human-readable and start with `line N:` when
/// they concern a specific line.
/// The most triangles one OBJ file may hold once its faces are fanned out (2^24,
/// 50 million vertices).
pub(crate) const MAX_TRIANGLES: usize = 1 << 24;

/// Parses OBJ text into triangles (at most [`MAX_TRIANGLES`]).
pub(crate) fn parse(src: &str) -> Result<ObjMesh, String> {
    parse_limited(src, MAX_TRIANGLES)
}

/// [`parse`] with at most `max_triangles` triangles.
fn parse_limited(src: &str, max_triangles: usize) -> Result<ObjMesh, String> {
    let mut positions: Vec<Vec3> = Vec::new();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut faces: Vec<Face> = Vec::new();
    let mut triangles = 0usize;

    for (i, raw) in src.lines().enumerate() {
        let line_no = i + 1;
        let line = match raw.find('#') {
            Some(pos) => &raw[..pos],
            None => raw,
        };
        let mut tokens = line.split_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        match keyword {
            "v" | "vn" => {
                let mut xyz = [0.0f32; 3];
                for (k, slot) in xyz.iter_mut().enumerate() {
                    let tok = tokens.next().ok_or_else(|| {
                        format!("line {line_no}: `{keyword}` needs 3 coordinates, found {k}")
                    })?;
                    let value: f32 = tok
                        .parse()
                        .map_err(|_| format!("line {line_no}: cannot parse `{tok}` as a number"))?;
                    if !value.is_finite() {
                        return Err(format!("line {line_no}: coordinate `{tok}` is not finite"));
                    }
                    *slot = value;
                }
                if keyword == "v" {
                    positions.push(Vec3::from(xyz));
                } else {
                    normals.push(Vec3::from(xyz));
                }
            }
            "f" => {
                let mut corners = Vec::new();
                for tok in tokens {
                    corners.push(parse_corner(tok, line_no, positions.len(), normals.len())?);
                }
                if corners.len() < 3 {
                    return Err(format!(
                        "line {line_no}: a face needs at least 3 vertices, found {}",
                        corners.len()
                    ));
                }
                // the fan triangulation below makes corners - 2 triangles of
                // 3 vertices each: refuse what would not fit in memory or in the
                // frame's 32-bit indices, before making any of it
                triangles += corners.len() - 2;
                if triangles > max_triangles {
                    return Err(format!(
                        "line {line_no}: more than {max_triangles} triangles in one file"
                    ));
                }
                faces.push(Face {
                    line: line_no,
                    corners,
                });
            }
            _ => {}
        }
    }

    if faces.is_empty() {
        return Err("the file has no faces".to_string());
    }

    let mut out = ObjMesh::default();
    for face in &faces {
        let mut pos = Vec::with_capacity(face.corners.len());
        let mut nrm = Vec::with_capacity(face.corners.len());
        for c in &face.corners {
            let p = lookup(&positions, c.v)
                .ok_or_else(|| index_error(face.line, "vertex", c.v, positions.len()))?;
            pos.push(p);
            let n = match c.vn {
                Some(idx) => Some(
                    lookup(&normals, idx)
                        .ok_or_else(|| index_error(face.line, "normal", idx, normals.len()))?,
                ),
                None => None,
            };
            nrm.push(n);
        }
        let flat = newell_normal(&pos);
        // A face uses its own normals only when every corner has a usable one.
        let smooth = nrm
            .iter()
            .all(|n| n.is_some_and(|n| n.length_squared() > 0.0));
        for k in 1..pos.len() - 1 {
            for idx in [0, k, k + 1] {
                out.positions.push(pos[idx]);
                let n = if smooth {
                    nrm[idx].map_or(flat, |n| n.normalize_or(flat))
                } else {
                    flat
                };
                out.normals.push(n);
            }
        }
    }
    Ok(out)
}

fn index_error(line: usize, what: &str, idx: i64, count: usize) -> String {
    let plural = if what == "vertex" {
        "vertices"
    } else {
        "normals"
    };
    format!(
        "line {line}: {what} index {} out of range (the file has {count} {plural})",
        idx + 1
    )
}

fn lookup(list: &[Vec3], idx: i64) -> Option<Vec3> {
    usize::try_from(idx).ok().and_then(|i| list.get(i)).copied()
}

/// Parses one `v[/vt[/vn]]` token into 0-based indices. Negative indices are
/// resolved against the counts seen so far.
fn parse_corner(tok: &str, line: usize, nv: usize, nn: usize) -> Result<Corner, String> {
    let mut parts = tok.split('/');
    let v_str = parts.next().unwrap_or("");
    let _vt = parts.next();
    let vn_str = parts.next();
    if parts.next().is_some() {
        return Err(format!("line {line}: malformed face vertex `{tok}`"));
    }
    let v = resolve(v_str, nv, line, tok)?;
    let vn = match vn_str {
        Some(s) if !s.is_empty() => Some(resolve(s, nn, line, tok)?),
        _ => None,
    };
    Ok(Corner { v, vn })
}

fn resolve(s: &str, count: usize, line: usize, tok: &str) -> Result<i64, String> {
    let i: i64 = s
        .parse()
        .map_err(|_| format!("line {line}: cannot parse face vertex `{tok}`"))?;
    match i {
        0 => Err(format!(
            "line {line}: index 0 in `{tok}` (OBJ indices start at 1)"
        )),
        i if i > 0 => Ok(i - 1),
        i => {
            let r = count as i64 + i;
            if r < 0 {
                Err(format!(
                    "line {line}: relative index {i} in `{tok}` points before the first element"
                ))
            } else {
                Ok(r)
            }
        }
    }
}

/// Newell's method: a robust normal for a (possibly non-planar) polygon with
/// counter-clockwise winding. Falls back to `+Z` for degenerate polygons.
fn newell_normal(pos: &[Vec3]) -> Vec3 {
    let mut n = Vec3::ZERO;
    for (i, a) in pos.iter().enumerate() {
        let b = pos[(i + 1) % pos.len()];
        n += Vec3::new(
            (a.y - b.y) * (a.z + b.z),
            (a.z - b.z) * (a.x + b.x),
            (a.x - b.x) * (a.y + b.y),
        );
    }
    n.normalize_or(Vec3::Z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn too_many_triangles_are_refused_before_they_are_made() {
        // a hexagon fans into 4 triangles: 3 are allowed here, 4 are not
        let hexagon = "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 2 0\nv -1 1 0\nf 1 2 3 4 5 6\n";
        let e = parse_limited(hexagon, 3).unwrap_err();
        assert!(
            e.contains("line 7") && e.contains("more than 3 triangles"),
            "{e}"
        );
        assert_eq!(parse_limited(hexagon, 4).unwrap().positions.len(), 12);
    }

    #[test]
    fn triangle_with_flat_normal() {
        let m = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("valid obj");
        assert_eq!(m.positions.len(), 3);
        for n in &m.normals {
            assert!((*n - Vec3::Z).length() < 1e-6);
        }
    }

    #[test]
    fn quad_fan_negative_indices_and_slashes() {
        let src = "# a quad\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 2\n\
                   usemtl x\nf -4/1/-1 -3//1 -2/1/1 -1//-1\n";
        let m = parse(src).expect("valid obj");
        assert_eq!(m.positions.len(), 6);
        assert_eq!(m.positions[3], Vec3::ZERO);
        assert_eq!(m.positions[5], Vec3::new(0.0, 1.0, 0.0));
        assert!(m.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
    }

    #[test]
    fn errors_have_line_numbers() {
        let e = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap_err();
        assert!(e.contains("line 4"), "{e}");
        let e = parse("v 0 0\n").unwrap_err();
        assert!(e.contains("line 1"), "{e}");
        let e = parse("v 0 0 x\n").unwrap_err();
        assert!(e.contains("line 1"), "{e}");
        let e = parse("v 0 0 0\nf 1 1\n").unwrap_err();
        assert!(e.contains("line 2"), "{e}");
        let e = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n").unwrap_err();
        assert!(e.contains("line 4"), "{e}");
        let e = parse("v 0 0 0\nf -2 -1 -1\n").unwrap_err();
        assert!(e.contains("line 2"), "{e}");
        let e = parse("v 0 0 0\nv 1 0 0\n").unwrap_err();
        assert!(e.contains("no faces"), "{e}");
        let e = parse("").unwrap_err();
        assert!(e.contains("no faces"), "{e}");
    }
}
