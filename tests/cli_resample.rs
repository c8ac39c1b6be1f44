//! `pss downsample`, `pss upsample` and `pss distance` end to end (thesis sections 2.3,
//! 2.4.1 and 2.4.2) on a deterministic subsample of the bundled bunny (every 7th point of
//! `data/bunny.ply`, 5,136 points), and their one-line errors. Skipped, with a printed
//! reason, where the bunny is absent.

mod common;

use common::*;

use std::path::{Path, PathBuf};

use pss_core::PointCloud;
use pss_io::{Model, WriteOptions};

/// Every this many points of the bunny are used.
const STRIDE: usize = 7;

/// Every [`STRIDE`]-th point of the bunny, written as a point set in `dir`.
fn bunny_subset(dir: &Path) -> Option<PathBuf> {
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/bunny.ply");
    if !source.is_file() {
        println!("skipped: {} is absent", source.display());
        return None;
    }
    let cloud = pss_io::read::<f64>(&source).unwrap().model.points;
    let indices: Vec<usize> = (0..cloud.len()).step_by(STRIDE).collect();
    let points = cloud.select(&indices).unwrap();
    let path = dir.join("bunny_subset.ply");
    pss_io::write(&path, &Model::from_points(points), &WriteOptions::default()).unwrap();
    Some(path)
}

