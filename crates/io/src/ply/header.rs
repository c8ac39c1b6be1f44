//! The PLY header: format line, elements and their properties.

use crate::binary::ScalarType;
use crate::error::{IoError, Location};
use crate::text::Lines;

/// How the body of a PLY file is encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PlyEncoding {
    /// One element per text line.
    Ascii,
    /// Binary, least significant byte first (the default: the most common, and the
    /// fastest to read on usual machines).
    #[default]
    BinaryLittleEndian,
    /// Binary, most significant byte first.
    BinaryBigEndian,
}

impl PlyEncoding {
    /// The name used on the `format` line of the header.
    pub fn name(self) -> &'static str {
        match self {
            PlyEncoding::Ascii => "ascii",
            PlyEncoding::BinaryLittleEndian => "binary_little_endian",
            PlyEncoding::BinaryBigEndian => "binary_big_endian",
        }
    }
}

/// One property of an element.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Property {
    Scalar {
        name: String,
        ty: ScalarType,
    },
    List {
        name: String,
        count: ScalarType,
        item: ScalarType,
    },
}

impl Property {
    pub(crate) fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

/// An element declaration: a name, a claimed count, properties.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Element {
    pub name: String,
    pub count: u64,
    pub properties: Vec<Property>,
    /// The header line that declares it, for errors about it.
    pub line: usize,
}

impl Element {
    /// The fewest bytes one instance can take in the body: in binary, its scalars and list
    /// counts; in ascii, one character and a separator per property.
    pub(crate) fn min_size(&self, encoding: PlyEncoding) -> usize {
        let binary = encoding != PlyEncoding::Ascii;
        self.properties
            .iter()
            .map(|p| match (p, binary) {
                (Property::Scalar { ty, .. }, true) => ty.size(),
                (Property::List { count, .. }, true) => count.size(),
                (_, false) => 2,
            })
            .sum::<usize>()
            .max(1)
    }
}

/// A parsed header.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Header {
    pub encoding: PlyEncoding,
    pub elements: Vec<Element>,
    /// Byte offset of the body.
    pub body_offset: usize,
    /// Line number of the first body line.
    pub body_line: usize,
}

fn scalar_type(name: &str) -> Option<ScalarType> {
    Some(match name {
        "char" | "int8" => ScalarType::I8,
        "uchar" | "uint8" => ScalarType::U8,
        "short" | "int16" => ScalarType::I16,
        "ushort" | "uint16" => ScalarType::U16,
        "int" | "int32" => ScalarType::I32,
        "uint" | "uint32" => ScalarType::U32,
        "float" | "float32" => ScalarType::F32,
        "double" | "float64" => ScalarType::F64,
        _ => return None,
    })
}

/// The PLY name of a type, for the writer.
pub(crate) fn type_name(ty: ScalarType) -> &'static str {
    match ty {
        ScalarType::I8 => "char",
        ScalarType::U8 => "uchar",
        ScalarType::I16 => "short",
        ScalarType::U16 => "ushort",
        ScalarType::I32 | ScalarType::I64 => "int",
        ScalarType::U32 | ScalarType::U64 => "uint",
        ScalarType::F32 => "float",
        ScalarType::F64 => "double",
    }
}

