//! The PCD reader: ascii, binary and binary_compressed data.

use pss_core::{Polygons, Real};

use super::header::{self, Header, PcdEncoding};
use super::lzf;
use crate::Format;
use crate::binary::ScalarType;
use crate::builder::{CloudBuilder, Layout, Vertex};
use crate::error::{IoError, Location};
use crate::model::{FileInfo, Loaded};
use crate::progress::Progress;
use crate::text::{Lines, bad_number, parse_real};

/// Where one value of a field goes.
#[derive(Clone, Copy, Debug)]
pub(super) enum Target {
    Position(usize),
    Normal(usize),
    /// A packed colour: 0x00RRGGBB (or 0xAARRGGBB) in a 4-byte float or uint.
    Rgb,
    Confidence,
    Scalar(usize),
    /// Padding (`_` fields) and values of a second colour field.
    Skip,
}

/// One value of a point: its target, type, and (binary data) where the first point's is
/// and how far apart consecutive points' are.
#[derive(Clone, Debug)]
pub(super) struct Component {
    target: Target,
    ty: ScalarType,
    base: usize,
    stride: usize,
}

const NORMAL: [&str; 3] = ["normal_x", "normal_y", "normal_z"];

/// The layout of the points and where each value of a record goes; `skipped` gets the
/// fields that are read past (padding, a second colour).
pub(super) fn plan(
    header: &Header,
    skipped: &mut Vec<String>,
) -> Result<(Layout, Vec<(Target, ScalarType)>), IoError> {
    let names: Vec<&str> = header.fields.iter().map(|f| f.name.as_str()).collect();
    let at = Location::Line(header.data_line.saturating_sub(1).max(1));
    if !["x", "y", "z"].iter().all(|n| names.contains(n)) {
        return Err(IoError::parse(at, "the fields do not include x, y and z"));
    }
    let normals = NORMAL.iter().all(|n| names.contains(n));
    let mut layout = Layout {
        normals,
        ..Default::default()
    };
    let mut targets = Vec::new();
    let mut scalar_names = std::collections::HashSet::new();
    for f in &header.fields {
        let single = f.count == 1;
        let name = f.name.as_str();
        if !single && (["x", "y", "z"].contains(&name) || (normals && NORMAL.contains(&name))) {
            return Err(IoError::parse(
                at,
                format!("field `{name}` must have COUNT 1"),
            ));
        }
        for c in 0..f.count {
            let target = match name {
                "x" | "y" | "z" if single => Target::Position((name.as_bytes()[0] - b'x') as usize),
                n if single && normals && NORMAL.contains(&n) => {
                    Target::Normal(NORMAL.iter().position(|m| *m == n).unwrap_or(0))
                }
                "rgb" | "rgba" if single && f.ty.size() == 4 => {
                    if layout.colors {
                        skipped.push(name.to_string());
                        Target::Skip
                    } else {
                        layout.colors = true;
                        Target::Rgb
                    }
                }
                "confidence" if single && !layout.confidence => {
                    layout.confidence = true;
                    Target::Confidence
                }
                "_" => {
                    if c == 0 {
                        skipped.push("_".to_string());
                    }
                    Target::Skip
                }
                _ => {
                    let scalar = if single {
                        name.to_string()
                    } else {
                        format!("{name}_{c}")
                    };
                    if !scalar_names.insert(scalar.clone()) {
                        return Err(IoError::parse(
                            at,
                            format!("two fields make a scalar named `{scalar}`"),
                        ));
                    }
                    layout.scalars.push(scalar);
                    Target::Scalar(layout.scalars.len() - 1)
                }
            };
            targets.push((target, f.ty));
        }
    }
    Ok((layout, targets))
}

#[inline]
fn store(v: &mut Vertex, target: Target, value: f64, bits: u32) {
    match target {
        Target::Position(a) => v.position[a] = value,
        Target::Normal(a) => v.normal[a] = value,
        Target::Confidence => v.confidence = value,
        Target::Scalar(k) => v.scalars[k] = value,
        Target::Rgb => v.color = [(bits >> 16) as u8, (bits >> 8) as u8, bits as u8],
        Target::Skip => {}
    }
}

