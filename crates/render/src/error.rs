//! The errors of pss-render.

use std::path::PathBuf;

/// Everything that can go wrong while building a renderable model or drawing it. The
/// renderer never panics on a user's data: an empty cloud, a non-finite coordinate, a
/// zero-sized image or a degenerate camera each get one of these.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// There is nothing to draw: no points, or no triangles.
    #[error("nothing to render: {0}")]
    Empty(&'static str),
    /// A coordinate, normal or parameter is NaN or infinite.
    #[error("{what} {index} is not finite")]
    NonFinite {
        /// What was not finite: "point", "normal", "scalar", ...
        what: &'static str,
        /// Its index.
        index: usize,
    },
    /// A parameter is out of its range.
    #[error("invalid {name} {value}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: String,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// An attribute's length differs from the point or vertex count.
    #[error("{what} has {got} values for {expected} points")]
    LengthMismatch {
        /// The attribute.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The point count.
        expected: usize,
    },
    /// The MLS operator could not define the surface anywhere.
    #[error("the MLS surface: {0}")]
    Mls(#[from] pss_mls::MlsError),
    /// A triangle refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {vertex}, but there are {vertices} vertices")]
    BadFace {
        /// The face's index.
        face: usize,
        /// The vertex index it names.
        vertex: u32,
        /// The vertex count.
        vertices: usize,
    },
    /// Writing an image failed.
    #[error("{path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Encoding an image failed.
    #[error("{path}: cannot encode the image: {source}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: image::ImageError,
    },
    /// The GPU back-end (feature `gpu`) found no adapter to run on.
    #[error("GPU back-end: {0}")]
    NoAdapter(String),
    /// The GPU device failed or refused a command.
    #[error("GPU back-end: {0}")]
    Gpu(String),
}
