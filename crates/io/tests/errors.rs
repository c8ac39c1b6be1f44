//! Malformed files give one-line errors that say where; writes are atomic.

mod common;

use std::path::Path;

use pss_core::{Point3, PointCloud};
use pss_io::{Format, IoError, Model, WriteOptions, read, read_bytes, write};

fn err(bytes: &[u8], format: Format) -> String {
    match read_bytes::<f32>(bytes, format) {
        Ok(l) => panic!("read {} points from a bad file", l.model.points.len()),
        Err(e) => e.to_string(),
    }
}

const PLY_HEAD: &str = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n";

#[test]
fn truncated_binary_ply_names_byte_and_vertex() {
    let mut bytes = PLY_HEAD.as_bytes().to_vec();
    bytes.extend(std::iter::repeat_n(0u8, 12 + 12 + 4));
    let head = PLY_HEAD.len();
    assert_eq!(
        err(&bytes, Format::Ply),
        format!(
            "byte {}: vertex 2 of 3: unexpected end of file",
            head + 24 + 4
        )
    );
}

#[test]
fn huge_counts_fail_without_allocating() {
    let text = PLY_HEAD.replace("vertex 3", "vertex 18446744073709551615");
    let e = err(text.as_bytes(), Format::Ply);
    assert!(
        e.contains("vertex 0 of 18446744073709551615: unexpected end of file"),
        "{e}"
    );
    let text = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n0 0 0\n4000000000 0 0 0\n";
    let e = err(text.as_bytes(), Format::Ply);
    assert!(e.starts_with("line 11: face 0 of 1:"), "{e}");
    let e = err(b"OFF\n99999999999 1 0\n0 0 0\n", Format::Off);
    assert!(
        e.starts_with("line 3: unexpected end of file: expected vertex 1 of 99999999999"),
        "{e}"
    );
    let pcd = b"# .PCD v0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 4294967295\nDATA binary\n\0\0\0\0\0\0\0\0\0\0\0\0";
    let e = err(pcd, Format::Pcd);
    assert!(
        e.contains("point 1 of 4294967295: unexpected end of file"),
        "{e}"
    );
}

#[test]
fn face_index_out_of_range() {
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 99\n";
    assert_eq!(
        err(text.as_bytes(), Format::Ply),
        "line 14: face 1 of 2: face 1 refers to vertex 99 but there are 3 vertices"
    );
}

#[test]
fn non_utf8_text_and_garbage() {
    assert_eq!(
        err(b"1 2 3\n4 5 \xff\n", Format::Xyz),
        "line 2: text is not valid UTF-8"
    );
    assert_eq!(
        err(b"v 0 0 0\n\xc3\x28\n", Format::Obj),
        "line 2: text is not valid UTF-8"
    );
    assert!(err(b"\x00\x01\x02", Format::Ply).contains("end_header"));
    assert!(err(b"garbage", Format::Las).contains("LAS"));
    assert!(err(b"nonsense", Format::Pcd).contains("DATA"));
    assert!(read_bytes::<f32>(b"bmesh a.ply 0 0 0 0 0 0 1", Format::ScanSet).is_err());
}

#[test]
fn errors_carry_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.off");
    std::fs::write(&path, "OFF\n1 0 0\n0 zero 0\n").unwrap();
    let e = read::<f64>(&path).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}: line 3: coordinate: `zero` is not a number",
            path.display()
        )
    );
    let e = read::<f64>(Path::new("/no/such/file.ply")).unwrap_err();
    assert!(matches!(e, IoError::Io { .. }) && e.to_string().starts_with("/no/such/file.ply: "));
}

#[test]
fn failed_write_leaves_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.ply");
    let cloud = PointCloud::new(vec![
        Point3::<f32>::origin(),
        Point3::new(1.0, 0.0, 0.0),
        Point3::new(0.0, 1.0, 0.0),
    ])
    .unwrap();
    let mut good = Model::from_points(cloud);
    good.faces.push(&[0, 1, 2]);
    write(&path, &good, &WriteOptions::default()).unwrap();
    let before = std::fs::read(&path).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&path).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o644);
    }

    let mut bad = good.clone();
    bad.faces.push(&[0, 1, 5]);
    let e = write(&path, &bad, &WriteOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .ends_with("face 1 refers to vertex 5 but there are 3 vertices"),
        "{e}"
    );
    // A scalar name the format cannot hold fails mid-way, after the temporary file exists.
    let mut bad = good.clone();
    bad.points.set_scalar("bad name", vec![0.0; 3]).unwrap();
    assert!(write(&path, &bad, &WriteOptions::default()).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), before);
    // No temporary file is left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    assert!(write(&dir.path().join("m.las"), &good, &WriteOptions::default()).is_err());
    assert!(
        write(
            &dir.path().join("m.unknown"),
            &good,
            &WriteOptions::default()
        )
        .is_err()
    );
    assert_eq!(read::<f32>(&path).unwrap().model, good);
}

