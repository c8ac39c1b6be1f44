//! Errors of pss-core.

use thiserror::Error;

/// What can go wrong when building core types from a user's data.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// A coordinate or attribute value is NaN or infinite.
    #[error("{what} of point {index} is not finite")]
    NonFinite {
        /// Which value: "position", "normal", "confidence" or a scalar's name.
        what: String,
        /// The point's index.
        index: usize,
    },
    /// An attribute does not have one value per point.
    #[error("attribute `{attribute}` has {found} values for {expected} points")]
    LengthMismatch {
        /// The attribute's name.
        attribute: String,
        /// The number of points.
        expected: usize,
        /// The number of values given.
        found: usize,
    },
    /// The operation needs at least one point.
    #[error("{0}: the point set is empty")]
    Empty(&'static str),
    /// A parameter is out of its valid range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value, as given.
        value: String,
        /// What it must be instead.
        reason: &'static str,
    },
}
