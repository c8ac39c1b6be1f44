//! Radius and k-nearest query throughput of pss-core's spatial indexes on the Stanford bunny.
//!
//! Run: `cargo bench --bench spatial_index -- --warm-up-time 1 --measurement-time 3`.
//! The bunny is read from `../shared/data/bunny/bun_zipper.ply` (or `$PSS_BUNNY`); the bench
//! prints a note and measures nothing when it is absent.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use pss_core::spatial::{BruteForce, DynamicIndex, KdTreeIndex, UniformGrid};
use pss_core::{Neighbour, Point3, PointCloud, SpatialIndex};

/// Reads the vertex positions of an ASCII PLY file: the header's vertex count and the first
/// three numbers of each vertex line. Enough for the bench; pss-io does the real work.
fn read_ascii_ply_vertices(path: &str) -> Option<Vec<Point3<f64>>> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let mut count = None;
    for line in lines.by_ref() {
        if let Some(n) = line.strip_prefix("element vertex ") {
            count = n.trim().parse::<usize>().ok();
        }
        if line.trim() == "end_header" {
            break;
        }
    }
    let count = count?;
    let mut points = Vec::with_capacity(count);
    for line in lines.take(count) {
        let mut it = line.split_whitespace().map(|v| v.parse::<f64>().ok());
        points.push(Point3::new(it.next()??, it.next()??, it.next()??));
    }
    (points.len() == count).then_some(points)
}

fn bunny() -> Option<Vec<Point3<f64>>> {
    let path = std::env::var("PSS_BUNNY")
        .unwrap_or_else(|_| "../shared/data/bunny/bun_zipper.ply".to_string());
    let points = read_ascii_ply_vertices(&path);
    if points.is_none() {
        eprintln!("spatial_index: {path} not found or unreadable, skipping (set PSS_BUNNY)");
    }
    points
}

/// Every `step`-th point, as queries.
fn every(points: &[Point3<f64>], step: usize) -> Vec<Point3<f64>> {
    points.iter().step_by(step).copied().collect()
}

/// Runs `query` on every query point and returns the total number of neighbours found.
fn run_all<I: SpatialIndex<f64>>(
    index: &I,
    queries: &[Point3<f64>],
    buf: &mut Vec<Neighbour<f64>>,
    mut query: impl FnMut(&I, &Point3<f64>, &mut Vec<Neighbour<f64>>),
) -> usize {
    let mut total = 0;
    for q in queries {
        query(index, q, buf);
        total += buf.len();
    }
    total
}

fn benches(c: &mut Criterion) {
    let Some(points) = bunny() else { return };
    let spacing = PointCloud::new(points.clone())
        .ok()
        .and_then(|cloud| cloud.mean_spacing())
        .expect("the bunny has a mean spacing");
    let queries = every(&points, 10);
    let brute_queries = every(&points, 200);
    let kd = KdTreeIndex::new(&points);
    let brute = BruteForce::new(&points);
    let mut buf = Vec::new();
    eprintln!(
        "bunny: {} points, mean spacing {spacing:.6}, {} queries ({} for brute force)",
        points.len(),
        queries.len(),
        brute_queries.len()
    );

    for factor in [2.0, 3.0, 4.0] {
        let r = factor * spacing;
        let grid = UniformGrid::new(&points, 2.0 * r).expect("grid");
        let dynamic = DynamicIndex::from_points(&points, 2.0 * r).expect("dynamic index");
        let found = run_all(&kd, &queries, &mut buf, |i, q, b| i.radius(q, r, b));
        eprintln!(
            "radius {factor}x spacing = {r:.6}: mean {:.1} neighbours, grid {} occupied cells",
            found as f64 / queries.len() as f64,
            grid.occupied_cells()
        );
        let mut g = c.benchmark_group(format!("radius_{factor}x"));
        g.throughput(Throughput::Elements(queries.len() as u64));
        g.bench_function("kdtree", |b| {
            b.iter(|| {
                run_all(&kd, &queries, &mut buf, |i, q, o| {
                    i.radius(black_box(q), r, o)
                })
            })
        });
        g.bench_function("grid_cell_2r", |b| {
            b.iter(|| {
                run_all(&grid, &queries, &mut buf, |i, q, o| {
                    i.radius(black_box(q), r, o)
                })
            })
        });
        g.bench_function("dynamic_cell_2r", |b| {
            b.iter(|| {
                run_all(&dynamic, &queries, &mut buf, |i, q, o| {
                    i.radius(black_box(q), r, o)
                })
            })
        });
        g.finish();
        let mut g = c.benchmark_group(format!("radius_{factor}x_brute"));
        g.throughput(Throughput::Elements(brute_queries.len() as u64));
        g.bench_function("brute_force", |b| {
            b.iter(|| {
                run_all(&brute, &brute_queries, &mut buf, |i, q, o| {
                    i.radius(black_box(q), r, o)
                })
            })
        });
        g.finish();
    }

    let knn_cell = 6.0 * spacing;
    let grid = UniformGrid::new(&points, knn_cell).expect("grid");
    let dynamic = DynamicIndex::from_points(&points, knn_cell).expect("dynamic index");
    for k in [6usize, 20] {
        let mut g = c.benchmark_group(format!("knn_{k}"));
        g.throughput(Throughput::Elements(queries.len() as u64));
        g.bench_function("kdtree", |b| {
            b.iter(|| run_all(&kd, &queries, &mut buf, |i, q, o| i.knn(black_box(q), k, o)))
        });
        g.bench_function("grid_cell_6s", |b| {
            b.iter(|| {
                run_all(&grid, &queries, &mut buf, |i, q, o| {
                    i.knn(black_box(q), k, o)
                })
            })
        });
        g.bench_function("dynamic_cell_6s", |b| {
            b.iter(|| {
                run_all(&dynamic, &queries, &mut buf, |i, q, o| {
                    i.knn(black_box(q), k, o)
                })
            })
        });
        g.finish();
    }

    let mut g = c.benchmark_group("build");
    g.throughput(Throughput::Elements(points.len() as u64));
    g.sample_size(20);
    g.bench_function(BenchmarkId::new("kdtree", points.len()), |b| {
        b.iter(|| KdTreeIndex::new(black_box(&points)))
    });
    g.bench_function(BenchmarkId::new("grid_cell_6s", points.len()), |b| {
        b.iter(|| UniformGrid::new(black_box(&points), knn_cell))
    });
    g.bench_function(BenchmarkId::new("dynamic_cell_6s", points.len()), |b| {
        b.iter(|| DynamicIndex::from_points(black_box(&points), knn_cell))
    });
    g.finish();

    // Down-sampling's pattern: remove a point, requery its neighbourhood, for a tenth of the set.
    let r = 3.0 * spacing;
    let mut g = c.benchmark_group("dynamic_remove_requery");
    g.throughput(Throughput::Elements(queries.len() as u64));
    g.sample_size(20);
    g.bench_function("dynamic_cell_2r", |b| {
        b.iter_batched(
            || DynamicIndex::from_points(&points, 2.0 * r).expect("dynamic index"),
            |mut index| {
                let mut total = 0;
                for id in (0..points.len()).step_by(10) {
                    index.remove(id);
                    index.radius(&points[id], r, &mut buf);
                    total += buf.len();
                }
                total
            },
            criterion::BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(spatial, benches);
criterion_main!(spatial);
