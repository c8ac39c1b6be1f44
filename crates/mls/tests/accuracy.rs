//! Accuracy on noisy data: a sphere and a torus with Gaussian noise of known σ (seeded),
//! projected with each weight and each reference domain. Prints the table of mean
//! distances to the true surface and asserts that projection reduces it at least 2×.

mod common;

use common::{add_noise, sphere, torus, torus_distance};
use pss_core::Point3;
use pss_core::prelude::KdTreeIndex;
use pss_mls::{
    CompactCubic, Degree, Epsilon, FixedPlane, Gaussian, Interpolating, MlsSurface, PcaPlane,
    ReferenceDomain, ThesisSolver, Weight, default_radius,
};

/// Mean distance to the true surface of the projections of every third noisy point, and
/// the number of projections that failed.
fn projected_error<W: Weight<f64>, D: ReferenceDomain<f64>>(
    noisy: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    weight: W,
    domain: D,
    distance: &dyn Fn(&Point3<f64>) -> f64,
) -> (f64, usize) {
    let s = MlsSurface::new(noisy, index, weight, domain, Degree::new(2).unwrap()).unwrap();
    let queries: Vec<_> = noisy.iter().step_by(3).copied().collect();
    let res = s.project_all(&queries, None).unwrap();
    let ok: Vec<f64> = res
        .iter()
        .filter_map(|r| r.as_ref().ok())
        .map(|p| distance(&p.point).abs())
        .collect();
    (
        ok.iter().sum::<f64>() / ok.len() as f64,
        res.len() - ok.len(),
    )
}

fn table(name: &str, clean: &[Point3<f64>], sigma: f64, distance: &dyn Fn(&Point3<f64>) -> f64) {
    let noisy = add_noise(clean, sigma, 2024);
    let index = KdTreeIndex::new(&noisy);
    // The default radius (≈ 40 neighbours) is tuned for clean scans; with noise a wider one
    // averages more of it: twice the default (≈ 150 neighbours) here.
    let radius = 2.0 * default_radius(&noisy, &index).unwrap();
    let gauss = Gaussian::from_radius(radius).unwrap();
    let h = gauss.h();
    let input = noisy
        .iter()
        .step_by(3)
        .map(|p| distance(p).abs())
        .sum::<f64>()
        / noisy.iter().step_by(3).count() as f64;
    println!(
        "\n{name}: {} points, σ = {sigma}, radius {radius:.4}, degree 2; mean distance of the noisy input {input:.3e}",
        noisy.len()
    );
    println!("weight              | domain           | mean distance | reduction | failed");
    let weights: [(&str, Box<dyn Weight<f64>>); 3] = [
        ("gaussian", Box::new(gauss)),
        (
            "compact cubic",
            Box::new(CompactCubic::new(radius).unwrap()),
        ),
        (
            "interpolating ε=0.5",
            Box::new(Interpolating::new(h, Epsilon::Constant(0.5)).unwrap()),
        ),
    ];
    for (wname, w) in &weights {
        for dname in ["thesis (at q)", "thesis (on plane)", "fixed", "pca"] {
            let (err, failed) = match dname {
                "thesis (at q)" => {
                    projected_error(&noisy, &index, w, ThesisSolver::default(), distance)
                }
                "thesis (on plane)" => {
                    projected_error(&noisy, &index, w, ThesisSolver::literal(), distance)
                }
                "fixed" => projected_error(&noisy, &index, w, FixedPlane, distance),
                _ => projected_error(&noisy, &index, w, PcaPlane, distance),
            };
            println!(
                "{wname:<19} | {dname:<16} | {err:>13.3e} | {:>8.2}× | {failed}",
                input / err
            );
            // Noise of σ puts the input at mean distance σ·√(2/π) ≈ 0.8σ; averaging over
            // ~150 weighted neighbours cuts it, measured (seeded, release build): sphere
            // 4.64–4.73× (Gaussian), 5.54–5.59× (cubic), 3.98–4.12× (interpolating);
            // torus 4.40–4.49×, 4.60–4.71×, 3.91–4.06×. Asserted: 0.8 × the lowest
            // measured, 3.1×, for every combination.
            assert!(
                input / err >= 3.1,
                "{name}, {wname}, {dname}: only {:.2}×",
                input / err
            );
            assert_eq!(failed, 0, "{name}, {wname}, {dname}");
        }
    }
}

#[test]
fn projection_removes_noise_on_a_sphere_and_a_torus() {
    let sphere_pts = sphere(6000, 1.0);
    table("unit sphere", &sphere_pts, 0.01, &|p| p.coords.norm() - 1.0);
    let torus_pts = torus(150, 1.0, 0.35);
    table("torus (1, 0.35)", &torus_pts, 0.008, &|p| {
        torus_distance(p, 1.0, 0.35)
    });
}

/// PCL's weight (e^{−d²/R²} cut off at R = h, R holding ~50 neighbours) on a sphere with noise
/// σ ≈ 0.2·h: points 3–4σ off the surface lie ~0.7·h from it, where the weighted covariance
/// about r (Eq. 2.5) has a tangential smallest eigenvector. The thesis solver starts from the
/// weighted-PCA normal there and finds every minimum (from Eq. 2.5's normal, 145 of these
/// 20,000 points found none and were returned unprojected), and removes the noise as the
/// plane-and-polynomial fits of the other domains do (measured: mean distance thesis 4.26e-3,
/// PCA plane 4.20e-3 on every third point, input 1.61e-2).
#[test]
fn thesis_solver_projects_points_far_off_a_noisy_sphere_with_pcls_weight() {
    let noisy = add_noise(&sphere(20_000, 1.0), 0.02, 1);
    let index = KdTreeIndex::new(&noisy);
    let radius = pss_mls::surface::neighbour_radius(&noisy, &index, 50).unwrap();
    let weight = Gaussian::with_threshold(radius, (-1.0f64).exp()).unwrap();
    let distance = |p: &Point3<f64>| p.coords.norm() - 1.0;
    let input = noisy.iter().map(|p| distance(p).abs()).sum::<f64>() / noisy.len() as f64;
    let s = MlsSurface::new(
        &noisy,
        &index,
        weight,
        ThesisSolver::default(),
        Degree::new(2).unwrap(),
    )
    .unwrap();
    let res = s.project_points(&noisy, None).unwrap();
    let failed = res.iter().filter(|r| r.is_err()).count();
    assert_eq!(failed, 0, "{failed} of {} failed", noisy.len());
    let err = res
        .iter()
        .flatten()
        .map(|(p, _)| distance(p).abs())
        .sum::<f64>()
        / noisy.len() as f64;
    let (pca, _) = projected_error(&noisy, &index, weight, PcaPlane, &distance);
    println!(
        "σ = 0.02, R = {radius:.4}: input {input:.3e}, thesis {err:.3e}, pca (every third) {pca:.3e}"
    );
    // Averaging over ~50 neighbours: well over 3× (measured 3.8×), and within 5% of the PCA
    // plane's fit, which has no minimisation to fail.
    assert!(input / err > 3.0, "only {:.2}×", input / err);
    assert!(err < 1.05 * pca, "thesis {err:.3e} vs pca {pca:.3e}");
}
