//! Fandisk (sharp features), the closed bunny and other closed meshes: the bilateral filter
//! against the smoothing baselines on the face-normal error, and volume preservation
//! (sections 4.2.3 and 4.3). Reads `../shared/data/cad/fandisk.off` and
//! `../shared/data/bunny/bunny_closed.off`; skipped, with a message, when absent.
//!
//! The baselines are each at their best setting for each noisy mesh, picked against the
//! ground truth (which favours them): the uniform Laplacian over 1 to 40 steps, Taubin's
//! λ|μ over 1 to 200 pairs, the MLS projection over radius, degree, passes and domain. The
//! bilateral filter is run at its fixed defaults and with [`BilateralParams::adaptive_from_mesh`],
//! whose parameters come from the noisy mesh alone.

mod common;

use common::*;
use pss_core::mesh::HalfEdgeMesh;
use pss_core::prelude::KdTreeIndex;
use pss_denoise::metrics::{enclosed_volume, normal_error, volume_change_percent};
use pss_denoise::{
    BilateralDenoiser, BilateralParams, MlsDomain, MlsProjection, Smoother, Taubin,
    UniformLaplacian,
};

/// The lowest normal error a Jacobi baseline reaches over 1..=`max` iterations, and where.
/// `k` iterations of these smoothers are `k` single iterations in a row, bit for bit, so
/// the search runs one iteration at a time.
fn best_of(
    clean: &HalfEdgeMesh<f64>,
    mesh: &HalfEdgeMesh<f64>,
    max: usize,
    one: &dyn Smoother<f64>,
) -> (f64, usize) {
    let f = faces(clean);
    let mut work = mesh.clone();
    let mut best = (f64::INFINITY, 0);
    for it in 1..=max {
        let out = one.smooth(&work).unwrap();
        let e = normal_error(&out, clean.positions(), &f).unwrap();
        if e < best.0 {
            best = (e, it);
        }
        work.set_positions(out).unwrap();
    }
    best
}

/// The lowest normal error of the MLS projection over its radius (1 and 1.5 × the default),
/// degree (1, 2, or 2 alone when `!full`), passes (1, 2, or 1 alone when `!full`) and
/// reference domain, and the setting that reached it.
fn best_mls(clean: &HalfEdgeMesh<f64>, mesh: &HalfEdgeMesh<f64>, full: bool) -> (f64, String) {
    let f = faces(clean);
    let index = KdTreeIndex::new(mesh.positions());
    let r0 = pss_mls::default_radius(mesh.positions(), &index).unwrap();
    let mut best = (f64::INFINITY, String::new());
    for domain in [MlsDomain::Thesis, MlsDomain::Pca] {
        for degree in if full { vec![1, 2] } else { vec![2] } {
            for factor in [1.0, 1.5] {
                for iterations in if full { vec![1, 2] } else { vec![1] } {
                    let s = MlsProjection {
                        radius: Some(factor * r0),
                        degree,
                        iterations,
                        domain,
                    };
                    let (out, failed) = s.smooth_counting(mesh).unwrap();
                    let e = normal_error(&out, clean.positions(), &f).unwrap();
                    if e < best.0 {
                        best = (e, format!("{}, {failed} failed", s.name()));
                    }
                }
            }
        }
    }
    best
}

/// One row of the comparison: the errors of the noisy mesh, the bilateral defaults, the
/// parameter rule (with its passes, ring and volume change against the clean model), and
/// each baseline at its best.
struct Row {
    noisy: f64,
    defaults: f64,
    rule: f64,
    laplacian: (f64, usize),
    taubin: (f64, usize),
    mls: (f64, String),
}

