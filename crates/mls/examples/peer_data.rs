//! Data for the PCL comparison (`benches/peers/pcl_mls/run.sh`):
//!
//! ```text
//! peer_data sphere OUTPUT N SIGMA SEED   # N Fibonacci points on the unit sphere, Gaussian noise σ
//! peer_data points INPUT OUTPUT          # positions only, as f32 (for PCL's readers)
//! peer_data error FILE...                # mean and max |‖p‖ − 1| over each file's points
//! peer_data radius FILE K                # the radius holding ~K neighbours, and h = R/2.63
//! ```
//!
//! The noise is seeded (ChaCha8), so the same arguments give the same file.

use std::path::Path;

use pss_core::{Point3, PointCloud, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn write(path: &str, points: Vec<Point3<f32>>) -> Result<(), Box<dyn std::error::Error>> {
    let model = pss_io::Model::from_points(PointCloud::new(points)?);
    pss_io::write(Path::new(path), &model, &pss_io::WriteOptions::default())?;
    Ok(())
}

/// A standard normal sample (Box–Muller).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| -> Result<&str, String> {
        args.get(i)
            .map(String::as_str)
            .ok_or_else(|| "missing argument; see the docs".into())
    };
    match arg(0)? {
        "sphere" => {
            let n: usize = arg(2)?.parse()?;
            let sigma: f64 = arg(3)?.parse()?;
            let mut rng = ChaCha8Rng::seed_from_u64(arg(4)?.parse()?);
            let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
            let points = (0..n)
                .map(|i| {
                    let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
                    let rho = (1.0 - z * z).sqrt();
                    let phi = golden * i as f64;
                    let p = Vector3::new(rho * phi.cos(), rho * phi.sin(), z);
                    let noise = Vector3::new(normal(&mut rng), normal(&mut rng), normal(&mut rng));
                    Point3::from(p + noise * sigma).cast::<f32>()
                })
                .collect();
            write(arg(1)?, points)
        }
        "points" => {
            let loaded = pss_io::read::<f32>(Path::new(arg(1)?))?;
            write(arg(2)?, loaded.model.points.positions().to_vec())
        }
        "error" => {
            for path in &args[1..] {
                let loaded = pss_io::read::<f64>(Path::new(path))?;
                let p = loaded.model.points.positions();
                let e: Vec<f64> = p.iter().map(|p| (p.coords.norm() - 1.0).abs()).collect();
                let mean = e.iter().sum::<f64>() / e.len() as f64;
                let max = e.iter().copied().fold(0.0, f64::max);
                println!(
                    "{path}: {} points, mean |‖p‖−1| = {mean:.3e}, max {max:.3e}",
                    e.len()
                );
            }
            Ok(())
        }
        "radius" => {
            let points = pss_io::read::<f64>(Path::new(arg(1)?))?
                .model
                .points
                .positions()
                .to_vec();
            let index = pss_core::prelude::KdTreeIndex::new(&points);
            let radius = pss_mls::surface::neighbour_radius(&points, &index, arg(2)?.parse()?)?;
            let h = pss_mls::Weight::h(&pss_mls::Gaussian::from_radius(radius)?);
            println!("{radius:e} {h:e}");
            Ok(())
        }
        other => Err(format!("unknown command {other}").into()),
    }
}
