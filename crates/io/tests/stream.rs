//! Chunked reads and writes give what whole-file reads and writes give: the same points,
//! the same bytes, the same errors.

mod common;

use std::path::Path;

use pss_core::{Point3, PointCloud, Polygons, Real, Vector3};
use pss_io::stream::{PointChunkWriter, PointChunks};
use pss_io::{Model, PcdEncoding, PlyEncoding, WriteOptions};

/// A cloud of `n` points with normals and a scalar, with irregular values.
fn cloud(n: usize) -> PointCloud<f64> {
    let positions = (0..n)
        .map(|i| {
            let t = i as f64 * 0.7361;
            Point3::new(t.sin() * 3.1, (t * 1.3).cos() + 1e4, t * 1e-3 - 2.0)
        })
        .collect();
    let mut c = PointCloud::new(positions).unwrap();
    let normals = (0..n)
        .map(|i| Vector3::new((i as f64).cos(), (i as f64).sin(), 0.25).normalize())
        .collect();
    c.set_normals(Some(normals)).unwrap();
    c
}

fn chunks_of(path: &Path, max: usize) -> (PointCloud<f64>, usize, usize) {
    let mut reader = PointChunks::<f64>::open(path).unwrap();
    let (mut positions, mut normals, mut count) = (Vec::new(), Vec::new(), 0);
    while let Some(chunk) = reader.next_chunk(max).unwrap() {
        positions.extend_from_slice(chunk.positions());
        normals.extend_from_slice(chunk.normals().unwrap());
        count += 1;
    }
    let mut c = PointCloud::new(positions).unwrap();
    c.set_normals(Some(normals)).unwrap();
    (c, count, reader.dropped_non_finite())
}

#[test]
fn chunked_reads_equal_whole_reads() {
    let dir = tempfile::tempdir().unwrap();
    let model = Model {
        points: cloud(10_007),
        faces: Polygons::new(),
    };
    for name in ["a.ply", "a.xyz"] {
        let path = dir.path().join(name);
        pss_io::write(&path, &model, &WriteOptions::default()).unwrap();
        let whole = pss_io::read::<f64>(&path).unwrap().model.points;
        for max in [1, 999, 4096, 1 << 20] {
            let (chunked, count, dropped) = chunks_of(&path, max);
            assert_eq!(chunked.positions(), whole.positions(), "{name} at {max}");
            assert_eq!(chunked.normals(), whole.normals(), "{name} at {max}");
            assert_eq!(dropped, 0);
            if name.ends_with("ply") {
                assert_eq!(count, 10_007usize.div_ceil(max), "{name} at {max}");
            }
        }
    }
}

#[test]
fn non_finite_points_are_dropped_and_counted_as_whole_reads_drop_them() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.xyz");
    let mut text = String::new();
    for i in 0..5000 {
        if i % 997 == 3 {
            text.push_str("nan 1 2\n");
        } else {
            text.push_str(&format!("{i} {} 0.5\n", i as f64 * 0.25));
        }
    }
    std::fs::write(&path, text).unwrap();
    let whole = pss_io::read::<f64>(&path).unwrap();
    let mut reader = PointChunks::<f64>::open(&path).unwrap();
    let mut positions = Vec::new();
    while let Some(chunk) = reader.next_chunk(100).unwrap() {
        positions.extend_from_slice(chunk.positions());
    }
    assert_eq!(positions, whole.model.points.positions());
    assert_eq!(reader.dropped_non_finite(), whole.info.dropped_non_finite);
    assert_eq!(reader.dropped_non_finite(), 6);
}

#[test]
fn a_bad_line_in_a_late_chunk_names_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.xyz");
    let mut text = String::new();
    for i in 0..20_000 {
        text.push_str(&format!("{i} 1 2\n"));
    }
    text.push_str("1 2 oops\n");
    std::fs::write(&path, text).unwrap();
    let whole = pss_io::read::<f64>(&path).unwrap_err().to_string();
    let mut reader = PointChunks::<f64>::open(&path).unwrap();
    let err = loop {
        match reader.next_chunk(1000) {
            Ok(Some(_)) => {}
            Ok(None) => panic!("the bad line was read"),
            Err(e) => break e.to_string(),
        }
    };
    assert_eq!(err, whole);
    assert!(err.contains("line 20001"), "{err}");
}

