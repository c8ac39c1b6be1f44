//! The vertices of a binary PLY file, a chunk at a time, for inputs larger than memory.

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use pss_core::{PointCloud, Polygons, Real};

use super::decode::BinaryDecoder;
use super::header::{self, Element, PlyEncoding};
use super::read::{VertexPlan, read_vertices};
use crate::binary::ByteReader;
use crate::builder::CloudBuilder;
use crate::error::{IoError, Location};
use crate::progress::Progress;

/// The most header bytes looked at for `end_header`.
const MAX_HEADER: usize = 1 << 20;

/// Reads the vertex element of a binary PLY whose vertices come first and have scalar
/// properties only (a fixed record size), as [`super::read`] would, in chunks.
pub(crate) struct PlyChunks {
    file: BufReader<File>,
    element: Element,
    plan: VertexPlan,
    big_endian: bool,
    record: usize,
    /// Vertices read so far.
    next: u64,
    /// The file offset of vertex `next`.
    offset: u64,
    buffer: Vec<u8>,
    /// Elements after the vertices, with their counts: what a chunked read leaves out.
    pub(crate) later: Vec<(String, u64)>,
}

impl PlyChunks {
    pub(crate) fn open(path: &Path) -> Result<Self, IoError> {
        let mut file = File::open(path).map_err(|e| IoError::io(path, e))?;
        let mut head = Vec::new();
        (&mut file)
            .take(MAX_HEADER as u64)
            .read_to_end(&mut head)
            .map_err(|e| IoError::io(path, e))?;
        let header = header::parse(&head).map_err(|e| e.with_path(path))?;
        let unsupported = |why: &str| IoError::unsupported(why.to_string()).with_path(path);
        if header.encoding == PlyEncoding::Ascii {
            return Err(unsupported(
                "an ascii PLY is read whole; convert it to binary to stream it",
            ));
        }
        let Some(element) = header.elements.first().filter(|e| e.name == "vertex") else {
            return Err(unsupported(
                "the vertices are not the file's first element, so it cannot be streamed",
            ));
        };
        let plan = VertexPlan::new(element, &mut Vec::new()).map_err(|e| e.with_path(path))?;
        let Some(record) = plan.fixed_size() else {
            return Err(unsupported(
                "the vertices have list properties, so it cannot be streamed",
            ));
        };
        let later = header.elements[1..]
            .iter()
            .map(|e| (e.name.clone(), e.count))
            .collect();
        let offset = header.body_offset as u64;
        file.seek(SeekFrom::Start(offset))
            .map_err(|e| IoError::io(path, e))?;
        Ok(PlyChunks {
            file: BufReader::with_capacity(1 << 20, file),
            element: element.clone(),
            plan,
            big_endian: header.encoding == PlyEncoding::BinaryBigEndian,
            record,
            next: 0,
            offset,
            buffer: Vec::new(),
            later,
        })
    }

    /// The vertex count the header declares.
    pub(crate) fn declared(&self) -> u64 {
        self.element.count
    }

    /// Whether the vertices carry normals.
    pub(crate) fn has_normals(&self) -> bool {
        self.plan.layout.normals
    }

    /// The next up to `max` vertices (fewer at the end, `None` after it), and how many of
    /// them were dropped for a non-finite value. A file that ends before the declared
    /// count is an error at the byte where it ends.
    pub(crate) fn next_chunk<S: Real>(
        &mut self,
        max: usize,
    ) -> Result<Option<(PointCloud<S>, usize)>, IoError> {
        let left = self.element.count - self.next;
        if left == 0 {
            return Ok(None);
        }
        let n = left.min(max.max(1) as u64) as usize;
        self.buffer.resize(n * self.record, 0);
        let mut filled = 0;
        while filled < self.buffer.len() {
            match self.file.read(&mut self.buffer[filled..]) {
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
        let whole = (filled / self.record) as u64;
        if whole < n as u64 {
            let end = self.offset + filled as u64;
            return Err(IoError::parse(
                Location::Byte(end),
                format!(
                    "vertex {} of {}: the file ends here, before the vertices its header declares",
                    self.next + whole,
                    self.element.count
                ),
            ));
        }
        let mut builder = CloudBuilder::<S>::new(self.plan.layout.clone(), n);
        let mut none = |_, _| {};
        let mut progress = Progress::new(&mut none, 0);
        let mut dec = BinaryDecoder::new(ByteReader::new(&self.buffer, 0), self.big_endian);
        let range = self.next..self.next + n as u64;
        read_vertices(
            &self.element,
            range,
            &self.plan,
            &mut builder,
            &mut dec,
            &mut progress,
        )
        .map_err(|e| e.shifted(self.offset))?;
        self.next += n as u64;
        self.offset += (n * self.record) as u64;
        let dropped = builder.dropped();
        let model = builder.finish(Polygons::new())?;
        Ok(Some((model.points, dropped)))
    }
}
