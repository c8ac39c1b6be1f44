//! The points of a PCD file, a chunk at a time, for inputs larger than memory.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use pss_core::{PointCloud, Polygons, Real};

use super::header::{self, Header, PcdEncoding};
use super::read::{
    Component, Target, ascii_point, ascii_short, block_components, check_room, decode_columns,
    decompress, plan, record_components, short_records,
};
use crate::binary::ScalarType;
use crate::builder::{CloudBuilder, Layout, MAX_RESERVED};
use crate::error::{IoError, Location};

/// The most header bytes looked at for the `DATA` line.
const MAX_HEADER: u64 = 1 << 20;

/// How the records are read.
enum Data {
    /// Ascii: one point a line.
    Ascii(TextLines),
    /// Binary: fixed-size records, read a chunk at a time into `buffer`.
    Binary {
        file: BufReader<File>,
        components: Vec<Component>,
        buffer: Vec<u8>,
    },
    /// binary_compressed: one LZF block, decompressed whole on the first chunk.
    Compressed {
        file: Option<BufReader<File>>,
        block: Vec<u8>,
        components: Vec<Component>,
    },
}

/// Reads the points of a PCD file, as [`super::read()`] would, in chunks: ascii and binary
/// data a chunk of records at a time; binary_compressed data by decompressing its one LZF
/// block on the first chunk and handing it out in chunks (the block, POINTS times the
/// record size, stays in memory until the last chunk is handed out).
pub(crate) struct PcdChunks {
    header: Header,
    layout: Layout,
    targets: Vec<(Target, ScalarType)>,
    data: Data,
    /// Points read so far.
    next: u64,
}

impl PcdChunks {
    pub(crate) fn open(path: &Path) -> Result<Self, IoError> {
        let mut file = File::open(path).map_err(|e| IoError::io(path, e))?;
        let mut head = Vec::new();
        (&mut file)
            .take(MAX_HEADER)
            .read_to_end(&mut head)
            .map_err(|e| IoError::io(path, e))?;
        let header = header::parse(&head).map_err(|e| e.with_path(path))?;
        let (layout, targets) = plan(&header, &mut Vec::new()).map_err(|e| e.with_path(path))?;
        let start = header.data_offset as u64;
        file.seek(SeekFrom::Start(start))
            .map_err(|e| IoError::io(path, e))?;
        let data = match header.encoding {
            PcdEncoding::Ascii => Data::Ascii(TextLines::new(file, header.data_line)),
            PcdEncoding::Binary => {
                // A file of known length is checked whole before any point, as the whole
                // read checks it; a pipe's end is found where it comes.
                let meta = file.metadata().map_err(|e| IoError::io(path, e))?;
                if meta.is_file() {
                    check_room(&header, start, meta.len().saturating_sub(start))
                        .map_err(|e| e.with_path(path))?;
                }
                Data::Binary {
                    file: BufReader::with_capacity(1 << 20, file),
                    components: record_components(&header, &targets, 0),
                    buffer: Vec::new(),
                }
            }
            PcdEncoding::BinaryCompressed => Data::Compressed {
                file: Some(BufReader::new(file)),
                block: Vec::new(),
                components: block_components(&header, &targets),
            },
        };
        Ok(PcdChunks {
            header,
            layout,
            targets,
            data,
            next: 0,
        })
    }

    /// The point count the header declares.
    pub(crate) fn declared(&self) -> u64 {
        self.header.points
    }

    /// Whether the points carry normals.
    pub(crate) fn has_normals(&self) -> bool {
        self.layout.normals
    }

