//! Construction of the half-edge structure from validated faces.

use super::pairing::{EdgeGroups, Flat};
use super::triangulate::triangulate;
use super::validate::analyse;
use super::{HalfEdgeMesh, INVALID, MeshError};
use crate::{Point3, Polygons, Real};

impl<S: Real> HalfEdgeMesh<S> {
    /// Builds the mesh of `polygons` over `positions` (one per vertex), or reports the first
    /// problem that keeps them from forming a manifold, consistently oriented mesh.
    ///
    /// The checks, in this order (see [`diagnose`](super::diagnose) for all problems at once):
    /// vertex indices in range ([`MeshError::IndexOutOfRange`], naming face and corner), at
    /// least three distinct vertices per polygon ([`MeshError::TooFewCorners`],
    /// [`MeshError::RepeatedVertex`]), at most two faces per edge and in opposite directions
    /// ([`MeshError::NonManifoldEdge`], [`MeshError::InconsistentOrientation`]), one fan of
    /// faces per vertex ([`MeshError::NonManifoldVertex`]). Isolated vertices are allowed and
    /// counted ([`isolated_vertex_count`](Self::isolated_vertex_count)). Nothing is repaired:
    /// that is [`from_polygons_repaired`](Self::from_polygons_repaired)'s job.
    ///
    /// Polygons with more than three corners are triangulated, keeping their orientation: by a
    /// fan from the first corner when the polygon is convex in its best-fit (Newell) plane, by
    /// ear clipping in that plane otherwise. [`source_polygon`](Self::source_polygon) maps each
    /// triangle back to its polygon. Positions may be anything, NaN included: they only steer
    /// triangulation.
    ///
    /// The cost is linear in the number of corners (edges are paired by a counting sort on
    /// their smaller vertex).
    pub fn from_polygons(
        positions: Vec<Point3<S>>,
        polygons: &Polygons,
    ) -> Result<Self, MeshError> {
        let analysis = analyse(positions.len(), polygons);
        if let Some(problem) = analysis.problems.into_iter().next() {
            return Err(problem);
        }
        Self::from_valid(positions, analysis.flat, Some(analysis.groups))
    }

    /// [`from_polygons`](Self::from_polygons) for triangles given as index triples.
    pub fn from_triangles(
        positions: Vec<Point3<S>>,
        triangles: &[[u32; 3]],
    ) -> Result<Self, MeshError> {
        Self::from_polygons(positions, &Polygons::from_triangles(triangles))
    }

    /// Builds the mesh from faces that passed validation; `groups`, when given, are the edge
    /// groups of `flat`.
    pub(super) fn from_valid(
        positions: Vec<Point3<S>>,
        flat: Flat,
        groups: Option<EdgeGroups>,
    ) -> Result<Self, MeshError> {
        let all_triangles = flat.idx.len() == 3 * flat.face_count();
        let (triangles, groups) = match groups {
            Some(groups) if all_triangles => (flat, groups),
            _ => {
                let triangles = if all_triangles {
                    flat
                } else {
                    triangulate(&positions, &flat)
                };
                let groups = EdgeGroups::new(positions.len(), &triangles);
                (triangles, groups)
            }
        };
        Self::link(positions, triangles, &groups)
    }

    /// Links the half-edges of manifold, consistently oriented triangles. The only failures
    /// left are diagonals of triangulated polygons that clash with other faces' edges.
    fn link(
        positions: Vec<Point3<S>>,
        triangles: Flat,
        groups: &EdgeGroups,
    ) -> Result<Self, MeshError> {
        let vertex_count = positions.len();
        let interior = triangles.idx.len();
        let conflict = |c: u32| MeshError::TriangulationConflict {
            face: triangles.source[triangles.face[c as usize] as usize] as usize,
            a: triangles.idx[c as usize],
            b: triangles.target(c),
        };
        let mut twin = vec![INVALID; interior];
        for group in groups.iter() {
            match *group {
                [_] => {}
                [c, d] if triangles.idx[c as usize] != triangles.idx[d as usize] => {
                    twin[c as usize] = d;
                    twin[d as usize] = c;
                }
                _ => return Err(conflict(group[group.len() - 1])),
            }
        }
        // Boundary half-edges, one per unpaired interior half-edge, after all interior ones;
        // boundary half-edge `b` runs from target(h) to origin(h) and the boundary continues
        // at origin(h). A manifold vertex has at most one boundary half-edge leaving it.
        let unpaired: Vec<u32> = (0..interior as u32)
            .filter(|&h| twin[h as usize] == INVALID)
            .collect();
        let mut vertex_out = vec![INVALID; vertex_count];
        for (k, &h) in unpaired.iter().enumerate() {
            let from = triangles.target(h) as usize;
            if vertex_out[from] != INVALID {
                return Err(conflict(h));
            }
            vertex_out[from] = (interior + k) as u32;
        }
        if let Some(&h) = unpaired
            .iter()
            .find(|&&h| vertex_out[triangles.idx[h as usize] as usize] == INVALID)
        {
            return Err(conflict(h));
        }
        let total = interior + unpaired.len();
        let mut origin = triangles.idx;
        let mut next = triangles.next;
        let mut prev = vec![INVALID; total];
        for (c, &n) in next.iter().enumerate() {
            prev[n as usize] = c as u32;
        }
        next.resize(total, INVALID);
        twin.resize(total, INVALID);
        for (k, &h) in unpaired.iter().enumerate() {
            let b = interior + k;
            let after = vertex_out[origin[h as usize] as usize];
            origin.push(origin[next[h as usize] as usize]);
            twin[b] = h;
            twin[h as usize] = b as u32;
            next[b] = after;
            prev[after as usize] = b as u32;
        }
        for (h, &v) in origin[..interior].iter().enumerate() {
            if vertex_out[v as usize] == INVALID {
                vertex_out[v as usize] = h as u32;
            }
        }
        let isolated = vertex_out.iter().filter(|&&h| h == INVALID).count();
        Ok(HalfEdgeMesh {
            positions,
            origin,
            twin,
            next,
            prev,
            vertex_out,
            face_source: triangles.source,
            isolated,
        })
    }
}