#[test]
fn a_ply_that_ends_early_is_an_error_at_its_end() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.ply");
    let model = Model {
        points: cloud(3000),
        faces: Polygons::new(),
    };
    pss_io::write(&path, &model, &WriteOptions::default()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 100]).unwrap();
    let mut reader = PointChunks::<f64>::open(&path).unwrap();
    let err = loop {
        match reader.next_chunk(1000) {
            Ok(Some(_)) => {}
            Ok(None) => panic!("the cut was not seen"),
            Err(e) => break e.to_string(),
        }
    };
    assert!(
        err.contains("the file ends here") && err.contains(&format!("byte {}", bytes.len() - 100)),
        "{err}"
    );
}

#[test]
fn chunked_writes_equal_whole_writes_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let mut points = cloud(5003);
    let values: Vec<f64> = (0..5003).map(|i| i as f64 * 0.5).collect();
    points.set_scalar("k1", values).unwrap();
    for (name, encoding) in [
        ("w.ply", PlyEncoding::BinaryLittleEndian),
        ("w.ply", PlyEncoding::Ascii),
        ("w.xyz", PlyEncoding::default()),
    ] {
        let options = WriteOptions {
            ply_encoding: encoding,
            ..Default::default()
        };
        let mut model = Model {
            points: points.clone(),
            faces: Polygons::new(),
        };
        let scalars = if name.ends_with("xyz") {
            model.points = cloud(5003);
            vec![]
        } else {
            vec!["k1".to_string()]
        };
        let whole = dir.path().join(format!("whole-{name}"));
        pss_io::write(&whole, &model, &options).unwrap();
        let chunked = dir.path().join(format!("chunked-{name}"));
        let mut template = PointCloud::<f64>::new(vec![]).unwrap();
        template.set_normals(Some(vec![])).unwrap();
        for name in &scalars {
            template.set_scalar(name, vec![]).unwrap();
        }
        let mut w = PointChunkWriter::create::<f64>(&chunked, 5003, &template, &options).unwrap();
        let mut start = 0;
        for size in [1, 2000, 3000, 2] {
            let end = (start + size).min(5003);
            let mut part = PointCloud::new(model.points.positions()[start..end].to_vec()).unwrap();
            part.set_normals(Some(model.points.normals().unwrap()[start..end].to_vec()))
                .unwrap();
            for s in model.points.scalars() {
                part.set_scalar(&s.name, s.values[start..end].to_vec())
                    .unwrap();
            }
            w.write(&part).unwrap();
            start = end;
        }
        w.finish().unwrap();
        assert_eq!(
            std::fs::read(&whole).unwrap(),
            std::fs::read(&chunked).unwrap(),
            "{name} {encoding:?}"
        );
    }
}

#[test]
fn an_unfinished_chunked_write_leaves_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("keep.xyz");
    std::fs::write(&path, "1 2 3\n").unwrap();
    let template = PointCloud::<f64>::new(vec![]).unwrap();
    let mut w =
        PointChunkWriter::create::<f64>(&path, 10, &template, &WriteOptions::default()).unwrap();
    w.write(&PointCloud::new(vec![Point3::new(0.0, 0.0, 0.0); 4]).unwrap())
        .unwrap();
    let err = w.finish().unwrap_err().to_string();
    assert!(err.contains("4 of the 10 points"), "{err}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "1 2 3\n");
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "the temporary file was not removed");
}

/// Every chunk of `path`, of at most `max` points each, appended, with the number of
/// chunks and the points dropped; the first error (of the opening or of a chunk) as text.
/// Every chunk carries the attributes of the first.
fn read_in_chunks<S: Real>(
    path: &Path,
    max: usize,
) -> Result<(PointCloud<S>, usize, usize), String> {
    let mut reader = PointChunks::<S>::open(path).map_err(|e| e.to_string())?;
    let mut all: Option<PointCloud<S>> = None;
    let mut count = 0;
    while let Some(chunk) = reader.next_chunk(max).map_err(|e| e.to_string())? {
        assert!(
            chunk.len() <= max,
            "a chunk of {} points for {max}",
            chunk.len()
        );
        count += 1;
        match &mut all {
            None => all = Some(chunk),
            Some(a) => {
                assert_eq!(a.attribute_names(), chunk.attribute_names());
                a.append(&chunk);
            }
        }
    }
    let all = all.unwrap_or_else(|| PointCloud::new(Vec::new()).unwrap());
    Ok((all, count, reader.dropped_non_finite()))
}

