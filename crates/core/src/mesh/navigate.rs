//! Half-edge navigation and the allocation-free 1-ring circulators.

use super::{FaceId, HalfEdgeId, HalfEdgeMesh, INVALID, VertexId};
use crate::Real;

impl<S: Real> HalfEdgeMesh<S> {
    /// Number of vertices, isolated ones included.
    #[inline]
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of (triangular) faces.
    #[inline]
    pub fn face_count(&self) -> usize {
        self.face_source.len()
    }

    /// Number of half-edges, boundary ones included: twice the number of edges.
    #[inline]
    pub fn half_edge_count(&self) -> usize {
        self.origin.len()
    }

    /// Number of (undirected) edges.
    #[inline]
    pub fn edge_count(&self) -> usize {
        self.origin.len() / 2
    }

    /// Number of vertices that no face uses.
    #[inline]
    pub fn isolated_vertex_count(&self) -> usize {
        self.isolated
    }

    /// All vertices, in index order.
    pub fn vertices(&self) -> impl ExactSizeIterator<Item = VertexId> + use<S> {
        (0..self.vertex_count() as u32).map(VertexId)
    }

    /// All faces, in index order.
    pub fn faces(&self) -> impl ExactSizeIterator<Item = FaceId> + use<S> {
        (0..self.face_count() as u32).map(FaceId)
    }

    /// All half-edges, in index order (interior ones first).
    pub fn half_edges(&self) -> impl ExactSizeIterator<Item = HalfEdgeId> + use<S> {
        (0..self.half_edge_count() as u32).map(HalfEdgeId)
    }

    /// The next half-edge around `h`'s face (or along its boundary loop).
    #[inline]
    pub fn next(&self, h: HalfEdgeId) -> HalfEdgeId {
        HalfEdgeId(self.next[h.index()])
    }

    /// The previous half-edge around `h`'s face (or along its boundary loop).
    #[inline]
    pub fn prev(&self, h: HalfEdgeId) -> HalfEdgeId {
        HalfEdgeId(self.prev[h.index()])
    }

    /// The half-edge on the other side of `h`'s edge, running the other way.
    #[inline]
    pub fn twin(&self, h: HalfEdgeId) -> HalfEdgeId {
        HalfEdgeId(self.twin[h.index()])
    }

    /// Another name for [`twin`](Self::twin) (OpenMesh's).
    #[inline]
    pub fn opposite(&self, h: HalfEdgeId) -> HalfEdgeId {
        self.twin(h)
    }

    /// The vertex `h` leaves.
    #[inline]
    pub fn origin(&self, h: HalfEdgeId) -> VertexId {
        VertexId(self.origin[h.index()])
    }

    /// The vertex `h` points to.
    #[inline]
    pub fn target(&self, h: HalfEdgeId) -> VertexId {
        VertexId(self.origin[self.twin[h.index()] as usize])
    }

    /// The face on `h`'s left, or `None` for a boundary half-edge.
    #[inline]
    pub fn face(&self, h: HalfEdgeId) -> Option<FaceId> {
        (h.index() < 3 * self.face_count()).then_some(FaceId(h.0 / 3))
    }

    /// True when `h` has no face.
    #[inline]
    pub fn is_boundary_half_edge(&self, h: HalfEdgeId) -> bool {
        h.index() >= 3 * self.face_count()
    }

    /// True when `h`'s edge lies on the boundary (one of its two half-edges has no face).
    #[inline]
    pub fn is_boundary_edge(&self, h: HalfEdgeId) -> bool {
        self.is_boundary_half_edge(h) || self.is_boundary_half_edge(self.twin(h))
    }

    /// A half-edge leaving `v`: the boundary one when `v` is on the boundary (so that
    /// circulation covers the whole fan); `None` for an isolated vertex.
    #[inline]
    pub fn outgoing_half_edge(&self, v: VertexId) -> Option<HalfEdgeId> {
        let h = self.vertex_out[v.index()];
        (h != INVALID).then_some(HalfEdgeId(h))
    }

