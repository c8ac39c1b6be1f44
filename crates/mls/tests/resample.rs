//! Resampling (thesis section 2.4): down-sampling with its error bound, up-sampling, the
//! surface distance and uniformity, in f64, with timings printed for the record.

use std::time::Instant;

use pss_core::prelude::*;
use pss_mls::resample::*;
use pss_mls::*;

mod common;
use common::{largest_circles, wavy_torus};

fn gaussian(points: &[Point3<f64>]) -> Gaussian<f64> {
    let index = KdTreeIndex::new(points);
    Gaussian::from_radius(default_radius(points, &index).unwrap()).unwrap()
}

fn degree2() -> Degree {
    Degree::new(2).unwrap()
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// ‖P_R(p_k) − P_P(p_k)‖ for every input point, with fresh surfaces: the check of the
/// bound, independent of the down-sampling's own bookkeeping.
fn errors_at_inputs<D: ReferenceDomain<f64> + Clone>(
    points: &[Point3<f64>],
    reduced: &[Point3<f64>],
    mls: &Mls<Gaussian<f64>, D>,
) -> Vec<f64> {
    let pi = KdTreeIndex::new(points);
    let ri = KdTreeIndex::new(reduced);
    let sp = mls.surface(points, &pi).unwrap();
    let sr = mls.surface(reduced, &ri).unwrap();
    let on_p = sp.project_all(points, None).unwrap();
    let on_r = sr.project_all(points, None).unwrap();
    on_p.into_iter()
        .zip(on_r)
        .filter_map(|(a, b)| {
            let a = a.ok()?;
            Some(b.map_or(f64::INFINITY, |b| (a.point - b.point).norm()))
        })
        .collect()
}

#[test]
fn downsampling_reaches_its_count_and_is_the_same_at_any_thread_count() {
    let points = wavy_torus(60, 30);
    let mls = Mls::new(gaussian(&points), PcaPlane, degree2());
    let options = DownsampleOptions::count(700);
    let one = in_pool(1, || downsample(&points, &mls, &options).unwrap());
    let three = in_pool(3, || downsample(&points, &mls, &options).unwrap());
    assert_eq!(one, three);
    assert_eq!(one.stop, StopReason::Count);
    assert_eq!(one.kept.len(), 700);
    assert!(one.kept.windows(2).all(|w| w[0] < w[1]));
    assert!(one.contributions.iter().all(|c| *c >= 0.0));
    // The torus's waves are kept: the reduced surface is defined at 99% of the input points
    // and its RMS distance there is below 2e-3 of the diagonal (5.1e-4 measured; 1.15e-3
    // without the coverage guard).
    let errors = errors_at_inputs(&points, &one.points, &mls);
    let finite: Vec<f64> = errors.iter().copied().filter(|e| e.is_finite()).collect();
    let diag = diagonal(&points).unwrap();
    let worst = finite.iter().copied().fold(0.0, f64::max) / diag;
    let rms = (finite.iter().map(|e| e * e).sum::<f64>() / finite.len() as f64).sqrt() / diag;
    println!(
        "torus 1800 → 700: RMS {rms:.2e}, worst {worst:.2e} of the diagonal at {} of {} inputs, {} evaluations",
        finite.len(),
        errors.len(),
        one.evaluations
    );
    assert!(finite.len() * 100 >= errors.len() * 99);
    assert!(rms < 2e-3, "{rms}");
    // Projected first, the kept points lie on S_P.
    let projected = downsample(
        &points,
        &mls,
        &DownsampleOptions {
            project_first: true,
            ..options
        },
    )
    .unwrap();
    assert_eq!(projected.kept.len(), 700);
}

/// The covering radius of `kept` over `points`: the largest distance from a point to its
/// nearest kept point.
fn coverage(points: &[Point3<f64>], kept: &[Point3<f64>]) -> f64 {
    let index = KdTreeIndex::new(kept);
    let mut out = Vec::new();
    points
        .iter()
        .map(|p| {
            index.knn(p, 1, &mut out);
            out[0].dist2.sqrt()
        })
        .fold(0.0, f64::max)
}

#[test]
fn downsampling_to_a_count_keeps_every_input_point_within_the_covering_radius() {
    let points = wavy_torus(60, 30);
    let mls = Mls::new(gaussian(&points), PcaPlane, degree2());
    let options = DownsampleOptions::count(400);
    let guarded = downsample(&points, &mls, &options).unwrap();
    let radius = guarded.cover.unwrap();
    let plain = downsample(
        &points,
        &mls,
        &DownsampleOptions {
            cover: None,
            ..options
        },
    )
    .unwrap();
    // A radius so small that the guard refuses every removal before the count: it grows.
    let tight = downsample(
        &points,
        &mls,
        &DownsampleOptions {
            cover: Some(0.3),
            ..options
        },
    )
    .unwrap();
    println!(
        "torus 1800 → 400: covering radius {radius:.4} held ({:.4} measured, {} refused); \
         without the guard {:.4}; from 0.3 target spacings it grew to {:.4}",
        coverage(&points, &guarded.points),
        guarded.refused,
        coverage(&points, &plain.points),
        tight.cover.unwrap()
    );
    assert_eq!(guarded.kept.len(), 400);
    assert!(coverage(&points, &guarded.points) <= radius);
    // Least contribution alone thins the flat parts further: the guard did something.
    assert_eq!(plain.cover, None);
    assert_eq!(plain.refused, 0);
    assert!(coverage(&points, &plain.points) > radius);
    // The tight run reached its count, at a larger radius than it started from, which
    // holds.
    assert_eq!(tight.kept.len(), 400);
    assert_eq!(tight.stop, StopReason::Count);
    let grown = tight.cover.unwrap();
    assert!(grown > 0.3 * radius * 1.05, "{grown}");
    assert!(coverage(&points, &tight.points) <= grown);
}

#[test]
fn downsampling_never_removes_a_point_whose_removal_would_break_the_bound() {
    let points = wavy_torus(60, 30);
    let mls = Mls::new(gaussian(&points), PcaPlane, degree2());
    let diag = diagonal(&points).unwrap();
    // At 2e-4 the bound keeps 88% of the points (crates/mls/tests/downsample_bound.rs).
    let eps = 5e-4 * diag;
    let r = downsample(&points, &mls, &DownsampleOptions::error(eps)).unwrap();
    println!(
        "torus 1800 at ε = 5e-4: {} kept, stop {:?}, {} refused, max error {:.2e}",
        r.kept.len(),
        r.stop,
        r.refused,
        r.max_error.unwrap() / diag
    );
    // It did reduce, and it stopped at the bound.
    assert!(r.kept.len() < points.len() * 3 / 4, "{}", r.kept.len());
    assert_ne!(r.stop, StopReason::Count);
    // The bound holds over every check disc on fresh surfaces, as the result says.
    let fresh = bounded_error(&points, &r.points, &mls).unwrap();
    assert!(fresh <= eps, "{fresh} > {eps}");
    assert!((fresh - r.max_error.unwrap()).abs() <= 1e-12 * diag);
    // The bound is tight: removing any of the ten kept points of least contribution
    // breaks it somewhere.
    let mut order: Vec<usize> = (0..r.kept.len()).collect();
    order.sort_by(|&a, &b| r.contributions[a].total_cmp(&r.contributions[b]));
    for &j in order.iter().take(10) {
        let fewer: Vec<Point3<f64>> = (0..r.points.len())
            .filter(|&i| i != j)
            .map(|i| r.points[i])
            .collect();
        let worst = bounded_error(&points, &fewer, &mls).unwrap();
        assert!(
            worst > eps,
            "removing kept point {j} keeps the bound: {worst}"
        );
    }
    // An independent, jittered sampling of d(S_P, S_R), with a seed of its own, stays
    // within the bound everywhere (crates/mls/tests/downsample_bound.rs does the same on
    // the bunny).
    let pi = KdTreeIndex::new(&points);
    let ri = KdTreeIndex::new(&r.points);
    let d = distance(
        &points,
        &mls.surface(&points, &pi).unwrap(),
        &mls.surface(&r.points, &ri).unwrap(),
        &DistanceOptions {
            seed: 99,
            ..DistanceOptions::default()
        },
    )
    .unwrap();
    println!("independent sampling: {:?} of the diagonal", d.relative());
    assert!(d.max < eps, "{d:?} vs {eps}");
}

#[test]
fn upsampled_points_lie_on_the_surface_and_leave_no_large_circle() {
    let points = wavy_torus(40, 20);
    assert_eq!(points.len(), 800);
    let mls = Mls::new(gaussian(&points), ThesisSolver::default(), degree2());
    let bound = 0.06;
    let r = upsample(&points, &mls, &UpsampleOptions::new(bound)).unwrap();
    println!(
        "torus 800 → {} (exact solver): {} steps, {} failed",
        r.points.len(),
        r.steps,
        r.failed
    );
    assert!(r.inserted > 1000 && !r.capped);
    let diag = diagonal(&points).unwrap();
    let index = KdTreeIndex::new(&points);
    let surface = mls.surface(&points, &index).unwrap();
    let again = surface.project_all(&r.points[800..], None).unwrap();
    let moves: Vec<f64> = r.points[800..]
        .iter()
        .zip(again)
        .map(|(p, q)| (q.unwrap().point - p).norm())
        .collect();
    let off = moves.iter().filter(|m| **m >= 1e-6 * diag).count();
    let worst = moves.iter().copied().fold(0.0, f64::max);
    println!(
        "reprojection: {off} of {} move ≥ 1e-6 of the diagonal, worst {:.2e}",
        moves.len(),
        worst / diag
    );
    assert!(off * 100 <= moves.len(), "{off} points off the surface");
    assert_largest_circle_within(&r, &surface, bound);
}

/// Every point's largest empty circle, found as the up-sampling finds it (its k nearest in
/// the final set, on the plane of its surface normal), is at most the bound.
fn assert_largest_circle_within<I: SpatialIndex<f64>, D: ReferenceDomain<f64>>(
    r: &Upsampled<f64>,
    surface: &MlsSurface<'_, f64, I, Gaussian<f64>, D>,
    bound: f64,
) {
    let mut largest = 0.0f64;
    for (i, radius) in largest_circles(&r.points, surface).into_iter().enumerate() {
        if let Some(radius) = radius {
            largest = largest.max(radius);
            assert!(
                radius <= bound * 1.02,
                "point {i}: circle {radius} > {bound}"
            );
        }
    }
    println!("largest empty circle {largest:.5} (bound {bound})");
}

#[test]
fn wavy_torus_800_to_about_20000() {
    let points = wavy_torus(40, 20);
    let mls = Mls::new(gaussian(&points), PcaPlane, degree2());
    let bound = 0.0215;
    let before = uniformity(&points, DEFAULT_UNIFORMITY_NEIGHBOURS).unwrap();
    let start = Instant::now();
    let one = in_pool(1, || {
        upsample(&points, &mls, &UpsampleOptions::new(bound)).unwrap()
    });
    let seconds = start.elapsed().as_secs_f64();
    let after = uniformity(&one.points, DEFAULT_UNIFORMITY_NEIGHBOURS).unwrap();
    println!(
        "wavy torus 800 → {} in {seconds:.2} s ({:.0} inserted/s), {} failed\n  before {before:?}\n  after {after:?}",
        one.points.len(),
        one.inserted as f64 / seconds,
        one.failed
    );
    assert!(
        (18_000..26_000).contains(&one.points.len()),
        "{}",
        one.points.len()
    );
    let diag = diagonal(&points).unwrap();
    let index = KdTreeIndex::new(&points);
    let surface = mls.surface(&points, &index).unwrap();
    let again = surface.project_all(&one.points[800..], None).unwrap();
    let worst = one.points[800..]
        .iter()
        .zip(again)
        .map(|(p, q)| (q.unwrap().point - p).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6 * diag, "reprojection moved a point by {worst}");
    assert_largest_circle_within(&one, &surface, bound);
    // The same seed gives the same bits at another thread count; another seed differs.
    let three = in_pool(3, || {
        upsample(&points, &mls, &UpsampleOptions::new(bound)).unwrap()
    });
    assert_eq!(one, three);
    let other = upsample(
        &points,
        &mls,
        &UpsampleOptions {
            seed: 1,
            ..UpsampleOptions::new(bound)
        },
    )
    .unwrap();
    assert_ne!(one.points, other.points);
}

/// A 30 × 30 grid of spacing 0.1 on the plane z = 0.
fn plane_grid() -> Vec<Point3<f64>> {
    (0..900)
        .map(|i| Point3::new((i % 30) as f64 * 0.1, (i / 30) as f64 * 0.1, 0.0))
        .collect()
}

/// `points` moved by `dz` along z.
fn lifted(points: &[Point3<f64>], dz: f64) -> Vec<Point3<f64>> {
    points
        .iter()
        .map(|p| p + Vector3::new(0.0, 0.0, dz))
        .collect()
}

#[test]
fn distance_is_zero_to_itself_and_sees_an_offset() {
    let points = plane_grid();
    let mls = Mls::new(gaussian(&points), ThesisSolver::default(), degree2());
    let index = KdTreeIndex::new(&points);
    let s = mls.surface(&points, &index).unwrap();
    let options = DistanceOptions {
        samples: Some(200),
        ..DistanceOptions::default()
    };
    let d = distance(&points, &s, &s, &options).unwrap();
    assert_eq!(d.samples + d.failed, 200);
    assert_eq!(d.max, 0.0);
    // The same points moved by 0.01 along z: the surfaces are 0.01 apart.
    let moved = lifted(&points, 0.01);
    let mi = KdTreeIndex::new(&moved);
    let m = mls.surface(&moved, &mi).unwrap();
    let d = distance(&points, &s, &m, &options).unwrap();
    assert!(
        (d.max - 0.01).abs() < 1e-9 && (d.mean - 0.01).abs() < 1e-9,
        "{d:?}"
    );
    assert!(d.rms >= d.mean * (1.0 - 1e-12) && d.max >= d.rms * (1.0 - 1e-12));
    assert!((d.relative()[0] - d.mean / d.diagonal).abs() < 1e-18);
}

#[test]
fn sample_errors_compare_outputs_on_common_samples() {
    let points = plane_grid();
    let mls = Mls::new(gaussian(&points), ThesisSolver::default(), degree2());
    let index = KdTreeIndex::new(&points);
    let s = mls.surface(&points, &index).unwrap();
    let options = DistanceOptions {
        samples: Some(300),
        ..DistanceOptions::default()
    };
    let moved = lifted(&points, 0.01);
    let mi = KdTreeIndex::new(&moved);
    let m = mls.surface(&moved, &mi).unwrap();
    // A second output with a hole of radius 0.5 (beyond the weight's radius of about 0.36):
    // samples in it cannot be projected onto its surface.
    let centre = Point3::new(1.45, 1.45, 0.0);
    let holed: Vec<Point3<f64>> = points
        .iter()
        .filter(|p| (*p - centre).norm() > 0.5)
        .copied()
        .collect();
    let hi = KdTreeIndex::new(&holed);
    let h = mls.surface(&holed, &hi).unwrap();

    let errors = sample_errors(&points, &s, &m, &options).unwrap();
    assert_eq!(errors.errors.len(), 300);
    assert_eq!(
        errors.clone().summary(None).unwrap(),
        distance(&points, &s, &m, &options).unwrap()
    );
    let in_hole = sample_errors(&points, &s, &h, &options)
        .unwrap()
        .projected();
    let outside = in_hole.iter().filter(|&&p| p).count();
    assert!(
        (200..300).contains(&outside),
        "{outside} of 300 outside the hole"
    );
    let common = errors.clone().summary(Some(&in_hole)).unwrap();
    assert_eq!((common.samples, common.failed), (outside, 300 - outside));
    assert!((common.max - 0.01).abs() < 1e-9, "{common:?}");
    assert!(matches!(
        errors.summary(Some(&in_hole[1..])),
        Err(ResampleError::InvalidParameter { name: "mask", .. })
    ));
}

#[test]
fn uniformity_of_a_grid_and_its_hole() {
    let grid: Vec<Point3<f64>> = (0..400)
        .map(|i| Point3::new((i % 20) as f64 * 0.1, (i / 20) as f64 * 0.1, 0.0))
        .collect();
    let u = uniformity(&grid, DEFAULT_UNIFORMITY_NEIGHBOURS).unwrap();
    assert!((u.min - 0.1).abs() < 1e-12 && (u.max - 0.1).abs() < 1e-12);
    assert!(
        (u.largest_empty_circle - 0.05 * 2f64.sqrt()).abs() < 1e-9,
        "{u:?}"
    );
    // Remove a 3 × 3 block: its centre is 0.2 from the nearest points, and a circle of
    // radius √2.5·0.1 fits within the 24 neighbours' disc of the points around it.
    let holed: Vec<Point3<f64>> = grid
        .iter()
        .enumerate()
        .filter(|(i, _)| !((9..12).contains(&(i % 20)) && (9..12).contains(&(i / 20))))
        .map(|(_, p)| *p)
        .collect();
    let v = uniformity(&holed, DEFAULT_UNIFORMITY_NEIGHBOURS).unwrap();
    assert!(v.largest_empty_circle > 0.15, "{v:?}");
    assert!(v.circle_to_spacing > 2.0 * u.circle_to_spacing);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let points = wavy_torus(20, 10);
    let mls = Mls::new(gaussian(&points), PcaPlane, degree2());
    let mut nan = points.clone();
    nan[3].x = f64::NAN;
    assert!(downsample(&nan, &mls, &DownsampleOptions::count(10)).is_err());
    assert!(upsample(&nan, &mls, &UpsampleOptions::new(0.1)).is_err());
    assert!(uniformity(&nan, 24).is_err());
    assert!(downsample(&points, &mls, &DownsampleOptions::count(0)).is_err());
    assert!(downsample(&points, &mls, &DownsampleOptions::error(-1.0)).is_err());
    for cover in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let options = DownsampleOptions {
            cover: Some(cover),
            ..DownsampleOptions::count(10)
        };
        assert!(downsample(&points, &mls, &options).is_err(), "{cover}");
    }
    assert!(upsample(&points, &mls, &UpsampleOptions::new(0.0)).is_err());
    assert!(downsample(&points[..1], &mls, &DownsampleOptions::count(1)).is_err());
    assert!(uniformity(&points[..2], 24).is_err());
    // A count above the size keeps everything.
    let all = downsample(&points, &mls, &DownsampleOptions::count(10_000)).unwrap();
    assert_eq!(all.kept.len(), points.len());
}