/// The bits of every value of `c`: attribute by attribute, in order.
fn bits<S: Real>(c: &PointCloud<S>) -> Vec<(String, Vec<u64>)> {
    let b = |v: S| v.as_f64().to_bits();
    let mut out = vec![(
        "positions".to_string(),
        c.positions()
            .iter()
            .flat_map(|p| [b(p.x), b(p.y), b(p.z)])
            .collect(),
    )];
    if let Some(n) = c.normals() {
        let v = n.iter().flat_map(|n| [b(n.x), b(n.y), b(n.z)]).collect();
        out.push(("normals".to_string(), v));
    }
    if let Some(k) = c.colors() {
        let v = k.iter().flat_map(|k| k.map(u64::from)).collect();
        out.push(("colours".to_string(), v));
    }
    if let Some(k) = c.confidence() {
        out.push(("confidence".to_string(), k.iter().map(|&v| b(v)).collect()));
    }
    for a in c.scalars() {
        out.push((a.name.clone(), a.values.iter().map(|&v| b(v)).collect()));
    }
    out
}

/// Reads `path` whole and in chunks of each size, and checks that the chunks hold the
/// whole read's points to the bit, that each chunk is full but the last (none dropped),
/// and that the counts agree.
fn assert_chunks_equal_whole<S: Real>(path: &Path, sizes: &[usize]) {
    let whole = pss_io::read::<S>(path).unwrap();
    let points = &whole.model.points;
    for &max in sizes {
        let (chunked, count, dropped) =
            read_in_chunks::<S>(path, max).unwrap_or_else(|e| panic!("{e}"));
        let what = format!("{} in chunks of {max}", path.display());
        assert_eq!(
            chunked.attribute_names(),
            points.attribute_names(),
            "{what}"
        );
        assert!(bits(&chunked) == bits(points), "{what}: other values");
        assert_eq!(dropped, whole.info.dropped_non_finite, "{what}");
        let reader = PointChunks::<S>::open(path).unwrap();
        let declared = (points.len() + dropped) as u64;
        assert_eq!(reader.declared_points(), Some(declared), "{what}");
        assert!(reader.left_out().is_empty(), "{what}");
        assert_eq!(reader.has_normals(), points.normals().is_some(), "{what}");
        if dropped == 0 {
            assert_eq!(count, points.len().div_ceil(max), "{what}");
        }
    }
}

/// The first error of a chunked read of `path` in chunks of `max`, and that of a whole read.
fn errors_of(path: &Path, max: usize) -> (String, String) {
    let chunked = read_in_chunks::<f64>(path, max)
        .err()
        .unwrap_or_else(|| panic!("{}: read in chunks of {max} without error", path.display()));
    let whole = pss_io::read::<f64>(path).unwrap_err().to_string();
    (chunked, whole)
}

/// A cloud of `n` points with every attribute PCD holds: normals, colours, confidence and
/// a scalar.
fn full_cloud(n: usize) -> PointCloud<f64> {
    let mut c = cloud(n);
    c.set_colors(Some(
        (0..n)
            .map(|i| [(i * 7) as u8, (i * 13 + 5) as u8, (255 - i % 256) as u8])
            .collect(),
    ))
    .unwrap();
    c.set_confidence(Some((0..n).map(|i| 1.0 / (1.0 + i as f64)).collect()))
        .unwrap();
    c.set_scalar("k1", (0..n).map(|i| (i as f64 * 0.37).exp2()).collect())
        .unwrap();
    c
}

fn write_pcd(path: &Path, points: PointCloud<f64>, encoding: PcdEncoding) {
    let model = Model {
        points,
        faces: Polygons::new(),
    };
    let options = WriteOptions {
        pcd_encoding: encoding,
        ..Default::default()
    };
    pss_io::write(path, &model, &options).unwrap();
}

const ENCODINGS: [(PcdEncoding, &str); 3] = [
    (PcdEncoding::Ascii, "ascii"),
    (PcdEncoding::Binary, "binary"),
    (PcdEncoding::BinaryCompressed, "compressed"),
];

