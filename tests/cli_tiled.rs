//! `pss project` streamed through tiles (a small `--memory`) writes what the in-memory run
//! writes: the same positions and unoriented normals bit for bit, orientations that agree,
//! and the same failures; bad input fails in one line and leaves nothing behind.

mod common;

use std::path::Path;

use common::{fails_with_one_line, skip_absent, stderr_of};
use pss_core::{Point3, PointCloud, Polygons, Vector3};
use pss_io::{Model, WriteOptions};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A unit sphere of `n` points with noise of σ = 0.003 along the radius, seeded; with the
/// exact normals where `normals`.
fn sphere(n: usize, normals: bool) -> Model<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut positions = Vec::with_capacity(n);
    let mut ns = Vec::with_capacity(n);
    for _ in 0..n {
        let z: f64 = rng.random_range(-1.0..1.0);
        let t: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        let u = Vector3::new(r * t.cos(), r * t.sin(), z);
        let noise: f64 = rng.random_range(-0.005..0.005);
        positions.push(Point3::from(u * (1.0 + noise)));
        ns.push(u);
    }
    let mut points = PointCloud::new(positions).unwrap();
    if normals {
        points.set_normals(Some(ns)).unwrap();
    }
    Model {
        points,
        faces: Polygons::new(),
    }
}

/// Runs `pss project IN -o OUT args` in memory and with a `--memory` budget that makes it
/// stream, and checks the outputs: the same positions and scalars, the same normals up to
/// sign, and orientations agreeing on at least `agreement` of the points.
fn same_in_tiles(input: &Path, out_ext: &str, args: &[&str], budget: &str, agreement: f64) {
    same_in_tiles_of("project", input, out_ext, args, budget, agreement);
}

/// [`same_in_tiles`] for `command` (`project` or `curvature`).
fn same_in_tiles_of(
    command: &str,
    input: &Path,
    out_ext: &str,
    args: &[&str],
    budget: &str,
    agreement: f64,
) {
    let dir = input.parent().unwrap();
    let whole = dir.join(format!("whole.{out_ext}"));
    let tiled = dir.join(format!("tiled.{out_ext}"));
    let run = |out: &Path, memory: &str| {
        let mut a = vec![
            command,
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--memory",
            memory,
        ];
        a.extend_from_slice(args);
        stderr_of(&a)
    };
    let said = {
        let out = whole.to_str().unwrap();
        let mut a = vec![command, input.to_str().unwrap(), "-o", out, "--whole"];
        a.extend_from_slice(args);
        stderr_of(&a)
    };
    assert!(!said.contains("streaming"), "{said}");
    let said = run(&tiled, budget);
    let tiles: usize = said
        .split("points in ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no tile count in: {said}"));
    assert!(tiles >= 4, "only {tiles} tiles: {said}");
    same_up_to_orientation(
        input,
        &whole,
        &tiled,
        command == "curvature",
        args,
        agreement,
    );
}

