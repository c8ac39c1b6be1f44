//! The PCD v0.7 header.

use crate::binary::ScalarType;
use crate::error::{IoError, Location};
use crate::text::Lines;

/// How the data of a PCD file is encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PcdEncoding {
    /// One point a line.
    Ascii,
    /// Raw little-endian records, one point after another.
    #[default]
    Binary,
    /// LZF-compressed, field by field.
    BinaryCompressed,
}

impl PcdEncoding {
    /// The name on the `DATA` line.
    pub fn name(self) -> &'static str {
        match self {
            PcdEncoding::Ascii => "ascii",
            PcdEncoding::Binary => "binary",
            PcdEncoding::BinaryCompressed => "binary_compressed",
        }
    }
}

/// One field: a name, a scalar type and a count of values.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Field {
    pub name: String,
    pub ty: ScalarType,
    pub count: usize,
}

/// A parsed header.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Header {
    pub fields: Vec<Field>,
    pub points: u64,
    pub encoding: PcdEncoding,
    /// Byte offset of the data.
    pub data_offset: usize,
    /// Line number of the first data line.
    pub data_line: usize,
}

impl Header {
    /// Bytes of one point's record.
    pub(crate) fn point_size(&self) -> usize {
        self.fields.iter().map(|f| f.ty.size() * f.count).sum()
    }
}

fn field_type(kind: &str, size: &str) -> Option<ScalarType> {
    Some(match (kind, size) {
        ("I", "1") => ScalarType::I8,
        ("I", "2") => ScalarType::I16,
        ("I", "4") => ScalarType::I32,
        ("I", "8") => ScalarType::I64,
        ("U", "1") => ScalarType::U8,
        ("U", "2") => ScalarType::U16,
        ("U", "4") => ScalarType::U32,
        ("U", "8") => ScalarType::U64,
        ("F", "4") => ScalarType::F32,
        ("F", "8") => ScalarType::F64,
        _ => return None,
    })
}

