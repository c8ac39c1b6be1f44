//! pss's half-edge mesh and uniform Laplacian against OpenMesh on the same meshes:
//! valences, boundary flags, 1-rings, area-weighted vertex normals
//! (`calc_vertex_normal_correct`) and one Jacobi Laplacian step.
//!
//! Meshes: fandisk and the decimated bunny from `../shared/data` (skipped with a message
//! when absent), and a generated open grid, which is always there.
#![cfg(not(openmesh_missing))]

use std::path::PathBuf;

#[path = "../../support/skip.rs"]
mod skip;

use pss_core::mesh::{HalfEdgeMesh, VertexId};
use pss_core::{Point3, Polygons};
use pss_denoise::{Smoother, UniformLaplacian};
use pss_openmesh_reference::OpenMesh;

/// Normals and positions are computed in f64 by both libraries with sums in different
/// orders; on unit-scale models the differences are a few ulps (~1e-15). 1e-12 leaves a
/// margin of 1000 ulps and still catches any real difference (a wrong weight, a missed
/// face, a normalisation) by many orders of magnitude.
const TOLERANCE: f64 = 1e-12;

/// The model in a shared data file as a half-edge mesh, through pss's explicit repair step
/// when the file is not manifold (the decimated bunny has a few non-manifold spots); both
/// libraries then get the repaired arrays.
fn shared_mesh(relative: &str) -> Option<HalfEdgeMesh<f64>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(relative);
    if !path.is_file() {
        skip::skip_absent(&path);
        return None;
    }
    let loaded = pss_io::read::<f64>(&path).expect("readable model");
    let positions = loaded.model.points.positions().to_vec();
    let (mesh, report) = HalfEdgeMesh::from_polygons_repaired(positions, &loaded.model.faces)
        .expect("repairable model");
    eprintln!(
        "{relative}: repair dropped {} faces, flipped {}, detached {}, split {} vertices",
        report.dropped_faces.len(),
        report.flipped_faces.len(),
        report.detached_faces.len(),
        report.split_vertices.len()
    );
    Some(mesh)
}

/// An open `n × n` grid with a wavy height, so normals differ from vertex to vertex.
fn grid(n: usize) -> HalfEdgeMesh<f64> {
    let mut p = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
            p.push(Point3::new(x, y, 0.1 * (7.0 * x).sin() * (5.0 * y).cos()));
        }
    }
    let id = |i: usize, j: usize| (j * n + i) as u32;
    let mut t = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    HalfEdgeMesh::from_polygons(p, &Polygons::from_triangles(&t)).unwrap()
}

fn openmesh_of(mesh: &HalfEdgeMesh<f64>) -> OpenMesh {
    let p: Vec<[f64; 3]> = mesh.positions().iter().map(|p| [p.x, p.y, p.z]).collect();
    let t: Vec<[u32; 3]> = mesh
        .faces()
        .map(|f| mesh.face_vertices(f).map(|v| v.0))
        .collect();
    let om = OpenMesh::new(&p, &t);
    assert_eq!(
        om.failed_faces(),
        0,
        "OpenMesh rejected faces of a manifold mesh"
    );
    assert_eq!(
        (om.vertex_count(), om.face_count()),
        (mesh.vertex_count(), mesh.face_count())
    );
    om
}

/// True when `a` is a rotation of `b` (the same cyclic order, any start).
fn same_cycle(a: &[u32], b: &[u32]) -> bool {
    a.len() == b.len()
        && (a.is_empty()
            || (0..b.len()).any(|s| (0..a.len()).all(|i| a[i] == b[(s + i) % b.len()])))
}

fn compare_topology(name: &str, mesh: &HalfEdgeMesh<f64>, om: &OpenMesh) {
    let (mut boundary, mut isolated) = (0, 0);
    for v in mesh.vertices() {
        let i = v.index();
        assert_eq!(mesh.valence(v), om.valence(i), "{name}: valence of {i}");
        if mesh.is_isolated(v) {
            // OpenMesh calls a vertex without faces a boundary vertex (it has no outgoing
            // half-edge); pss keeps the two apart (`is_isolated`).
            assert!(om.is_boundary(i), "{name}: isolated vertex {i}");
            isolated += 1;
            continue;
        }
        assert_eq!(
            mesh.is_boundary_vertex(v),
            om.is_boundary(i),
            "{name}: boundary flag of {i}"
        );
        boundary += usize::from(om.is_boundary(i));
        let ours: Vec<u32> = mesh.neighbours(v).map(|u| u.0).collect();
        let theirs = om.one_ring(i);
        assert!(
            same_cycle(&ours, &theirs),
            "{name}: 1-ring of {i}: {ours:?} vs {theirs:?}"
        );
    }
    eprintln!(
        "{name}: {} vertices ({boundary} on the boundary, {isolated} isolated) agree on topology",
        mesh.vertex_count()
    );
}

