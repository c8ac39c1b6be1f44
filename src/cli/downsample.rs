//! `pss downsample IN -o OUT (--count N | --error E)`: down-sampling by least contribution
//! (thesis section 2.4.1); also the demo's resampling stage.

use std::path::{Path, PathBuf};
use std::time::Instant;

use pss_io::{Model, WriteOptions};
use pss_mls::Gaussian;
use pss_mls::resample::{
    DistanceOptions, DownsampleOptions, Mls, StopReason, UpsampleOptions, contribution_colors,
    diagonal, downsample, upsample,
};
use serde_json::json;

use super::distance::{
    distance_json, measure, read_points, surface_distance, uniformity_json, uniformity_line,
};
use super::output;
use super::surface_args::{Domain, SurfaceArgs, with_weight_and_domain};

/// Arguments of `pss downsample`.
#[derive(clap::Args, Debug)]
#[command(mut_arg("domain", |a| a.default_value("pca")))]
pub struct DownsampleArgs {
    /// The point set to read.
    pub input: PathBuf,
    /// Where to write the kept points.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Stop when this many points remain.
    #[arg(long, required_unless_present = "error")]
    pub count: Option<usize>,
    /// The error bound, as a fraction of the bounding-box diagonal: keep the distance
    /// between the input's MLS surface and the result's below this, over S_P near every
    /// input point (checked over discs of radius h/4, the region `pss distance` samples).
    #[arg(long, allow_negative_numbers = true)]
    pub error: Option<f64>,
    /// With --count: keep every input point within this many target spacings of a kept
    /// point (the target spacing is the input's mean nearest-neighbour distance × √(input
    /// count / N)); 0 turns the guard off, removing by least contribution alone.
    #[arg(long, allow_negative_numbers = true, default_value_t = pss_mls::resample::DEFAULT_COVER)]
    pub cover: f64,
    /// Project the points onto the MLS surface first (thesis Figure 2.7).
    #[arg(long)]
    pub project: bool,
    /// Colour the kept points by contribution (thesis Figure 2.6): blue → cyan → green →
    /// yellow → red from 0 to the error bound (or the 95th percentile of the contributions).
    #[arg(long)]
    pub colors: bool,
    // The surface of the contributions; its domain is PCA's by default.
    #[command(flatten)]
    pub surface: SurfaceArgs,
}

/// `pss downsample`.
pub fn run(args: &DownsampleArgs, quiet: bool) -> Result<(), String> {
    if args.count == Some(0) {
        return Err("--count 0: must be at least 1".into());
    }
    if !(args.cover.is_finite() && args.cover >= 0.0) {
        return Err(format!(
            "--cover {}: must be non-negative and finite",
            args.cover
        ));
    }
    if let Some(e) = args.error.filter(|e| !(e.is_finite() && *e >= 0.0)) {
        return Err(format!("--error {e}: must be non-negative and finite"));
    }
    args.surface.check()?;
    let cloud = read_points(&args.input, quiet)?;
    let points = cloud.positions();
    if let Some(c) = args.count.filter(|&c| c > points.len()) {
        return Err(format!(
            "--count {c}: the input holds only {} points",
            points.len()
        ));
    }
    let diag = diagonal(points).map_err(|e| e.to_string())?;
    let h = args.surface.scale_of(points, None, quiet)?.h;
    let degree = args.surface.degree()?;
    let options = DownsampleOptions {
        count: args.count,
        error: args.error.map(|e| e * diag),
        project_first: args.project,
        cover: (args.cover > 0.0).then_some(args.cover),
    };
    if !quiet {
        eprintln!(
            "defaults: domain {}, degree {}{}",
            args.surface.domain.name(),
            args.surface.degree,
            options
                .error
                .map(|e| format!(
                    ", error bound {} (diagonal {})",
                    output::sci(e, 3),
                    output::fixed(diag, 6)
                ))
                .unwrap_or_default()
        );
        eprintln!("{}", uniformity_line("before", points));
    }
    let start = Instant::now();
    let result = with_weight_and_domain!(args.surface, |weight, d| downsample(
        points,
        &Mls::new(weight(h)?, d, degree),
        &options
    )
    .map_err(|e| e.to_string()))?;
    let seconds = start.elapsed().as_secs_f64();
    if !quiet {
        eprintln!(
            "kept {} of {} points in {seconds:.3} s (stop: {:?}; {} contributions computed, {} removals refused{})",
            result.kept.len(),
            points.len(),
            result.stop,
            result.evaluations,
            result.refused,
            result
                .cover
                .map(|r| format!("; covering radius {}", output::sci(r, 3)))
                .unwrap_or_default()
        );
        if let (Some(count), StopReason::Exhausted) = (args.count, result.stop)
            && result.kept.len() > count
        {
            eprintln!(
                "note: --count {count} not reached: no remaining point can be removed (the \
                 surface of the others is undefined there, too few neighbours within the \
                 radius, or the removal would break --error)"
            );
        }
        eprintln!("{}", uniformity_line("after", &result.points));
    }
    let mut out = cloud.select(&result.kept).map_err(|e| e.to_string())?;
    out.set_positions(result.points.clone())
        .map_err(|e| e.to_string())?;
    if args.colors {
        let scale = options
            .error
            .unwrap_or_else(|| percentile(&result.contributions, 0.95));
        out.set_colors(Some(contribution_colors(&result.contributions, scale)))
            .map_err(|e| e.to_string())?;
    }
    output::save(
        &args.output,
        &Model::from_points(out),
        &WriteOptions::default(),
    )
    .map_err(|e| e.to_string())
}

