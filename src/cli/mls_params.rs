//! What `pss project`, `pss normals` and `pss curvature` share: the thread pool, batch
//! projection with a progress bar, and the orientation of the projected normals (their
//! surface options are [`super::surface_args`]).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use pss_core::spatial::LazyKdTree;
use pss_core::{Point3, PointCloud, SpatialIndex, Vector3};
use pss_mls::normals::{DEFAULT_ORIENTATION_NEIGHBOURS, orient_normals};
use pss_mls::{
    CompactCubic, Degree, Epsilon, FixedPlane, Gaussian, Interpolating, MlsError, MlsSurface,
    PcaPlane, ReferenceDomain, ThesisSolver, Weight,
};

use super::surface_args::{Domain, SurfaceArgs, WeightKind};

/// The most worker threads `--threads` may ask for: 4 × the cores available, at least 64
/// (so that a run's thread count can be reproduced on a smaller machine) and at most 1024.
/// More only adds busy threads that compete for the same cores (a pool of many thousands
/// spends minutes starting before any work begins); the output is the same at any count.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (4 * cores).clamp(64, 1024)
}

/// Runs `work` on a pool of `threads` workers, or on rayon's global pool. Refuses 0 and
/// more than [`max_threads`].
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce() -> Result<T, String> + Send,
) -> Result<T, String> {
    match threads {
        None => work(),
        Some(0) => Err("--threads must be at least 1".into()),
        Some(n) if n > max_threads() => Err(format!(
            "--threads {n}: at most {} on this machine (4 × its {} cores, within 64..=1024); the output is the same at any count",
            max_threads(),
            std::thread::available_parallelism().map_or(1, |n| n.get())
        )),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| format!("cannot start {n} threads: {e}"))?
            .install(work),
    }
}

/// The least share of the points whose projection (or normal) must succeed for a command
/// to succeed, unless `--min-projected` says otherwise: below it the output would be mostly
/// the input unchanged, which looks like a result and is not one.
pub const DEFAULT_MIN_PROJECTED: f64 = 0.9;

static MIN_PROJECTED: std::sync::OnceLock<f64> = std::sync::OnceLock::new();

/// Sets the share of [`require_share`] for this run (`--min-projected`): 0 to 1.
pub fn set_min_projected(share: f64) -> Result<(), String> {
    if !(0.0..=1.0).contains(&share) {
        return Err(format!(
            "--min-projected {share}: must be a share between 0 and 1"
        ));
    }
    // Set once, from the command line, before any command runs.
    let _ = MIN_PROJECTED.set(share);
    Ok(())
}

/// The share of [`require_share`]: `--min-projected`, else [`DEFAULT_MIN_PROJECTED`].
pub fn min_projected() -> f64 {
    *MIN_PROJECTED.get().unwrap_or(&DEFAULT_MIN_PROJECTED)
}

/// The rule of every command that projects points (or estimates their normals): says how
/// many of `total` `what` failed and what became of those points (`consequence`), on
/// stderr even under `--quiet` (the count is part of the result), with the first failure;
/// and fails when fewer than [`min_projected`] of them succeeded, or there were none.
pub fn require_share(
    failed: usize,
    total: usize,
    what: &str,
    consequence: &str,
    first: Option<&str>,
) -> Result<(), String> {
    if total == 0 {
        return Err(format!("no {what} to work on: the input has no points"));
    }
    let first = first.map(|e| format!("; first: {e}")).unwrap_or_default();
    let done = total - failed;
    let share = min_projected();
    if (done as f64) < share * total as f64 || done == 0 {
        return Err(format!(
            "only {done} of {total} {what} succeeded, fewer than --min-projected {share} of them (h too small or too large, too few neighbours, or a degenerate reference?){first}"
        ));
    }
    if failed > 0 {
        eprintln!("{failed} of {total} {what} failed ({consequence}){first}");
    }
    Ok(())
}

