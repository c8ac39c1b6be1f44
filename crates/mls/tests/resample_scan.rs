//! Up-sampling (thesis section 2.4.2) on real scans with holes in their sampling: the
//! zippered bunny at its second resolution (8,171 points, open at the base) and a
//! deterministic subset of the single range scan `bun000.ply` (occlusion holes). Up-sampling
//! there once ran without end: the projection of a circle's centre landed off the circle,
//! outside the picked point's neighbours, so the same centre was inserted again and again.
//!
//! Each test asserts that the up-sampling terminates within its documented bound (inserted
//! points at least half the bound from every other point, no cap reached), and that every point whose largest empty circle is still above
//! the bound is one the result reports in [`Upsampled::unfilled`].
//!
//! The data live in `../shared/data/bunny/` beside the project; each test is skipped, with
//! a printed reason, where they are absent. Run with `--release -- --nocapture` to see the
//! figures.

use std::path::PathBuf;
use std::time::Instant;

use pss_core::prelude::*;
use pss_mls::resample::*;
use pss_mls::*;

mod common;
use common::largest_circles;

fn read(rel: &str, stride: usize) -> Option<Vec<Point3<f64>>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    if !path.is_file() {
        common::skip_absent(&path);
        return None;
    }
    let model = pss_io::read::<f64>(&path)
        .expect("a readable PLY file")
        .model;
    Some(
        model
            .points
            .positions()
            .iter()
            .step_by(stride)
            .copied()
            .collect(),
    )
}

/// Up-samples `points` to `bound` with the PCA plane (the CLI's default) and checks the
/// termination bound and the reported exceptions.
fn check(name: &str, points: &[Point3<f64>], bound: f64) {
    let index = KdTreeIndex::new(points);
    let weight = Gaussian::from_radius(default_radius(points, &index).unwrap()).unwrap();
    let mls = Mls::new(weight, PcaPlane, Degree::new(2).unwrap());
    let start = Instant::now();
    let r = upsample(points, &mls, &UpsampleOptions::new(bound)).unwrap();
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "{name}: {} → {} points in {seconds:.2} s, {} steps, {} centres refused, {} unfilled \
         (largest {:?}), {} unprojected",
        points.len(),
        r.points.len(),
        r.steps,
        r.failed,
        r.unfilled.len(),
        r.largest_unfilled(),
        r.unprojected
    );
    assert!(!r.capped);
    assert!(r.inserted > points.len() / 2, "{} inserted", r.inserted);
    assert!(r.unfilled.len() <= r.failed);
    assert!(
        r.unfilled.windows(2).all(|w| w[0].radius >= w[1].radius),
        "unfilled circles are listed largest first"
    );

    // Inserted points stay half the bound from every other point.
    let all = KdTreeIndex::new(&r.points);
    let mut found = Vec::new();
    for (i, p) in r.points.iter().enumerate().skip(points.len()) {
        all.knn(p, 2, &mut found);
        let other = found.iter().find(|nb| nb.index != i).unwrap();
        assert!(
            other.dist2.sqrt() >= 0.5 * bound * (1.0 - 1e-9),
            "point {i} is {} from point {}",
            other.dist2.sqrt(),
            other.index
        );
    }

    // Every circle above the bound belongs to a reported point.
    let surface = mls.surface(points, &index).unwrap();
    let mut above = 0;
    for (i, radius) in largest_circles(&r.points, &surface).into_iter().enumerate() {
        if let Some(radius) = radius
            && radius > bound * 1.02
        {
            above += 1;
            assert!(
                r.unfilled.iter().any(|u| u.point == i),
                "point {i}: circle {radius} > {bound}, not reported"
            );
        }
    }
    println!("{name}: {above} circles above the bound, all reported");
}

/// The case of the report: `pss upsample bun_zipper_res2.ply --spacing 0.001`.
#[test]
fn zippered_bunny_res2_terminates() {
    let Some(points) = read("bunny/bun_zipper_res2.ply", 1) else {
        return;
    };
    check("bun_zipper_res2", &points, 0.001);
}

/// Every 8th point of one range scan, up-sampled to about its full density.
#[test]
fn single_range_scan_subset_terminates() {
    let Some(points) = read("bunny/scans/bun000.ply", 8) else {
        return;
    };
    check("bun000 / 8", &points, 0.0008);
}
