//! Stanford scan sets: a `.conf` file that lists range scans and the rigid motion of each.
//!
//! Lines are `bmesh FILE tx ty tz qx qy qz qw` (`camera` lines are ignored, `#` starts a
//! comment). Each FILE is read relative to the `.conf`'s folder, moved by
//! p' = R(q)ᵀ·p + t, and the scans are concatenated in order.
//!
//! About the rotation: q = (qx, qy, qz, qw) is a quaternion with the scalar last, and
//! scanalyze, which wrote these files, stores the rotation of the *frame* (a passive
//! rotation), so the points turn by its inverse, R(q)ᵀ = R(q̄): with R(q)ᵀ the overlapping
//! scans of the bunny coincide to the scanner's noise, with R(q) they do not. The test
//! `scan_set_scans_coincide` keeps it so.

use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use pss_core::Real;

use crate::error::{IoError, Location};
use crate::model::{FileInfo, Loaded, Model};
use crate::progress::Progress;
use crate::text::{Lines, bad_number};
use crate::{Format, detect_format};

/// One scan of a scan set.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanEntry {
    /// The scan's file name, relative to the `.conf`'s folder.
    pub file: String,
    /// The translation t.
    pub translation: [f64; 3],
    /// The quaternion (qx, qy, qz, qw), scalar last, as in the file.
    pub rotation: [f64; 4],
}

impl ScanEntry {
    /// The rigid motion that puts the scan in place: p ↦ R(q)ᵀ·p + t, in `S` (see the
    /// module's notes on the convention).
    pub fn isometry<S: Real>(&self) -> Isometry3<S> {
        let [x, y, z, w] = self.rotation.map(S::of_f64);
        let t = self.translation.map(S::of_f64);
        Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)).inverse(),
        )
    }
}

/// Parses the text of a `.conf` file into its scans.
pub fn parse_conf(bytes: &[u8]) -> Result<Vec<ScanEntry>, IoError> {
    let text = crate::text::utf8(bytes, 1)?;
    let mut lines = Lines::new(text, 0, 1);
    let mut scans = Vec::new();
    while let Some(line) = lines.next_data_line(Some('#')) {
        let at = lines.at();
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        match words[0] {
            "camera" => {}
            "bmesh" | "mesh" => {
                if words.len() != 9 {
                    return Err(IoError::parse(
                        at,
                        "expected `bmesh FILE tx ty tz qx qy qz qw`",
                    ));
                }
                let mut v = [0.0f64; 7];
                for (x, t) in v.iter_mut().zip(&words[2..]) {
                    *x = t
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| bad_number(at, "transform", t))?;
                }
                let norm = v[3..].iter().map(|x| x * x).sum::<f64>().sqrt();
                if norm <= 1e-9 {
                    return Err(IoError::parse(at, "the rotation quaternion is zero"));
                }
                scans.push(ScanEntry {
                    file: words[1].to_string(),
                    translation: [v[0], v[1], v[2]],
                    rotation: [v[3], v[4], v[5], v[6]],
                });
            }
            other => {
                let shown: String = other.chars().take(30).collect();
                return Err(IoError::parse(
                    at,
                    format!("unknown scan-set keyword `{shown}`"),
                ));
            }
        }
    }
    if scans.is_empty() {
        return Err(IoError::parse(
            Location::Line(lines.line().max(1)),
            "the scan set lists no `bmesh` scans",
        ));
    }
    Ok(scans)
}

/// Reads the scan set whose `.conf` at `path` holds `conf`.
pub(crate) fn read<S: Real>(
    path: &Path,
    conf: &[u8],
    report: &mut dyn FnMut(u64, u64),
) -> Result<Loaded<S>, IoError> {
    let scans = parse_conf(conf).map_err(|e| e.with_path(path))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let files: Vec<_> = scans.iter().map(|s| dir.join(&s.file)).collect();
    let mut total = conf.len() as u64;
    for f in &files {
        total += std::fs::metadata(f).map_err(|e| IoError::io(f, e))?.len();
    }
    let mut progress = Progress::new(report, total);
    let mut base = conf.len() as u64;
    let mut info = FileInfo::new(Format::ScanSet, "", total);
    let mut model = Model::<S>::default();
    let mut encodings: Vec<String> = Vec::new();
    for (scan, file) in scans.iter().zip(&files) {
        let bytes = std::fs::read(file).map_err(|e| IoError::io(file, e))?;
        let format = detect_format(file, &bytes[..bytes.len().min(512)])?;
        if format == Format::ScanSet {
            return Err(
                IoError::unsupported("a scan set cannot list another scan set").with_path(file),
            );
        }
        progress.start_file(base);
        let mut part: Loaded<S> =
            crate::parse(bytes.into(), format, &mut progress).map_err(|e| e.with_path(file))?;
        base += part.info.bytes;
        part.model.points.transform(&scan.isometry::<S>());
        append(&mut model, &part.model);
        if info.vertex_properties.is_empty() {
            info.vertex_properties = part.info.vertex_properties;
        }
        info.dropped_non_finite += part.info.dropped_non_finite;
        for s in part.info.skipped_elements {
            if !info.skipped_elements.contains(&s) {
                info.skipped_elements.push(s);
            }
        }
        if !encodings.contains(&part.info.encoding) {
            encodings.push(part.info.encoding);
        }
    }
    info.encoding = encodings.join("+");
    progress.finish();
    Ok(Loaded { model, info })
}

/// Appends `part` to `model`, shifting its face indices past the points already there.
fn append<S: Real>(model: &mut Model<S>, part: &Model<S>) {
    let offset = model.points.len() as u32;
    let mut shifted = Vec::new();
    for f in part.faces.iter() {
        shifted.clear();
        shifted.extend(f.iter().map(|&i| i + offset));
        model.faces.push(&shifted);
    }
    model.points.append(&part.points);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_bmesh_lines_and_rejects_others() {
        let s = parse_conf(b"camera 1 2 3 0 0 0 1\r\nbmesh a.ply 1 2 3 0 0 0 1\n\n# c\nbmesh b.ply 0 0 0 0 0 1 0\n").unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].translation, [1.0, 2.0, 3.0]);
        // A half turn about z is its own inverse.
        let p = s[1].isometry::<f64>() * pss_core::Point3::new(1.0, 0.0, 0.0);
        assert!((p - pss_core::Point3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        // A quarter turn about z, q = (0, 0, sin 45°, cos 45°), turns the points by -90°.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let e = ScanEntry {
            file: String::new(),
            translation: [0.0; 3],
            rotation: [0.0, 0.0, h, h],
        };
        let p = e.isometry::<f64>() * pss_core::Point3::new(1.0, 0.0, 0.0);
        assert!(
            (p - pss_core::Point3::new(0.0, -1.0, 0.0)).norm() < 1e-12,
            "{p}"
        );
        let e = parse_conf(b"bmesh a.ply 1 2 3 0 0 0\n").unwrap_err();
        assert!(e.to_string().starts_with("line 1: expected"), "{e}");
        assert!(parse_conf(b"bmesh a.ply 1 2 3 0 0 0 0\n").is_err());
        assert!(parse_conf(b"camera 0\n").is_err());
        assert!(parse_conf(b"frob\n").is_err());
    }
}