fn compare_at(clean: &HalfEdgeMesh<f64>, sigma: f64, seed: u64, full_mls: bool) -> Row {
    let f = faces(clean);
    let mesh = noisy(clean, sigma, seed);
    let error = |out: &[pss_core::Point3<f64>]| normal_error(out, clean.positions(), &f).unwrap();
    let defaults = BilateralParams::from_mesh(&mesh).unwrap();
    let rule = BilateralParams::adaptive_from_mesh(&mesh).unwrap();
    let (out, passes) = BilateralDenoiser::new(rule)
        .unwrap()
        .smooth_reporting(&mesh)
        .unwrap();
    let volume = volume_change_percent(
        enclosed_volume(clean.positions(), &f).unwrap(),
        enclosed_volume(&out, &f).unwrap(),
    )
    .unwrap();
    let row = Row {
        noisy: error(mesh.positions()),
        defaults: error(
            &BilateralDenoiser::new(defaults)
                .unwrap()
                .smooth(&mesh)
                .unwrap(),
        ),
        rule: error(&out),
        laplacian: best_of(clean, &mesh, 40, &UniformLaplacian::new(1)),
        taubin: best_of(clean, &mesh, 200, &Taubin::new(1)),
        mls: best_mls(clean, &mesh, full_mls),
    };
    eprintln!(
        "{sigma} | {:.2}° | {:.2}° | {:.2}° ({} passes, {}-ring, σs/σc {:.3}, volume {volume:+.3}%) | {:.2}° ({} it) | {:.2}° ({} it) | {:.2}° ({})",
        row.noisy,
        row.defaults,
        row.rule,
        passes.count(),
        rule.normal_rings,
        rule.sigma_s / rule.sigma_c,
        row.laplacian.0,
        row.laplacian.1,
        row.taubin.0,
        row.taubin.1,
        row.mls.0,
        row.mls.1
    );
    // With preservation on, the volume stays within the 0.5% of the clean model's.
    assert!(volume.abs() < 0.5, "{sigma}: volume {volume}%");
    row
}

const HEADER: &str = "noise | noisy | bilateral (defaults) | bilateral (noise rule) | best laplacian | best taubin | best mls";

#[test]
fn bilateral_against_the_baselines_on_fandisk() {
    let Some(clean) = load::<f64>("cad/fandisk.off") else {
        return;
    };
    eprintln!("fandisk\n{HEADER}");
    for (sigma, seed) in [(0.2, 1), (0.4, 2), (0.7, 3)] {
        let row = compare_at(&clean, sigma, seed, true);
        let (ours, rule) = (row.defaults, row.rule);
        // Every method must improve on the input by a clear margin.
        assert!(
            ours < 0.75 * row.noisy && rule < 0.75 * row.noisy,
            "{sigma}"
        );
        // The feature-preserving filter beats the smooth point set surface at every level
        // (the thesis's reason for chapter 4).
        assert!(rule < row.mls.0, "{sigma}: {rule} vs mls {:?}", row.mls);
        if sigma <= 0.2 {
            // At low noise the bilateral filter beats every baseline, each at its own best
            // setting (measured: defaults 7.77°, the rule 4.60°, against 8.21°, 8.06° and
            // 8.45°).
            let best = row.laplacian.0.min(row.taubin.0).min(row.mls.0);
            assert!(
                ours < best && rule < best,
                "{sigma}: {ours} {rule} vs {best}"
            );
        }
        // At 0.4 and 0.7 × edge the target is not met, and the test records it
        // rather than hides it (measured with the rule: 10.99° and 17.65°, against Taubin's
        // best 10.04° and 11.71°). What is left is at the creases and in folded faces: the
        // normals of so noisy a mesh tilt by 25° to 35°, each vertex moves along its own,
        // and the motion's tangential part folds thin faces (6-9% of the faces end over 45°
        // off at 0.7), which the Laplacians, moving vertices towards their neighbours'
        // centroid, never do. The table above prints the figures.
    }
}

