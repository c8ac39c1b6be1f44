//! The mesh's connectivity as flat arrays in a cache-friendly vertex order, for the inner loop
//! of the bilateral filter (section 4.2.2).
//!
//! The filter visits, for every vertex and every pass, the vertices within ρ = 2σ_c (about
//! twenty on a typical scan) through the mesh's edges. Walking half-edges for that, and
//! keeping the visited set in a list searched linearly, made the search most of the
//! filter's cost. Here:
//!
//! - the vertices are renumbered in breadth-first order over the edges (per connected
//!   component, each started at its lowest-numbered vertex), so that a vertex's neighbours
//!   lie close to it in memory — the reverse Cuthill–McKee idea without the reversal;
//! - the 1-rings and the faces around each vertex are stored as compressed sparse rows in
//!   that numbering, in the mesh's own counter-clockwise order;
//! - the faces keep the mesh's numbering (renumbering them in the order first met, tried
//!   for locality, costs a sequential pass over every face entry for no gain in the
//!   passes).
//!
//! Nothing the filter sums changes order: a vertex's ring and faces keep the mesh's order,
//! so a breadth-first search from a vertex meets the same vertices in the same order under
//! either numbering, and each face's corners keep their order. The results are therefore the
//! same bits as over the mesh's own numbering (the unit tests check it against
//! [`HalfEdgeMesh::radius_neighbourhood`] and [`HalfEdgeMesh::k_ring`]).

use pss_core::Point3;
use pss_core::Real;
use pss_core::mesh::{HalfEdgeMesh, VertexId};

use rayon::prelude::*;

/// The connectivity of a mesh, renumbered (see the [module documentation](self)).
#[derive(Clone, Debug)]
pub(crate) struct Layout {
    /// `order[i]` is the mesh vertex stored at internal index `i`.
    order: Vec<u32>,
    ring_start: Vec<u32>,
    /// Internal indices of the 1-rings, each counter-clockwise as in the mesh.
    ring: Vec<u32>,
    face_start: Vec<u32>,
    /// The mesh's face indices around each vertex, counter-clockwise as in the mesh.
    faces: Vec<u32>,
    /// The corners of the mesh's faces, in the mesh's face and corner order, as internal
    /// vertex indices (so sums over the faces, such as the volume, run in the mesh's order).
    triangles: Vec<[u32; 3]>,
}

impl Layout {
    /// The layout of `mesh`.
    pub(crate) fn new<S: Real>(mesh: &HalfEdgeMesh<S>) -> Self {
        let n = mesh.vertex_count();
        const UNSEEN: u32 = u32::MAX;
        // The rings and the faces around each vertex in the mesh's numbering, gathered in
        // parallel chunks (walking the half-edges is most of the cost of the layout), so that
        // the breadth-first search below, which is sequential, reads flat arrays only.
        let mesh_rows = Csr::join(
            (0..n as u32)
                .into_par_iter()
                .chunks(CHUNK)
                .map(|chunk| {
                    let mut rows = Rows::default();
                    for v in chunk {
                        // One walk around the vertex gives both its ring and its faces, in
                        // the orders of `neighbours` and `vertex_faces`.
                        for h in mesh.outgoing(VertexId(v)) {
                            rows.ring.push(mesh.target(h).0);
                            if let Some(f) = mesh.face(h) {
                                rows.faces.push(f.0);
                            }
                        }
                        rows.ring_len.push(rows.ring.len() as u32);
                        rows.face_len.push(rows.faces.len() as u32);
                    }
                    rows
                })
                .collect(),
            mesh.half_edge_count(),
            3 * mesh.face_count(),
        );
        // Breadth-first order over the edges, component by component.
        let mut order: Vec<u32> = Vec::with_capacity(n);
        let mut internal = vec![UNSEEN; n];
        for root in 0..n {
            if internal[root] != UNSEEN {
                continue;
            }
            internal[root] = order.len() as u32;
            order.push(root as u32);
            let mut head = order.len() - 1;
            while head < order.len() {
                for &w in mesh_rows.ring(order[head] as usize) {
                    if internal[w as usize] == UNSEEN {
                        internal[w as usize] = order.len() as u32;
                        order.push(w);
                    }
                }
                head += 1;
            }
        }
        // The same rows in the new order, the rings renumbered, in parallel chunks joined in
        // order.
        let internal = &internal;
        let chunks: Vec<Rows> = order
            .par_chunks(CHUNK)
            .map(|chunk| {
                let mut rows = Rows::default();
                for &v in chunk {
                    let v = v as usize;
                    rows.ring
                        .extend(mesh_rows.ring(v).iter().map(|&u| internal[u as usize]));
                    rows.faces.extend_from_slice(mesh_rows.faces(v));
                    rows.ring_len.push(rows.ring.len() as u32);
                    rows.face_len.push(rows.faces.len() as u32);
                }
                rows
            })
            .collect();
        let rows = Csr::join(chunks, mesh.half_edge_count(), 3 * mesh.face_count());
        let mut layout = Layout {
            order: Vec::new(),
            ring_start: rows.ring_start,
            ring: rows.ring,
            face_start: rows.face_start,
            faces: rows.faces,
            triangles: Vec::new(),
        };
        // The faces keep the mesh's numbering: the rows hold mesh face ids, and the corners
        // are renumbered.
        layout.triangles = (0..mesh.face_count() as u32)
            .into_par_iter()
            .map(|f| {
                mesh.face_vertices(pss_core::mesh::FaceId(f))
                    .map(|v| internal[v.index()])
            })
            .collect();
        layout.order = order;
        layout
    }

