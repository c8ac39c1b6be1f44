//! `pss project IN -o OUT`: moves every point onto the MLS surface (section 2.2.1), which
//! smooths it, and writes the surface normals (and curvature); with `--onto REF`, onto the
//! surface of another point set. Also the demo's projection stage.

use std::path::{Path, PathBuf};
use std::time::Instant;

use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, PointCloud, Vector3};
use pss_io::{Model, WriteOptions};
use pss_mls::MlsError;

use super::mls_params::{self, Projected};
use super::output::{self, Precision};
use super::progress;
use super::surface_args::SurfaceArgs;
use super::tiled;

/// Arguments of `pss project`.
#[derive(clap::Args, Debug)]
pub struct ProjectArgs {
    /// The points to project (any format `pss info` reads).
    pub input: PathBuf,
    /// Where to write the projected points, with their normals; the format follows the
    /// extension. Faces and other attributes of the input are kept.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Project onto the MLS surface of this file's points instead of the input's own.
    #[arg(long, value_name = "REF")]
    pub onto: Option<PathBuf>,
    /// Also write the curvature at each projected point as vertex scalars: mean_curvature,
    /// gaussian_curvature, k1 and k2 (k1 ≥ k2; positive where the surface bends away from
    /// the normal; 0 where the projection failed).
    #[arg(long)]
    pub curvature: bool,
    #[command(flatten)]
    pub memory: tiled::MemoryArgs,
    /// Work on the whole set at once where it fits the budget, not tile by tile: the
    /// normals are then oriented over one graph of every point (more memory and time;
    /// the positions and unoriented normals are the same either way).
    #[arg(long)]
    pub whole: bool,
    #[command(flatten)]
    pub surface: SurfaceArgs,
    /// Worker threads (default: one per core). The output is the same at any count.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// What a projection run produced.
struct Outcome {
    /// The output model.
    model: Model<f64>,
    /// The projections, oriented.
    projections: Vec<Result<Projected, MlsError>>,
    /// Failed projections.
    failures: usize,
    /// The weight's h.
    h: f64,
    /// Mean distance moved by the successful projections.
    mean_displacement: f64,
    /// The seconds the projection took, reading and writing aside.
    seconds: f64,
    /// The seconds of the kd-tree and the default h, and of the normals' orientation.
    index_seconds: f64,
    orient_seconds: f64,
}

/// A curvature quantity written as a vertex scalar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CurvatureScalar {
    /// The mean curvature (k1 + k2)/2, `mean_curvature`.
    Mean,
    /// The Gaussian curvature k1·k2, `gaussian_curvature`.
    Gaussian,
    /// The larger principal curvature, `k1`.
    K1,
    /// The smaller principal curvature, `k2`.
    K2,
}

impl CurvatureScalar {
    /// All four, in the order they are written.
    pub const ALL: [CurvatureScalar; 4] = [Self::Mean, Self::Gaussian, Self::K1, Self::K2];

    /// The scalar's name in the output file.
    pub fn name(self) -> &'static str {
        match self {
            Self::Mean => "mean_curvature",
            Self::Gaussian => "gaussian_curvature",
            Self::K1 => "k1",
            Self::K2 => "k2",
        }
    }

    /// The quantity's value at a projection.
    pub fn of(self, p: &Projected) -> f64 {
        let [mean, gaussian, k1, k2] = p.curvature;
        match self {
            Self::Mean => mean,
            Self::Gaussian => gaussian,
            Self::K1 => k1,
            Self::K2 => k2,
        }
    }
}

