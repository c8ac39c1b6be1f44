//! Properties of the MLS projection: idempotence, rigid-motion and point-order invariance,
//! reproduction of planes, polynomials and spheres, f32 against f64, thread-count
//! independence, and error values instead of NaN.

mod common;

use common::{cast, f64_of, sphere};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use proptest::prelude::*;
use pss_core::prelude::{BruteForce, KdTreeIndex};
use pss_core::{Point3, Real, SpatialIndex, Vector3};
use pss_mls::{
    CompactCubic, Degree, Epsilon, FixedPlane, Gaussian, Interpolating, MlsError, MlsSurface,
    PcaPlane, Projection, ReferenceDomain, ThesisSolver, Weight, default_radius,
};

/// The unit sphere sampled by 3000 points (spacing ≈ 0.065) and the default radius.
fn sphere_setup() -> (Vec<Point3<f64>>, f64) {
    let pts = sphere(3000, 1.0);
    let index = KdTreeIndex::new(&pts);
    let r = default_radius(&pts, &index).unwrap();
    (pts, r)
}

/// A point at direction (θ, φ) and distance `rho` from the origin.
fn polar(theta: f64, phi: f64, rho: f64) -> Point3<f64> {
    Point3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    ) * rho
}

fn project_one<S: Real, I: SpatialIndex<S>, W: Weight<S>, D: ReferenceDomain<S>>(
    s: &MlsSurface<'_, S, I, W, D>,
    r: &Point3<S>,
) -> Point3<f64> {
    f64_of(&s.project(r).unwrap().point)
}