#[test]
fn raw_files_are_written_atomically_too() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("report.json");
    pss_io::write_file_atomically(&path, b"{}").unwrap();
    pss_io::write_file_atomically(&path, b"{\"a\": 1}").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"{\"a\": 1}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // A folder that does not exist: an error naming the path, nothing written.
    let missing = dir.path().join("no/such/report.json");
    let e = pss_io::write_file_atomically(&missing, b"{}").unwrap_err();
    assert!(e.to_string().contains("no/such/report.json"), "{e}");
}

#[test]
fn non_finite_vertices_dropped_or_rejected() {
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\nnan 0 0\n1 inf 1\n";
    let l = read_bytes::<f64>(text.as_bytes(), Format::Ply).unwrap();
    assert_eq!((l.model.points.len(), l.info.dropped_non_finite), (1, 2));
    let with_faces = text.replace(
        "end_header",
        "element face 1\nproperty list uchar int vertex_indices\nend_header",
    ) + "3 0 1 2\n";
    let e = err(with_faces.as_bytes(), Format::Ply);
    assert!(
        e.starts_with("line 11: vertex 1 has a NaN or infinite value"),
        "{e}"
    );
}

/// The same content in all three PLY encodings, with unusual types, an unknown element
/// with lists, an unknown list on the vertices and extra face properties.
#[test]
fn every_ply_encoding_skips_unknown_elements() {
    let header = |enc: &str| {
        format!(
            "ply\nformat {enc} 1.0\nelement vertex 2\nproperty double x\nproperty short y\nproperty uint8 z\nproperty list uchar int tags\nproperty float red\nproperty float green\nproperty float blue\nproperty ushort intensity\nelement range_grid 3\nproperty list ushort uint vertex_indices\nelement face 1\nproperty uchar flags\nproperty list uint16 uint32 vertex_index\nproperty float quality\nend_header\n"
        )
    };
    let ascii = header("ascii")
        + "0.5 -2 7 2 9 9 1 0 0.5 300\n-1.25 3 0 0 0 0 1 65535\n1 0\n0\n1 1\n5 3 0 1 1 0.5\n";
    let mut body = Vec::new();
    let mut bin = |big: bool| {
        body.clear();
        macro_rules! put {
            ($v:expr) => {
                if big {
                    body.extend_from_slice(&$v.to_be_bytes())
                } else {
                    body.extend_from_slice(&$v.to_le_bytes())
                }
            };
        }
        put!(0.5f64);
        put!(-2i16);
        put!(7u8);
        put!(2u8);
        put!(9i32);
        put!(9i32);
        put!(1f32);
        put!(0f32);
        put!(0.5f32);
        put!(300u16);
        put!(-1.25f64);
        put!(3i16);
        put!(0u8);
        put!(0u8);
        put!(0f32);
        put!(0f32);
        put!(1f32);
        put!(65535u16);
        put!(1u16);
        put!(0u32);
        put!(0u16);
        put!(1u16);
        put!(1u32);
        put!(5u8);
        put!(3u16);
        put!(0u32);
        put!(1u32);
        put!(1u32);
        put!(0.5f32);
        body.clone()
    };
    let le = [header("binary_little_endian").into_bytes(), bin(false)].concat();
    let be = [header("binary_big_endian").into_bytes(), bin(true)].concat();
    let read = |b: &[u8]| read_bytes::<f64>(b, Format::Ply).unwrap_or_else(|e| panic!("{e}"));
    let a = read(ascii.as_bytes());
    assert_eq!(a.model.points.positions()[1], Point3::new(-1.25, 3.0, 0.0));
    assert_eq!(
        a.model.points.colors().unwrap(),
        &[[255, 0, 128], [0, 0, 255]]
    );
    assert_eq!(
        a.model.points.scalar("intensity"),
        Some(&[300.0, 65535.0][..])
    );
    assert_eq!(a.model.faces.get(0), Some(&[0, 1, 1][..]));
    assert_eq!(
        a.info.skipped_elements,
        vec!["vertex.tags".to_string(), "range_grid".to_string()]
    );
    for (name, bytes) in [("le", le), ("be", be)] {
        let b = read(&bytes);
        assert_eq!(b.model, a.model, "{name}");
        assert_eq!(b.info.skipped_elements, a.info.skipped_elements);
    }
}

