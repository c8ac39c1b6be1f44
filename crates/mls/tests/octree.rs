//! The hierarchical neighbourhood (section 2.2.4) and the lean batch projection: the octree
//! with opening parameter 0 gives the exact operator's bits, larger parameters stay close to
//! it, and `project_points` gives the bits of `project_all`, at any thread count.

mod common;

use common::{add_noise, cast, sphere};
use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, Real};
use pss_mls::octree::Octree;
use pss_mls::{
    Degree, FixedPlane, Gaussian, MlsSurface, PcaPlane, ReferenceDomain, ThesisSolver, Weight,
    default_radius,
};

fn setup<S: Real>() -> (Vec<Point3<S>>, Gaussian<S>) {
    let pts = cast::<S>(&add_noise(&sphere(4000, 1.0), 0.004, 7));
    let index = KdTreeIndex::new(&pts);
    let weight = Gaussian::from_radius(default_radius(&pts, &index).unwrap()).unwrap();
    (pts, weight)
}

/// θ = 0 clusters nothing: the same terms in the same order as the exact gather, so the
/// same bits, for every domain and both precisions.
fn zero_is_exact<S: Real, D: ReferenceDomain<S> + Copy>(domain: D) {
    let (pts, weight) = setup::<S>();
    let index = KdTreeIndex::new(&pts);
    let tree = Octree::new(&pts, 0.0).unwrap();
    let degree = Degree::new(2).unwrap();
    let exact = MlsSurface::new(&pts, &index, weight, domain, degree).unwrap();
    let approx = MlsSurface::new(&pts, &index, weight, domain, degree)
        .unwrap()
        .with_source(&tree)
        .unwrap();
    let queries: Vec<_> = pts.iter().step_by(7).copied().collect();
    let a = exact.project_all(&queries, None).unwrap();
    let b = approx.project_all(&queries, None).unwrap();
    assert_eq!(a, b);
}

#[test]
fn octree_at_zero_is_the_exact_operator() {
    zero_is_exact::<f64, _>(ThesisSolver::default());
    zero_is_exact::<f64, _>(ThesisSolver::literal());
    zero_is_exact::<f64, _>(FixedPlane);
    zero_is_exact::<f32, _>(PcaPlane);
    zero_is_exact::<f32, _>(ThesisSolver::default());
}

/// Clusters move the projection by a small part of h, growing with θ; the measured errors
/// are printed. Bounds: 2·10⁻³·h mean at θ = 0.5 and 10⁻²·h at θ = 1 (measured well below).
#[test]
fn octree_error_grows_with_the_opening_parameter() {
    let (pts, weight) = setup::<f64>();
    let index = KdTreeIndex::new(&pts);
    let h = weight.h();
    let degree = Degree::new(2).unwrap();
    let exact = MlsSurface::new(&pts, &index, weight, ThesisSolver::default(), degree).unwrap();
    let reference = exact.project_points(&pts, None).unwrap();
    let mut previous = 0.0;
    for (theta, bound) in [(0.5, 2e-3), (1.0, 1e-2)] {
        let tree = Octree::new(&pts, theta).unwrap();
        let surface = MlsSurface::new(&pts, &index, weight, ThesisSolver::default(), degree)
            .unwrap()
            .with_source(&tree)
            .unwrap();
        let got = surface.project_points(&pts, None).unwrap();
        let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0);
        for (a, b) in reference.iter().zip(&got) {
            if let (Ok(a), Ok(b)) = (a, b) {
                let e = (a.0 - b.0).norm() / h;
                sum += e;
                max = max.max(e);
                n += 1;
            }
        }
        let mean = sum / n as f64;
        println!("θ = {theta}: mean {mean:.2e} h, max {max:.2e} h over {n} points");
        assert!(n >= pts.len() * 99 / 100);
        assert!(mean < bound && mean >= previous, "θ = {theta}: {mean:e}");
        previous = mean;
    }
}

/// The lean batch gives `project_all`'s point and normal bits, at 1 and 2 threads, through
/// the exact gather and through the octree.
#[test]
fn lean_batch_matches_the_full_one_at_any_thread_count() {
    let (pts, weight) = setup::<f64>();
    let index = KdTreeIndex::new(&pts);
    let tree = Octree::new(&pts, 0.7).unwrap();
    let degree = Degree::new(2).unwrap();
    let queries: Vec<_> = pts.iter().step_by(3).map(|p| p * 1.001).collect();
    for hierarchical in [false, true] {
        let mut surface =
            MlsSurface::new(&pts, &index, weight, ThesisSolver::default(), degree).unwrap();
        if hierarchical {
            surface = surface.with_source(&tree).unwrap();
        }
        let full = surface.project_all(&queries, None).unwrap();
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| surface.project_points(&queries, None).unwrap())
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two);
        for (f, l) in full.iter().zip(&one) {
            match (f, l) {
                (Ok(f), Ok(l)) => assert_eq!((f.point, f.normal), *l),
                (Err(a), Err(b)) => assert_eq!(a, b),
                _ => panic!("{f:?} vs {l:?}"),
            }
        }
    }
    // A source over other points is refused.
    let other = Octree::new(&pts[..10], 0.5).unwrap();
    let surface = MlsSurface::new(&pts, &index, weight, FixedPlane, degree).unwrap();
    assert!(surface.with_source(&other).is_err());
}

/// `project_many` keeps what it is asked for, with the bits of `project_all`, and its
/// progress callback hears every query by the end, with counts that only grow per thread
/// and never pass the total.
#[test]
fn project_many_keeps_what_is_asked_and_reports_progress() {
    use std::sync::Mutex;
    let (pts, weight) = setup::<f64>();
    let index = KdTreeIndex::new(&pts);
    let degree = Degree::new(2).unwrap();
    // More queries than one progress step per worker, off the points so the batch sorts them.
    let queries: Vec<_> = pts
        .iter()
        .chain(&pts)
        .chain(&pts)
        .map(|p| p * 1.002)
        .collect();
    let surface = MlsSurface::new(&pts, &index, weight, PcaPlane, degree).unwrap();
    let full = surface.project_all(&queries, None).unwrap();
    let heard = Mutex::new(Vec::new());
    let report = |done: usize| heard.lock().unwrap().push(done);
    let kept = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| {
            surface
                .project_many(&queries, None, Some(&report), |m| {
                    (m.point(), m.curvature().mean, m.diagnostics().neighbours)
                })
                .unwrap()
        });
    for (f, k) in full.iter().zip(&kept) {
        let (f, k) = (f.as_ref().unwrap(), k.as_ref().unwrap());
        assert_eq!((f.point, f.curvature.mean, f.diagnostics.neighbours), *k);
    }
    let heard = heard.into_inner().unwrap();
    assert_eq!(heard.last(), Some(&queries.len()));
    assert!(heard.iter().all(|&d| d <= queries.len()));
    // 12,000 queries: two full steps of 4096 at least, then the total.
    assert!(heard.len() >= 3, "{heard:?}");
}
