//! The readers against files written by something other than pss-io: each file's bytes are
//! composed by hand here (headers as literal text, binary bodies from `to_le_bytes` /
//! `to_be_bytes`), in the layouts other tools write (PLY with `float`/`uchar`/`int` types,
//! extra properties and comments, OFF with comments, OBJ with `v/vt/vn` corners and negative
//! indices, PCD ascii as PCL writes it), and read back against the values put in. This
//! breaks the circle of `roundtrip.rs`, where the reader is checked only against our writer.

// The expected values are parallel arrays indexed by point: an index reads plainer here.
#![allow(clippy::needless_range_loop)]

use pss_io::{Format, read_bytes};

const P: [[f32; 3]; 4] = [
    [0.5, -1.25, 2.0],
    [1.0e3, 0.0, -3.5],
    [-0.125, 7.75, 1.0e-3],
    [2.5, 2.5, -2.5],
];
const N: [[f32; 3]; 4] = [
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.6, 0.8, 0.0],
];
const C: [[u8; 3]; 4] = [[255, 0, 10], [1, 2, 3], [128, 64, 32], [0, 255, 254]];
const Q: [f32; 4] = [0.25, 1.5, -4.0, 9.0];

fn header(format: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment written by hand in a test\nobj_info not pss\n\
         element vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         property float quality\nproperty int flags\n\
         element face 2\nproperty list uchar int vertex_indices\nend_header\n"
    )
}

fn binary_ply(big: bool) -> Vec<u8> {
    let mut b = header(if big {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    })
    .into_bytes();
    let f = |b: &mut Vec<u8>, x: f32| {
        b.extend(if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        })
    };
    let i = |b: &mut Vec<u8>, x: i32| {
        b.extend(if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        })
    };
    for k in 0..4 {
        for x in P[k].iter().chain(&N[k]) {
            f(&mut b, *x);
        }
        b.extend(C[k]);
        f(&mut b, Q[k]);
        i(&mut b, -7 * k as i32);
    }
    // A triangle and a quad.
    b.push(3);
    for v in [0, 1, 2] {
        i(&mut b, v);
    }
    b.push(4);
    for v in [0, 2, 3, 1] {
        i(&mut b, v);
    }
    b
}

fn ascii_ply() -> Vec<u8> {
    let mut s = header("ascii");
    for k in 0..4 {
        let [x, y, z] = P[k];
        let [a, b, c] = N[k];
        let [r, g, bl] = C[k];
        s += &format!(
            "{x} {y} {z} {a} {b} {c} {r} {g} {bl} {} {}\n",
            Q[k],
            -7 * k as i32
        );
    }
    s += "3 0 1 2\n4 0 2 3 1\n";
    s.into_bytes()
}

/// The value a reader should give for `x` written in binary (`text` false: the f32 itself,
/// widened) or as the shortest decimal that names it (`text` true: that decimal read at
/// full precision, as an ASCII reader in f64 reads it; 0.001 stays 0.001, not the f32
/// 0.0010000000474974513).
fn want(x: f32, text: bool) -> f64 {
    if text {
        x.to_string().parse().unwrap()
    } else {
        f64::from(x)
    }
}

fn check_ply(bytes: &[u8], what: &str, text: bool) {
    let loaded = read_bytes::<f64>(bytes, Format::Ply).unwrap_or_else(|e| panic!("{what}: {e}"));
    let cloud = &loaded.model.points;
    assert_eq!(cloud.len(), 4, "{what}");
    for k in 0..4 {
        assert_eq!(
            cloud.positions()[k].coords.as_slice(),
            P[k].map(|x| want(x, text)),
            "{what}: position {k}"
        );
        assert_eq!(
            cloud.normals().expect("normals")[k].as_slice(),
            N[k].map(|x| want(x, text)),
            "{what}: normal {k}"
        );
        assert_eq!(
            cloud.colors().expect("colours")[k],
            C[k],
            "{what}: colour {k}"
        );
    }
    let scalar = |name: &str| {
        cloud
            .scalars()
            .iter()
            .find(|s| s.name == name)
            .unwrap_or_else(|| panic!("{what}: scalar {name} kept"))
            .values
            .clone()
    };
    assert_eq!(scalar("quality"), Q.map(|x| want(x, text)), "{what}");
    assert_eq!(scalar("flags"), [0.0, -7.0, -14.0, -21.0], "{what}");
    let faces: Vec<Vec<u32>> = loaded.model.faces.iter().map(|f| f.to_vec()).collect();
    assert_eq!(faces, [vec![0, 1, 2], vec![0, 2, 3, 1]], "{what}");
}

#[test]
fn ply_written_by_hand_in_three_encodings() {
    check_ply(&binary_ply(false), "binary little-endian", false);
    check_ply(&binary_ply(true), "binary big-endian", false);
    check_ply(&ascii_ply(), "ascii", true);
    // The two binary files differ in every multi-byte value but agree once read.
    assert_ne!(binary_ply(false), binary_ply(true));
}