#[test]
fn progress_reaches_the_total() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.xyz");
    let text: String = (0..100_000).map(|i| format!("{i} 0 0\n")).collect();
    std::fs::write(&path, &text).unwrap();
    let mut seen = Vec::new();
    let l = pss_io::read_with_progress::<f32>(&path, &mut |d, t| seen.push((d, t))).unwrap();
    assert_eq!(l.model.points.len(), 100_000);
    assert!(seen.len() > 5, "{seen:?}");
    assert_eq!(
        *seen.last().unwrap(),
        (text.len() as u64, text.len() as u64)
    );
}

#[test]
fn las_and_laz_read_with_the_las_crate() {
    for compressed in [false, true] {
        let mut builder = las::Builder::from((1, 2));
        builder.point_format = las::point::Format::new(3).unwrap();
        builder.point_format.is_compressed = compressed;
        let bytes = {
            let mut w = las::Writer::new(
                std::io::Cursor::new(Vec::new()),
                builder.into_header().unwrap(),
            )
            .unwrap();
            for i in 0..1000 {
                w.write_point(las::Point {
                    x: i as f64 * 0.01,
                    y: -(i as f64) * 0.02,
                    z: 3.0,
                    intensity: i as u16,
                    color: Some(las::Color::new(0x1200, 0x3400, 0xff00)),
                    gps_time: Some(0.0),
                    ..Default::default()
                })
                .unwrap();
            }
            w.into_inner().unwrap().into_inner()
        };
        let l = read_bytes::<f64>(&bytes, Format::Las).unwrap();
        assert_eq!(l.info.encoding, if compressed { "laz" } else { "las" });
        assert_eq!(l.model.points.len(), 1000);
        assert!((l.model.points.positions()[999] - Point3::new(9.99, -19.98, 3.0)).norm() < 1e-9);
        assert_eq!(l.model.points.colors().unwrap()[5], [0x12, 0x34, 0xff]);
        assert_eq!(l.model.points.scalar("intensity").unwrap()[7], 7.0);
        // Truncated: an error, not a panic.
        assert!(read_bytes::<f64>(&bytes[..bytes.len() - 100], Format::Las).is_err());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(if compressed { "a.laz" } else { "a.las" });
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(read::<f32>(&path).unwrap().model.points.len(), 1000);
    }
}

/// A LAS (or LAZ) of 10 points of format 3 (34-byte records), written by the `las` crate.
fn ten_point_las(compressed: bool) -> Vec<u8> {
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(3).unwrap();
    builder.point_format.is_compressed = compressed;
    let mut w = las::Writer::new(
        std::io::Cursor::new(Vec::new()),
        builder.into_header().unwrap(),
    )
    .unwrap();
    for i in 0..10 {
        w.write_point(las::Point {
            x: i as f64 * 0.01,
            color: Some(las::Color::new(0, 0, 0)),
            gps_time: Some(0.0),
            ..Default::default()
        })
        .unwrap();
    }
    w.into_inner().unwrap().into_inner()
}

#[test]
fn truncated_las_says_what_is_missing() {
    let las = ten_point_las(false);
    // The points start at byte 227 (the LAS 1.2 header), 34 bytes each.
    assert_eq!(las.len(), 227 + 10 * 34);
    // Cut inside the first record: no whole position (was the std library's "failed to
    // fill whole buffer").
    for cut in [227, 240, 260] {
        assert_eq!(
            err(&las[..cut], Format::Las),
            format!(
                "byte {cut}: the file ends before its first point record (10 declared, 34 bytes each from byte 227): no whole position"
            )
        );
    }
    // Cut inside the last record.
    assert_eq!(
        err(&las[..las.len() - 1], Format::Las),
        format!(
            "byte {}: point 9 of 10: unexpected end of file (only 9 whole point records)",
            las.len() - 1
        )
    );
    // Before the points.
    assert!(err(&las[..100], Format::Las).contains("past the end of the file"));
    // LAZ: the decoder's own words, under ours.
    let laz = ten_point_las(true);
    let e = err(&laz[..laz.len() - 5], Format::Las);
    assert!(
        e.contains("compressed (LAZ) point data ends early or is damaged"),
        "{e}"
    );
}