/// Parses the header at the start of `bytes`.
pub(crate) fn parse(bytes: &[u8]) -> Result<Header, IoError> {
    // The header is text; the body may be binary, so only the header is checked as UTF-8.
    let end = find_end_header(bytes).ok_or_else(|| {
        IoError::parse(
            Location::Byte(0),
            "no `end_header` line: not a complete PLY header",
        )
    })?;
    let text = crate::text::utf8(&bytes[..end], 1)?;
    let mut lines = Lines::new(text, 0, 1);
    let err = |lines: &Lines, msg: String| IoError::parse(lines.at(), msg);
    match lines.next_line().map(str::trim_end) {
        Some("ply") => {}
        _ => {
            return Err(err(
                &lines,
                "not a PLY file: it does not start with `ply`".into(),
            ));
        }
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    while let Some(line) = lines.next_line() {
        let mut words = line.split_ascii_whitespace();
        match words.next() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                let e = match words.next() {
                    Some("ascii") => PlyEncoding::Ascii,
                    Some("binary_little_endian") => PlyEncoding::BinaryLittleEndian,
                    Some("binary_big_endian") => PlyEncoding::BinaryBigEndian,
                    other => {
                        return Err(err(
                            &lines,
                            format!("unknown PLY format `{}`", other.unwrap_or("")),
                        ));
                    }
                };
                encoding = Some(e);
            }
            Some("element") => {
                let (Some(name), Some(count), None) = (words.next(), words.next(), words.next())
                else {
                    return Err(err(&lines, "expected `element NAME COUNT`".into()));
                };
                let count = count.parse::<u64>().map_err(|_| {
                    err(
                        &lines,
                        format!(
                            "element count `{count}` is not a count: digits only, from 0 to {}",
                            u64::MAX
                        ),
                    )
                })?;
                if elements.iter().any(|e| e.name == name) {
                    return Err(err(&lines, format!("element `{name}` declared twice")));
                }
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                    line: lines.line(),
                });
            }
            Some("property") => {
                let words: Vec<&str> = words.collect();
                let property = match words.as_slice() {
                    ["list", count, item, name] => Property::List {
                        name: name.to_string(),
                        count: list_count_type(count)
                            .ok_or_else(|| err(&lines, format!("bad list count type `{count}`")))?,
                        item: scalar_type(item)
                            .ok_or_else(|| err(&lines, format!("unknown type `{item}`")))?,
                    },
                    [ty, name] => Property::Scalar {
                        name: name.to_string(),
                        ty: scalar_type(ty)
                            .ok_or_else(|| err(&lines, format!("unknown type `{ty}`")))?,
                    },
                    _ => {
                        return Err(err(
                            &lines,
                            "expected `property TYPE NAME` or `property list TYPE TYPE NAME`"
                                .into(),
                        ));
                    }
                };
                let Some(element) = elements.last_mut() else {
                    return Err(err(&lines, "property before any element".into()));
                };
                if element
                    .properties
                    .iter()
                    .any(|p| p.name() == property.name())
                {
                    return Err(err(
                        &lines,
                        format!("property `{}` declared twice", property.name()),
                    ));
                }
                element.properties.push(property);
            }
            Some("end_header") => break,
            Some(other) => {
                let shown: String = other.chars().take(40).collect();
                return Err(err(&lines, format!("unknown header keyword `{shown}`")));
            }
        }
    }
    let encoding = encoding.ok_or_else(|| err(&lines, "no `format` line".into()))?;
    Ok(Header {
        encoding,
        elements,
        body_offset: end,
        body_line: lines.line() + 1,
    })
}

/// A list count must be an integer type.
fn list_count_type(name: &str) -> Option<ScalarType> {
    scalar_type(name).filter(|t| !t.is_float())
}

/// The offset just past the line end of the `end_header` line.
fn find_end_header(bytes: &[u8]) -> Option<usize> {
    let mut start = 0;
    while start < bytes.len() {
        let nl = bytes[start..].iter().position(|&b| b == b'\n');
        let end = nl.map_or(bytes.len(), |i| start + i);
        let line = &bytes[start..end];
        if line.trim_ascii_end() == b"end_header" {
            return Some(nl.map_or(bytes.len(), |_| end + 1));
        }
        start = end + 1;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_elements_properties_and_body_offset() {
        let text = b"ply\r\nformat binary_big_endian 1.0\r\ncomment hi\r\nelement vertex 2\r\n\
property float32 x\r\nproperty list uint8 int32 vertex_index\r\nend_header\r\nBODY";
        let h = parse(text).unwrap();
        assert_eq!(h.encoding, PlyEncoding::BinaryBigEndian);
        assert_eq!(h.elements[0].count, 2);
        assert_eq!(h.elements[0].properties.len(), 2);
        assert_eq!(&text[h.body_offset..], b"BODY");
        assert_eq!(h.body_line, 8);
        assert_eq!(h.elements[0].min_size(h.encoding), 5);
    }

    #[test]
    fn header_errors_name_the_line() {
        let e = parse(b"ply\nformat ascii 1.0\nelement vertex -3\nend_header\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 3: element count `-3` is not a count: digits only, from 0 to 18446744073709551615"
        );
        let e = parse(b"ply\nformat ascii 1.0\nproperty float x\nend_header\n").unwrap_err();
        assert_eq!(e.to_string(), "line 3: property before any element");
        // 1e21 is a whole number, but not a count as PLY writes one.
        let e = parse(b"ply\nformat ascii 1.0\nelement vertex 1e21\nend_header\n").unwrap_err();
        assert!(
            e.to_string().contains("`1e21` is not a count: digits only"),
            "{e}"
        );
        assert!(parse(b"ply\nformat ascii 1.0\n").is_err());
        assert!(parse(b"PLY\nend_header\n").is_err());
        let e =
            parse(b"ply\nformat ascii 1.0\nelement v 1\nproperty list float int i\nend_header\n")
                .unwrap_err();
        assert!(e.to_string().contains("bad list count type"), "{e}");
    }
}
