//! XYZ: one point a line, `x y z` or `x y z nx ny nz`, separated by whitespace or commas.
//! Blank lines and `#` comments are skipped; every data line must have the column count
//! of the first.

use std::fs::File;
use std::io::{Read, Write};
use std::path::Path;

use pss_core::{PointCloud, Polygons, Real};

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

/// The state of an XYZ parse: the column count of the first data line, and the points.
struct Parse<S: Real> {
    builder: Option<CloudBuilder<S>>,
    width: usize,
}

impl<S: Real> Parse<S> {
    fn new() -> Self {
        Parse {
            builder: None,
            width: 0,
        }
    }

    /// Parses the data lines of `lines`, reserving room for `capacity` points at the first.
    fn lines(
        &mut self,
        lines: &mut Lines<'_>,
        capacity: usize,
        progress: &mut Progress,
    ) -> Result<(), IoError> {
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
            let b = match &mut self.builder {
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
                    self.width = n;
                    let layout = Layout {
                        normals: n == 6,
                        ..Default::default()
                    };
                    self.builder.insert(CloudBuilder::new(layout, capacity))
                }
            };
            if n != self.width {
                return Err(IoError::parse(
                    at,
                    format!(
                        "expected {} columns like the first line, found {}",
                        self.width,
                        columns(line).count()
                    ),
                ));
            }
            let mut v = b.blank();
            v.position.copy_from_slice(&values[..3]);
            if self.width == 6 {
                v.normal.copy_from_slice(&values[3..]);
            }
            b.push(&v, at);
            progress.at(lines.offset());
        }
        Ok(())
    }

    /// The points parsed so far and how many were dropped, leaving the column count for
    /// the next lines.
    fn take(&mut self) -> Result<(PointCloud<S>, usize), IoError> {
        let layout = Layout {
            normals: self.width == 6,
            ..Default::default()
        };
        let builder = match self.builder.take() {
            Some(b) => {
                self.builder = Some(CloudBuilder::new(layout, 0));
                b
            }
            None => CloudBuilder::new(Layout::default(), 0),
        };
        let dropped = builder.dropped();
        Ok((builder.finish(Polygons::new())?.points, dropped))
    }
}

/// Reads an XYZ file.
pub(crate) fn read<S: Real>(bytes: &[u8], progress: &mut Progress) -> Result<Loaded<S>, IoError> {
    let text = crate::text::utf8(bytes, 1)?;
    let mut lines = Lines::new(text, 0, 1);
    let mut parse = Parse::<S>::new();
    // At least 6 bytes a point ("0 0 0\n").
    parse.lines(&mut lines, text.len() / 6, progress)?;
    let width = parse.width;
    let (points, dropped) = parse.take()?;
    let mut info = FileInfo::new(Format::Xyz, "ascii", bytes.len() as u64);
    info.vertex_properties = ["x", "y", "z", "nx", "ny", "nz"][..width.max(3)]
        .iter()
        .map(|s| s.to_string())
        .collect();
    info.dropped_non_finite = dropped;
    let model = Model {
        points,
        faces: Polygons::new(),
    };
    Ok(Loaded { model, info })
}

/// Reads an XYZ file a chunk of lines at a time, for inputs larger than memory: the same
/// points, errors and line numbers as [`read`].
pub(crate) struct XyzChunks<S: Real> {
    file: File,
    parse: Parse<S>,
    /// Bytes read after the last complete line.
    carry: Vec<u8>,
    /// The file offset and line number of `carry`'s start.
    offset: usize,
    line: usize,
    done: bool,
}

impl<S: Real> XyzChunks<S> {
    pub(crate) fn open(path: &Path) -> Result<Self, IoError> {
        Ok(XyzChunks {
            file: File::open(path).map_err(|e| IoError::io(path, e))?,
            parse: Parse::new(),
            carry: Vec::new(),
            offset: 0,
            line: 1,
            done: false,
        })
    }

    /// Whether the points carry normals: known once the first chunk is read.
    pub(crate) fn has_normals(&self) -> bool {
        self.parse.width == 6
    }

    /// The points of the next lines, about `max` of them, and how many were dropped for a
    /// non-finite value; `None` at the end.
    pub(crate) fn next_chunk(
        &mut self,
        max: usize,
    ) -> Result<Option<(PointCloud<S>, usize)>, IoError> {
        if self.done {
            return Ok(None);
        }
        // About 40 bytes a line of six values.
        let want = self.carry.len() + max.max(1).saturating_mul(40).max(1 << 16);
        let start = self.carry.len();
        self.carry.resize(want, 0);
        let mut filled = start;
        while filled < want {
            match self.file.read(&mut self.carry[filled..]) {
                Ok(0) => break,
                Ok(k) => filled += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(IoError::Io {
                        path: None,
                        source: e,
                    });
                }
            }
        }
        let end_of_file = filled < want;
        self.carry.truncate(filled);
        let cut = if end_of_file {
            self.done = true;
            filled
        } else {
            match self.carry.iter().rposition(|&b| b == b'\n') {
                Some(k) => k + 1,
                // A line longer than the block: read on.
                None => return self.next_chunk(max.saturating_mul(2)),
            }
        };
        let text = crate::text::utf8(&self.carry[..cut], self.line)?;
        let mut lines = Lines::new(text, self.offset, self.line);
        let mut none = |_, _| {};
        let mut progress = Progress::new(&mut none, 0);
        self.parse.lines(&mut lines, max, &mut progress)?;
        self.line += text.bytes().filter(|&b| b == b'\n').count();
        self.offset += cut;
        self.carry.drain(..cut);
        Ok(Some(self.parse.take()?))
    }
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
