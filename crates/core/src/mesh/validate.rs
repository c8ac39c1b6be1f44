//! Validation of indexed polygons: everything that keeps them from forming a manifold,
//! consistently oriented mesh.

use std::fmt;

use super::MeshError;
use super::pairing::{EdgeGroups, Flat, fan_roots};
use crate::Polygons;

/// Every topological problem of a set of polygons, from [`diagnose`].
///
/// This is what `pss info` prints: it never fails, and an empty
/// [`problems`](Self::problems) list means [`HalfEdgeMesh::from_polygons`] will succeed
/// (barring the rare [`MeshError::TriangulationConflict`]).
///
/// [`HalfEdgeMesh::from_polygons`]: super::HalfEdgeMesh::from_polygons
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopologyReport {
    /// Number of vertices.
    pub vertex_count: usize,
    /// Number of input polygons.
    pub polygon_count: usize,
    /// Every problem found: first the per-polygon ones (index range, degenerate faces) in
    /// polygon order, then edges in increasing vertex order, then vertices in index order.
    /// Polygons with per-polygon problems are left out of the edge and vertex checks.
    pub problems: Vec<MeshError>,
    /// Number of vertices that no valid polygon uses (allowed, not a problem).
    pub isolated_vertices: usize,
}

impl TopologyReport {
    /// True when the polygons form a manifold, consistently oriented mesh.
    pub fn is_manifold(&self) -> bool {
        self.problems.is_empty()
    }
}

/// How many problems [`TopologyReport`]'s `Display` lists before summarising the rest.
const DISPLAY_LIMIT: usize = 20;

impl fmt::Display for TopologyReport {
    /// A summary line, then one line per problem (at most 20, then a count of the rest).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let state = if self.is_manifold() {
            "manifold".to_string()
        } else {
            format!("not manifold, {} problems", self.problems.len())
        };
        write!(
            f,
            "{} vertices, {} faces, {} isolated vertices: {state}",
            self.vertex_count, self.polygon_count, self.isolated_vertices
        )?;
        for problem in self.problems.iter().take(DISPLAY_LIMIT) {
            write!(f, "\n  {problem}")?;
        }
        if self.problems.len() > DISPLAY_LIMIT {
            write!(
                f,
                "\n  ... and {} more",
                self.problems.len() - DISPLAY_LIMIT
            )?;
        }
        Ok(())
    }
}

/// Lists every topological problem of `polygons` over `vertex_count` vertices, without
/// failing: out-of-range indices, degenerate faces, non-manifold edges, inconsistent
/// orientation and non-manifold vertices, plus the number of isolated vertices.
///
/// The checks work on the polygons' own edges, so they do not depend on triangulation.
pub fn diagnose(vertex_count: usize, polygons: &Polygons) -> TopologyReport {
    let analysis = analyse(vertex_count, polygons);
    TopologyReport {
        vertex_count,
        polygon_count: polygons.len(),
        problems: analysis.problems,
        isolated_vertices: analysis.isolated,
    }
}

/// The outcome of [`analyse`]: the valid polygons, their edge groups, and the problems.
pub(super) struct Analysis {
    pub flat: Flat,
    pub groups: EdgeGroups,
    pub problems: Vec<MeshError>,
    pub isolated: usize,
}

/// Runs every check of [`diagnose`], keeping the intermediate structures for construction.
pub(super) fn analyse(vertex_count: usize, polygons: &Polygons) -> Analysis {
    let mut problems = Vec::new();
    let (flat, vertex_count) = match size_problem(vertex_count, polygons) {
        Some(problem) => {
            problems.push(problem);
            (Flat::with_capacity(0, 0), 0)
        }
        None => (
            collect_faces(vertex_count, polygons, &mut problems),
            vertex_count,
        ),
    };
    let groups = EdgeGroups::new(vertex_count, &flat);
    for group in groups.iter() {
        if let Some(problem) = edge_problem(&flat, group) {
            problems.push(problem);
        }
    }
    let roots = fan_roots(&flat, &groups);
    let mut fans = vec![0usize; vertex_count];
    for (c, &root) in roots.iter().enumerate() {
        if root as usize == c {
            fans[flat.idx[c] as usize] += 1;
        }
    }
    for (vertex, &count) in fans.iter().enumerate() {
        if count > 1 {
            problems.push(MeshError::NonManifoldVertex {
                vertex: vertex as u32,
                fans: count,
            });
        }
    }
    let isolated = fans.iter().filter(|&&count| count == 0).count();
    Analysis {
        flat,
        groups,
        problems,
        isolated,
    }
}

/// [`MeshError::TooLarge`] when the vertices or corners cannot be addressed by `u32` handles
/// (a mesh has up to two half-edges per corner, and `u32::MAX` marks "none").
pub(super) fn size_problem(vertex_count: usize, polygons: &Polygons) -> Option<MeshError> {
    let limit = (u32::MAX / 2) as usize;
    if vertex_count >= limit {
        Some(MeshError::TooLarge {
            what: "vertices",
            count: vertex_count,
        })
    } else if polygons.corner_count() >= limit {
        Some(MeshError::TooLarge {
            what: "corners",
            count: polygons.corner_count(),
        })
    } else {
        None
    }
}

/// The polygons without per-polygon problems, as flat faces; the problems go to `problems`.
///
/// The caller has checked that the corner count fits in `u32`.
pub(super) fn collect_faces(
    vertex_count: usize,
    polygons: &Polygons,
    problems: &mut Vec<MeshError>,
) -> Flat {
    let mut flat = Flat::with_capacity(polygons.len(), polygons.corner_count());
    let mut sorted = Vec::new();
    for (face, polygon) in polygons.iter().enumerate() {
        let before = problems.len();
        if polygon.len() < 3 {
            problems.push(MeshError::TooFewCorners {
                face,
                corners: polygon.len(),
            });
        }
        for (corner, &index) in polygon.iter().enumerate() {
            if index as usize >= vertex_count {
                problems.push(MeshError::IndexOutOfRange {
                    face,
                    corner,
                    index,
                    vertex_count,
                });
            }
        }
        sorted.clear();
        sorted.extend_from_slice(polygon);
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            problems.push(MeshError::RepeatedVertex { face, vertex: w[0] });
        }
        if problems.len() == before {
            flat.push(polygon, face as u32);
        }
    }
    flat
}

/// The problem of one edge group, if any: more than two faces, or two in the same direction.
fn edge_problem(flat: &Flat, group: &[u32]) -> Option<MeshError> {
    let source = |c: u32| flat.source[flat.face[c as usize] as usize] as usize;
    match group {
        [_] => None,
        [c, d] if flat.idx[*c as usize] != flat.idx[*d as usize] => None,
        [c, d] => Some(MeshError::InconsistentOrientation {
            a: flat.idx[*c as usize],
            b: flat.target(*c),
            faces: [source(*c), source(*d)],
        }),
        _ => {
            let (a, b) = (flat.idx[group[0] as usize], flat.target(group[0]));
            let mut faces: Vec<usize> = group.iter().map(|&c| source(c)).collect();
            faces.sort_unstable();
            Some(MeshError::NonManifoldEdge {
                a: a.min(b),
                b: a.max(b),
                faces,
            })
        }
    }
}