/// Projects the points of `input` onto the MLS surface of `reference` (or of `input`
/// itself), orients the normals and builds the output model: `input` with its positions
/// moved (failed points stay), the normals set, and the curvature `scalars`.
fn project_model(
    input: &Model<f64>,
    reference: Option<&PointCloud<f64>>,
    args: &SurfaceArgs,
    scalars: &[CurvatureScalar],
    quiet: bool,
) -> Result<Outcome, String> {
    let data = reference.unwrap_or(&input.points);
    let queries = input.points.positions();
    let start = Instant::now();
    let index = KdTreeIndex::new(data.positions());
    let h = args.scale(data.positions(), &index, None, quiet)?.h;
    let index_seconds = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let mut projections =
        mls_params::project_points(data, &index, args, h, queries, !scalars.is_empty(), quiet)?;
    let seconds = start.elapsed().as_secs_f64();
    let failures = mls_params::report_failures(&projections)?;
    let positions: Vec<Point3<f64>> = queries
        .iter()
        .zip(&projections)
        .map(|(q, p)| p.as_ref().map_or(*q, |p| p.point))
        .collect();
    let start = Instant::now();
    let normals = mls_params::orient(&positions, &mut projections, input.points.normals())?;
    let orient_seconds = start.elapsed().as_secs_f64();
    let moved: f64 = queries
        .iter()
        .zip(&projections)
        .filter_map(|(q, p)| p.as_ref().ok().map(|p| (p.point - q).norm()))
        .sum();
    let mut points = input.points.clone();
    points.set_positions(positions).map_err(|e| e.to_string())?;
    points
        .set_normals(Some(normals))
        .map_err(|e| e.to_string())?;
    set_curvature(&mut points, &projections, scalars)?;
    Ok(Outcome {
        model: Model {
            points,
            faces: input.faces.clone(),
        },
        failures,
        h,
        mean_displacement: moved / (projections.len() - failures).max(1) as f64,
        projections,
        seconds,
        index_seconds,
        orient_seconds,
    })
}

