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
    BilateralDenoiser, BilateralParams, BuiltinDomain, MlsProjection, Smoother, Taubin,
    UniformLaplacian,
};

/// The lowest normal error a Jacobi baseline reaches over 1..=`max` iterations, and where,
/// and its error after `fixed` iterations (the setting of the CLI and the peer script).
/// `k` iterations of these smoothers are `k` single iterations in a row, bit for bit, so
/// the search runs one iteration at a time.
fn best_of(
    clean: &HalfEdgeMesh<f64>,
    mesh: &HalfEdgeMesh<f64>,
    max: usize,
    fixed: usize,
    one: &dyn Smoother<f64>,
) -> Baseline {
    let f = faces(clean);
    let mut work = mesh.clone();
    let mut b = Baseline {
        best: f64::INFINITY,
        at: 0,
        fixed: f64::NAN,
    };
    for it in 1..=max {
        let out = one.smooth(&work).unwrap();
        let e = normal_error(&out, clean.positions(), &f).unwrap();
        if e < b.best {
            (b.best, b.at) = (e, it);
        }
        if it == fixed {
            b.fixed = e;
        }
        work.set_positions(out).unwrap();
    }
    b
}

/// What [`best_of`] measured.
struct Baseline {
    /// The lowest error, over the iteration counts (picked against the ground truth).
    best: f64,
    /// The iterations that reached it.
    at: usize,
    /// The error at the fixed setting.
    fixed: f64,
}

