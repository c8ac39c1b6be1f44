//! LAS and LAZ, read through the `las` crate: positions, colours when the point format
//! has them, and intensity as a scalar attribute.
//!
//! Before the bytes reach `las`, [`check_sizes`] checks the few header fields from which
//! `las` and `laz` would size an allocation without looking at the file's length (the
//! extended VLR's length, the LAZ chunk count), so a lying header is an error here rather
//! than an attempt to allocate gigabytes. As a last line of defence against a panic inside
//! those crates on garbage, the decoding runs under `catch_unwind`, and a panic becomes an
//! error.

use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};

use las::PointDataBuilder;
use pss_core::{Polygons, Real};

use crate::Format;
use crate::builder::{CloudBuilder, Layout};
use crate::error::{IoError, Location};
use crate::model::{FileInfo, Loaded};
use crate::progress::Progress;

/// Bytes of point records decoded a batch, so no buffer is sized from the header's point
/// count (nor from a point count times a 64 KiB record length).
const BATCH_BYTES: u64 = 1 << 22;

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}
fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// Checks the header fields that would otherwise size allocations unchecked.
fn check_sizes(bytes: &[u8]) -> Result<(), IoError> {
    let len = bytes.len() as u64;
    let short = |at: usize| {
        IoError::parse(
            Location::Byte(at as u64),
            "unexpected end of file in the LAS header",
        )
    };
    let (major, minor) = (
        *bytes.get(24).ok_or_else(|| short(24))?,
        *bytes.get(25).ok_or_else(|| short(25))?,
    );
    let offset_to_points = u32_at(bytes, 96).ok_or_else(|| short(96))? as usize;
    if offset_to_points as u64 > len {
        return Err(IoError::parse(
            Location::Byte(96),
            format!(
                "the point data is said to start at byte {offset_to_points}, past the end of the file"
            ),
        ));
    }
    // LAS 1.4: the extended VLRs after the points, each with a 64-bit length.
    if (major, minor) >= (1, 4) {
        let start = u64_at(bytes, 235).ok_or_else(|| short(235))?;
        let count = u32_at(bytes, 243).ok_or_else(|| short(243))?;
        if count > 0 {
            let length = usize::try_from(start)
                .ok()
                .and_then(|s| u64_at(bytes, s + 20));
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
    let format = *bytes.get(104).ok_or_else(|| short(104))?;
    if format & 0x80 != 0 || format & 0x40 != 0 {
        let table = u64_at(bytes, offset_to_points)
            .filter(|&t| t > offset_to_points as u64)
            .or_else(|| u64_at(bytes, bytes.len().saturating_sub(8)));
        if let Some(chunks) = table
            .and_then(|t| usize::try_from(t).ok())
            .and_then(|t| u32_at(bytes, t.checked_add(4)?))
            && u64::from(chunks) > len
        {
            return Err(IoError::parse(
                Location::Byte(offset_to_points as u64),
                format!("the LAZ chunk table claims {chunks} chunks in a file of {len} bytes"),
            ));
        }
    }
    Ok(())
}

/// Reads a LAS or LAZ file.
pub(crate) fn read<S: Real>(bytes: Vec<u8>, progress: &mut Progress) -> Result<Loaded<S>, IoError> {
    check_sizes(&bytes)?;
    match catch_unwind(AssertUnwindSafe(|| decode::<S>(bytes, progress))) {
        Ok(result) => result,
        Err(_) => Err(IoError::parse(
            Location::Byte(0),
            "the LAS/LAZ decoder failed on malformed data",
        )),
    }
}

fn decode<S: Real>(bytes: Vec<u8>, progress: &mut Progress) -> Result<Loaded<S>, IoError> {
    let file_len = bytes.len();
    // Checked by `check_sizes`: within the file.
    let offset = u32_at(&bytes, 96).map_or(0, u64::from);
    let las_error = |source| IoError::Las { path: None, source };
    let mut reader = las::Reader::new(Cursor::new(bytes)).map_err(|e| match e {
        // LAZ's decoder reads its chunk table on opening; laz's errors carry no kind to
        // tell an early end from damage.
        las::Error::LasZipError(z) => IoError::parse(
            Location::Byte(file_len as u64),
            format!("the compressed (LAZ) point data ends early or is damaged ({z})"),
        ),
        e => las_error(e),
    })?;
    let header = reader.header();
    let format = *header.point_format();
    let total = header.number_of_points();
    let record = u64::from(format.len()).max(1);
    let mut info = FileInfo::new(
        Format::Las,
        if format.is_compressed { "laz" } else { "las" },
        file_len as u64,
    );
    info.vertex_properties = ["x", "y", "z", "intensity"].map(String::from).to_vec();
    if format.has_color {
        info.vertex_properties
            .extend(["red", "green", "blue"].map(String::from));
    }
    let layout = Layout {
        colors: format.has_color,
        scalars: vec!["intensity".to_string()],
        ..Default::default()
    };
    let mut builder = CloudBuilder::<S>::new(layout, total.min(file_len as u64 / record) as usize);
    let mut vertex = builder.blank();
    let mut data = PointDataBuilder::new().for_header(header).build();
    let batch = (BATCH_BYTES / record).max(1);
    let mut done = 0u64;
    // Where the point records stop short of the header's count: said with the count of
    // whole records (an uncompressed file is checked before any point is decoded; LAZ,
    // whose records have no fixed size, when its decoder runs out of bytes).
    let short = |whole: u64| {
        IoError::parse(
            Location::Byte(file_len as u64),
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
    };
    if !format.is_compressed {
        let whole = (file_len as u64).saturating_sub(offset) / record;
        if whole < total {
            return Err(short(whole));
        }
    }
    while done < total {
        let n = reader
            .fill_points(batch.min(total - done), &mut data)
            .map_err(|e| match e {
                las::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
                    short(done)
                }
                // laz's errors carry no kind to tell an early end from damage.
                las::Error::LasZipError(z) => IoError::parse(
                    Location::Byte(file_len as u64),
                    format!(
                        "point {done} of {total}: the compressed point data ends early or is damaged ({z})"
                    ),
                ),
                e => las_error(e),
            })?;
        if n == 0 {
            break;
        }
        let colors = data.rgb().map(|c| c.collect::<Vec<_>>());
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
        done += n;
        progress.at((done.saturating_mul(record)).min(file_len as u64) as usize);
    }
    if done < total {
        return Err(short(done));
    }
    info.dropped_non_finite = builder.dropped();
    let model = builder.finish(Polygons::new())?;
    Ok(Loaded { model, info })
}
