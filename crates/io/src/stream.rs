//! Point sets larger than memory: the points of a file a chunk at a time
//! ([`PointChunks`]), and a file written a chunk at a time ([`PointChunkWriter`]).
//!
//! A chunked read yields the same points, in the same order and with the same values, as
//! [`crate::read`] of the whole file, and a chunked write the same bytes as
//! [`crate::write`] of the whole model: a program may stream where it would run out of
//! memory and get the result it would have got in memory.
//!
//! | format | chunked read | memory of a chunked read | chunked write |
//! |---|---|---|---|
//! | PLY, binary, vertices first with scalar properties | yes | a chunk | yes (any encoding) |
//! | XYZ | yes | a chunk | yes |
//! | PCD, `DATA ascii` or `binary` | yes | a chunk | no |
//! | PCD, `DATA binary_compressed` | yes | its decompressed block and a chunk | no |
//! | LAS and LAZ (the point formats [`crate::read`] reads) | yes | a chunk | no |
//!
//! Others are an [`IoError::Unsupported`] that says so: OFF, OBJ, ascii PLY, a PLY whose
//! vertices are not first or have list properties, a scan set. A chunk of `n` points
//! takes the memory of its [`PointCloud`] and of at most its `n` records as stored (LAS:
//! at most 4 MiB of them), besides a reader's buffer of about a MiB (and, for LAZ, the
//! decompressor's chunk table).
//!
//! A PCD `binary_compressed` file is one LZF block, which cannot be decompressed in parts:
//! the first chunk reads the compressed block and decompresses it whole, and the
//! decompressed block (POINTS times the record size: 12 bytes a point for `x y z` in
//! `float`) is held until the last chunk is handed out; while it decompresses, the
//! compressed block is held too. Opening such a file reads its header only.
//!
//! Where a file's length shows, on opening, that it is too short for the binary records its
//! header declares (binary PCD, LAS), [`PointChunks::open`] fails with the error of a whole
//! read; other ends (ascii data, LAZ, a file cut while it is read) are errors of the chunk
//! that meets them, with the line or byte where the data ends.
//!
//! Chunks carry every vertex attribute a whole read gives (positions, normals, colours,
//! confidence, scalars: a PCD's other fields, a LAS file's intensity);
//! [`PointChunks::left_out`] lists what a file holds beyond its vertices (faces).

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use pss_core::{PointCloud, Polygons, Real};

use crate::error::IoError;
use crate::format::{Format, detect_format};
use crate::las::LasChunks;
use crate::model::Model;
use crate::pcd::PcdChunks;
use crate::ply::{self, PlyChunks, PlyEncoding};
use crate::xyz::XyzChunks;
use crate::{HEAD, TempOutput, WriteOptions};

enum Source<S: Real> {
    Ply(PlyChunks),
    Xyz(XyzChunks<S>),
    Pcd(PcdChunks),
    Las(LasChunks),
}

/// The points of a PLY, XYZ, PCD or LAS/LAZ file, read a chunk at a time.
pub struct PointChunks<S: Real> {
    source: Source<S>,
    path: PathBuf,
    format: Format,
    dropped: usize,
}

impl<S: Real> PointChunks<S> {
    /// Opens `path` for a chunked read. Fails where the format cannot be streamed (with
    /// the reason), on a malformed header, and where a file's length is known to fall
    /// short of the binary records its header declares (binary PCD, LAS), with the error
    /// a whole read gives.
    pub fn open(path: &Path) -> Result<Self, IoError> {
        let mut head = Vec::with_capacity(HEAD);
        {
            use std::io::Read;
            let file = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
            file.take(HEAD as u64)
                .read_to_end(&mut head)
                .map_err(|e| IoError::io(path, e))?;
        }
        let format = detect_format(path, &head)?;
        let source = match format {
            Format::Ply => Source::Ply(PlyChunks::open(path)?),
            Format::Xyz => Source::Xyz(XyzChunks::open(path)?),
            Format::Pcd => Source::Pcd(PcdChunks::open(path)?),
            Format::Las => Source::Las(LasChunks::open(path)?),
            other => {
                return Err(IoError::unsupported(format!(
                    "{} files are not read in chunks (binary PLY, XYZ, PCD and LAS/LAZ are)",
                    other
                ))
                .with_path(path));
            }
        };
        Ok(PointChunks {
            source,
            path: path.to_path_buf(),
            format,
            dropped: 0,
        })
    }

    /// The file's format.
    pub fn format(&self) -> Format {
        self.format
    }

    /// The point count the file declares, where its header does (PLY, PCD, LAS): the
    /// points the chunks hold in all, but for those dropped for a non-finite value.
    pub fn declared_points(&self) -> Option<u64> {
        match &self.source {
            Source::Ply(p) => Some(p.declared()),
            Source::Xyz(_) => None,
            Source::Pcd(p) => Some(p.declared()),
            Source::Las(l) => Some(l.declared()),
        }
    }

    /// Whether the points carry normals; for XYZ, known after the first chunk.
    pub fn has_normals(&self) -> bool {
        match &self.source {
            Source::Ply(p) => p.has_normals(),
            Source::Xyz(x) => x.has_normals(),
            Source::Pcd(p) => p.has_normals(),
            Source::Las(_) => false,
        }
    }