#[test]
fn pcd_chunked_reads_equal_whole_reads_to_the_bit() {
    let dir = tempfile::tempdir().unwrap();
    let n = 1003;
    for (encoding, name) in ENCODINGS {
        for (points, kind) in [(full_cloud(n), "full"), (cloud(n), "normals")] {
            let path = dir.path().join(format!("{kind}-{name}.pcd"));
            write_pcd(&path, points.clone(), encoding);
            assert_chunks_equal_whole::<f64>(&path, &[1, 7, 1000, n, n + 10, 1 << 20]);
            assert_chunks_equal_whole::<f32>(&path, &[7, n + 10]);
            let (chunked, _, _) = read_in_chunks::<f64>(&path, 7).unwrap();
            if encoding != PcdEncoding::Ascii {
                // Binary PCD of f64 holds the values themselves.
                assert!(bits(&chunked) == bits(&points), "{kind} {name}");
            }
        }
    }
}

/// A PCD of `n` points of `float` x y z, padding, an `intensity` and a field of three
/// values, every 97th x NaN and every 101st intensity infinite (the two meet at none of
/// the first 9797).
fn pcd_with_non_finite(n: usize, encoding: &str) -> Vec<u8> {
    let mut out = format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z _ intensity h\nSIZE 4 4 4 4 4 2\n\
TYPE F F F U F U\nCOUNT 1 1 1 1 1 3\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n\
POINTS {n}\nDATA {encoding}\n"
    )
    .into_bytes();
    for i in 0..n {
        let x = if i % 97 == 5 {
            f32::NAN
        } else {
            i as f32 * 0.25
        };
        let intensity = if i % 101 == 9 {
            f32::INFINITY
        } else {
            i as f32
        };
        let (y, z) = (-(i as f32) / 3.0, 1.5f32);
        let h = [i as u16, 7, u16::MAX - i as u16];
        if encoding == "ascii" {
            out.extend_from_slice(
                format!("{x} {y} {z} 0 {intensity} {} {} {}\n", h[0], h[1], h[2]).as_bytes(),
            );
        } else {
            for v in [x, y, z] {
                out.extend_from_slice(&v.to_le_bytes());
            }
            out.extend_from_slice(&0u32.to_le_bytes());
            out.extend_from_slice(&intensity.to_le_bytes());
            for v in h {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    out
}

#[test]
fn pcd_non_finite_points_are_dropped_as_whole_reads_drop_them() {
    let dir = tempfile::tempdir().unwrap();
    for encoding in ["ascii", "binary"] {
        let path = dir.path().join(format!("nan-{encoding}.pcd"));
        std::fs::write(&path, pcd_with_non_finite(2000, encoding)).unwrap();
        assert_chunks_equal_whole::<f64>(&path, &[1, 7, 2000, 5000]);
        let whole = pss_io::read::<f64>(&path).unwrap();
        // 21 NaN x (i = 5, 102, ...), 20 infinite intensities (i = 9, 110, ...).
        assert_eq!(whole.info.dropped_non_finite, 21 + 20, "{encoding}");
        let names = whole.model.points.attribute_names();
        assert_eq!(names, ["intensity", "h_0", "h_1", "h_2"], "{encoding}");
        let (_, _, dropped) = read_in_chunks::<f64>(&path, 7).unwrap();
        assert_eq!(dropped, 41, "{encoding}");
    }
}

#[test]
fn the_depth_sensor_pcd_of_the_shared_data_reads_the_same_in_chunks() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let path = data.join("points/milk.pcd");
    assert_chunks_equal_whole::<f32>(&path, &[1, 7, 1 << 20]);
    assert_chunks_equal_whole::<f64>(&path, &[4096]);
    let (points, _, dropped) = read_in_chunks::<f32>(&path, 1000).unwrap();
    assert_eq!(points.len() + dropped, 13704);
}

#[test]
fn a_truncated_pcd_fails_in_chunks_with_the_whole_reads_error() {
    let dir = tempfile::tempdir().unwrap();
    let n = 1003;
    for (encoding, name) in ENCODINGS {
        let path = dir.path().join(format!("cut-{name}.pcd"));
        write_pcd(&path, full_cloud(n), encoding);
        let bytes = std::fs::read(&path).unwrap();
        let cut = match encoding {
            // Three whole lines short.
            PcdEncoding::Ascii => {
                let mut end = bytes.len() - 1;
                for _ in 0..3 {
                    end = bytes[..end].iter().rposition(|&b| b == b'\n').unwrap();
                }
                end + 1
            }
            // Inside the last record, or the compressed block.
            _ => bytes.len() - 5,
        };
        std::fs::write(&path, &bytes[..cut]).unwrap();
        for max in [1, 7, 1 << 20] {
            let (chunked, whole) = errors_of(&path, max);
            assert_eq!(chunked, whole, "{name} in chunks of {max}");
            assert!(chunked.contains("cut-"), "{chunked}");
            let expected = match encoding {
                PcdEncoding::Ascii => "point 1000 of 1003: unexpected end of file",
                PcdEncoding::Binary => "point 1002 of 1003: unexpected end of file",
                PcdEncoding::BinaryCompressed => "runs past the end of the file",
            };
            assert!(chunked.contains(expected), "{name}: {chunked}");
            let place = if encoding == PcdEncoding::Ascii {
                ": line "
            } else {
                ": byte "
            };
            assert!(chunked.contains(place), "{name}: {chunked}");
        }
    }
}

#[test]
fn a_bad_value_or_bad_text_in_a_late_pcd_line_fails_as_the_whole_read_does() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("late.pcd");
    write_pcd(&path, cloud(3000), PcdEncoding::Ascii);
    let text = std::fs::read_to_string(&path).unwrap();
    let header_lines = text.lines().take_while(|l| !l.starts_with("DATA")).count() + 1;
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[header_lines + 2500] = lines[header_lines + 2500].replacen(' ', " oops ", 1);
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    for max in [1, 7, 1 << 20] {
        let (chunked, whole) = errors_of(&path, max);
        assert_eq!(chunked, whole);
        assert!(
            chunked.contains(&format!("line {}", header_lines + 2501)),
            "{chunked}"
        );
    }
    // Not UTF-8 after the last point: the whole read refuses it, and so do the chunks.
    write_pcd(&path, cloud(30), PcdEncoding::Ascii);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes.extend_from_slice(b"\n\xff\n");
    std::fs::write(&path, &bytes).unwrap();
    let (chunked, whole) = errors_of(&path, 7);
    assert_eq!(chunked, whole);
    assert!(chunked.contains("not valid UTF-8"), "{chunked}");
}

