//! The PLY writer: positions, normals, colours, confidence, scalars and faces.

use std::io::Write;

use pss_core::{PointCloud, Real};

use super::header::{PlyEncoding, type_name};
use crate::binary::ScalarType;
use crate::error::IoError;
use crate::model::Model;

/// Property names that the reader maps to positions, normals, colours or confidence: a
/// scalar attribute of one of these names would not read back as a scalar.
const RESERVED: [&str; 13] = [
    "x",
    "y",
    "z",
    "nx",
    "ny",
    "nz",
    "red",
    "green",
    "blue",
    "diffuse_red",
    "diffuse_green",
    "diffuse_blue",
    "confidence",
];

/// Checks that a scalar's name can be written as one word that reads back as that scalar.
pub(crate) fn check_scalar_name(name: &str, reserved: &[&str]) -> Result<(), IoError> {
    if name.is_empty() || name.chars().any(|c| c.is_whitespace() || c.is_control()) {
        return Err(IoError::invalid(format!(
            "scalar attribute `{name}` cannot be written: a name must be one word"
        )));
    }
    if reserved.contains(&name) {
        return Err(IoError::invalid(format!(
            "scalar attribute `{name}` cannot be written: the name is reserved by the format"
        )));
    }
    Ok(())
}

/// One encoded value sink: text or bytes of either order.
struct Sink<'a, W: Write> {
    w: &'a mut W,
    encoding: PlyEncoding,
    /// Ascii: true before the first value of a line.
    line_start: bool,
}

impl<W: Write> Sink<'_, W> {
    fn sep(&mut self) -> std::io::Result<()> {
        if !self.line_start {
            self.w.write_all(b" ")?;
        }
        self.line_start = false;
        Ok(())
    }

    fn real<S: Real>(&mut self, v: S) -> std::io::Result<()> {
        match self.encoding {
            PlyEncoding::Ascii => {
                self.sep()?;
                // `Display` of f32 and f64 is the shortest text that reads back exactly.
                write!(self.w, "{v}")
            }
            PlyEncoding::BinaryLittleEndian if S::NAME == "f32" => {
                self.w.write_all(&v.as_f32().to_le_bytes())
            }
            PlyEncoding::BinaryBigEndian if S::NAME == "f32" => {
                self.w.write_all(&v.as_f32().to_be_bytes())
            }
            PlyEncoding::BinaryLittleEndian => self.w.write_all(&v.as_f64().to_le_bytes()),
            PlyEncoding::BinaryBigEndian => self.w.write_all(&v.as_f64().to_be_bytes()),
        }
    }

    fn u8(&mut self, v: u8) -> std::io::Result<()> {
        match self.encoding {
            PlyEncoding::Ascii => {
                self.sep()?;
                write!(self.w, "{v}")
            }
            _ => self.w.write_all(&[v]),
        }
    }

    fn u32(&mut self, v: u32) -> std::io::Result<()> {
        match self.encoding {
            PlyEncoding::Ascii => {
                self.sep()?;
                write!(self.w, "{v}")
            }
            PlyEncoding::BinaryLittleEndian => self.w.write_all(&v.to_le_bytes()),
            PlyEncoding::BinaryBigEndian => self.w.write_all(&v.to_be_bytes()),
        }
    }

    fn end_line(&mut self) -> std::io::Result<()> {
        if self.encoding == PlyEncoding::Ascii {
            self.w.write_all(b"\n")?;
            self.line_start = true;
        }
        Ok(())
    }
}

/// Writes `model` as PLY. The model must be valid ([`Model::validate`]).
pub(crate) fn write<S: Real, W: Write>(
    w: &mut W,
    model: &Model<S>,
    encoding: PlyEncoding,
) -> Result<(), IoError> {
    write_header(w, model, model.points.len() as u64, encoding)?;
    write_vertices(w, &model.points, encoding)?;
    write_faces(w, model, encoding)
}

