//! Denoising does not depend on where the mesh sits: a mesh moved by a rigid motion T (a
//! rotation and a translation of up to 10⁷ per axis, as survey coordinates are) denoises to
//! T applied to the denoised original, within the rounding of the moved coordinates.
//!
//! The reference is the same run at the origin, so what is tested is the invariance itself,
//! which the volume restoration of section 4.2.3 broke while its sums were taken about the
//! coordinate origin (at +10⁴ every vertex of fandisk moved by 0.95 per axis; from +10⁵ the
//! volume came out negative).
//!
//! Tolerance. The moved coordinates are rounded to ulp(|t|) ≤ 2⁻²⁹ ≈ 1.9·10⁻⁹ at 10⁷ (and the
//! rotation adds a few ulps of the mesh's own size); each pass of the filter rereads its
//! input, so these errors can add up over the passes and through the volume scaling. The
//! bound is 16 ε of the largest moved coordinate per pass (8 ulps), plus 10⁻¹² of the diagonal for
//! the rotation: what was measured is given beside each assertion.

mod common;

use std::path::PathBuf;

use common::*;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use proptest::prelude::*;
use pss_core::mesh::HalfEdgeMesh;
use pss_core::{BoundingBox, Point3, Vector3};
use pss_denoise::metrics::{compare, enclosed_volume};
use pss_denoise::{BilateralDenoiser, BilateralParams, Smoother};

/// The bundled fandisk (in the repository's `data/`, so always present), with the noise of
/// the protocol at 0.3 × the mean edge.
fn noisy_fandisk() -> HalfEdgeMesh<f64> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/fandisk.off");
    let loaded = pss_io::read::<f64>(&path).expect("the bundled fandisk reads");
    let mesh = HalfEdgeMesh::from_polygons(
        loaded.model.points.positions().to_vec(),
        &loaded.model.faces,
    )
    .expect("fandisk is manifold");
    noisy(&mesh, 0.3, 7)
}

fn moved(mesh: &HalfEdgeMesh<f64>, iso: &Isometry3<f64>) -> HalfEdgeMesh<f64> {
    with_positions(mesh, mesh.positions().iter().map(|p| iso * p).collect())
}

fn diagonal(p: &[Point3<f64>]) -> f64 {
    BoundingBox::of_points(p).unwrap().diagonal()
}

/// The largest distance between `iso` applied to `reference` and `far`.
fn deviation(reference: &[Point3<f64>], far: &[Point3<f64>], iso: &Isometry3<f64>) -> f64 {
    reference
        .iter()
        .zip(far)
        .map(|(a, b)| (iso * a - b).norm())
        .fold(0.0, f64::max)
}

/// The bound of the module documentation for `passes` passes of a mesh moved by `iso`.
fn bound(far: &[Point3<f64>], passes: usize, diag: f64) -> f64 {
    let largest = far
        .iter()
        .flat_map(|p| p.coords.iter().map(|x| x.abs()).collect::<Vec<_>>())
        .fold(0.0, f64::max);
    16.0 * f64::EPSILON * largest * passes as f64 + 1e-12 * diag
}

/// Denoises `mesh` with the parameters `rule` takes from it, as the CLI does.
fn denoise(
    mesh: &HalfEdgeMesh<f64>,
    rule: fn(&HalfEdgeMesh<f64>) -> BilateralParams<f64>,
) -> (Vec<Point3<f64>>, usize) {
    let params = rule(mesh);
    let passes = params.iterations;
    let out = BilateralDenoiser::new(params)
        .unwrap()
        .smooth(mesh)
        .unwrap();
    (out, passes)
}

fn defaults(mesh: &HalfEdgeMesh<f64>) -> BilateralParams<f64> {
    BilateralParams::from_mesh(mesh).unwrap()
}

fn noise_rule(mesh: &HalfEdgeMesh<f64>) -> BilateralParams<f64> {
    // The noise rule's filter without its adaptive stop: the stop compares measured noise
    // levels against a threshold, and a rounding difference at the threshold could end the
    // passes one early, which would be a different (equally right) result.
    BilateralParams {
        adaptive: false,
        ..BilateralParams::adaptive_from_mesh(mesh).unwrap()
    }
}

