//! Write → read → equal, for every writable format and encoding, in f32 and f64.

use proptest::prelude::*;
use pss_core::{Point3, PointCloud, Polygons, Real, Vector3};
use pss_io::{Format, Model, PcdEncoding, PlyEncoding, WriteOptions, read_bytes, write_to};

/// What a format keeps of a model.
#[derive(Clone, Copy)]
struct Keeps {
    normals: bool,
    colors: bool,
    confidence_and_scalars: bool,
    faces: bool,
}

fn keeps(format: Format) -> Keeps {
    let all = Keeps {
        normals: true,
        colors: true,
        confidence_and_scalars: true,
        faces: true,
    };
    match format {
        Format::Ply => all,
        Format::Pcd => Keeps {
            faces: false,
            ..all
        },
        Format::Off | Format::Obj => Keeps {
            confidence_and_scalars: false,
            ..all
        },
        _ => Keeps {
            colors: false,
            confidence_and_scalars: false,
            faces: false,
            ..all
        },
    }
}

/// A random model: up to 40 points, each attribute present or not, and polygons.
fn model<S: Real>() -> impl Strategy<Value = Model<S>> {
    let real = prop_oneof![
        4 => -1e3f64..1e3,
        1 => prop::num::f64::NORMAL.prop_filter("fits f32", |x| x.abs() < 1e30 && x.abs() > 1e-30),
        1 => Just(0.0),
    ]
    .prop_map(S::of_f64);
    (1usize..40).prop_flat_map(move |n| {
        let xyz = || prop::collection::vec(prop::array::uniform3(real.clone()), n);
        (
            xyz(),
            prop::option::of(xyz()),
            prop::option::of(prop::collection::vec(prop::array::uniform3(any::<u8>()), n)),
            prop::option::of(prop::collection::vec(real.clone(), n)),
            prop::collection::vec(prop::collection::vec(real.clone(), n), 0..3),
            prop::collection::vec(prop::collection::vec(0..n as u32, 3..7), 0..20),
        )
            .prop_map(|(p, normals, colors, confidence, scalars, faces)| {
                let mut cloud = PointCloud::new(p.into_iter().map(Point3::from).collect()).unwrap();
                cloud
                    .set_normals(normals.map(|v| v.into_iter().map(Vector3::from).collect()))
                    .unwrap();
                cloud.set_colors(colors).unwrap();
                cloud.set_confidence(confidence).unwrap();
                for (k, s) in scalars.into_iter().enumerate() {
                    cloud.set_scalar(&format!("attr{k}"), s).unwrap();
                }
                let mut polygons = Polygons::new();
                for f in &faces {
                    polygons.push(f);
                }
                Model {
                    points: cloud,
                    faces: polygons,
                }
            })
    })
}

/// The part of `m` that `format` keeps.
fn expected<S: Real>(m: &Model<S>, k: Keeps) -> Model<S> {
    let mut e = m.clone();
    if !k.normals {
        e.points.set_normals(None).unwrap();
    }
    if !k.colors {
        e.points.set_colors(None).unwrap();
    }
    if !k.confidence_and_scalars {
        e.points.set_confidence(None).unwrap();
        let names: Vec<String> = e.points.scalars().iter().map(|s| s.name.clone()).collect();
        for n in names {
            e.points.remove_scalar(&n);
        }
    }
    if !k.faces {
        e.faces = Polygons::new();
    }
    e
}

fn round_trip<S: Real>(
    m: &Model<S>,
    format: Format,
    options: WriteOptions,
) -> Result<(), TestCaseError> {
    let mut bytes = Vec::new();
    write_to(&mut bytes, format, m, &options).unwrap();
    let back = read_bytes::<S>(&bytes, format).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let want = expected(m, keeps(format));
    // A model without faces compares equal to one with an empty polygon list.
    prop_assert_eq!(back.model.points, want.points);
    prop_assert_eq!(
        back.model.faces.iter().collect::<Vec<_>>(),
        want.faces.iter().collect::<Vec<_>>()
    );
    prop_assert_eq!(back.info.dropped_non_finite, 0);
    Ok(())
}

fn all_cases<S: Real>(m: &Model<S>) -> Result<(), TestCaseError> {
    for e in [
        PlyEncoding::Ascii,
        PlyEncoding::BinaryLittleEndian,
        PlyEncoding::BinaryBigEndian,
    ] {
        round_trip(
            m,
            Format::Ply,
            WriteOptions {
                ply_encoding: e,
                ..Default::default()
            },
        )?;
    }
    for e in [
        PcdEncoding::Ascii,
        PcdEncoding::Binary,
        PcdEncoding::BinaryCompressed,
    ] {
        round_trip(
            m,
            Format::Pcd,
            WriteOptions {
                pcd_encoding: e,
                ..Default::default()
            },
        )?;
    }
    for f in [Format::Off, Format::Obj, Format::Xyz] {
        round_trip(m, f, WriteOptions::default())?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn every_format_round_trips_f32(m in model::<f32>()) {
        all_cases(&m)?;
    }

    #[test]
    fn every_format_round_trips_f64(m in model::<f64>()) {
        all_cases(&m)?;
    }
}

#[test]
fn writing_las_or_reserved_names_fails() {
    let mut cloud = PointCloud::new(vec![Point3::<f32>::origin()]).unwrap();
    let mut sink = Vec::new();
    let m = Model::from_points(cloud.clone());
    assert!(write_to(&mut sink, Format::Las, &m, &WriteOptions::default()).is_err());
    cloud.set_scalar("nx", vec![1.0]).unwrap();
    let m = Model::from_points(cloud.clone());
    let e = write_to(&mut sink, Format::Ply, &m, &WriteOptions::default()).unwrap_err();
    assert!(e.to_string().contains("reserved"), "{e}");
    cloud.remove_scalar("nx");
    cloud.set_scalar("two words", vec![1.0]).unwrap();
    let m = Model::from_points(cloud);
    assert!(write_to(&mut sink, Format::Pcd, &m, &WriteOptions::default()).is_err());
}
