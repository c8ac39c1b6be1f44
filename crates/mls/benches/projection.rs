//! Throughput of the MLS projection on the Stanford bunny (35,947 points): every 4th point
//! projected onto the surface of all of them, at the radius holding ~50 neighbours, degree 2,
//! for the fixed plane, the PCA plane and the thesis solver, in `f64` and `f32`, on 1 and 2
//! threads. Criterion reports points per second.
//!
//! `cargo bench -p pss-mls --bench projection`; the bunny is read from
//! `../shared/data/bunny/bun_zipper.ply` (or `$PSS_BUNNY`), and the bench is skipped with a
//! printed reason when it is absent.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, Real, SpatialIndex};
use pss_mls::{Degree, FixedPlane, Gaussian, MlsSurface, PcaPlane, ReferenceDomain, ThesisSolver};

/// Every `STRIDE`-th point is a query.
const STRIDE: usize = 4;
/// Neighbours within the radius, on average.
const NEIGHBOURS: usize = 50;

fn bunny_path() -> PathBuf {
    std::env::var_os("PSS_BUNNY")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../../shared/data/bunny/bun_zipper.ply")
        })
}

/// The mean distance to the `k`-th nearest other point.
fn radius_for<S: Real>(points: &[Point3<S>], index: &KdTreeIndex<S>, k: usize) -> S {
    let mut out = Vec::new();
    let mut sum = 0.0;
    for p in points {
        index.knn(p, k + 1, &mut out);
        sum += out.last().map_or(0.0, |n| n.dist2.as_f64().sqrt());
    }
    S::of_f64(sum / points.len() as f64)
}

fn bench_precision<S: Real>(c: &mut Criterion, points: &[Point3<S>]) {
    let index = KdTreeIndex::new(points);
    let radius = radius_for(points, &index, NEIGHBOURS);
    let weight = Gaussian::from_radius(radius).unwrap();
    let queries: Vec<Point3<S>> = points.iter().step_by(STRIDE).copied().collect();
    let mut group = c.benchmark_group(format!("bunny_{}", S::NAME));
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    group.throughput(Throughput::Elements(queries.len() as u64));
    let degree = Degree::new(2).unwrap();
    one(
        &mut group, "fixed", points, &index, weight, FixedPlane, degree, &queries,
    );
    one(
        &mut group, "pca", points, &index, weight, PcaPlane, degree, &queries,
    );
    one(
        &mut group,
        "thesis",
        points,
        &index,
        weight,
        ThesisSolver::default(),
        degree,
        &queries,
    );
    group.finish();
}

#[allow(clippy::too_many_arguments)]
fn one<S: Real, D: ReferenceDomain<S>>(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    points: &[Point3<S>],
    index: &KdTreeIndex<S>,
    weight: Gaussian<S>,
    domain: D,
    degree: Degree,
    queries: &[Point3<S>],
) {
    let surface = MlsSurface::new(points, index, weight, domain, degree).unwrap();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        group.bench_with_input(
            BenchmarkId::new(name, format!("{threads}t")),
            &threads,
            |b, _| b.iter(|| pool.install(|| surface.project_all(queries, None).unwrap())),
        );
    }
}

fn bunny(c: &mut Criterion) {
    let path = bunny_path();
    let Ok(loaded) = pss_io::read::<f64>(&path) else {
        eprintln!("skipping the bunny bench: cannot read {}", path.display());
        return;
    };
    let points = loaded.model.points.positions().to_vec();
    bench_precision::<f64>(c, &points);
    let points32: Vec<Point3<f32>> = points.iter().map(|p| p.cast()).collect();
    bench_precision::<f32>(c, &points32);
}

criterion_group!(benches, bunny);
criterion_main!(benches);