/// The outputs `whole` and `tiled` of `input` have the same positions and scalars, the
/// same normals up to sign, and orientations agreeing on at least `agreement` of the
/// points; nothing is left beside them.
fn same_up_to_orientation(
    input: &Path,
    whole: &Path,
    tiled: &Path,
    in_place: bool,
    args: &[&str],
    agreement: f64,
) {
    let dir = input.parent().unwrap();
    let a = pss_io::read::<f64>(whole).unwrap().model.points;
    let b = pss_io::read::<f64>(tiled).unwrap().model.points;
    assert_eq!(a.positions(), b.positions(), "positions differ ({args:?})");
    // A point whose projection failed keeps its input position and takes its neighbour's
    // normal over the orientation's tree, which differs between the runs; every other
    // normal is the operator's, the same up to sign.
    let source = pss_io::read::<f64>(input).unwrap().model.points;
    let (na, nb) = (a.normals().unwrap(), b.normals().unwrap());
    let (mut agree, mut failed) = (0, 0);
    for (i, (x, y)) in na.iter().zip(nb).enumerate() {
        let k1 = a.scalar("k1").map(|k| k[i]);
        let failure = if in_place {
            k1 == Some(0.0)
        } else {
            a.positions()[i] == source.positions()[i]
        };
        if failure {
            failed += 1;
            continue;
        }
        assert!(x == y || *x == -*y, "normal {i} differs: {x:?} {y:?}");
        agree += usize::from(x == y);
    }
    assert!(failed * 100 < na.len(), "{failed} failed projections");
    let share = agree as f64 / (na.len() - failed) as f64;
    assert!(
        share >= agreement,
        "orientation agrees on {share} ({args:?})"
    );
    assert_eq!(a.colors(), b.colors());
    assert_eq!(a.confidence(), b.confidence());
    assert_eq!(a.scalars().len(), b.scalars().len());
    for (s, t) in a.scalars().iter().zip(b.scalars()) {
        assert_eq!(s.name, t.name);
        // Curvature flips with the normal: equal where the orientations agree.
        for (i, (x, y)) in s.values.iter().zip(&t.values).enumerate() {
            if na[i] == nb[i] {
                assert_eq!(x, y, "{} of point {i}", s.name);
            }
        }
    }
    // Nothing left beside the output.
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// An input of more points than one tile holds (2^18) runs in memory through the tiles
/// of a streamed run: the same bytes as the streamed run, and against the whole set in
/// one piece (`--whole`) the same positions and normals up to orientation.
#[test]
fn an_input_larger_than_a_tile_runs_in_tiles_in_memory_as_it_streams() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sphere.ply");
    pss_io::write(&input, &sphere(600_000, false), &WriteOptions::default()).unwrap();
    let path = |name: &str| dir.path().join(name);
    let run = |out: &str, extra: &[&str]| {
        let mut a = vec![
            "project",
            input.to_str().unwrap(),
            "-o",
            out,
            "--domain",
            "fixed",
        ];
        a.extend_from_slice(extra);
        stderr_of(&a)
    };
    let said = run(path("memory.ply").to_str().unwrap(), &["--memory", "1T"]);
    assert!(
        said.contains("(4 tiles)") && !said.contains("streaming"),
        "{said}"
    );
    // Over 180 MB in memory (300 bytes a point) streams; 170 MiB still plans tiles of 2^18.
    let said = run(
        path("streamed.ply").to_str().unwrap(),
        &["--memory", "170M"],
    );
    assert!(
        said.contains("streaming 600000 points in 4 tiles"),
        "{said}"
    );
    assert!(
        std::fs::read(path("memory.ply")).unwrap() == std::fs::read(path("streamed.ply")).unwrap(),
        "the in-memory tiles wrote other bytes than the streamed run"
    );
    let said = run(path("whole.ply").to_str().unwrap(), &["--whole"]);
    assert!(!said.contains("tiles"), "{said}");
    same_up_to_orientation(
        &input,
        &path("whole.ply"),
        &path("memory.ply"),
        false,
        &[],
        0.999,
    );
    // `pss curvature` likewise; its colours (which need every point's curvature at once)
    // come from the tiles' results as from the whole set's.
    let curvature = |out: &str, extra: &[&str]| {
        let mut a = vec![
            "curvature",
            input.to_str().unwrap(),
            "-o",
            out,
            "--domain",
            "fixed",
        ];
        a.extend_from_slice(extra);
        stderr_of(&a)
    };
    let said = curvature(path("c-memory.ply").to_str().unwrap(), &["--memory", "1T"]);
    assert!(said.contains("(4 tiles)"), "{said}");
    curvature(
        path("c-streamed.ply").to_str().unwrap(),
        &["--memory", "170M"],
    );
    assert!(
        std::fs::read(path("c-memory.ply")).unwrap()
            == std::fs::read(path("c-streamed.ply")).unwrap(),
        "pss curvature: the in-memory tiles wrote other bytes than the streamed run"
    );
    curvature(path("c-colours.ply").to_str().unwrap(), &["--colors"]);
    curvature(
        path("c-whole.ply").to_str().unwrap(),
        &["--colors", "--whole"],
    );
    let a = pss_io::read::<f64>(&path("c-colours.ply"))
        .unwrap()
        .model
        .points;
    let b = pss_io::read::<f64>(&path("c-whole.ply"))
        .unwrap()
        .model
        .points;
    let (ca, cb) = (a.colors().unwrap(), b.colors().unwrap());
    let (na, nb) = (a.normals().unwrap(), b.normals().unwrap());
    // The colours follow the mean curvature, whose sign follows the normal: alike where
    // the orientations agree, which is nearly everywhere. The map's range is a percentile
    // of the signed values, which the few points oriented otherwise may move by a rank:
    // a shade of 2 in 255 allows for it.
    let agree: Vec<usize> = (0..ca.len()).filter(|&i| na[i] == nb[i]).collect();
    assert!(agree.len() as f64 >= 0.999 * ca.len() as f64);
    let alike = |i: usize| (0..3).all(|c| ca[i][c].abs_diff(cb[i][c]) <= 2);
    assert!(
        agree.iter().all(|&i| alike(i)),
        "the colours differ where the normals agree"
    );
}

