//! The PLY reader.
//!
//! Hand-written rather than built on `ply-rs-bw` for three reasons: every error must say
//! where it is (line for ascii, byte offset for binary, and which element instance), which
//! that crate's errors do not; unknown elements such as the `range_grid` lists of the raw
//! Stanford scans are skipped without building a generic property map for each instance;
//! and no allocation is sized from a header's count beyond what the remaining bytes can
//! hold, so a lying header cannot make it allocate gigabytes.

use pss_core::{Polygons, Real};

use super::decode::{AsciiDecoder, BinaryDecoder, Decoder};
use super::header::{self, Element, Header, PlyEncoding, Property};
use crate::Format;
use crate::binary::{ByteReader, ScalarType};
use crate::builder::{CloudBuilder, Layout, Vertex};
use crate::error::{IoError, Location};
use crate::model::{FileInfo, Loaded, face_range_message};
use crate::progress::Progress;
use crate::text::{Lines, unit_to_channel};

/// Where the value of one vertex property goes.
#[derive(Clone, Copy, Debug)]
enum Target {
    Position(usize),
    Normal(usize),
    /// A colour channel; `true` when stored as a float in 0..=1.
    Color(usize, bool),
    Confidence,
    Scalar(usize),
    /// A list property: skipped.
    SkipList(ScalarType, ScalarType),
}

/// How to decode the vertex element.
pub(super) struct VertexPlan {
    targets: Vec<(Target, ScalarType)>,
    pub(super) layout: Layout,
}

const POSITION: [&str; 3] = ["x", "y", "z"];
const NORMAL: [&str; 3] = ["nx", "ny", "nz"];
const COLOR: [&str; 3] = ["red", "green", "blue"];
const DIFFUSE: [&str; 3] = ["diffuse_red", "diffuse_green", "diffuse_blue"];

impl VertexPlan {
    /// The bytes of one binary vertex, where every property is a scalar.
    pub(super) fn fixed_size(&self) -> Option<usize> {
        self.targets
            .iter()
            .map(|(target, ty)| match target {
                Target::SkipList(..) => None,
                _ => Some(ty.size()),
            })
            .sum()
    }

    pub(super) fn new(element: &Element, skipped: &mut Vec<String>) -> Result<Self, IoError> {
        let has = |names: [&str; 3]| {
            names.iter().all(|n| {
                element
                    .properties
                    .iter()
                    .any(|p| matches!(p, Property::Scalar { name, .. } if name == n))
            })
        };
        if !has(POSITION) {
            return Err(IoError::parse(
                Location::Line(element.line),
                format!(
                    "element `{}` has no float x, y and z properties",
                    element.name
                ),
            ));
        }
        let normals = has(NORMAL);
        let colors = if has(COLOR) {
            Some(COLOR)
        } else if has(DIFFUSE) {
            Some(DIFFUSE)
        } else {
            None
        };
        let mut layout = Layout {
            normals,
            colors: colors.is_some(),
            ..Default::default()
        };
        let mut targets = Vec::with_capacity(element.properties.len());
        for p in &element.properties {
            match p {
                Property::List { name, count, item } => {
                    skipped.push(format!("{}.{name}", element.name));
                    targets.push((Target::SkipList(*count, *item), *count));
                }
                Property::Scalar { name, ty } => {
                    let find = |names: [&str; 3]| names.iter().position(|n| n == name);
                    let target = if let Some(a) = find(POSITION) {
                        Target::Position(a)
                    } else if let Some(a) = find(NORMAL).filter(|_| normals) {
                        Target::Normal(a)
                    } else if let Some(a) = colors.and_then(find) {
                        Target::Color(a, ty.is_float())
                    } else if name == "confidence" && !layout.confidence {
                        layout.confidence = true;
                        Target::Confidence
                    } else {
                        layout.scalars.push(name.clone());
                        Target::Scalar(layout.scalars.len() - 1)
                    };
                    targets.push((target, *ty));
                }
            }
        }
        Ok(VertexPlan { targets, layout })
    }
}

/// Reads a whole PLY file.
pub(crate) fn read<S: Real>(bytes: &[u8], progress: &mut Progress) -> Result<Loaded<S>, IoError> {
    let header = header::parse(bytes)?;
    match header.encoding {
        PlyEncoding::Ascii => {
            let text = crate::text::utf8(&bytes[header.body_offset..], header.body_line)?;
            let lines = Lines::new(text, header.body_offset, header.body_line);
            read_body::<S, _>(&header, bytes.len(), AsciiDecoder::new(lines), progress)
        }
        PlyEncoding::BinaryLittleEndian | PlyEncoding::BinaryBigEndian => {
            let big = header.encoding == PlyEncoding::BinaryBigEndian;
            let reader = ByteReader::new(bytes, header.body_offset);
            read_body::<S, _>(
                &header,
                bytes.len(),
                BinaryDecoder::new(reader, big),
                progress,
            )
        }
    }
}