fn read(path: &Path) -> PointCloud<f64> {
    pss_io::read::<f64>(path).unwrap().model.points
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn downsample_upsample_distance() {
    let dir = tempfile::tempdir().unwrap();
    let Some(input) = bunny_subset(dir.path()) else {
        return;
    };
    let n = read(&input).len();
    assert_eq!(n, 35_947usize.div_ceil(STRIDE));

    // Down-sampling to a count, with the contributions as colours.
    let down = dir.path().join("down.ply");
    stdout_of(&[
        "downsample",
        s(&input),
        "-o",
        s(&down),
        "--count",
        "2000",
        "--colors",
    ]);
    let reduced = read(&down);
    assert_eq!(reduced.len(), 2000);
    assert_eq!(reduced.colors().map(<[_]>::len), Some(2000));
    // Without --colors, none.
    let plain = dir.path().join("plain.ply");
    stdout_of(&["downsample", s(&input), "-o", s(&plain), "--count", "2000"]);
    assert!(read(&plain).colors().is_none());

    // Up-sampling the reduced set back: more points, the input first.
    let up = dir.path().join("up.ply");
    stdout_of(&["upsample", s(&down), "-o", s(&up), "--spacing", "0.003"]);
    let grown = read(&up);
    assert!(grown.len() > 4000, "{} points", grown.len());
    assert_eq!(&grown.positions()[..2000], reduced.positions());

    // A surface's distance to itself is about zero.
    let json = stdout_of(&["distance", s(&input), s(&input), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let max = v["max_relative"].as_f64().unwrap();
    assert!(max < 1e-6, "{json}");
    assert!(v["samples"].as_u64().unwrap() > 0, "{json}");
    // And the reduced set is near the input.
    let json = stdout_of(&["distance", s(&input), s(&down), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let mean = v["mean_relative"].as_f64().unwrap();
    assert!(mean > 0.0 && mean < 1e-2, "{json}");

    // Down-sampling to an error bound: an independent sampling of the distance, on the
    // same (PCA) surfaces with the same radius (`pss distance` takes each set's own
    // default otherwise) and with a seed of its own, stays below it.
    let bounded = dir.path().join("bounded.ply");
    let radius = "0.01";
    stdout_of(&[
        "downsample",
        s(&input),
        "-o",
        s(&bounded),
        "--error",
        "5e-4",
        "--radius",
        radius,
        "--colors",
    ]);
    let kept = read(&bounded);
    assert!(kept.len() < n, "{} of {n} kept", kept.len());
    assert_eq!(kept.colors().map(<[_]>::len), Some(kept.len()));
    let json = stdout_of(&[
        "distance",
        s(&input),
        s(&bounded),
        "--domain",
        "pca",
        "--seed",
        "31337",
        "--radius",
        radius,
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let max = v["max_relative"].as_f64().unwrap();
    assert!(max < 5e-4, "{json}");
}

#[test]
fn bad_arguments_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.ply");
    let missing = dir.path().join("missing.ply");
    fails_with_one_line(&["downsample", s(&missing), "-o", s(&out), "--count", "10"]);
    fails_with_one_line(&["upsample", s(&missing), "-o", s(&out), "--spacing", "0.01"]);
    fails_with_one_line(&["distance", s(&missing), s(&missing)]);
    let Some(input) = bunny_subset(dir.path()) else {
        return;
    };
    let line = fails_with_one_line(&[
        "distance",
        s(&input),
        s(&input),
        "--common-with",
        s(&missing),
    ]);
    assert!(line.contains("missing.ply"), "{line}");
    fails_with_one_line(&["upsample", s(&input), "-o", s(&out), "--spacing=-1"]);
    fails_with_one_line(&[
        "upsample",
        s(&input),
        "-o",
        s(&out),
        "--spacing",
        "0.01",
        "--neighbours",
        "2",
    ]);
    fails_with_one_line(&["downsample", s(&input), "-o", s(&out), "--count", "0"]);
    fails_with_one_line(&[
        "downsample",
        s(&input),
        "-o",
        s(&out),
        "--count",
        "99999999",
    ]);
    fails_with_one_line(&["downsample", s(&input), "-o", s(&out), "--error=-0.5"]);
    fails_with_one_line(&[
        "downsample",
        s(&input),
        "-o",
        s(&out),
        "--count",
        "10",
        "--cover=-1",
    ]);
    assert!(!out.exists(), "nothing is written on failure");
}

#[test]
fn distance_common_with_drops_the_samples_another_set_cannot_project() {
    let dir = tempfile::tempdir().unwrap();
    let Some(input) = bunny_subset(dir.path()) else {
        return;
    };
    // The subset without the points within 0.02 of its first point: a hole far wider than
    // the default radius (about 3.6 spacings of 2.6e-3), so samples in it fail there.
    let cloud = read(&input);
    let centre = cloud.positions()[0];
    let kept: Vec<usize> = (0..cloud.len())
        .filter(|&i| (cloud.positions()[i] - centre).norm() > 0.02)
        .collect();
    let holed = dir.path().join("holed.ply");
    pss_io::write(
        &holed,
        &Model::from_points(cloud.select(&kept).unwrap()),
        &WriteOptions::default(),
    )
    .unwrap();
    let figures = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["distance", s(&input), s(&input), "--json", "--quiet"];
        args.extend_from_slice(extra);
        serde_json::from_str(&stdout_of(&args)).unwrap()
    };
    let alone = figures(&[]);
    let common = figures(&["--common-with", s(&holed)]);
    let holed_alone = figures(&["--common-with", s(&input)]);
    let count =
        |v: &serde_json::Value| v["samples"].as_u64().unwrap() + v["failed"].as_u64().unwrap();
    assert_eq!(count(&alone), cloud.len() as u64);
    assert_eq!(count(&common), count(&alone));
    assert_eq!(holed_alone["samples"], alone["samples"], "{holed_alone}");
    let dropped = alone["samples"].as_u64().unwrap() - common["samples"].as_u64().unwrap();
    assert!(dropped > 10, "{dropped} samples dropped: {common}");
    // A set against itself: zero error on every sample, kept or not.
    assert_eq!(common["max"].as_f64(), Some(0.0), "{common}");
}

#[test]
fn tiny_inputs_report_what_could_not_be_done() {
    let dir = tempfile::tempdir().unwrap();
    let five = dir.path().join("five.xyz");
    std::fs::write(&five, "0 0 0\n1 0 0\n0 1 0\n1 1 0.1\n0.5 0.5 0\n").unwrap();
    let out = dir.path().join("out.ply");
    // Five points hold too few neighbours for a degree-2 fit: nothing can be removed, and
    // the run says so instead of failing on its uniformity report.
    let report = stderr_of(&["downsample", s(&five), "-o", s(&out), "--count", "2"]);
    assert!(report.contains("--count 2 not reached"), "{report}");
    assert!(report.contains("after: 5 points"), "{report}");
    assert_eq!(read(&out).len(), 5);
    let two = dir.path().join("two.xyz");
    std::fs::write(&two, "0 0 0\n1 1 1\n").unwrap();
    let report = stderr_of(&["downsample", s(&two), "-o", s(&out), "--count", "1"]);
    assert!(report.contains("uniformity not measured"), "{report}");
    // No input point projects: up-sampling has nothing to start from, an error (and no
    // output file).
    let up = dir.path().join("up.ply");
    let line = fails_with_one_line(&[
        "upsample",
        s(&five),
        "-o",
        s(&up),
        "--spacing",
        "0.1",
        "--quiet",
    ]);
    assert!(
        line.contains("up-sampling: only 0 of 5 input projections succeeded"),
        "{line}"
    );
    assert!(!up.exists());
}