#[test]
fn the_thesis_operator_with_the_default_h_streams_to_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sphere.ply");
    pss_io::write(&input, &sphere(12_000, false), &WriteOptions::default()).unwrap();
    // 12,000 points × 600 bytes is 7 MB: 2 MB makes tiles of about 3,000 points.
    same_in_tiles(&input, "ply", &[], "2M", 0.999);
}

#[test]
fn a_fixed_plane_with_a_given_h_and_curvature_streams_to_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.keep();
    eprintln!("DIR {}", dir.display());
    let dir = tempfile::TempDir::new_in(&dir).unwrap();
    let input = dir.path().join("sphere.ply");
    pss_io::write(&input, &sphere(12_000, false), &WriteOptions::default()).unwrap();
    same_in_tiles(
        &input,
        "ply",
        &[
            "--domain",
            "fixed",
            "--h",
            "0.03",
            "--curvature",
            "--threads",
            "1",
        ],
        "2M",
        0.999,
    );
}

#[test]
fn input_normals_and_xyz_stream_to_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sphere.xyz");
    pss_io::write(&input, &sphere(8_000, true), &WriteOptions::default()).unwrap();
    same_in_tiles(&input, "xyz", &["--domain", "pca"], "1M", 1.0);
}

/// The sphere with colours, a confidence and an intensity scalar, as a scan might have.
fn with_attributes(mut model: Model<f64>) -> Model<f64> {
    let n = model.points.len();
    let p = &mut model.points;
    p.set_colors(Some(
        (0..n)
            .map(|i| [(i % 251) as u8, 7, (i % 13) as u8])
            .collect(),
    ))
    .unwrap();
    p.set_confidence(Some((0..n).map(|i| 0.5 + (i % 7) as f64 * 0.1).collect()))
        .unwrap();
    p.set_scalar(
        "intensity",
        (0..n).map(|i| (i * 37 % 1000) as f64).collect(),
    )
    .unwrap();
    model
}

#[test]
fn colours_confidence_and_scalars_come_through_the_tiles() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("scan.ply");
    let model = with_attributes(sphere(9_000, false));
    pss_io::write(&input, &model, &WriteOptions::default()).unwrap();
    same_in_tiles(&input, "ply", &["--curvature"], "1M", 0.999);
}

#[test]
fn curvature_in_place_streams_to_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("scan.ply");
    pss_io::write(&input, &sphere(9_000, false), &WriteOptions::default()).unwrap();
    same_in_tiles_of("curvature", &input, "ply", &[], "1M", 0.999);
    // The points stay where they were.
    let out = pss_io::read::<f64>(&dir.path().join("tiled.ply")).unwrap();
    let source = pss_io::read::<f64>(&input).unwrap();
    assert_eq!(
        out.model.points.positions(),
        source.model.points.positions()
    );
}

