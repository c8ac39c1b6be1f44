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
    // The fixed plane gives the same bits at any thread count; the other weights run.
    let fixed = |threads: &str, name: &str| {
        let path = dir.path().join(name);
        stderr_of(&[
            "project",
            s(&input),
            "-o",
            s(&path),
            "--domain",
            "fixed",
            "--threads",
            threads,
            "-q",
        ]);
        read(&path)
    };
    assert_eq!(fixed("1", "one.ply"), fixed("3", "three.ply"));
    let other = dir.path().join("other.ply");
    for (domain, weight) in [("fixed", "cubic"), ("pca", "interpolating")] {
        let args = [
            "project",
            s(&input),
            "-o",
            s(&other),
            "--domain",
            domain,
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
        "--domain",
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

/// Writes `points` as an XYZ file (positions only) in `dir`.
fn write_points(dir: &Path, name: &str, points: &[[f64; 3]]) -> PathBuf {
    let text: String = points
        .iter()
        .map(|[x, y, z]| format!("{x} {y} {z}\n"))
        .collect();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `pss curvature` on `points`, returning (mean, Gaussian, k1, k2) per point.
fn curvatures(dir: &Path, name: &str, points: &[[f64; 3]]) -> [Vec<f64>; 4] {
    let input = write_points(dir, &format!("{name}.xyz"), points);
    let out = dir.join(format!("{name}.ply"));
    stderr_of(&["curvature", s(&input), "-o", s(&out), "-q"]);
    let cloud = read(&out);
    assert_eq!(cloud.len(), points.len());
    ["mean_curvature", "gaussian_curvature", "k1", "k2"].map(|n| {
        cloud
            .scalar(n)
            .unwrap_or_else(|| panic!("{n} written"))
            .to_vec()
    })
}

/// The `q`-quantile of `values`.
fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn curvature_of_a_sphere_and_a_cylinder_is_the_analytic_one() {
    let dir = tempfile::tempdir().unwrap();
    // A sphere of radius R = 2 by a Fibonacci lattice of 3,000 points (spacing ≈ 0.13 R):
    // k1 = k2 = 1/R, mean 1/R, Gaussian 1/R² everywhere (in magnitude: the sign follows
    // the orientation of the normals).
    let radius = 2.0;
    let n = 3000;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let sphere: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            [radius * r * a.cos(), radius * r * a.sin(), radius * z]
        })
        .collect();
    let [mean, gauss, k1, k2] = curvatures(dir.path(), "sphere", &sphere);
    let rel = |v: &[f64], truth: f64| -> Vec<f64> {
        v.iter().map(|x| (x.abs() - truth).abs() / truth).collect()
    };
    let (em, eg, e1, e2) = (
        rel(&mean, 1.0 / radius),
        rel(&gauss, 1.0 / (radius * radius)),
        rel(&k1, 1.0 / radius),
        rel(&k2, 1.0 / radius),
    );
    eprintln!(
        "sphere R = {radius}: relative error median / max: mean {:.2e} / {:.2e}, gaussian {:.2e} / {:.2e}, k1 {:.2e} / {:.2e}, k2 {:.2e} / {:.2e}",
        quantile(&em, 0.5),
        quantile(&em, 1.0),
        quantile(&eg, 0.5),
        quantile(&eg, 1.0),
        quantile(&e1, 0.5),
        quantile(&e1, 1.0),
        quantile(&e2, 0.5),
        quantile(&e2, 1.0),
    );
    // The Gaussian curvature has the same sign everywhere (a sphere is convex whichever
    // way the normals point), and so have the mean curvature's.
    assert!(gauss.iter().all(|&g| g > 0.0));
    assert!(mean.iter().all(|&m| m > 0.0) || mean.iter().all(|&m| m < 0.0));
    // Measured (largest relative error over the 3,000 points): mean 9.19e-3, Gaussian
    // 1.85e-2, k1 9.23e-3, k2 9.16e-3 (a bias of the degree-2 fit at the default h, the
    // same at every point: the medians are within 2% of the maxima). Asserted: twice that.
    for (what, e, bound) in [
        ("mean", &em, 2e-2),
        ("gaussian", &eg, 4e-2),
        ("k1", &e1, 2e-2),
        ("k2", &e2, 2e-2),
    ] {
        assert!(
            quantile(e, 1.0) < bound,
            "{what}: relative error {}",
            quantile(e, 1.0)
        );
    }

    // A cylinder of radius r = 1 and length 8 (80 rings of 60 points, spacing ≈ 0.1):
    // |k1| = 1/r across, k2 = 0 along, Gaussian 0, |mean| = 1/2r; checked away from the
    // open ends (|z| < 2), where the MLS surface rounds off.
    let cylinder: Vec<[f64; 3]> = (0..80)
        .flat_map(|j| {
            (0..60).map(move |i| {
                let a = std::f64::consts::TAU * (i as f64 + 0.5 * (j % 2) as f64) / 60.0;
                [a.cos(), a.sin(), -4.0 + 0.1 * j as f64]
            })
        })
        .collect();
    let [mean, gauss, k1, k2] = curvatures(dir.path(), "cylinder", &cylinder);
    let middle: Vec<usize> = (0..cylinder.len())
        .filter(|&i| cylinder[i][2].abs() < 2.0)
        .collect();
    let pick = |v: &[f64]| -> Vec<f64> { middle.iter().map(|&i| v[i]).collect() };
    // Whatever the orientation: the larger magnitude is across, the smaller along.
    let across: Vec<f64> = middle
        .iter()
        .map(|&i| (k1[i].abs().max(k2[i].abs()) - 1.0).abs())
        .collect();
    let along: Vec<f64> = middle
        .iter()
        .map(|&i| k1[i].abs().min(k2[i].abs()))
        .collect();
    let em: Vec<f64> = pick(&mean)
        .iter()
        .map(|m| (m.abs() - 0.5).abs() / 0.5)
        .collect();
    let eg: Vec<f64> = pick(&gauss).iter().map(|g| g.abs()).collect();
    eprintln!(
        "cylinder r = 1: |k_across − 1| median / max {:.2e} / {:.2e}; |k_along| {:.2e} / {:.2e}; mean rel {:.2e} / {:.2e}; |gaussian| {:.2e} / {:.2e}",
        quantile(&across, 0.5),
        quantile(&across, 1.0),
        quantile(&along, 0.5),
        quantile(&along, 1.0),
        quantile(&em, 0.5),
        quantile(&em, 1.0),
        quantile(&eg, 0.5),
        quantile(&eg, 1.0),
    );
    // Measured over the middle (largest): |k_across − 1/r| 1.67e-2 r⁻¹, mean relative
    // 1.67e-2, |k_along| 2.44e-5 r⁻¹, |Gaussian| 2.49e-5 r⁻². Asserted: twice the first
    // two; the zero ones below 1e-3 (0.1% of 1/r), a zero at the scale of the shape.
    for (what, e, bound) in [
        ("across", &across, 3.5e-2),
        ("mean", &em, 3.5e-2),
        ("along", &along, 1e-3),
        ("gaussian", &eg, 1e-3),
    ] {
        assert!(
            quantile(e, 1.0) < bound,
            "{what}: error {}",
            quantile(e, 1.0)
        );
    }
}

/// `--domain` is the one spelling of the reference domain; the old `--frame`, with `full`
/// for `thesis`, still runs and writes the same bytes.
#[test]
fn the_old_frame_spelling_is_the_domain() {
    let dir = tempfile::tempdir().unwrap();
    let Some(input) = subsample(dir.path(), "in.ply", STRIDE, 0) else {
        return;
    };
    for (old, new) in [("full", "thesis"), ("fixed", "fixed"), ("pca", "pca")] {
        let (a, b) = (dir.path().join("old.ply"), dir.path().join("new.ply"));
        stderr_of(&["project", s(&input), "-o", s(&a), "--frame", old, "-q"]);
        stderr_of(&["project", s(&input), "-o", s(&b), "--domain", new, "-q"]);
        assert!(
            std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
            "--frame {old} and --domain {new} differ"
        );
    }
    let help = stdout_of(&["project", "--help"]);
    assert!(
        help.contains("--domain") && help.contains("old spelling"),
        "{help}"
    );
}