fn read_body<S: Real, D: Decoder>(
    header: &Header,
    file_len: usize,
    mut dec: D,
    progress: &mut Progress,
) -> Result<Loaded<S>, IoError> {
    let mut info = FileInfo::new(Format::Ply, header.encoding.name(), file_len as u64);
    let vertex_element = header.elements.iter().position(|e| e.name == "vertex");
    let face_element = header.elements.iter().position(|e| e.name == "face");
    let vertex_count = vertex_element.map_or(0, |i| header.elements[i].count);
    let mut builder = None;
    let mut faces = Polygons::new();
    for (i, element) in header.elements.iter().enumerate() {
        // Never reserve more instances than the remaining bytes can hold.
        let bound = (dec.remaining() / element.min_size(header.encoding)) as u64;
        let capacity = element.count.min(bound) as usize;
        if Some(i) == vertex_element {
            info.vertex_properties = element
                .properties
                .iter()
                .map(|p| p.name().to_string())
                .collect();
            let plan = VertexPlan::new(element, &mut info.skipped_elements)?;
            let mut b = CloudBuilder::<S>::new(plan.layout.clone(), capacity);
            read_vertices(element, 0..element.count, &plan, &mut b, &mut dec, progress)?;
            builder = Some(b);
        } else if let (true, Some(list)) = (Some(i) == face_element, face_list(element)) {
            faces = Polygons::with_capacity(capacity, capacity.saturating_mul(3));
            read_faces(element, list, vertex_count, &mut faces, &mut dec, progress)?;
        } else {
            info.skipped_elements.push(element.name.clone());
            skip_element(element, &mut dec, progress)?;
        }
    }
    info.surplus = dec.surplus();
    let builder = builder.unwrap_or_else(|| CloudBuilder::new(Layout::default(), 0));
    info.dropped_non_finite = builder.dropped();
    let model = builder.finish(faces)?;
    Ok(Loaded { model, info })
}

/// The error for instance `index` of `element`, at the decoder's position.
fn instance_error<D: Decoder>(dec: &D, element: &Element, index: u64, msg: String) -> IoError {
    IoError::parse(
        dec.at(),
        format!("{} {index} of {}: {msg}", element.name, element.count),
    )
}

/// Decodes instances `range` of the vertex `element` into `builder`.
pub(super) fn read_vertices<S: Real, D: Decoder>(
    element: &Element,
    range: std::ops::Range<u64>,
    plan: &VertexPlan,
    builder: &mut CloudBuilder<S>,
    dec: &mut D,
    progress: &mut Progress,
) -> Result<(), IoError> {
    let mut v: Vertex = builder.blank();
    for i in range {
        let result = (|| {
            dec.begin()?;
            let at = dec.at();
            for &(target, ty) in &plan.targets {
                match target {
                    Target::SkipList(count, item) => {
                        let n = dec.index(count)?;
                        dec.skip(item, n)?;
                    }
                    Target::Position(a) => v.position[a] = dec.value::<S>(ty)?,
                    Target::Normal(a) => v.normal[a] = dec.value::<S>(ty)?,
                    Target::Confidence => v.confidence = dec.value::<S>(ty)?,
                    Target::Scalar(k) => v.scalars[k] = dec.value::<S>(ty)?,
                    Target::Color(a, float) => {
                        let x = dec.value::<S>(ty)?;
                        v.color[a] = if float {
                            unit_to_channel(x)
                        } else {
                            x.clamp(0.0, 255.0) as u8
                        };
                    }
                }
            }
            dec.end()?;
            Ok::<_, String>(at)
        })();
        let at = result.map_err(|msg| instance_error(dec, element, i, msg))?;
        builder.push(&v, at);
        progress.at(dec.offset());
    }
    Ok(())
}

/// The list property holding a face's corners, if the element has one.
fn face_list(element: &Element) -> Option<usize> {
    element.properties.iter().position(|p| {
        matches!(p, Property::List { name, .. } if name == "vertex_indices" || name == "vertex_index")
    })
}

fn read_faces<D: Decoder>(
    element: &Element,
    list: usize,
    vertex_count: u64,
    faces: &mut Polygons,
    dec: &mut D,
    progress: &mut Progress,
) -> Result<(), IoError> {
    let mut corners: Vec<u32> = Vec::new();
    for i in 0..element.count {
        let result = (|| {
            dec.begin()?;
            for (k, p) in element.properties.iter().enumerate() {
                match p {
                    Property::Scalar { ty, .. } => dec.skip(*ty, 1)?,
                    Property::List { count, item, .. } if k == list => {
                        let n = dec.index(*count)?;
                        corners.clear();
                        for _ in 0..n {
                            let v = dec.index(*item)?;
                            if v >= vertex_count {
                                return Err(face_range_message(
                                    i as usize,
                                    v,
                                    vertex_count as usize,
                                ));
                            }
                            // vertex_count came from a header line, so may exceed u32.
                            corners.push(u32::try_from(v).map_err(|_| {
                                format!("vertex index {v} is larger than pss supports")
                            })?);
                        }
                    }
                    Property::List { count, item, .. } => {
                        let n = dec.index(*count)?;
                        dec.skip(*item, n)?;
                    }
                }
            }
            dec.end()
        })();
        result.map_err(|msg| instance_error(dec, element, i, msg))?;
        faces.push(&corners);
        progress.at(dec.offset());
    }
    Ok(())
}

fn skip_element<D: Decoder>(
    element: &Element,
    dec: &mut D,
    progress: &mut Progress,
) -> Result<(), IoError> {
    // Instances without properties take no bytes, and no line in ascii: nothing to skip
    // (and a huge count of them must not spin).
    if element.properties.is_empty() {
        return Ok(());
    }
    for i in 0..element.count {
        let result = (|| {
            dec.begin()?;
            for p in &element.properties {
                match p {
                    Property::Scalar { ty, .. } => dec.skip(*ty, 1)?,
                    Property::List { count, item, .. } => {
                        let n = dec.index(*count)?;
                        dec.skip(*item, n)?;
                    }
                }
            }
            dec.end()
        })();
        result.map_err(|msg| instance_error(dec, element, i, msg))?;
        progress.at(dec.offset());
    }
    Ok(())
}