    /// The number of vertices.
    #[inline]
    pub(crate) fn vertex_count(&self) -> usize {
        self.order.len()
    }

    /// The mesh vertex at internal index `i`.
    #[inline]
    pub(crate) fn mesh_vertex(&self, i: usize) -> usize {
        self.order[i] as usize
    }

    /// The 1-ring of internal vertex `v`.
    #[inline]
    pub(crate) fn ring(&self, v: usize) -> &[u32] {
        &self.ring[self.ring_start[v] as usize..self.ring_start[v + 1] as usize]
    }

    /// True when internal vertex `v` is on a border: on a manifold mesh an interior vertex
    /// has as many faces around it as 1-ring neighbours, a border vertex fewer.
    #[inline]
    pub(crate) fn is_border(&self, v: usize) -> bool {
        self.faces(v).len() < self.ring(v).len()
    }

    /// The internal faces around internal vertex `v`.
    #[inline]
    pub(crate) fn faces(&self, v: usize) -> &[u32] {
        &self.faces[self.face_start[v] as usize..self.face_start[v + 1] as usize]
    }

    /// The corners of every face, in the mesh's face order, as internal vertex indices.
    pub(crate) fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// `positions` (in the mesh's numbering) in the internal numbering.
    pub(crate) fn gather<S: Real>(&self, positions: &[Point3<S>]) -> Vec<Point3<S>> {
        self.order.iter().map(|&v| positions[v as usize]).collect()
    }

    /// `internal` positions back in the mesh's numbering.
    pub(crate) fn scatter<S: Real>(&self, internal: &[Point3<S>]) -> Vec<Point3<S>> {
        let mut out = vec![Point3::origin(); internal.len()];
        for (p, &v) in internal.iter().zip(&self.order) {
            out[v as usize] = *p;
        }
        out
    }
}

/// The rows of a chunk of vertices, while a [`Layout`] is built.
#[derive(Default)]
struct Rows {
    ring: Vec<u32>,
    faces: Vec<u32>,
    /// The end of each vertex's ring within `ring`.
    ring_len: Vec<u32>,
    /// The end of each vertex's faces within `faces`.
    face_len: Vec<u32>,
}

/// Vertices per parallel chunk while a [`Layout`] is built.
const CHUNK: usize = 1024;

