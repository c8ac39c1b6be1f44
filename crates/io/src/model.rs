//! What a reader produces and a writer consumes.

use pss_core::{PointCloud, Polygons, Real};

use crate::{Format, IoError};

/// A point cloud with optional faces (faces empty for pure point sets).
///
/// Face corners index into `points`. The fields are public, so a model can be inconsistent;
/// [`Model::validate`] checks it, and every writer calls it first.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Model<S: Real> {
    /// The points with their attributes.
    pub points: PointCloud<S>,
    /// The polygons, indexing into `points`.
    pub faces: Polygons,
}

impl<S: Real> Model<S> {
    /// A model of a point set without faces.
    pub fn from_points(points: PointCloud<S>) -> Self {
        Model {
            points,
            faces: Polygons::new(),
        }
    }

    /// Checks that every face corner names an existing point, naming the first one that
    /// does not: `face 3 refers to vertex 99 but there are 12 vertices`.
    pub fn validate(&self) -> Result<(), IoError> {
        let n = self.points.len();
        for (f, face) in self.faces.iter().enumerate() {
            if let Some(&bad) = face.iter().find(|&&i| i as usize >= n) {
                return Err(IoError::invalid(face_range_message(f, bad as u64, n)));
            }
        }
        Ok(())
    }
}

/// The message for a face corner past the last vertex.
pub(crate) fn face_range_message(face: usize, vertex: u64, vertices: usize) -> String {
    format!("face {face} refers to vertex {vertex} but there are {vertices} vertices")
}

/// What a reader learnt about a file besides its content.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileInfo {
    /// The format the file was read as.
    pub format: Format,
    /// The encoding within the format: `ascii`, `binary_little_endian`,
    /// `binary_big_endian` (PLY); `ascii`, `binary`, `binary_compressed` (PCD); `las`,
    /// `laz`; `ascii` for the text formats.
    pub encoding: String,
    /// The file's size in bytes (for a scan set: the `.conf` and all its scans).
    pub bytes: u64,
    /// The per-vertex properties, as named in the file (`x`, `nx`, `red`, `intensity`...).
    pub vertex_properties: Vec<String>,
    /// Points dropped because a coordinate or attribute was NaN or infinite.
    pub dropped_non_finite: usize,
    /// Elements or properties that were skipped: unknown PLY elements (`range_grid`),
    /// list properties of vertices (`vertex.NAME`), PCD padding fields.
    pub skipped_elements: Vec<String>,
    /// Data after everything the header declared, which the reader did not read: a PLY
    /// whose header declares fewer vertices than the file holds, bytes after a binary
    /// PLY's last element, lines after an OFF's last face. Where it starts and how much
    /// there is, in words (`"312 bytes after the declared elements, from byte 1024"`);
    /// `None` when the file ends where its header says. A caller may warn or refuse.
    pub surplus: Option<String>,
}

impl FileInfo {
    /// Info for a file of `format` in `encoding` with nothing dropped or skipped yet.
    pub(crate) fn new(format: Format, encoding: &str, bytes: u64) -> Self {
        FileInfo {
            format,
            encoding: encoding.to_string(),
            bytes,
            vertex_properties: Vec::new(),
            dropped_non_finite: 0,
            skipped_elements: Vec::new(),
            surplus: None,
        }
    }
}

/// A model read from a file, with what was learnt about the file.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded<S: Real> {
    /// The content.
    pub model: Model<S>,
    /// The file's format, encoding and what the reader dropped or skipped.
    pub info: FileInfo,
}

#[cfg(test)]
mod tests {
    use super::*;
    use pss_core::Point3;

    #[test]
    fn validate_names_the_bad_corner() {
        let cloud = PointCloud::new(vec![Point3::<f32>::origin(); 3]).unwrap();
        let mut m = Model::from_points(cloud);
        m.faces.push(&[0, 1, 2]);
        assert!(m.validate().is_ok());
        m.faces.push(&[0, 1, 7]);
        assert_eq!(
            m.validate().unwrap_err().to_string(),
            "face 1 refers to vertex 7 but there are 3 vertices"
        );
    }
}
