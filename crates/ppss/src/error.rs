//! What can go wrong in encoding or decoding a progressive point set surface.

use pss_mls::MlsError;
use thiserror::Error;

/// Errors of the PPSS encoder and decoder. A decoder error names the block and what in it
/// is wrong; nothing in a file is trusted before it is checked.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PpssError {
    /// A parameter is out of range.
    #[error("invalid {name} {value}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: String,
        /// What it must be.
        reason: &'static str,
    },
    /// The input cannot be encoded (too few points, no surface).
    #[error("cannot encode: {0}")]
    Input(String),
    /// An MLS step failed where it has to succeed (the input's own surface).
    #[error(transparent)]
    Mls(#[from] MlsError),
    /// The file is not a `.ppss` file.
    #[error("not a .ppss file: {0}")]
    NotPpss(String),
    /// The file is of a version this decoder does not read.
    #[error("unsupported .ppss version {found} (this decoder reads versions {oldest} to {newest})")]
    Version {
        /// The file's version.
        found: u8,
        /// The oldest version read here.
        oldest: u8,
        /// The newest version read here (the one written).
        newest: u8,
    },
    /// The file ends inside a block.
    #[error(
        "truncated: the {what} block starting at byte {offset} needs {needed} bytes, {left} are left{hint}"
    )]
    Truncated {
        /// Which block.
        what: String,
        /// Where it starts.
        offset: usize,
        /// Bytes it needs.
        needed: usize,
        /// Bytes left in the file.
        left: usize,
        /// What can still be decoded, if anything.
        hint: String,
    },
    /// A block's content is inconsistent: bad checksum, impossible count, bad code.
    #[error("corrupt {what}: {reason}")]
    Corrupt {
        /// Which block or stream.
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The decoder regenerated a different point count than the encoder saw: the file was
    /// made by an incompatible encoder or the platform computes differently.
    #[error(
        "level {level}: the decoder generates {found} candidate points where the encoder coded {expected}; the file and this decoder are out of step (see the crate docs on determinism)"
    )]
    OutOfStep {
        /// The level.
        level: usize,
        /// Points the file holds displacements for.
        expected: usize,
        /// Points the decoder generated.
        found: usize,
    },
    /// A level beyond those in the file was asked for.
    #[error("level {asked} asked for, but the file holds levels 0..={available}")]
    NoSuchLevel {
        /// The level asked for.
        asked: usize,
        /// The last level in the file.
        available: usize,
    },
}
