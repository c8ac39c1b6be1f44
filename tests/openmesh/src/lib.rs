//! A safe wrapper over the C++ shim (`shim/shim.cpp`) around OpenMesh, the reference that
//! pss's half-edge mesh and uniform Laplacian are checked against (the tests in `tests/`).
//!
//! The shim builds an OpenMesh `TriMesh` (double precision) from the same vertex and face
//! arrays as pss, face by face with `add_face`: OpenMesh's file readers duplicate vertices
//! around non-manifold faces, which would change the vertex numbering.
#![cfg(not(openmesh_missing))]

use std::os::raw::c_int;

#[repr(C)]
struct RawMesh {
    _private: [u8; 0],
}

unsafe extern "C" {
    fn om_build(xyz: *const f64, nv: usize, tris: *const u32, nf: usize) -> *mut RawMesh;
    fn om_free(m: *mut RawMesh);
    fn om_failed_faces(m: *const RawMesh) -> usize;
    fn om_vertex_count(m: *const RawMesh) -> usize;
    fn om_face_count(m: *const RawMesh) -> usize;
    fn om_valence(m: *const RawMesh, v: usize) -> usize;
    fn om_is_boundary(m: *const RawMesh, v: usize) -> c_int;
    fn om_one_ring(m: *const RawMesh, v: usize, out: *mut u32, cap: usize) -> usize;
    fn om_vertex_normals(m: *const RawMesh, out: *mut f64);
    fn om_laplace_step(m: *const RawMesh, out: *mut f64);
}

/// An OpenMesh triangle mesh, owned; freed on drop.
pub struct OpenMesh {
    raw: *mut RawMesh,
}

impl OpenMesh {
    /// Builds the mesh of `triangles` over `positions` with OpenMesh's `add_face`. Faces it
    /// rejects (out-of-range indices, or what OpenMesh calls a complex edge or vertex) are
    /// counted in [`failed_faces`](Self::failed_faces).
    pub fn new(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Self {
        // SAFETY: the pointers and counts describe the two live slices; the shim copies them.
        let raw = unsafe {
            om_build(
                positions.as_ptr().cast(),
                positions.len(),
                triangles.as_ptr().cast(),
                triangles.len(),
            )
        };
        assert!(!raw.is_null(), "the shim returned no mesh");
        OpenMesh { raw }
    }

    /// Faces that `add_face` rejected.
    pub fn failed_faces(&self) -> usize {
        // SAFETY: `raw` is a live mesh owned by `self`.
        unsafe { om_failed_faces(self.raw) }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        // SAFETY: as above.
        unsafe { om_vertex_count(self.raw) }
    }

    /// Number of faces.
    pub fn face_count(&self) -> usize {
        // SAFETY: as above.
        unsafe { om_face_count(self.raw) }
    }

    fn check(&self, v: usize) {
        assert!(v < self.vertex_count(), "vertex {v} out of range");
    }

    /// The valence of vertex `v`.
    pub fn valence(&self, v: usize) -> usize {
        self.check(v);
        // SAFETY: `v` is in range.
        unsafe { om_valence(self.raw, v) }
    }

    /// True when `v` is on the boundary.
    pub fn is_boundary(&self, v: usize) -> bool {
        self.check(v);
        // SAFETY: `v` is in range.
        unsafe { om_is_boundary(self.raw, v) != 0 }
    }

    /// The 1-ring of `v`, counter-clockwise (OpenMesh's `cvv_ccwiter`).
    pub fn one_ring(&self, v: usize) -> Vec<u32> {
        self.check(v);
        let mut out = vec![0u32; 16];
        loop {
            // SAFETY: `out` has room for `out.len()` indices; the shim writes no more.
            let n = unsafe { om_one_ring(self.raw, v, out.as_mut_ptr(), out.len()) };
            if n <= out.len() {
                out.truncate(n);
                return out;
            }
            out.resize(n, 0);
        }
    }

    /// `calc_vertex_normal_correct` of every vertex: the sum of the sector cross products
    /// (twice the area-weighted face normals), normalised.
    pub fn vertex_normals(&self) -> Vec<[f64; 3]> {
        let mut out = vec![[0.0; 3]; self.vertex_count()];
        // SAFETY: `out` holds 3 doubles per vertex.
        unsafe { om_vertex_normals(self.raw, out.as_mut_ptr().cast()) };
        out
    }

    /// The positions after one step of `JacobiLaplaceSmootherT` (uniform weights,
    /// `Tangential_and_Normal`, `C0`), run on a copy.
    pub fn laplace_step(&self) -> Vec<[f64; 3]> {
        let mut out = vec![[0.0; 3]; self.vertex_count()];
        // SAFETY: `out` holds 3 doubles per vertex.
        unsafe { om_laplace_step(self.raw, out.as_mut_ptr().cast()) };
        out
    }
}

impl Drop for OpenMesh {
    fn drop(&mut self) {
        // SAFETY: `raw` came from `om_build` and is freed once.
        unsafe { om_free(self.raw) }
    }
}

#[cfg(test)]
mod tests {
    use super::OpenMesh;

    #[test]
    fn a_single_triangle() {
        let m = OpenMesh::new(
            &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            &[[0, 1, 2]],
        );
        assert_eq!(
            (m.vertex_count(), m.face_count(), m.failed_faces()),
            (3, 1, 0)
        );
        assert_eq!(m.valence(0), 2);
        assert!(m.is_boundary(0));
        assert_eq!(m.vertex_normals()[0], [0.0, 0.0, 1.0]);
    }
}
