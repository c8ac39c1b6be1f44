//! Global topology: connected components, boundary loops, Euler characteristic and genus.

use super::{HalfEdgeId, HalfEdgeMesh, VertexId};
use crate::Real;

/// The connected components of a mesh, from [`HalfEdgeMesh::connected_components`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Components {
    /// Number of components (isolated vertices are not counted).
    pub count: usize,
    /// The component of each vertex, `None` for isolated vertices. Components are numbered
    /// in the order of their smallest vertex.
    pub labels: Vec<Option<u32>>,
}

impl Components {
    /// The component of `v`, `None` when `v` is isolated.
    pub fn of(&self, v: VertexId) -> Option<u32> {
        self.labels[v.index()]
    }
}

impl<S: Real> HalfEdgeMesh<S> {
    /// The connected components (through edges); isolated vertices belong to none.
    pub fn connected_components(&self) -> Components {
        let mut labels = vec![None; self.vertex_count()];
        let mut stack = Vec::new();
        let mut count = 0u32;
        for seed in self.vertices() {
            if labels[seed.index()].is_some() || self.is_isolated(seed) {
                continue;
            }
            labels[seed.index()] = Some(count);
            stack.push(seed);
            while let Some(v) = stack.pop() {
                for w in self.neighbours(v) {
                    if labels[w.index()].is_none() {
                        labels[w.index()] = Some(count);
                        stack.push(w);
                    }
                }
            }
            count += 1;
        }
        Components {
            count: count as usize,
            labels,
        }
    }

    /// The boundary loops, each the cycle of its vertices in the order of its boundary
    /// half-edges: the surface lies on the right, so a loop runs clockwise seen from the side
    /// the normals point to. Each loop starts at the origin of its smallest boundary
    /// half-edge; loops are sorted by that half-edge.
    pub fn boundary_loops(&self) -> Vec<Vec<VertexId>> {
        let first = 3 * self.face_count();
        let mut seen = vec![false; self.half_edge_count() - first];
        let mut loops = Vec::new();
        for b in first..self.half_edge_count() {
            if seen[b - first] {
                continue;
            }
            let mut cycle = Vec::new();
            let mut h = HalfEdgeId(b as u32);
            while !seen[h.index() - first] {
                seen[h.index() - first] = true;
                cycle.push(self.origin(h));
                h = self.next(h);
            }
            loops.push(cycle);
        }
        loops
    }

    /// The number of boundary loops.
    pub fn boundary_loop_count(&self) -> usize {
        self.boundary_loops().len()
    }

    /// χ = V − E + F, counting only the vertices that faces use (an isolated vertex is a
    /// point, not part of the surface).
    pub fn euler_characteristic(&self) -> i64 {
        let v = (self.vertex_count() - self.isolated_vertex_count()) as i64;
        v - self.edge_count() as i64 + self.face_count() as i64
    }

    /// The genus g = (2c − χ − b) / 2 for c components and b boundary loops: the number of
    /// handles summed over the components. `None` when that is not a non-negative integer
    /// (which a manifold, orientable mesh, as every `HalfEdgeMesh` is, never gives).
    pub fn genus(&self) -> Option<usize> {
        let c = self.connected_components().count as i64;
        let b = self.boundary_loop_count() as i64;
        let twice = 2 * c - self.euler_characteristic() - b;
        (twice >= 0 && twice % 2 == 0).then_some((twice / 2) as usize)
    }
}