    /// The next up to `max` points (fewer at the end, `None` after it), and how many of
    /// them were dropped for a non-finite value.
    pub(crate) fn next_chunk<S: Real>(
        &mut self,
        max: usize,
    ) -> Result<Option<(PointCloud<S>, usize)>, IoError> {
        let left = self.header.points - self.next;
        if left == 0 {
            if let Data::Ascii(text) = &mut self.data {
                // The whole read checks that all of the data is text, after the points too.
                text.check_rest()?;
            }
            return Ok(None);
        }
        let n = left.min(max.max(1) as u64) as usize;
        let mut builder = CloudBuilder::<S>::new(self.layout.clone(), n.min(MAX_RESERVED));
        let mut v = builder.blank();
        match &mut self.data {
            Data::Ascii(text) => {
                for i in self.next..self.next + n as u64 {
                    let (line, at) = match text.next_data_line()? {
                        Some(line) => line,
                        None => return Err(ascii_short(&self.header, text.at(), i)),
                    };
                    ascii_point::<S>(line, at, i, &self.targets, &mut v)?;
                    builder.push(&v, at);
                }
            }
            Data::Binary {
                file,
                components,
                buffer,
            } => {
                let size = self.header.point_size();
                buffer.resize(n * size, 0);
                let filled = fill(file, buffer)?;
                let at = self.header.data_offset as u64 + self.next * size as u64;
                if filled < buffer.len() {
                    let whole = (filled / size.max(1)) as u64;
                    return Err(short_records(
                        &self.header,
                        at + whole * size as u64,
                        self.next + whole,
                    ));
                }
                decode_columns(
                    buffer,
                    at as usize,
                    components,
                    0..n,
                    &mut builder,
                    &mut v,
                    |_| {},
                );
            }
            Data::Compressed {
                file,
                block,
                components,
            } => {
                if let Some(mut f) = file.take() {
                    // The sizes, then as much of the block as the first says, or the file
                    // holds: the errors of the whole read, about the same bytes.
                    let mut data = Vec::new();
                    (&mut f)
                        .take(8)
                        .read_to_end(&mut data)
                        .map_err(IoError::from)?;
                    if data.len() == 8 {
                        let packed = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
                        (&mut f)
                            .take(u64::from(packed))
                            .read_to_end(&mut data)
                            .map_err(IoError::from)?;
                    }
                    *block = decompress(&data, &self.header)?;
                }
                let first = self.next as usize;
                decode_columns(
                    block,
                    0,
                    components,
                    first..first + n,
                    &mut builder,
                    &mut v,
                    |_| {},
                );
                if self.next + n as u64 == self.header.points {
                    *block = Vec::new();
                }
            }
        }
        self.next += n as u64;
        let dropped = builder.dropped();
        let model = builder.finish(Polygons::new())?;
        Ok(Some((model.points, dropped)))
    }
}

/// Reads into all of `buffer` unless the file ends first; returns the bytes read.
fn fill(file: &mut impl Read, buffer: &mut [u8]) -> Result<usize, IoError> {
    let mut filled = 0;
    while filled < buffer.len() {
        match file.read(&mut buffer[filled..]) {
            Ok(0) => break,
            Ok(k) => filled += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e.into()),
        }
    }
    Ok(filled)
}

/// The lines of ascii data, read through a buffer, numbered and checked as UTF-8 as
/// [`crate::text::Lines`] over the whole text would number and check them.
struct TextLines {
    file: BufReader<File>,
    /// The line last read, without its `\n`.
    text: String,
    /// The number of the line last read.
    line: usize,
}

impl TextLines {
    fn new(file: File, first_line: usize) -> Self {
        TextLines {
            file: BufReader::with_capacity(1 << 20, file),
            text: String::new(),
            line: first_line - 1,
        }
    }

    /// Where the line last read is, for errors.
    fn at(&self) -> Location {
        Location::Line(self.line.max(1))
    }

    /// Reads the next line into `text`, checking that it is text; false at the end.
    fn next_line(&mut self) -> Result<bool, IoError> {
        let mut bytes = std::mem::take(&mut self.text).into_bytes();
        bytes.clear();
        if self.file.read_until(b'\n', &mut bytes)? == 0 {
            return Ok(false);
        }
        if bytes.last() == Some(&b'\n') {
            bytes.pop();
        }
        self.line += 1;
        self.text = String::from_utf8(bytes)
            .map_err(|_| IoError::parse(self.at(), "text is not valid UTF-8"))?;
        Ok(true)
    }

    /// The next line that is not blank, trimmed, and where it is; `None` at the end.
    fn next_data_line(&mut self) -> Result<Option<(&str, Location)>, IoError> {
        while self.next_line()? {
            if !self.text.trim().is_empty() {
                return Ok(Some((self.text.trim(), self.at())));
            }
        }
        Ok(None)
    }

    /// Checks that the lines after the last point are text.
    fn check_rest(&mut self) -> Result<(), IoError> {
        while self.next_line()? {}
        Ok(())
    }
}
