//! Errors of pss-denoise.

use pss_core::CoreError;
use pss_core::mesh::MeshError;
use thiserror::Error;

/// What can go wrong when denoising a mesh or a point cloud, adding noise, or measuring.
///
/// Every variant names what was wrong and where (a vertex or face index, a parameter's
/// value), so the CLI can print it as one line.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DenoiseError {
    /// A parameter is out of its valid range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter's name, as the CLI spells it.
        name: &'static str,
        /// Its value, as given.
        value: String,
        /// What it must be instead.
        reason: &'static str,
    },
    /// A vertex index does not name a vertex of the mesh.
    #[error("vertex {vertex} does not exist: the mesh has {count} vertices")]
    VertexOutOfRange {
        /// The index given.
        vertex: usize,
        /// The number of vertices.
        count: usize,
    },
    /// The input has nothing to work on (no vertices, no edges, no triangles).
    #[error("{0}")]
    Empty(&'static str),
    /// A neighbourhood is too small for the statistic asked of it (section 4.2.5).
    #[error(
        "vertex {vertex} has {found} neighbours within radius {radius}; at least {needed} are needed"
    )]
    TooFewNeighbours {
        /// The vertex (or point) whose neighbourhood was gathered.
        vertex: usize,
        /// The radius of the neighbourhood.
        radius: f64,
        /// Neighbours found, the vertex itself not counted.
        found: usize,
        /// Neighbours needed.
        needed: usize,
    },
    /// Two meshes that must share their connectivity do not.
    #[error("{what}: the denoised mesh has {found}, the ground truth {expected}")]
    ConnectivityMismatch {
        /// What differs: "vertices", "faces", or "the corners of face N".
        what: String,
        /// The ground truth's count.
        expected: usize,
        /// The denoised mesh's count.
        found: usize,
    },
    /// The enclosed volume cannot be restored or compared (section 4.2.3): it is zero, not
    /// finite, or of the opposite sign to the volume it is to be scaled to.
    #[error(
        "cannot {action} the enclosed volume: it is {volume:e} (zero, not finite, or of the opposite sign to the original's)"
    )]
    DegenerateVolume {
        /// The volume measured.
        volume: f64,
        /// What could not be done: "restore" or "compare".
        action: &'static str,
    },
    /// A computation left a vertex at a NaN or infinite position.
    #[error("vertex {vertex} became non-finite in iteration {iteration}")]
    NonFinite {
        /// The vertex.
        vertex: usize,
        /// The iteration (from 1) in which it happened.
        iteration: usize,
    },
    /// A point cloud could not be built or updated by pss-core.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// A mesh could not be built or updated by pss-core.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// An error of the MLS surface (the [`crate::MlsProjection`] baseline).
    #[error(transparent)]
    Mls(#[from] pss_mls::MlsError),
}

/// Checks that a parameter is finite and strictly positive.
pub(crate) fn positive<S: pss_core::Real>(name: &'static str, value: S) -> Result<S, DenoiseError> {
    if value.is_finite_value() && value > S::zero() {
        Ok(value)
    } else {
        Err(DenoiseError::InvalidParameter {
            name,
            value: value.to_string(),
            reason: "it must be finite and greater than zero",
        })
    }
}