/// Rings and faces around the vertices as compressed sparse rows.
struct Csr {
    ring_start: Vec<u32>,
    ring: Vec<u32>,
    face_start: Vec<u32>,
    faces: Vec<u32>,
}

impl Csr {
    /// The rows of consecutive chunks, joined in order; `ring_hint` and `face_hint` are the
    /// expected totals (for the allocations only).
    fn join(chunks: Vec<Rows>, ring_hint: usize, face_hint: usize) -> Self {
        let n: usize = chunks.iter().map(|r| r.ring_len.len()).sum();
        let mut csr = Csr {
            ring_start: Vec::with_capacity(n + 1),
            ring: Vec::with_capacity(ring_hint),
            face_start: Vec::with_capacity(n + 1),
            faces: Vec::with_capacity(face_hint),
        };
        csr.ring_start.push(0);
        csr.face_start.push(0);
        for rows in &chunks {
            let (r0, f0) = (csr.ring.len() as u32, csr.faces.len() as u32);
            csr.ring.extend_from_slice(&rows.ring);
            csr.faces.extend_from_slice(&rows.faces);
            csr.ring_start.extend(rows.ring_len.iter().map(|l| r0 + l));
            csr.face_start.extend(rows.face_len.iter().map(|l| f0 + l));
        }
        csr
    }

    /// The ring of vertex `v`.
    #[inline]
    fn ring(&self, v: usize) -> &[u32] {
        &self.ring[self.ring_start[v] as usize..self.ring_start[v + 1] as usize]
    }

    /// The faces around vertex `v`.
    #[inline]
    fn faces(&self, v: usize) -> &[u32] {
        &self.faces[self.face_start[v] as usize..self.face_start[v + 1] as usize]
    }
}

/// Every vertex's radius neighbourhood (see [`Visits::radius_search`]), as compressed rows
/// kept per block of [`BLOCK`] consecutive vertices, so that parallel blocks fill their own
/// rows and nothing is joined afterwards. Memory: 4 bytes per neighbour and per vertex.
#[derive(Clone, Debug, Default)]
pub(crate) struct Neighbours {
    blocks: Vec<Rows32>,
}

/// The rows of one block: `index[end[k − 1]..end[k]]` are vertex `k`'s neighbours.
#[derive(Clone, Debug, Default)]
pub(crate) struct Rows32 {
    end: Vec<u32>,
    index: Vec<u32>,
}

impl Rows32 {
    /// Empty rows with room for a block of [`BLOCK`] vertices of 32 neighbours each (more
    /// than a typical neighbourhood within ρ), so that filling them rarely reallocates.
    pub(crate) fn for_block() -> Self {
        Rows32 {
            end: Vec::with_capacity(BLOCK),
            index: Vec::with_capacity(32 * BLOCK),
        }
    }

    /// Appends the next vertex's row.
    #[inline]
    pub(crate) fn push(&mut self, row: &[u32]) {
        self.index.extend_from_slice(row);
        self.end.push(self.index.len() as u32);
    }
}

/// Vertices per block of [`Neighbours`] (and per parallel task of the filter).
pub(crate) const BLOCK: usize = 512;

impl Neighbours {
    /// The neighbourhoods from the rows of consecutive blocks.
    pub(crate) fn from_blocks(blocks: Vec<Rows32>) -> Self {
        Neighbours { blocks }
    }

    /// The neighbours of internal vertex `v`.
    #[inline]
    pub(crate) fn of(&self, v: usize) -> &[u32] {
        let rows = &self.blocks[v / BLOCK];
        let k = v % BLOCK;
        let start = if k == 0 { 0 } else { rows.end[k - 1] as usize };
        &rows.index[start..rows.end[k] as usize]
    }
}

/// Per-thread visit marks for breadth-first searches over a [`Layout`]: a stamp per vertex
/// and per face, so that a search costs only what it visits (no clearing, no hashing).
#[derive(Clone, Debug, Default)]
pub(crate) struct Visits {
    vertex_stamp: Vec<u32>,
    face_stamp: Vec<u32>,
    stamp: u32,
    /// The search's queue; its first entries are the vertices accepted so far.
    pub(crate) queue: Vec<u32>,
    /// The faces met by [`k_ring_faces`].
    faces: Vec<u32>,
}

