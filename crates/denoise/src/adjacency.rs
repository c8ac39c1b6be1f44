//! A compact copy of a mesh's vertex adjacency for the filter's inner loop.
//!
//! [`HalfEdgeMesh::radius_neighbourhood`] walks half-edges (origin, twin, next per step) and
//! marks visits in an array over all vertices; on the 37K-vertex bunny, whose vertex order
//! has little locality, that walk was memory-bound at about 7 µs per query. Here each
//! vertex's 1-ring and faces are contiguous (compressed rows), and a neighbourhood of ~20
//! vertices checks visits in its own short list, so a query touches little memory. The
//! search is the mesh's, step for step: the same vertices in the same breadth-first order,
//! so the filter's sums, and its bits, are unchanged (the `updates_are_jacobi` test checks
//! a pass against the mesh's own query).

use pss_core::mesh::HalfEdgeMesh;
use pss_core::{Point3, Real};

/// Compressed rows of the 1-ring and the faces of every vertex, in the mesh's
/// counter-clockwise order.
pub(crate) struct Adjacency {
    ring_start: Vec<u32>,
    ring: Vec<u32>,
    face_start: Vec<u32>,
    faces: Vec<u32>,
}

impl Adjacency {
    /// The adjacency of `mesh`.
    pub(crate) fn new<S: Real>(mesh: &HalfEdgeMesh<S>) -> Self {
        let n = mesh.vertex_count();
        let mut a = Adjacency {
            ring_start: Vec::with_capacity(n + 1),
            ring: Vec::with_capacity(mesh.half_edge_count()),
            face_start: Vec::with_capacity(n + 1),
            faces: Vec::with_capacity(3 * mesh.face_count()),
        };
        a.ring_start.push(0);
        a.face_start.push(0);
        for v in mesh.vertices() {
            a.ring.extend(mesh.neighbours(v).map(|u| u.0));
            a.faces.extend(mesh.vertex_faces(v).map(|f| f.0));
            a.ring_start.push(a.ring.len() as u32);
            a.face_start.push(a.faces.len() as u32);
        }
        a
    }

    /// The 1-ring of `v`.
    #[inline]
    pub(crate) fn ring(&self, v: usize) -> &[u32] {
        &self.ring[self.ring_start[v] as usize..self.ring_start[v + 1] as usize]
    }

    /// The faces around `v`.
    #[inline]
    pub(crate) fn faces(&self, v: usize) -> &[u32] {
        &self.faces[self.face_start[v] as usize..self.face_start[v + 1] as usize]
    }

    /// [`HalfEdgeMesh::radius_neighbourhood`] of `v` over `positions`, into `out`: `v`
    /// first, then the vertices within `radius` reachable through such vertices, in the
    /// same breadth-first order.
    pub(crate) fn within<S: Real>(
        &self,
        positions: &[Point3<S>],
        v: usize,
        radius: S,
        out: &mut Vec<u32>,
    ) {
        out.clear();
        out.push(v as u32);
        let centre = positions[v];
        let limit = radius * radius;
        let mut i = 0;
        while i < out.len() {
            let u = out[i] as usize;
            for &w in self.ring(u) {
                // Vertices outside the ball are not recorded, so they may be tested again
                // from another vertex: the same answer, and the order of the accepted ones
                // is the mesh's.
                if !out.contains(&w) && (positions[w as usize] - centre).norm_squared() <= limit {
                    out.push(w);
                }
            }
            i += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Adjacency;
    use pss_core::Point3;
    use pss_core::mesh::{HalfEdgeMesh, Neighbourhood, VertexId};

    #[test]
    fn same_neighbourhoods_as_the_mesh() {
        let n = 12;
        let mut p = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let z = 0.3 * ((i * 7 + j * 3) % 5) as f64;
                p.push(Point3::new(i as f64, j as f64, z));
            }
        }
        let mut t = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = (j * n + i) as u32;
                t.push([a, a + 1, a + n as u32 + 1]);
                t.push([a, a + n as u32 + 1, a + n as u32]);
            }
        }
        let mesh = HalfEdgeMesh::from_triangles(p, &t).unwrap();
        let adj = Adjacency::new(&mesh);
        let (mut ours, mut theirs) = (Vec::new(), Neighbourhood::new());
        for v in 0..mesh.vertex_count() {
            for r in [0.5, 1.0, 1.6, 2.5] {
                adj.within(mesh.positions(), v, r, &mut ours);
                mesh.radius_neighbourhood(VertexId(v as u32), r, &mut theirs);
                let expected: Vec<u32> = theirs.vertices().iter().map(|u| u.0).collect();
                assert_eq!(ours, expected, "vertex {v}, radius {r}");
            }
            let faces: Vec<u32> = mesh.vertex_faces(VertexId(v as u32)).map(|f| f.0).collect();
            assert_eq!(adj.faces(v), &faces[..]);
        }
    }
}