/// A LAS or LAZ of `n` points of format 3 (colour, GPS time) or 0, written by the `las`
/// crate, with coordinates `scale` apart (x from 0, y down, z in a wave).
fn las_file(n: usize, compressed: bool, format: u8, scale: f64) -> Vec<u8> {
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(format).unwrap();
    builder.point_format.is_compressed = compressed;
    for t in [
        &mut builder.transforms.x,
        &mut builder.transforms.y,
        &mut builder.transforms.z,
    ] {
        t.scale = scale;
    }
    let mut w = las::Writer::new(
        std::io::Cursor::new(Vec::new()),
        builder.into_header().unwrap(),
    )
    .unwrap();
    for i in 0..n {
        let has_color = format == 3;
        w.write_point(las::Point {
            x: i as f64 * scale,
            y: -(i as f64) * 2.0 * scale,
            z: ((i as f64 * 0.1).sin() * 1000.0).round() * scale,
            intensity: (i * 37 % 65536) as u16,
            color: has_color
                .then(|| las::Color::new((i * 257) as u16, (i * 1031 % 65536) as u16, 0xff00)),
            gps_time: has_color.then_some(i as f64),
            ..Default::default()
        })
        .unwrap();
    }
    w.into_inner().unwrap().into_inner()
}

#[test]
fn las_and_laz_chunked_reads_equal_whole_reads_to_the_bit() {
    let dir = tempfile::tempdir().unwrap();
    let n = 5003;
    for compressed in [false, true] {
        for format in [3, 0] {
            let name = format!("f{format}.{}", if compressed { "laz" } else { "las" });
            let path = dir.path().join(&name);
            std::fs::write(&path, las_file(n, compressed, format, 0.001)).unwrap();
            assert_chunks_equal_whole::<f64>(&path, &[1, 7, 4096, n, n + 10, 1 << 20]);
            assert_chunks_equal_whole::<f32>(&path, &[7, 1 << 20]);
            let (chunked, _, _) = read_in_chunks::<f64>(&path, 7).unwrap();
            assert_eq!(chunked.colors().is_some(), format == 3, "{name}");
            assert_eq!(chunked.scalar("intensity").unwrap()[100], 3700.0);
        }
    }
}

