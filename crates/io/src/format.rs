//! The formats, and how a file's format is recognised.

use std::fmt;
use std::path::Path;

use crate::IoError;

/// A file format that pss-io reads (and, except [`Format::Las`] and [`Format::ScanSet`],
/// writes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// Stanford PLY, ascii or binary of either byte order: `.ply`.
    Ply,
    /// Geomview OFF with its COFF, NOFF and CNOFF variants: `.off`.
    Off,
    /// Wavefront OBJ, geometry only: `.obj`.
    Obj,
    /// Plain `x y z` or `x y z nx ny nz` rows: `.xyz`, `.pts`, `.txt`, `.csv`.
    Xyz,
    /// Point Cloud Library PCD v0.7: `.pcd`.
    Pcd,
    /// ASPRS LAS, or its LAZ compression (read only): `.las`, `.laz`.
    Las,
    /// A Stanford scan set: a `.conf` file listing range scans and their rigid motions
    /// (read only).
    ScanSet,
}

impl Format {
    /// Every format.
    pub const ALL: [Format; 7] = [
        Format::Ply,
        Format::Off,
        Format::Obj,
        Format::Xyz,
        Format::Pcd,
        Format::Las,
        Format::ScanSet,
    ];

    /// The format a file extension stands for (case-insensitive, without the dot).
    pub fn from_extension(ext: &str) -> Option<Format> {
        Some(match ext.to_ascii_lowercase().as_str() {
            "ply" => Format::Ply,
            "off" => Format::Off,
            "obj" => Format::Obj,
            "xyz" | "pts" | "txt" | "csv" => Format::Xyz,
            "pcd" => Format::Pcd,
            "las" | "laz" => Format::Las,
            "conf" => Format::ScanSet,
            _ => return None,
        })
    }

    /// The format of `path` by its extension alone.
    pub fn from_path(path: &Path) -> Option<Format> {
        path.extension()
            .and_then(|e| e.to_str())
            .and_then(Format::from_extension)
    }

    /// The usual extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Ply => "ply",
            Format::Off => "off",
            Format::Obj => "obj",
            Format::Xyz => "xyz",
            Format::Pcd => "pcd",
            Format::Las => "las",
            Format::ScanSet => "conf",
        }
    }

    /// True when pss-io can write the format.
    pub fn is_writable(self) -> bool {
        !matches!(self, Format::Las | Format::ScanSet)
    }

    /// True when the format can store faces.
    pub fn has_faces(self) -> bool {
        matches!(self, Format::Ply | Format::Off | Format::Obj)
    }

    /// The format that the first bytes of a file unambiguously announce, if any.
    fn from_magic(head: &[u8]) -> Option<Format> {
        if head.starts_with(b"ply\n") || head.starts_with(b"ply\r\n") {
            return Some(Format::Ply);
        }
        if head.starts_with(b"LASF") {
            return Some(Format::Las);
        }
        if head.starts_with(b"# .PCD") {
            return Some(Format::Pcd);
        }
        let first = first_word(head);
        match first {
            "OFF" | "COFF" | "NOFF" | "CNOFF" | "NCOFF" | "STOFF" | "STCOFF" | "STNOFF" => {
                Some(Format::Off)
            }
            "VERSION" => Some(Format::Pcd),
            _ => None,
        }
    }

    /// A guess from the content of a text file without magic: OBJ keywords, a scan set's
    /// `bmesh` lines, or rows of numbers.
    fn from_text(head: &[u8]) -> Option<Format> {
        let text = String::from_utf8_lossy(head);
        for line in text.lines().map(str::trim) {
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let word = line.split_ascii_whitespace().next().unwrap_or("");
            return match word {
                "v" | "vn" | "vt" | "f" | "o" | "g" | "mtllib" | "usemtl" | "s" => {
                    Some(Format::Obj)
                }
                "bmesh" | "camera" => Some(Format::ScanSet),
                w if w.trim_end_matches(',').parse::<f64>().is_ok() => Some(Format::Xyz),
                _ => None,
            };
        }
        None
    }
}

fn first_word(head: &[u8]) -> &str {
    let end = head
        .iter()
        .position(|b| b.is_ascii_whitespace())
        .unwrap_or(head.len());
    std::str::from_utf8(&head[..end]).unwrap_or("")
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Ply => "PLY",
            Format::Off => "OFF",
            Format::Obj => "OBJ",
            Format::Xyz => "XYZ",
            Format::Pcd => "PCD",
            Format::Las => "LAS",
            Format::ScanSet => "scan set",
        })
    }
}

/// The format of a file from its path and its first bytes (a few hundred are plenty).
///
/// A magic number at the start (`ply`, `OFF`, `# .PCD`, `LASF`) wins: a `.txt` that starts
/// with `ply` is PLY. Otherwise the extension decides, and without a known extension the
/// content is guessed (OBJ keywords, `bmesh` lines, rows of numbers).
pub fn detect_format(path: &Path, head: &[u8]) -> Result<Format, IoError> {
    if let Some(f) = Format::from_magic(head) {
        return Ok(f);
    }
    if let Some(f) = Format::from_path(path) {
        return Ok(f);
    }
    Format::from_text(head).ok_or_else(|| {
        IoError::unsupported("unknown format: no known extension and no recognisable content")
            .with_path(path)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magic_first_then_extension_then_content() {
        let p = Path::new;
        assert_eq!(
            detect_format(p("a.ply"), b"ply\nformat").unwrap(),
            Format::Ply
        );
        assert_eq!(
            detect_format(p("a.txt"), b"ply\r\nformat").unwrap(),
            Format::Ply
        );
        assert_eq!(
            detect_format(p("a.xyz"), b"OFF\n3 1 0").unwrap(),
            Format::Off
        );
        assert_eq!(detect_format(p("a"), b"LASF....").unwrap(), Format::Las);
        assert_eq!(detect_format(p("a"), b"# .PCD v0.7").unwrap(), Format::Pcd);
        assert_eq!(detect_format(p("a.LAZ"), b"").unwrap(), Format::Las);
        assert_eq!(detect_format(p("a.conf"), b"").unwrap(), Format::ScanSet);
        assert_eq!(
            detect_format(p("a"), b"# c\nv 1 2 3\n").unwrap(),
            Format::Obj
        );
        assert_eq!(
            detect_format(p("a"), b"bmesh a.ply 0").unwrap(),
            Format::ScanSet
        );
        assert_eq!(detect_format(p("a"), b"1.0, 2 3\n").unwrap(), Format::Xyz);
        assert!(detect_format(p("a.bin"), b"\x00\x01").is_err());
        for f in Format::ALL {
            assert_eq!(Format::from_extension(f.extension()), Some(f));
        }
    }
}
