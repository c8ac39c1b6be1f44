//! The explicit repair step: consistent orientation, detaching faces at non-manifold edges,
//! splitting non-manifold vertices.

use std::collections::VecDeque;
use std::fmt;

use super::pairing::{EdgeGroups, Flat, fan_roots};
use super::validate::{collect_faces, size_problem};
use super::{HalfEdgeMesh, MeshError, VertexId};
use crate::{Point3, Polygons, Real};

/// Every change [`HalfEdgeMesh::from_polygons_repaired`] made. Face numbers are input polygon
/// indices, vertex numbers input vertex indices unless said otherwise.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RepairReport {
    /// The number of input vertices; the repaired mesh's vertices from this index on are
    /// copies made by the repair.
    pub input_vertex_count: usize,
    /// For every vertex of the repaired mesh, the input vertex it is (a copy of): the
    /// identity below `input_vertex_count`.
    pub original_vertex: Vec<u32>,
    /// Polygons left out because they were degenerate (fewer than three corners, or a
    /// repeated vertex), with the reason.
    pub dropped_faces: Vec<(usize, MeshError)>,
    /// Polygons whose orientation was reversed to agree with their neighbours.
    pub flipped_faces: Vec<usize>,
    /// Polygons detached from an edge (given their own copies of its two vertices) because
    /// they made it non-manifold, or their orientation conflicted there with no flip to fix
    /// it.
    pub detached_faces: Vec<usize>,
    /// Non-manifold input vertices that were split, with the number of fans each had: all
    /// fans but the first got a copy of the vertex.
    pub split_vertices: Vec<(u32, usize)>,
}

impl RepairReport {
    /// True when the repair changed nothing.
    pub fn is_unchanged(&self) -> bool {
        self.dropped_faces.is_empty()
            && self.flipped_faces.is_empty()
            && self.detached_faces.is_empty()
            && self.split_vertices.is_empty()
    }

    /// The input vertex that vertex `v` of the repaired mesh is (a copy of).
    pub fn original_of(&self, v: VertexId) -> usize {
        self.original_vertex[v.index()] as usize
    }

    /// The number of vertices the repair added.
    pub fn added_vertex_count(&self) -> usize {
        self.original_vertex.len() - self.input_vertex_count
    }
}

impl fmt::Display for RepairReport {
    /// One line: what was changed, in counts.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_unchanged() {
            return write!(f, "repair: nothing to change");
        }
        write!(
            f,
            "repair: {} faces dropped, {} flipped, {} detached; {} vertices split; {} vertices added",
            self.dropped_faces.len(),
            self.flipped_faces.len(),
            self.detached_faces.len(),
            self.split_vertices.len(),
            self.added_vertex_count()
        )
    }
}

impl<S: Real> HalfEdgeMesh<S> {
    /// Builds a mesh from polygons that may not be manifold, repairing what it must and
    /// reporting every change. It fails only on what cannot be repaired: out-of-range vertex
    /// indices ([`MeshError::IndexOutOfRange`]), too many elements, or a triangulation
    /// diagonal that clashes with another face's edge.
    ///
    /// The steps, on the input polygons:
    /// 1. degenerate polygons (fewer than three corners, a repeated vertex) are dropped;
    /// 2. orientation: within each component of faces linked by two-face edges, faces are
    ///    flipped to agree with a breadth-first search from the component's first face; when
    ///    that flips more than half of the component, the other faces are flipped instead, so
    ///    the majority orientation is kept;
    /// 3. at each edge still used by more than two faces, or by two in the same direction (a
    ///    non-orientable component, such as a Möbius strip), the first face and the first
    ///    face after it in the opposite direction keep the edge; every other face is
    ///    detached from it: the face gets its own copies of the edge's two vertices;
    /// 4. at each vertex whose faces form several fans, the fan with the smallest corner
    ///    keeps the vertex and every other fan gets a copy.
    ///
    /// Copies go after the input vertices, in the order they are made;
    /// [`RepairReport::original_vertex`] maps every vertex back to the input.
    pub fn from_polygons_repaired(
        positions: Vec<Point3<S>>,
        polygons: &Polygons,
    ) -> Result<(Self, RepairReport), MeshError> {
        let vertex_count = positions.len();
        if let Some(problem) = size_problem(vertex_count, polygons) {
            return Err(problem);
        }
        let mut problems = Vec::new();
        let mut flat = collect_faces(vertex_count, polygons, &mut problems);
        let mut report = RepairReport {
            input_vertex_count: vertex_count,
            original_vertex: (0..vertex_count as u32).collect(),
            ..RepairReport::default()
        };
        for problem in problems {
            match problem {
                MeshError::TooFewCorners { face, .. } | MeshError::RepeatedVertex { face, .. } => {
                    report.dropped_faces.push((face, problem))
                }
                _ => return Err(problem),
            }
        }
        report.dropped_faces.dedup_by_key(|(face, _)| *face);
        orient(&mut flat, &mut report);
        detach(&mut flat, &mut report);
        split_vertices(&mut flat, &mut report);
        let copies: Vec<Point3<S>> = report.original_vertex[vertex_count..]
            .iter()
            .map(|&v| positions[v as usize])
            .collect();
        let mut positions = positions;
        positions.extend(copies);
        let mesh = Self::from_valid(positions, flat, None)?;
        Ok((mesh, report))
    }
}