    /// True when `v` lies on the boundary. Isolated vertices are not boundary vertices.
    #[inline]
    pub fn is_boundary_vertex(&self, v: VertexId) -> bool {
        self.outgoing_half_edge(v)
            .is_some_and(|h| self.is_boundary_half_edge(h))
    }

    /// True when no face uses `v`.
    #[inline]
    pub fn is_isolated(&self, v: VertexId) -> bool {
        self.vertex_out[v.index()] == INVALID
    }

    /// The half-edge from `a` to `b`, if they are joined by an edge.
    pub fn find_half_edge(&self, a: VertexId, b: VertexId) -> Option<HalfEdgeId> {
        self.outgoing(a).find(|&h| self.target(h) == b)
    }

    /// The first half-edge of face `f` (from its corner 0 to its corner 1).
    #[inline]
    pub fn face_half_edge(&self, f: FaceId) -> HalfEdgeId {
        HalfEdgeId(3 * f.0)
    }

    /// The three half-edges of `f`, in order (each one's `next` is the following one).
    #[inline]
    pub fn face_half_edges(&self, f: FaceId) -> [HalfEdgeId; 3] {
        let h = 3 * f.0;
        [HalfEdgeId(h), HalfEdgeId(h + 1), HalfEdgeId(h + 2)]
    }

    /// The three corners of `f`, counter-clockwise about its normal, as the input gave them.
    #[inline]
    pub fn face_vertices(&self, f: FaceId) -> [VertexId; 3] {
        let h = 3 * f.index();
        [
            VertexId(self.origin[h]),
            VertexId(self.origin[h + 1]),
            VertexId(self.origin[h + 2]),
        ]
    }

    /// The index of the input polygon that face `f` is (part of).
    #[inline]
    pub fn source_polygon(&self, f: FaceId) -> usize {
        self.face_source[f.index()] as usize
    }

    /// The half-edges leaving `v`, counter-clockwise about the vertex normal. For a boundary
    /// vertex the first one is the interior half-edge along one boundary edge and the last is
    /// the boundary half-edge along the other. Allocation-free.
    #[inline]
    pub fn outgoing(&self, v: VertexId) -> Outgoing<'_, S> {
        let out = self.vertex_out[v.index()];
        let start = if out == INVALID {
            INVALID
        } else if self.is_boundary_half_edge(HalfEdgeId(out)) {
            self.twin[self.prev[out as usize] as usize]
        } else {
            out
        };
        Outgoing {
            mesh: self,
            start,
            current: start,
        }
    }

    /// The neighbours of `v` (its 1-ring), in the order of [`outgoing`](Self::outgoing):
    /// counter-clockwise, from one boundary neighbour to the other on the boundary.
    #[inline]
    pub fn neighbours(&self, v: VertexId) -> impl Iterator<Item = VertexId> + '_ {
        self.outgoing(v).map(|h| self.target(h))
    }

    /// The faces around `v`, counter-clockwise, starting at the boundary on the boundary.
    #[inline]
    pub fn vertex_faces(&self, v: VertexId) -> impl Iterator<Item = FaceId> + '_ {
        self.outgoing(v).filter_map(|h| self.face(h))
    }

    /// The number of edges at `v` (0 for an isolated vertex).
    pub fn valence(&self, v: VertexId) -> usize {
        self.outgoing(v).count()
    }
}

/// The half-edges leaving a vertex, counter-clockwise: from [`HalfEdgeMesh::outgoing`].
#[derive(Clone, Debug)]
pub struct Outgoing<'a, S: Real> {
    mesh: &'a HalfEdgeMesh<S>,
    start: u32,
    current: u32,
}

impl<S: Real> Iterator for Outgoing<'_, S> {
    type Item = HalfEdgeId;

    #[inline]
    fn next(&mut self) -> Option<HalfEdgeId> {
        let h = self.current;
        if h == INVALID {
            return None;
        }
        // Counter-clockwise: the previous half-edge of h's face ends at h's origin; its twin
        // leaves the origin along the next edge.
        let rotated = self.mesh.twin[self.mesh.prev[h as usize] as usize];
        self.current = if rotated == self.start {
            INVALID
        } else {
            rotated
        };
        Some(HalfEdgeId(h))
    }
}
