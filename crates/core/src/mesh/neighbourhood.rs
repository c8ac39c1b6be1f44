//! k-ring and radius neighbourhoods, gathered by breadth-first search into a buffer the caller
//! reuses, so that repeated queries allocate nothing once the buffer has grown.

use super::{FaceId, HalfEdgeMesh, VertexId};
use crate::Real;

/// A neighbourhood of a vertex: the vertices in breadth-first order, split into rings by
/// edge distance, and (for [`HalfEdgeMesh::k_ring`]) the faces, or (for
/// [`HalfEdgeMesh::radius_neighbourhood`]) the squared distances.
///
/// Reuse one buffer for many queries: it keeps its storage and a per-vertex visit stamp, so a
/// query costs only the neighbourhood it visits.
#[derive(Clone, Debug, Default)]
pub struct Neighbourhood<S: Real> {
    vertices: Vec<VertexId>,
    ring_ends: Vec<usize>,
    faces: Vec<FaceId>,
    distances_squared: Vec<S>,
    vertex_stamp: Vec<u32>,
    face_stamp: Vec<u32>,
    stamp: u32,
}

impl<S: Real> Neighbourhood<S> {
    /// An empty buffer.
    pub fn new() -> Self {
        Self::default()
    }

    /// The vertices, in breadth-first order: the centre first, then ring 1 (in the centre's
    /// counter-clockwise order), then ring 2 and so on.
    pub fn vertices(&self) -> &[VertexId] {
        &self.vertices
    }

    /// The number of vertices.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// True when no query has filled the buffer yet.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Ring `i`: the vertices `i` edges away from the centre (ring 0 is the centre); empty past
    /// the last ring.
    pub fn ring(&self, i: usize) -> &[VertexId] {
        match i {
            0 => &self.vertices[..self.ring_ends.first().copied().unwrap_or(0)],
            _ => match (self.ring_ends.get(i - 1), self.ring_ends.get(i)) {
                (Some(&a), Some(&b)) => &self.vertices[a..b],
                _ => &[],
            },
        }
    }

    /// The number of non-empty rings, the centre's included.
    pub fn ring_count(&self) -> usize {
        self.ring_ends.len()
    }

    /// The faces of a [`HalfEdgeMesh::k_ring`] query; empty after a radius query.
    pub fn faces(&self) -> &[FaceId] {
        &self.faces
    }

    /// The squared distance of each vertex to the centre, in the order of
    /// [`vertices`](Self::vertices), after a [`HalfEdgeMesh::radius_neighbourhood`] query;
    /// empty after a k-ring query.
    pub fn distances_squared(&self) -> &[S] {
        &self.distances_squared
    }

    /// Clears the results and returns a fresh stamp, sizing the marks for the mesh.
    fn begin(&mut self, vertices: usize, faces: usize) -> u32 {
        self.vertices.clear();
        self.ring_ends.clear();
        self.faces.clear();
        self.distances_squared.clear();
        self.vertex_stamp.resize(vertices, 0);
        self.face_stamp.resize(faces, 0);
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.vertex_stamp.fill(0);
            self.face_stamp.fill(0);
            self.stamp = 1;
        }
        self.stamp
    }

    /// Records the end of the current ring when it is not empty.
    fn close_ring(&mut self) {
        if self.ring_ends.last() != Some(&self.vertices.len()) {
            self.ring_ends.push(self.vertices.len());
        }
    }
}

impl<S: Real> HalfEdgeMesh<S> {
    /// The k-ring of `v`: every vertex at most `k` edges away, in breadth-first order (each
    /// vertex's neighbours counter-clockwise), and every face that has a vertex at most `k − 1`
    /// edges away (so `k = 1` gives the faces around `v`), in the order they are first met
    /// walking the vertices in that order, each vertex's faces counter-clockwise.
    pub fn k_ring(&self, v: VertexId, k: usize, out: &mut Neighbourhood<S>) {
        let stamp = out.begin(self.vertex_count(), self.face_count());
        out.vertex_stamp[v.index()] = stamp;
        out.vertices.push(v);
        out.close_ring();
        let mut ring_start = 0;
        for _ in 0..k {
            let ring_end = out.vertices.len();
            for i in ring_start..ring_end {
                let u = out.vertices[i];
                for h in self.outgoing(u) {
                    let w = self.target(h);
                    if out.vertex_stamp[w.index()] != stamp {
                        out.vertex_stamp[w.index()] = stamp;
                        out.vertices.push(w);
                    }
                    if let Some(f) = self.face(h) {
                        if out.face_stamp[f.index()] != stamp {
                            out.face_stamp[f.index()] = stamp;
                            out.faces.push(f);
                        }
                    }
                }
            }
            if out.vertices.len() == ring_end {
                break;
            }
            out.close_ring();
            ring_start = ring_end;
        }
    }

    /// The vertices connected to `v` through the mesh within Euclidean distance `radius` of
    /// `v`: a breadth-first search over edges that does not go past vertices farther than
    /// `radius` (so a vertex inside the ball but reachable only through vertices outside it is
    /// left out). This is the neighbourhood of the bilateral denoiser (thesis chapter 4).
    ///
    /// `v` comes first (at distance 0), then the others in breadth-first order, with their
    /// squared distances in [`Neighbourhood::distances_squared`]. A negative or NaN radius
    /// gives `v` alone.
    pub fn radius_neighbourhood(&self, v: VertexId, radius: S, out: &mut Neighbourhood<S>) {
        let stamp = out.begin(self.vertex_count(), 0);
        let centre = self.position(v);
        let limit = if radius >= S::zero() {
            radius * radius
        } else {
            -S::one()
        };
        out.vertex_stamp[v.index()] = stamp;
        out.vertices.push(v);
        out.distances_squared.push(S::zero());
        out.close_ring();
        let mut ring_end = 1;
        let mut i = 0;
        while i < out.vertices.len() {
            let u = out.vertices[i];
            for w in self.neighbours(u) {
                if out.vertex_stamp[w.index()] != stamp {
                    out.vertex_stamp[w.index()] = stamp;
                    let d2 = (self.position(w) - centre).norm_squared();
                    if d2 <= limit {
                        out.vertices.push(w);
                        out.distances_squared.push(d2);
                    }
                }
            }
            i += 1;
            if i == ring_end {
                out.close_ring();
                ring_end = out.vertices.len();
            }
        }
    }
}
