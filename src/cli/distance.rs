//! `pss distance A B`: the sampled distance between the MLS surfaces of two point sets
//! (thesis sections 2.3 and 3.5), and what the resampling commands share: reading a point
//! set, the uniformity report, the distance between two surfaces.

use std::path::{Path, PathBuf};

use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, PointCloud};
use pss_mls::resample::{DistanceOptions, SurfaceDistance, Uniformity, sample_errors, uniformity};
use serde_json::json;

use super::output::{fixed, sci};
use super::progress;
use super::surface_args::{SurfaceArgs, with_weight_and_domain};

/// Reads the positions of a point set.
pub(crate) fn read_points(path: &Path, quiet: bool) -> Result<PointCloud<f64>, String> {
    let loaded = progress::read::<f64>(path, quiet).map_err(|e| e.to_string())?;
    if loaded.model.points.is_empty() {
        return Err(format!("{}: no points", path.display()));
    }
    Ok(loaded.model.points)
}

/// Uniformity as JSON.
pub(crate) fn uniformity_json(u: &Uniformity) -> serde_json::Value {
    json!({
        "points": u.points,
        "nn_min": u.min,
        "nn_median": u.median,
        "nn_mean": u.mean,
        "nn_max": u.max,
        "largest_empty_circle": u.largest_empty_circle,
        "circle_to_spacing": u.circle_to_spacing,
    })
}

/// The uniformity of `points` as one line of the report; where it cannot be measured (too
/// few points), a line that says why, so that the report never fails the command.
pub(crate) fn uniformity_line(label: &str, points: &[Point3<f64>]) -> String {
    match measure(points) {
        Ok(u) => {
            // Zero spacings (coincident points) make the ratio NaN: said in words.
            let ratio = if u.circle_to_spacing.is_finite() {
                format!("{} mean spacings", fixed(u.circle_to_spacing, 2))
            } else {
                "(no ratio: the mean spacing is zero)".to_string()
            };
            format!(
                "{label}: {} points, nearest-neighbour distance min {} median {} max {}, largest empty circle {} = {ratio}",
                u.points,
                sci(u.min, 3),
                sci(u.median, 3),
                sci(u.max, 3),
                sci(u.largest_empty_circle.abs(), 3)
            )
        }
        Err(e) => format!("{label}: uniformity not measured ({e})"),
    }
}

/// Uniformity of a set, as a string error.
pub(crate) fn measure(points: &[Point3<f64>]) -> Result<Uniformity, String> {
    uniformity(points, pss_mls::resample::DEFAULT_UNIFORMITY_NEIGHBOURS).map_err(|e| e.to_string())
}

/// The distance between the surfaces of `a` and `b`, each with its own scale unless one
/// is given, with the options of `surface`; with sets in `common`, only over the samples
/// that also project onto each of their surfaces (each with its own scale too).
pub(crate) fn surface_distance(
    a: &[Point3<f64>],
    b: &[Point3<f64>],
    common: &[&[Point3<f64>]],
    surface: &SurfaceArgs,
    options: &DistanceOptions,
    quiet: bool,
) -> Result<SurfaceDistance, String> {
    let ia = KdTreeIndex::new(a);
    let ha = surface.scale(a, &ia, Some("surface A"), quiet)?.h;
    let degree = surface.degree()?;
    with_weight_and_domain!(surface, |weight, d| {
        let sa =
            pss_mls::MlsSurface::new(a, &ia, weight(ha)?, d, degree).map_err(|e| e.to_string())?;
        let errors_against = |b: &[Point3<f64>], what: &str| {
            let ib = KdTreeIndex::new(b);
            let hb = surface.scale(b, &ib, Some(what), quiet)?.h;
            let sb = pss_mls::MlsSurface::new(b, &ib, weight(hb)?, d, degree)
                .map_err(|e| e.to_string())?;
            sample_errors(a, &sa, &sb, options).map_err(|e| e.to_string())
        };
        let errors = errors_against(b, "surface B")?;
        let mut mask = errors.projected();
        for (k, c) in common.iter().enumerate() {
            let projected = errors_against(c, &format!("common surface {}", k + 1))?.projected();
            for (m, p) in mask.iter_mut().zip(projected) {
                *m &= p;
            }
        }
        errors.summary(Some(&mask)).map_err(|e| e.to_string())
    })
}

/// Distance figures as JSON.
pub(crate) fn distance_json(d: &SurfaceDistance) -> serde_json::Value {
    let [mean, rms, max] = d.relative();
    json!({
        "samples": d.samples,
        "failed": d.failed,
        "diagonal": d.diagonal,
        "mean": d.mean, "rms": d.rms, "max": d.max,
        "mean_relative": mean, "rms_relative": rms, "max_relative": max,
    })
}

/// Arguments of `pss distance`.
#[derive(clap::Args, Debug)]
pub struct DistanceArgs {
    /// The first point set: samples are drawn near its MLS surface.
    pub a: PathBuf,
    /// The second point set.
    pub b: PathBuf,
    /// Take the figures only over the samples that also project onto the MLS surface of
    /// this set (repeatable): measure several outputs against A on the same samples, so
    /// that one's holes, where its projections fail and drop out, do not flatter it.
    #[arg(long, value_name = "SET")]
    pub common_with: Vec<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    // The options of both surfaces.
    #[command(flatten)]
    pub surface: SurfaceArgs,
    /// Samples to draw (default: every point of A).
    #[arg(long)]
    pub samples: Option<usize>,
    /// The seed of the sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// `pss distance`.
pub fn run(args: &DistanceArgs, quiet: bool) -> Result<(), String> {
    args.surface.check()?;
    let a = read_points(&args.a, quiet)?;
    let b = read_points(&args.b, quiet)?;
    let common = args
        .common_with
        .iter()
        .map(|c| read_points(c, quiet))
        .collect::<Result<Vec<_>, _>>()?;
    let common: Vec<&[Point3<f64>]> = common.iter().map(|c| c.positions()).collect();
    let options = DistanceOptions {
        samples: args.samples,
        seed: args.seed,
        ..DistanceOptions::default()
    };
    let d = surface_distance(
        a.positions(),
        b.positions(),
        &common,
        &args.surface,
        &options,
        quiet,
    )?;
    super::mls_params::require_share(
        d.failed,
        d.samples + d.failed,
        "distance samples",
        "left out of the figures",
        None,
    )?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&distance_json(&d)).map_err(|e| e.to_string())?
        );
    } else {
        let [mean, rms, max] = d.relative();
        println!(
            "{} samples ({} failed): mean {}, RMS {}, max {} of the diagonal {}",
            d.samples,
            d.failed,
            sci(mean, 3),
            sci(rms, 3),
            sci(max, 3),
            fixed(d.diagonal, 6)
        );
    }
    Ok(())
}
