//! The PPSS encoder and decoder on analytic shapes, and the decoder on cut, corrupt and
//! hostile files.

use pss_core::Point3;
use pss_ppss::format::{MAGIC, VERSION, write_block};
use pss_ppss::{EncodeOptions, PpssError, decode, encode, read_info};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` points uniformly on the unit sphere.
fn sphere(n: usize, seed: u64) -> Vec<Point3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let z: f64 = rng.random_range(-1.0..1.0);
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let s = (1.0 - z * z).sqrt();
            Point3::new(s * a.cos(), s * a.sin(), z)
        })
        .collect()
}

/// A jittered grid on the plane z = 0.
fn plane(side: usize, seed: u64) -> Vec<Point3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..side * side)
        .map(|i| {
            let (x, y) = ((i % side) as f64, (i / side) as f64);
            Point3::new(
                x + rng.random_range(-0.3..0.3),
                y + rng.random_range(-0.3..0.3),
                0.0,
            )
        })
        .collect()
}

fn encoded_sphere() -> (Vec<Point3<f64>>, pss_ppss::Encoded) {
    let points = sphere(6000, 1);
    let options = EncodeOptions {
        levels: Some(3),
        ..EncodeOptions::new(1e-5)
    };
    let encoded = encode(&points, &options, &mut |_| {}).unwrap();
    (points, encoded)
}

#[test]
fn the_decoder_regenerates_the_encoders_points_bit_for_bit() {
    let (_, encoded) = encoded_sphere();
    assert_eq!(encoded.levels.len(), 4);
    let decoded = decode(&encoded.bytes, None, &mut |_, _| {}).unwrap();
    assert_eq!(decoded.points.len(), encoded.points.len());
    for (a, b) in decoded.points.iter().zip(&encoded.points) {
        for k in 0..3 {
            assert_eq!(a[k].to_bits(), b[k].to_bits());
        }
    }
    assert_eq!(
        decoded.totals,
        encoded.levels.iter().map(|l| l.total).collect::<Vec<_>>()
    );
}

#[test]
fn refined_sphere_points_lie_on_the_sphere() {
    let (_, encoded) = encoded_sphere();
    let last = encoded.levels.last().unwrap();
    // Each level roughly quadruples the points (ρ halves); the last adds the most.
    assert!(
        last.total > 2 * encoded.levels[2].total,
        "{:?}",
        encoded.levels
    );
    // Every refined point is the reference fit g_R(0, 0) over its plane, to the bound.
    // A degree-2 fit of the unit sphere over ~20 neighbours (h ≈ 0.03) is within h²/8 ≈
    // 1e-4 of it; the bound adds 1e-5 × the diagonal 3.46.
    let base = encoded.levels[0].total;
    let worst = encoded.points[base..]
        .iter()
        .map(|p| (p.coords.norm() - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(worst < 2e-4, "a refined point is {worst} off the sphere");
}

#[test]
fn a_plane_is_refined_exactly() {
    let points = plane(60, 2);
    let options = EncodeOptions {
        levels: Some(3),
        ..EncodeOptions::new(1e-6)
    };
    let encoded = encode(&points, &options, &mut |_| {}).unwrap();
    assert!(encoded.points.len() > points.len(), "{:?}", encoded.levels);
    // On a plane every reference fit g_R is the plane, so every point of the base and of
    // the refined levels before the last is within the quantisation bound of z = 0: E × the
    // diagonal, plus rounding. The last level's points are then moved so that the decoded
    // set's surface passes through the plane, undoing its parents' quantisation: they stay
    // within a few bounds.
    let bound = 1e-6
        * pss_core::BoundingBox::of_points(points.iter())
            .unwrap()
            .diagonal();
    let before_last = encoded.levels[encoded.levels.len() - 2].total;
    let worst = |pts: &[Point3<f64>]| pts.iter().map(|p| p.z.abs()).fold(0.0, f64::max);
    assert!(
        worst(&encoded.points[..before_last]) <= bound * (1.0 + 1e-6),
        "{} against the bound {bound}",
        worst(&encoded.points[..before_last])
    );
    assert!(
        worst(&encoded.points[before_last..]) <= 3.0 * bound,
        "{} against the bound {bound}",
        worst(&encoded.points[before_last..])
    );
    // The refined levels' displacements only undo the quantisation of their parents: a
    // few steps, coded in a few bits.
    assert!(
        encoded.levels.last().unwrap().bits_per_point < 4.0,
        "{:?}",
        encoded.levels
    );
}

#[test]
fn any_prefix_of_levels_decodes_and_a_cut_file_decodes_its_complete_levels() {
    let (_, encoded) = encoded_sphere();
    let full = decode(&encoded.bytes, None, &mut |_, _| {}).unwrap();
    let info = read_info(&encoded.bytes).unwrap();
    assert_eq!(info.levels.len(), 4);
    let mut end = 5;
    for (k, level) in info.levels.iter().enumerate() {
        // The HEAD block, then the base and level blocks.
        end += level.bytes
            + if k == 0 {
                encoded.bytes[5..].len() - info.levels.iter().map(|l| l.bytes).sum::<usize>()
            } else {
                0
            };
        let upto = decode(&encoded.bytes, Some(k), &mut |_, _| {}).unwrap();
        assert_eq!(upto.points[..], full.points[..full.totals[k]]);
        // Cut right after level k's block: decodes levels 0..=k by default.
        let cut = decode(&encoded.bytes[..end], None, &mut |_, _| {}).unwrap();
        assert_eq!(cut.points, upto.points, "cut after level {k}");
    }
    // Cut inside the last block: a clear error that says what still decodes...
    let inside = &encoded.bytes[..encoded.bytes.len() - 7];
    match decode(inside, None, &mut |_, _| {}) {
        Err(e @ PpssError::Truncated { .. }) => {
            let text = e.to_string();
            assert!(
                text.contains("level 3") && text.contains("--level 2"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
    // ...and does, when asked for.
    assert_eq!(
        decode(inside, Some(2), &mut |_, _| {}).unwrap().points[..],
        full.points[..full.totals[2]]
    );
    assert!(matches!(
        decode(&encoded.bytes, Some(9), &mut |_, _| {}),
        Err(PpssError::NoSuchLevel {
            asked: 9,
            available: 3
        })
    ));
}

#[test]
fn corrupt_files_fail_with_an_error_never_a_wrong_model() {
    let (_, encoded) = encoded_sphere();
    let bytes = &encoded.bytes;
    // A flipped bit anywhere: the checksum, magic, or version says so.
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..40 {
        let mut bad = bytes.clone();
        let at = rng.random_range(0..bad.len());
        bad[at] ^= 1 << rng.random_range(0..8);
        assert!(
            decode(&bad, None, &mut |_, _| {}).is_err(),
            "flip at {at} decoded"
        );
    }
    let mut other = bytes.clone();
    other[4] = VERSION + 1;
    assert!(matches!(
        decode(&other, None, &mut |_, _| {}),
        Err(PpssError::Version { .. })
    ));
    assert!(matches!(
        decode(b"PLY\n", None, &mut |_, _| {}),
        Err(PpssError::NotPpss(_))
    ));
    assert!(decode(&[], None, &mut |_, _| {}).is_err());
}

/// A file with a valid container around a hostile HEAD payload.
fn with_header(edit: impl Fn(&mut Vec<u8>), bytes: &[u8]) -> Vec<u8> {
    let info = read_info(bytes).unwrap();
    let head_len = u32::from_le_bytes(bytes[9..13].try_into().unwrap()) as usize;
    let mut head = bytes[13..13 + head_len].to_vec();
    edit(&mut head);
    let mut out = MAGIC.to_vec();
    out.push(VERSION);
    write_block(&mut out, b"HEAD", &head);
    out.extend_from_slice(&bytes[13 + head_len + 4..]);
    assert!(info.levels.len() > 1);
    out
}

#[test]
fn hostile_headers_are_refused_before_any_allocation() {
    let (_, encoded) = encoded_sphere();
    // Offsets in the HEAD payload: domain 0, degree 1, levels 2, input count 3..11, error
    // 11, diagonal 19, step 27, grid corner 35..59, cell 59, depth 67, base count 68..72.
    type Edit = Box<dyn Fn(&mut Vec<u8>)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("levels 255", Box::new(|h| h[2] = 255)),
        ("domain 9", Box::new(|h| h[0] = 9)),
        ("degree 7", Box::new(|h| h[1] = 7)),
        ("depth 60", Box::new(|h| h[67] = 60)),
        (
            "base count 2^31",
            Box::new(|h| h[68..72].copy_from_slice(&(1u32 << 31).to_le_bytes())),
        ),
        (
            "base count 2^27",
            Box::new(|h| h[68..72].copy_from_slice(&(1u32 << 27).to_le_bytes())),
        ),
        (
            "NaN step",
            Box::new(|h| h[27..35].copy_from_slice(&f64::NAN.to_bits().to_le_bytes())),
        ),
        (
            "negative cell",
            Box::new(|h| h[59..67].copy_from_slice(&(-1.0f64).to_bits().to_le_bytes())),
        ),
        ("short", Box::new(|h| h.truncate(20))),
    ];
    for (name, edit) in cases {
        let bad = with_header(edit, &encoded.bytes);
        match decode(&bad, None, &mut |_, _| {}) {
            Err(e) => assert!(!e.to_string().is_empty(), "{name}"),
            Ok(_) => panic!("{name} decoded"),
        }
    }
}

#[test]
fn bad_inputs_and_options_are_errors() {
    let few = sphere(10, 3);
    assert!(matches!(
        encode(&few, &EncodeOptions::new(1e-4), &mut |_| {}),
        Err(PpssError::Input(_))
    ));
    let mut nan = sphere(100, 3);
    nan[5].x = f64::NAN;
    assert!(encode(&nan, &EncodeOptions::new(1e-4), &mut |_| {}).is_err());
    let same = vec![Point3::new(1.0, 2.0, 3.0); 100];
    assert!(encode(&same, &EncodeOptions::new(1e-4), &mut |_| {}).is_err());
    for e in [0.0, -1.0, 2.0, f64::NAN] {
        assert!(matches!(
            encode(&sphere(100, 3), &EncodeOptions::new(e), &mut |_| {}),
            Err(PpssError::InvalidParameter { .. })
        ));
    }
}

/// A closed, bumpy, unit-sized surface at `n` points of a Fibonacci spiral, moved by `t`.
fn bumpy(n: usize, t: f64) -> Vec<Point3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let s = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            let u = [s * a.cos(), s * a.sin(), z];
            let r = 1.0 + 0.08 * (3.0 * u[0]).sin() * (2.0 * u[1] + 1.0).cos() + 0.05 * u[2];
            Point3::new(1.2 * r * u[0] + t, 0.9 * r * u[1] + t, 0.7 * r * u[2] + t)
        })
        .collect()
}

#[test]
fn far_from_the_origin_the_same_samples_are_kept() {
    // At 1e7 a lifted position is rounded to 1.9e-9 (an ulp of 1e7). Two samples of one
    // grid are ρ·√(1 + s²) apart, s their rise over ρ: within that rounding of ρ where the
    // surface is flat along the grid. Format version 1's spacing test turned on it: this
    // set kept 839 samples at level 2 at 1e7 and 840 at the origin, the plane others too.
    let t = 1e7;
    for (name, near) in [
        ("the bumpy surface", bumpy(2000, 0.0)),
        ("the jittered plane", plane(40, 3)),
    ] {
        let far: Vec<Point3<f64>> = near.iter().map(|p| p + nalgebra_shift(t)).collect();
        let options = EncodeOptions::new(1e-3);
        let a = encode(&near, &options, &mut |_| {}).unwrap();
        let b = encode(&far, &options, &mut |_| {}).unwrap();
        let counts =
            |e: &pss_ppss::Encoded| e.levels.iter().map(|l| l.inserted).collect::<Vec<_>>();
        assert_eq!(counts(&a), counts(&b), "{name}");
        let worst = a
            .points
            .iter()
            .zip(&b.points)
            .map(|(p, q)| (q - nalgebra_shift(t) - p).norm())
            .fold(0.0, f64::max);
        eprintln!("{name}: {:?}, worst {worst:e}", counts(&a));
        // Measured 6.6e-9 on the bumpy surface (four levels of projections of points
        // rounded by 1.9e-9); asserted 10 ulps of 1e7.
        assert!(worst < 1.9e-8, "{name}: {worst:e}");
    }
}

fn nalgebra_shift(t: f64) -> pss_core::Vector3<f64> {
    pss_core::Vector3::new(t, t, t)
}

#[test]
fn a_version_1_file_is_read_with_its_own_rule() {
    // Version 1 differs from 2 only in the spacing test's allowance (a millionth of ρ),
    // which changes no decision on the sphere at the origin: its bytes with the version
    // byte set to 1 are the file the version-1 encoder wrote, and decode to the same
    // points, bit for bit.
    let (_, encoded) = encoded_sphere();
    let mut old = encoded.bytes.clone();
    assert_eq!(old[4], VERSION);
    old[4] = 1;
    let a = decode(&old, None, &mut |_, _| {}).unwrap();
    let b = decode(&encoded.bytes, None, &mut |_, _| {}).unwrap();
    assert_eq!(a.points, b.points);
    assert!(read_info(&old).is_ok());
    old[4] = 0;
    let e = decode(&old, None, &mut |_, _| {}).unwrap_err().to_string();
    assert_eq!(
        e,
        "unsupported .ppss version 0 (this decoder reads versions 1 to 2)"
    );
}