/// The components of records stored one point after another from byte `base`: binary
/// data, or (with `base` 0) a buffer of whole records.
pub(super) fn record_components(
    header: &Header,
    targets: &[(Target, ScalarType)],
    base: usize,
) -> Vec<Component> {
    let point_size = header.point_size();
    let mut offset = 0;
    header
        .fields
        .iter()
        .flat_map(|f| (0..f.count).map(move |_| f.ty.size()))
        .zip(targets)
        .map(|(size, &(target, ty))| {
            let c = Component {
                target,
                ty,
                base: base + offset,
                stride: point_size,
            };
            offset += size;
            c
        })
        .collect()
}

/// The components of decompressed binary_compressed data: field by field, each field's
/// values of every point together.
pub(super) fn block_components(
    header: &Header,
    targets: &[(Target, ScalarType)],
) -> Vec<Component> {
    let n = header.points as usize;
    let mut block = 0;
    let mut components = Vec::with_capacity(targets.len());
    let mut k = 0;
    for f in &header.fields {
        let stride = f.ty.size() * f.count;
        for c in 0..f.count {
            let (target, ty) = targets[k];
            k += 1;
            components.push(Component {
                target,
                ty,
                base: block + c * f.ty.size(),
                stride,
            });
        }
        block += stride * n;
    }
    components
}

/// Reads a PCD file.
pub(crate) fn read<S: Real>(bytes: &[u8], progress: &mut Progress) -> Result<Loaded<S>, IoError> {
    let header = header::parse(bytes)?;
    let mut info = FileInfo::new(Format::Pcd, header.encoding.name(), bytes.len() as u64);
    info.vertex_properties = header.fields.iter().map(|f| f.name.clone()).collect();
    let (layout, targets) = plan(&header, &mut info.skipped_elements)?;
    let builder = match header.encoding {
        PcdEncoding::Ascii => read_ascii::<S>(bytes, &header, layout, &targets, progress)?,
        PcdEncoding::Binary => {
            let components = record_components(&header, &targets, header.data_offset);
            read_columns::<S>(
                bytes,
                &header,
                header.data_offset,
                layout,
                &components,
                progress,
            )?
        }
        PcdEncoding::BinaryCompressed => {
            let data = decompress(&bytes[header.data_offset..], &header)?;
            let components = block_components(&header, &targets);
            read_columns::<S>(&data, &header, 0, layout, &components, progress)?
        }
    };
    info.dropped_non_finite = builder.dropped();
    let model = builder.finish(Polygons::new())?;
    Ok(Loaded { model, info })
}

/// Checks that `available` bytes of records from byte `start` hold every point the header
/// declares; the error names the first point that does not fit, and where.
pub(super) fn check_room(header: &Header, start: u64, available: u64) -> Result<(), IoError> {
    let size = header.point_size() as u64;
    let fits = available / size.max(1);
    if fits < header.points {
        return Err(short_records(header, start + fits * size, fits));
    }
    Ok(())
}

/// The error for binary records that end at byte `end` after `fits` whole points.
pub(super) fn short_records(header: &Header, end: u64, fits: u64) -> IoError {
    IoError::parse(
        Location::Byte(end),
        format!("point {fits} of {}: unexpected end of file", header.points),
    )
}

/// Decodes the points `points` of binary data into `builder`, value `c` of point `i` at
/// `c.base + i * c.stride` of `data` (bounds checked by the caller). `at` is the file
/// offset of `data`, for the positions the builder keeps.
pub(super) fn decode_columns<S: Real>(
    data: &[u8],
    at: usize,
    components: &[Component],
    points: std::ops::Range<usize>,
    builder: &mut CloudBuilder<S>,
    v: &mut Vertex,
    mut progress: impl FnMut(usize),
) {
    for i in points {
        for c in components {
            let at = c.base + i * c.stride;
            let raw = &data[at..at + c.ty.size()];
            let bits = if c.ty.size() == 4 {
                u32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]])
            } else {
                0
            };
            store(v, c.target, c.ty.decode(raw, false), bits);
        }
        builder.push(
            v,
            Location::Byte((at + components[0].base + i * components[0].stride) as u64),
        );
        progress(i);
    }
}

/// Decodes points from binary records, each value at `base + i * stride`.
fn read_columns<S: Real>(
    data: &[u8],
    header: &Header,
    start: usize,
    layout: Layout,
    components: &[Component],
    progress: &mut Progress,
) -> Result<CloudBuilder<S>, IoError> {
    check_room(
        header,
        start as u64,
        data.len().saturating_sub(start) as u64,
    )?;
    // Every point is present: check_room bounded the count by the data.
    let n = header.points as usize;
    let mut builder = CloudBuilder::<S>::new(layout, n);
    let mut v = builder.blank();
    let point_size = header.point_size();
    let first = start.max(header.data_offset);
    decode_columns(data, 0, components, 0..n, &mut builder, &mut v, |i| {
        progress.at(first + i * point_size)
    });
    Ok(builder)
}

