//! Normal estimation and MST orientation (`pss_mls::normals`) on a sphere, a torus, a noisy
//! plane, randomly flipped normals, permuted and re-threaded input, both precisions, and the
//! scanned kitten with its reference normals.

mod common;

use std::path::PathBuf;

use common::{add_noise, cast, rng, sphere, torus};
use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, Real, Vector3};
use pss_mls::normals::{Orientation, estimate_normals, orient_normals};
use rand::RngExt;
use rand::seq::SliceRandom;

/// The outward normal of the torus of radii (`big`, small) about the z axis at `p`.
fn torus_normal(p: &Point3<f64>, big: f64) -> Vector3<f64> {
    let ring = Vector3::new(p.x, p.y, 0.0).normalize() * big;
    (p.coords - ring).normalize()
}

/// How many of `normals` point against `truth` (negative dot product).
fn against(normals: &[Vector3<f64>], truth: impl Fn(usize) -> Vector3<f64>) -> usize {
    normals
        .iter()
        .enumerate()
        .filter(|(i, n)| n.dot(&truth(*i)) <= 0.0)
        .count()
}

#[test]
fn sphere_normals_all_point_outwards() {
    let pts = sphere(5000, 1.0);
    let index = KdTreeIndex::new(&pts);
    let est = estimate_normals(&pts, &index, None, Orientation::default()).unwrap();
    assert_eq!(against(&est.normals, |i| pts[i].coords), 0);
    let report = est.orientation.unwrap();
    assert_eq!(report.components, 1);
    assert_eq!(est.from_nearest, 0);
    assert!(est.first_undefined.is_none());
    // The seed is the top of the sphere (the Fibonacci lattice's first point).
    assert_eq!(report.seeds, vec![0]);
    let worst = est
        .normals
        .iter()
        .zip(&pts)
        .map(|(n, p)| n.dot(&p.coords.normalize()))
        .fold(1.0, f64::min);
    println!("sphere: 5000 points, worst cos(normal, truth) = {worst:.6}");
    assert!(worst > 0.999, "{worst}");
    // Unit length.
    assert!(est.normals.iter().all(|n| (n.norm() - 1.0).abs() < 1e-12));
}

#[test]
fn torus_normals_all_point_outwards() {
    let (big, small) = (1.0, 0.35);
    let pts = torus(160, big, small);
    let index = KdTreeIndex::new(&pts);
    let est = estimate_normals(&pts, &index, None, Orientation::default()).unwrap();
    let bad = against(&est.normals, |i| torus_normal(&pts[i], big));
    println!("torus: {} points, {bad} normals inward", pts.len());
    assert_eq!(bad, 0);
    assert_eq!(est.orientation.unwrap().components, 1);
}

#[test]
fn noisy_plane_normals_agree() {
    let clean: Vec<Point3<f64>> = (0..2500)
        .map(|i| Point3::new((i % 50) as f64 * 0.02, (i / 50) as f64 * 0.02, 0.0))
        .collect();
    // σ = 0.1 spacing.
    let pts = add_noise(&clean, 0.002, 7);
    let index = KdTreeIndex::new(&pts);
    let est = estimate_normals(&pts, &index, None, Orientation::default()).unwrap();
    let min_z = est.normals.iter().map(|n| n.z).fold(1.0, f64::min);
    println!("noisy plane: smallest n_z {min_z:.4}");
    // All turned towards +z like the seed's, and close to it.
    assert!(min_z > 0.95, "{min_z}");
    // Canonical orientation also turns a near-z normal to +z: the same normals here (to
    // the rounding of the renormalisation in the orientation).
    let canon = estimate_normals(&pts, &index, None, Orientation::Canonical).unwrap();
    let worst = canon
        .normals
        .iter()
        .zip(&est.normals)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-15, "{worst}");
    assert!(canon.orientation.is_none());
}

#[test]
fn random_flips_are_repaired() {
    let pts = sphere(3000, 2.0);
    let index = KdTreeIndex::new(&pts);
    let mut g = rng(11);
    let mut flips = 0;
    let normals: Vec<Option<Vector3<f64>>> = pts
        .iter()
        .map(|p| {
            let n = p.coords.normalize();
            let flip = g.random_bool(0.5);
            flips += usize::from(flip);
            Some(if flip { -n } else { n })
        })
        .collect();
    let o = orient_normals(&pts, &index, &normals, 10).unwrap();
    assert_eq!(against(&o.normals, |i| pts[i].coords), 0);
    assert_eq!(o.report.flipped, flips);
    // Globally inward normals stay inward but for the seed's choice, which turns them out.
    let inward: Vec<_> = pts.iter().map(|p| Some(-p.coords.normalize())).collect();
    let o = orient_normals(&pts, &index, &inward, 10).unwrap();
    assert_eq!(against(&o.normals, |i| pts[i].coords), 0);
    assert_eq!(o.report.flipped, pts.len());
}