/// Fandisk at +10⁴, +10⁷ on every axis and at survey-like offsets with a rotation: the
/// defaults and the noise rule give the moved result, the volume is restored to the moved
/// mesh's own volume, and `compare`'s volume change is the same as at the origin.
#[test]
fn fandisk_denoises_the_same_far_from_the_origin() {
    let mesh = noisy_fandisk();
    let diag = diagonal(mesh.positions());
    let motions = [
        Isometry3::translation(1e4, 1e4, 1e4),
        Isometry3::translation(1e7, 1e7, 1e7),
        Isometry3::from_parts(
            Translation3::new(4.3e6, 5.5e6, 2.1e2),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -1.1, 0.7)),
        ),
        Isometry3::from_parts(
            Translation3::new(-1e7, 3e6, -7e6),
            UnitQuaternion::from_scaled_axis(Vector3::new(2.0, 0.5, -0.4)),
        ),
    ];
    let clean_faces = faces(&mesh);
    for rule in [defaults as fn(&_) -> _, noise_rule] {
        let (reference, passes) = denoise(&mesh, rule);
        let v0 = enclosed_volume(mesh.positions(), &clean_faces).unwrap();
        let v_ref = enclosed_volume(&reference, &clean_faces).unwrap();
        for iso in &motions {
            let far_mesh = moved(&mesh, iso);
            let (far, _) = denoise(&far_mesh, rule);
            let d = deviation(&reference, &far, iso);
            let b = bound(far_mesh.positions(), passes, diag);
            eprintln!(
                "moved by {:?}: deviation {d:.3e} = {:.3e} of the diagonal, bound {b:.3e}",
                iso.translation.vector.as_slice(),
                d / diag
            );
            // Measured: 6.7e-9 (3 ε·10⁷, 4.5e-9 of the diagonal) at 10⁷ on every axis, for
            // both rules; 16 ε·10⁷ per pass is 7 to 25 times that.
            assert!(
                d <= b,
                "moved by {:?}: the result is {d:e} from the moved reference (bound {b:e}, diagonal {diag})",
                iso.translation.vector
            );
            // The volume restoration keeps the volume of the input, wherever it sits: the
            // relative error of the moved volume is the coordinates' rounding relative to
            // the mesh's size, 10⁷·ε/diag ≈ 10⁻⁹ here; asserted 10⁻⁶.
            let v = enclosed_volume(&far, &clean_faces).unwrap();
            assert!(
                ((v - v0) / v0).abs() < 1e-6 && ((v - v_ref) / v_ref).abs() < 1e-6,
                "moved by {:?}: volume {v}, at the origin {v_ref} (input {v0})",
                iso.translation.vector
            );
            // `compare`'s volume figure does not drift either.
            let at_origin = compare(
                (&reference[..], &clean_faces),
                (mesh.positions(), &clean_faces),
            )
            .unwrap();
            let there = compare(
                (&far[..], &clean_faces),
                (far_mesh.positions(), &clean_faces),
            )
            .unwrap();
            let (a, b) = (
                at_origin.volume_change_percent.unwrap(),
                there.volume_change_percent.unwrap(),
            );
            assert!(
                (a - b).abs() < 1e-4,
                "volume change {a}% at the origin, {b}% moved"
            );
        }
    }
}