#[test]
fn las_points_past_f32_are_dropped_in_chunks_as_whole_reads_drop_them() {
    let dir = tempfile::tempdir().unwrap();
    // Coordinates 1e38 apart, finite in f64: every point but the first, at the origin, has
    // one past f32's range (z from 1e40).
    let path = dir.path().join("huge.las");
    std::fs::write(&path, las_file(20, false, 0, 1e38)).unwrap();
    assert_chunks_equal_whole::<f32>(&path, &[1, 7, 100]);
    let (points, _, dropped) = read_in_chunks::<f32>(&path, 7).unwrap();
    assert_eq!((points.len(), dropped), (1, 19));
    assert_chunks_equal_whole::<f64>(&path, &[1, 7]);
}

#[test]
fn a_truncated_las_or_laz_fails_in_chunks_with_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let las = las_file(1000, false, 3, 0.001);
    // The points start at byte 227 (the LAS 1.2 header), 34 bytes each.
    assert_eq!(las.len(), 227 + 1000 * 34);
    let path = dir.path().join("cut.las");
    std::fs::write(&path, &las[..las.len() - 1]).unwrap();
    for max in [1, 7, 1 << 20] {
        let (chunked, whole) = errors_of(&path, max);
        assert_eq!(chunked, whole);
        assert!(
            chunked.contains(&format!(
                "cut.las: byte {}: point 999 of 1000: unexpected end of file (only 999 whole point records)",
                las.len() - 1
            )),
            "{chunked}"
        );
    }
    std::fs::write(&path, &las[..240]).unwrap();
    let (chunked, whole) = errors_of(&path, 7);
    assert_eq!(chunked, whole);
    assert!(chunked.contains("no whole position"), "{chunked}");
    // LAZ: the decoder's own words, under ours, wherever the cut is seen.
    let laz = las_file(1000, true, 3, 0.001);
    let path = dir.path().join("cut.laz");
    for cut in [laz.len() - 5, laz.len() / 2] {
        std::fs::write(&path, &laz[..cut]).unwrap();
        for max in [1, 7, 1 << 20] {
            let (chunked, whole) = errors_of(&path, max);
            for e in [&chunked, &whole] {
                assert!(
                    e.contains("cut.laz: byte ") && e.contains("ends early or is damaged"),
                    "{e}"
                );
            }
        }
    }
}

#[test]
fn a_binary_pcd_cut_while_it_is_read_in_chunks_fails_where_it_ends() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shrinks.pcd");
    write_pcd(&path, full_cloud(1003), PcdEncoding::Binary);
    let len = std::fs::metadata(&path).unwrap().len();
    let mut reader = PointChunks::<f64>::open(&path).unwrap();
    // Cut after the opening checked the length: the chunks find the end where it is.
    std::fs::OpenOptions::new()
        .write(true)
        .open(&path)
        .unwrap()
        .set_len(len - 5)
        .unwrap();
    let err = loop {
        match reader.next_chunk(7) {
            Ok(Some(_)) => {}
            Ok(None) => panic!("the cut was not seen"),
            Err(e) => break e.to_string(),
        }
    };
    assert_eq!(err, pss_io::read::<f64>(&path).unwrap_err().to_string());
    assert!(
        err.contains("point 1002 of 1003: unexpected end of file"),
        "{err}"
    );
}

#[test]
fn a_chunked_reader_can_move_to_another_thread() {
    fn send<T: Send>() {}
    send::<PointChunks<f64>>();
    send::<PointChunks<f32>>();
}

#[test]
fn a_las_chunk_larger_than_a_decoding_batch_equals_the_whole_read() {
    // 130 000 records of 34 bytes: more than the 4 MiB a batch decodes.
    let dir = tempfile::tempdir().unwrap();
    for compressed in [false, true] {
        let path = dir
            .path()
            .join(if compressed { "big.laz" } else { "big.las" });
        std::fs::write(&path, las_file(130_000, compressed, 3, 0.001)).unwrap();
        assert_chunks_equal_whole::<f64>(&path, &[125_000, 1 << 20]);
    }
}
