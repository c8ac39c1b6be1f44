//! Geomview OFF, with its COFF (vertex colours), NOFF (normals) and CNOFF variants.
//!
//! Hand-written: the format is a few lines of tokens, and no maintained crate reads it.
//! `#` starts a comment; the counts may share the keyword's line; a face line may end
//! with a colour, which is ignored; faces may have any number of corners. Texture
//! coordinates (`ST` prefix) are skipped. Binary OFF and 4-dimensional variants are not
//! supported and say so.

use std::io::Write;

use pss_core::{Polygons, Real};

use crate::Format;
use crate::builder::{CloudBuilder, Layout};
use crate::error::IoError;
use crate::model::{FileInfo, Loaded, Model, face_range_message};
use crate::progress::Progress;
use crate::text::{Lines, bad_number, parse_channel, parse_real};

/// The vertex layout a keyword announces.
struct Variant {
    colors: bool,
    normals: bool,
}

fn variant(keyword: &str) -> Option<Variant> {
    let mut rest = keyword.strip_suffix("OFF")?;
    let mut v = Variant {
        colors: false,
        normals: false,
    };
    // Texture coordinates (`ST`) come last on a vertex line and are ignored.
    rest = rest.strip_prefix("ST").unwrap_or(rest);
    if let Some(r) = rest.strip_prefix('C') {
        v.colors = true;
        rest = r;
    }
    if let Some(r) = rest.strip_prefix('N') {
        v.normals = true;
        rest = r;
    }
    rest.is_empty().then_some(v)
}

/// Reads an OFF file.
pub(crate) fn read<S: Real>(bytes: &[u8], progress: &mut Progress) -> Result<Loaded<S>, IoError> {
    let text = crate::text::utf8(bytes, 1)?;
    let mut lines = Lines::new(text, 0, 1);
    let eof = |lines: &Lines, what: &str| {
        IoError::parse(
            lines.at(),
            format!("unexpected end of file: expected {what}"),
        )
    };
    let first = lines
        .next_data_line(Some('#'))
        .ok_or_else(|| eof(&lines, "`OFF`"))?;
    let mut words = first.split_ascii_whitespace();
    let keyword = words.next().unwrap_or("");
    let v = variant(keyword).ok_or_else(|| {
        let shown: String = keyword.chars().take(20).collect();
        IoError::parse(
            lines.at(),
            format!("`{shown}` is not an OFF keyword (OFF, COFF, NOFF, CNOFF)"),
        )
    })?;
    let mut counts: Vec<&str> = words.collect();
    if counts.first() == Some(&"BINARY") {
        return Err(IoError::parse(lines.at(), "binary OFF is not supported"));
    }
    if counts.is_empty() {
        let line = lines
            .next_data_line(Some('#'))
            .ok_or_else(|| eof(&lines, "the counts"))?;
        counts = line.split_ascii_whitespace().collect();
    }
    let count = |i: usize| -> Result<u64, IoError> {
        let t = counts.get(i).ok_or_else(|| {
            IoError::parse(lines.at(), "expected the counts `VERTICES FACES EDGES`")
        })?;
        t.parse::<u64>()
            .map_err(|_| bad_number(lines.at(), "count", t))
    };
    let (nv, nf) = (count(0)?, count(1)?);

    let mut info = FileInfo::new(Format::Off, "ascii", bytes.len() as u64);
    info.vertex_properties = ["x", "y", "z"].map(String::from).to_vec();
    if v.normals {
        info.vertex_properties
            .extend(["nx", "ny", "nz"].map(String::from));
    }
    if v.colors {
        info.vertex_properties
            .extend(["red", "green", "blue"].map(String::from));
    }
    let layout = Layout {
        normals: v.normals,
        colors: v.colors,
        ..Default::default()
    };
    // Each vertex and face takes at least a line of two bytes.
    let bound = (lines.rest().len() / 2) as u64;
    let mut builder = CloudBuilder::<S>::new(layout, nv.min(bound) as usize);
    let mut vertex = builder.blank();
    for i in 0..nv {
        let line = lines
            .next_data_line(Some('#'))
            .ok_or_else(|| eof(&lines, &format!("vertex {i} of {nv}")))?;
        let mut tokens = line.split_ascii_whitespace();
        let mut next = |what: &str| -> Result<&str, IoError> {
            tokens.next().ok_or_else(|| {
                IoError::parse(lines.at(), format!("vertex {i} of {nv}: missing {what}"))
            })
        };
        for a in 0..3 {
            let t = next("a coordinate")?;
            vertex.position[a] =
                parse_real::<S>(t).ok_or_else(|| bad_number(lines.at(), "coordinate", t))?;
        }
        if v.normals {
            for a in 0..3 {
                let t = next("a normal")?;
                vertex.normal[a] =
                    parse_real::<S>(t).ok_or_else(|| bad_number(lines.at(), "normal", t))?;
            }
        }
        if v.colors {
            for a in 0..3 {
                let t = next("a colour")?;
                vertex.color[a] =
                    parse_channel(t).ok_or_else(|| bad_number(lines.at(), "colour", t))?;
            }
        }
        // Alpha and texture coordinates, if any, are ignored.
        builder.push(&vertex, lines.at());
        progress.at(lines.offset());
    }
    let mut faces = Polygons::with_capacity(nf.min(bound) as usize, 0);
    let mut corners = Vec::new();
    for f in 0..nf {
        let line = lines
            .next_data_line(Some('#'))
            .ok_or_else(|| eof(&lines, &format!("face {f} of {nf}")))?;
        let mut tokens = line.split_ascii_whitespace();
        let n = tokens.next().unwrap_or("");
        let n = n
            .parse::<usize>()
            .map_err(|_| bad_number(lines.at(), "corner count", n))?;
        corners.clear();
        for _ in 0..n {
            let t = tokens.next().ok_or_else(|| {
                IoError::parse(
                    lines.at(),
                    format!("face {f} of {nf}: fewer than {n} corners"),
                )
            })?;
            let i = t.parse::<u64>().map_err(|_| match t.parse::<i64>() {
                Ok(negative) => IoError::parse(
                    lines.at(),
                    format!("face {f} of {nf}: vertex index {negative} is negative"),
                ),
                Err(_) => bad_number(lines.at(), "vertex index", t),
            })?;
            if i >= nv {
                return Err(IoError::parse(
                    lines.at(),
                    face_range_message(f as usize, i, nv as usize),
                ));
            }
            corners.push(i as u32);
        }
        // The rest of the line is an optional face colour: ignored.
        faces.push(&corners);
        progress.at(lines.offset());
    }
    let rest = lines.rest().len();
    if lines.next_data_line(Some('#')).is_some() {
        info.surplus = Some(format!(
            "{rest} bytes of data after the {nf} faces the header declares, from {}",
            lines.at()
        ));
    }
    info.dropped_non_finite = builder.dropped();
    let model = builder.finish(faces)?;
    Ok(Loaded { model, info })
}