/// Where a neighbour sits at the Gaussian's neglect radius (2.63 h, where θ ≈ 1e-3 is cut
/// to zero), E of Eq. 2.2 jumps and may have no stationary point: at this point of the sphere
/// (found by the property test below) the literal scheme alternates t between −4.7475e-3 and
/// −4.7439e-3, and the exact projection's passes straddle the same jump. Both stop early and
/// say so (`converged: false`) rather than return a plane they call converged.
#[test]
fn a_jump_of_e_is_reported_as_unconverged() {
    let (pts, radius) = sphere_setup();
    let index = KdTreeIndex::new(&pts);
    let r = polar(0.5585330370299995, 0.25146126999362334, 1.0);
    let project = |solver| {
        let gauss = Gaussian::from_radius(radius).unwrap();
        let s = MlsSurface::new(&pts, &index, gauss, solver, Degree::new(2).unwrap()).unwrap();
        s.project(&r).unwrap().diagnostics
    };
    for solver in [ThesisSolver::literal(), ThesisSolver::default()] {
        let d = project(solver);
        assert!(!d.converged && d.iterations < 50, "{d:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        // 24 by default, for a quick local run; CI sets PROPTEST_CASES=256.
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(24),
        ..ProptestConfig::default()
    })]

    /// P(T r) = T P(r) for a rigid motion T of cloud and query: the operator uses only
    /// distances and the frame rule, whose choice cannot change the point. Rounding of the
    /// moved coordinates (1e-16 relative) is amplified by the solver at most to its tolerance
    /// 1.5e-10·h; 1e-8·h is the bound.
    #[test]
    fn rigid_motion_invariance(ax in -1.0f64..1.0, ay in -1.0f64..1.0, az in -1.0f64..1.0, angle in 0.0f64..3.1, tx in -5.0f64..5.0, theta in 0.1f64..3.0, phi in 0.0f64..6.2) {
        let (pts, radius) = sphere_setup();
        let axis = Vector3::new(ax, ay, az + 1e-3);
        let iso = Isometry3::from_parts(Translation3::new(tx, -2.0 * tx, 0.5), UnitQuaternion::from_scaled_axis(axis.normalize() * angle));
        let moved: Vec<_> = pts.iter().map(|p| iso * p).collect();
        let r = polar(theta, phi, 1.0 + 0.2 * radius / 2.63);
        for domain in 0..3 {
            let (a, b) = match domain {
                0 => both(&pts, &moved, radius, ThesisSolver::default(), &r, &iso),
                1 => both(&pts, &moved, radius, FixedPlane, &r, &iso),
                _ => both(&pts, &moved, radius, PcaPlane, &r, &iso),
            };
            prop_assert!((iso * a - b).norm() < 1e-8 * radius, "domain {domain}: {:e}", (iso * a - b).norm());
        }
    }

    /// The order of the points does not change the surface: a permuted cloud gives the same
    /// projection up to the summation order of ties (1e-16 relative), amplified at most to
    /// the solver tolerance.
    #[test]
    fn point_order_invariance(seed in 0u64..1000, theta in 0.1f64..3.0, phi in 0.0f64..6.2) {
        let (pts, radius) = sphere_setup();
        let mut perm: Vec<usize> = (0..pts.len()).collect();
        let mut g = common::rng(seed);
        for i in (1..perm.len()).rev() {
            let j = rand::RngExt::random_range(&mut g, 0..=i);
            perm.swap(i, j);
        }
        let shuffled: Vec<_> = perm.iter().map(|&i| pts[i]).collect();
        let r = polar(theta, phi, 0.99);
        let ia = KdTreeIndex::new(&pts);
        let ib = BruteForce::new(&shuffled);
        let w = Gaussian::from_radius(radius).unwrap();
        let sa = MlsSurface::new(&pts, &ia, w, ThesisSolver::default(), Degree::new(3).unwrap()).unwrap();
        let sb = MlsSurface::new(&shuffled, &ib, w, ThesisSolver::default(), Degree::new(3).unwrap()).unwrap();
        let e = (project_one(&sa, &r) - project_one(&sb, &r)).norm();
        prop_assert!(e < 1e-8 * w.h(), "{e:e}");
    }

    /// Every domain reproduces a plane, at every degree, from off-plane points within h/2:
    /// the data are exact, so only rounding remains (1e-12·h is ~1e4 ulps of the
    /// coordinates). The fixed plane through an off-plane r has a tilted covariance normal,
    /// which a degree-0 fit cannot absorb, so it gets the plane's normal as a hint there.
    #[test]
    fn planes_are_reproduced(nx in -1.0f64..1.0, ny in -1.0f64..1.0, c in -3.0f64..3.0, off in -0.45f64..0.45, px in -0.5f64..0.5, py in -0.5f64..0.5) {
        let n = Vector3::new(nx, ny, 1.0).normalize();
        let (u, v) = pss_mls::frame::tangents(&n);
        let mut pts = Vec::new();
        for i in -20i32..=20 {
            for j in -20i32..=20 {
                let jitter = 0.02 * ((i * 7 + j * 13) % 5) as f64;
                pts.push(Point3::from(n * c + u * (i as f64 * 0.1 + jitter) + v * (j as f64 * 0.1 - jitter)));
            }
        }
        let index = KdTreeIndex::new(&pts);
        let radius = default_radius(&pts, &index).unwrap();
        let w = Gaussian::from_radius(radius).unwrap();
        let h = w.h();
        let r = Point3::from(n * (c + off * h) + u * px + v * py);
        for m in 0..=4 {
            let degree = Degree::new(m).unwrap();
            let t = MlsSurface::new(&pts, &index, w, ThesisSolver::default(), degree).unwrap().project(&r).unwrap();
            let p = MlsSurface::new(&pts, &index, w, PcaPlane, degree).unwrap().project(&r).unwrap();
            let f = MlsSurface::new(&pts, &index, w, FixedPlane, degree).unwrap();
            let f = if m == 0 { f.project_with_normal(&r, &n) } else { f.project(&r) }.unwrap();
            for (name, q) in [("thesis", &t), ("pca", &p), ("fixed", &f)] {
                let dist = (n.dot(&q.point.coords) - c).abs();
                prop_assert!(dist < 1e-12 * h.max(1.0) * 10.0, "{name} degree {m}: {dist:e}");
                prop_assert!(q.normal.dot(&n).abs() > 1.0 - 1e-12, "{name} degree {m} normal");
                prop_assert!(q.curvature.k1.abs() < 1e-8 && q.curvature.k2.abs() < 1e-8);
            }
            // The thesis solver's q is the foot of r on the plane.
            prop_assert!((t.point - (r - n * (off * h))).norm() < 1e-9 * h, "thesis foot");
        }
    }

    /// A degree-m height field z = f(x, y) is reproduced by any degree ≥ m over the frame of
    /// its own axis (the fixed plane with normal z): P(x, y, z) = (x, y, f(x, y)) to rounding
    /// of the normal equations (condition ≤ 1e6, so ≤ 1e-10 relative; 1e-9 asserted).
    #[test]
    fn polynomial_height_fields_are_reproduced(m in 0usize..=4, coef in proptest::collection::vec(-0.5f64..0.5, 15), x0 in -0.3f64..0.3, y0 in -0.3f64..0.3, off in -0.2f64..0.2) {
        let f = |x: f64, y: f64| {
            let mut mono = [0.0; 15];
            pss_mls::basis::monomials(Degree::new(m).unwrap(), x, y, &mut mono);
            mono.iter().zip(&coef).take(Degree::new(m).unwrap().coefficients()).map(|(a, b)| a * b).sum::<f64>()
        };
        let mut pts = Vec::new();
        for i in -25i32..=25 {
            for j in -25i32..=25 {
                let (x, y) = (i as f64 * 0.04 + 0.003 * (j % 3) as f64, j as f64 * 0.04);
                pts.push(Point3::new(x, y, f(x, y)));
            }
        }
        let index = KdTreeIndex::new(&pts);
        let w = CompactCubic::new(0.25).unwrap();
        let r = Point3::new(x0, y0, f(x0, y0) + off);
        for d in m..=4 {
            let s = MlsSurface::new(&pts, &index, w, FixedPlane, Degree::new(d).unwrap()).unwrap();
            let p = s.project_with_normal(&r, &Vector3::z()).unwrap();
            let want = Point3::new(x0, y0, f(x0, y0));
            let scale = 1.0 + want.coords.norm();
            prop_assert!((p.point - want).norm() < 1e-9 * scale, "m {m} d {d}: {:e}", (p.point - want).norm());
        }
    }
}

