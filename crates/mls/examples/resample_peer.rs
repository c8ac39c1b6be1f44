//! Helpers of the resampling peer comparison (`benches/peers/resample/run.sh`):
//!
//! ```text
//! resample_peer uniformity FILE          # the sampling's uniformity, one line of JSON
//! resample_peer subset INPUT OUTPUT N SEED  # N distinct points of INPUT, chosen by SEED
//! ```
//!
//! `uniformity` prints [`pss_mls::resample::uniformity`] with its default 24 neighbours:
//! nearest-neighbour distances (min, median, mean, max) and the largest empty circle on the
//! points' tangent planes, also in mean spacings. `subset` writes positions only (any format
//! `pss-io` writes, by extension), in the input's order; the choice is a seeded (ChaCha8)
//! partial Fisher–Yates shuffle, so the same arguments give the same file.

use std::path::Path;

use pss_core::{Point3, PointCloud};
use pss_mls::resample::{DEFAULT_UNIFORMITY_NEIGHBOURS, uniformity};

#[path = "support/subset.rs"]
mod support_subset;
use support_subset::subset;

fn read(path: &str) -> Result<Vec<Point3<f64>>, Box<dyn std::error::Error>> {
    let loaded = pss_io::read::<f64>(Path::new(path))?;
    Ok(loaded.model.points.positions().to_vec())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| -> Result<&str, String> {
        args.get(i)
            .map(String::as_str)
            .ok_or_else(|| "missing argument; see the docs".into())
    };
    match arg(0)? {
        "uniformity" => {
            let points = read(arg(1)?)?;
            let u = uniformity(&points, DEFAULT_UNIFORMITY_NEIGHBOURS)?;
            println!(
                "{{\"points\": {}, \"nn_min\": {:e}, \"nn_median\": {:e}, \"nn_mean\": {:e}, \"nn_max\": {:e}, \"largest_empty_circle\": {:e}, \"median_empty_circle\": {:e}, \"circle_to_spacing\": {}}}",
                u.points,
                u.min,
                u.median,
                u.mean,
                u.max,
                u.largest_empty_circle,
                u.median_empty_circle,
                u.circle_to_spacing
            );
            Ok(())
        }
        "subset" => {
            let points = read(arg(1)?)?;
            let n: usize = arg(3)?.parse()?;
            if n == 0 || n > points.len() {
                return Err(
                    format!("subset of {n}: the input holds {} points", points.len()).into(),
                );
            }
            let chosen = subset(&points, n, arg(4)?.parse()?);
            let model = pss_io::Model::from_points(PointCloud::new(chosen)?);
            pss_io::write(Path::new(arg(2)?), &model, &pss_io::WriteOptions::default())?;
            Ok(())
        }
        other => Err(format!("unknown command {other}; see the docs").into()),
    }
}
