//! Chunked reads and writes give what whole-file reads and writes give: the same points,
//! the same bytes, the same errors.

use std::path::Path;

use pss_core::{Point3, PointCloud, Polygons, Vector3};
use pss_io::stream::{PointChunkWriter, PointChunks};
use pss_io::{Model, PlyEncoding, WriteOptions};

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
