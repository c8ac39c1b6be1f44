//! `pss project` (and `pss curvature`) in spatial tiles ([`pss_core::tiles::TilePlan`])
//! whose halos hold every point that can change a projection in their core: each tile is
//! projected and oriented on its own and the results go back into the input's order. An
//! input larger than the memory budget streams from its file through spill files
//! ([`spill`]); one that fits, but is larger than one tile, runs the same tiles from memory
//! ([`memory`]), so that its working memory is one tile's, whatever its size.
//!
//! Every output position and unoriented normal is, bit for bit, what the whole set in
//! one piece computes: a tile's data are the points within the halo of its core, in input
//! order, so each projection sees the same neighbours in the same order; the default h is
//! the same exact sum of the same per-point spacings ([`pss_core::ExactSum`]). The
//! orientation is Hoppe's MST within each tile, carried across seams: the points near a
//! tile's border, once oriented, seed the tiles that meet it
//! ([`pss_mls::normals::orient_normals_from`]): starting from the tile of the highest point
//! (the whole set's seed), the next tile is always the one whose data hold the most
//! oriented seam points. The streamed and in-memory runs of one file plan the same tiles
//! from the same sample and give the same output, orientation included.
//!
//! Stages: (1) survey the count, bounds, precision and an even sample; (2) plan the tiles;
//! (3) stream: read again, writing each point into the spill file of every tile whose
//! data hold it; in memory: list each tile's points; (4) for the default h, the spacing of
//! each tile's core points; (5) per tile, project, orient and keep the results with their
//! input index; (6) stream: merge the tiles' results by index into the output; in memory:
//! the results are in place. Spill files go to a hidden folder beside the output, removed
//! at the end (and on error or a signal).

mod memory;
mod spacing;
mod spill;
mod survey;
mod work;

use std::path::Path;
use std::time::Instant;

use pss_core::tiles::TilePlan;
use pss_core::{Point3, PointCloud, Vector3};
use pss_io::stream::PointChunks;

use super::mls_params;
use super::project::CurvatureScalar;
use super::surface_args::{SurfaceArgs, WeightKind};
use survey::Survey;
use work::{Run, TileStore, Totals};

/// Points read from the input at a time.
pub const CHUNK: usize = 1 << 18;

/// The most points a tile's data hold, whatever the budget: a tile's grids and orientation
/// graph then stay near the processor's caches, and its halo adds a few percent of points
/// (the choice and its measurements are in BENCHMARKS.md, "Streaming through tiles").
pub const MAX_TILE_POINTS: u64 = 1 << 18;

/// Bytes a point of a tile's data may take while the tile is worked on (its position and
/// normal, the batch's grid, the kept projections, the orientation's graph), with room for
/// the thesis solver's larger gathers: a tile holds at most the budget over this.
pub const TILE_BYTES_PER_POINT: u64 = 640;

/// Bytes a point may take in an in-memory run through tiles, its input model, the output
/// arrays and the output model included (about twice the peak that BENCHMARKS.md's 4M-point
/// run measures): the input is streamed when its points times this exceed the budget.
pub const IN_MEMORY_BYTES_PER_POINT: u64 = 300;

/// Bytes a point may take in a `--whole` run, which holds the orientation graph of every
/// point at once (about 1.5 times the measured peak).
pub const WHOLE_BYTES_PER_POINT: u64 = 600;

/// The memory option of the commands that stream.
#[derive(clap::Args, Debug, Clone)]
pub struct MemoryArgs {
    /// The memory budget, in bytes with an optional K, M, G or T (default: half the memory
    /// available). An input whose in-memory run would need more is streamed through
    /// spatial tiles that fit it, with the same positions and unoriented normals, bit for
    /// bit (a binary PLY, XYZ, PCD or LAS/LAZ of points, written as PLY or XYZ).
    #[arg(long, value_name = "BYTES", value_parser = parse_bytes)]
    pub memory: Option<u64>,
}

impl MemoryArgs {
    /// The budget given, or [`default_budget`].
    pub fn budget(&self) -> u64 {
        self.memory.unwrap_or_else(default_budget)
    }
}

