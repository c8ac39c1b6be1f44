//! Reader throughput of pss-io on real data, in MB/s of file read end to end (open, read,
//! parse, build the model), in f32.
//!
//! `cargo bench --bench readers -- --warm-up-time 1 --measurement-time 3`
//!
//! The shared data is looked for at `../shared/data` (skipped with a message when absent);
//! `data/bunny.ply` is the project's own binary copy of `bun_zipper.ply`.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn shared(rel: &str) -> PathBuf {
    root().join("../shared/data").join(rel)
}

fn bench_file(c: &mut Criterion, name: &str, path: &Path) {
    let Ok(meta) = std::fs::metadata(path) else {
        eprintln!("skipped {name}: {} not found", path.display());
        return;
    };
    let mut group = c.benchmark_group("read");
    group.throughput(Throughput::Bytes(meta.len()));
    group.bench_function(name, |b| {
        b.iter(|| black_box(pss_io::read::<f32>(black_box(path)).expect("readable")))
    });
    group.finish();
}

fn readers(c: &mut Criterion) {
    let files = [
        ("bun_zipper.ply (ascii)", shared("bunny/bun_zipper.ply")),
        ("data/bunny.ply (binary LE)", root().join("data/bunny.ply")),
        (
            "bun000_meshed.ply (binary LE)",
            shared("bunny/bun000_meshed.ply"),
        ),
        ("bunny_closed.off", shared("bunny/bunny_closed.off")),
        ("kitten.xyz", shared("points/kitten.xyz")),
        ("milk.pcd (binary_compressed)", shared("points/milk.pcd")),
    ];
    for (name, path) in &files {
        bench_file(c, name, path);
    }
    scan_set(c);
}

/// The 10 raw bunny scans through `bun.conf`: MB/s over the scans' bytes, and points/s.
fn scan_set(c: &mut Criterion) {
    let conf = shared("bunny/scans/bun.conf");
    let Ok(text) = std::fs::read(&conf) else {
        eprintln!("skipped the scan set: {} not found", conf.display());
        return;
    };
    let scans = pss_io::scanset::parse_conf(&text).expect("valid conf");
    let dir = conf.parent().expect("a folder");
    let bytes: u64 = scans
        .iter()
        .map(|s| std::fs::metadata(dir.join(&s.file)).map_or(0, |m| m.len()))
        .sum();
    let points = pss_io::read::<f32>(&conf)
        .expect("readable")
        .model
        .points
        .len() as u64;
    let mut group = c.benchmark_group("scan set bun.conf");
    group.sample_size(10);
    group.throughput(Throughput::Bytes(bytes));
    group.bench_function("bytes", |b| {
        b.iter(|| black_box(pss_io::read::<f32>(&conf).expect("readable")))
    });
    group.throughput(Throughput::Elements(points));
    group.bench_function("points", |b| {
        b.iter(|| black_box(pss_io::read::<f32>(&conf).expect("readable")))
    });
    group.finish();
}

criterion_group!(benches, readers);
criterion_main!(benches);