/// The LZF-decompressed data of a binary_compressed file, from `data`: the file's bytes
/// from the header's end on (all of them, or at least the two sizes and the compressed
/// block).
pub(super) fn decompress(data: &[u8], header: &Header) -> Result<Vec<u8>, IoError> {
    let start = header.data_offset;
    let word = |at: usize| {
        data.get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
            .ok_or_else(|| {
                IoError::parse(
                    Location::Byte((start + at) as u64),
                    "unexpected end of file in the compressed sizes",
                )
            })
    };
    let (packed, unpacked) = (word(0)?, word(4)?);
    let expected = (header.points as usize)
        .checked_mul(header.point_size())
        .filter(|&e| e == unpacked)
        .ok_or_else(|| {
            IoError::parse(
                Location::Byte(start as u64 + 4),
                format!(
                    "the uncompressed size {unpacked} is not POINTS x point size ({} x {})",
                    header.points,
                    header.point_size()
                ),
            )
        })?;
    let input = data.get(8..8 + packed).ok_or_else(|| {
        IoError::parse(
            Location::Byte(start as u64),
            format!("compressed data of {packed} bytes runs past the end of the file"),
        )
    })?;
    lzf::decompress(input, expected)
        .ok_or_else(|| IoError::parse(Location::Byte(start as u64 + 8), "corrupt LZF data"))
}

/// Decodes one ascii data line, point `i` of the file, at `at`, into `v`.
pub(super) fn ascii_point<S: Real>(
    line: &str,
    at: Location,
    i: u64,
    targets: &[(Target, ScalarType)],
    v: &mut Vertex,
) -> Result<(), IoError> {
    let mut tokens = line.split_ascii_whitespace();
    for &(target, ty) in targets {
        let t = tokens.next().ok_or_else(|| {
            IoError::parse(
                at,
                format!("point {i}: fewer values than the fields declare"),
            )
        })?;
        let (value, bits) = match (target, ty.is_float()) {
            (Target::Rgb, true) => {
                let f = t.parse::<f32>().map_err(|_| bad_number(at, "rgb", t))?;
                (0.0, f.to_bits())
            }
            (Target::Rgb, false) => (0.0, t.parse::<u32>().map_err(|_| bad_number(at, "rgb", t))?),
            (_, true) => (
                parse_real::<S>(t).ok_or_else(|| bad_number(at, "value", t))?,
                0,
            ),
            (_, false) => (
                t.parse::<i64>().map_err(|_| bad_number(at, "value", t))? as f64,
                0,
            ),
        };
        store(v, target, value, bits);
    }
    if tokens.next().is_some() {
        return Err(IoError::parse(
            at,
            format!("point {i}: more values than the fields declare"),
        ));
    }
    Ok(())
}

/// The error for ascii data that ends, at `at`, before point `i`.
pub(super) fn ascii_short(header: &Header, at: Location, i: u64) -> IoError {
    IoError::parse(
        at,
        format!("point {i} of {}: unexpected end of file", header.points),
    )
}

fn read_ascii<S: Real>(
    bytes: &[u8],
    header: &Header,
    layout: Layout,
    targets: &[(Target, ScalarType)],
    progress: &mut Progress,
) -> Result<CloudBuilder<S>, IoError> {
    let text = crate::text::utf8(&bytes[header.data_offset..], header.data_line)?;
    let mut lines = Lines::new(text, header.data_offset, header.data_line);
    // A point takes at least two characters per value.
    let bound = (text.len() / (2 * targets.len().max(1))) as u64;
    let mut builder = CloudBuilder::<S>::new(layout, header.points.min(bound) as usize);
    let mut v = builder.blank();
    for i in 0..header.points {
        let line = lines
            .next_data_line(None)
            .ok_or_else(|| ascii_short(header, lines.at(), i))?;
        let at = lines.at();
        ascii_point::<S>(line, at, i, targets, &mut v)?;
        builder.push(&v, at);
        progress.at(lines.offset());
    }
    Ok(builder)
}