#[test]
fn point_order_does_not_matter() {
    let pts = add_noise(&sphere(3000, 1.0), 0.003, 3);
    let index = KdTreeIndex::new(&pts);
    let a = estimate_normals(&pts, &index, None, Orientation::default()).unwrap();
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.shuffle(&mut rng(5));
    let permuted: Vec<_> = order.iter().map(|&i| pts[i]).collect();
    let pindex = KdTreeIndex::new(&permuted);
    let b = estimate_normals(&permuted, &pindex, None, Orientation::default()).unwrap();
    let worst = order
        .iter()
        .enumerate()
        .map(|(j, &i)| (a.normals[i] - b.normals[j]).norm())
        .fold(0.0, f64::max);
    println!("permuted sphere: largest normal difference {worst:e}");
    assert!(worst < 1e-12, "{worst}");
}

#[test]
fn thread_count_does_not_matter() {
    let (big, small) = (1.0, 0.3);
    let pts = add_noise(&torus(120, big, small), 0.002, 9);
    let index = KdTreeIndex::new(&pts);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| estimate_normals(&pts, &index, None, Orientation::default()).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(4));
    assert_eq!(against(&one.normals, |i| torus_normal(&pts[i], big)), 0);
}

fn sphere_in<S: Real>() -> Vec<Vector3<f64>> {
    let pts: Vec<Point3<S>> = cast(&sphere(2000, 1.0));
    let index = KdTreeIndex::new(&pts);
    let est = estimate_normals(&pts, &index, None, Orientation::default()).unwrap();
    est.normals
        .iter()
        .map(|n| Vector3::new(n.x.as_f64(), n.y.as_f64(), n.z.as_f64()))
        .collect()
}

#[test]
fn f32_and_f64_agree() {
    let a = sphere_in::<f64>();
    let b = sphere_in::<f32>();
    let pts = sphere(2000, 1.0);
    assert_eq!(against(&b, |i| pts[i].coords), 0);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max);
    println!("f32 vs f64 sphere normals: largest difference {worst:e}");
    assert!(worst < 1e-5, "{worst}");
}

/// A file under the shared data folder beside the project, if present.
fn shared_data(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    p.is_file().then_some(p)
}

#[test]
fn kitten_normals_match_the_reference() {
    let Some(path) = shared_data("points/kitten.xyz") else {
        common::skip_absent(
            &PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../../shared/data/points/kitten.xyz"),
        );
        return;
    };
    let model = pss_io::read::<f64>(&path).unwrap().model;
    let pts = model.points.positions();
    let reference = model.points.normals().expect("kitten.xyz has normals");
    let index = KdTreeIndex::new(pts);
    let est = estimate_normals(pts, &index, None, Orientation::default()).unwrap();
    let agree = est
        .normals
        .iter()
        .zip(reference)
        .filter(|(n, r)| n.dot(r) > 0.0)
        .count();
    let n = pts.len();
    // Compared up to one global flip, in case the reference is inward.
    let best = agree.max(n - agree);
    let report = est.orientation.as_ref().unwrap();
    println!(
        "kitten: {n} points, radius {:.5}, {} components, {agree} of {n} agree in sign with the file's normals ({:.2}%){}",
        est.radius,
        report.components,
        100.0 * best as f64 / n as f64,
        if agree < n - agree {
            " after one global flip"
        } else {
            ""
        }
    );
    assert!(best as f64 >= 0.99 * n as f64);
    let angle = est
        .normals
        .iter()
        .zip(reference)
        .map(|(a, b)| a.dot(&b.normalize()).abs().min(1.0).acos().to_degrees())
        .sum::<f64>()
        / n as f64;
    println!("kitten: mean angle to the reference normals {angle:.2}°");
    // Measured 2.29° (the file's normals come from another estimator, over another
    // neighbourhood); a normal of the wrong plane would be tens of degrees off. Asserted at
    // about twice the measured figure.
    assert!(angle < 5.0, "mean angle {angle}° to the reference normals");
}
