//! LAS and LAZ, read through the `las` crate (its header and point records) and the `laz`
//! crate (LAZ's decompressor): positions, colours when the point format has them, and
//! intensity as a scalar attribute. A whole read and a chunked one ([`LasChunks`]) decode
//! through the same [`LasPoints`].
//!
//! Before the bytes reach `las`, [`check_sizes`] checks the few header fields from which
//! `las` and `laz` would size an allocation without looking at the file's length (the
//! extended VLR's length, the LAZ chunk count), so a lying header is an error here rather
//! than an attempt to allocate gigabytes. As a last line of defence against a panic inside
//! those crates on garbage, the decoding runs under `catch_unwind`, and a panic becomes an
//! error.

use std::fs::File;
use std::io::{BufReader, Cursor, Read, Seek, SeekFrom};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use las::{PointData, PointDataBuilder};
use pss_core::{PointCloud, Polygons, Real};

use crate::Format;
use crate::builder::{CloudBuilder, Layout, MAX_RESERVED};
use crate::error::{IoError, Location};
use crate::model::{FileInfo, Loaded};
use crate::progress::Progress;

/// Bytes of point records decoded a batch, so no buffer is sized from the header's point
/// count (nor from a point count times a 64 KiB record length).
const BATCH_BYTES: u64 = 1 << 22;

/// Reads `out.len()` bytes at byte `at` of a file, or says it cannot.
type ReadAt<'a> = dyn FnMut(u64, &mut [u8]) -> bool + 'a;

fn u8_at(read: &mut ReadAt, at: u64) -> Option<u8> {
    let mut b = [0u8; 1];
    read(at, &mut b).then_some(b[0])
}
fn u32_at(read: &mut ReadAt, at: u64) -> Option<u32> {
    let mut b = [0u8; 4];
    read(at, &mut b).then(|| u32::from_le_bytes(b))
}
fn u64_at(read: &mut ReadAt, at: u64) -> Option<u64> {
    let mut b = [0u8; 8];
    read(at, &mut b).then(|| u64::from_le_bytes(b))
}

/// Bytes in memory, read at an offset.
fn in_memory(bytes: &[u8]) -> impl FnMut(u64, &mut [u8]) -> bool + '_ {
    |at, out| {
        let got = usize::try_from(at)
            .ok()
            .and_then(|a| bytes.get(a..a.checked_add(out.len())?));
        got.map(|b| out.copy_from_slice(b)).is_some()
    }
}

/// Checks the header fields of a file of `len` bytes that would otherwise size
/// allocations unchecked; returns the offset of the point data.
fn check_sizes(len: u64, read: &mut ReadAt) -> Result<u64, IoError> {
    let short = |at: u64| {
        IoError::parse(
            Location::Byte(at),
            "unexpected end of file in the LAS header",
        )
    };
    let (major, minor) = (
        u8_at(read, 24).ok_or_else(|| short(24))?,
        u8_at(read, 25).ok_or_else(|| short(25))?,
    );
    let offset_to_points = u64::from(u32_at(read, 96).ok_or_else(|| short(96))?);
    if offset_to_points > len {
        return Err(IoError::parse(
            Location::Byte(96),
            format!(
                "the point data is said to start at byte {offset_to_points}, past the end of the file"
            ),
        ));
    }
    // LAS 1.4: the extended VLRs after the points, each with a 64-bit length.
    if (major, minor) >= (1, 4) {
        let start = u64_at(read, 235).ok_or_else(|| short(235))?;
        let count = u32_at(read, 243).ok_or_else(|| short(243))?;
        if count > 0 {
            let length = start.checked_add(20).and_then(|at| u64_at(read, at));
            match length {
                Some(l) if start.saturating_add(60).saturating_add(l) <= len => {}
                _ => {
                    return Err(IoError::parse(
                        Location::Byte(235),
                        "the extended VLR runs past the end of the file",
                    ));
                }
            }
        }
    }
    // LAZ: the chunk table's entry count, which laz reserves room for.
    let format = u8_at(read, 104).ok_or_else(|| short(104))?;
    if format & 0x80 != 0 || format & 0x40 != 0 {
        let table = u64_at(read, offset_to_points)
            .filter(|&t| t > offset_to_points)
            .or_else(|| u64_at(read, len.saturating_sub(8)));
        if let Some(chunks) = table
            .and_then(|t| u32_at(read, t.checked_add(4)?))
            .filter(|&c| u64::from(c) > len)
        {
            return Err(IoError::parse(
                Location::Byte(offset_to_points),
                format!("the LAZ chunk table claims {chunks} chunks in a file of {len} bytes"),
            ));
        }
    }
    Ok(offset_to_points)
}

/// The error for a panic inside `las` or `laz`.
fn decoder_panicked() -> IoError {
    IoError::parse(
        Location::Byte(0),
        "the LAS/LAZ decoder failed on malformed data",
    )
}