/// Projects `r` on the original cloud and `iso * r` on the moved one, with outward normals
/// as hints so the orientation is the same.
fn both<D: ReferenceDomain<f64> + Copy>(
    pts: &[Point3<f64>],
    moved: &[Point3<f64>],
    radius: f64,
    domain: D,
    r: &Point3<f64>,
    iso: &Isometry3<f64>,
) -> (Point3<f64>, Point3<f64>) {
    let w = Gaussian::from_radius(radius).unwrap();
    let ia = KdTreeIndex::new(pts);
    let ib = KdTreeIndex::new(moved);
    let deg = Degree::new(2).unwrap();
    let sa = MlsSurface::new(pts, &ia, w, domain, deg).unwrap();
    let sb = MlsSurface::new(moved, &ib, w, domain, deg).unwrap();
    let n = r.coords.normalize();
    let a = sa.project_with_normal(r, &n).unwrap();
    let b = sb.project_with_normal(&(iso * r), &(iso * n)).unwrap();
    // Normals and curvature move with the cloud too.
    assert!(((iso * a.normal) - b.normal).norm() < 1e-7);
    assert!((a.curvature.mean - b.curvature.mean).abs() < 1e-6);
    (a.point, b.point)
}

/// Mean |‖P(r)‖ − 1| over off-surface queries of the unit sphere, for a degree, radius and
/// precision.
fn sphere_error<S: Real>(pts: &[Point3<f64>], radius: f64, degree: usize) -> f64 {
    let p: Vec<Point3<S>> = cast(pts);
    let index = KdTreeIndex::new(&p);
    let w = CompactCubic::new(S::of_f64(radius)).unwrap();
    let s = MlsSurface::new(
        &p,
        &index,
        w,
        ThesisSolver::default(),
        Degree::new(degree).unwrap(),
    )
    .unwrap();
    let queries: Vec<Point3<S>> = cast(
        &pts.iter()
            .step_by(97)
            .map(|q| q * (1.0 + 0.1 * radius))
            .collect::<Vec<_>>(),
    );
    let res = s.project_all(&queries, None).unwrap();
    let n = res.len() as f64;
    res.into_iter()
        .map(|p| (f64_of(&p.unwrap().point).coords.norm() - 1.0).abs())
        .sum::<f64>()
        / n
}

