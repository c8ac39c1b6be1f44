//! Vertex-iterations per second of the bilateral denoiser (1-ring normals, default σ_c and
//! σ_s, volume preservation on), of the Laplacian baseline, and of the two normal filters
//! with their defaults (an iteration there is one normal-filtering step, with its share of
//! the vertex update: 10 steps and 10 vertex steps a run), on the closed bunny and on fandisk
//! with the protocol's noise (0.4 × mean edge, seed 1).
//!
//! Run: `cargo bench -p pss-denoise --bench bilateral -- --warm-up-time 1 --measurement-time 5`.
//! Models are read from `../shared/data/`; a missing one is skipped with a note. Criterion's
//! "thrpt" is in vertex-iterations per second.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use pss_core::mesh::HalfEdgeMesh;
use pss_denoise::{
    BilateralDenoiser, BilateralNormals, BilateralParams, GuidedNormals, NoiseParams,
    NormalFilteringDenoiser, NormalFilteringParams, Smoother, UniformLaplacian, add_noise,
};

const ITERATIONS: usize = 3;

fn noisy_model(relative: &str) -> Option<HalfEdgeMesh<f64>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(relative);
    let Ok(loaded) = pss_io::read::<f64>(&path) else {
        eprintln!("skipped: cannot read {}", path.display());
        return None;
    };
    let positions = loaded.model.points.positions().to_vec();
    let mut mesh = HalfEdgeMesh::from_polygons(positions, &loaded.model.faces).ok()?;
    let noise = NoiseParams {
        sigma: 0.4,
        seed: 1,
        ..NoiseParams::default()
    };
    let p = add_noise(
        mesh.positions(),
        &mesh.vertex_normals(),
        mesh.mean_edge_length(),
        &noise,
    )
    .ok()?;
    mesh.set_positions(p).ok()?;
    Some(mesh)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("denoise");
    group.sample_size(10);
    for (name, file) in [
        ("bunny_closed", "bunny/bunny_closed.off"),
        ("fandisk", "cad/fandisk.off"),
    ] {
        let Some(mesh) = noisy_model(file) else {
            continue;
        };
        let params = BilateralParams {
            iterations: ITERATIONS,
            ..BilateralParams::from_mesh(&mesh).unwrap()
        };
        let bilateral = BilateralDenoiser::new(params).unwrap();
        let laplacian = UniformLaplacian::new(ITERATIONS);
        group.throughput(Throughput::Elements(
            (mesh.vertex_count() * ITERATIONS) as u64,
        ));
        group.bench_with_input(BenchmarkId::new("bilateral", name), &mesh, |b, m| {
            b.iter(|| black_box(bilateral.smooth(m).unwrap()))
        });
        group.bench_with_input(BenchmarkId::new("laplacian", name), &mesh, |b, m| {
            b.iter(|| black_box(laplacian.smooth(m).unwrap()))
        });
        let counts = NormalFilteringParams::default();
        group.throughput(Throughput::Elements(
            (mesh.vertex_count() * counts.normal_iterations) as u64,
        ));
        let bnf = NormalFilteringDenoiser::new(BilateralNormals::default(), counts);
        let gnf = NormalFilteringDenoiser::new(GuidedNormals::default(), counts);
        group.bench_with_input(
            BenchmarkId::new("bilateral-normals", name),
            &mesh,
            |b, m| b.iter(|| black_box(bnf.smooth(m).unwrap())),
        );
        group.bench_with_input(BenchmarkId::new("guided", name), &mesh, |b, m| {
            b.iter(|| black_box(gnf.smooth(m).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
