//! The half-edge mesh: a triangle mesh with constant-time adjacency, built from indexed
//! polygons.
//!
//! [`HalfEdgeMesh`] stores positions in a `Vec<Point3<S>>` and the connectivity in flat `u32`
//! arrays addressed by the handles [`VertexId`], [`HalfEdgeId`] and [`FaceId`]. The topology
//! is fixed once built; positions can be moved ([`HalfEdgeMesh::set_positions`],
//! [`HalfEdgeMesh::positions_mut`]), which is what the denoiser needs.
//!
//! # Building
//!
//! [`HalfEdgeMesh::from_polygons`] checks the polygons (index range, degenerate faces,
//! non-manifold edges, inconsistent orientation, non-manifold vertices) and fails with a
//! [`MeshError`] naming the first offending element; it never changes the input.
//! [`diagnose`] lists every problem without failing, and
//! [`HalfEdgeMesh::from_polygons_repaired`] is the explicit repair step, whose
//! [`RepairReport`] lists every change it made.
//!
//! Polygons with more than three corners are triangulated (see
//! [`HalfEdgeMesh::from_polygons`]): a fan from the first corner when the polygon is convex in
//! its best-fit plane, ear clipping in that plane otherwise.
//!
//! # Layout and conventions
//!
//! - Face `f` owns the interior half-edges `3f`, `3f + 1`, `3f + 2`; half-edge `3f + i` runs
//!   from corner `i` to corner `i + 1 (mod 3)`, in the order the input gave. Boundary
//!   half-edges (no face) come after all interior ones.
//! - A face's corners run counter-clockwise seen from the side its normal points to
//!   (right-hand rule), so a consistently oriented closed mesh has outward normals when the
//!   input's faces are counter-clockwise seen from outside.
//! - The outgoing half-edge of a boundary vertex is its boundary half-edge.
//! - Circulation around a vertex is counter-clockwise about the vertex normal; for a boundary
//!   vertex it starts at the boundary (the first neighbour is a boundary neighbour, the last
//!   neighbour the other one).

mod build;
mod error;
mod geometry;
mod navigate;
mod neighbourhood;
mod pairing;
mod repair;
mod topology;
mod triangulate;
mod validate;

#[cfg(test)]
mod tests;

pub use error::MeshError;
pub use navigate::Outgoing;
pub use neighbourhood::Neighbourhood;
pub use repair::RepairReport;
pub use topology::Components;
pub use validate::{TopologyReport, diagnose};

use crate::{Point3, Real};

/// Marks "no element" in the connectivity arrays.
const INVALID: u32 = u32::MAX;

macro_rules! handle {
    ($(#[$meta:meta])* $name:ident) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub struct $name(pub u32);

        impl $name {
            /// The handle as an index into per-element arrays.
            #[inline]
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{}", self.0)
            }
        }
    };
}

handle!(
    /// A vertex of a [`HalfEdgeMesh`]: an index into its positions.
    VertexId
);
handle!(
    /// A half-edge of a [`HalfEdgeMesh`]: `3f + i` for the interior half-edges of face `f`,
    /// boundary half-edges after those.
    HalfEdgeId
);
handle!(
    /// A (triangular) face of a [`HalfEdgeMesh`].
    FaceId
);

/// A manifold, consistently oriented triangle mesh with half-edge connectivity.
///
/// Every accessor that takes a handle panics if the handle does not belong to this mesh (as
/// slice indexing does); handles from the mesh's own iterators and circulators are always
/// valid. Nothing built from a user's data panics: construction reports problems as
/// [`MeshError`].
///
/// ```
/// use pss_core::{HalfEdgeMesh, Point3, Polygons, VertexId};
///
/// // A unit square given as one quad, triangulated as a fan.
/// let positions = vec![
///     Point3::new(0.0, 0.0, 0.0),
///     Point3::new(1.0, 0.0, 0.0),
///     Point3::new(1.0, 1.0, 0.0),
///     Point3::new(0.0, 1.0, 0.0),
/// ];
/// let mut quad = Polygons::new();
/// quad.push(&[0, 1, 2, 3]);
/// let mesh = HalfEdgeMesh::from_polygons(positions, &quad)?;
/// assert_eq!(mesh.face_count(), 2);
/// // Counter-clockwise about +z, from one boundary neighbour to the other.
/// let ring: Vec<VertexId> = mesh.neighbours(VertexId(0)).collect();
/// assert_eq!(ring, [VertexId(1), VertexId(2), VertexId(3)]);
/// // The boundary runs clockwise, starting at the origin of its first boundary half-edge.
/// assert_eq!(mesh.boundary_loops(), [[VertexId(1), VertexId(0), VertexId(3), VertexId(2)]]);
/// # Ok::<(), pss_core::MeshError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct HalfEdgeMesh<S: Real> {
    positions: Vec<Point3<S>>,
    /// Origin vertex of each half-edge.
    origin: Vec<u32>,
    /// Opposite half-edge of each half-edge (always valid).
    twin: Vec<u32>,
    /// Next half-edge in the face (or along the boundary loop).
    next: Vec<u32>,
    /// Previous half-edge in the face (or along the boundary loop).
    prev: Vec<u32>,
    /// One outgoing half-edge per vertex (the boundary one on the boundary), or `INVALID`.
    vertex_out: Vec<u32>,
    /// Index of the input polygon each triangle came from.
    face_source: Vec<u32>,
    /// Number of vertices that no face uses.
    isolated: usize,
}
