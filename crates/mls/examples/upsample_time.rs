//! CPU time of the up-sampling benchmark (benches/peers/resample: the random 5,000-point
//! subset of the bunny, seed 1, up-sampled to the full bunny's mean spacing), for comparing
//! builds on a shared machine where wall clock is noisy: the process's CPU time (user +
//! system, from /proc/self/stat, Linux only) of each call, at `RAYON_NUM_THREADS` threads.
//!
//!   cargo run --release -p pss-mls --example upsample_time -- [RUNS]

use std::time::Instant;

use pss_core::prelude::KdTreeIndex;
use pss_mls::resample::{Mls, UpsampleOptions, upsample};
use pss_mls::{Degree, Gaussian, PcaPlane, default_radius};

#[path = "support/subset.rs"]
mod subset;

/// User + system CPU time of this process in seconds (clock ticks of 1/100 s).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let fields: Vec<&str> = after.split_whitespace().collect();
    let tick = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // Fields 14 and 15 of the line (utime, stime) are 11 and 12 after the ')'.
    (tick(11) + tick(12)) / 100.0
}

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(3);
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/bunny.ply");
    let bunny = pss_io::read::<f64>(std::path::Path::new(path))
        .unwrap()
        .model
        .points;
    let bunny = bunny.positions();
    let sparse = subset::subset(bunny, 5000, 1);
    // The full bunny's mean nearest-neighbour spacing, as run.sh passes it.
    let spacing = 1.0035e-3;
    let index = KdTreeIndex::new(&sparse);
    let weight = Gaussian::from_radius(default_radius(&sparse, &index).unwrap()).unwrap();
    let mls = Mls::new(weight, PcaPlane, Degree::new(2).unwrap());
    let mut options = UpsampleOptions::new(spacing);
    if let Some(seed) = std::env::var("SEED").ok().and_then(|t| t.parse().ok()) {
        options.seed = seed;
    }
    if let Some(t) = std::env::var("TOL").ok().and_then(|t| t.parse().ok()) {
        options.tolerance = t;
    }
    let diag =
        pss_core::BoundingBox::of_points(sparse.iter()).map_or(0.0, |b| (b.max - b.min).norm());
    for _ in 0..runs {
        let (cpu, wall) = (cpu_seconds(), Instant::now());
        let r = upsample(&sparse, &mls, &options).unwrap();
        let (cpu, wall) = (cpu_seconds() - cpu, wall.elapsed().as_secs_f64());
        // A digest of the output's bits, to tell identical results apart from changed ones.
        let digest = r
            .points
            .iter()
            .flat_map(|p| p.iter())
            .fold(0u64, |h, c| (h ^ c.to_bits()).wrapping_mul(0x100000001b3));
        println!(
            "{digest:016x}: {} inserted, {} steps, {} failed, {} unfilled: cpu {cpu:.2} s ({:.0}/s), wall {wall:.2} s ({:.0}/s)",
            r.inserted,
            r.steps,
            r.failed,
            r.unfilled.len(),
            r.inserted as f64 / cpu,
            r.inserted as f64 / wall
        );
        if std::env::var("CHECK").is_ok() {
            let surface = mls.surface(&sparse, &index).unwrap();
            let again = surface
                .project_all(&r.points[sparse.len()..], None)
                .unwrap();
            let worst = r.points[sparse.len()..]
                .iter()
                .zip(again)
                .map(|(p, q)| q.map_or(f64::INFINITY, |q| (q.point - p).norm()))
                .fold(0.0, f64::max);
            println!(
                "reprojection: worst move {:.3e} of the diagonal",
                worst / diag
            );
        }
    }
}