/// A sphere is reproduced to the order of the polynomial: the height of a sphere over its
/// tangent plane is ρ²/2R + ρ⁴/8R³ + …, so degree 2 and 3 leave O(h⁴/R³) and degree 4
/// O(h⁶/R⁵). Printed against h; asserted: degree 2 error below h⁴/R³ (the ρ⁴/8 term over
/// the weighted neighbourhood), shrinking at least 8× when h halves (16× ideal), and degree
/// 4 at least 10× better than degree 2.
#[test]
fn sphere_is_reproduced_to_the_order_of_the_polynomial() {
    let pts = sphere(40000, 1.0);
    println!("support h | degree 2   | degree 4   (mean |‖P(r)‖ − 1|, unit sphere, 40000 points)");
    let mut prev = f64::INFINITY;
    for h in [0.4, 0.2, 0.1] {
        let e2 = sphere_error::<f64>(&pts, h, 2);
        let e4 = sphere_error::<f64>(&pts, h, 4);
        println!("{h:>9} | {e2:>10.3e} | {e4:>10.3e}");
        assert!(e2 < h.powi(4), "degree 2 at h {h}: {e2:e}");
        assert!(e4 * 10.0 < e2, "degree 4 at h {h}: {e4:e} vs {e2:e}");
        assert!(
            e2 * 8.0 < prev,
            "degree 2 order at h {h}: {e2:e} after {prev:e}"
        );
        prev = e2;
    }
}

/// f32 and f64 clouds give the same projections to f32 precision: all work is in f64 and
/// only the input (rounded by 6e-8 relative) and the weights (evaluated in f32, 1e-7
/// relative) differ; the f32 solver tolerance is 3.5e-6·h but the point is far less
/// sensitive to it. Measured 7e-8 on the unit sphere (h ≈ 0.09); asserted 5e-7.
#[test]
fn f32_agrees_with_f64() {
    let pts = sphere(3000, 1.0);
    let queries: Vec<Point3<f64>> = pts.iter().step_by(50).map(|p| p * 1.01).collect();
    let run = |domain: usize| -> f64 {
        let worst = |a: Vec<Point3<f64>>, b: Vec<Point3<f64>>| {
            a.iter()
                .zip(&b)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max)
        };
        macro_rules! go {
            ($s:ty, $d:expr) => {{
                let p: Vec<Point3<$s>> = cast(&pts);
                let q: Vec<Point3<$s>> = cast(&queries);
                let index = KdTreeIndex::new(&p);
                let w = Gaussian::from_radius(default_radius(&p, &index).unwrap()).unwrap();
                let s = MlsSurface::new(&p, &index, w, $d, Degree::new(3).unwrap()).unwrap();
                s.project_all(&q, None)
                    .unwrap()
                    .into_iter()
                    .map(|r| f64_of(&r.unwrap().point))
                    .collect::<Vec<_>>()
            }};
        }
        match domain {
            0 => worst(
                go!(f32, ThesisSolver::default()),
                go!(f64, ThesisSolver::default()),
            ),
            1 => worst(go!(f32, FixedPlane), go!(f64, FixedPlane)),
            _ => worst(go!(f32, PcaPlane), go!(f64, PcaPlane)),
        }
    };
    for d in 0..3 {
        let e = run(d);
        println!("domain {d}: max |P32 − P64| = {e:.2e}");
        assert!(e < 5e-7, "domain {d}: {e:e}");
    }
}