/// The `q` quantile of the finite values (0 if none).
fn percentile(values: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|c| c.is_finite()).collect();
    v.sort_unstable_by(f64::total_cmp);
    v.get(((v.len() as f64 - 1.0) * q).round().max(0.0) as usize)
        .copied()
        .unwrap_or(0.0)
}

/// The demo's resampling stage: down-samples `input` (the bunny) to 10,000 points with the
/// fast PCA domain, writing `bunny_10k.ply` coloured by contribution; up-samples the result's
/// first 2,000 points to a circle bound of one input spacing (`upsampled.ply`); and reports
/// the surface distance of each to the input, timings and uniformity.
pub fn demo_stage(input: &Path, out_dir: &Path, quiet: bool) -> Result<serde_json::Value, String> {
    let cloud = read_points(input, quiet)?;
    let points = cloud.positions();
    let surface = SurfaceArgs {
        domain: Domain::Pca,
        ..SurfaceArgs::default()
    };
    let weight = Gaussian::new(surface.scale_of(points, Some("bunny surface"), quiet)?.h)
        .map_err(|e| e.to_string())?;
    let degree = surface.degree()?;
    let mls = Mls::new(weight, pss_mls::PcaPlane, degree);
    let target = 10_000.min(points.len());
    let start = Instant::now();
    let down =
        downsample(points, &mls, &DownsampleOptions::count(target)).map_err(|e| e.to_string())?;
    let down_s = start.elapsed().as_secs_f64();
    let mut out = cloud.select(&down.kept).map_err(|e| e.to_string())?;
    let scale = percentile(&down.contributions, 0.95);
    out.set_colors(Some(contribution_colors(&down.contributions, scale)))
        .map_err(|e| e.to_string())?;
    std::fs::create_dir_all(out_dir).map_err(|e| e.to_string())?;
    output::save(
        &out_dir.join("bunny_10k.ply"),
        &Model::from_points(out),
        &WriteOptions::default(),
    )
    .map_err(|e| e.to_string())?;
    let options = DistanceOptions::default();
    let down_d = surface_distance(points, &down.points, &[], &surface, &options, true)?;
    // Up-sampling: a sparse subset, filled back to the input's spacing.
    let sparse: Vec<_> = down.points.iter().step_by(5).copied().collect();
    let spacing = measure(points)?.mean;
    let sparse_weight =
        Gaussian::new(surface.scale_of(&sparse, None, true)?.h).map_err(|e| e.to_string())?;
    let start = Instant::now();
    let up = upsample(
        &sparse,
        &Mls::new(sparse_weight, pss_mls::PcaPlane, degree),
        &UpsampleOptions::new(spacing),
    )
    .map_err(|e| e.to_string())?;
    let up_s = start.elapsed().as_secs_f64();
    let up_cloud = pss_core::PointCloud::new(up.points.clone()).map_err(|e| e.to_string())?;
    output::save(
        &out_dir.join("upsampled.ply"),
        &Model::from_points(up_cloud),
        &WriteOptions::default(),
    )
    .map_err(|e| e.to_string())?;
    let up_d = surface_distance(points, &up.points, &[], &surface, &options, true)?;
    let report = json!({
        "downsample": {
            "input": points.len(), "kept": down.kept.len(), "seconds": down_s,
            "evaluations": down.evaluations,
            "distance_to_input": distance_json(&down_d),
            "uniformity_before": uniformity_json(&measure(points)?),
            "uniformity_after": uniformity_json(&measure(&down.points)?),
        },
        "upsample": {
            "input": sparse.len(), "output": up.points.len(), "seconds": up_s,
            "points_per_second": up.inserted as f64 / up_s.max(1e-9),
            "circle_bound": spacing,
            "distance_to_input": distance_json(&up_d),
            "uniformity_before": uniformity_json(&measure(&sparse)?),
            "uniformity_after": uniformity_json(&measure(&up.points)?),
        },
    });
    if !quiet {
        eprintln!(
            "resample: bunny {} → {} in {down_s:.2} s; {} → {} up-sampled in {up_s:.2} s",
            points.len(),
            down.kept.len(),
            sparse.len(),
            up.points.len()
        );
    }
    Ok(report)
}
