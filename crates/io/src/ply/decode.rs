//! Reading the values of a PLY body one at a time, in ascii or binary, with the position
//! of every failure.

use std::str::SplitAsciiWhitespace;

use pss_core::Real;

use crate::binary::{ByteReader, ScalarType};
use crate::error::Location;
use crate::text::{Lines, parse_real};

/// A source of PLY values. Errors are messages; the caller adds the element's name and
/// index, and the position from [`Decoder::at`].
pub(crate) trait Decoder {
    /// Starts the next element instance (in ascii, the next line).
    fn begin(&mut self) -> Result<(), String>;
    /// The next scalar of type `ty`; a float is parsed as `S` parses it.
    fn value<S: Real>(&mut self, ty: ScalarType) -> Result<f64, String>;
    /// The next scalar of type `ty` as a count or an index: a whole number `>= 0`.
    fn index(&mut self, ty: ScalarType) -> Result<u64, String>;
    /// Skips `n` scalars of type `ty`.
    fn skip(&mut self, ty: ScalarType, n: u64) -> Result<(), String>;
    /// Ends an element instance (in ascii, checks that the line has no values left).
    fn end(&mut self) -> Result<(), String>;
    /// Where the decoder is, for errors.
    fn at(&self) -> Location;
    /// Bytes of the file consumed so far, for progress.
    fn offset(&self) -> usize;
    /// The fewest bytes that the rest of the body can hold.
    fn remaining(&self) -> usize;
    /// What is left after the declared elements, in words, or `None` when nothing but
    /// blank lines (ascii) or no bytes (binary) are: [`FileInfo::surplus`](crate::FileInfo).
    fn surplus(&mut self) -> Option<String>;
}

const EOF: &str = "unexpected end of file";

/// Values of an ascii body: one element instance a line.
pub(crate) struct AsciiDecoder<'a> {
    lines: Lines<'a>,
    tokens: SplitAsciiWhitespace<'a>,
}

impl<'a> AsciiDecoder<'a> {
    pub(crate) fn new(lines: Lines<'a>) -> Self {
        AsciiDecoder {
            lines,
            tokens: "".split_ascii_whitespace(),
        }
    }

    fn token(&mut self) -> Result<&'a str, String> {
        self.tokens
            .next()
            .ok_or_else(|| "fewer values on the line than the header declares".to_string())
    }
}

fn shown(token: &str) -> String {
    token.chars().take(40).collect()
}

impl Decoder for AsciiDecoder<'_> {
    fn begin(&mut self) -> Result<(), String> {
        let line = self.lines.next_data_line(None).ok_or(EOF)?;
        self.tokens = line.split_ascii_whitespace();
        Ok(())
    }

    #[inline]
    fn value<S: Real>(&mut self, ty: ScalarType) -> Result<f64, String> {
        let t = self.token()?;
        let v = if ty.is_float() {
            parse_real::<S>(t)
        } else {
            t.parse::<i64>().ok().map(|i| i as f64)
        };
        v.ok_or_else(|| format!("`{}` is not a number of type {ty:?}", shown(t)))
    }

    #[inline]
    fn index(&mut self, _ty: ScalarType) -> Result<u64, String> {
        let t = self.token()?;
        t.parse::<u64>()
            .map_err(|_| format!("`{}` is not a valid count or index", shown(t)))
    }

    fn skip(&mut self, _ty: ScalarType, n: u64) -> Result<(), String> {
        for _ in 0..n {
            self.token()?;
        }
        Ok(())
    }

    fn end(&mut self) -> Result<(), String> {
        match self.tokens.next() {
            None => Ok(()),
            Some(_) => Err("more values on the line than the header declares".into()),
        }
    }

    fn at(&self) -> Location {
        self.lines.at()
    }

    fn offset(&self) -> usize {
        self.lines.offset()
    }

    fn remaining(&self) -> usize {
        self.lines.rest().len()
    }

    fn surplus(&mut self) -> Option<String> {
        let rest = self.lines.rest().len();
        self.lines.next_data_line(None)?;
        Some(format!(
            "{rest} bytes of data after the elements the header declares, from {}",
            self.lines.at()
        ))
    }
}

/// Values of a binary body.
pub(crate) struct BinaryDecoder<'a> {
    bytes: ByteReader<'a>,
    big_endian: bool,
}

impl<'a> BinaryDecoder<'a> {
    pub(crate) fn new(bytes: ByteReader<'a>, big_endian: bool) -> Self {
        BinaryDecoder { bytes, big_endian }
    }
}

impl Decoder for BinaryDecoder<'_> {
    fn begin(&mut self) -> Result<(), String> {
        Ok(())
    }

    #[inline]
    fn value<S: Real>(&mut self, ty: ScalarType) -> Result<f64, String> {
        let b = self.bytes.take(ty.size()).ok_or(EOF)?;
        Ok(ty.decode(b, self.big_endian))
    }

    #[inline]
    fn index(&mut self, ty: ScalarType) -> Result<u64, String> {
        let b = self.bytes.take(ty.size()).ok_or(EOF)?;
        ty.decode_index(b, self.big_endian).ok_or_else(|| {
            format!(
                "{} is not a valid count or index",
                ty.decode(b, self.big_endian)
            )
        })
    }

    fn skip(&mut self, ty: ScalarType, n: u64) -> Result<(), String> {
        let bytes = usize::try_from(n)
            .ok()
            .and_then(|n| n.checked_mul(ty.size()))
            .ok_or(EOF)?;
        self.bytes.take(bytes).ok_or(EOF)?;
        Ok(())
    }

    fn end(&mut self) -> Result<(), String> {
        Ok(())
    }

    fn at(&self) -> Location {
        Location::Byte(self.bytes.pos() as u64)
    }

    fn offset(&self) -> usize {
        self.bytes.pos()
    }

    fn remaining(&self) -> usize {
        self.bytes.remaining()
    }

    fn surplus(&mut self) -> Option<String> {
        let rest = self.bytes.remaining();
        (rest > 0).then(|| {
            format!(
                "{rest} bytes after the elements the header declares, from byte {}",
                self.bytes.pos()
            )
        })
    }
}
