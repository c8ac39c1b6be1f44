// A small C shim over OpenMesh for pss's reference tests: it builds an OpenMesh TriMesh
// from pss's vertex and face arrays with add_face (never OpenMesh's file readers, which
// duplicate vertices around non-manifold faces), and reports what the tests compare.

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Smoother/JacobiLaplaceSmootherT.hh>

#include <cstddef>
#include <cstdint>
#include <vector>

typedef OpenMesh::TriMesh_ArrayKernelT<OpenMesh::DefaultTraitsDouble> Mesh;

struct OmMesh {
    Mesh mesh;
    size_t failed_faces = 0;
};

extern "C" {

// Builds the mesh of `nf` triangles (`tris`, 3 indices each) over `nv` vertices (`xyz`,
// 3 doubles each). Faces that OpenMesh's add_face rejects are counted, not added.
OmMesh* om_build(const double* xyz, size_t nv, const uint32_t* tris, size_t nf) {
    OmMesh* m = new OmMesh;
    std::vector<Mesh::VertexHandle> vh;
    vh.reserve(nv);
    for (size_t i = 0; i < nv; ++i) {
        vh.push_back(m->mesh.add_vertex(Mesh::Point(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2])));
    }
    for (size_t f = 0; f < nf; ++f) {
        uint32_t a = tris[3 * f], b = tris[3 * f + 1], c = tris[3 * f + 2];
        if (a >= nv || b >= nv || c >= nv) {
            ++m->failed_faces;
            continue;
        }
        Mesh::FaceHandle fh = m->mesh.add_face(vh[a], vh[b], vh[c]);
        if (!fh.is_valid()) ++m->failed_faces;
    }
    return m;
}

void om_free(OmMesh* m) { delete m; }

size_t om_failed_faces(const OmMesh* m) { return m->failed_faces; }

size_t om_vertex_count(const OmMesh* m) { return m->mesh.n_vertices(); }

size_t om_face_count(const OmMesh* m) { return m->mesh.n_faces(); }

size_t om_valence(const OmMesh* m, size_t v) {
    return m->mesh.valence(Mesh::VertexHandle(static_cast<int>(v)));
}

int om_is_boundary(const OmMesh* m, size_t v) {
    return m->mesh.is_boundary(Mesh::VertexHandle(static_cast<int>(v))) ? 1 : 0;
}

// Writes the 1-ring of `v`, counter-clockwise, into `out` (up to `cap`); returns its size.
size_t om_one_ring(const OmMesh* m, size_t v, uint32_t* out, size_t cap) {
    size_t n = 0;
    for (auto it = m->mesh.cvv_ccwiter(Mesh::VertexHandle(static_cast<int>(v))); it.is_valid(); ++it) {
        if (n < cap) out[n] = static_cast<uint32_t>(it->idx());
        ++n;
    }
    return n;
}

// Writes calc_vertex_normal_correct of every vertex (unit length; zero when isolated).
void om_vertex_normals(const OmMesh* m, double* out) {
    for (auto v : m->mesh.vertices()) {
        Mesh::Normal n;
        m->mesh.calc_vertex_normal_correct(v, n);
        for (int k = 0; k < 3; ++k) out[3 * v.idx() + k] = n[k];
    }
}

// One step of OpenMesh's JacobiLaplaceSmootherT, uniform weights, Tangential_and_Normal,
// C0, on a copy of the mesh; writes the new positions.
void om_laplace_step(const OmMesh* m, double* out) {
    Mesh copy = m->mesh;
    copy.request_vertex_status();
    copy.request_edge_status();
    copy.request_face_status();
    copy.request_face_normals();
    copy.request_vertex_normals();
    copy.update_normals();
    OpenMesh::Smoother::JacobiLaplaceSmootherT<Mesh> smoother(copy);
    smoother.initialize(OpenMesh::Smoother::JacobiLaplaceSmootherT<Mesh>::Tangential_and_Normal,
                        OpenMesh::Smoother::JacobiLaplaceSmootherT<Mesh>::C0);
    smoother.smooth(1);
    for (auto v : copy.vertices()) {
        Mesh::Point p = copy.point(v);
        for (int k = 0; k < 3; ++k) out[3 * v.idx() + k] = p[k];
    }
}

}  // extern "C"
