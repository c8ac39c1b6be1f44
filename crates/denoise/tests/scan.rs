//! A real range scan before and after (thesis section 4.3: "for every scanned model that we
//! denoised, the normals were computed using the 1-ring"): the Stanford bunny's first scan,
//! `bun000_meshed.ply`, an open mesh with holes and four bow-tie vertices, repaired by
//! [`HalfEdgeMesh::from_polygons_repaired`] and denoised with the default parameters, and
//! with the noise rule ([`BilateralParams::adaptive_from_mesh`]).
//!
//! What is checked, and printed:
//!
//! - **noise drops**: the roughness, the RMS distance of each vertex to the least-squares
//!   plane of its 1-ring, over the flat part of the scan (the 80% of interior vertices of
//!   lowest feature curvature), falls below a stated fraction of the input's;
//! - **features survive**: the feature curvature, |a + c| of a quadric `h = ax² + bxy + cy² +
//!   dx + ey + f` fitted over the vertices within 3 mean edges (a scale above the noise's,
//!   so it sees the ears, the eyes and the creases of the legs, not the scanner's grain), at
//!   the 5% of vertices where the input's is highest, keeps most of its mean;
//! - **the border stays**: border vertices move little against the mean edge, and not
//!   inwards (section 4.2.4).
//!
//! The uniform Laplacian at the iterations that reach the same roughness is printed beside
//! it, for scale. Skipped, with a message, when the file is absent.

mod common;

use common::*;
use nalgebra::{Matrix6, Vector6};
use pss_core::mesh::{HalfEdgeMesh, Neighbourhood, VertexId};
use pss_core::{Point3, Vector3};
use pss_denoise::{BilateralDenoiser, BilateralParams, Smoother, UniformLaplacian};

/// Unit tangents `(u, w)` completing `n` to a frame.
fn tangents(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = n.cross(&a).normalize();
    (u, n.cross(&u))
}

/// The feature curvature of every vertex of `mesh` at positions `p`: |a + c| of the quadric
/// fitted over the vertices within `radius` of it, in the frame of its 2-ring normal; `None`
/// where fewer than 8 vertices are in reach or the fit is singular.
fn feature_curvature(mesh: &HalfEdgeMesh<f64>, radius: f64) -> Vec<Option<f64>> {
    let mut buf = Neighbourhood::new();
    (0..mesh.vertex_count())
        .map(|i| {
            let v = VertexId(i as u32);
            mesh.k_ring(v, 2, &mut buf);
            let n = buf
                .faces()
                .iter()
                .fold(Vector3::zeros(), |s, &f| s + mesh.face_area_vector(f));
            if n.norm() == 0.0 {
                return None;
            }
            let n = n.normalize();
            let (u, w) = tangents(&n);
            mesh.radius_neighbourhood(v, radius, &mut buf);
            if buf.len() < 8 {
                return None;
            }
            let c = mesh.position(v);
            let (mut ata, mut atb) = (Matrix6::<f64>::zeros(), Vector6::<f64>::zeros());
            for &q in buf.vertices() {
                let d = mesh.position(q) - c;
                let (x, y, h) = (d.dot(&u) / radius, d.dot(&w) / radius, d.dot(&n) / radius);
                let row = Vector6::new(x * x, x * y, y * y, x, y, 1.0);
                ata += row * row.transpose();
                atb += row * h;
            }
            let s = ata.lu().solve(&atb)?;
            Some((s[0] + s[2]).abs() / radius)
        })
        .collect()
}

/// The distance from each interior vertex to the least-squares plane (PCA) of its 1-ring;
/// `None` on the border and where the ring is degenerate.
fn ring_plane_distance(mesh: &HalfEdgeMesh<f64>) -> Vec<Option<f64>> {
    (0..mesh.vertex_count())
        .map(|i| {
            let v = VertexId(i as u32);
            if mesh.is_boundary_vertex(v) || mesh.is_isolated(v) {
                return None;
            }
            let ring: Vec<Point3<f64>> = mesh.neighbours(v).map(|u| mesh.position(u)).collect();
            if ring.len() < 3 {
                return None;
            }
            let c = ring.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / ring.len() as f64;
            let cov = ring.iter().fold(nalgebra::Matrix3::zeros(), |m, p| {
                let d = p.coords - c;
                m + d * d.transpose()
            });
            let eig = cov.symmetric_eigen();
            let k = eig.eigenvalues.imin();
            let n = eig.eigenvectors.column(k).into_owned();
            Some((mesh.position(v).coords - c).dot(&n).abs())
        })
        .collect()
}

