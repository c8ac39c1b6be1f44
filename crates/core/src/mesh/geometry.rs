//! Positions and the geometric quantities of the mesh: normals, areas, volume, edge lengths.

use super::{FaceId, HalfEdgeId, HalfEdgeMesh, MeshError, VertexId};
use crate::{Point3, Real, Vector3};

impl<S: Real> HalfEdgeMesh<S> {
    /// The position of `v`.
    #[inline]
    pub fn position(&self, v: VertexId) -> Point3<S> {
        self.positions[v.index()]
    }

    /// All positions, indexed by vertex.
    #[inline]
    pub fn positions(&self) -> &[Point3<S>] {
        &self.positions
    }

    /// All positions, to move in place (the topology stays as it is).
    #[inline]
    pub fn positions_mut(&mut self) -> &mut [Point3<S>] {
        &mut self.positions
    }

    /// Moves `v` to `p`.
    #[inline]
    pub fn set_position(&mut self, v: VertexId, p: Point3<S>) {
        self.positions[v.index()] = p;
    }

    /// Replaces all positions; fails with [`MeshError::PositionCount`] unless there is exactly
    /// one per vertex.
    pub fn set_positions(&mut self, positions: Vec<Point3<S>>) -> Result<(), MeshError> {
        if positions.len() != self.positions.len() {
            return Err(MeshError::PositionCount {
                expected: self.positions.len(),
                found: positions.len(),
            });
        }
        self.positions = positions;
        Ok(())
    }

    /// Gives the positions back, consuming the mesh.
    pub fn into_positions(self) -> Vec<Point3<S>> {
        self.positions
    }

    /// The vector from `h`'s origin to its target.
    #[inline]
    pub fn edge_vector(&self, h: HalfEdgeId) -> Vector3<S> {
        self.position(self.target(h)) - self.position(self.origin(h))
    }

    /// The length of `h`'s edge.
    #[inline]
    pub fn edge_length(&self, h: HalfEdgeId) -> S {
        self.edge_vector(h).norm()
    }

    /// `(b − a) × (c − a)` for the corners `a b c` of `f`: normal to `f`, of length twice its
    /// area.
    #[inline]
    pub fn face_area_vector(&self, f: FaceId) -> Vector3<S> {
        let [a, b, c] = self.face_vertices(f).map(|v| self.position(v));
        (b - a).cross(&(c - a))
    }

    /// The unit normal of `f` (right-hand rule on its corners); zero for a degenerate face.
    #[inline]
    pub fn face_normal(&self, f: FaceId) -> Vector3<S> {
        normalised(self.face_area_vector(f))
    }

    /// The area of `f`.
    #[inline]
    pub fn face_area(&self, f: FaceId) -> S {
        self.face_area_vector(f).norm() * S::of_f64(0.5)
    }

    /// The centroid of `f`'s corners.
    #[inline]
    pub fn face_centroid(&self, f: FaceId) -> Point3<S> {
        let [a, b, c] = self.face_vertices(f).map(|v| self.position(v));
        Point3::from((a.coords + b.coords + c.coords) / S::of_f64(3.0))
    }

    /// The total area of the faces.
    pub fn area(&self) -> S {
        self.faces()
            .fold(S::zero(), |sum, f| sum + self.face_area(f))
    }

    /// The area-weighted normal of `v`: the sum of its faces' [area
    /// vectors](Self::face_area_vector) (un-normalised cross products, so each face counts by
    /// its area), normalised; zero for an isolated vertex or when the sum vanishes.
    ///
    /// This is OpenMesh's `calc_vertex_normal_correct` followed by normalisation: that sums
    /// `in × out` over the vertex's sectors, which for a triangle is its cross product. Faces
    /// are summed in [`vertex_faces`](Self::vertex_faces) order.
    pub fn vertex_normal(&self, v: VertexId) -> Vector3<S> {
        let sum = self
            .vertex_faces(v)
            .fold(Vector3::zeros(), |sum, f| sum + self.face_area_vector(f));
        normalised(sum)
    }

    /// [`vertex_normal`](Self::vertex_normal) of every vertex, bit for bit.
    pub fn vertex_normals(&self) -> Vec<Vector3<S>> {
        self.vertices().map(|v| self.vertex_normal(v)).collect()
    }

    /// The unit normal of every face.
    pub fn face_normals(&self) -> Vec<Vector3<S>> {
        self.faces().map(|f| self.face_normal(f)).collect()
    }

    /// The signed volume enclosed by the faces, by the divergence theorem: the sum over faces
    /// of `det(a − o, b − o, c − o) / 6`, with `o` the centre of the positions' bounding box.
    /// The local origin keeps the sum's digits wherever the mesh sits (a mesh 10⁷ from the
    /// origin gets the volume it has at the origin, to the rounding of its coordinates); for
    /// a closed mesh the result does not depend on `o`.
    ///
    /// Positive when the normals point outwards. Meaningful only when the mesh is
    /// [closed](Self::is_closed); for a mesh with boundary it depends on `o`.
    pub fn signed_volume(&self) -> S {
        let Some(bounds) = crate::BoundingBox::of_points(&self.positions) else {
            return S::zero();
        };
        let o = bounds.center();
        let total = self.faces().fold(S::zero(), |total, f| {
            let [a, b, c] = self.face_vertices(f).map(|v| self.position(v) - o);
            total + a.dot(&b.cross(&c))
        });
        total / S::of_f64(6.0)
    }

    /// True when the mesh has faces and no boundary.
    pub fn is_closed(&self) -> bool {
        self.face_count() > 0 && self.half_edge_count() == 3 * self.face_count()
    }

    /// The mean length of the edges; zero when there are none.
    pub fn mean_edge_length(&self) -> S {
        let (mut sum, mut count) = (S::zero(), 0usize);
        for h in self.half_edges() {
            if h < self.twin(h) {
                sum += self.edge_length(h);
                count += 1;
            }
        }
        if count == 0 {
            S::zero()
        } else {
            sum / S::of_usize(count)
        }
    }
}

/// `v / |v|`, or zero when `|v|` is zero or not finite.
fn normalised<S: Real>(v: Vector3<S>) -> Vector3<S> {
    let length = v.norm();
    if length > S::zero() && length.is_finite_value() {
        v / length
    } else {
        Vector3::zeros()
    }
}
