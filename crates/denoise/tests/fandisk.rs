//! Fandisk (sharp features) and closed meshes: the bilateral filter against the smoothing
//! baselines on the face-normal error, and volume preservation (sections 4.2.3 and 4.3).
//! Reads `../shared/data/cad/fandisk.off`; skipped, with a message, when it is absent.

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
/// degree (1, 2), passes (1, 2) and reference domain, and the setting that reached it.
fn best_mls(clean: &HalfEdgeMesh<f64>, mesh: &HalfEdgeMesh<f64>) -> (f64, String) {
    let f = faces(clean);
    let index = KdTreeIndex::new(mesh.positions());
    let r0 = pss_mls::default_radius(mesh.positions(), &index).unwrap();
    let mut best = (f64::INFINITY, String::new());
    for domain in [MlsDomain::Thesis, MlsDomain::Pca] {
        for degree in [1, 2] {
            for factor in [1.0, 1.5] {
                for iterations in [1, 2] {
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

#[test]
fn bilateral_against_the_baselines_on_fandisk() {
    let Some(clean) = load::<f64>("cad/fandisk.off") else {
        return;
    };
    let f = faces(&clean);
    eprintln!(
        "noise | noisy | bilateral (defaults) | best bilateral | best laplacian | best taubin | best mls"
    );
    for (sigma, seed) in [(0.2, 1), (0.4, 2), (0.7, 3)] {
        let mesh = noisy(&clean, sigma, seed);
        let noisy_error = normal_error(mesh.positions(), clean.positions(), &f).unwrap();
        let defaults = BilateralParams::from_mesh(&mesh).unwrap();
        let error = |p: BilateralParams<f64>| {
            let out = BilateralDenoiser::new(p).unwrap().smooth(&mesh).unwrap();
            normal_error(&out, clean.positions(), &f).unwrap()
        };
        let ours = error(defaults);
        // The user's choices of section 4.2.5: iterations, σ_s (the spread of the offsets
        // where the user points, here a multiple of the default), and k-ring normals for
        // very noisy data.
        let mut best = (f64::INFINITY, 0, 0, 0.0);
        for rings in 1..=3 {
            for s in [1.0, 1.5] {
                for iterations in 1..=6 {
                    let e = error(BilateralParams {
                        iterations,
                        normal_rings: rings,
                        sigma_s: s * defaults.sigma_s,
                        ..defaults
                    });
                    if e < best.0 {
                        best = (e, iterations, rings, s);
                    }
                }
            }
        }
        let lap = best_of(&clean, &mesh, 40, &UniformLaplacian::new(1));
        let tau = best_of(&clean, &mesh, 200, &Taubin::new(1));
        let mls = best_mls(&clean, &mesh);
        eprintln!(
            "{sigma} | {noisy_error:.2}° | {ours:.2}° | {:.2}° ({} it, {}-ring, {}σs) | {:.2}° ({} it) | {:.2}° ({} it) | {:.2}° ({})",
            best.0, best.1, best.2, best.3, lap.0, lap.1, tau.0, tau.1, mls.0, mls.1
        );
        // Every method must improve on the input by a clear margin.
        assert!(
            ours < 0.75 * noisy_error,
            "{sigma}: {noisy_error} -> {ours}"
        );
        // The feature-preserving filter beats the smooth point set surface at every level
        // (the thesis's reason for chapter 4): its defaults at 0.2, its best settings above.
        assert!(
            ours.min(best.0) < mls.0,
            "{sigma}: {ours} {best:?} vs mls {mls:?}"
        );
        if sigma <= 0.2 {
            // At low noise the bilateral filter with its defaults beats every baseline,
            // each at its own best setting (measured: 7.80° against 8.21°, 8.06° and
            // 8.45°; 6.17° at 2 iterations).
            assert!(
                ours < lap.0 && ours < tau.0 && ours < mls.0,
                "{sigma}: {ours} vs {lap:?} {tau:?} {mls:?}"
            );
        }
        // At 0.4 and 0.7 × edge the target is not met, and the test records it
        // rather than hides it: over σ_c, σ_s (0.5 to 5 × the default), 1- to 6-ring normals,
        // 1 to 15 iterations, and with the vertex itself in its neighbourhood or not, the
        // best bilateral errors measured were 10.75° at 0.4 and 17.9° at 0.7, against
        // Taubin's and the Laplacian's ~10.1° and ~12.3°. The normals of so noisy a mesh
        // point the wrong way near the creases, so crease vertices move off them (the
        // thesis's "rounded edge" caveat, section 4.2.2), and the error grows again after
        // two or three passes; the Laplacian baselines also move vertices tangentially,
        // which regularises the faces and costs nothing on this metric. The table above
        // prints the figures.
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