/// Batch projection gives the same bits on 1 thread as on 4.
#[test]
fn one_thread_and_many_give_the_same_bits() {
    let pts = common::add_noise(&sphere(4000, 1.0), 0.005, 7);
    let index = KdTreeIndex::new(&pts);
    let w = Gaussian::from_radius(default_radius(&pts, &index).unwrap()).unwrap();
    let s = MlsSurface::new(
        &pts,
        &index,
        w,
        ThesisSolver::default(),
        Degree::new(2).unwrap(),
    )
    .unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| s.project_all(&pts, None).unwrap())
    };
    let one = run(1);
    let four = run(4);
    assert_eq!(one.len(), four.len());
    for (a, b) in one.iter().zip(&four) {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        assert_eq!(
            a.point.coords.map(f64::to_bits),
            b.point.coords.map(f64::to_bits)
        );
        assert_eq!(a.normal.map(f64::to_bits), b.normal.map(f64::to_bits));
        assert_eq!(a.diagnostics, b.diagnostics);
    }
}

/// For the direct domains one point's projection sums its neighbours in the index's order
/// and the batch in its grid's: the two agree to rounding. Bound: 1e-14·h in position and
/// 1e-12 in the normal (the sums of about 50 and of over 4096 terms, the wide radius,
/// differ by a few ulps; the eigenvector and the fit amplify that by their conditioning,
/// small here).
#[test]
fn one_point_agrees_with_the_batch_for_the_direct_domains() {
    let pts: Vec<Point3<f64>> = (0..6400)
        .map(|i| {
            let (x, y) = ((i % 80) as f64 * 0.01, (i / 80) as f64 * 0.01);
            Point3::new(x, y, 0.1 * (3.0 * x).sin() * (2.0 * y).cos())
        })
        .collect();
    let index = KdTreeIndex::new(&pts);
    let queries: Vec<Point3<f64>> = pts.iter().step_by(97).copied().collect();
    for radius in [default_radius(&pts, &index).unwrap(), 0.5] {
        let w = Gaussian::from_radius(radius).unwrap();
        let h = w.h();
        type Results = Vec<Result<Projection<f64>, MlsError>>;
        let check = |domain: &str, one: Results, batch: Results| {
            for (k, (a, b)) in one.iter().zip(&batch).enumerate() {
                let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
                let (dp, dn) = ((a.point - b.point).norm(), (a.normal - b.normal).norm());
                assert!(
                    dp <= 1e-14 * h && dn <= 1e-12,
                    "{domain}, radius {radius}, query {k}: {dp:e}, {dn:e}"
                );
            }
        };
        let degree = Degree::new(2).unwrap();
        let s = MlsSurface::new(&pts, &index, w, FixedPlane, degree).unwrap();
        let one = queries.iter().map(|q| s.project(q)).collect();
        check("fixed", one, s.project_all(&queries, None).unwrap());
        let s = MlsSurface::new(&pts, &index, w, PcaPlane, degree).unwrap();
        let one = queries.iter().map(|q| s.project(q)).collect();
        check("pca", one, s.project_all(&queries, None).unwrap());
    }
}

