//! The `.ppss` container: a magic and version, then blocks, each a four-byte tag, a
//! little-endian `u32` length, the payload and a CRC-32 of tag, length and payload.
//!
//! ```text
//! "PPSS" version(u8)
//! HEAD  the parameters: domain, degree, level count, input count, error bound, diagonal,
//!       quantisation step, the base grid and count, the base surface's radius
//! BASE  the base set: octree bytes, then its normal corrections (range-coded)
//! LEVL  one block a level: level, ρ, radius of S_P, inserted count, displacements
//! ```
//!
//! Blocks stream: a file cut after level k's block decodes levels 0..=k. Every count and
//! length is checked against the bytes that are there and against fixed caps before
//! anything is allocated for it.

use crate::error::PpssError;

/// The first four bytes of a `.ppss` file.
pub const MAGIC: &[u8; 4] = b"PPSS";
/// The format version written here. Version 2 (issue 22) gives the refinement's spacing
/// and hull tests an allowance for the rounding of positions
/// ([`crate::refine::spacing_slack`]), so that a file keeps the same samples wherever its
/// points sit; version 1 files, whose tests had none, are read with their own rule.
pub const VERSION: u8 = 2;
/// The oldest format version read here.
pub const OLDEST_VERSION: u8 = 1;
/// The most refinement levels a file may declare.
pub const MAX_LEVELS: usize = 16;

/// Appends a block to `out`.
pub fn write_block(out: &mut Vec<u8>, tag: &[u8; 4], payload: &[u8]) {
    let start = out.len();
    out.extend_from_slice(tag);
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(payload);
    let crc = crc32fast::hash(&out[start..]);
    out.extend_from_slice(&crc.to_le_bytes());
}

/// The blocks of a file, read one at a time.
pub struct Blocks<'a> {
    bytes: &'a [u8],
    at: usize,
    /// The file's format version ([`OLDEST_VERSION`] to [`VERSION`]).
    pub version: u8,
}

/// One block's tag, payload and where it starts.
pub struct Block<'a> {
    /// The four-byte tag.
    pub tag: [u8; 4],
    /// The payload (checksum verified).
    pub payload: &'a [u8],
    /// The block's offset in the file.
    pub offset: usize,
}

impl<'a> Blocks<'a> {
    /// Checks magic and version and positions at the first block.
    pub fn new(bytes: &'a [u8]) -> Result<Self, PpssError> {
        if bytes.len() < 5 || &bytes[..4] != MAGIC {
            return Err(PpssError::NotPpss(
                "it does not start with the magic \"PPSS\"".into(),
            ));
        }
        if !(OLDEST_VERSION..=VERSION).contains(&bytes[4]) {
            return Err(PpssError::Version {
                found: bytes[4],
                oldest: OLDEST_VERSION,
                newest: VERSION,
            });
        }
        Ok(Blocks {
            bytes,
            at: 5,
            version: bytes[4],
        })
    }

    /// Whether every byte has been read.
    pub fn at_end(&self) -> bool {
        self.at == self.bytes.len()
    }

    /// The next block, named `what` in errors; `hint` says what is still decodable if it
    /// is cut.
    pub fn next(&mut self, what: &str, hint: &str) -> Result<Block<'a>, PpssError> {
        let offset = self.at;
        let left = self.bytes.len() - offset;
        let truncated = |needed: usize| PpssError::Truncated {
            what: what.to_string(),
            offset,
            needed,
            left,
            hint: hint.to_string(),
        };
        if left < 8 {
            return Err(truncated(12));
        }
        let head = &self.bytes[offset..offset + 8];
        let tag = [head[0], head[1], head[2], head[3]];
        let len = u32::from_le_bytes([head[4], head[5], head[6], head[7]]) as usize;
        let needed = len.checked_add(12).ok_or_else(|| truncated(usize::MAX))?;
        if left < needed {
            return Err(truncated(needed));
        }
        let end = offset + 8 + len;
        let stored = &self.bytes[end..end + 4];
        let stored = u32::from_le_bytes([stored[0], stored[1], stored[2], stored[3]]);
        if crc32fast::hash(&self.bytes[offset..end]) != stored {
            return Err(PpssError::Corrupt {
                what: "block checksum",
                reason: format!("the {what} block at byte {offset} fails its CRC-32"),
            });
        }
        self.at = end + 4;
        Ok(Block {
            tag,
            payload: &self.bytes[offset + 8..end],
            offset,
        })
    }
}

/// Little-endian fields out of a payload, with every read checked.
pub struct Fields<'a> {
    bytes: &'a [u8],
    at: usize,
    what: &'static str,
}

impl<'a> Fields<'a> {
    /// A reader over `bytes`, named `what` in errors.
    pub fn new(bytes: &'a [u8], what: &'static str) -> Self {
        Fields { bytes, at: 0, what }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], PpssError> {
        if self.bytes.len() - self.at < n {
            return Err(PpssError::Corrupt {
                what: self.what,
                reason: format!(
                    "it ends at byte {} where a field needs {n} more",
                    self.bytes.len()
                ),
            });
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }

    /// A `u8`.
    pub fn u8(&mut self) -> Result<u8, PpssError> {
        Ok(self.take(1)?[0])
    }

    /// A `u32`.
    pub fn u32(&mut self) -> Result<u32, PpssError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// A `u64`.
    pub fn u64(&mut self) -> Result<u64, PpssError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    /// A finite `f64`, else an error naming `name`.
    pub fn f64(&mut self, name: &str) -> Result<f64, PpssError> {
        let v = f64::from_bits(self.u64()?);
        if !v.is_finite() {
            return Err(PpssError::Corrupt {
                what: self.what,
                reason: format!("{name} is {v}"),
            });
        }
        Ok(v)
    }

    /// `n` bytes.
    pub fn bytes(&mut self, n: usize) -> Result<&'a [u8], PpssError> {
        self.take(n)
    }

    /// Fails unless every byte has been read.
    pub fn finish(&self) -> Result<(), PpssError> {
        if self.at != self.bytes.len() {
            return Err(PpssError::Corrupt {
                what: self.what,
                reason: format!("{} bytes are left over", self.bytes.len() - self.at),
            });
        }
        Ok(())
    }
}

/// Little-endian fields into a payload.
#[derive(Default)]
pub struct Payload(pub Vec<u8>);

impl Payload {
    /// Appends a `u8`.
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.0.push(v);
        self
    }
    /// Appends a `u32`.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// Appends a `u64`.
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// Appends an `f64`, bit for bit.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.u64(v.to_bits())
    }
    /// Appends bytes.
    pub fn bytes(&mut self, v: &[u8]) -> &mut Self {
        self.0.extend_from_slice(v);
        self
    }
}