#[test]
fn a_real_scan_streams_to_the_same_bits() {
    let scan = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/bunny/scans/bun000.ply");
    if !scan.exists() {
        skip_absent(&scan);
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // The raw scan is an ascii PLY, which is read whole: converted to binary to stream.
    let input = dir.path().join("bun000.ply");
    stderr_of(&[
        "convert",
        scan.to_str().unwrap(),
        "-o",
        input.to_str().unwrap(),
    ]);
    same_in_tiles(&input, "ply", &[], "4M", 0.999);
}

#[test]
fn a_streamed_file_that_ends_early_fails_in_one_line_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("cut.ply");
    pss_io::write(&input, &sphere(6_000, false), &WriteOptions::default()).unwrap();
    let bytes = std::fs::read(&input).unwrap();
    std::fs::write(&input, &bytes[..bytes.len() - 1000]).unwrap();
    let out = dir.path().join("out.ply");
    std::fs::write(&out, "old").unwrap();
    let err = fails_with_one_line(&[
        "project",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--memory",
        "1M",
    ]);
    assert!(
        err.contains("cut.ply") && err.contains("the file ends here"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
    let entries = std::fs::read_dir(dir.path()).unwrap().count();
    assert_eq!(entries, 2, "something was left beside the output");
}

#[test]
fn a_streamed_run_refuses_an_output_that_cannot_be_written_in_chunks_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("s.ply");
    pss_io::write(&input, &sphere(3_000, false), &WriteOptions::default()).unwrap();
    let out = dir.path().join("out.pcd");
    let err = fails_with_one_line(&[
        "project",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--memory",
        "100K",
    ]);
    assert!(err.contains("streamed run writes PLY or XYZ"), "{err}");
    // Attributes that XYZ cannot hold are refused before any work, as in memory.
    let scan = dir.path().join("scan.ply");
    pss_io::write(
        &scan,
        &with_attributes(sphere(3_000, false)),
        &WriteOptions::default(),
    )
    .unwrap();
    let err = fails_with_one_line(&[
        "project",
        scan.to_str().unwrap(),
        "-o",
        dir.path().join("out.xyz").to_str().unwrap(),
        "--memory",
        "100K",
    ]);
    assert!(err.contains("intensity"), "{err}");
    let out = common::pss(&[
        "project",
        input.to_str().unwrap(),
        "-o",
        "x.ply",
        "--memory",
        "12Q",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("K, M, G or T"),
        "{err}"
    );
}

#[test]
fn a_streamed_conversion_writes_the_bytes_of_a_whole_one() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("scan.ply");
    let model = with_attributes(sphere(20_000, true));
    pss_io::write(&input, &model, &WriteOptions::default()).unwrap();
    for (ext, extra) in [("ply", None), ("ply", Some("ascii"))] {
        let whole = dir.path().join(format!("whole.{ext}"));
        let streamed = dir.path().join(format!("streamed.{ext}"));
        let mut args = vec!["convert", input.to_str().unwrap()];
        if let Some(e) = extra {
            args.extend(["--encoding", e]);
        }
        args.push("-o");
        let mut a = args.clone();
        a.extend([whole.to_str().unwrap(), "--memory", "1T"]);
        assert!(!stderr_of(&a).contains("streamed"));
        let mut b = args.clone();
        b.extend([streamed.to_str().unwrap(), "--memory", "200K"]);
        assert!(stderr_of(&b).contains("streamed"));
        assert_eq!(
            std::fs::read(&whole).unwrap(),
            std::fs::read(&streamed).unwrap()
        );
    }
}

#[test]
fn many_tiles_carry_the_outward_orientation_round_a_sphere() {
    // 40,000 points (spacing about 0.018, noise ±0.005) in some 20 tiles of about 2,000:
    // every tile must take its orientation from its neighbours', outward as the in-memory
    // run's (seeded at the top, n_z > 0).
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sphere.ply");
    pss_io::write(&input, &sphere(40_000, false), &WriteOptions::default()).unwrap();
    same_in_tiles(&input, "ply", &["--domain", "fixed"], "1300K", 0.999);
    for name in ["whole.ply", "tiled.ply"] {
        let out = pss_io::read::<f64>(&dir.path().join(name))
            .unwrap()
            .model
            .points;
        let outward = out
            .positions()
            .iter()
            .zip(out.normals().unwrap())
            .filter(|(p, n)| p.coords.dot(n) > 0.0)
            .count();
        assert!(
            outward as f64 >= 0.999 * out.len() as f64,
            "{name}: {outward} of {} outward",
            out.len()
        );
    }
}

#[cfg(unix)]
#[test]
fn an_interrupted_streamed_run_removes_its_tiles() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sphere.ply");
    pss_io::write(&input, &sphere(200_000, false), &WriteOptions::default()).unwrap();
    let out = dir.path().join("out.ply");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_pss"))
        .args([
            "project",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--memory",
            "8M",
            "-q",
        ])
        .spawn()
        .unwrap();
    // Interrupt once the tiles' folder has spill files in it.
    let start = std::time::Instant::now();
    let mut interrupted = false;
    while start.elapsed() < std::time::Duration::from_secs(60) {
        let spilling = std::fs::read_dir(dir.path()).unwrap().flatten().any(|e| {
            e.file_name().to_string_lossy().starts_with(".pss-tiles-")
                && std::fs::read_dir(e.path()).is_ok_and(|mut d| d.next().is_some())
        });
        if spilling {
            // SAFETY: kill(2) on the child's pid, which is ours and not yet reaped.
            unsafe {
                libc::kill(child.id() as libc::pid_t, libc::SIGINT);
            }
            interrupted = true;
            break;
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let status = child.wait().unwrap();
    assert!(
        interrupted,
        "the run ended before its tiles were seen: {status:?}"
    );
    assert_eq!(status.code(), Some(128 + libc::SIGINT));
    let left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}