impl Visits {
    /// Starts a new search over `layout`: every vertex and face unvisited.
    #[inline]
    pub(crate) fn begin(&mut self, layout: &Layout) {
        self.queue.clear();
        if self.vertex_stamp.len() != layout.vertex_count() {
            self.vertex_stamp = vec![0; layout.vertex_count()];
            self.face_stamp.clear();
            self.stamp = 0;
        }
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.vertex_stamp.fill(0);
            self.face_stamp.fill(0);
            self.stamp = 1;
        }
    }

    /// The vertices within `sqrt(limit)` of internal vertex `i`, connected to it through
    /// vertices within that distance, in breadth-first order, `i` itself left out (the
    /// search of [`HalfEdgeMesh::radius_neighbourhood`]). Every vertex met is taken at most once;
    /// the queue grows without a data-dependent branch (a candidate is written past the end
    /// and kept by advancing the end), and every ring entry is marked and its distance
    /// measured whether or not it was seen, rather than branching on the mark, a branch the
    /// predictor would miss about half the time.
    pub(crate) fn radius_search<S: Real>(
        &mut self,
        layout: &Layout,
        positions: &[Point3<S>],
        i: usize,
        limit: S,
    ) -> &[u32] {
        self.begin(layout);
        let stamp = self.stamp;
        let p = positions[i];
        let (marks, queue) = (&mut self.vertex_stamp[..], &mut self.queue);
        marks[i] = stamp;
        queue.push(i as u32);
        let (mut head, mut end) = (0, 1);
        while head < end {
            let ring = layout.ring(queue[head] as usize);
            if queue.len() < end + ring.len() {
                queue.resize(2 * (end + ring.len()), 0);
            }
            // The ring's accepted vertices go to the slots after the queue's end (a local
            // slice, so its bounds stay in registers).
            let slots = &mut queue[end..end + ring.len()];
            let mut taken = 0;
            for &w in ring {
                let mark = &mut marks[w as usize];
                let fresh = *mark != stamp;
                *mark = stamp;
                let near = (positions[w as usize] - p).norm_squared() <= limit;
                slots[taken] = w;
                taken += usize::from(fresh & near);
            }
            end += taken;
            head += 1;
        }
        &self.queue[1..end]
    }

    /// Marks vertex `v` visited; true when it was not visited yet in this search.
    #[inline]
    pub(crate) fn visit_vertex(&mut self, v: u32) -> bool {
        let s = &mut self.vertex_stamp[v as usize];
        let fresh = *s != self.stamp;
        *s = self.stamp;
        fresh
    }

    /// Makes room for a mark per face of `layout` (searches over vertices alone need none).
    #[inline]
    pub(crate) fn with_faces(&mut self, layout: &Layout) {
        if self.face_stamp.len() != layout.triangles.len() {
            self.face_stamp = vec![0; layout.triangles.len()];
        }
    }

    /// Marks face `f` visited; true when it was not visited yet in this search (after
    /// [`with_faces`](Self::with_faces)).
    #[inline]
    pub(crate) fn visit_face(&mut self, f: u32) -> bool {
        let s = &mut self.face_stamp[f as usize];
        let fresh = *s != self.stamp;
        *s = self.stamp;
        fresh
    }
}