fn compare_normals(name: &str, mesh: &HalfEdgeMesh<f64>, om: &OpenMesh) {
    let theirs = om.vertex_normals();
    let (mut worst, mut undefined) = (0.0f64, 0);
    for v in mesh.vertices() {
        // Where the face area vectors cancel (two faces glued back to back, as the decimated
        // bunny has) the normal is undefined: OpenMesh's sector sum gives exactly zero and
        // pss normalises the rounding residue. Such vertices are counted, not compared.
        let sum = mesh
            .vertex_faces(v)
            .fold(pss_core::Vector3::zeros(), |s, f| {
                s + mesh.face_area_vector(f)
            });
        let total: f64 = mesh
            .vertex_faces(v)
            .map(|f| mesh.face_area_vector(f).norm())
            .sum();
        if total > 0.0 && sum.norm() < 1e-9 * total {
            undefined += 1;
            continue;
        }
        let t = theirs[v.index()];
        worst =
            worst.max((mesh.vertex_normal(v) - pss_core::Vector3::new(t[0], t[1], t[2])).norm());
    }
    eprintln!(
        "{name}: largest vertex-normal difference {worst:.2e} ({undefined} vertices with cancelling faces skipped)"
    );
    assert!(worst < TOLERANCE, "{name}: normals differ by {worst}");
    assert!(
        undefined * 100 < mesh.vertex_count(),
        "{name}: {undefined} undefined normals"
    );
}

fn compare_laplacian(name: &str, mesh: &HalfEdgeMesh<f64>, om: &OpenMesh) {
    let ours = UniformLaplacian::new(1).smooth(mesh).unwrap();
    let theirs = om.laplace_step();
    let scale = pss_denoise::metrics::diagonal(mesh.positions());
    let mut worst = 0.0f64;
    for (i, p) in ours.iter().enumerate() {
        let t = theirs[i];
        worst = worst.max((p - Point3::new(t[0], t[1], t[2])).norm());
    }
    eprintln!(
        "{name}: largest Laplacian-step difference {:.2e} of the diagonal",
        worst / scale
    );
    assert!(
        worst < TOLERANCE * scale,
        "{name}: Laplacian step differs by {worst}"
    );
    // The step moved something: the comparison is not of two copies of the input.
    let moved = ours
        .iter()
        .zip(mesh.positions())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        moved > mesh.vertex_count() / 2,
        "{name}: only {moved} vertices moved"
    );
}

fn check(name: &str, mesh: &HalfEdgeMesh<f64>) {
    let om = openmesh_of(mesh);
    compare_topology(name, mesh, &om);
    compare_normals(name, mesh, &om);
    compare_laplacian(name, mesh, &om);
}

#[test]
fn open_grid_agrees_with_openmesh() {
    let mesh = grid(25);
    assert!(mesh.vertices().any(|v| mesh.is_boundary_vertex(v)));
    check("grid", &mesh);
}

#[test]
fn fandisk_agrees_with_openmesh() {
    if let Some(mesh) = shared_mesh("cad/fandisk.off") {
        check("fandisk", &mesh);
    }
}

#[test]
fn decimated_bunny_agrees_with_openmesh() {
    if let Some(mesh) = shared_mesh("bunny/bun_zipper_res2.ply") {
        check("bun_zipper_res2", &mesh);
    }
}

#[test]
fn a_vertex_normal_is_area_weighted_not_uniform() {
    // Two faces at a vertex, one four times the area of the other: the area-weighted normal
    // leans to the big face. Both libraries agree on it, and it is not the plain mean.
    let p = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(2.0, 0.0, 0.0),
        Point3::new(0.0, 2.0, 0.0),
        Point3::new(0.0, 0.0, 1.0),
    ];
    let mesh = HalfEdgeMesh::from_triangles(p, &[[0, 1, 2], [0, 3, 1]]).unwrap();
    let om = openmesh_of(&mesh);
    let ours = mesh.vertex_normal(VertexId(0));
    let t = om.vertex_normals()[0];
    assert!((ours - pss_core::Vector3::new(t[0], t[1], t[2])).norm() < TOLERANCE);
    let uniform = (pss_core::Vector3::new(0.0, 0.0, 1.0) + pss_core::Vector3::new(0.0, -1.0, 0.0))
        .normalize();
    assert!((ours - uniform).norm() > 0.1, "{ours:?}");
}
