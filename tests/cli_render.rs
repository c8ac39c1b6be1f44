//! `pss render` end to end: every mode writes a PNG of the size asked for that shows the
//! model, the same bytes at one and two threads, turntables, and one-line errors.

mod common;

use common::*;

use std::path::{Path, PathBuf};

use pss_io::{Model, WriteOptions};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every 4th point of the bundled bunny (about 9,000), as a point set in `dir`.
fn sparse_bunny(dir: &Path) -> PathBuf {
    let source = pss_io::read::<f64>(&bundled("bunny.ply"))
        .unwrap()
        .model
        .points;
    let indices: Vec<usize> = (0..source.len()).step_by(4).collect();
    let path = dir.join("bunny_sparse.ply");
    pss_io::write(
        &path,
        &Model::from_points(source.select(&indices).unwrap()),
        &WriteOptions::default(),
    )
    .unwrap();
    path
}

/// The fraction of pixels that are not the white background.
fn coverage(path: &Path, size: (u32, u32)) -> f64 {
    let image = image::open(path).unwrap().into_rgb8();
    assert_eq!(image.dimensions(), size, "{}", path.display());
    let drawn = image.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    drawn as f64 / (size.0 * size.1) as f64
}

#[test]
fn every_mode_draws_the_bunny() {
    let dir = tempfile::tempdir().unwrap();
    let points = sparse_bunny(dir.path());
    let mesh = bundled("bunny.ply");
    for (mode, input) in [
        ("patches", &points),
        ("splats", &points),
        ("points", &points),
        ("patch-ids", &points),
        ("curvature", &points),
        ("mesh", &mesh),
    ] {
        let out = dir.path().join(format!("{mode}.png"));
        let err = stderr_of(&[
            "render",
            s(input),
            "-o",
            s(&out),
            "--mode",
            mode,
            "--size",
            "160x120",
        ]);
        assert!(err.contains("wrote"), "{err}");
        // The bunny's bounding sphere fills the 30° field across the 120 rows; the bunny
        // itself covers a fifth to a third of the image (points leave gaps).
        let c = coverage(&out, (160, 120));
        assert!((0.08..0.5).contains(&c), "{mode}: coverage {c}");
    }
}

#[test]
fn error_mode_colours_by_a_named_scalar() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = bundled("bunny.ply");
    let out = dir.path().join("error.png");
    succeed(&[
        "render",
        s(&mesh),
        "-o",
        s(&out),
        "--mode",
        "error",
        "--scalar",
        "intensity",
        "--size",
        "96x96",
        "-q",
    ]);
    let image = image::open(&out).unwrap().into_rgb8();
    // The sequential map's colours are far from grey: some pixels are clearly coloured.
    let coloured = image
        .pixels()
        .filter(|p| {
            let [r, g, b] = p.0.map(i32::from);
            (r - g).abs().max((g - b).abs()).max((r - b).abs()) > 40
        })
        .count();
    assert!(coloured > 500, "{coloured} coloured pixels");
    let e = fails_with_one_line(&[
        "render",
        s(&mesh),
        "-o",
        s(&out),
        "--mode",
        "error",
        "--scalar",
        "nope",
        "-q",
    ]);
    assert!(e.contains("intensity"), "{e}");
}

#[test]
fn the_image_is_the_same_at_one_and_two_threads_and_views_differ() {
    let dir = tempfile::tempdir().unwrap();
    let points = sparse_bunny(dir.path());
    let render = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec![
            "render",
            s(&points),
            "-o",
            s(&out),
            "--size",
            "128x128",
            "-q",
        ];
        args.extend_from_slice(extra);
        succeed(&args);
        std::fs::read(&out).unwrap()
    };
    let one = render("one.png", &["--threads", "1"]);
    let two = render("two.png", &["--threads", "2"]);
    assert_eq!(one, two);
    let side = render("side.png", &["--camera", "90,0", "--threads", "2"]);
    assert_ne!(one, side);
    let lit = render("lit.png", &["--light", "1,1,1", "--environment"]);
    assert_ne!(one, lit);
}

#[test]
fn a_turntable_writes_numbered_frames_or_a_gif() {
    let dir = tempfile::tempdir().unwrap();
    let points = sparse_bunny(dir.path());
    let out = dir.path().join("turn.png");
    succeed(&[
        "render",
        s(&points),
        "-o",
        s(&out),
        "--size",
        "64x64",
        "--turntable",
        "3",
        "-q",
    ]);
    for k in 0..3 {
        let frame = dir.path().join(format!("turn_{k:03}.png"));
        assert!(coverage(&frame, (64, 64)) > 0.05, "{}", frame.display());
    }
    let gif = dir.path().join("turn.gif");
    succeed(&[
        "render",
        s(&points),
        "-o",
        s(&gif),
        "--size",
        "64x64",
        "--turntable",
        "4",
        "-q",
    ]);
    let bytes = std::fs::read(&gif).unwrap();
    assert!(bytes.starts_with(b"GIF89a"), "not a GIF");
}

#[test]
fn bad_requests_fail_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let points = sparse_bunny(dir.path());
    let out = dir.path().join("x.png");
    let e = fails_with_one_line(&["render", s(&points), "-o", s(&out), "--mode", "mesh"]);
    assert!(e.contains("needs faces"), "{e}");
    let e = fails_with_one_line(&["render", s(&points), "-o", s(&out), "--mode", "error"]);
    assert!(e.contains("--scalar"), "{e}");
    let e = fails_with_one_line(&["render", s(&points), "-o", s(&out), "--camera", "0,90"]);
    assert!(e.contains("elevation"), "{e}");
    let e = fails_with_one_line(&["render", s(&points), "-o", s(&out), "--turntable", "0"]);
    assert!(e.contains("turntable"), "{e}");
    let empty = dir.path().join("empty.xyz");
    std::fs::write(&empty, "").unwrap();
    let e = fails_with_one_line(&["render", s(&empty), "-o", s(&out)]);
    assert!(e.contains("no points"), "{e}");
    let e = fails_with_one_line(&[
        "render",
        s(&points),
        "-o",
        s(&dir.path().join("no/such/x.png")),
    ]);
    assert!(e.contains("x.png"), "{e}");
    assert!(!out.exists());
    // A size of zero is refused by the argument parser (clap's own error text, not one line).
    assert!(
        !pss(&["render", s(&points), "-o", s(&out), "--size", "0x10"])
            .status
            .success()
    );
}
