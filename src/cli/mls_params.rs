//! What `pss project`, `pss normals` and `pss curvature` share: the MLS options and their
//! defaults from the data, the thread pool, batch projection with a progress bar, and the
//! orientation of the projected normals.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use pss_core::prelude::KdTreeIndex;
use pss_core::spatial::LazyKdTree;
use pss_core::{Point3, PointCloud, SpatialIndex, Vector3, mean_spacing_with};
use pss_mls::normals::{DEFAULT_ORIENTATION_NEIGHBOURS, orient_normals};
use pss_mls::surface::SPACING_NEIGHBOURS;
use pss_mls::weight::DEFAULT_NEGLECT_THRESHOLD;
use pss_mls::{
    CompactCubic, DEFAULT_RADIUS_FACTOR, Degree, Epsilon, FixedPlane, Gaussian, Interpolating,
    MlsError, MlsSurface, PcaPlane, ReferenceDomain, ThesisSolver, Weight,
};

/// The weight functions θ of the MLS sums.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WeightKind {
    /// θ(d) = exp(−d²/h²) (Eq. 2.4), neglected beyond 2.63·h, where θ < 10⁻³.
    Gaussian,
    /// θ = 2x³ − 3x² + 1 with x = d/h (Eq. 2.8): zero beyond h.
    Cubic,
    /// θ = e^{−d²/h²}/(1 − e^{−d²/h²} + ε) (Eq. 2.9), neglected beyond 2.63·h.
    Interpolating,
}

/// The reference domains of every command that works on an MLS surface (`--domain`):
/// how the local plane H is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Domain {
    /// The thesis's non-linear minimisation of Eq. 2.2 (section 2.2.3) in its
    /// exact-projection mode (Eqs. 2.5–2.7): a true projection. (`--frame full`, the old spelling, means this.)
    #[value(alias = "full")]
    Thesis,
    /// The plane through the point itself (the fast trade-off of section 2.2.4): fastest.
    Fixed,
    /// One weighted-PCA plane at the point (as PCL's MLS): fast.
    Pca,
}

/// The MLS options of `pss project` and `pss curvature`.
#[derive(clap::Args, Debug, Clone)]
pub struct MlsArgs {
    /// The weight's scale h, in the units of the input. For the Gaussian and the
    /// interpolating weight θ = exp(−d²/h²)…, and points farther than 2.63·h (where
    /// θ < 10⁻³) are neglected; for the cubic, h is the support radius. Default: from the
    /// data, a neglect radius of 3.6 × the mean spacing (the mean distance to the 6 nearest
    /// neighbours), about 40 neighbours; printed unless --quiet.
    #[arg(long, allow_negative_numbers = true, value_name = "H")]
    pub h: Option<f64>,
    /// The weight function.
    #[arg(long, value_enum, default_value_t = WeightKind::Gaussian)]
    pub weight: WeightKind,
    /// ε of the interpolating weight (Eq. 2.9): smaller interpolates more closely. Divided
    /// by each point's confidence where the input has positive confidences.
    #[arg(
        long,
        allow_negative_numbers = true,
        default_value_t = 0.5,
        value_name = "E"
    )]
    pub epsilon: f64,
    /// Total degree of the local polynomial (Eq. 2.3), 0 to 4.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(0..=4))]
    pub degree: u8,
    /// How the local reference plane is found. (`--frame`, with `full` for `thesis`, is
    /// the old spelling, kept for one release.)
    #[arg(long, alias = "frame", value_enum, default_value_t = Domain::Thesis)]
    pub domain: Domain,
    /// Worker threads (default: one per core). The output is the same at any count.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// √ln(1/τ): the neglect radius of the Gaussian-tailed weights in units of h (≈ 2.63).
fn neglect_factor() -> f64 {
    (1.0 / DEFAULT_NEGLECT_THRESHOLD).ln().sqrt()
}

/// The radius at which `weight` neglects points, in units of its h.
fn radius_per_h(weight: WeightKind) -> f64 {
    match weight {
        WeightKind::Cubic => 1.0,
        WeightKind::Gaussian | WeightKind::Interpolating => neglect_factor(),
    }
}

