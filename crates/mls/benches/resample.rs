//! Resampling throughput (thesis section 2.4): down-sampling the bundled bunny (35,947
//! points) to 10,000 (2.4.1); up-sampling the wavy torus of Figure 2.8 from 800 points to
//! about 20,000, and the peer comparison's sparse bunny (the random 5,000-point subset of
//! `resample_peer subset … 5000 1`) back to the full bunny's mean spacing, about 38,000
//! points (2.4.2); all with the PCA plane and degree 2, as `pss downsample` and `pss
//! upsample` run them (benches/peers/resample). `cargo bench -p pss-mls --bench resample`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pss_core::Point3;
use pss_core::prelude::KdTreeIndex;
use pss_mls::resample::{
    DEFAULT_UNIFORMITY_NEIGHBOURS, DownsampleOptions, Mls, UpsampleOptions, downsample, uniformity,
    upsample,
};
use pss_mls::{Degree, Gaussian, PcaPlane, default_radius};

#[path = "../tests/common/mod.rs"]
mod common;
use common::wavy_torus;
#[path = "../examples/support/subset.rs"]
mod subset;
use subset::subset;

/// The recipe `pss` uses by default: the Gaussian of the default radius, the PCA plane,
/// degree 2.
fn recipe(points: &[Point3<f64>]) -> Mls<Gaussian<f64>, PcaPlane> {
    let index = KdTreeIndex::new(points);
    let weight = Gaussian::from_radius(default_radius(points, &index).unwrap()).unwrap();
    Mls::new(weight, PcaPlane, Degree::new(2).unwrap())
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("resample");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(100));

    let torus = wavy_torus(40, 20);
    let mls = recipe(&torus);
    let options = UpsampleOptions::new(0.0215);
    let inserted = upsample(&torus, &mls, &options).unwrap().inserted;
    group.throughput(Throughput::Elements(inserted as u64));
    group.measurement_time(Duration::from_secs(10));
    group.bench_function("upsample torus 800 → ~20000", |b| {
        b.iter(|| upsample(&torus, &mls, &options).unwrap())
    });

    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/bunny.ply");
    if path.is_file() {
        let bunny = pss_io::read::<f64>(&path).unwrap().model.points;
        let bunny = bunny.positions();
        let sparse = subset(bunny, 5000, 1);
        let spacing = uniformity(bunny, DEFAULT_UNIFORMITY_NEIGHBOURS)
            .unwrap()
            .mean;
        let mls = recipe(&sparse);
        let options = UpsampleOptions::new(spacing);
        let inserted = upsample(&sparse, &mls, &options).unwrap().inserted;
        group.throughput(Throughput::Elements(inserted as u64));
        group.measurement_time(Duration::from_secs(20));
        group.bench_function("upsample bunny 5000 → ~38000", |b| {
            b.iter(|| upsample(&sparse, &mls, &options).unwrap())
        });

        let mls = recipe(bunny);
        let options = DownsampleOptions::count(10_000);
        group.throughput(Throughput::Elements((bunny.len() - 10_000) as u64));
        group.measurement_time(Duration::from_secs(60));
        group.bench_function("downsample bunny 35947 → 10000", |b| {
            b.iter(|| downsample(bunny, &mls, &options).unwrap())
        });
    } else {
        println!("skipped the bunny: {} is absent", path.display());
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