/// Reads a LAS or LAZ file.
pub(crate) fn read<S: Real>(bytes: Vec<u8>, progress: &mut Progress) -> Result<Loaded<S>, IoError> {
    let offset = check_sizes(bytes.len() as u64, &mut in_memory(&bytes))?;
    match catch_unwind(AssertUnwindSafe(|| decode::<S>(bytes, offset, progress))) {
        Ok(result) => result,
        Err(_) => Err(decoder_panicked()),
    }
}

/// Where the point records come from: the file itself (LAS) or LAZ's decompressor.
enum Records<R: Read + Seek + Send + Sync + 'static> {
    Las(R),
    Laz(Box<laz::LasZipDecompressor<'static, R>>),
}

/// The point records of a LAS or LAZ file after its header (checked by [`check_sizes`]),
/// decoded a batch at a time: the one decoder of the whole and the chunked reads.
pub(crate) struct LasPoints<R: Read + Seek + Send + Sync + 'static> {
    records: Records<R>,
    data: PointData,
    layout: Layout,
    has_color: bool,
    compressed: bool,
    /// The points the header declares, and those decoded so far.
    total: u64,
    done: u64,
    /// The bytes of one record, of the file, and the offset of the first record.
    record: u64,
    file_len: u64,
    offset: u64,
}

fn las_error(source: las::Error) -> IoError {
    IoError::Las { path: None, source }
}

impl<R: Read + Seek + Send + Sync + 'static> LasPoints<R> {
    /// Reads the header (and, for LAZ, the chunk table) from `read`, a file of `file_len`
    /// bytes whose point data starts at `offset`. An uncompressed file too short for the
    /// records its header declares is an error here, before any point.
    pub(crate) fn new(mut read: R, file_len: u64, offset: u64) -> Result<Self, IoError> {
        // laz's errors carry no kind to tell an early end from damage.
        let opening = |e: las::Error| match e {
            las::Error::LasZipError(z) => IoError::parse(
                Location::Byte(file_len),
                format!("the compressed (LAZ) point data ends early or is damaged ({z})"),
            ),
            e => las_error(e),
        };
        let header = las::Header::new(&mut read).map_err(opening)?;
        let format = *header.point_format();
        let records = if format.is_compressed {
            let vlr = header.laz_vlr().map_err(opening)?;
            let laz = laz::LasZipDecompressor::new(read, vlr)
                .map_err(|z| opening(las::Error::from(z)))?;
            Records::Laz(Box::new(laz))
        } else {
            // Where the las crate's reader starts: the header leaves `read` at the points.
            read.stream_position()
                .map_err(|e| opening(las::Error::from(e)))?;
            Records::Las(read)
        };
        let points = LasPoints {
            records,
            data: PointDataBuilder::new().for_header(&header).build(),
            layout: Layout {
                colors: format.has_color,
                scalars: vec!["intensity".to_string()],
                ..Default::default()
            },
            has_color: format.has_color,
            compressed: format.is_compressed,
            total: header.number_of_points(),
            done: 0,
            record: u64::from(format.len()).max(1),
            file_len,
            offset,
        };
        if !points.compressed {
            let whole = file_len.saturating_sub(offset) / points.record;
            if whole < points.total {
                return Err(points.short(whole));
            }
        }
        Ok(points)
    }

    /// The error where the point records stop short of the header's count: said with the
    /// count of whole records (an uncompressed file is checked before any point is decoded;
    /// LAZ, whose records have no fixed size, when its decoder runs out of bytes).
    fn short(&self, whole: u64) -> IoError {
        let (total, record, offset) = (self.total, self.record, self.offset);
        IoError::parse(
            Location::Byte(self.file_len),
            if whole == 0 {
                format!(
                    "the file ends before its first point record ({total} declared, {record} bytes each from byte {offset}): no whole position"
                )
            } else {
                format!(
                    "point {whole} of {total}: unexpected end of file (only {whole} whole point records)"
                )
            },
        )
    }

    /// Decodes the next up to `max` points into `builder`; returns how many (0 at the end).
    pub(crate) fn fill<S: Real>(
        &mut self,
        max: u64,
        builder: &mut CloudBuilder<S>,
    ) -> Result<u64, IoError> {
        let n = max.min(self.total - self.done);
        if n == 0 {
            return Ok(0);
        }
        let n_usize = usize::try_from(n).map_err(|e| las_error(e.into()))?;
        let out = self.data.resize_for(n_usize);
        let result = match &mut self.records {
            Records::Las(read) => read.read_exact(out),
            Records::Laz(laz) => laz.decompress_many(out),
        };
        let done = self.done;
        let total = self.total;
        result.map_err(|e| match las::Error::from(e) {
            las::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
                self.short(done)
            }
            // laz's errors carry no kind to tell an early end from damage.
            las::Error::LasZipError(z) => IoError::parse(
                Location::Byte(self.file_len),
                format!(
                    "point {done} of {total}: the compressed point data ends early or is damaged ({z})"
                ),
            ),
            e => las_error(e),
        })?;
        let data = &self.data;
        let colors = data.rgb().map(|c| c.collect::<Vec<_>>());
        let mut vertex = builder.blank();
        for (k, (((x, y), z), intensity)) in data
            .x()
            .zip(data.y())
            .zip(data.z())
            .zip(data.intensity())
            .enumerate()
        {
            vertex.position = [x, y, z];
            vertex.scalars[0] = f64::from(intensity);
            if let Some(c) = &colors {
                // LAS colours are 16-bit; keep the high byte.
                let (r, g, b) = c[k];
                vertex.color = [(r >> 8) as u8, (g >> 8) as u8, (b >> 8) as u8];
            }
            builder.push(&vertex, Location::Byte(0));
        }
        self.done += n;
        Ok(n)
    }
}