/// Step 2: consistent orientation per component, keeping the majority.
fn orient(flat: &mut Flat, report: &mut RepairReport) {
    let faces = flat.face_count();
    let groups = EdgeGroups::new(report.original_vertex.len(), flat);
    // Face adjacency through two-face edges: (neighbour, same direction?).
    let mut degree = vec![0u32; faces + 1];
    let pairs: Vec<(u32, u32, bool)> = groups
        .iter()
        .filter_map(|group| match *group {
            [c, d] => Some((
                flat.face[c as usize],
                flat.face[d as usize],
                flat.idx[c as usize] == flat.idx[d as usize],
            )),
            _ => None,
        })
        .collect();
    for &(f, g, _) in &pairs {
        degree[f as usize + 1] += 1;
        degree[g as usize + 1] += 1;
    }
    for f in 0..faces {
        degree[f + 1] += degree[f];
    }
    let mut fill = degree.clone();
    let mut adjacent = vec![(0u32, false); 2 * pairs.len()];
    for &(f, g, same) in &pairs {
        for (a, b) in [(f, g), (g, f)] {
            adjacent[fill[a as usize] as usize] = (b, same);
            fill[a as usize] += 1;
        }
    }
    let mut flip = vec![false; faces];
    let mut visited = vec![false; faces];
    let mut members = Vec::new();
    let mut queue = VecDeque::new();
    for seed in 0..faces {
        if visited[seed] {
            continue;
        }
        visited[seed] = true;
        members.clear();
        queue.push_back(seed);
        while let Some(f) = queue.pop_front() {
            members.push(f);
            for &(g, same) in &adjacent[degree[f] as usize..degree[f + 1] as usize] {
                let g = g as usize;
                if !visited[g] {
                    visited[g] = true;
                    flip[g] = flip[f] ^ same;
                    queue.push_back(g);
                }
            }
        }
        let flipped = members.iter().filter(|&&f| flip[f]).count();
        if 2 * flipped > members.len() {
            members.iter().for_each(|&f| flip[f] = !flip[f]);
        }
    }
    for (f, _) in flip.iter().enumerate().filter(|(_, flip)| **flip) {
        flat.flip(f);
        report.flipped_faces.push(flat.source[f] as usize);
    }
}

/// Step 3: detaches the faces that keep an edge from being manifold. A face is detached from
/// an edge by giving it its own copies of the edge's two vertices; what that leaves attached
/// only through a vertex, step 4 separates.
fn detach(flat: &mut Flat, report: &mut RepairReport) {
    let groups = EdgeGroups::new(report.original_vertex.len(), flat);
    // (face, vertex) pairs to copy; a face with any is detached.
    let mut cut: Vec<(u32, u32)> = Vec::new();
    let mut detached = vec![false; flat.face_count()];
    for group in groups.iter() {
        let clean = match *group {
            [_] => true,
            [c, d] => flat.idx[c as usize] != flat.idx[d as usize],
            _ => false,
        };
        if clean {
            continue;
        }
        let face = |c: u32| flat.face[c as usize];
        let first = group.iter().copied().find(|&c| !detached[face(c) as usize]);
        let partner = first.and_then(|first| {
            group.iter().copied().find(|&c| {
                !detached[face(c) as usize] && flat.idx[c as usize] != flat.idx[first as usize]
            })
        });
        let (a, b) = (flat.idx[group[0] as usize], flat.target(group[0]));
        for &c in group {
            if Some(c) != first && Some(c) != partner {
                detached[face(c) as usize] = true;
                cut.extend([(face(c), a), (face(c), b)]);
            }
        }
    }
    cut.sort_unstable();
    cut.dedup();
    for &(f, v) in &cut {
        let copy = report.original_vertex.len() as u32;
        report
            .original_vertex
            .push(report.original_vertex[v as usize]);
        for c in flat.corners(f as usize) {
            if flat.idx[c] == v {
                flat.idx[c] = copy;
            }
        }
    }
    report.detached_faces.extend(
        (0..flat.face_count())
            .filter(|&f| detached[f])
            .map(|f| flat.source[f] as usize),
    );
}

/// Step 4: gives every fan but the first of each vertex its own copy of the vertex.
fn split_vertices(flat: &mut Flat, report: &mut RepairReport) {
    let vertex_count = report.original_vertex.len();
    let groups = EdgeGroups::new(vertex_count, flat);
    let roots = fan_roots(flat, &groups);
    let mut fans = vec![0usize; vertex_count];
    // The vertex each fan (by its root corner) ends up with.
    let mut fan_vertex = vec![0u32; roots.len()];
    for c in 0..roots.len() {
        if roots[c] as usize != c {
            continue;
        }
        let v = flat.idx[c];
        fans[v as usize] += 1;
        fan_vertex[c] = if fans[v as usize] == 1 {
            v
        } else {
            report
                .original_vertex
                .push(report.original_vertex[v as usize]);
            (report.original_vertex.len() - 1) as u32
        };
    }
    for (c, &root) in roots.iter().enumerate() {
        flat.idx[c] = fan_vertex[root as usize];
    }
    report.split_vertices.extend(
        fans.iter()
            .enumerate()
            .filter(|(_, n)| **n > 1)
            .map(|(v, &n)| (report.original_vertex[v], n)),
    );
}
