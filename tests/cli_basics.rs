//! The `pss` binary end to end: `info`, `convert`, and one-line errors.

mod common;

use common::*;

use std::path::{Path, PathBuf};

fn shared(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel);
    if p.is_file() {
        Some(p)
    } else {
        skip_absent(&p);
        None
    }
}

fn info_json(path: &Path) -> serde_json::Value {
    let out = pss(&["info", "--json", path.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("info --json prints JSON")
}

#[test]
fn info_reports_the_bundled_models() {
    let bunny = info_json(&bundled("bunny.ply"));
    assert_eq!(bunny["points"], 35947);
    assert_eq!(bunny["encoding"], "binary_little_endian");
    assert_eq!(bunny["mesh"]["faces"], 69451);
    assert_eq!(bunny["mesh"]["boundary_loops"], 5);
    assert_eq!(bunny["mesh"]["genus"], 0);
    let attrs = bunny["attributes"].as_array().unwrap();
    assert!(attrs.iter().any(|a| a == "confidence"));
    assert!(attrs.iter().any(|a| a == "intensity"));
    let diag = bunny["bounding_box"]["diagonal"].as_f64().unwrap();
    assert!((diag - 0.250246).abs() < 1e-5, "{diag}");
    let spacing = bunny["mean_spacing"].as_f64().unwrap();
    assert!(spacing > 0.001 && spacing < 0.002, "{spacing}");

    let fandisk = info_json(&bundled("fandisk.off"));
    assert_eq!(fandisk["points"], 6475);
    assert_eq!(fandisk["mesh"]["faces"], 12946);
    assert_eq!(fandisk["mesh"]["manifold"], true);
    assert_eq!(fandisk["mesh"]["closed"], true);
    assert_eq!(fandisk["mesh"]["euler_characteristic"], 2);
}

#[test]
fn info_reads_the_merged_scan_set_and_a_compressed_pcd() {
    if let Some(conf) = shared("bunny/scans/bun.conf") {
        let scans = info_json(&conf);
        assert_eq!(scans["points"], 362272);
        assert!(scans["mesh"].is_null());
    }
    if let Some(pcd) = shared("points/milk.pcd") {
        let milk = info_json(&pcd);
        assert_eq!(milk["encoding"], "binary_compressed");
        let kept = milk["points"].as_u64().unwrap();
        let dropped = milk["dropped_non_finite"].as_u64().unwrap();
        assert_eq!(kept + dropped, 13704);
    }
}

#[test]
fn info_text_names_non_manifold_vertices() {
    let Some(scan) = shared("bunny/bun000_meshed.ply") else {
        return;
    };
    let out = pss(&["info", scan.to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("manifold      no: 4 problems"), "{text}");
    assert!(text.contains("bow-tie"), "{text}");
}

/// The bounding boxes of two `info --json` reports agree once rounded to single precision:
/// a text source's decimals written as binary floats read back as the nearest float.
fn assert_same_box_in_f32(a: &serde_json::Value, b: &serde_json::Value, name: &str) {
    for corner in ["min", "max"] {
        for axis in 0..3 {
            let x = a["bounding_box"][corner][axis].as_f64().unwrap() as f32;
            let y = b["bounding_box"][corner][axis].as_f64().unwrap() as f32;
            assert_eq!(x, y, "{name}: {corner}[{axis}]");
        }
    }
}

/// Runs `pss convert SRC -o DIR/NAME --encoding ENCODING [EXTRA]` and returns the output's
/// `info --json` report.
fn convert(
    src: &Path,
    dir: &Path,
    name: &str,
    encoding: &str,
    extra: &[&str],
) -> serde_json::Value {
    let out = dir.join(name);
    let mut args = vec![
        "convert",
        src.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--encoding",
        encoding,
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let r = pss(&args);
    assert!(
        r.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    info_json(&out)
}

#[test]
fn convert_round_trips_through_every_writable_format() {
    let dir = tempfile::tempdir().unwrap();
    let src = bundled("fandisk.off");
    let reference = info_json(&src);
    // Formats with faces keep the mesh.
    for (name, encoding) in [
        ("a.ply", "ascii"),
        ("b.ply", "binary"),
        ("c.ply", "binary-big-endian"),
        ("d.obj", "ascii"),
        ("e.off", "ascii"),
    ] {
        let back = convert(&src, dir.path(), name, encoding, &[]);
        assert_eq!(back["points"], reference["points"], "{name}");
        assert_eq!(back["mesh"]["faces"], reference["mesh"]["faces"], "{name}");
        assert_eq!(back["mesh"]["genus"], 0, "{name}");
        assert_same_box_in_f32(&back, &reference, name);
    }
    // fandisk's coordinates are decimals of single precision, so binary outputs hold floats.
    let header = std::fs::read(dir.path().join("b.ply")).unwrap();
    let header = String::from_utf8_lossy(&header[..200]);
    assert!(header.contains("property float x"), "{header}");
    // Point formats cannot hold the faces: refused, with what would be lost, and nothing
    // written; with --allow-loss they keep the points.
    for (name, encoding) in [
        ("f.pcd", "compressed"),
        ("g.pcd", "ascii"),
        ("h.xyz", "ascii"),
    ] {
        let out = dir.path().join(name);
        let line = fails_with_one_line(&[
            "convert",
            src.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--encoding",
            encoding,
        ]);
        assert!(
            line.contains(name) && line.contains("12946 faces") && line.contains("--allow-loss"),
            "{line}"
        );
        assert!(!out.exists(), "{name} was written");
        let back = convert(&src, dir.path(), name, encoding, &["--allow-loss"]);
        assert_eq!(back["points"], 6475, "{name}");
        assert!(back["mesh"].is_null(), "{name}");
        assert_same_box_in_f32(&back, &reference, name);
    }
}

#[test]
fn errors_are_one_line_and_leave_outputs_alone() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nothing.ply");
    let line = one_error_line(&pss(&["info", missing.to_str().unwrap()]));
    assert!(line.contains("nothing.ply"), "{line}");

    // A PLY whose header promises more vertices than the file holds.
    let lying = dir.path().join("lying.ply");
    std::fs::write(
        &lying,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n",
    )
    .unwrap();
    let line = one_error_line(&pss(&["info", lying.to_str().unwrap()]));
    assert!(
        line.contains("lying.ply") && line.contains("line"),
        "{line}"
    );

    // A failed conversion leaves the file already at the output path as it was.
    let good = dir.path().join("good.ply");
    std::fs::write(&good, b"precious").unwrap();
    one_error_line(&pss(&[
        "convert",
        lying.to_str().unwrap(),
        "-o",
        good.to_str().unwrap(),
    ]));
    assert_eq!(std::fs::read(&good).unwrap(), b"precious");

    let line = one_error_line(&pss(&[
        "convert",
        bundled("fandisk.off").to_str().unwrap(),
        "-o",
        dir.path().join("x.unknown").to_str().unwrap(),
    ]));
    assert!(line.contains("x.unknown"), "{line}");
}

#[test]
fn info_counts_the_polygons_own_edges() {
    // A cube of six quads: 12 edges (not 18 with the diagonals of its triangulation),
    // Euler characteristic 8 − 12 + 6 = 2.
    let dir = tempfile::tempdir().unwrap();
    let cube = dir.path().join("cube.off");
    std::fs::write(
        &cube,
        "OFF\n8 6 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n",
    )
    .unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&stdout_of(&["info", cube.to_str().unwrap(), "--json"])).unwrap();
    assert_eq!(json["mesh"]["edges"], 12, "{json}");
    assert_eq!(json["mesh"]["euler_characteristic"], 2, "{json}");
}
