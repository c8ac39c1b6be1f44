//! Every file of the shared real data reads with the counts its README gives.

mod common;

use pss_core::spatial::KdTreeIndex;
use pss_core::{Point3, SpatialIndex};
use pss_io::{Format, Loaded, read};

fn load<S: pss_core::Real>(rel: &str) -> Option<Loaded<S>> {
    let path = common::shared_data()?.join(rel);
    Some(read::<S>(&path).unwrap_or_else(|e| panic!("{e}")))
}

#[test]
fn bun_zipper_ascii_with_confidence_and_intensity() {
    let Some(l) = load::<f32>("bunny/bun_zipper.ply") else {
        return;
    };
    assert_eq!(l.info.encoding, "ascii");
    assert_eq!(
        (l.model.points.len(), l.model.faces.len()),
        (35_947, 69_451)
    );
    assert!(l.model.points.confidence().is_some());
    assert_eq!(
        l.model.points.scalar("intensity").map(<[f32]>::len),
        Some(35_947)
    );
    assert_eq!(
        l.model.points.positions()[0],
        Point3::new(-0.0378297, 0.12794, 0.00447467)
    );
    assert!(l.model.faces.all_triangles());
    let l = load::<f64>("bunny/bun_zipper_res2.ply").unwrap();
    assert_eq!((l.model.points.len(), l.model.faces.len()), (8_171, 16_301));
}

#[test]
fn off_models() {
    let Some(l) = load::<f64>("bunny/bunny_closed.off") else {
        return;
    };
    assert_eq!(
        (l.model.points.len(), l.model.faces.len()),
        (37_706, 75_408)
    );
    let b = l.model.points.bounding_box().unwrap();
    assert!(b.extent().max() < 1.1 && b.extent().max() > 0.5, "{b:?}");
    let l = load::<f32>("cad/fandisk.off").unwrap();
    assert_eq!((l.model.points.len(), l.model.faces.len()), (6_475, 12_946));
}

#[test]
fn bun000_meshed_binary_with_normals() {
    let Some(l) = load::<f32>("bunny/bun000_meshed.ply") else {
        return;
    };
    assert_eq!(l.info.encoding, "binary_little_endian");
    assert_eq!(
        (l.model.points.len(), l.model.faces.len()),
        (40_256, 79_312)
    );
    let n = l.model.points.normals().expect("normals");
    // Unit normals, except a few zero ones at isolated vertices (11 in this file).
    assert!(
        n.iter()
            .all(|v| (v.norm() - 1.0).abs() < 1e-3 || v.norm() == 0.0)
    );
    assert_eq!(n.iter().filter(|v| v.norm() == 0.0).count(), 11);
}

#[test]
fn kitten_xyz_with_normals() {
    let Some(l) = load::<f64>("points/kitten.xyz") else {
        return;
    };
    assert_eq!(l.model.points.len(), 5_210);
    assert!(l.model.points.normals().is_some());
    assert_eq!(l.info.format, Format::Xyz);
}

#[test]
fn milk_pcd_binary_compressed() {
    let Some(l) = load::<f32>("points/milk.pcd") else {
        return;
    };
    assert_eq!(l.info.encoding, "binary_compressed");
    let kept = l.model.points.len();
    println!(
        "milk.pcd: {kept} points kept, {} NaN points dropped",
        l.info.dropped_non_finite
    );
    // The capture holds 13,704 points, all finite (PCL removed the NaNs before saving).
    assert_eq!((kept, l.info.dropped_non_finite), (13_704, 0));
    let b = l.model.points.bounding_box().unwrap();
    println!("milk.pcd bounding box: {:?} .. {:?}", b.min, b.max);
    // A milk carton seen by a depth sensor: a box of some decimetres, a metre or so away.
    let e = b.extent();
    assert!(e.max() > 0.05 && e.max() < 3.0, "{e:?}");
}

#[test]
fn raw_scans_skip_range_grid() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let mut total = 0;
    for entry in std::fs::read_dir(dir.join("bunny/scans")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "ply") {
            let l = read::<f32>(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                l.info.skipped_elements,
                vec!["range_grid".to_string()],
                "{path:?}"
            );
            assert!(l.model.faces.is_empty());
            total += l.model.points.len();
        }
    }
    assert_eq!(total, 362_272);
}

/// Mean nearest-neighbour distance from `a`'s points to `b`'s.
fn mean_nn(a: &[Point3<f64>], b: &KdTreeIndex<f64>) -> f64 {
    let mut out = Vec::new();
    let mut sum = 0.0;
    for p in a {
        b.knn(p, 1, &mut out);
        sum += out[0].dist2.sqrt();
    }
    sum / a.len() as f64
}

#[test]
fn scan_set_scans_coincide() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let conf = dir.join("bunny/scans/bun.conf");
    let mut reports = Vec::new();
    let l = pss_io::read_with_progress::<f64>(&conf, &mut |d, t| reports.push((d, t))).unwrap();
    assert_eq!(l.model.points.len(), 362_272);
    assert_eq!(l.info.format, Format::ScanSet);
    assert_eq!(l.info.skipped_elements, vec!["range_grid".to_string()]);
    assert!(reports.len() > 10);
    assert_eq!(reports.last().map(|r| r.0 == r.1), Some(true));

    // bun000 has the identity motion and comes first; bun045 comes second. With the
    // convention p' = R(q)^T p + t they overlap closely; with R(q) they would not.
    let b000 = read::<f64>(&dir.join("bunny/scans/bun000.ply")).unwrap();
    let n000 = b000.model.points.len();
    let moved = &l.model.points.positions()[n000..n000 + 40_097];
    let index = KdTreeIndex::new(b000.model.points.positions());
    let right = mean_nn(moved, &index);
    let entries = pss_io::scanset::parse_conf(&std::fs::read(&conf).unwrap()).unwrap();
    let raw = read::<f64>(&dir.join("bunny/scans/bun045.ply")).unwrap();
    let iso = entries[1].isometry::<f64>();
    let wrong: Vec<_> = raw
        .model
        .points
        .positions()
        .iter()
        .map(|p| iso.rotation.inverse() * p + iso.translation.vector)
        .collect();
    let wrong = mean_nn(&wrong, &index);
    println!("bun045 -> bun000 mean NN distance: {right:.5} (R^T), {wrong:.5} (R)");
    assert!(right < 0.003, "{right}");
    assert!(wrong > 5.0 * right, "{wrong} vs {right}");
}