/// The h of `weight`: `given`, or the default from the data (3.6 mean spacings of neglect
/// radius, [`pss_mls::default_radius`]), said on stderr unless `quiet`.
pub fn resolve_h(
    given: Option<f64>,
    weight: WeightKind,
    points: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    quiet: bool,
) -> Result<f64, String> {
    if let Some(h) = given {
        return checked_h(h);
    }
    let spacing = mean_spacing_with(points, index, SPACING_NEIGHBOURS);
    h_from_spacing(spacing, weight, points.len(), quiet)
}

/// A given h, checked.
pub fn checked_h(h: f64) -> Result<f64, String> {
    if !(h > 0.0 && h.is_finite()) {
        return Err(format!("--h must be positive and finite, not {h}"));
    }
    Ok(h)
}

/// The default h of `weight` from the mean spacing of `count` points (the mean distance
/// to their [`SPACING_NEIGHBOURS`] nearest), said on stderr unless `quiet`.
pub fn h_from_spacing(
    spacing: Option<f64>,
    weight: WeightKind,
    count: usize,
    quiet: bool,
) -> Result<f64, String> {
    let spacing = spacing.filter(|s| *s > 0.0).ok_or_else(|| {
        format!(
            "cannot choose h from {count} points: the mean spacing needs at least two distinct points (give --h)"
        )
    })?;
    let radius = DEFAULT_RADIUS_FACTOR * spacing;
    let h = radius / radius_per_h(weight);
    if !quiet {
        match weight {
            WeightKind::Cubic => eprintln!(
                "h = {h:.6} (default: support radius {DEFAULT_RADIUS_FACTOR} × mean spacing {spacing:.6})"
            ),
            _ => eprintln!(
                "h = {h:.6} (default: neglect radius {DEFAULT_RADIUS_FACTOR} × mean spacing {spacing:.6} = {radius:.6}, h = radius / {:.3})",
                neglect_factor()
            ),
        }
    }
    Ok(h)
}

/// The radius around a query beyond which no point changes its projection under the
/// weight and domain of `args` at scale `h` ([`pss_mls::surface::support_radius`]).
pub fn support_radius(args: &MlsArgs, h: f64) -> Result<f64, String> {
    fn of<W: Weight<f64>>(weight: W, domain: Domain) -> f64 {
        use pss_mls::surface::support_radius as radius;
        match domain {
            Domain::Thesis => radius(&weight, &ThesisSolver::default()),
            Domain::Fixed => radius(&weight, &FixedPlane),
            Domain::Pca => radius(&weight, &PcaPlane),
        }
    }
    let e = |e: MlsError| e.to_string();
    Ok(match args.weight {
        WeightKind::Gaussian => of(Gaussian::new(h).map_err(e)?, args.domain),
        WeightKind::Cubic => of(CompactCubic::new(h).map_err(e)?, args.domain),
        WeightKind::Interpolating => of(
            Interpolating::new(h, Epsilon::Constant(args.epsilon)).map_err(e)?,
            args.domain,
        ),
    })
}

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
/// weight, degree and frame of `args` and scale `h`, through the library's batch path
/// ([`MlsSurface::project_many`], monomorphised for each weight and domain), with a
/// progress bar; the curvature only where `with_curvature`. Each failure is the operator's
/// error, naming the query's index.
pub fn project_points<I: SpatialIndex<f64>>(
    data: &PointCloud<f64>,
    index: &I,
    args: &MlsArgs,
    h: f64,
    queries: &[Point3<f64>],
    with_curvature: bool,
    quiet: bool,
) -> Result<Vec<Result<Projected, MlsError>>, String> {
    let points = data.positions();
    let degree = Degree::new(args.degree.into()).map_err(|e| e.to_string())?;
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
                    Interpolating::from_confidence(h, c, args.epsilon)
                }
                _ => Interpolating::new(h, Epsilon::Constant(args.epsilon)),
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
