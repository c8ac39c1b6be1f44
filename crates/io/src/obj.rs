//! Wavefront OBJ, geometry only: `v` (with optional `r g b` colours), `vn`, and `f` with
//! any of the `v`, `v/vt`, `v//vn`, `v/vt/vn` corner forms, negative (relative) indices
//! and polygons of any size. Everything else (`vt`, groups, materials, lines) is ignored.
//!
//! Hand-written rather than built on `tobj`: errors must name the line (tobj's parse errors
//! carry no position), non-finite vertices must be dropped and counted, and normals are
//! kept as per-vertex normals only when they are one per vertex (equal counts, and every
//! face corner that names a normal names the one of its vertex); otherwise they are
//! ignored, since a point carries one normal.

use std::io::Write;

use pss_core::{Point3, PointCloud, Polygons, Real, Rgb, Vector3};

use crate::Format;
use crate::error::{IoError, Location};
use crate::model::{FileInfo, Loaded, Model};
use crate::progress::Progress;
use crate::text::{Lines, bad_number, parse_real, unit_to_channel};

/// Resolves a 1-based or negative (relative) OBJ index against `count` items so far.
fn resolve(token: &str, count: usize) -> Option<Result<usize, i64>> {
    let i = token.parse::<i64>().ok()?;
    let resolved = if i > 0 { i - 1 } else { count as i64 + i };
    Some(
        if i != 0 && resolved >= 0 && (resolved as u64) < count as u64 {
            Ok(resolved as usize)
        } else {
            Err(resolved)
        },
    )
}

/// Reads an OBJ file.
pub(crate) fn read<S: Real>(bytes: &[u8], progress: &mut Progress) -> Result<Loaded<S>, IoError> {
    let text = crate::text::utf8(bytes, 1)?;
    let mut lines = Lines::new(text, 0, 1);
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut colors: Vec<Rgb> = Vec::new();
    let mut normals: Vec<[f64; 3]> = Vec::new();
    let mut faces = Polygons::new();
    let mut corners: Vec<u32> = Vec::new();
    // True while every face corner that names a normal names its vertex's.
    let mut normals_per_vertex = true;
    let mut first_non_finite: Option<(usize, Location)> = None;

    while let Some(line) = lines.next_data_line(Some('#')) {
        let mut tokens = line.split_ascii_whitespace();
        let keyword = tokens.next().unwrap_or("");
        let at = lines.at();
        let reals = |what: &str, tokens: &mut std::str::SplitAsciiWhitespace| {
            let mut v = [0.0; 3];
            for x in &mut v {
                let t = tokens
                    .next()
                    .ok_or_else(|| IoError::parse(at, format!("`{keyword}` needs 3 {what}")))?;
                *x = parse_real::<S>(t).ok_or_else(|| bad_number(at, what, t))?;
            }
            Ok::<_, IoError>(v)
        };
        match keyword {
            "v" => {
                let p = reals("coordinates", &mut tokens)?;
                let rest: Vec<&str> = tokens.collect();
                // `v x y z r g b`: the common vertex-colour extension, reals in 0..=1.
                if rest.len() >= 3 {
                    let mut c = [0u8; 3];
                    for (ch, t) in c.iter_mut().zip(&rest) {
                        let x = t.parse::<f64>().map_err(|_| bad_number(at, "colour", t))?;
                        *ch = unit_to_channel(if x.is_finite() { x } else { 0.0 });
                    }
                    if colors.len() == positions.len() {
                        colors.push(c);
                    }
                }
                if !p.iter().all(|x| S::of_f64(*x).is_finite_value()) {
                    first_non_finite.get_or_insert((positions.len(), at));
                }
                positions.push(p);
            }
            "vn" => normals.push(reals("components", &mut tokens)?),
            "f" => {
                corners.clear();
                let face = faces.len();
                for corner in tokens {
                    let mut parts = corner.split('/');
                    let v = parts.next().unwrap_or("");
                    let index = match resolve(v, positions.len()) {
                        Some(Ok(i)) => i,
                        Some(Err(_)) => {
                            // The index as written: OBJ counts from 1, or from the end with
                            // negative indices, and 0 is neither.
                            let n = positions.len();
                            return Err(IoError::parse(
                                at,
                                format!(
                                    "face {face}: vertex index {v} is out of range: OBJ indices run from 1 to {n} (or -1 to -{n} from the end) here"
                                ),
                            ));
                        }
                        None => return Err(bad_number(at, "vertex index", corner)),
                    };
                    if let Some(n) = parts.nth(1).filter(|n| !n.is_empty()) {
                        match resolve(n, normals.len()) {
                            Some(Ok(n)) => normals_per_vertex &= n == index,
                            _ => return Err(bad_number(at, "normal index", corner)),
                        }
                    }
                    corners.push(index as u32);
                }
                faces.push(&corners);
            }
            _ => {}
        }
        progress.at(lines.offset());
    }

    let n = positions.len();
    let use_normals = normals_per_vertex && !normals.is_empty() && normals.len() == n;
    let use_colors = !colors.is_empty() && colors.len() == n;
    let finite = |v: &[f64; 3]| v.iter().all(|x| S::of_f64(*x).is_finite_value());
    let keep: Vec<bool> = (0..n)
        .map(|i| finite(&positions[i]) && (!use_normals || finite(&normals[i])))
        .collect();
    let dropped = keep.iter().filter(|k| !**k).count();
    if dropped > 0 && !faces.is_empty() {
        let (index, at) = first_non_finite
            .unwrap_or((keep.iter().position(|k| !k).unwrap_or(0), Location::Line(1)));
        return Err(IoError::parse(
            at,
            format!(
                "vertex {index} has a NaN or infinite value, and cannot be dropped \
                 because the file has faces"
            ),
        ));
    }
    let kept = |i: &usize| keep[*i];
    let to_s = |v: &[f64; 3]| v.map(S::of_f64);
    let invalid = |e: pss_core::CoreError| IoError::invalid(e.to_string());
    let mut cloud = PointCloud::new(
        (0..n)
            .filter(kept)
            .map(|i| Point3::from(to_s(&positions[i])))
            .collect(),
    )
    .map_err(invalid)?;
    if use_normals {
        let ns = (0..n)
            .filter(kept)
            .map(|i| Vector3::from(to_s(&normals[i])))
            .collect();
        cloud.set_normals(Some(ns)).map_err(invalid)?;
    }
    if use_colors {
        let cs = (0..n).filter(kept).map(|i| colors[i]).collect();
        cloud.set_colors(Some(cs)).map_err(invalid)?;
    }
    let mut info = FileInfo::new(Format::Obj, "ascii", bytes.len() as u64);
    info.vertex_properties = ["x", "y", "z"].map(String::from).to_vec();
    if use_normals {
        info.vertex_properties
            .extend(["nx", "ny", "nz"].map(String::from));
    }
    if use_colors {
        info.vertex_properties
            .extend(["red", "green", "blue"].map(String::from));
    }
    info.dropped_non_finite = dropped;
    Ok(Loaded {
        model: Model {
            points: cloud,
            faces,
        },
        info,
    })
}