/// The default memory budget: half the memory the system has available now (Linux
/// `MemAvailable`), or 4 GiB where that cannot be read.
pub fn default_budget() -> u64 {
    let available = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        m.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    available.map_or(4 << 30, |a| a / 2)
}

/// Parses a byte count with an optional K, M, G or T suffix (powers of 1024).
pub fn parse_bytes(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let (digits, scale) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let scale: u64 = match c.to_ascii_uppercase() {
                'K' => 1 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                _ => return Err(format!("`{text}`: the unit must be K, M, G or T")),
            };
            (&t[..i], scale)
        }
        _ => (t, 1),
    };
    let value: f64 = digits
        .parse()
        .map_err(|_| format!("`{text}` is not a byte count such as 2G or 512M"))?;
    if !(value.is_finite() && value > 0.0) || value * scale as f64 > u64::MAX as f64 {
        return Err(format!("`{text}`: the budget must be positive"));
    }
    Ok((value * scale as f64) as u64)
}

/// What a tiled run computes at each point.
#[derive(Clone, Copy, Debug)]
pub struct Job {
    /// Write the four curvatures as scalars.
    pub curvature: bool,
    /// Keep the input positions (and the input normals, where there are any), as
    /// `pss curvature` does, instead of moving the points onto the surface.
    pub in_place: bool,
}

/// Whether a command streams `input` through tiles: when its format streams and its points
/// times [`IN_MEMORY_BYTES_PER_POINT`] (or, for a `whole` run, [`WHOLE_BYTES_PER_POINT`])
/// exceed `budget`.
pub fn streams(input: &Path, budget: u64, whole: bool, quiet: bool) -> bool {
    let per_point = if whole {
        WHOLE_BYTES_PER_POINT
    } else {
        IN_MEMORY_BYTES_PER_POINT
    };
    streams_at(input, budget, per_point, quiet)
}

/// Whether a command that takes `bytes_per_point` in memory streams `input` within
/// `budget`: when its format streams and it is over budget. Says so where the input is
/// over budget but cannot be streamed (it has faces).
pub fn streams_at(input: &Path, budget: u64, bytes_per_point: u64, quiet: bool) -> bool {
    let Ok(chunks) = PointChunks::<f64>::open(input) else {
        return false;
    };
    let points = chunks.declared_points().unwrap_or_else(|| {
        // XYZ: at least 24 bytes a line of three values as written by most tools.
        std::fs::metadata(input).map_or(0, |m| m.len() / 24)
    });
    let over = points.saturating_mul(bytes_per_point) > budget;
    let left_out = chunks.left_out();
    if over && !left_out.is_empty() && !quiet {
        eprintln!(
            "pss: note: about {points} points would take more than the memory budget of {} MiB, but the file also holds {}, which streaming does not carry: reading it whole",
            budget >> 20,
            left_out.join(", ")
        );
    }
    over && left_out.is_empty()
}

/// Fails, before any work, where a streamed run of `args` cannot read `input` or write
/// `output`: a folder or permission problem, an output format other than PLY or XYZ (the
/// formats written in chunks; the input may be any that reads in chunks), one that would
/// lose attributes of the input or the curvatures (unless `--allow-loss`), or the
/// interpolating weight over the input's confidences (not carried into the tiles).
pub fn check_run(
    input: &Path,
    output: &Path,
    args: &SurfaceArgs,
    curvature: bool,
) -> Result<(), String> {
    super::output::check_target(output)?;
    if !matches!(
        pss_io::Format::from_path(output),
        Some(pss_io::Format::Ply | pss_io::Format::Xyz)
    ) {
        return Err(format!(
            "{}: a streamed run writes PLY or XYZ; choose such an output or a larger --memory",
            output.display()
        ));
    }
    let mut chunks = PointChunks::<f64>::open(input).map_err(|e| e.to_string())?;
    let first = chunks.next_chunk(1).map_err(|e| e.to_string())?;
    let Some(first) = first else {
        return Err(format!("{}: no points to project", input.display()));
    };
    if args.weight == WeightKind::Interpolating && first.confidence().is_some() {
        return Err(format!(
            "{}: the interpolating weight over per-point confidences is not streamed; give a larger --memory",
            input.display()
        ));
    }
    let names: Vec<&str> = if curvature {
        CurvatureScalar::ALL.iter().map(|s| s.name()).collect()
    } else {
        Vec::new()
    };
    super::output::check_loss_before(output, &pss_io::Model::from_points(first), &names, false)
}

