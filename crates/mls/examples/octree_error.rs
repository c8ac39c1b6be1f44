//! Error and speed of the hierarchical neighbourhood (section 2.2.4) against the exact one:
//! every point of a cloud projected by the thesis solver through the exact kd-tree gather
//! and through the octree at several opening parameters θ.
//!
//! ```text
//! cargo run --release -p pss-mls --example octree_error -- INPUT [K...]
//! ```
//!
//! For each neighbour count K (default 50 and 300: the radius holding ~K points), prints the
//! mean and max distance between the exact and the approximate projections, relative to h and
//! to the bounding-box diagonal, and the speed-up. One thread.

use std::path::Path;
use std::time::Instant;

use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, Real};
use pss_mls::octree::Octree;
use pss_mls::surface::neighbour_radius;
use pss_mls::{Degree, Gaussian, MlsSurface, ThesisSolver, Weight};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let input = args.first().ok_or("usage: octree_error INPUT [K...]")?;
    let counts: Vec<usize> = if args.len() > 1 {
        args[1..]
            .iter()
            .map(|a| a.parse())
            .collect::<Result<_, _>>()?
    } else {
        vec![50, 300]
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global()?;
    let points: Vec<Point3<f64>> = pss_io::read::<f64>(Path::new(input))?
        .model
        .points
        .positions()
        .to_vec();
    let index = KdTreeIndex::new(&points);
    let (lo, hi) = points
        .iter()
        .fold((points[0].coords, points[0].coords), |(lo, hi), p| {
            (lo.inf(&p.coords), hi.sup(&p.coords))
        });
    let diagonal = (hi - lo).norm();
    let degree = Degree::new(2)?;
    println!("{input}: {} points, diagonal {diagonal:.4e}", points.len());
    println!(
        "{:>4} {:>5} {:>10} {:>10} {:>10} {:>10} {:>9} {:>8}",
        "K", "θ", "mean/h", "max/h", "mean/diag", "max/diag", "time s", "speed-up"
    );
    for &k in &counts {
        let weight = Gaussian::from_radius(neighbour_radius(&points, &index, k)?)?;
        let h = weight.h().as_f64();
        let exact = MlsSurface::new(&points, &index, weight, ThesisSolver::default(), degree)?;
        let start = Instant::now();
        let reference = exact.project_points(&points, None)?;
        let base = start.elapsed().as_secs_f64();
        println!(
            "{k:>4} {:>5} {:>10} {:>10} {:>10} {:>10} {base:>9.3} {:>8}",
            "exact", "-", "-", "-", "-", "1.00"
        );
        for theta in [0.3, 0.6, 1.0] {
            let tree = Octree::new(&points, theta)?;
            let surface =
                MlsSurface::new(&points, &index, weight, ThesisSolver::default(), degree)?
                    .with_source(&tree)?;
            let start = Instant::now();
            let got = surface.project_points(&points, None)?;
            let time = start.elapsed().as_secs_f64();
            let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
            for (a, b) in reference.iter().zip(&got) {
                if let (Ok(a), Ok(b)) = (a, b) {
                    let e = (a.0 - b.0).norm();
                    sum += e;
                    max = max.max(e);
                    n += 1;
                }
            }
            let mean = sum / n as f64;
            println!(
                "{k:>4} {theta:>5} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e} {time:>9.3} {:>8.2}",
                mean / h,
                max / h,
                mean / diagonal,
                max / diagonal,
                base / time
            );
        }
    }
    Ok(())
}
