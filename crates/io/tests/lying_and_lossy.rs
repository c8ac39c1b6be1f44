//! Files that hold more than their header declares are read as declared, with the surplus
//! reported ([`FileInfo::surplus`]); what a format would leave out of a model is listed
//! ([`pss_io::lost_in`]); a target is checked before any work ([`pss_io::check_target`]).

use pss_core::{Point3, PointCloud, Polygons};
use pss_io::{Format, Model, PlyEncoding, WriteOptions, check_target, lost_in, read_bytes};

const HEADER3: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n";

#[test]
fn a_ply_that_declares_fewer_vertices_than_it_holds_reports_the_rest() {
    let text = format!("{HEADER3}0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\n");
    let l = read_bytes::<f64>(text.as_bytes(), Format::Ply).unwrap();
    assert_eq!(l.model.points.len(), 3, "read as declared");
    let surplus = l.info.surplus.expect("the two extra vertices are reported");
    // The first line not read is line 11 (7 header lines, 3 vertices).
    assert!(surplus.contains("line 11"), "{surplus}");
    // Blank lines and a missing final newline are no surplus.
    for clean in [
        format!("{HEADER3}0 0 0\n1 0 0\n0 1 0\n"),
        format!("{HEADER3}0 0 0\n1 0 0\n0 1 0"),
        format!("{HEADER3}0 0 0\n1 0 0\n0 1 0\n\n  \n"),
    ] {
        let l = read_bytes::<f64>(clean.as_bytes(), Format::Ply).unwrap();
        assert_eq!(l.info.surplus, None, "{clean:?}");
    }
}

#[test]
fn bytes_after_a_binary_ply_are_reported_with_their_offset() {
    let cloud = PointCloud::new(vec![Point3::new(1.0f32, 2.0, 3.0); 4]).unwrap();
    let model = Model::from_points(cloud);
    let mut bytes = Vec::new();
    let options = WriteOptions {
        ply_encoding: PlyEncoding::BinaryLittleEndian,
        ..WriteOptions::default()
    };
    pss_io::write_to(&mut bytes, Format::Ply, &model, &options).unwrap();
    let clean = read_bytes::<f32>(&bytes, Format::Ply).unwrap();
    assert_eq!(clean.info.surplus, None);
    let end = bytes.len();
    bytes.extend_from_slice(b"garbage!");
    let l = read_bytes::<f32>(&bytes, Format::Ply).unwrap();
    assert_eq!(l.model.points.len(), 4);
    let surplus = l.info.surplus.expect("the garbage is reported");
    assert!(
        surplus.contains("8 bytes") && surplus.contains(&format!("byte {end}")),
        "{surplus}"
    );
}

#[test]
fn lines_after_an_off_s_faces_are_reported() {
    let off = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n";
    let l = read_bytes::<f64>(off.as_bytes(), Format::Off).unwrap();
    assert_eq!(l.model.faces.len(), 1);
    let surplus = l.info.surplus.expect("the second face is reported");
    assert!(surplus.contains("line 7"), "{surplus}");
    // Comments after the faces are not data.
    let commented = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n# the end\n";
    let l = read_bytes::<f64>(commented.as_bytes(), Format::Off).unwrap();
    assert_eq!(l.info.surplus, None);
    // A negative index says so.
    let negative = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n";
    let e = read_bytes::<f64>(negative.as_bytes(), Format::Off)
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 6") && e.contains("-1 is negative"), "{e}");
}

#[test]
fn lost_in_lists_what_each_format_cannot_hold() {
    let mut cloud = PointCloud::new(vec![Point3::new(0.0f64, 0.0, 0.0); 3]).unwrap();
    cloud.set_colors(Some(vec![[1, 2, 3]; 3])).unwrap();
    cloud.set_confidence(Some(vec![1.0; 3])).unwrap();
    cloud.set_scalar("k1", vec![0.5; 3]).unwrap();
    let mut faces = Polygons::new();
    faces.push(&[0, 1, 2]);
    let model = Model {
        points: cloud,
        faces,
    };
    assert!(lost_in(Format::Ply, &model).is_empty());
    assert_eq!(lost_in(Format::Pcd, &model), ["1 faces"]);
    assert_eq!(
        lost_in(Format::Off, &model),
        ["the confidence", "the scalar k1"]
    );
    assert_eq!(lost_in(Format::Obj, &model), lost_in(Format::Off, &model));
    assert_eq!(
        lost_in(Format::Xyz, &model),
        ["1 faces", "the colours", "the confidence", "the scalar k1"]
    );
    // And what is listed is indeed not in the file: XYZ read back has only positions.
    let mut bytes = Vec::new();
    pss_io::write_to(&mut bytes, Format::Xyz, &model, &WriteOptions::default()).unwrap();
    let back = read_bytes::<f64>(&bytes, Format::Xyz).unwrap();
    assert!(back.model.faces.is_empty() && back.model.points.colors().is_none());
}

#[test]
fn targets_are_checked_without_leaving_anything() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(
        check_target(&dir.path().join("a.ply")).unwrap(),
        Format::Ply
    );
    let e = |p: &std::path::Path| check_target(p).unwrap_err().to_string();
    let unknown = e(&dir.path().join("a.foo"));
    assert!(
        unknown.contains("a.foo") && unknown.contains("extension"),
        "{unknown}"
    );
    let las = e(&dir.path().join("a.las"));
    assert!(las.contains("cannot write"), "{las}");
    let missing = e(&dir.path().join("no/such/a.ply"));
    assert!(missing.contains("does not exist"), "{missing}");
    let folder = dir.path().join("f.ply");
    std::fs::create_dir(&folder).unwrap();
    assert!(e(&folder).contains("folder"));
    // The probe file is gone: only the folder made above is left.
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
    assert_eq!(pss_io::remove_pending_temporaries(), 0);
}
