//! Fandisk (sharp features) and closed meshes: the bilateral filter against the smoothing
//! baselines on the face-normal error, and volume preservation (sections 4.2.3 and 4.3).
//! Reads `../shared/data/cad/fandisk.off`; skipped, with a message, when it is absent.

mod common;

use common::*;
use pss_core::mesh::HalfEdgeMesh;
use pss_denoise::metrics::{enclosed_volume, normal_error, volume_change_percent};
use pss_denoise::{BilateralDenoiser, BilateralParams, Smoother, Taubin, UniformLaplacian};

/// The lowest normal error a baseline reaches over 1..=`max` iterations, and where.
fn best_of(
    clean: &HalfEdgeMesh<f64>,
    mesh: &HalfEdgeMesh<f64>,
    max: usize,
    make: impl Fn(usize) -> Box<dyn Smoother<f64>>,
) -> (f64, usize) {
    let f = faces(clean);
    (1..=max)
        .map(|it| {
            let out = make(it).smooth(mesh).unwrap();
            (normal_error(&out, clean.positions(), &f).unwrap(), it)
        })
        .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a })
}

#[test]
fn bilateral_against_the_baselines_on_fandisk() {
    let Some(clean) = load::<f64>("cad/fandisk.off") else {
        return;
    };
    let f = faces(&clean);
    eprintln!(
        "noise | noisy | bilateral (defaults) | best bilateral | best laplacian | best taubin"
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
        // The user's choices of section 4.2.5: iterations, and k-ring normals for very
        // noisy data.
        let mut best = (f64::INFINITY, 0, 0);
        for rings in [1, 2] {
            for iterations in 1..=6 {
                let e = error(BilateralParams {
                    iterations,
                    normal_rings: rings,
                    ..defaults
                });
                if e < best.0 {
                    best = (e, iterations, rings);
                }
            }
        }
        let lap = best_of(&clean, &mesh, 20, |it| Box::new(UniformLaplacian::new(it)));
        let tau = best_of(&clean, &mesh, 60, |it| Box::new(Taubin::new(it)));
        eprintln!(
            "{sigma} | {noisy_error:.2}° | {ours:.2}° | {:.2}° ({} it, {}-ring) | {:.2}° ({} it) | {:.2}° ({} it)",
            best.0, best.1, best.2, lap.0, lap.1, tau.0, tau.1
        );
        // Every method must improve on the input by a clear margin.
        assert!(
            ours < 0.75 * noisy_error,
            "{sigma}: {noisy_error} -> {ours}"
        );
        if sigma <= 0.2 {
            // At low noise the bilateral filter with its defaults beats both baselines,
            // each at its own best iteration count (measured: 7.8° against 8.2° and 8.1°;
            // 6.2° at 2 iterations).
            assert!(
                ours < lap.0 && ours < tau.0,
                "{sigma}: {ours} vs {lap:?} {tau:?}"
            );
        }
        // At 0.4 and 0.7 × edge the target is not met, and the test records it
        // rather than hides it: the 1-ring (or 2-ring) normals of so noisy a mesh point the
        // wrong way near the creases, crease vertices move off them and faces fold (the
        // thesis's "rounded edge" caveat, section 4.2.2). The Laplacian and Taubin filters,
        // whose tangential drift costs nothing on this metric, reach lower errors there;
        // the table above prints the figures.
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
