//! The MLS projection with its default parameters on real scanner data: the raw Cyberware
//! range scans of the Stanford bunny, alone and merged by `bun.conf` (362,272 overlapping,
//! slightly misregistered points), and the zippered reconstruction `bun_zipper.ply`.
//!
//! The defaults are those of `pss project`: the Gaussian weight (Eq. 2.4) whose neglect
//! radius is [`default_radius`] (3.6 mean spacings), the thesis solver, degree 2. Each
//! surface is built over every point of its file and projected at every `stride`-th point
//! (a deterministic subsample, so that the file runs in well under a minute on two busy
//! cores in release). Every failure must be an [`MlsError`] (a successful projection is
//! never NaN), and the table of failures by kind is printed.
//!
//! At least 99.5% of the projections must succeed with the defaults on single scans, on
//! the zippered bunny and on the merged scans. The merged scans are thicker than one scan:
//! where two scans overlap with a registration error, the points of each lie up to several
//! tenths of a millimetre off the surface that averages them, which is more than the thesis's
//! bracket ±h/2 (h = 0.63 mm by default there, from the mean spacing, which the overlap
//! halves). With the bracket alone 1.8% of them had no minimum (`NoMinimum`); the solver
//! extends its search to ±h where ±h/2 holds none, and the defaults project 99.98% of the
//! merged points (measured), a neglect radius of [`MERGED_RADIUS_FACTOR`] × the default
//! 100%; both are asserted at ≥ 99.5%.
//!
//! The data live in `../shared/data/bunny/` beside the project; each test is skipped, with
//! a printed reason, where they are absent. Run with `--release -- --nocapture` to see the
//! tables.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, Vector3};
use pss_mls::{Degree, Gaussian, MlsError, MlsSurface, ThesisSolver, Weight, default_radius};

/// The smallest share of successful projections required.
const MIN_SUCCESS: f64 = 0.995;

/// A wider neglect radius, in units of the default, at which the merged scans are checked
/// too.
const MERGED_RADIUS_FACTOR: f64 = 2.5;

fn shared_data(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    p.is_file().then_some(p)
}

/// The variant's name, for the table.
fn kind(e: &MlsError) -> &'static str {
    match e {
        MlsError::NonFinite { .. } => "NonFinite",
        MlsError::TooFewNeighbours { .. } => "TooFewNeighbours",
        MlsError::DegenerateCovariance { .. } => "DegenerateCovariance",
        MlsError::NoMinimum { .. } => "NoMinimum",
        MlsError::OutOfReach { .. } => "OutOfReach",
        MlsError::IllConditioned { .. } => "IllConditioned",
        MlsError::InvalidParameter { .. } => "InvalidParameter",
    }
}

fn finite(p: &Point3<f64>, n: &Vector3<f64>) -> bool {
    p.iter().chain(n.iter()).all(|c| c.is_finite())
}

/// Reads a file under the shared data folder: its points and a line saying so, or `None`
/// (saying why) if absent.
fn read(rel: &str) -> Option<(Vec<Point3<f64>>, String)> {
    let Some(path) = shared_data(rel) else {
        println!("skipped: ../shared/data/{rel} is absent");
        return None;
    };
    let start = Instant::now();
    let points = pss_io::read::<f64>(&path)
        .unwrap()
        .model
        .points
        .positions()
        .to_vec();
    let header = format!(
        "\n{rel}: {} points, read in {:.1} s",
        points.len(),
        start.elapsed().as_secs_f64()
    );
    Some((points, header))
}

/// Projects every `stride`-th point onto the MLS surface of all `points` with the Gaussian
/// of neglect radius `factor` × [`default_radius`], and returns the share that succeeded
/// and the report (printed whole by the caller, as the tests run in parallel).
fn project(
    points: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    stride: usize,
    factor: f64,
) -> (f64, String) {
    use std::fmt::Write;
    let radius = factor * default_radius(points, index).unwrap();
    let weight = Gaussian::from_radius(radius).unwrap();
    let h = weight.h();
    let surface = MlsSurface::new(
        points,
        index,
        weight,
        ThesisSolver::default(),
        Degree::new(2).unwrap(),
    )
    .unwrap();
    let queries: Vec<Point3<f64>> = points.iter().step_by(stride).copied().collect();
    let t0 = Instant::now();
    let results = surface.project_all(&queries, None).unwrap();
    let seconds = t0.elapsed().as_secs_f64();
    let mut failures: BTreeMap<&str, (usize, Option<MlsError>)> = BTreeMap::new();
    let mut moved = 0.0;
    let mut ok = 0usize;
    for (q, r) in queries.iter().zip(&results) {
        match r {
            Ok(p) => {
                assert!(
                    finite(&p.point, &p.normal),
                    "NaN in a successful projection"
                );
                assert!((p.normal.norm() - 1.0).abs() < 1e-9);
                moved += (p.point - q).norm();
                ok += 1;
            }
            Err(e) => {
                let entry = failures.entry(kind(e)).or_insert((0, None));
                entry.0 += 1;
                entry.1.get_or_insert_with(|| e.clone());
            }
        }
    }
    let n = queries.len();
    let rate = ok as f64 / n as f64;
    let mut out = String::new();
    writeln!(
        out,
        "  radius {factor} × default = {radius:.6} (h = {h:.6}): {n} projected (every {stride}) in {seconds:.1} s"
    )
    .unwrap();
    writeln!(
        out,
        "  succeeded {ok} of {n} ({:.3}%), mean displacement {:.3e}",
        100.0 * rate,
        moved / ok.max(1) as f64
    )
    .unwrap();
    if !failures.is_empty() {
        writeln!(out, "  {:<22} | {:>7} | first", "failure", "count").unwrap();
    }
    for (name, (count, first)) in &failures {
        let first = first.as_ref().map(|e| e.to_string()).unwrap_or_default();
        writeln!(out, "  {name:<22} | {count:>7} | {first}").unwrap();
    }
    (rate, out)
}

/// Projects every `stride`-th point of the file `rel` with the defaults and checks the
/// success rate.
fn check_file(rel: &str, stride: usize) {
    let Some((points, header)) = read(rel) else {
        return;
    };
    let index = KdTreeIndex::new(&points);
    let (rate, report) = project(&points, &index, stride, 1.0);
    println!("{header}\n{report}");
    assert!(
        rate >= MIN_SUCCESS,
        "{rel}: only {:.3}% of projections succeeded",
        100.0 * rate
    );
}

#[test]
fn merged_range_scans() {
    let Some((points, header)) = read("bunny/scans/bun.conf") else {
        return;
    };
    let index = KdTreeIndex::new(&points);
    let (default, first) = project(&points, &index, 8, 1.0);
    let (wider, second) = project(&points, &index, 32, MERGED_RADIUS_FACTOR);
    println!("{header}\n{first}{second}");
    assert!(default >= MIN_SUCCESS, "{:.3}%", 100.0 * default);
    assert!(wider >= MIN_SUCCESS, "{:.3}%", 100.0 * wider);
}

#[test]
fn single_range_scans() {
    for scan in ["bun000", "bun045", "top2"] {
        check_file(&format!("bunny/scans/{scan}.ply"), 2);
    }
}

#[test]
fn zippered_bunny() {
    check_file("bunny/bun_zipper.ply", 1);
}
