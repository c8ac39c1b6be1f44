//! `pss upsample IN -o OUT --spacing S`: up-sampling at the largest empty circles of local
//! Voronoi diagrams (thesis section 2.4.2).

use std::path::PathBuf;
use std::time::Instant;

use pss_core::PointCloud;
use pss_io::{Model, WriteOptions};
use pss_mls::resample::{MAX_UPSAMPLE_NEIGHBOURS, Mls, UpsampleOptions, upsample};

use super::distance::{read_points, uniformity_line};
use super::mls_params;
use super::output;
use super::surface_args::{SurfaceArgs, with_weight_and_domain};

/// Arguments of `pss upsample`.
#[derive(clap::Args, Debug)]
#[command(mut_arg("domain", |a| a.default_value("pca")))]
pub struct UpsampleArgs {
    /// The point set to read.
    pub input: PathBuf,
    /// Where to write the input and the inserted points.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Stop when no empty circle on the surface has a radius above this (the thesis's
    /// threshold); the spacing ends between about S and 1.7·S.
    #[arg(long, allow_negative_numbers = true)]
    pub spacing: f64,
    /// The seed of the random choice of points.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Neighbours in each local Delaunay triangulation.
    #[arg(long, default_value_t = pss_mls::resample::DEFAULT_UPSAMPLE_NEIGHBOURS)]
    pub neighbours: usize,
    // The surface of the projections; its domain is PCA's by default.
    #[command(flatten)]
    pub surface: SurfaceArgs,
}

/// `pss upsample`.
pub fn run(args: &UpsampleArgs, quiet: bool) -> Result<(), String> {
    if !(args.spacing.is_finite() && args.spacing > 0.0) {
        return Err(format!(
            "--spacing {}: must be positive and finite",
            args.spacing
        ));
    }
    if args.neighbours < 4 {
        return Err(format!(
            "--neighbours {}: a triangulation needs the point and at least 3 others",
            args.neighbours
        ));
    }
    if args.neighbours > MAX_UPSAMPLE_NEIGHBOURS {
        return Err(format!(
            "--neighbours {}: at most {MAX_UPSAMPLE_NEIGHBOURS} (the circles need only the ring about each point, about 6; the default is {})",
            args.neighbours,
            pss_mls::resample::DEFAULT_UPSAMPLE_NEIGHBOURS
        ));
    }
    args.surface.check()?;
    let cloud = read_points(&args.input, quiet)?;
    let points = cloud.positions();
    let neighbours = args.neighbours.min(points.len()).max(4);
    if neighbours < args.neighbours && !quiet {
        eprintln!(
            "--neighbours {}: the input has only {} points, so each triangulation takes them all",
            args.neighbours,
            points.len()
        );
    }
    let h = args.surface.scale_of(points, None, quiet)?.h;
    let degree = args.surface.degree()?;
    let options = UpsampleOptions {
        seed: args.seed,
        neighbours,
        ..UpsampleOptions::new(args.spacing)
    };
    if !quiet {
        eprintln!(
            "defaults: domain {}, degree {}, seed {}, {} neighbours",
            args.surface.domain.name(),
            args.surface.degree,
            args.seed,
            args.neighbours
        );
        eprintln!("{}", uniformity_line("before", points));
    }
    let start = Instant::now();
    let result = with_weight_and_domain!(args.surface, |weight, d| upsample(
        points,
        &Mls::new(weight(h)?, d, degree),
        &options
    )
    .map_err(|e| e.to_string()))?;
    let seconds = start.elapsed().as_secs_f64();
    mls_params::require_share(
        result.unprojected,
        points.len(),
        "input projections",
        "no circle is sought about those points",
        None,
    )
    .map_err(|e| format!("up-sampling: {e}; try a larger --radius or a lower --degree"))?;
    if !quiet {
        eprintln!(
            "inserted {} points in {seconds:.3} s ({:.0} points/s), {} steps, {} centres refused",
            result.inserted,
            result.inserted as f64 / seconds.max(1e-9),
            result.steps,
            result.failed
        );
        match result.largest_unfilled() {
            Some(r) => eprintln!(
                "{} points keep an empty circle above {}: largest {}",
                result.unfilled.len(),
                args.spacing,
                output::sci(r, 3)
            ),
            None => eprintln!("no empty circle above {} is left", args.spacing),
        }
        if result.capped {
            eprintln!("stopped at the packing bound of the bounding box");
        }
        eprintln!("{}", uniformity_line("after", &result.points));
    }
    let out = PointCloud::new(result.points).map_err(|e| e.to_string())?;
    output::save(
        &args.output,
        &Model::from_points(out),
        &WriteOptions::default(),
    )
    .map_err(|e| e.to_string())
}