/// Writes `model` as OBJ: `v` lines (with colours as reals in 0..=1 when present), `vn`
/// lines when there are normals, and `f` lines. Confidence and scalars are not written.
pub(crate) fn write<S: Real, W: Write>(w: &mut W, model: &Model<S>) -> Result<(), IoError> {
    let cloud = &model.points;
    writeln!(w, "# written by pss-io")?;
    let colors = cloud.colors();
    for (i, p) in cloud.positions().iter().enumerate() {
        write!(w, "v {} {} {}", p.x, p.y, p.z)?;
        if let Some(c) = colors {
            let [r, g, b] = c[i].map(|x| f64::from(x) / 255.0);
            write!(w, " {r} {g} {b}")?;
        }
        writeln!(w)?;
    }
    let normals = cloud.normals();
    if let Some(ns) = normals {
        for n in ns {
            writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
        }
    }
    for face in model.faces.iter() {
        w.write_all(b"f")?;
        for &v in face {
            let v = u64::from(v) + 1;
            if normals.is_some() {
                write!(w, " {v}//{v}")?;
            } else {
                write!(w, " {v}")?;
            }
        }
        writeln!(w)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read64(text: &str) -> Result<Loaded<f64>, IoError> {
        read(text.as_bytes(), &mut Progress::new(&mut |_, _| {}, 0))
    }

    #[test]
    fn corner_forms_negative_indices_and_normals() {
        let l = read64(
            "v 0 0 0\r\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n\
             g x\nf 1/1/1 2/1/2 3/1/3\nf -3//2 -1//4 -2//3 \nf 1 2 3 4\n",
        )
        .unwrap();
        assert_eq!(l.model.points.len(), 4);
        assert!(l.model.points.normals().is_some());
        assert_eq!(l.model.faces.get(1), Some(&[1, 3, 2][..]));
        assert_eq!(l.model.faces.get(2).map(<[u32]>::len), Some(4));
        // A corner whose normal is not its vertex's: normals are not per vertex.
        let l =
            read64("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nf 1//2 2//1 3//3\n")
                .unwrap();
        assert!(l.model.points.normals().is_none());
    }

    #[test]
    fn errors_say_where() {
        let e = read64("v 0 0 0\nf 1 2 3\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 2: face 0: vertex index 2 is out of range: OBJ indices run from 1 to 1 (or -1 to -1 from the end) here"
        );
        assert!(read64("v 0 0\n").is_err());
        // Index 0 is named as written, not as the vertex it would wrap to.
        let e = read64("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("vertex index 0 is out of range"), "{e}");
        let l = read64("v 0 0 0\nv inf 0 0\n").unwrap();
        assert_eq!(l.info.dropped_non_finite, 1);
        let e = read64("v 0 0 0\nv inf 0 0\nf 1 1 1\n").unwrap_err();
        assert!(e.to_string().starts_with("line 2: vertex 1"), "{e}");
    }
}