/// An empty cloud with the colours, confidence and scalars of `cloud` (not its normals).
pub fn empty_like(cloud: &PointCloud<f64>) -> Result<PointCloud<f64>, String> {
    let e = |e: pss_core::CoreError| e.to_string();
    let mut empty = PointCloud::new(Vec::new()).map_err(e)?;
    if cloud.colors().is_some() {
        empty.set_colors(Some(Vec::new())).map_err(e)?;
    }
    if cloud.confidence().is_some() {
        empty.set_confidence(Some(Vec::new())).map_err(e)?;
    }
    for a in cloud.scalars() {
        empty.set_scalar(&a.name, Vec::new()).map_err(e)?;
    }
    Ok(empty)
}

/// What a tiled run reports.
pub struct TiledOutcome {
    pub count: usize,
    pub failures: usize,
    pub tiles: usize,
    pub mean_displacement: f64,
    pub project_seconds: f64,
    /// The seconds of each stage, for the stages line.
    pub stages: String,
}

/// The plan whose halo covers the support of the final h, its store and that h: the
/// halo starts from the given h, or from a guess at the default one (with room for the
/// exact value to come out larger), and the tiles are planned again, wider, where the
/// exact default h needs more.
fn plan_tiles<T: TileStore>(
    survey: &Survey,
    args: &SurfaceArgs,
    max_points: u64,
    quiet: bool,
    mut store_for: impl FnMut(TilePlan) -> Result<T, String>,
) -> Result<(T, f64), String> {
    let given_h = args.given_scale()?.map(|s| s.h);
    let mut halo = args.support_radius(match given_h {
        Some(h) => h,
        None => survey::guess_h(survey, args)?,
    })?;
    if given_h.is_none() {
        halo *= 1.5;
    }
    loop {
        let plan = TilePlan::new(
            &survey.bounds,
            &survey.sample,
            survey.count as u64,
            max_points,
            halo,
        )
        .map_err(|e| e.to_string())?;
        let store = store_for(plan)?;
        let h = match given_h {
            Some(h) => h,
            None => {
                let spacing = || spacing::exact_spacing(&store, survey.count).map(Some);
                args.scale_with(spacing, survey.count, None, quiet)?.h
            }
        };
        let needed = args.support_radius(h)?;
        if needed <= store.plan().halo() {
            return Ok((store, h));
        }
        halo = needed * 1.25;
    }
}

/// Runs the tiles of `store` and checks that enough of the projections succeeded.
fn run_all<T: TileStore>(
    store: &mut T,
    survey: &Survey,
    run: &Run<'_>,
    quiet: bool,
) -> Result<Totals, String> {
    let totals = work::run_tiles(store, run, &survey.top, quiet)?;
    mls_params::require_share(
        totals.failures,
        survey.count,
        "projections",
        "those points keep their input position",
        totals.first_failure.as_ref().map(|(_, e)| e.as_str()),
    )?;
    Ok(totals)
}

fn outcome(survey: &Survey, tiles: usize, totals: &Totals, stages: String) -> TiledOutcome {
    TiledOutcome {
        count: survey.count,
        failures: totals.failures,
        tiles,
        mean_displacement: totals.moved / (survey.count - totals.failures).max(1) as f64,
        project_seconds: totals.project_seconds,
        stages,
    }
}

