//! Encodes a point set at an error bound, decodes every level, and prints, per level, the
//! bits and the MLS-to-MLS error against the input's surface (section 3.5: samples near
//! the decoded surface, projected onto it and onto the input's; thesis domain, each
//! surface with its default radius), with the error's quantiles.
//!
//! `cargo run --release -p pss-ppss --example ppss_study -- IN ERROR [LEVELS] [BASE_SCALE] [DEVIATION]`

use pss_core::Point3;
use pss_core::prelude::KdTreeIndex;
use pss_mls::resample::{DistanceOptions, sample_errors};
use pss_mls::{Degree, Gaussian, MlsSurface, ThesisSolver, default_radius};
use pss_ppss::{EncodeOptions, decode, encode};

fn surface_errors(a: &[Point3<f64>], b: &[Point3<f64>]) -> Vec<f64> {
    let (ia, ib) = (KdTreeIndex::new(a), KdTreeIndex::new(b));
    let wa = Gaussian::from_radius(default_radius(a, &ia).unwrap()).unwrap();
    let wb = Gaussian::from_radius(default_radius(b, &ib).unwrap()).unwrap();
    let d = ThesisSolver::default();
    let deg = Degree::new(2).unwrap();
    let sa = MlsSurface::new(a, &ia, wa, d, deg).unwrap();
    let sb = MlsSurface::new(b, &ib, wb, d, deg).unwrap();
    let e = sample_errors(a, &sa, &sb, &DistanceOptions::default()).unwrap();
    if std::env::var_os("WORST").is_some() {
        let mut idx: Vec<(f64, usize)> = e
            .errors
            .iter()
            .enumerate()
            .filter_map(|(i, x)| x.map(|x| (x, i)))
            .collect();
        idx.sort_by(|x, y| y.0.total_cmp(&x.0));
        let mut near = Vec::new();
        for (x, i) in idx.iter().take(12) {
            use pss_core::SpatialIndex;
            ib.knn(&a[*i], 1, &mut near);
            let d = near[0].dist2.sqrt();
            eprintln!(
                "worst {:.2e} at {:?} (point {i}); nearest input point {:.2e} away",
                x / e.diagonal,
                a[*i],
                d
            );
        }
    }
    let mut v: Vec<f64> = e.errors.iter().flatten().map(|x| x / e.diagonal).collect();
    v.sort_by(f64::total_cmp);
    v
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let loaded = pss_io::read::<f64>(std::path::Path::new(&args[1])).expect("read");
    let points = loaded.model.points.positions().to_vec();
    let error: f64 = args[2].parse().unwrap();
    let mut options = EncodeOptions::new(error);
    if let Some(l) = args.get(3).filter(|s| *s != "-") {
        options.levels = Some(l.parse().unwrap());
    }
    if let Some(s) = args.get(4) {
        options.base_scale = s.parse().unwrap();
    }
    if let Some(s) = args.get(5) {
        options.max_deviation_deg = s.parse().unwrap();
    }
    let t = std::time::Instant::now();
    let enc = encode(&points, &options, &mut |_| {}).expect("encode");
    let enc_s = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let dec = decode(&enc.bytes, None, &mut |_, _| {}).expect("decode");
    let dec_s = t.elapsed().as_secs_f64();
    assert_eq!(dec.points, enc.points, "decoder out of step");
    println!(
        "input {} points; encode {enc_s:.2} s, decode {dec_s:.2} s",
        points.len()
    );
    let mut bytes = 5;
    for (l, r) in enc.levels.iter().enumerate() {
        bytes += r.bytes;
        let e = surface_errors(&enc.points[..r.total], &points);
        let q = |f: f64| e[((e.len() - 1) as f64 * f) as usize];
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        println!(
            "level {l}: {} pts, b/Δ {:.2}, b/p out {:.2}, b/p in {:.2}; error mean {mean:.2e} p50 {:.2e} p90 {:.2e} p99 {:.2e} max {:.2e}",
            r.total,
            r.bits_per_point,
            bytes as f64 * 8.0 / r.total as f64,
            bytes as f64 * 8.0 / points.len() as f64,
            q(0.5),
            q(0.9),
            q(0.99),
            q(1.0)
        );
    }
}