fn decode<S: Real>(
    bytes: Vec<u8>,
    offset: u64,
    progress: &mut Progress,
) -> Result<Loaded<S>, IoError> {
    let file_len = bytes.len() as u64;
    let mut points = LasPoints::new(Cursor::new(bytes), file_len, offset)?;
    let record = points.record;
    let mut info = FileInfo::new(
        Format::Las,
        if points.compressed { "laz" } else { "las" },
        file_len,
    );
    info.vertex_properties = ["x", "y", "z", "intensity"].map(String::from).to_vec();
    if points.has_color {
        info.vertex_properties
            .extend(["red", "green", "blue"].map(String::from));
    }
    let capacity = points.total.min(file_len / record) as usize;
    let mut builder = CloudBuilder::<S>::new(points.layout.clone(), capacity);
    let batch = (BATCH_BYTES / record).max(1);
    loop {
        let n = points.fill(batch, &mut builder)?;
        if n == 0 {
            break;
        }
        progress.at((points.done.saturating_mul(record)).min(file_len) as usize);
    }
    info.dropped_non_finite = builder.dropped();
    let model = builder.finish(Polygons::new())?;
    Ok(Loaded { model, info })
}

/// Reads the points of a LAS or LAZ file, as [`read`] would, in chunks: LAS records from
/// the file, LAZ through its decompressor, in batches of at most [`BATCH_BYTES`] of
/// records.
pub(crate) struct LasChunks {
    /// `None` after a panic in the decoder.
    points: Option<LasPoints<BufReader<File>>>,
}

impl LasChunks {
    pub(crate) fn open(path: &Path) -> Result<Self, IoError> {
        let mut file = File::open(path).map_err(|e| IoError::io(path, e))?;
        let len = file.metadata().map_err(|e| IoError::io(path, e))?.len();
        let mut at = |at: u64, out: &mut [u8]| {
            file.seek(SeekFrom::Start(at)).is_ok() && file.read_exact(out).is_ok()
        };
        let offset = check_sizes(len, &mut at).map_err(|e| e.with_path(path))?;
        file.seek(SeekFrom::Start(0))
            .map_err(|e| IoError::io(path, e))?;
        let read = BufReader::with_capacity(1 << 20, file);
        let points = catch_unwind(AssertUnwindSafe(|| LasPoints::new(read, len, offset)))
            .unwrap_or_else(|_| Err(decoder_panicked()))
            .map_err(|e| e.with_path(path))?;
        Ok(LasChunks {
            points: Some(points),
        })
    }

    /// The point count the header declares.
    pub(crate) fn declared(&self) -> u64 {
        self.points.as_ref().map_or(0, |p| p.total)
    }

    /// The next up to `max` points (fewer at the end, `None` after it), and how many of
    /// them were dropped for a non-finite value.
    pub(crate) fn next_chunk<S: Real>(
        &mut self,
        max: usize,
    ) -> Result<Option<(PointCloud<S>, usize)>, IoError> {
        let Some(points) = &mut self.points else {
            return Err(decoder_panicked());
        };
        let n = (max.max(1) as u64).min(points.total - points.done);
        if n == 0 {
            return Ok(None);
        }
        let capacity = (n as usize).min(MAX_RESERVED);
        let mut builder = CloudBuilder::<S>::new(points.layout.clone(), capacity);
        // In batches, as the whole read decodes: the records of a chunk are never all in
        // memory at once, whatever its size or the header's count.
        let batch = (BATCH_BYTES / points.record).max(1);
        let mut left = n;
        while left > 0 {
            match catch_unwind(AssertUnwindSafe(|| {
                points.fill(batch.min(left), &mut builder)
            })) {
                Ok(result) => match result? {
                    0 => break,
                    got => left -= got,
                },
                Err(_) => {
                    self.points = None;
                    return Err(decoder_panicked());
                }
            }
        }
        let dropped = builder.dropped();
        let model = builder.finish(Polygons::new())?;
        Ok(Some((model.points, dropped)))
    }
}
