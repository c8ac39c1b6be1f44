//! `pss curvature IN -o OUT`: the curvature of the MLS surface at every input point, as
//! vertex scalars, and optionally as colours.

use std::path::PathBuf;

use pss_core::prelude::KdTreeIndex;
use pss_core::{PointCloud, Rgb, Vector3};
use pss_io::{Model, WriteOptions};

use super::mls_params;
use super::output::{self, Precision};
use super::progress;
use super::project::{CurvatureScalar, set_curvature_columns};
use super::surface_args::SurfaceArgs;
use super::tiled;

/// Arguments of `pss curvature`.
#[derive(clap::Args, Debug)]
pub struct CurvatureArgs {
    /// The points (or mesh vertices) to evaluate the curvature at.
    pub input: PathBuf,
    /// Where to write them, unmoved, with the scalars mean_curvature, gaussian_curvature,
    /// k1 and k2 (k1 ≥ k2; positive where the surface bends away from the normal; 0 where
    /// the projection failed). Normals are added where the input has none, oriented
    /// consistently, since they fix the curvature's sign.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also colour the points by mean curvature: a diverging map from blue (59, 76, 192)
    /// through light grey (221, 221, 221) at zero to red (180, 4, 38), linear in RGB, over
    /// ±v with v the larger magnitude of the 2nd and 98th percentiles (beyond it, clamped).
    #[arg(long)]
    pub colors: bool,
    #[command(flatten)]
    pub memory: tiled::MemoryArgs,
    /// Work on the whole set at once where it fits the budget, not tile by tile: the
    /// normals are then oriented over one graph of every point (more memory and time;
    /// the curvatures and unoriented normals are the same either way).
    #[arg(long)]
    pub whole: bool,
    #[command(flatten)]
    pub surface: SurfaceArgs,
    /// Worker threads (default: one per core). The output is the same at any count.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// The ends and the middle of the colour map: the endpoints of Moreland's "cool to warm"
/// diverging map ("Diverging color maps for scientific visualization", 2009) and a light
/// grey between them.
const COLD: [f64; 3] = [59.0, 76.0, 192.0];
const ZERO: [f64; 3] = [221.0, 221.0, 221.0];
const WARM: [f64; 3] = [180.0, 4.0, 38.0];

/// The colour of `value` on the diverging map over [−`range`, `range`].
pub fn diverging(value: f64, range: f64) -> Rgb {
    let t = if range > 0.0 && value.is_finite() {
        (value / range).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let end = if t < 0.0 { COLD } else { WARM };
    let a = t.abs();
    std::array::from_fn(|c| (ZERO[c] + a * (end[c] - ZERO[c])).round() as u8)
}

/// The robust half-range of the values: the larger magnitude of their 2nd and 98th
/// percentiles (nearest rank), 0 for no values.
pub fn robust_range(values: &[f64]) -> f64 {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return 0.0;
    }
    sorted.sort_unstable_by(f64::total_cmp);
    let rank =
        |p: f64| sorted[((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1];
    rank(0.02).abs().max(rank(0.98).abs())
}

/// The colours of the mean curvatures, grey where a projection failed (`None`); and the
/// range v of the map.
fn colours(means: impl Iterator<Item = Option<f64>> + Clone) -> (Vec<Rgb>, f64) {
    let found: Vec<f64> = means.clone().flatten().collect();
    let range = robust_range(&found);
    let colours = means.map(|m| diverging(m.unwrap_or(0.0), range)).collect();
    (colours, range)
}

/// `pss curvature` through tiles ([`tiled::project`] in place).
fn run_tiled(args: &CurvatureArgs, budget: u64, quiet: bool) -> Result<(), String> {
    tiled::check_run(&args.input, &args.output, &args.surface, true)?;
    let job = tiled::Job {
        curvature: true,
        in_place: true,
    };
    let outcome = mls_params::with_threads(args.threads, || {
        tiled::project(&args.input, &args.output, &args.surface, job, budget, quiet)
    })?;
    if !quiet {
        eprintln!(
            "curvature at {} of {} points in {} tiles; wrote {}",
            outcome.count - outcome.failures,
            outcome.count,
            outcome.tiles,
            args.output.display()
        );
    }
    Ok(())
}

/// `pss curvature`.
pub fn run(args: &CurvatureArgs, quiet: bool) -> Result<(), String> {
    args.surface.check()?;
    let budget = args.memory.budget();
    if tiled::streams(&args.input, budget, args.whole, quiet) {
        if args.colors {
            return Err(format!(
                "{}: --colors needs every point's curvature at once (for the colour map's percentiles), and the input is larger than the --memory budget of {} MiB: give a larger budget or leave out --colors",
                args.input.display(),
                budget >> 20
            ));
        }
        return run_tiled(args, budget, quiet);
    }
    let input = progress::read::<f64>(&args.input, quiet).map_err(|e| e.to_string())?;
    let names: Vec<&str> = CurvatureScalar::ALL.iter().map(|s| s.name()).collect();
    output::check_loss_before(&args.output, &input.model, &names, args.colors)?;
    let cloud = &input.model.points;
    let found = mls_params::with_threads(args.threads, || {
        if tiled::tiles_in_memory(cloud, &args.surface, args.whole) {
            in_tiles(args, cloud, quiet)
        } else {
            whole(args, cloud, quiet)
        }
    })?;
    let mut points = cloud.clone();
    if points.normals().is_none() {
        points
            .set_normals(Some(found.normals))
            .map_err(|e| e.to_string())?;
    }
    set_curvature_columns(&mut points, &found.curvature)?;
    if args.colors {
        let means = found
            .curvature
            .iter()
            .zip(&found.failed)
            .map(|(c, &failed)| (!failed).then_some(c[0]));
        let (colours, range) = colours(means);
        if !quiet {
            eprintln!(
                "colours: mean curvature over ±{range:.6} (2nd–98th percentile), blue < 0 < red"
            );
        }
        points
            .set_colors(Some(colours))
            .map_err(|e| e.to_string())?;
    }
    let model = Model {
        points,
        faces: input.model.faces.clone(),
    };
    output::write(
        &args.output,
        &model,
        Precision::of(&input.model),
        &WriteOptions::default(),
    )?;
    if !quiet {
        eprintln!("wrote {}", args.output.display());
    }
    Ok(())
}

/// The curvature at every point: the four values ([`CurvatureScalar::ALL`]'s order, 0
/// where the projection failed), the oriented normals, and which projections failed.
struct Found {
    curvature: Vec<[f64; 4]>,
    normals: Vec<Vector3<f64>>,
    failed: Vec<bool>,
}

/// [`Found`] over the whole set at once.
fn whole(args: &CurvatureArgs, cloud: &PointCloud<f64>, quiet: bool) -> Result<Found, String> {
    let index = KdTreeIndex::new(cloud.positions());
    let h = args
        .surface
        .scale(cloud.positions(), &index, None, quiet)?
        .h;
    let mut projections = mls_params::project_points(
        cloud,
        &index,
        &args.surface,
        h,
        cloud.positions(),
        true,
        quiet,
    )?;
    mls_params::report_failures(&projections)?;
    let normals = mls_params::orient(cloud.positions(), &mut projections, cloud.normals())?;
    Ok(Found {
        curvature: projections
            .iter()
            .map(|p| p.as_ref().map_or([0.0; 4], |p| p.curvature))
            .collect(),
        failed: projections.iter().map(Result::is_err).collect(),
        normals,
    })
}

/// [`Found`] through the tiles of a streamed run ([`tiled::project_in_memory`]).
fn in_tiles(args: &CurvatureArgs, cloud: &PointCloud<f64>, quiet: bool) -> Result<Found, String> {
    let job = tiled::Job {
        curvature: true,
        in_place: true,
    };
    let tiled = tiled::project_in_memory(cloud, &args.input, &args.surface, job, quiet)?;
    if !quiet {
        eprintln!(
            "curvature at {} of {} points ({})",
            tiled.outcome.count - tiled.outcome.failures,
            tiled.outcome.count,
            tiled.outcome.stages
        );
    }
    Ok(Found {
        curvature: tiled.curvature.unwrap_or_default(),
        normals: tiled.normals,
        failed: tiled.failed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_map_ends_and_middle() {
        assert_eq!(diverging(0.0, 1.0), [221, 221, 221]);
        assert_eq!(diverging(-5.0, 1.0), [59, 76, 192]);
        assert_eq!(diverging(1.0, 1.0), [180, 4, 38]);
        assert_eq!(diverging(f64::NAN, 1.0), [221, 221, 221]);
        assert_eq!(diverging(3.0, 0.0), [221, 221, 221]);
    }

    #[test]
    fn robust_range_ignores_the_tails() {
        let mut v: Vec<f64> = (0..100).map(|i| i as f64 / 100.0 - 0.3).collect();
        v[0] = -1e9;
        v[99] = 1e9;
        // The 98th value in rank is 0.67 - the 2nd, -0.29; the outliers are ignored.
        assert!(
            (robust_range(&v) - 0.67).abs() < 1e-12,
            "{}",
            robust_range(&v)
        );
        assert_eq!(robust_range(&[]), 0.0);
    }
}