/// `pss project` (or, with [`Job::in_place`], `pss curvature`) on `input`, streamed
/// through tiles that fit `budget` bytes, into `output` (PLY or XYZ).
pub fn project(
    input: &Path,
    output: &Path,
    args: &SurfaceArgs,
    job: Job,
    budget: u64,
    quiet: bool,
) -> Result<TiledOutcome, String> {
    let clock = Instant::now();
    let survey = survey::survey(input)?;
    if survey.dropped > 0 {
        super::progress::warn_dropped(input, survey.dropped)?;
    }
    let read_seconds = clock.elapsed().as_secs_f64();
    let max_points = (budget / TILE_BYTES_PER_POINT).clamp(1, MAX_TILE_POINTS);
    let clock = Instant::now();
    let (mut store, h) = plan_tiles(&survey, args, max_points, quiet, |plan| {
        spill::spill(input, plan, output, &survey.attributes, job.curvature)
    })?;
    let spill_seconds = clock.elapsed().as_secs_f64();
    let tiles = store.plan().tiles().len();
    if !quiet {
        eprintln!(
            "streaming {} points in {tiles} tiles (budget {} MiB, at most {} points a tile with its halo of {:.4})",
            survey.count,
            budget >> 20,
            store.plan().largest_estimate(),
            store.plan().halo()
        );
    }
    let run = Run {
        args,
        h,
        job,
        given_normals: survey.normals,
    };
    let totals = run_all(&mut store, &survey, &run, quiet)?;
    let clock = Instant::now();
    spill::merge(&store, &survey, output)?;
    let write_seconds = clock.elapsed().as_secs_f64();
    let stages = format!(
        "stages: read {read_seconds:.2} s, plan, spill and h {spill_seconds:.2} s, project {:.2} s, orient {:.2} s, merge and write {write_seconds:.2} s",
        totals.project_seconds, totals.orient_seconds
    );
    Ok(outcome(&survey, tiles, &totals, stages))
}

/// The output of an in-memory tiled run, by input index.
pub struct InMemoryOutput {
    pub positions: Vec<Point3<f64>>,
    pub normals: Vec<Vector3<f64>>,
    /// The four curvatures ([`CurvatureScalar::ALL`]'s order), where asked for.
    pub curvature: Option<Vec<[f64; 4]>>,
    /// Whether each point's projection failed (it keeps its input position).
    pub failed: Vec<bool>,
    pub outcome: TiledOutcome,
}

/// Whether an in-memory run of `args` over `cloud` goes through tiles: unless `--whole`,
/// where it has more
/// points than one tile holds (and fewer than 2^32), and nothing it needs is held by the
/// whole set only (the interpolating weight's per-point confidences).
pub fn tiles_in_memory(cloud: &PointCloud<f64>, args: &SurfaceArgs, whole: bool) -> bool {
    !whole
        && cloud.len() as u64 > MAX_TILE_POINTS
        && u32::try_from(cloud.len()).is_ok()
        && !(args.weight == WeightKind::Interpolating && cloud.confidence().is_some())
}

/// [`project`] on a cloud in memory (read from `name`), through the same tiles: the
/// output arrays are filled in place.
pub fn project_in_memory(
    cloud: &PointCloud<f64>,
    name: &Path,
    args: &SurfaceArgs,
    job: Job,
    quiet: bool,
) -> Result<InMemoryOutput, String> {
    let clock = Instant::now();
    let survey = survey::survey_of(cloud, name)?;
    let (mut store, h) = plan_tiles(&survey, args, MAX_TILE_POINTS, quiet, |plan| {
        Ok(memory::InMemory::new(cloud, plan, job.curvature))
    })?;
    let plan_seconds = clock.elapsed().as_secs_f64();
    let tiles = store.plan().tiles().len();
    let run = Run {
        args,
        h,
        job,
        given_normals: survey.normals,
    };
    let totals = run_all(&mut store, &survey, &run, quiet)?;
    let stages = format!(
        "plan and h {plan_seconds:.2} s, project {:.2} s, orient {:.2} s ({tiles} tiles)",
        totals.project_seconds, totals.orient_seconds
    );
    Ok(InMemoryOutput {
        outcome: outcome(&survey, tiles, &totals, stages),
        positions: store.positions,
        normals: store.normals,
        curvature: store.curvature,
        failed: store.failed,
    })
}
