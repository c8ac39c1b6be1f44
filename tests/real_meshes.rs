//! The half-edge mesh on the real models of `../shared/data` (read through pss-io): the
//! topology that is known of each model, and the explicit repair of a raw scan's bow-ties.
//! Each test skips, with a printed reason, when the data folder is absent.

mod common;

use std::path::PathBuf;

use pss::core::mesh::{HalfEdgeMesh, diagnose};
use pss::core::{Point3, Real};

fn shared(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel);
    if p.is_file() {
        Some(p)
    } else {
        common::skip_absent(&p);
        None
    }
}

fn load<S: Real>(rel: &str) -> Option<(Vec<Point3<S>>, pss::core::Polygons)> {
    let path = shared(rel)?;
    let loaded = pss::io::read::<S>(&path).expect("the shared models read");
    Some((loaded.model.points.positions().to_vec(), loaded.model.faces))
}

fn closed_genus_zero<S: Real>(rel: &str, vertices: usize, faces: usize) {
    let Some((pos, polys)) = load::<S>(rel) else {
        return;
    };
    let mesh = HalfEdgeMesh::from_polygons(pos, &polys).expect("a manifold model");
    assert_eq!(mesh.vertex_count(), vertices);
    assert_eq!(mesh.face_count(), faces);
    assert!(mesh.is_closed());
    assert_eq!(mesh.boundary_loops().len(), 0);
    assert_eq!(mesh.connected_components().count, 1);
    // A closed triangle mesh has E = 3F/2, and genus 0 means chi = V - E + F = 2.
    assert_eq!(mesh.edge_count() * 2, faces * 3);
    assert_eq!(mesh.euler_characteristic(), 2);
    assert_eq!(mesh.genus(), Some(0));
    // Outward orientation: the enclosed volume is positive and every vertex normal of a
    // closed genus-0 surface sums, weighted by area, to zero (the divergence theorem).
    assert!(mesh.signed_volume() > S::zero());
    let total = (0..faces as u32)
        .map(|f| mesh.face_area_vector(pss::core::mesh::FaceId(f)))
        .fold(pss::core::Vector3::<S>::zeros(), |a, b| a + b);
    let area: S = mesh.area();
    assert!(
        total.norm() < area * S::of_f64(1e-4),
        "{rel}: area vectors sum to {total:?} of total area {area}"
    );
}

#[test]
fn fandisk_is_closed_and_genus_zero() {
    closed_genus_zero::<f64>("cad/fandisk.off", 6475, 12946);
    closed_genus_zero::<f32>("cad/fandisk.off", 6475, 12946);
}

#[test]
fn closed_bunny_is_closed_and_genus_zero() {
    closed_genus_zero::<f64>("bunny/bunny_closed.off", 37706, 75408);
}

#[test]
fn zippered_bunny_has_its_five_holes() {
    // The zippered Stanford bunny is an open genus-0 surface with five holes in its base,
    // and 1,113 vertices that no face uses (left over from zippering).
    let Some((pos, polys)) = load::<f64>("bunny/bun_zipper.ply") else {
        return;
    };
    let report = diagnose(pos.len(), &polys);
    assert!(report.is_manifold(), "{report}");
    assert_eq!(report.isolated_vertices, 1113);
    let mesh = HalfEdgeMesh::from_polygons(pos, &polys).unwrap();
    assert_eq!(mesh.boundary_loops().len(), 5);
    assert_eq!(mesh.euler_characteristic(), -3);
    assert_eq!(mesh.genus(), Some(0));
    assert!(!mesh.is_closed());
    // Mean edge length close to the mean point spacing reported by `pss info`.
    let e = mesh.mean_edge_length();
    assert!((e - 0.00147).abs() < 2e-5, "mean edge {e}");
}

#[test]
fn raw_scan_bow_ties_are_reported_then_split_by_repair() {
    // The raw range scan, triangulated along its grid, has four bow-tie vertices where two
    // fans touch at a corner: `from_polygons` refuses it, naming one; repair splits them.
    let Some((pos, polys)) = load::<f64>("bunny/bun000_meshed.ply") else {
        return;
    };
    let report = diagnose(pos.len(), &polys);
    assert_eq!(report.problems.len(), 4, "{report}");
    let err = HalfEdgeMesh::from_polygons(pos.clone(), &polys).unwrap_err();
    assert!(err.to_string().contains("bow-tie"), "{err}");
    let (mesh, repair) = HalfEdgeMesh::from_polygons_repaired(pos.clone(), &polys).unwrap();
    assert_eq!(repair.added_vertex_count(), 4);
    assert_eq!(mesh.vertex_count(), pos.len() + 4);
    assert_eq!(mesh.face_count(), polys.len());
    // Every split vertex is a copy of the vertex it came from.
    for v in 0..mesh.vertex_count() {
        let o = repair.original_of(pss::core::mesh::VertexId(v as u32));
        assert_eq!(mesh.positions()[v], pos[o]);
    }
    assert!(!mesh.boundary_loops().is_empty());
}