#[test]
fn off_with_comments_written_by_hand() {
    let text = "OFF\n# a comment before the counts\n4 2 0\n\n# the vertices\n\
                0.5 -1.25 2\n1000 0 -3.5   # trailing comment\n-0.125 7.75 0.001\n2.5 2.5 -2.5\n\
                3 0 1 2\n4 0 2 3 1\n";
    let loaded = read_bytes::<f64>(text.as_bytes(), Format::Off).unwrap();
    let cloud = &loaded.model.points;
    assert_eq!(cloud.len(), 4);
    for k in 0..4 {
        let want = P[k].map(|x| (x as f64 * 1e6).round() / 1e6);
        let got = cloud.positions()[k];
        for a in 0..3 {
            assert!(
                (got[a] - want[a]).abs() < 1e-12,
                "vertex {k}: {got:?} vs {want:?}"
            );
        }
    }
    let faces: Vec<Vec<u32>> = loaded.model.faces.iter().map(|f| f.to_vec()).collect();
    assert_eq!(faces, [vec![0, 1, 2], vec![0, 2, 3, 1]]);
}

#[test]
fn obj_with_texture_and_normal_corners_and_negative_indices() {
    // As a modeller writes it: a material library, a group, texture coordinates, one normal
    // per vertex, corners `v/vt/vn` in the first face and negative (relative) `v//vn` in the
    // second.
    let text = "# exported by hand\nmtllib none.mtl\no thing\n\
                v 0.5 -1.25 2\nv 1000 0 -3.5\nv -0.125 7.75 0.001\nv 2.5 2.5 -2.5\n\
                vt 0 0\nvt 1 0\nvt 0 1\n\
                vn 0 0 1\nvn 1 0 0\nvn 0 -1 0\nvn 0.6 0.8 0\n\
                g part\nusemtl none\ns off\n\
                f 1/1/1 2/2/2 3/3/3\n\
                f -4//-4 -2//-2 -1//-1 -3//-3\n";
    let loaded = read_bytes::<f64>(text.as_bytes(), Format::Obj).unwrap();
    let cloud = &loaded.model.points;
    assert_eq!(cloud.len(), 4);
    let exact: [[f64; 3]; 4] = [
        [0.5, -1.25, 2.0],
        [1000.0, 0.0, -3.5],
        [-0.125, 7.75, 0.001],
        [2.5, 2.5, -2.5],
    ];
    for k in 0..4 {
        assert_eq!(
            cloud.positions()[k].coords.as_slice(),
            exact[k],
            "vertex {k}"
        );
        let n = cloud
            .normals()
            .expect("one normal per vertex, matching indices")[k];
        assert_eq!(
            n.as_slice(),
            [
                [0.0, 0.0, 1.0],
                [1.0, 0.0, 0.0],
                [0.0, -1.0, 0.0],
                [0.6, 0.8, 0.0]
            ][k]
        );
    }
    let faces: Vec<Vec<u32>> = loaded.model.faces.iter().map(|f| f.to_vec()).collect();
    assert_eq!(faces, [vec![0, 1, 2], vec![0, 2, 3, 1]]);
}

#[test]
fn pcd_ascii_as_pcl_writes_it() {
    // PCL's header for PointXYZINormal-like data, with an unorganised WIDTH/HEIGHT and a
    // VIEWPOINT line.
    let text = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n\
                FIELDS x y z normal_x normal_y normal_z intensity\n\
                SIZE 4 4 4 4 4 4 4\nTYPE F F F F F F F\nCOUNT 1 1 1 1 1 1 1\n\
                WIDTH 4\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n\
                0.5 -1.25 2 0 0 1 0.25\n1000 0 -3.5 1 0 0 1.5\n\
                -0.125 7.75 0.001 0 -1 0 -4\n2.5 2.5 -2.5 0.6 0.8 0 9\n";
    let loaded = read_bytes::<f64>(text.as_bytes(), Format::Pcd).unwrap();
    let cloud = &loaded.model.points;
    assert_eq!(cloud.len(), 4);
    for k in 0..4 {
        // Text fields: the decimals read at full precision (as for ASCII PLY).
        assert_eq!(
            cloud.positions()[k].coords.as_slice(),
            P[k].map(|x| want(x, true)),
            "vertex {k}"
        );
        assert_eq!(
            cloud.normals().expect("normals")[k].as_slice(),
            N[k].map(|x| want(x, true))
        );
    }
    let intensity = cloud
        .scalars()
        .iter()
        .find(|s| s.name == "intensity")
        .expect("intensity kept");
    assert_eq!(intensity.values, Q.map(|x| want(x, true)));
}
