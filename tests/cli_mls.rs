//! `pss project`, `pss normals` and `pss curvature` end to end, on a deterministic
//! subsample of the bundled bunny (every 30th point of `data/bunny.ply`, 1,199 points, so
//! that the debug build runs the thesis solver on it in seconds), and their one-line errors.

mod common;

use common::*;

use std::path::{Path, PathBuf};

use pss_core::PointCloud;
use pss_io::{Model, WriteOptions};

/// Every this many points of the bunny are used.
const STRIDE: usize = 30;

/// The bunny's bounding box diagonal, about.
const DIAGONAL: f64 = 0.25;

/// The bundled bunny, or the decimated one from the shared data where it is absent.
fn bunny() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    [
        root.join("data/bunny.ply"),
        root.join("../shared/data/bunny/bun_zipper_res2.ply"),
    ]
    .into_iter()
    .find(|p| p.is_file())
    .or_else(|| {
        println!("skipped: neither data/bunny.ply nor the shared bun_zipper_res2.ply is present");
        None
    })
}

/// Writes every `stride`-th point of the bunny, from `offset`, as a point set in `dir`.
fn subsample(dir: &Path, name: &str, stride: usize, offset: usize) -> Option<PathBuf> {
    let source = pss_io::read::<f64>(&bunny()?).unwrap().model.points;
    let indices: Vec<usize> = (offset..source.len()).step_by(stride).collect();
    let points = source.select(&indices).unwrap();
    let path = dir.join(name);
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
fn project_writes_unit_normals_and_curvature() {
    let dir = tempfile::tempdir().unwrap();
    let Some(input) = subsample(dir.path(), "in.ply", STRIDE, 0) else {
        return;
    };
    let out = dir.path().join("out.ply");
    let err = stderr_of(&["project", s(&input), "-o", s(&out), "--curvature"]);
    // The default h is said, with where it came from.
    assert!(
        err.contains("h = ") && err.contains("mean spacing"),
        "{err}"
    );
    let before = read(&input);
    let after = read(&out);
    assert_eq!(after.len(), before.len());
    let normals = after.normals().expect("normals written");
    assert!(normals.iter().all(|n| (n.norm() - 1.0).abs() < 1e-5));
    for name in ["mean_curvature", "gaussian_curvature", "k1", "k2"] {
        let v = after
            .scalar(name)
            .unwrap_or_else(|| panic!("{name} written"));
        assert!(v.iter().all(|x| x.is_finite()));
    }
    let (k1, k2) = (after.scalar("k1").unwrap(), after.scalar("k2").unwrap());
    assert!(k1.iter().zip(k2).all(|(a, b)| a >= b));
    // The bunny is closed enough that most of it has positive mean curvature with the
    // outward normals the MST orientation gives.
    let mean = after.scalar("mean_curvature").unwrap();
    let convex = mean.iter().filter(|&&m| m > 0.0).count();
    assert!(convex * 2 > mean.len(), "{convex} of {}", mean.len());
    // The points moved, but little: at most 3% of the bunny's size, on this sparse sample
    // (h ≈ 0.01, the ears' tips move most).
    let moved = max_move(&before, &after);
    println!("project: largest move {moved:.2e}");
    assert!(moved > 0.0 && moved < 0.03 * DIAGONAL, "{moved}");
    // The fast frame gives the same bits at any thread count; the other weights run.
    let fixed = |threads: &str, name: &str| {
        let path = dir.path().join(name);
        stderr_of(&[
            "project",
            s(&input),
            "-o",
            s(&path),
            "--frame",
            "fixed",
            "--threads",
            threads,
            "-q",
        ]);
        read(&path)
    };
    assert_eq!(fixed("1", "one.ply"), fixed("3", "three.ply"));
    let other = dir.path().join("other.ply");
    for (frame, weight) in [("fixed", "cubic"), ("pca", "interpolating")] {
        let args = [
            "project",
            s(&input),
            "-o",
            s(&other),
            "--frame",
            frame,
            "--weight",
            weight,
            "--degree",
            "1",
            "-q",
        ];
        stderr_of(&args);
        assert_eq!(read(&other).len(), before.len());
    }
}

/// The distances between corresponding points.
fn moves(a: &PointCloud<f64>, b: &PointCloud<f64>) -> Vec<f64> {
    a.positions()
        .iter()
        .zip(b.positions())
        .map(|(a, b)| (a - b).norm())
        .collect()
}

/// The largest distance between corresponding points.
fn max_move(a: &PointCloud<f64>, b: &PointCloud<f64>) -> f64 {
    moves(a, b).into_iter().fold(0.0, f64::max)
}

#[test]
fn project_onto_another_point_set() {
    let dir = tempfile::tempdir().unwrap();
    let Some(reference) = subsample(dir.path(), "ref.ply", STRIDE, 0) else {
        return;
    };
    let queries = subsample(dir.path(), "queries.xyz", 2 * STRIDE, 7).unwrap();
    let out = dir.path().join("onto.xyz");
    let err = stderr_of(&[
        "project",
        s(&queries),
        "--onto",
        s(&reference),
        "-o",
        s(&out),
        "--h",
        "0.005",
    ]);
    assert!(!err.contains("default"), "{err}");
    let q = read(&queries);
    let p = read(&out);
    assert_eq!(p.len(), q.len());
    assert!(p.normals().is_some());
    // The queries lie on the bunny, the reference is a sparse sample of it (h = 0.005 is
    // below its default), so the MLS surface of the reference departs from the bunny in
    // thin, curved parts (the ears): there a few points, whose ±h/2 bracket holds no
    // minimum, are projected through the solver's extended bracket ±h. Nearly all move by
    // less than 1% of the diagonal, none beyond the solver's documented reach (1.118 h).
    let mut moves = moves(&q, &p);
    moves.sort_by(f64::total_cmp);
    let (p95, largest) = (moves[moves.len() * 95 / 100], moves[moves.len() - 1]);
    println!("project --onto: 95th percentile move {p95:.2e}, largest {largest:.2e}");
    assert!(p95 > 0.0 && p95 < 0.01 * DIAGONAL, "{p95}");
    assert!(largest < 1.12 * 0.005, "{largest}");
}

#[test]
fn normals_are_estimated_and_oriented() {
    let dir = tempfile::tempdir().unwrap();
    let Some(input) = subsample(dir.path(), "in.ply", STRIDE, 0) else {
        return;
    };
    let out = dir.path().join("normals.ply");
    let err = stderr_of(&["normals", s(&input), "-o", s(&out), "--k", "12"]);
    assert!(
        err.contains("h = ") && err.contains("connected part"),
        "{err}"
    );
    let cloud = read(&out);
    let normals = cloud.normals().unwrap();
    assert_eq!(normals.len(), cloud.len());
    assert!(normals.iter().all(|n| (n.norm() - 1.0).abs() < 1e-5));
    // They agree in sign with the MLS normals of `pss project` but for a few points.
    let projected = dir.path().join("projected.ply");
    stderr_of(&[
        "project",
        s(&input),
        "-o",
        s(&projected),
        "--frame",
        "fixed",
        "-q",
    ]);
    let mls = read(&projected);
    let agree = normals
        .iter()
        .zip(mls.normals().unwrap())
        .filter(|(a, b)| a.dot(b) > 0.0)
        .count();
    println!(
        "normals: {agree} of {} agree with the MLS normals",
        cloud.len()
    );
    assert!(agree as f64 > 0.99 * cloud.len() as f64, "{agree}");
}

#[test]
fn curvature_with_colours() {
    let dir = tempfile::tempdir().unwrap();
    let Some(input) = subsample(dir.path(), "in.ply", STRIDE, 0) else {
        return;
    };
    let out = dir.path().join("curv.ply");
    let err = stderr_of(&["curvature", s(&input), "-o", s(&out), "--colors"]);
    assert!(err.contains("percentile"), "{err}");
    let before = read(&input);
    let cloud = read(&out);
    // Unmoved, with the four scalars, normals and colours.
    assert_eq!(cloud.positions(), before.positions());
    for name in ["mean_curvature", "gaussian_curvature", "k1", "k2"] {
        assert!(cloud.scalar(name).is_some(), "{name}");
    }
    assert!(cloud.normals().is_some());
    let colours = cloud.colors().unwrap();
    // Both ends of the map are reached (the 2nd–98th percentile range clamps the tails).
    assert!(colours.contains(&[59, 76, 192]) && colours.contains(&[180, 4, 38]));
}

#[test]
fn bad_input_is_one_line_and_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.ply");
    let missing = dir.path().join("missing.ply");
    for cmd in ["project", "normals", "curvature"] {
        let line = one_error_line(&pss(&[cmd, s(&missing), "-o", s(&out)]));
        assert!(line.contains("missing.ply"), "{line}");
    }
    let garbage = dir.path().join("garbage.ply");
    std::fs::write(
        &garbage,
        b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n",
    )
    .unwrap();
    one_error_line(&pss(&["project", s(&garbage), "-o", s(&out)]));
    let one = dir.path().join("one.xyz");
    std::fs::write(&one, b"0 0 0\n").unwrap();
    let line = one_error_line(&pss(&["project", s(&one), "-o", s(&out)]));
    assert!(line.contains("--h"), "{line}");
    let line = one_error_line(&pss(&["project", s(&one), "-o", s(&out), "--h=-1"]));
    assert!(line.contains("--h"), "{line}");
    let line = one_error_line(&pss(&["normals", s(&one), "-o", s(&out), "--k", "0"]));
    assert!(line.contains("--k"), "{line}");
    // Too few points for any fit: the error gives the points' own reason, not the
    // orientation's.
    let two = dir.path().join("two.xyz");
    std::fs::write(&two, b"0 0 0\n1 1 1\n").unwrap();
    for cmd in ["project", "curvature", "normals"] {
        let line = one_error_line(&pss(&[cmd, s(&two), "-o", s(&out), "-q"]));
        assert!(
            line.contains("3 needed for the reference plane"),
            "{cmd}: {line}"
        );
    }
    assert!(!out.exists());
}