/// A progress bar on stderr that appears only once the work has lasted a second. Its
/// [`Bar::set`] takes `&self`, so that the batch's workers can report to it.
pub struct Bar {
    bar: ProgressBar,
    start: Instant,
    shown: AtomicBool,
    quiet: bool,
}

/// How long work runs before its bar appears.
const SHOW_AFTER: Duration = Duration::from_secs(1);

impl Bar {
    /// A hidden bar over `len` steps, labelled `message`; it never shows when `quiet`.
    pub fn new(len: usize, message: &str, quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({eta} left)")
                .expect("the template is a constant")
                .progress_chars("=> "),
        );
        bar.set_message(message.to_string());
        Bar {
            bar,
            start: Instant::now(),
            shown: AtomicBool::new(false),
            quiet,
        }
    }

    /// Sets the steps done (keeping the largest heard, since workers report out of order),
    /// showing the bar once the work has lasted long enough.
    pub fn set(&self, done: usize) {
        if done as u64 > self.bar.position() {
            self.bar.set_position(done as u64);
        }
        if !self.quiet
            && self.start.elapsed() > SHOW_AFTER
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
    }

    /// Removes the bar.
    pub fn finish(self) {
        self.bar.finish_and_clear();
    }
}

/// What a command keeps of one projection: the point, the unit surface normal and, where
/// asked for, the curvature (80 bytes, where a whole [`pss_mls::Projection`] takes over
/// 400).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    /// P(r).
    pub point: Point3<f64>,
    /// The unit surface normal at P(r).
    pub normal: Vector3<f64>,
    /// Mean curvature, Gaussian curvature, k1 and k2 (k1 ≥ k2), or zeros where not asked
    /// for.
    pub curvature: [f64; 4],
}

/// Projects `queries` onto the MLS surface of `data` (whose kd-tree is `index`) with the
/// weight, degree and domain of `args` and scale `h` (from [`SurfaceArgs::scale`]), through the library's batch path
/// ([`MlsSurface::project_many`], monomorphised for each weight and domain), with a
/// progress bar; the curvature only where `with_curvature`. Each failure is the operator's
/// error, naming the query's index.
pub fn project_points<I: SpatialIndex<f64>>(
    data: &PointCloud<f64>,
    index: &I,
    args: &SurfaceArgs,
    h: f64,
    queries: &[Point3<f64>],
    with_curvature: bool,
    quiet: bool,
) -> Result<Vec<Result<Projected, MlsError>>, String> {
    let points = data.positions();
    let degree = args.degree()?;
    let batch = Batch {
        points,
        index,
        degree,
        queries,
        with_curvature,
        quiet,
    };
    let e = |e: MlsError| e.to_string();
    match args.weight {
        WeightKind::Gaussian => batch.run(Gaussian::new(h).map_err(e)?, args.domain),
        WeightKind::Cubic => batch.run(CompactCubic::new(h).map_err(e)?, args.domain),
        WeightKind::Interpolating => {
            let weight = match data.confidence() {
                Some(c) if c.iter().all(|&c| c > 0.0 && c.is_finite()) => {
                    Interpolating::from_confidence(h, c, args.epsilon())
                }
                _ => Interpolating::new(h, Epsilon::Constant(args.epsilon())),
            }
            .map_err(e)?;
            batch.run(weight, args.domain)
        }
    }
}

/// One batch of [`project_points`], before its weight and domain are chosen.
struct Batch<'a, I: SpatialIndex<f64>> {
    points: &'a [Point3<f64>],
    index: &'a I,
    degree: Degree,
    queries: &'a [Point3<f64>],
    with_curvature: bool,
    quiet: bool,
}

