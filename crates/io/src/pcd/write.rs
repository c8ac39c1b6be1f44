//! The PCD writer: x y z, normals, packed rgb, confidence and scalars, in any of the three
//! encodings.

use std::io::Write;

use pss_core::Real;

use super::header::PcdEncoding;
use super::lzf;
use crate::error::IoError;
use crate::model::Model;
use crate::ply::check_scalar_name;

/// Field names the reader maps to something other than a scalar.
const RESERVED: [&str; 10] = [
    "x",
    "y",
    "z",
    "normal_x",
    "normal_y",
    "normal_z",
    "rgb",
    "rgba",
    "confidence",
    "_",
];

/// One column to write: a real per point, or the packed colours.
enum Column<'a, S> {
    Real(Vec<S>),
    Borrowed(&'a [S]),
    Rgb(&'a [[u8; 3]]),
}

impl<S: Real> Column<'_, S> {
    fn size(&self) -> usize {
        match self {
            Column::Rgb(_) => 4,
            _ if S::NAME == "f32" => 4,
            _ => 8,
        }
    }

    /// Appends point `i`'s value, little-endian.
    fn push_bytes(&self, i: usize, out: &mut Vec<u8>) {
        let real = |v: S, out: &mut Vec<u8>| {
            if S::NAME == "f32" {
                out.extend_from_slice(&v.as_f32().to_le_bytes());
            } else {
                out.extend_from_slice(&v.as_f64().to_le_bytes());
            }
        };
        match self {
            Column::Real(v) => real(v[i], out),
            Column::Borrowed(v) => real(v[i], out),
            Column::Rgb(c) => out.extend_from_slice(&packed(c[i]).to_le_bytes()),
        }
    }

    fn write_text<W: Write>(&self, i: usize, w: &mut W) -> std::io::Result<()> {
        match self {
            Column::Real(v) => write!(w, "{}", v[i]),
            Column::Borrowed(v) => write!(w, "{}", v[i]),
            Column::Rgb(c) => write!(w, "{}", packed(c[i])),
        }
    }
}

fn packed(c: [u8; 3]) -> u32 {
    u32::from(c[0]) << 16 | u32::from(c[1]) << 8 | u32::from(c[2])
}

/// Writes the points of `model` as PCD v0.7 (faces have no place in PCD and are not
/// written). Colours go in a packed `rgb` field of type `U 4`.
pub(crate) fn write<S: Real, W: Write>(
    w: &mut W,
    model: &Model<S>,
    encoding: PcdEncoding,
) -> Result<(), IoError> {
    let cloud = &model.points;
    for s in cloud.scalars() {
        check_scalar_name(&s.name, &RESERVED)?;
    }
    let mut names: Vec<&str> = Vec::new();
    let mut columns: Vec<Column<S>> = Vec::new();
    for (a, name) in ["x", "y", "z"].into_iter().enumerate() {
        names.push(name);
        columns.push(Column::Real(
            cloud.positions().iter().map(|p| p[a]).collect(),
        ));
    }
    if let Some(n) = cloud.normals() {
        for (a, name) in ["normal_x", "normal_y", "normal_z"].into_iter().enumerate() {
            names.push(name);
            columns.push(Column::Real(n.iter().map(|v| v[a]).collect()));
        }
    }
    if let Some(c) = cloud.colors() {
        names.push("rgb");
        columns.push(Column::Rgb(c));
    }
    if let Some(c) = cloud.confidence() {
        names.push("confidence");
        columns.push(Column::Borrowed(c));
    }
    for s in cloud.scalars() {
        names.push(&s.name);
        columns.push(Column::Borrowed(&s.values));
    }
    let sizes: Vec<String> = columns.iter().map(|c| c.size().to_string()).collect();
    let types: Vec<&str> = columns
        .iter()
        .map(|c| {
            if matches!(c, Column::Rgb(_)) {
                "U"
            } else {
                "F"
            }
        })
        .collect();
    let n = cloud.len();
    writeln!(
        w,
        "# .PCD v0.7 - Point Cloud Data file format (written by pss-io)"
    )?;
    writeln!(w, "VERSION 0.7")?;
    writeln!(w, "FIELDS {}", names.join(" "))?;
    writeln!(w, "SIZE {}", sizes.join(" "))?;
    writeln!(w, "TYPE {}", types.join(" "))?;
    writeln!(w, "COUNT {}", vec!["1"; names.len()].join(" "))?;
    writeln!(w, "WIDTH {n}")?;
    writeln!(w, "HEIGHT 1")?;
    writeln!(w, "VIEWPOINT 0 0 0 1 0 0 0")?;
    writeln!(w, "POINTS {n}")?;
    writeln!(w, "DATA {}", encoding.name())?;
    match encoding {
        PcdEncoding::Ascii => {
            for i in 0..n {
                for (k, c) in columns.iter().enumerate() {
                    if k > 0 {
                        w.write_all(b" ")?;
                    }
                    c.write_text(i, w)?;
                }
                writeln!(w)?;
            }
        }
        PcdEncoding::Binary => {
            let mut record = Vec::new();
            for i in 0..n {
                record.clear();
                for c in &columns {
                    c.push_bytes(i, &mut record);
                }
                w.write_all(&record)?;
            }
        }
        PcdEncoding::BinaryCompressed => {
            // Field by field (all x, then all y...), as PCL lays it out, then LZF.
            let mut data = Vec::with_capacity(n * columns.iter().map(Column::size).sum::<usize>());
            for c in &columns {
                for i in 0..n {
                    c.push_bytes(i, &mut data);
                }
            }
            let packed = lzf::compress(&data);
            let too_big =
                || IoError::invalid("the cloud is too large for binary_compressed PCD (4 GiB)");
            let packed_len = u32::try_from(packed.len()).map_err(|_| too_big())?;
            let data_len = u32::try_from(data.len()).map_err(|_| too_big())?;
            w.write_all(&packed_len.to_le_bytes())?;
            w.write_all(&data_len.to_le_bytes())?;
            w.write_all(&packed)?;
        }
    }
    Ok(())
}