/// Neighbourhoods that define no surface give error values that say where, never NaN.
#[test]
fn failures_are_errors_not_nan() {
    let (pts, radius) = sphere_setup();
    let index = KdTreeIndex::new(&pts);
    let w = Gaussian::from_radius(radius).unwrap();
    let h = w.h();
    let thesis = MlsSurface::new(
        &pts,
        &index,
        w,
        ThesisSolver::default(),
        Degree::new(2).unwrap(),
    )
    .unwrap();
    // Far from the surface (1.5 h, beyond the thesis's bracket ±h/2 and its extension ±h):
    // with the true normal given, E decreases over the whole bracket, so there is no
    // minimum in it.
    let far = Point3::new(0.0, 0.0, 1.0 + 1.5 * h);
    let e = thesis.project_with_normal(&far, &Vector3::z()).unwrap_err();
    assert!(matches!(e, MlsError::NoMinimum { .. }), "{e}");
    // Without it, the solver may settle on some plane, but not one that moves r that far.
    match thesis.project(&far) {
        Ok(p) => assert!((p.point - far).norm() <= 1.2 * h, "{:?}", p.point),
        Err(e) => assert!(
            matches!(e, MlsError::OutOfReach { .. } | MlsError::NoMinimum { .. }),
            "{e}"
        ),
    }
    // Between the brackets (0.8 h): the extended bracket finds the surface.
    let near = Point3::new(0.0, 0.0, 1.0 + 0.8 * h);
    let p = thesis.project_with_normal(&near, &Vector3::z()).unwrap();
    assert!((p.point.coords.norm() - 1.0).abs() < 1e-3, "{:?}", p.point);
    // Far from every point: too few neighbours.
    let e = thesis.project(&Point3::new(5.0, 0.0, 0.0)).unwrap_err();
    assert!(
        matches!(e, MlsError::TooFewNeighbours { found: 0, .. }),
        "{e}"
    );
    // Not finite.
    let e = thesis
        .project(&Point3::new(f64::NAN, 0.0, 0.0))
        .unwrap_err();
    assert!(matches!(e, MlsError::NonFinite { .. }), "{e}");
    let e = thesis
        .project_with_normal(&Point3::new(0.0, 0.0, 1.0), &Vector3::zeros())
        .unwrap_err();
    assert!(
        matches!(e, MlsError::NonFinite { what: "normal", .. }),
        "{e}"
    );
    // Points on a line: degenerate covariance, for every domain.
    let line: Vec<_> = (0..50)
        .map(|i| Point3::new(i as f64 * 0.01, 0.0, 0.0))
        .collect();
    let li = KdTreeIndex::new(&line);
    let lw = CompactCubic::new(0.1).unwrap();
    let r = Point3::new(0.25, 0.0, 0.0);
    let deg = Degree::new(1).unwrap();
    for e in [
        MlsSurface::new(&line, &li, lw, ThesisSolver::default(), deg)
            .unwrap()
            .project(&r)
            .unwrap_err(),
        MlsSurface::new(&line, &li, lw, FixedPlane, deg)
            .unwrap()
            .project(&r)
            .unwrap_err(),
        MlsSurface::new(&line, &li, lw, PcaPlane, deg)
            .unwrap()
            .project(&r)
            .unwrap_err(),
    ] {
        assert!(matches!(e, MlsError::DegenerateCovariance { .. }), "{e}");
    }
    // With a given normal the plane exists, but the fit is ill-conditioned along the line.
    let e = MlsSurface::new(&line, &li, lw, FixedPlane, deg)
        .unwrap()
        .project_with_normal(&r, &Vector3::z())
        .unwrap_err();
    assert!(matches!(e, MlsError::IllConditioned { .. }), "{e}");
    // Batch errors carry the query's index.
    let res = thesis
        .project_all(
            &[Point3::new(0.0, 0.0, 1.0), Point3::new(9.0, 9.0, 9.0)],
            None,
        )
        .unwrap();
    assert!(res[0].is_ok());
    let msg = res[1].as_ref().unwrap_err().to_string();
    assert!(msg.contains("point 1 (9, 9, 9)"), "{msg}");
    // Bad construction.
    assert!(MlsSurface::new(&pts[..10], &index, w, FixedPlane, deg).is_err());
    assert!(
        thesis
            .project_all(&pts[..2], Some(&[Vector3::z()]))
            .is_err()
    );
}

/// The number of cases of the counted property test below: `PROPTEST_CASES` (CI sets 256),
/// else 24.
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(24)
}