/// Writes `model` as OFF, NOFF, COFF or CNOFF, as its attributes need. Confidence and
/// scalars have no place in OFF and are not written.
pub(crate) fn write<S: Real, W: Write>(w: &mut W, model: &Model<S>) -> Result<(), IoError> {
    let cloud = &model.points;
    let (normals, colors) = (cloud.normals(), cloud.colors());
    let keyword = match (colors.is_some(), normals.is_some()) {
        (false, false) => "OFF",
        (false, true) => "NOFF",
        (true, false) => "COFF",
        (true, true) => "CNOFF",
    };
    writeln!(w, "{keyword}")?;
    writeln!(w, "{} {} 0", cloud.len(), model.faces.len())?;
    for (i, p) in cloud.positions().iter().enumerate() {
        write!(w, "{} {} {}", p.x, p.y, p.z)?;
        if let Some(n) = normals {
            write!(w, " {} {} {}", n[i].x, n[i].y, n[i].z)?;
        }
        if let Some(c) = colors {
            write!(w, " {} {} {} 255", c[i][0], c[i][1], c[i][2])?;
        }
        writeln!(w)?;
    }
    for face in model.faces.iter() {
        write!(w, "{}", face.len())?;
        for v in face {
            write!(w, " {v}")?;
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
    fn variants_comments_and_face_colours() {
        let l = read64(
            "# c\r\nCOFF 3 1 0\r\n0 0 0 255 0 0 255\r\n1 0 0 0.5 0.5 0.5 1 # x\r\n\
0 1 0 0 0 255 255\r\n3 0 1 2 0.1 0.2 0.3\r\n",
        )
        .unwrap();
        assert_eq!(l.model.points.len(), 3);
        assert_eq!(l.model.points.colors().unwrap()[1], [128, 128, 128]);
        assert_eq!(l.model.faces.get(0), Some(&[0, 1, 2][..]));
        assert!(variant("STCNOFF").is_some());
        assert!(variant("4OFF").is_none());
    }

    #[test]
    fn errors_say_where() {
        let e = read64("OFF\n2 1 0\n0 0 0\n1 1 1\n3 0 1 9\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 5: face 0 refers to vertex 9 but there are 2 vertices"
        );
        let e = read64("OFF\n3 0 0\n0 0 0\n1 x 1\n").unwrap_err();
        assert_eq!(e.to_string(), "line 4: coordinate: `x` is not a number");
        let e = read64("OFF\n3 0 0\n0 0 0\n").unwrap_err();
        assert!(e.to_string().contains("vertex 1 of 3"), "{e}");
        // NaN vertices are dropped without faces, and an error with faces.
        let l = read64("OFF\n2 0 0\nnan 0 0\n1 1 1\n").unwrap();
        assert_eq!((l.model.points.len(), l.info.dropped_non_finite), (1, 1));
        assert!(read64("OFF\n3 1 0\nnan 0 0\n1 1 1\n0 0 0\n3 0 1 2\n").is_err());
    }
}
