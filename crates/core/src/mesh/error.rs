//! Errors of mesh construction.

use thiserror::Error;

/// What is wrong with a set of polygons, or why a mesh cannot be built from them.
///
/// Face numbers are indices of the input polygons (before triangulation); vertex numbers are
/// indices into the input positions.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum MeshError {
    /// A polygon refers to a vertex that does not exist.
    #[error(
        "face {face} corner {corner}: vertex index {index} is out of range ({vertex_count} vertices)"
    )]
    IndexOutOfRange {
        /// The polygon's index.
        face: usize,
        /// The corner's position within the polygon.
        corner: usize,
        /// The vertex index found there.
        index: u32,
        /// The number of vertices.
        vertex_count: usize,
    },
    /// A polygon has fewer than three corners.
    #[error("face {face} has {corners} corners (at least 3 are needed)")]
    TooFewCorners {
        /// The polygon's index.
        face: usize,
        /// How many corners it has.
        corners: usize,
    },
    /// A polygon uses one vertex at two corners.
    #[error("face {face} uses vertex {vertex} more than once")]
    RepeatedVertex {
        /// The polygon's index.
        face: usize,
        /// The repeated vertex.
        vertex: u32,
    },
    /// An edge belongs to more than two faces.
    #[error("edge ({a}, {b}) is shared by {} faces ({})", .faces.len(), join(.faces))]
    NonManifoldEdge {
        /// The edge's smaller vertex index.
        a: u32,
        /// The edge's larger vertex index.
        b: u32,
        /// The faces that use it, in increasing order.
        faces: Vec<usize>,
    },
    /// Two faces traverse an edge in the same direction: their orientations disagree.
    #[error(
        "edge ({a}, {b}) is used in the same direction by faces {} and {} (inconsistent orientation)",
        .faces[0], .faces[1]
    )]
    InconsistentOrientation {
        /// The vertex both faces leave along the edge.
        a: u32,
        /// The vertex both faces reach along the edge.
        b: u32,
        /// The two faces.
        faces: [usize; 2],
    },
    /// The faces around a vertex form more than one fan (a "bow-tie").
    #[error("vertex {vertex} is non-manifold: its faces form {fans} separate fans (bow-tie)")]
    NonManifoldVertex {
        /// The vertex.
        vertex: u32,
        /// How many fans its faces form.
        fans: usize,
    },
    /// Triangulating a polygon created a diagonal that other faces already use as an edge.
    #[error("triangulating face {face} creates edge ({a}, {b}), which other faces already use")]
    TriangulationConflict {
        /// The polygon's index.
        face: usize,
        /// One end of the edge.
        a: u32,
        /// The other end.
        b: u32,
    },
    /// The mesh has more elements than `u32` handles can address.
    #[error("too many {what} ({count}) for 32-bit mesh handles")]
    TooLarge {
        /// Which elements: "vertices", "corners".
        what: &'static str,
        /// How many there are.
        count: usize,
    },
    /// New positions do not have one entry per vertex.
    #[error("expected {expected} positions (one per vertex), got {found}")]
    PositionCount {
        /// The mesh's vertex count.
        expected: usize,
        /// The number of positions given.
        found: usize,
    },
}

/// `5, 9, 77`.
fn join(faces: &[usize]) -> String {
    faces
        .iter()
        .map(|f| f.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