/// P(P(r)) = P(r) for the thesis solver with each weight, every case on **both** solvers
/// (the default runs on every case, not half of them), and the cases where a solver does
/// not converge or leaves the reach **counted and bounded**, not skipped.
///
/// With the normal turned about q (`NormalStep::AtQ`, the default) the plane found for r is
/// a fixed point for P(r) too, so only the solver tolerance (1.5e-10·h, of which the point
/// sees far less) and f64 sums remain: asserted 1e-11·h. The thesis's literal plane search
/// (`NormalStep::OnPlane`, `ThesisSolver::literal()`) is not an exact projection (see its
/// docs): asserted 1e-5·h where it converges. An error of the default solver is a failure;
/// either may report `converged: false` where E jumps at the neglect radius (see the test
/// above), and the literal one `OutOfReach` (formerly seen with the compact cubic weight at
/// offsets of 0.2–0.3·h). Measured at 4,096 cases (release build): the default solver 1
/// unconverged, worst idempotence 1.65e-13·h; the literal one 0 unconverged, 0 out of
/// reach, worst 2.02e-6·h; in two runs at 256 cases (CI; proptest draws new cases each
/// run) 0 and 1 unconverged for the default solver, none for the literal one. Each count
/// is bounded at 2% of the cases plus two (7 of 256; at 1 in 256 measured, more than 7
/// has odds of about 1e-5).
#[test]
fn thesis_projection_is_idempotent_counting_failures() {
    use proptest::test_runner::{Config, TestRunner};
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let (pts, radius) = sphere_setup();
    let index = KdTreeIndex::new(&pts);
    let n = cases();
    let mut runner = TestRunner::new(Config {
        cases: n,
        failure_persistence: None,
        ..Config::default()
    });
    let (default_unconverged, literal_unconverged, literal_out) = (
        AtomicUsize::new(0),
        AtomicUsize::new(0),
        AtomicUsize::new(0),
    );
    let (worst_default, worst_literal) =
        (std::sync::Mutex::new(0.0f64), std::sync::Mutex::new(0.0f64));
    runner
        .run(
            &(0.1f64..3.0, 0.0f64..6.2, -0.3f64..0.3, 0usize..3),
            |(theta, phi, off, w)| {
                let gauss = Gaussian::from_radius(radius).unwrap();
                let h0 = gauss.h();
                for exact in [true, false] {
                    let weight: Box<dyn Weight<f64>> = match w {
                        0 => Box::new(gauss),
                        1 => Box::new(CompactCubic::new(radius).unwrap()),
                        _ => Box::new(Interpolating::new(h0, Epsilon::Constant(0.5)).unwrap()),
                    };
                    let h = weight.h();
                    let (solver, bound) = if exact {
                        (ThesisSolver::default(), 1e-11)
                    } else {
                        (ThesisSolver::literal(), 1e-5)
                    };
                    let s = MlsSurface::new(&pts, &index, weight, solver, Degree::new(2).unwrap())
                        .unwrap();
                    let r = polar(theta, phi, 1.0 + off * h);
                    let p1 = match s.project(&r) {
                        Ok(p) => p,
                        Err(MlsError::OutOfReach { .. }) if !exact => {
                            literal_out.fetch_add(1, Relaxed);
                            continue;
                        }
                        Err(e) => panic!("exact {exact}, weight {w}: {e}"),
                    };
                    if !p1.diagnostics.converged {
                        if exact {
                            &default_unconverged
                        } else {
                            &literal_unconverged
                        }
                        .fetch_add(1, Relaxed);
                        continue;
                    }
                    let p2 = s.project(&p1.point).unwrap();
                    let err = (p2.point - p1.point).norm() / h;
                    let worst = if exact {
                        &worst_default
                    } else {
                        &worst_literal
                    };
                    let mut worst = worst.lock().unwrap();
                    *worst = worst.max(err);
                    prop_assert!(err < bound, "exact {exact}: idempotence error {err:e} h");
                }
                Ok(())
            },
        )
        .unwrap();
    let (du, lu, lo) = (
        default_unconverged.load(Relaxed),
        literal_unconverged.load(Relaxed),
        literal_out.load(Relaxed),
    );
    eprintln!(
        "{n} cases: default solver {du} unconverged, worst idempotence {:.2e} h; literal {lu} unconverged, {lo} out of reach, worst {:.2e} h",
        *worst_default.lock().unwrap(),
        *worst_literal.lock().unwrap()
    );
    let share = |f: f64, plus: usize| (f * n as f64) as usize + plus;
    assert!(
        du <= share(0.02, 2),
        "default solver: {du} of {n} unconverged"
    );
    assert!(
        lu <= share(0.02, 2),
        "literal solver: {lu} of {n} unconverged"
    );
    assert!(
        lo <= share(0.02, 2),
        "literal solver: {lo} of {n} out of reach"
    );
}