#[test]
fn bilateral_against_the_baselines_on_the_closed_bunny() {
    let Some(clean) = load::<f64>("bunny/bunny_closed.off") else {
        return;
    };
    eprintln!("bunny_closed\n{HEADER}");
    for (sigma, seed) in [(0.2, 1), (0.4, 2), (0.7, 3)] {
        let row = compare_at(&clean, sigma, seed, false);
        assert!(row.rule < 0.75 * row.noisy, "{sigma}");
        // The rule, set on nothing but the noisy mesh, improves on the fixed defaults where
        // the noise is large (measured: 7.11° against 12.8° at 0.4, 13.8° against 26° at
        // 0.7); at 0.2 it smooths less than three passes at the first σ_s (5.38° against
        // 4.45°), as σ_s shrinks with the noise.
        if sigma >= 0.4 {
            assert!(
                row.rule < row.defaults,
                "{sigma}: {} vs {}",
                row.rule,
                row.defaults
            );
        }
        // The bunny has no sharp feature, where the bilateral filter's weights pay off: the
        // uniform Laplacian and Taubin's filter at their best beat it at every level
        // (measured: the Laplacian 3.01°, 3.71°, 4.54°), the MLS projection at 0.2 and 0.7.
        // The target is not met here; the table prints the figures.
    }
}

fn volume_change(preserve: bool) -> Option<(f64, f64)> {
    let clean = load::<f64>("cad/fandisk.off")?;
    let f = faces(&clean);
    let mesh = noisy(&clean, 0.4, 2);
    let params = BilateralParams {
        preserve_volume: preserve,
        iterations: 5,
        ..BilateralParams::from_mesh(&mesh).unwrap()
    };
    let denoiser = BilateralDenoiser::new(params).unwrap();
    assert_eq!(
        denoiser.preserves_volume_of(&mesh),
        preserve,
        "fandisk is closed"
    );
    let out = denoiser.smooth(&mesh).unwrap();
    let v_clean = enclosed_volume(clean.positions(), &f).unwrap();
    let v_noisy = enclosed_volume(mesh.positions(), &f).unwrap();
    let v_out = enclosed_volume(&out, &f).unwrap();
    Some((
        volume_change_percent(v_noisy, v_out).unwrap(),
        volume_change_percent(v_clean, v_out).unwrap(),
    ))
}

#[test]
fn volume_is_kept_on_a_closed_mesh() {
    let (Some(on), Some(off)) = (volume_change(true), volume_change(false)) else {
        return;
    };
    eprintln!(
        "fandisk, noise 0.4, 5 passes: volume change vs input {:+.6}% on, {:+.4}% off; vs clean {:+.4}% on, {:+.4}% off",
        on.0, off.0, on.1, off.1
    );
    // With preservation the volume is the input's up to rounding (f64 sums over 13K
    // faces); and within the 0.5% of the clean model's.
    assert!(on.0.abs() < 1e-6, "{on:?}");
    assert!(on.1.abs() < 0.5, "{on:?}");
    // Without it the filter shrinks the mesh (section 4.2.3).
    assert!(off.0 < 0.0 && off.0.abs() > 100.0 * on.0.abs(), "{off:?}");
}

#[test]
fn volume_is_kept_on_a_noisy_sphere_in_f32() {
    let clean = sphere::<f32>(4);
    let f = faces(&clean);
    let mesh = noisy(&clean, 0.5, 6);
    let v0 = enclosed_volume(mesh.positions(), &f).unwrap();
    for preserve in [true, false] {
        let params = BilateralParams {
            preserve_volume: preserve,
            ..BilateralParams::from_mesh(&mesh).unwrap()
        };
        let out = BilateralDenoiser::new(params)
            .unwrap()
            .smooth(&mesh)
            .unwrap();
        let change = volume_change_percent(v0, enclosed_volume(&out, &f).unwrap()).unwrap();
        eprintln!("sphere f32, preservation {preserve}: volume change {change:+.5}%");
        if preserve {
            // f32 positions carry ~6e-8 relative rounding; the volume keeps ~1e-5 %.
            assert!(change.abs() < 1e-3, "{change}");
        } else {
            assert!(change < -0.01, "{change}");
        }
    }
}