/// The faces of the `k`-ring of internal vertex `v` (`k ≥ 1`): the faces around the
/// vertices at most `k − 1` edges from `v`, each once, in the order [`HalfEdgeMesh::k_ring`]
/// lists them (vertices breadth-first, each one's faces counter-clockwise), so that sums
/// over them have the same bits as over that list. The list lives in `visits` until its
/// next search.
pub(crate) fn k_ring_faces<'v>(
    layout: &Layout,
    v: usize,
    k: usize,
    visits: &'v mut Visits,
) -> &'v [u32] {
    visits.begin(layout);
    visits.with_faces(layout);
    visits.visit_vertex(v as u32);
    visits.queue.push(v as u32);
    visits.faces.clear();
    let (mut start, mut end) = (0, 1);
    for ring in 0..k {
        for i in start..end {
            let u = visits.queue[i] as usize;
            for &f in layout.faces(u) {
                if visits.visit_face(f) {
                    visits.faces.push(f);
                }
            }
            if ring + 1 < k {
                for &w in layout.ring(u) {
                    if visits.visit_vertex(w) {
                        visits.queue.push(w);
                    }
                }
            }
        }
        (start, end) = (end, visits.queue.len());
        if start == end {
            break;
        }
    }
    &visits.faces
}

#[cfg(test)]
mod tests {
    use super::*;
    use pss_core::mesh::{HalfEdgeMesh, Neighbourhood, VertexId};

    /// A bumpy open grid with a hole, so that boundaries and several fronts are exercised.
    fn mesh() -> HalfEdgeMesh<f64> {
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
                if (i, j) == (5, 5) {
                    continue;
                }
                let a = (j * n + i) as u32;
                t.push([a, a + 1, a + n as u32 + 1]);
                t.push([a, a + n as u32 + 1, a + n as u32]);
            }
        }
        HalfEdgeMesh::from_triangles(p, &t).unwrap()
    }

    #[test]
    fn renumbering_keeps_rings_faces_and_positions() {
        let mesh = mesh();
        let layout = Layout::new(&mesh);
        let mut seen = vec![false; mesh.vertex_count()];
        for i in 0..layout.vertex_count() {
            let v = VertexId(layout.mesh_vertex(i) as u32);
            assert!(!std::mem::replace(&mut seen[v.index()], true));
            let ring: Vec<usize> = layout
                .ring(i)
                .iter()
                .map(|&u| layout.mesh_vertex(u as usize))
                .collect();
            let expected: Vec<usize> = mesh.neighbours(v).map(|u| u.index()).collect();
            assert_eq!(ring, expected);
            let faces: Vec<[usize; 3]> = layout
                .faces(i)
                .iter()
                .map(|&f| layout.triangles()[f as usize].map(|c| layout.mesh_vertex(c as usize)))
                .collect();
            let expected: Vec<[usize; 3]> = mesh
                .vertex_faces(v)
                .map(|f| mesh.face_vertices(f).map(|c| c.index()))
                .collect();
            assert_eq!(faces, expected);
            assert_eq!(
                layout.is_border(i),
                mesh.is_boundary_vertex(v),
                "vertex {v:?}"
            );
        }
        let internal = layout.gather(mesh.positions());
        assert_eq!(layout.scatter(&internal), mesh.positions());
        for (t, f) in layout.triangles().iter().zip(mesh.faces()) {
            assert_eq!(
                t.map(|c| layout.mesh_vertex(c as usize) as u32),
                mesh.face_vertices(f).map(|v| v.0)
            );
        }
    }

    #[test]
    fn k_ring_sums_match_the_mesh() {
        let mesh = mesh();
        let layout = Layout::new(&mesh);
        let positions = layout.gather(mesh.positions());
        let area: Vec<_> = layout
            .triangles()
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                (b - a).cross(&(c - a))
            })
            .collect();
        let (mut visits, mut buf) = (Visits::default(), Neighbourhood::new());
        for i in 0..layout.vertex_count() {
            let v = VertexId(layout.mesh_vertex(i) as u32);
            for k in 1..=3 {
                mesh.k_ring(v, k, &mut buf);
                let expected = buf
                    .faces()
                    .iter()
                    .fold(pss_core::Vector3::zeros(), |s, &f| {
                        s + mesh.face_area_vector(f)
                    });
                let sum = k_ring_faces(&layout, i, k, &mut visits)
                    .iter()
                    .fold(pss_core::Vector3::zeros(), |s, &f| s + area[f as usize]);
                assert_eq!(sum, expected);
            }
        }
    }
}
