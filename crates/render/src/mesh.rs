//! Triangle meshes for the `mesh` mode: the piecewise linear reference of Figure 2.11 (c),
//! flat or Gouraud shaded.

use glam::Vec3;
use pss_core::{Point3, Polygons};

use crate::RenderError;

/// A triangle mesh ready to draw: positions, area-weighted vertex normals, triangles
/// (polygons fanned from their first corner), and face normals.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals: the area-weighted mean of the incident faces' normals.
    pub normals: Vec<Vec3>,
    /// Triangles, by vertex index.
    pub triangles: Vec<[u32; 3]>,
    /// Unit face normals, one per triangle.
    pub face_normals: Vec<Vec3>,
}

impl TriangleMesh {
    /// The mesh of `positions` and `polygons`. Fails on no triangles, a non-finite position
    /// or a corner index out of range.
    pub fn new(positions: &[Point3<f64>], polygons: &Polygons) -> Result<Self, RenderError> {
        if let Some(i) = positions
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(RenderError::NonFinite {
                what: "vertex",
                index: i,
            });
        }
        let pos: Vec<Vec3> = positions
            .iter()
            .map(|p| Vec3::new(p.x as f32, p.y as f32, p.z as f32))
            .collect();
        let mut triangles = Vec::with_capacity(polygons.len());
        for (f, poly) in polygons.iter().enumerate() {
            if let Some(&v) = poly.iter().find(|&&v| v as usize >= pos.len()) {
                return Err(RenderError::BadFace {
                    face: f,
                    vertex: v,
                    vertices: pos.len(),
                });
            }
            for k in 2..poly.len() {
                triangles.push([poly[0], poly[k - 1], poly[k]]);
            }
        }
        if triangles.is_empty() {
            return Err(RenderError::Empty("the mesh has no faces"));
        }
        let mut normals = vec![Vec3::ZERO; pos.len()];
        let mut face_normals = Vec::with_capacity(triangles.len());
        for t in &triangles {
            let [a, b, c] = t.map(|i| pos[i as usize]);
            // Twice the area times the unit normal.
            let n = (b - a).cross(c - a);
            for &i in t {
                normals[i as usize] += n;
            }
            face_normals.push(n.normalize_or_zero());
        }
        for n in &mut normals {
            *n = n.normalize_or_zero();
        }
        Ok(TriangleMesh {
            positions: pos,
            normals,
            triangles,
            face_normals,
        })
    }

    /// The bounding box (min, max) of the vertices.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quad_is_fanned_and_its_normals_are_unit() {
        let pos = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ];
        let mut polys = Polygons::new();
        polys.push(&[0, 1, 2, 3]);
        let mesh = TriangleMesh::new(&pos, &polys).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert!(mesh.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
        let mut bad = Polygons::new();
        bad.push(&[0, 1, 7]);
        assert!(matches!(
            TriangleMesh::new(&pos, &bad),
            Err(RenderError::BadFace { .. })
        ));
        assert!(TriangleMesh::new(&pos, &Polygons::new()).is_err());
    }
}
