//! XYZ: one point a line, `x y z` or `x y z nx ny nz`, separated by whitespace or commas.
//! Blank lines and `#` comments are skipped; every data line must have the column count
//! of the first.

use std::io::Write;

use pss_core::Real;

use crate::Format;
use crate::builder::{CloudBuilder, Layout};
use crate::error::IoError;
use crate::model::{FileInfo, Loaded, Model};
use crate::progress::Progress;
use crate::text::{Lines, bad_number, parse_real};

fn columns(line: &str) -> impl Iterator<Item = &str> {
    line.split(|c: char| c == ',' || c.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
}

/// Reads an XYZ file.
pub(crate) fn read<S: Real>(bytes: &[u8], progress: &mut Progress) -> Result<Loaded<S>, IoError> {
    let text = crate::text::utf8(bytes, 1)?;
    let mut lines = Lines::new(text, 0, 1);
    let mut builder: Option<CloudBuilder<S>> = None;
    let mut width = 0;
    let mut values = [0.0f64; 6];
    while let Some(line) = lines.next_data_line(Some('#')) {
        let at = lines.at();
        let mut n = 0;
        for t in columns(line) {
            if n == 6 {
                n += 1;
                break;
            }
            values[n] = parse_real::<S>(t).ok_or_else(|| bad_number(at, "value", t))?;
            n += 1;
        }
        let b = match &mut builder {
            Some(b) => b,
            None => {
                if n != 3 && n != 6 {
                    return Err(IoError::parse(
                        at,
                        format!(
                            "expected 3 columns (x y z) or 6 (x y z nx ny nz), found {}",
                            columns(line).count()
                        ),
                    ));
                }
                width = n;
                let layout = Layout {
                    normals: n == 6,
                    ..Default::default()
                };
                // At least 6 bytes a point ("0 0 0\n").
                builder.insert(CloudBuilder::new(layout, text.len() / 6))
            }
        };
        if n != width {
            return Err(IoError::parse(
                at,
                format!(
                    "expected {width} columns like the first line, found {}",
                    columns(line).count()
                ),
            ));
        }
        let mut v = b.blank();
        v.position.copy_from_slice(&values[..3]);
        if width == 6 {
            v.normal.copy_from_slice(&values[3..]);
        }
        b.push(&v, at);
        progress.at(lines.offset());
    }
    let builder = builder.unwrap_or_else(|| CloudBuilder::new(Layout::default(), 0));
    let mut info = FileInfo::new(Format::Xyz, "ascii", bytes.len() as u64);
    info.vertex_properties = ["x", "y", "z", "nx", "ny", "nz"][..width.max(3)]
        .iter()
        .map(|s| s.to_string())
        .collect();
    info.dropped_non_finite = builder.dropped();
    let model = builder.finish(pss_core::Polygons::new())?;
    Ok(Loaded { model, info })
}

/// Writes the points of `model` as XYZ, with normals when it has them. Faces and other
/// attributes have no place in XYZ and are not written.
pub(crate) fn write<S: Real, W: Write>(w: &mut W, model: &Model<S>) -> Result<(), IoError> {
    let cloud = &model.points;
    let normals = cloud.normals();
    for (i, p) in cloud.positions().iter().enumerate() {
        write!(w, "{} {} {}", p.x, p.y, p.z)?;
        if let Some(n) = normals {
            write!(w, " {} {} {}", n[i].x, n[i].y, n[i].z)?;
        }
        writeln!(w)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read32(text: &str) -> Result<Loaded<f32>, IoError> {
        read(text.as_bytes(), &mut Progress::new(&mut |_, _| {}, 0))
    }

    #[test]
    fn commas_crlf_comments_and_normals() {
        let l = read32("# h\r\n1,2,3, 0,0,1\r\n\r\n4 5 6 0 1 0  \r\n").unwrap();
        assert_eq!(l.model.points.len(), 2);
        assert_eq!(l.model.points.normals().unwrap()[1].y, 1.0);
        assert_eq!(l.info.vertex_properties.len(), 6);
    }

    #[test]
    fn column_counts_must_agree() {
        let e = read32("1 2 3\n1 2 3 4 5 6\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 2: expected 3 columns like the first line, found 6"
        );
        assert!(read32("1 2\n").is_err());
        assert!(read32("1 2 3 4 5 6 7\n").is_err());
        let l = read32("1 2 3\nnan 2 3\n").unwrap();
        assert_eq!((l.model.points.len(), l.info.dropped_non_finite), (1, 1));
    }
}