/// True when, before some pass of the default filter on `mesh`, two vertices that the
/// first pass gathered as neighbours sit within `margin` of the kernel radius ρ = 2σ_c.
///
/// The filter's neighbourhood ends at ρ (section 4.2.1), and each pass counts a neighbour
/// while it is within ρ: a pair that far apart is in or out by the last bits of the
/// coordinates, and in or out it moves its vertex by up to e⁻² of a neighbour's weight
/// (2·10⁻⁴ was seen on the sphere below, a pair 3·10⁻⁹ of ρ² inside the cutoff after one
/// pass). Such a motion is a tie the thesis's cutoff decides either way, not a loss of
/// invariance, so it is left out of the test. The margin is 4 times the deviation bound (each
/// end of the pair may be off by the bound, times 2); on the noisy icospheres 124 of 3,124 cases
/// were ties (`PROPTEST_CASES=3000`).
fn ties_at_the_cutoff(mesh: &HalfEdgeMesh<f64>, margin: f64) -> bool {
    use pss_core::mesh::{Neighbourhood, VertexId};
    let params = BilateralParams::from_mesh(mesh).unwrap();
    let rho = params.sigma_c * 2.0;
    // Pairs within ρ + margin at the input, connected through the mesh: a superset of the
    // first pass's neighbourhoods.
    let mut buf = Neighbourhood::new();
    let pairs: Vec<(usize, usize)> = (0..mesh.vertex_count())
        .flat_map(|i| {
            mesh.radius_neighbourhood(VertexId(i as u32), rho + margin, &mut buf);
            buf.vertices()
                .iter()
                .map(|v| (i, v.0 as usize))
                .filter(|&(i, j)| i < j)
                .collect::<Vec<_>>()
        })
        .collect();
    (0..params.iterations).any(|done| {
        let before = if done == 0 {
            mesh.positions().to_vec()
        } else {
            BilateralDenoiser::new(BilateralParams {
                iterations: done,
                ..params
            })
            .unwrap()
            .smooth(mesh)
            .unwrap()
        };
        pairs
            .iter()
            .any(|&(i, j)| ((before[i] - before[j]).norm() - rho).abs() <= margin)
    })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(256),
        ..ProptestConfig::default()
    })]

    /// A noisy icosphere (642 vertices) under a random rigid motion with a translation of
    /// up to 10⁷ per axis denoises to the moved result (the bound of the module docs).
    #[test]
    fn a_sphere_denoises_the_same_under_any_rigid_motion(
        tx in -1e7f64..1e7, ty in -1e7f64..1e7, tz in -1e7f64..1e7,
        ax in -1.0f64..1.0, ay in -1.0f64..1.0, az in -1.0f64..1.0, angle in 0.0f64..3.1,
        seed in 0u64..1000,
    ) {
        let mesh = noisy(&sphere::<f64>(3), 0.3, seed);
        let diag = diagonal(mesh.positions());
        let axis = Vector3::new(ax, ay, az + 1e-3).normalize();
        let iso = Isometry3::from_parts(
            Translation3::new(tx, ty, tz),
            UnitQuaternion::from_scaled_axis(axis * angle),
        );
        let (reference, passes) = denoise(&mesh, defaults);
        let far_mesh = moved(&mesh, &iso);
        let b = bound(far_mesh.positions(), passes, diag);
        prop_assume!(!ties_at_the_cutoff(&mesh, 4.0 * b));
        let (far, _) = denoise(&far_mesh, defaults);
        let d = deviation(&reference, &far, &iso);
        prop_assert!(d <= b, "{d:e} from the moved reference, bound {b:e}");
    }
}

/// The normal filters (guided, the CLI's default, and bilateral normals) with their defaults:
/// the moved mesh denoises to the moved result. Each of their vertex steps rereads the
/// positions, so the bound counts one pass per vertex step.
#[test]
fn the_normal_filters_denoise_the_same_far_from_the_origin() {
    use pss_denoise::{
        BilateralNormals, GuidedNormals, NormalFilteringDenoiser, NormalFilteringParams,
    };
    let mesh = noisy_fandisk();
    let diag = diagonal(mesh.positions());
    let params = NormalFilteringParams::default();
    let guided = NormalFilteringDenoiser::new(GuidedNormals::default(), params);
    let bilateral = NormalFilteringDenoiser::new(BilateralNormals::default(), params);
    for iso in [
        Isometry3::translation(1e7, 1e7, 1e7),
        Isometry3::from_parts(
            Translation3::new(4.3e6, 5.5e6, 2.1e2),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -1.1, 0.7)),
        ),
    ] {
        let far_mesh = moved(&mesh, &iso);
        let b = bound(far_mesh.positions(), params.vertex_iterations, diag);
        for (name, filter) in [
            ("guided", &guided as &dyn Smoother<f64>),
            ("bilateral normals", &bilateral),
        ] {
            let d = deviation(
                &filter.smooth(&mesh).unwrap(),
                &filter.smooth(&far_mesh).unwrap(),
                &iso,
            );
            eprintln!(
                "{name}, moved by {:?}: deviation {d:.3e}, bound {b:.3e}",
                iso.translation.vector.as_slice()
            );
            // Measured at 10⁷ on every axis: 1.21e-8 (guided) and 4.60e-8 (bilateral
            // normals); the bound, 16 ε·10⁷ per vertex step, is 3.55e-7. With the rotation
            // (4.3e6, 5.5e6): 5.8e-9 and 2.7e-8, bound 1.95e-7.
            assert!(d <= b, "{name}: {d:e} from the moved result (bound {b:e})");
        }
    }
}