/// Parses the header at the start of `bytes`. The `VIEWPOINT` is read and ignored: the
/// points are returned as stored, in the sensor's frame.
pub(crate) fn parse(bytes: &[u8]) -> Result<Header, IoError> {
    // The header is text up to the end of the `DATA` line; the data may be binary.
    let mut end = None;
    let mut start = 0;
    while start < bytes.len() {
        let nl = bytes[start..].iter().position(|&b| b == b'\n');
        let stop = nl.map_or(bytes.len(), |i| start + i);
        if bytes[start..stop].starts_with(b"DATA") {
            end = Some(nl.map_or(bytes.len(), |_| stop + 1));
            break;
        }
        start = stop + 1;
    }
    let end = end.ok_or_else(|| {
        IoError::parse(
            Location::Byte(0),
            "no `DATA` line: not a complete PCD header",
        )
    })?;
    let text = crate::text::utf8(&bytes[..end], 1)?;
    let mut lines = Lines::new(text, 0, 1);
    let (mut names, mut sizes, mut types, mut counts) = (None, None, None, None);
    let (mut width, mut height, mut points, mut encoding) = (None, None, None, None);
    let number = |lines: &Lines, t: Option<&str>, what: &str| -> Result<u64, IoError> {
        t.and_then(|t| t.parse::<u64>().ok()).ok_or_else(|| {
            IoError::parse(
                lines.at(),
                format!(
                    "{what} must be a count: digits only, from 0 to {}",
                    u64::MAX
                ),
            )
        })
    };
    while let Some(line) = lines.next_data_line(Some('#')) {
        let mut words = line.split_ascii_whitespace();
        let key = words.next().unwrap_or("");
        let rest: Vec<&str> = words.collect();
        match key {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" => names = Some(rest),
            "SIZE" => sizes = Some(rest),
            "TYPE" => types = Some(rest),
            "COUNT" => counts = Some(rest),
            "WIDTH" => width = Some(number(&lines, rest.first().copied(), "WIDTH")?),
            "HEIGHT" => height = Some(number(&lines, rest.first().copied(), "HEIGHT")?),
            "POINTS" => points = Some(number(&lines, rest.first().copied(), "POINTS")?),
            "DATA" => {
                encoding = Some(match rest.first().copied() {
                    Some("ascii") => PcdEncoding::Ascii,
                    Some("binary") => PcdEncoding::Binary,
                    Some("binary_compressed") => PcdEncoding::BinaryCompressed,
                    other => {
                        let shown: String = other.unwrap_or("").chars().take(30).collect();
                        return Err(IoError::parse(
                            lines.at(),
                            format!("unknown DATA encoding `{shown}`"),
                        ));
                    }
                });
                break;
            }
            other => {
                let shown: String = other.chars().take(30).collect();
                return Err(IoError::parse(
                    lines.at(),
                    format!("unknown header keyword `{shown}`"),
                ));
            }
        }
    }
    let at = lines.at();
    let missing = |what: &str| IoError::parse(at, format!("the header has no {what} line"));
    let names = names.ok_or_else(|| missing("FIELDS"))?;
    let sizes = sizes.ok_or_else(|| missing("SIZE"))?;
    let types = types.ok_or_else(|| missing("TYPE"))?;
    let encoding = encoding.ok_or_else(|| missing("DATA"))?;
    if sizes.len() != names.len() || types.len() != names.len() {
        return Err(IoError::parse(
            at,
            "FIELDS, SIZE and TYPE have different lengths",
        ));
    }
    let counts: Vec<usize> = match counts {
        None => vec![1; names.len()],
        Some(c) if c.len() == names.len() => c
            .iter()
            .map(|t| {
                t.parse::<usize>()
                    .ok()
                    .filter(|&n| (1..=1 << 16).contains(&n))
            })
            .collect::<Option<_>>()
            .ok_or_else(|| {
                IoError::parse(at, "COUNT values must be whole numbers from 1 to 65536")
            })?,
        Some(_) => {
            return Err(IoError::parse(
                at,
                "COUNT and FIELDS have different lengths",
            ));
        }
    };
    let mut fields = Vec::with_capacity(names.len());
    for (i, name) in names.iter().enumerate() {
        let ty = field_type(types[i], sizes[i]).ok_or_else(|| {
            IoError::parse(
                at,
                format!(
                    "field `{name}`: TYPE {} with SIZE {} is not supported",
                    types[i], sizes[i]
                ),
            )
        })?;
        if *name != "_" && fields.iter().any(|f: &Field| f.name == *name) {
            return Err(IoError::parse(at, format!("field `{name}` appears twice")));
        }
        fields.push(Field {
            name: name.to_string(),
            ty,
            count: counts[i],
        });
    }
    let points = match (points, width, height) {
        (Some(p), _, _) => p,
        (None, Some(w), Some(h)) => w.saturating_mul(h),
        _ => return Err(missing("POINTS")),
    };
    Ok(Header {
        fields,
        points,
        encoding,
        data_offset: end,
        data_line: lines.line() + 1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_fields_and_defaults() {
        let text = b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\n\
WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA binary\nXX";
        let h = parse(text).unwrap();
        assert_eq!(h.fields.len(), 4);
        assert_eq!(h.point_size(), 16);
        assert_eq!(h.points, 2);
        assert_eq!(h.encoding, PcdEncoding::Binary);
        assert_eq!(&text[h.data_offset..], b"XX");
    }

    #[test]
    fn header_errors() {
        assert!(parse(b"FIELDS x\nSIZE 4\nTYPE F\nPOINTS 1\n").is_err());
        let e = parse(b"FIELDS x y\nSIZE 4\nTYPE F\nPOINTS 1\nDATA ascii\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 5: FIELDS, SIZE and TYPE have different lengths"
        );
        assert!(parse(b"FIELDS x\nSIZE 3\nTYPE F\nPOINTS 1\nDATA ascii\n").is_err());
        assert!(parse(b"FIELDS x\nSIZE 4\nTYPE F\nPOINTS -1\nDATA ascii\n").is_err());
    }
}