    /// What the file holds that the chunks do not carry but a whole read would: faces.
    /// (Vertex attributes, colours, confidence and scalars, come with the chunks.)
    pub fn left_out(&self) -> Vec<String> {
        match &self.source {
            // Other elements (the range grids of raw scans) are skipped by the whole read
            // too.
            Source::Ply(p) => p
                .later
                .iter()
                .filter(|(name, n)| *n > 0 && name == "face")
                .map(|(_, n)| format!("{n} faces"))
                .collect(),
            // Point formats: nothing but points. (The fields a whole PCD read skips,
            // padding and a second colour, are skipped by the chunks too.)
            Source::Xyz(_) | Source::Pcd(_) | Source::Las(_) => Vec::new(),
        }
    }

    /// The next chunk of about `max` points (exactly `max`, but for the last, in PLY, PCD
    /// and LAS, less those dropped), `None` after the last. Points with a NaN or infinite value are dropped, as
    /// [`crate::read`] drops them, and counted in [`Self::dropped_non_finite`].
    pub fn next_chunk(&mut self, max: usize) -> Result<Option<PointCloud<S>>, IoError> {
        let next = match &mut self.source {
            Source::Ply(p) => p.next_chunk::<S>(max),
            Source::Xyz(x) => x.next_chunk(max),
            Source::Pcd(p) => p.next_chunk::<S>(max),
            Source::Las(l) => l.next_chunk::<S>(max),
        }
        .map_err(|e| e.with_path(&self.path))?;
        Ok(next.map(|(points, dropped)| {
            self.dropped += dropped;
            points
        }))
    }

    /// The points dropped so far for a NaN or infinite value.
    pub fn dropped_non_finite(&self) -> usize {
        self.dropped
    }
}

/// A PLY or XYZ file of a known number of points, written a chunk at a time to a
/// temporary file that [`PointChunkWriter::finish`] renames into place: the bytes that
/// [`crate::write`] writes for the whole model.
pub struct PointChunkWriter {
    out: Option<BufWriter<TempOutput>>,
    path: PathBuf,
    format: Format,
    encoding: PlyEncoding,
    expected: u64,
    written: u64,
    attributes: Vec<String>,
}

impl Write for TempOutput {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file().write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file().flush()
    }
}

impl PointChunkWriter {
    /// Starts a file at `path` (its format from the extension) for `points` points of
    /// `S` with the attributes of `template` (normals, colours, confidence and scalars, by
    /// name; its points are not written). Fails where the format cannot hold them: XYZ
    /// holds normals only.
    pub fn create<S: Real>(
        path: &Path,
        points: u64,
        template: &PointCloud<S>,
        options: &WriteOptions,
    ) -> Result<Self, IoError> {
        let format = Format::from_path(path).ok_or_else(|| {
            IoError::unsupported("cannot tell the format to write from the file's extension")
                .with_path(path)
        })?;
        if !matches!(format, Format::Ply | Format::Xyz) {
            return Err(IoError::unsupported(format!(
                "{format} files are not written in chunks (PLY and XYZ are)"
            ))
            .with_path(path));
        }
        let attributes = template.attribute_names();
        let beyond_xyz: Vec<&String> = attributes.iter().filter(|a| *a != "normal").collect();
        if format == Format::Xyz && !beyond_xyz.is_empty() {
            return Err(IoError::unsupported(format!(
                "XYZ holds positions and normals only, and {} would be lost",
                beyond_xyz
                    .iter()
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
            .with_path(path));
        }
        let mut out = BufWriter::with_capacity(1 << 20, TempOutput::create(path)?);
        if format == Format::Ply {
            let header = Model {
                points: template.clone(),
                faces: Polygons::new(),
            };
            ply::write_header(&mut out, &header, points, options.ply_encoding)
                .map_err(|e| e.with_path(path))?;
        }
        Ok(PointChunkWriter {
            out: Some(out),
            path: path.to_path_buf(),
            format,
            encoding: options.ply_encoding,
            expected: points,
            written: 0,
            attributes,
        })
    }

    /// Appends `chunk`, which must carry the template's attributes.
    pub fn write<S: Real>(&mut self, chunk: &PointCloud<S>) -> Result<(), IoError> {
        let attributes = chunk.attribute_names();
        if attributes != self.attributes {
            return Err(IoError::invalid(format!(
                "a chunk with attributes [{}] in a file declared with [{}]",
                attributes.join(", "),
                self.attributes.join(", ")
            ))
            .with_path(&self.path));
        }
        if self.written + chunk.len() as u64 > self.expected {
            return Err(IoError::invalid(format!(
                "more than the {} points declared",
                self.expected
            ))
            .with_path(&self.path));
        }
        let out = self.out.as_mut().expect("present until finish");
        let result = match self.format {
            Format::Ply => ply::write_vertices(out, chunk, self.encoding),
            _ => crate::xyz::write(
                out,
                &Model {
                    points: chunk.clone(),
                    faces: Polygons::new(),
                },
            ),
        };
        result.map_err(|e| e.with_path(&self.path))?;
        self.written += chunk.len() as u64;
        Ok(())
    }

    /// Checks that every declared point was written, then syncs the file and renames it
    /// into place. Dropped before, the writer removes its temporary file and leaves the
    /// target as it was.
    pub fn finish(mut self) -> Result<(), IoError> {
        if self.written != self.expected {
            return Err(IoError::invalid(format!(
                "{} of the {} points declared were written",
                self.written, self.expected
            ))
            .with_path(&self.path));
        }
        let out = self.out.take().expect("present until finish");
        let out = out
            .into_inner()
            .map_err(|e| IoError::io(&self.path, e.into_error()))?;
        out.commit()
    }
}