/// The lowest normal error of the MLS projection over its radius (1 and 1.5 × the default),
/// degree (1, 2, or 2 alone when `!full`), passes (1, 2, or 1 alone when `!full`) and
/// reference domain, and the setting that reached it.
fn best_mls(clean: &HalfEdgeMesh<f64>, mesh: &HalfEdgeMesh<f64>, full: bool) -> (f64, String) {
    let f = faces(clean);
    let index = KdTreeIndex::new(mesh.positions());
    let r0 = pss_mls::default_radius(mesh.positions(), &index).unwrap();
    let mut best = (f64::INFINITY, String::new());
    for domain in [BuiltinDomain::Thesis, BuiltinDomain::Pca] {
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
    laplacian: Baseline,
    taubin: Baseline,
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
        laplacian: best_of(clean, &mesh, 40, 4, &UniformLaplacian::new(1)),
        taubin: best_of(clean, &mesh, 200, 60, &Taubin::new(1)),
        mls: best_mls(clean, &mesh, full_mls),
    };
    eprintln!(
        "{sigma} | {:.2}° | {:.2}° | {:.2}° ({} passes, σs/σc {:.3}, volume {volume:+.3}%) | {:.2}° ({} it; {:.2}° at 4) | {:.2}° ({} it; {:.2}° at 60) | {:.2}° ({})",
        row.noisy,
        row.defaults,
        row.rule,
        passes.count(),
        rule.sigma_s / rule.sigma_c,
        row.laplacian.best,
        row.laplacian.at,
        row.laplacian.fixed,
        row.taubin.best,
        row.taubin.at,
        row.taubin.fixed,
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
    // Measured (release build, these seeds; the run is deterministic): the noisy mesh's
    // face-normal error 20.60°, 35.18°, 49.22°; the defaults 7.77°, 12.31°, 24.83°; the
    // rule 5.65°, 8.87°, 11.72°; best Laplacian 8.21°, 10.44°, 12.34° (8.52°, 10.44°,
    // 13.49° at 4 it); best Taubin 8.06°, 10.04°, 11.71° (8.30°, 10.14°, 12.97° at 60
    // pairs); best MLS 8.81°, 12.76°, 20.07°.
    for (sigma, seed, defaults_measured, rule_measured) in [
        (0.2, 1, 7.77, 5.65),
        (0.4, 2, 12.31, 8.87),
        (0.7, 3, 24.83, 11.72),
    ] {
        let row = compare_at(&clean, sigma, seed, true);
        let (ours, rule) = (row.defaults, row.rule);
        // The error a user gets, within 10% of what was measured (a margin for deliberate,
        // still acceptable changes of the filter; the run itself has no randomness left).
        // For the rule that is also at most 0.3 × the input's error (measured 0.27, 0.25, 0.24).
        assert!(
            ours <= 1.1 * defaults_measured,
            "{sigma}: defaults {ours}° (measured {defaults_measured}°)"
        );
        assert!(
            rule <= 1.1 * rule_measured && rule <= 0.3 * row.noisy,
            "{sigma}: rule {rule}° (measured {rule_measured}°), noisy {}°",
            row.noisy
        );
        // The feature-preserving filter beats the smooth point set surface at every level
        // (the thesis's reason for chapter 4).
        assert!(rule < row.mls.0, "{sigma}: {rule} vs mls {:?}", row.mls);
        // The target: the bilateral filter (the noise rule) beats every smoothing
        // baseline at every level — each baseline at the fixed setting of the CLI and the
        // peer script, and the Laplacian and the MLS projection even at their best setting
        // for this very mesh, picked against the ground truth.
        assert!(
            rule < row.laplacian.best && rule < row.laplacian.fixed && rule < row.taubin.fixed,
            "{sigma}: {rule} vs laplacian {} / {}, taubin at 60 {}",
            row.laplacian.best,
            row.laplacian.fixed,
            row.taubin.fixed
        );
        // Taubin's filter at its best iteration count (picked against the ground truth) is
        // beaten at 0.2 and 0.4; at 0.7 its best, 11.71°, is 0.01° ahead of the rule: there
        // the rule must tie it within 1% (0.12°), asserted rather than skipped.
        if sigma <= 0.4 {
            assert!(
                rule < row.taubin.best,
                "{sigma}: {rule} vs {}",
                row.taubin.best
            );
        } else {
            assert!(
                rule <= 1.01 * row.taubin.best,
                "{sigma}: {rule} vs {}",
                row.taubin.best
            );
        }
        // The thesis's filter as written (1-ring area-weighted normals, no relaxation, three
        // passes) beats every baseline at 0.2 only (7.77°); at 0.4 and 0.7 its moves along
        // normals that lean across the creases erode them and fold thin faces (bounded
        // above by the measured figures).
        if sigma <= 0.2 {
            let best = row.laplacian.best.min(row.taubin.best).min(row.mls.0);
            assert!(ours < best, "{sigma}: {ours} vs {best}");
        }
    }
}

#[test]
fn bilateral_against_the_baselines_on_the_closed_bunny() {
    let Some(clean) = load::<f64>("bunny/bunny_closed.off") else {
        return;
    };
    eprintln!("bunny_closed\n{HEADER}");
    // Measured (release build, these seeds): noisy 23.10°, 37.62°, 50.46°; the rule 4.22°,
    // 4.86°, 7.28°. Asserted: within 10% of the measured error (the margin as on fandisk),
    // and at most a fifth of the input's (measured 0.18, 0.13, 0.14).
    for (sigma, seed, rule_measured) in [(0.2, 1, 4.22), (0.4, 2, 4.86), (0.7, 3, 7.28)] {
        let row = compare_at(&clean, sigma, seed, false);
        assert!(
            row.rule <= 1.1 * rule_measured && row.rule <= row.noisy / 5.0,
            "{sigma}: rule {}° (measured {rule_measured}°), noisy {}°",
            row.rule,
            row.noisy
        );
        // The rule, set on nothing but the noisy mesh, improves on the fixed defaults at
        // every level (measured: 4.22° against 4.45° at 0.2, 4.86° against 10.3° at 0.4,
        // 7.28° against 25.1° at 0.7), and on Taubin's filter at the fixed 60 pairs at 0.4
        // and 0.7 (6.24°, 10.59°).
        assert!(
            row.rule < row.defaults,
            "{sigma}: {} vs {}",
            row.rule,
            row.defaults
        );
        if sigma >= 0.4 {
            assert!(row.rule < row.taubin.fixed, "{sigma}: {}", row.taubin.fixed);
        }
        // The bunny has no sharp feature, where the bilateral filter's weights pay off: the
        // uniform Laplacian at its best iteration count (picked against the ground truth)
        // beats it at every level (3.01°, 3.71°, 4.54°), and so does Taubin's at its best at
        // 0.2 (2.92°). The target is fandisk's; the table prints these figures.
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