/// Sets the four curvature scalars of `points` ([`CurvatureScalar::ALL`]) from one
/// `[mean, gaussian, k1, k2]` per point.
pub fn set_curvature_columns(
    points: &mut PointCloud<f64>,
    curvature: &[[f64; 4]],
) -> Result<(), String> {
    for (a, scalar) in CurvatureScalar::ALL.iter().enumerate() {
        points
            .set_scalar(scalar.name(), curvature.iter().map(|c| c[a]).collect())
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Sets the curvature `scalars` of `points` from the projections, 0 where one failed.
pub fn set_curvature(
    points: &mut PointCloud<f64>,
    projections: &[Result<Projected, MlsError>],
    scalars: &[CurvatureScalar],
) -> Result<(), String> {
    for &scalar in scalars {
        let values = projections
            .iter()
            .map(|p| p.as_ref().map_or(0.0, |p| scalar.of(p)))
            .collect();
        points
            .set_scalar(scalar.name(), values)
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// `pss project` through tiles ([`tiled::project`]).
fn run_tiled(args: &ProjectArgs, budget: u64, quiet: bool) -> Result<(), String> {
    tiled::check_run(&args.input, &args.output, &args.surface, args.curvature)?;
    let outcome = mls_params::with_threads(args.threads, || {
        tiled::project(
            &args.input,
            &args.output,
            &args.surface,
            tiled::Job {
                curvature: args.curvature,
                in_place: false,
            },
            budget,
            quiet,
        )
    })?;
    if !quiet {
        eprintln!(
            "projected {} of {} points in {:.2} s (mean displacement {:.3e}) in {} tiles; wrote {}",
            outcome.count - outcome.failures,
            outcome.count,
            outcome.project_seconds,
            outcome.mean_displacement,
            outcome.tiles,
            args.output.display()
        );
        eprintln!("{}", outcome.stages);
    }
    Ok(())
}

/// `pss project` on an input in memory, larger than one tile: through the tiles of a
/// streamed run ([`tiled::project_in_memory`]), which hold one tile's working memory at a
/// time and give the streamed run's output.
fn run_in_memory_tiles(
    args: &ProjectArgs,
    input: &Model<f64>,
    read_seconds: f64,
    quiet: bool,
) -> Result<(), String> {
    let job = tiled::Job {
        curvature: args.curvature,
        in_place: false,
    };
    let tiled = mls_params::with_threads(args.threads, || {
        tiled::project_in_memory(&input.points, &args.input, &args.surface, job, quiet)
    })?;
    let mut points = input.points.clone();
    points
        .set_positions(tiled.positions)
        .map_err(|e| e.to_string())?;
    points
        .set_normals(Some(tiled.normals))
        .map_err(|e| e.to_string())?;
    if let Some(curvature) = tiled.curvature {
        set_curvature_columns(&mut points, &curvature)?;
    }
    let model = Model {
        points,
        faces: input.faces.clone(),
    };
    let start = Instant::now();
    output::write(
        &args.output,
        &model,
        Precision::of(input),
        &WriteOptions::default(),
    )?;
    let write_seconds = start.elapsed().as_secs_f64();
    let outcome = tiled.outcome;
    if !quiet {
        eprintln!(
            "projected {} of {} points in {:.2} s (mean displacement {:.3e}); wrote {}",
            outcome.count - outcome.failures,
            outcome.count,
            outcome.project_seconds,
            outcome.mean_displacement,
            args.output.display()
        );
        eprintln!(
            "stages: read {read_seconds:.2} s, {}, write {write_seconds:.2} s",
            outcome.stages
        );
    }
    Ok(())
}

/// `pss project`.
pub fn run(args: &ProjectArgs, quiet: bool) -> Result<(), String> {
    args.surface.check()?;
    let budget = args.memory.budget();
    if args.onto.is_none() && tiled::streams(&args.input, budget, args.whole, quiet) {
        return run_tiled(args, budget, quiet);
    }
    let start = Instant::now();
    let input = progress::read::<f64>(&args.input, quiet).map_err(|e| e.to_string())?;
    let reference = match &args.onto {
        Some(path) => Some(
            progress::read::<f64>(path, quiet)
                .map_err(|e| e.to_string())?
                .model
                .points,
        ),
        None => None,
    };
    let scalars: &[CurvatureScalar] = if args.curvature {
        &CurvatureScalar::ALL
    } else {
        &[]
    };
    let names: Vec<&str> = scalars.iter().map(|s| s.name()).collect();
    output::check_loss_before(&args.output, &input.model, &names, false)?;
    let read_seconds = start.elapsed().as_secs_f64();
    if reference.is_none() && tiled::tiles_in_memory(&input.model.points, &args.surface, args.whole)
    {
        return run_in_memory_tiles(args, &input.model, read_seconds, quiet);
    }
    let outcome = mls_params::with_threads(args.threads, || {
        project_model(
            &input.model,
            reference.as_ref(),
            &args.surface,
            scalars,
            quiet,
        )
    })?;
    let start = Instant::now();
    output::write(
        &args.output,
        &outcome.model,
        Precision::of(&input.model),
        &WriteOptions::default(),
    )?;
    let write_seconds = start.elapsed().as_secs_f64();
    if !quiet {
        eprintln!(
            "projected {} of {} points in {:.2} s (mean displacement {:.3e}); wrote {}",
            outcome.projections.len() - outcome.failures,
            outcome.projections.len(),
            outcome.seconds,
            outcome.mean_displacement,
            args.output.display()
        );
        eprintln!(
            "stages: read {read_seconds:.2} s, index and h {:.2} s, project {:.2} s, orient {:.2} s, write {write_seconds:.2} s",
            outcome.index_seconds, outcome.seconds, outcome.orient_seconds
        );
    }
    Ok(())
}

/// The demo's projection stage: projects the points of `input` (the bundled bunny) onto
/// their own MLS surface with the default parameters, writes
/// `out_dir/bunny_projected.ply` with normals and mean curvature, and returns a summary:
/// points, failures, h, the mean displacement relative to the bounding box diagonal, and
/// the seconds the projection took.
pub fn demo_stage(input: &Path, out_dir: &Path, quiet: bool) -> Result<serde_json::Value, String> {
    let loaded = progress::read::<f64>(input, quiet).map_err(|e| e.to_string())?;
    let args = SurfaceArgs::default();
    let outcome = project_model(&loaded.model, None, &args, &[CurvatureScalar::Mean], quiet)?;
    std::fs::create_dir_all(out_dir)
        .map_err(|e| format!("{}: cannot create the folder: {e}", out_dir.display()))?;
    let path = out_dir.join("bunny_projected.ply");
    output::write(
        &path,
        &outcome.model,
        Precision::of(&loaded.model),
        &WriteOptions::default(),
    )?;
    let diagonal = loaded
        .model
        .points
        .bounding_box()
        .map_or(0.0, |b| b.diagonal());
    let normals_unit = outcome.model.points.normals().is_some_and(|n| {
        n.iter()
            .all(|n: &Vector3<f64>| (n.norm() - 1.0).abs() < 1e-9)
    });
    if !quiet {
        eprintln!(
            "projected {} points ({} failed) in {:.2} s, h = {:.6}; wrote {}",
            outcome.projections.len(),
            outcome.failures,
            outcome.seconds,
            outcome.h,
            path.display()
        );
    }
    Ok(serde_json::json!({
        "input": input.display().to_string(),
        "output": path.display().to_string(),
        "points": outcome.projections.len(),
        "failures": outcome.failures,
        "h": outcome.h,
        "mean_displacement_over_diagonal": if diagonal > 0.0 { outcome.mean_displacement / diagonal } else { 0.0 },
        "normals_unit_length": normals_unit,
        "seconds": outcome.seconds,
    }))
}