/// RMS of the values at `vertices` (skipping `None`).
fn rms_at(values: &[Option<f64>], vertices: &[usize]) -> f64 {
    let v: Vec<f64> = vertices.iter().filter_map(|&i| values[i]).collect();
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Mean of the values at `vertices` (skipping `None`).
fn mean_at(values: &[Option<f64>], vertices: &[usize]) -> f64 {
    let v: Vec<f64> = vertices.iter().filter_map(|&i| values[i]).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// Mean displacement of the border vertices, and its mean component towards the centroid
/// of the border within the best-fit plane of the scan (positive: the border shrank).
fn border_motion(mesh: &HalfEdgeMesh<f64>, out: &[Point3<f64>]) -> (f64, f64) {
    let border: Vec<usize> = (0..mesh.vertex_count())
        .filter(|&i| mesh.is_boundary_vertex(VertexId(i as u32)))
        .collect();
    let centre = border
        .iter()
        .fold(Vector3::zeros(), |s, &i| s + mesh.positions()[i].coords)
        / border.len() as f64;
    let (mut moved, mut inward) = (0.0, 0.0);
    for &i in &border {
        let (p, q) = (mesh.positions()[i], out[i]);
        moved += (q - p).norm();
        let to_centre = centre - p.coords;
        if to_centre.norm() > 0.0 {
            inward += (q - p).dot(&to_centre.normalize());
        }
    }
    (moved / border.len() as f64, inward / border.len() as f64)
}

#[test]
fn scan_features_survive_while_noise_drops() {
    let Some(path) = shared("bunny/bun000_meshed.ply") else {
        return;
    };
    let loaded = pss_io::read::<f64>(&path).expect("bun000 is readable");
    let (mesh, report) = HalfEdgeMesh::from_polygons_repaired(
        loaded.model.points.positions().to_vec(),
        &loaded.model.faces,
    )
    .expect("repairable");
    eprintln!(
        "bun000: {} vertices ({} split bow-ties), {} faces",
        mesh.vertex_count(),
        report.split_vertices.len(),
        mesh.face_count()
    );
    // The thesis's defaults, and the noise rule (mean-shift normals, tangential relaxation
    // of the interior as strong as the noise, adaptive passes), under the same checks.
    // Measured (this file, release build; the filter gives the same bits at any thread
    // count): the defaults leave 47% of the roughness and keep 95% of the feature
    // curvature, the border moving 0.082 edges (0.0081 inwards); the rule leaves 54% and
    // keeps 79%, the border moving 0.073 (0.0056 inwards). The rule's relaxation (a third
    // of a full step at this scan's noise, σ_s/σ_c ≈ 0.1) slides vertices along the
    // surface, and the top-5% vertices, picked where the input's curvature peaks, then sit
    // off the peaks. The uniform Laplacian reaches the defaults' roughness in 2 iterations
    // and keeps 77%.
    check(
        &mesh,
        BilateralParams::from_mesh(&mesh).unwrap(),
        Measured {
            roughness: 0.47,
            kept: 0.95,
            moved: 0.082,
            inward: 0.0081,
        },
    );
    check(
        &mesh,
        BilateralParams::adaptive_from_mesh(&mesh).unwrap(),
        Measured {
            roughness: 0.54,
            kept: 0.79,
            moved: 0.073,
            inward: 0.0056,
        },
    );
}

/// What one setting measured on bun000 (fractions of the input's roughness and feature
/// curvature; border motion in mean edges). The asserted bounds are derived from these
/// with stated margins, in [`check`].
struct Measured {
    roughness: f64,
    kept: f64,
    moved: f64,
    inward: f64,
}

/// Denoises `mesh` with `params` and checks the noise, the features and the border against
/// what was `measured`.
fn check(mesh: &HalfEdgeMesh<f64>, params: BilateralParams<f64>, measured: Measured) {
    let edge = mesh.mean_edge_length();
    let t = std::time::Instant::now();
    let out = BilateralDenoiser::new(params)
        .unwrap()
        .smooth(mesh)
        .unwrap();
    let seconds = t.elapsed().as_secs_f64();
    eprintln!(
        "mean edge {edge:.5}; {} in {seconds:.2} s",
        BilateralDenoiser::new(params).unwrap().name(),
    );

    let radius = 3.0 * edge;
    let curvature_in = feature_curvature(mesh, radius);
    // The vertices ranked by the input's feature curvature: the top 5% are the features,
    // the lowest 80% of the interior the flat part.
    let mut ranked: Vec<usize> = (0..mesh.vertex_count())
        .filter(|&i| curvature_in[i].is_some() && !mesh.is_boundary_vertex(VertexId(i as u32)))
        .collect();
    ranked.sort_by(|&a, &b| {
        curvature_in[b]
            .unwrap()
            .total_cmp(&curvature_in[a].unwrap())
    });
    let sharp = &ranked[..ranked.len() / 20];
    let flat = &ranked[ranked.len() / 5..];

    let measure = |positions: &[Point3<f64>]| {
        let m = with_positions(mesh, positions.to_vec());
        (
            rms_at(&ring_plane_distance(&m), flat),
            mean_at(&feature_curvature(&m, radius), sharp),
        )
    };
    let (rough_in, sharp_in) = measure(mesh.positions());
    let (rough_out, sharp_out) = measure(&out);
    let (moved, inward) = border_motion(mesh, &out);
    eprintln!(
        "roughness (flat 80%): {rough_in:.3e} -> {rough_out:.3e} ({:.0}%); feature curvature (top 5%): {sharp_in:.2} -> {sharp_out:.2} ({:.0}%); border moved {:.3} edges, inwards {:+.4} edges",
        100.0 * rough_out / rough_in,
        100.0 * sharp_out / sharp_in,
        moved / edge,
        inward / edge
    );
    // For scale: the uniform Laplacian with as many iterations as it needs to reach the same
    // roughness (up to 10), and what it leaves of the features and the border.
    // The uniform Laplacian must reach it within 10 iterations (measured: 2); not reaching it
    // is a failure, not a skipped comparison.
    let (it, p) = (1..=10)
        .map(|it| (it, UniformLaplacian::new(it).smooth(mesh).unwrap()))
        .find(|(_, p)| measure(p).0 <= rough_out)
        .unwrap_or_else(|| {
            panic!("the uniform Laplacian does not reach roughness {rough_out} in 10 iterations")
        });
    let (r, s) = measure(&p);
    let (m, i) = border_motion(mesh, &p);
    eprintln!(
        "laplacian ({it} it): roughness {r:.3e}; feature curvature {s:.2} ({:.0}%); border moved {:.3} edges, inwards {:+.4}",
        100.0 * s / sharp_in,
        m / edge,
        i / edge
    );
    // At equal roughness the feature-preserving filter keeps more of the features (what a
    // user picks it for). Measured: 95% and 79% against the Laplacian's 77%.
    assert!(s < sharp_out, "laplacian {s} vs bilateral {sharp_out}");

    // The bounds, from the measured figures: the roughness left at most 1.1 × the measured
    // fraction, the feature curvature kept at least 0.95 × the measured fraction (margins
    // for a deliberate change of the filter that is still acceptable; the run itself is
    // deterministic), and each at least what a user relies on — the noise at least
    // halved, give or take those margins (roughness ≤ 0.6), and most of the features
    // kept (≥ 0.75). The border moves at most 1.5 × and inwards at most 2 × the measured
    // (in mean edges); both are small against an edge, so the border stays (section 4.2.4).
    let rough_bound = (1.1 * measured.roughness).min(0.6);
    let kept_bound = (0.95 * measured.kept).max(0.75);
    assert!(
        rough_out <= rough_bound * rough_in,
        "roughness {rough_in} -> {rough_out} ({:.3}; measured {})",
        rough_out / rough_in,
        measured.roughness
    );
    assert!(
        sharp_out >= kept_bound * sharp_in,
        "feature curvature {sharp_in} -> {sharp_out} ({:.3}; measured {})",
        sharp_out / sharp_in,
        measured.kept
    );
    assert!(
        moved <= 1.5 * measured.moved * edge,
        "border moved {} edges (measured {})",
        moved / edge,
        measured.moved
    );
    assert!(
        inward.abs() <= 2.0 * measured.inward * edge,
        "border inward {} edges (measured {})",
        inward / edge,
        measured.inward
    );
}