/// Whether the faces' corner counts are written as `uchar` (or `uint`).
fn short_counts<S: Real>(model: &Model<S>) -> bool {
    model.faces.iter().map(<[u32]>::len).max().unwrap_or(0) <= 255
}

/// Writes the header of `model` with its attributes and faces, declaring `vertices`
/// vertices (the model's own count, or that of a file written a chunk at a time).
pub(crate) fn write_header<S: Real, W: Write>(
    w: &mut W,
    model: &Model<S>,
    vertices: u64,
    encoding: PlyEncoding,
) -> Result<(), IoError> {
    let cloud = &model.points;
    for s in cloud.scalars() {
        check_scalar_name(&s.name, &RESERVED)?;
    }
    let real = if S::NAME == "f32" {
        type_name(ScalarType::F32)
    } else {
        type_name(ScalarType::F64)
    };
    let count_type = if short_counts(model) { "uchar" } else { "uint" };
    let index_type = match model.faces.max_index() {
        Some(m) if m > i32::MAX as u32 => "uint",
        _ => "int",
    };

    let mut h = String::new();
    h.push_str("ply\n");
    h.push_str(&format!("format {} 1.0\n", encoding.name()));
    h.push_str("comment written by pss-io\n");
    h.push_str(&format!("element vertex {vertices}\n"));
    for n in ["x", "y", "z"] {
        h.push_str(&format!("property {real} {n}\n"));
    }
    if cloud.normals().is_some() {
        for n in ["nx", "ny", "nz"] {
            h.push_str(&format!("property {real} {n}\n"));
        }
    }
    if cloud.colors().is_some() {
        for n in ["red", "green", "blue"] {
            h.push_str(&format!("property uchar {n}\n"));
        }
    }
    if cloud.confidence().is_some() {
        h.push_str(&format!("property {real} confidence\n"));
    }
    for s in cloud.scalars() {
        h.push_str(&format!("property {real} {}\n", s.name));
    }
    if !model.faces.is_empty() {
        h.push_str(&format!("element face {}\n", model.faces.len()));
        h.push_str(&format!(
            "property list {count_type} {index_type} vertex_indices\n"
        ));
    }
    h.push_str("end_header\n");
    w.write_all(h.as_bytes())?;
    Ok(())
}

/// Writes the vertices of `cloud`, in the order of the properties [`write_header`] names.
pub(crate) fn write_vertices<S: Real, W: Write>(
    w: &mut W,
    cloud: &PointCloud<S>,
    encoding: PlyEncoding,
) -> Result<(), IoError> {
    let mut sink = Sink {
        w,
        encoding,
        line_start: true,
    };
    let (normals, colors, confidence) = (cloud.normals(), cloud.colors(), cloud.confidence());
    for (i, p) in cloud.positions().iter().enumerate() {
        for &x in p.coords.iter() {
            sink.real(x)?;
        }
        if let Some(n) = normals {
            for &x in n[i].iter() {
                sink.real(x)?;
            }
        }
        if let Some(c) = colors {
            for &x in &c[i] {
                sink.u8(x)?;
            }
        }
        if let Some(c) = confidence {
            sink.real(c[i])?;
        }
        for s in cloud.scalars() {
            sink.real(s.values[i])?;
        }
        sink.end_line()?;
    }
    Ok(())
}

/// Writes the faces of `model`.
fn write_faces<S: Real, W: Write>(
    w: &mut W,
    model: &Model<S>,
    encoding: PlyEncoding,
) -> Result<(), IoError> {
    let short = short_counts(model);
    let mut sink = Sink {
        w,
        encoding,
        line_start: true,
    };
    for face in model.faces.iter() {
        if short {
            sink.u8(face.len() as u8)?;
        } else {
            sink.u32(face.len() as u32)?;
        }
        for &v in face {
            sink.u32(v)?;
        }
        sink.end_line()?;
    }
    Ok(())
}