impl<I: SpatialIndex<f64>> Batch<'_, I> {
    fn run<W: Weight<f64>>(
        &self,
        weight: W,
        domain: Domain,
    ) -> Result<Vec<Result<Projected, MlsError>>, String> {
        match domain {
            Domain::Thesis => self.with(weight, ThesisSolver::default()),
            Domain::Fixed => self.with(weight, FixedPlane),
            Domain::Pca => self.with(weight, PcaPlane),
        }
    }

    fn with<W: Weight<f64>, D: ReferenceDomain<f64>>(
        &self,
        weight: W,
        domain: D,
    ) -> Result<Vec<Result<Projected, MlsError>>, String> {
        let surface = MlsSurface::new(self.points, self.index, weight, domain, self.degree)
            .map_err(|e| e.to_string())?;
        let bar = Bar::new(self.queries.len(), "projecting", self.quiet);
        let report = |done: usize| bar.set(done);
        let with_curvature = self.with_curvature;
        let out = surface
            .project_many(self.queries, None, Some(&report), |m| {
                let (point, normal) = m.point_and_normal();
                let curvature = if with_curvature {
                    let k = m.curvature();
                    [k.mean, k.gaussian, k.k1, k.k2]
                } else {
                    [0.0; 4]
                };
                Projected {
                    point,
                    normal,
                    curvature,
                }
            })
            .map_err(|e| e.to_string())?;
        bar.finish();
        Ok(out)
    }
}

/// Flips a projection's normal and the curvature that follows its sign: k1, k2 become −k2,
/// −k1, the mean curvature changes sign, the Gaussian does not.
pub fn flip(p: &mut Projected) {
    p.normal = -p.normal;
    let [mean, gaussian, k1, k2] = p.curvature;
    p.curvature = [-mean, gaussian, -k2, -k1];
}

/// Gives the successful projections a consistent orientation, flipping their curvature
/// with them ([`flip`]), and returns one unit normal per query: along `given` (the input's
/// normals) where there are any, otherwise by Hoppe's MST propagation over the k-nearest
/// graph of `positions` (the output points), where failed queries take a neighbour's.
pub fn orient(
    positions: &[Point3<f64>],
    projections: &mut [Result<Projected, MlsError>],
    given: Option<&[Vector3<f64>]>,
) -> Result<Vec<Vector3<f64>>, String> {
    if let Some(given) = given {
        let mut normals = Vec::with_capacity(positions.len());
        for (p, g) in projections.iter_mut().zip(given) {
            match p {
                Ok(p) => {
                    if p.normal.dot(g) < 0.0 {
                        flip(p);
                    }
                    normals.push(p.normal);
                }
                Err(_) => normals.push(*g),
            }
        }
        return Ok(normals);
    }
    if let Some(Err(e)) = projections.first()
        && projections.iter().all(Result::is_err)
    {
        return Err(format!("no point projects onto the MLS surface: {e}"));
    }
    // The orientation asks its own grid, cell by cell; the tree is built only should it not.
    let index = LazyKdTree::new(positions);
    let unoriented: Vec<Option<Vector3<f64>>> = projections
        .iter()
        .map(|p| p.as_ref().ok().map(|p| p.normal))
        .collect();
    let oriented = orient_normals(
        positions,
        &index,
        &unoriented,
        DEFAULT_ORIENTATION_NEIGHBOURS,
    )
    .map_err(|e| format!("cannot orient the normals: {e}"))?;
    for (p, n) in projections.iter_mut().zip(&oriented.normals) {
        if let Ok(p) = p
            && p.normal.dot(n) < 0.0
        {
            flip(p);
        }
    }
    Ok(oriented.normals)
}

/// Applies [`require_share`] to the projections: says how many failed (even under
/// `--quiet`) and fails when too few succeeded. Returns the failures.
pub fn report_failures(projections: &[Result<Projected, MlsError>]) -> Result<usize, String> {
    let failed = projections.iter().filter(|p| p.is_err()).count();
    let first = projections
        .iter()
        .find_map(|p| p.as_ref().err())
        .map(|e| e.to_string());
    require_share(
        failed,
        projections.len(),
        "projections",
        "those points keep their input position",
        first.as_deref(),
    )?;
    Ok(failed)
}
