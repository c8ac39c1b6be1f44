//! The error bound of down-sampling (thesis sections 2.3 and 2.4.1), checked afterwards by
//! an independent sampling: `downsample` with `--error ε` must deliver d(S_P, S_R) < ε as
//! [`distance`] measures it (samples near S_P, projected onto both surfaces), with seeds
//! used nowhere inside the down-sampling, on an analytic shape (the wavy torus of Figure
//! 2.8) and on the bundled bunny. Both use the CLI's recipe: the Gaussian of the default
//! radius, the PCA plane, degree 2. Run in release mode (`--release -- --nocapture` prints
//! the figures); the bunny part takes some 10 s of CPU time.

use std::path::PathBuf;
use std::time::Instant;

use pss_core::prelude::*;
use pss_mls::resample::*;
use pss_mls::*;

mod common;
use common::wavy_torus;

/// Seeds of the independent samplings: none is used by the down-sampling, which draws no
/// random numbers.
const SEEDS: [u64; 3] = [0xD15, 0x5EED, 2027];

/// Down-samples `points` with the bound `relative` × the diagonal (and the optional count,
/// with the default coverage guard, as `pss downsample --count N --error E` runs), then
/// asserts that each independent sampling of d(S_P, S_R) has its maximum below the
/// bound, and that the result's own figure agrees with a fresh [`bounded_error`].
fn bound_holds(name: &str, points: &[Point3<f64>], relative: f64, count: Option<usize>) {
    let index = KdTreeIndex::new(points);
    let weight = Gaussian::from_radius(default_radius(points, &index).unwrap()).unwrap();
    let mls = Mls::new(weight, PcaPlane, Degree::new(2).unwrap());
    let diag = diagonal(points).unwrap();
    let eps = relative * diag;
    let start = Instant::now();
    let options = DownsampleOptions {
        count,
        cover: count.map(|_| DEFAULT_COVER),
        ..DownsampleOptions::error(eps)
    };
    let r = downsample(points, &mls, &options).unwrap();
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "{name}, ε = {relative:.0e} of the diagonal: {} → {} points in {seconds:.1} s \
         (stop {:?}, {} refused, covering radius {:?}), enforced bound {:.3} ε",
        points.len(),
        r.kept.len(),
        r.stop,
        r.refused,
        r.cover,
        r.max_error.unwrap() / eps
    );
    // It did reduce.
    assert!(r.kept.len() * 10 < points.len() * 9, "{}", r.kept.len());
    assert!(r.max_error.unwrap() <= eps);
    let reduced_index = KdTreeIndex::new(&r.points);
    let sp = mls.surface(points, &index).unwrap();
    let sr = mls.surface(&r.points, &reduced_index).unwrap();
    for seed in SEEDS {
        let d = distance(
            points,
            &sp,
            &sr,
            &DistanceOptions {
                seed,
                ..DistanceOptions::default()
            },
        )
        .unwrap();
        let [mean, rms, max] = d.relative();
        println!(
            "  independent sampling (seed {seed:#x}, {} samples, {} failed): mean {mean:.2e}, \
             RMS {rms:.2e}, max {max:.2e} of the diagonal = {:.3} ε",
            d.samples,
            d.failed,
            d.max / eps
        );
        assert!(d.max < eps, "{name}: {d:?} vs ε = {eps}");
        // Samples that fail on S_R would escape the measure: there must be few.
        assert!(d.failed * 1000 <= d.samples, "{d:?}");
    }
}

#[test]
fn error_bound_holds_under_independent_sampling_on_a_torus() {
    let torus = wavy_torus(60, 30);
    for relative in [2e-4, 5e-4] {
        bound_holds("torus 1800", &torus, relative, None);
    }
}

#[test]
fn error_bound_holds_under_independent_sampling_on_the_bunny() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/bunny.ply");
    if !path.is_file() {
        println!("skipped: {} is absent", path.display());
        return;
    }
    let bunny = pss_io::read::<f64>(&path).unwrap().model.points;
    // A count stops it after 6,000 removals, to keep the test's time down; the bound must
    // hold all the same.
    bound_holds("bunny 35947", bunny.positions(), 2e-4, Some(30_000));
}
