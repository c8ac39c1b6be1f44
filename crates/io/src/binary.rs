//! Scalar types of the binary formats (PLY and PCD) and a bounds-checked byte cursor.

/// A scalar type as stored in a binary file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ScalarType {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl ScalarType {
    /// Size in bytes.
    pub(crate) fn size(self) -> usize {
        match self {
            ScalarType::I8 | ScalarType::U8 => 1,
            ScalarType::I16 | ScalarType::U16 => 2,
            ScalarType::I32 | ScalarType::U32 | ScalarType::F32 => 4,
            ScalarType::I64 | ScalarType::U64 | ScalarType::F64 => 8,
        }
    }

    /// True for the two floating-point types.
    pub(crate) fn is_float(self) -> bool {
        matches!(self, ScalarType::F32 | ScalarType::F64)
    }

    /// The value in `bytes` (exactly [`Self::size`] of them), as `f64`; exact for every
    /// type but 64-bit integers past 2^53.
    #[inline]
    pub(crate) fn decode(self, bytes: &[u8], big_endian: bool) -> f64 {
        macro_rules! get {
            ($t:ty, $n:literal) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&bytes[..$n]);
                if big_endian {
                    <$t>::from_be_bytes(a) as f64
                } else {
                    <$t>::from_le_bytes(a) as f64
                }
            }};
        }
        match self {
            ScalarType::I8 => bytes[0] as i8 as f64,
            ScalarType::U8 => bytes[0] as f64,
            ScalarType::I16 => get!(i16, 2),
            ScalarType::U16 => get!(u16, 2),
            ScalarType::I32 => get!(i32, 4),
            ScalarType::U32 => get!(u32, 4),
            ScalarType::I64 => get!(i64, 8),
            ScalarType::U64 => get!(u64, 8),
            ScalarType::F32 => get!(f32, 4),
            ScalarType::F64 => get!(f64, 8),
        }
    }

    /// The value in `bytes` as a non-negative integer (a list count or an index), or
    /// `None` when it is negative or not an integer.
    #[inline]
    pub(crate) fn decode_index(self, bytes: &[u8], big_endian: bool) -> Option<u64> {
        let v = self.decode(bytes, big_endian);
        (v >= 0.0 && v.fract() == 0.0 && v < 1.8e19).then_some(v as u64)
    }
}

/// A cursor over a byte slice whose reads fail, instead of panicking, past the end.
pub(crate) struct ByteReader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> ByteReader<'a> {
    /// A cursor at byte `pos` of `bytes`.
    pub(crate) fn new(bytes: &'a [u8], pos: usize) -> Self {
        ByteReader {
            bytes,
            pos: pos.min(bytes.len()),
        }
    }

    /// The offset of the next byte.
    pub(crate) fn pos(&self) -> usize {
        self.pos
    }

    /// Bytes left.
    pub(crate) fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// The next `n` bytes, or `None` when fewer are left (the cursor stays put).
    #[inline]
    pub(crate) fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.bytes.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decode_both_byte_orders() {
        assert_eq!(ScalarType::I16.decode(&[0xff, 0xfe], false), -257.0);
        assert_eq!(ScalarType::I16.decode(&[0xff, 0xfe], true), -2.0);
        assert_eq!(ScalarType::F32.decode(&1.5f32.to_be_bytes(), true), 1.5);
        assert_eq!(ScalarType::I8.decode(&[0x80], true), -128.0);
        assert_eq!(ScalarType::I8.decode_index(&[0x80], true), None);
        assert_eq!(
            ScalarType::F32.decode_index(&0.5f32.to_le_bytes(), false),
            None
        );
        assert_eq!(
            ScalarType::U32.decode_index(&7u32.to_le_bytes(), false),
            Some(7)
        );
    }

    #[test]
    fn reads_past_the_end_fail() {
        let mut r = ByteReader::new(&[1, 2, 3], 1);
        assert_eq!(r.take(3), None);
        assert_eq!(r.take(2), Some(&[2u8, 3][..]));
        assert_eq!(r.remaining(), 0);
        assert_eq!(r.take(usize::MAX), None);
    }
}
