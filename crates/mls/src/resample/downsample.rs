//! Down-sampling by least contribution (section 2.4.1).

use std::sync::atomic::{AtomicBool, Ordering};

use pss_core::spatial::KdTreeIndex;
use pss_core::{Point3, Real, Rgb, SpatialIndex};
use rayon::prelude::*;

use super::cover::{Cover, DEFAULT_COVER, target_spacing};
use super::error_bound::{DISC, check_discs, disc_bound};
use super::live::{LiveIndex, NeighbourCache};
use super::queue::IndexedHeap;
use super::{Mls, ResampleError, check_finite, to_f64};
use crate::domain::ReferenceDomain;
use crate::surface::{MlsSurface, Scratch};
use crate::weight::Weight;

type V3 = nalgebra::Vector3<f64>;

/// When a down-sampling stops: at a point count, at an error bound, or both (whichever
/// comes first).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DownsampleOptions {
    /// Stop when this many points remain.
    pub count: Option<usize>,
    /// The bound ε on the error d(S_P, S_R), as an absolute distance: stop when every
    /// remaining point's contribution exceeds ε, and never remove a point whose removal
    /// would raise the first-order bound of ‖P_R(x) − P_P(x)‖ over a check disc above ε
    /// (see [`bounded_error`](super::bounded_error)).
    pub error: Option<f64>,
    /// Project the points onto S_P first, as the thesis does (Figure 2.7), so that the
    /// result holds projected points; otherwise the result is a subset of the input.
    pub project_first: bool,
    /// With a count: the covering radius of the kept set, in target spacings (the mean
    /// spacing of N points sampled like the input, s̄·√(n/N) with s̄ the input's mean
    /// nearest-neighbour distance): never remove a point whose removal would leave an
    /// input point farther than this from every kept point. Should the guard refuse every
    /// remaining removal before the count, the radius grows by steps of 10% until the count
    /// is reached ([`Downsampled::cover`] gives the final one). `None` (or without a count)
    /// removes by least contribution alone, as the thesis does. Default (with
    /// [`DownsampleOptions::count`]): [`DEFAULT_COVER`] = 1.
    pub cover: Option<f64>,
}

impl DownsampleOptions {
    /// Reduce to `count` points, keeping the input's positions.
    pub fn count(count: usize) -> Self {
        DownsampleOptions {
            count: Some(count),
            error: None,
            project_first: false,
            cover: Some(DEFAULT_COVER),
        }
    }

    /// Reduce while the error stays within `epsilon`, keeping the input's positions.
    pub fn error(epsilon: f64) -> Self {
        DownsampleOptions {
            count: None,
            error: Some(epsilon),
            project_first: false,
            cover: None,
        }
    }
}

/// Why a down-sampling stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The target count was reached.
    Count,
    /// Every remaining point's contribution exceeds the error bound.
    ErrorBound,
    /// No point can be removed: the surface of the others is undefined at each remaining
    /// point (too few neighbours within the weight's radius), or its removal was refused
    /// by the error bound.
    Exhausted,
}

/// The result of a down-sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct Downsampled<S: Real> {
    /// Indices of the kept input points, ascending.
    pub kept: Vec<usize>,
    /// Their positions: the input's, or their projections onto S_P with
    /// [`DownsampleOptions::project_first`].
    pub points: Vec<Point3<S>>,
    /// The contribution of each kept point to the final set: the distance from it to its
    /// projection onto the surface of the other kept points; infinite where that surface is
    /// undefined (the point cannot go).
    pub contributions: Vec<f64>,
    /// Why it stopped.
    pub stop: StopReason,
    /// Contributions computed (initial ones included); check projections are not counted.
    pub evaluations: usize,
    /// Removals refused because they would break the error bound or the coverage (at each
    /// covering radius tried).
    pub refused: usize,
    /// With a coverage guard, the covering radius it held (absolute): every input point is
    /// within this distance of a kept point.
    pub cover: Option<f64>,
    /// With an error bound: the largest first-order bound of ‖P_R(x) − P_P(x)‖ over the
    /// check discs (every one checked when last affected);
    /// [`bounded_error`](super::bounded_error) recomputes it from scratch.
    pub max_error: Option<f64>,
}

/// Reduces `points` by repeatedly removing the point of least contribution (section 2.4.1),
/// on the MLS surface that `mls` defines, until `options` says stop.
///
/// The contribution of p_i is its distance to its projection onto S_{R−{p_i}}, the surface
/// of the other points of the current set R, with the same weight (so the same h) as S_P
/// (section 2.3). Contributions sit in an [`super::IndexedHeap`]; after each removal only
/// the points within the gather radius of the removed one ([`Mls::gather_radius`]: the
/// weight's neglect radius plus the domain's reach) are recomputed, since no other
/// projection sees the removed point. Neighbour lists are found once
/// ([`super::NeighbourCache`]) and filtered by the live set; recomputations run in
/// parallel and are applied in id order, so the result is the same at any thread count.
///
/// With an error bound ε, each removal is checked before it is made, over check discs on
/// S_P: around each input point, its projection and six points ¼h away on S_P, the region
/// within which [`distance`](fn@super::distance) samples (see
/// [`bounded_error`](super::bounded_error)). Every sample within the gather radius of the
/// removed point is projected onto the reduced surface, and the removal is undone if the
/// first-order bound of the error over any disc it touches exceeds ε, or a sample cannot be
/// projected. No other projection changes, so when it stops the bound holds over every
/// disc; an independent sampling of d(S_P, S_R) then stays below ε (the tests measure it
/// with seeds of their own, on a torus and the bunny). The checks cost some seven
/// projections per input point near each tried removal, several times the contributions'
/// cost.
///
/// With a count and [`DownsampleOptions::cover`], a removal is also refused when it would
/// leave an input point farther than the covering radius from every kept point (the
/// guard of [`super::cover`]): least contribution alone thins flat regions most, and on
/// thin sheets (the bunny's ears) the holes it leaves let the reduced set's surface reach
/// across the sheet. The guard only refuses removals, so it never weakens the error bound.
///
/// The contribution and the check both use `mls.domain`: the thesis's solver
/// ([`crate::ThesisSolver::default`]) or a fast plane ([`crate::PcaPlane`],
/// [`crate::FixedPlane`]) for large sets.
pub fn downsample<S, W, D>(
    points: &[Point3<S>],
    mls: &Mls<W, D>,
    options: &DownsampleOptions,
) -> Result<Downsampled<S>, ResampleError>
where
    S: Real,
    W: Weight<S> + Clone,
    D: ReferenceDomain<S> + Clone,
{
    // On a worker thread of the pool, the sequential loop takes its share of each parallel
    // step instead of waiting for the workers, and no step hands work across the pool's
    // boundary.
    rayon::scope(|_| run(points, mls, options))
}

/// The down-sampling: checks, the surfaces and caches it works with ([`Context`]), the
/// initial contributions and errors ([`State::start`]), the removal loop
/// ([`State::remove_until_stop`]) and the result.
fn run<S, W, D>(
    points: &[Point3<S>],
    mls: &Mls<W, D>,
    options: &DownsampleOptions,
) -> Result<Downsampled<S>, ResampleError>
where
    S: Real,
    W: Weight<S> + Clone,
    D: ReferenceDomain<S> + Clone,
{
    check_options(points, options)?;
    let index = KdTreeIndex::new(points);
    let reference = mls.surface(points, &index)?;
    let work = working_points(points, &reference, options.project_first)?;
    let work_tree = options.project_first.then(|| KdTreeIndex::new(&work));
    let work_index = work_tree.as_ref().unwrap_or(&index);
    let gather = S::of_f64(mls.gather_radius::<S>());
    // Every contribution is a projection at a point of `work`: its neighbourhood is looked
    // up rather than searched.
    let cache = NeighbourCache::new(work_index, &work, gather);
    let live: Vec<AtomicBool> = (0..points.len()).map(|_| AtomicBool::new(true)).collect();
    let others_view = LiveIndex::new(work_index, &live, true).with_cache(&cache);
    let others = mls.surface(&work, &others_view)?;
    let (positions, targets) = match options.error {
        Some(_) => check_discs(points, &reference, mls.weight.h().as_f64())?,
        None => (Vec::new(), Vec::new()),
    };
    let sample_tree = KdTreeIndex::new(&positions);
    // The samples each removal can change, and each sample's neighbours in the set.
    let near = NeighbourCache::new(&sample_tree, &work, gather);
    let hood = NeighbourCache::new(work_index, &positions, gather);
    let check_view = LiveIndex::new(work_index, &live, false).with_cache(&hood);
    let check = mls.surface(&work, &check_view)?;
    let ctx = Context {
        work: &work,
        work_index,
        cache: &cache,
        live: &live,
        gather,
        others,
        positions: &positions,
        targets: &targets,
        near: &near,
        check,
    };
    let mut state = State::start(&ctx, options)?;
    let stop = state.remove_until_stop(&ctx, options);
    Ok(state.report(&ctx, options, stop))
}

/// Refuses options with neither a count nor an error bound, a count of 0, a covering radius
/// or an error bound that is not positive and finite, a non-finite point and fewer than 2
/// points.
fn check_options<S: Real>(
    points: &[Point3<S>],
    options: &DownsampleOptions,
) -> Result<(), ResampleError> {
    check_finite(points)?;
    if options.count.is_none() && options.error.is_none() {
        return Err(ResampleError::InvalidParameter {
            name: "target",
            value: "none".into(),
            reason: "give a point count, an error bound, or both",
        });
    }
    if let Some(count) = options.count
        && count == 0
    {
        return Err(ResampleError::InvalidParameter {
            name: "count",
            value: "0".into(),
            reason: "must be at least 1",
        });
    }
    if let Some(k) = options.cover
        && !(k.is_finite() && k > 0.0)
    {
        return Err(ResampleError::InvalidParameter {
            name: "cover",
            value: k.to_string(),
            reason: "must be positive and finite (or absent: no coverage guard)",
        });
    }
    if let Some(e) = options.error
        && !(e.is_finite() && e > 0.0)
    {
        return Err(ResampleError::InvalidParameter {
            name: "error bound",
            value: e.to_string(),
            reason: "must be positive and finite",
        });
    }
    if points.len() < 2 {
        return Err(ResampleError::TooFewPoints {
            what: "down-sampling",
            found: points.len(),
            needed: 2,
        });
    }
    Ok(())
}

/// The points the down-sampling removes from: `points`, or with `project_first` their
/// projections onto `reference` (a point whose projection fails keeps its position).
fn working_points<S, I, W, D>(
    points: &[Point3<S>],
    reference: &MlsSurface<'_, S, I, W, D>,
    project_first: bool,
) -> Result<Vec<Point3<S>>, ResampleError>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    if !project_first {
        return Ok(points.to_vec());
    }
    Ok(reference
        .project_points(points, None)?
        .into_iter()
        .zip(points)
        .map(|(r, p)| r.map_or(*p, |(y, _)| y))
        .collect())
}

/// The view of the current set R through `KdTreeIndex` and the live flags.
type LiveView<'a, S> = LiveIndex<'a, S, KdTreeIndex<S>>;

/// What stays fixed through one down-sampling: the working points, their index and
/// neighbour lists, the live flags that removals clear (the set R), the surface of R that
/// contributions project onto and, with an error bound, the check samples and the surface of
/// R that they project onto.
struct Context<'a, S: Real, W: Weight<S>, D: ReferenceDomain<S>> {
    /// The points removed from: the input, or its projection onto S_P.
    work: &'a [Point3<S>],
    work_index: &'a KdTreeIndex<S>,
    /// Each working point's neighbours within `gather`, in `work_index`.
    cache: &'a NeighbourCache<'a, S>,
    /// Whether each working point is in R.
    live: &'a [AtomicBool],
    /// The gather radius of the surface ([`Mls::gather_radius`]).
    gather: S,
    /// S_R, leaving out the point projected: the surface of a contribution.
    others: MlsSurface<'a, S, LiveView<'a, S>, W, D>,
    /// The check samples, in discs of [`DISC`] (none without an error bound).
    positions: &'a [Point3<S>],
    /// Each sample's target P_P(x).
    targets: &'a [Point3<S>],
    /// Each working point's samples within `gather`.
    near: &'a NeighbourCache<'a, S>,
    /// S_R, for the check samples.
    check: MlsSurface<'a, S, LiveView<'a, S>, W, D>,
}

impl<S: Real, W: Weight<S>, D: ReferenceDomain<S>> Context<'_, S, W, D> {
    /// The contribution of point `i`: its distance to its projection onto the surface of the
    /// other points of R; infinite where that surface is undefined.
    fn contribution(&self, i: usize, scratch: &mut Scratch<S>) -> f64 {
        match self
            .others
            .project_with(&self.work[i], None, Some(i), scratch)
        {
            Ok(p) => (to_f64(&p.point) - to_f64(&self.work[i])).norm(),
            Err(_) => f64::INFINITY,
        }
    }

    /// The error of check sample k on the current surface: P_R(x_k) − P_P(x_k), or `None`
    /// where S_R is undefined at x_k.
    fn sample_error(&self, k: usize, scratch: &mut Scratch<S>) -> Option<V3> {
        self.check
            .project_with(&self.positions[k], None, Some(k), scratch)
            .ok()
            .map(|p| to_f64(&p.point) - to_f64(&self.targets[k]))
    }

    /// Whether point `i` is in R.
    fn is_live(&self, i: usize) -> bool {
        self.live[i].load(Ordering::Relaxed)
    }
}

/// What changes through one down-sampling: the contributions and their queue, the check
/// samples' errors, the coverage guard and the counts of the report.
struct State<S: Real> {
    /// Each point's contribution to R (NaN once removed).
    contributions: Vec<f64>,
    /// The points that may go, by contribution.
    heap: IndexedHeap,
    /// The error of each check sample on the current surface.
    errors: Vec<Option<V3>>,
    cover: Option<Cover<S>>,
    /// Points in R.
    remaining: usize,
    refused: usize,
    evaluations: usize,
    /// The points whose contribution a removal changes (a buffer).
    affected: Vec<usize>,
    /// Per-task buffers of the parallel steps, kept from one removal to the next.
    pool: Vec<Scratch<S>>,
}

impl<S: Real> State<S> {
    /// The state before the first removal: every contribution, the queue of the finite ones,
    /// the initial errors ([`initial_errors`]) and the coverage guard (with a count and a
    /// covering radius).
    fn start<W, D>(
        ctx: &Context<'_, S, W, D>,
        options: &DownsampleOptions,
    ) -> Result<Self, ResampleError>
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let n = ctx.work.len();
        let pool: Vec<Scratch<S>> = (0..rayon::current_num_threads().max(1))
            .map(|_| Scratch::default())
            .collect();
        let contributions: Vec<f64> = (0..n)
            .into_par_iter()
            .map_init(Scratch::default, |s, i| ctx.contribution(i, s))
            .collect();
        let mut heap = IndexedHeap::new(n);
        for (i, &c) in contributions.iter().enumerate() {
            if c.is_finite() {
                heap.set(i, c);
            }
        }
        let errors = initial_errors(ctx, options)?;
        let cover = options.cover.zip(options.count).and_then(|(k, count)| {
            target_spacing(ctx.cache, n, count).map(|s| Cover::new(k * s, n))
        });
        Ok(State {
            contributions,
            heap,
            errors,
            cover,
            remaining: n,
            refused: 0,
            evaluations: n,
            affected: Vec::new(),
            pool,
        })
    }

    /// Removes the point of least contribution, one at a time, until the stop rule: the
    /// count reached, the least contribution above the error bound, or no point left that
    /// may go (after the coverage guard, if any, has relaxed as far as it can). A removal
    /// the guard or the error bound refuses is undone ([`State::try_remove`]).
    fn remove_until_stop<W, D>(
        &mut self,
        ctx: &Context<'_, S, W, D>,
        options: &DownsampleOptions,
    ) -> StopReason
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        loop {
            if options.count.is_some_and(|c| self.remaining <= c) {
                return StopReason::Count;
            }
            let Some((i, c)) = self.heap.pop() else {
                if self.relax_cover() {
                    continue;
                }
                return StopReason::Exhausted;
            };
            if options.error.is_some_and(|e| c > e) {
                self.heap.set(i, c);
                return StopReason::ErrorBound;
            }
            if self.try_remove(ctx, options.error, i) {
                self.remove(ctx, i);
            }
        }
    }

    /// Grows the coverage guard's radius and queues again the points it had pinned; false
    /// (and no change) without a guard or with none pinned.
    fn relax_cover(&mut self) -> bool {
        let Some(freed) = self.cover.as_mut().and_then(Cover::relax) else {
            return false;
        };
        for j in freed {
            if self.contributions[j].is_finite() {
                self.heap.set(j, self.contributions[j]);
            }
        }
        true
    }

    /// Takes point `i` out of R tentatively and asks the coverage guard, then the error
    /// bound `error` ([`State::error_holds`]); puts it back, counting a refusal, where either
    /// refuses. True where the removal stands.
    fn try_remove<W, D>(&mut self, ctx: &Context<'_, S, W, D>, error: Option<f64>, i: usize) -> bool
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        ctx.live[i].store(false, Ordering::Relaxed);
        if let Some(guard) = self.cover.as_mut()
            && !guard.allows(i, ctx.live, ctx.cache, ctx.gather, ctx.work_index, ctx.work)
        {
            // Pinned: off the queue until the radius grows.
            ctx.live[i].store(true, Ordering::Relaxed);
            self.refused += 1;
            return false;
        }
        if let Some(eps) = error
            && !self.error_holds(ctx, i, eps)
        {
            // Undo: the point stays, off the queue until a neighbour's removal recomputes
            // it.
            ctx.live[i].store(true, Ordering::Relaxed);
            self.refused += 1;
            return false;
        }
        true
    }

    /// Whether, with point `i` out of R, every check disc it touches stays within `eps`; if
    /// so the errors of its samples are updated. The centres first: a disc's bound is at
    /// least its centre's error, and most refusals show there, at a seventh of the cost.
    fn error_holds<W, D>(&mut self, ctx: &Context<'_, S, W, D>, i: usize, eps: f64) -> bool
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let (centres, rims): (Vec<usize>, Vec<usize>) = ctx
            .near
            .row(i)
            .iter()
            .map(|nb| nb.index)
            .partition(|k| k % DISC == 0);
        let at_centres = evaluate(&centres, &mut self.pool, |&k, s| ctx.sample_error(k, s));
        if !at_centres
            .iter()
            .all(|e| e.is_some_and(|e| e.norm() <= eps))
        {
            return false;
        }
        let at_rims = evaluate(&rims, &mut self.pool, |&k, s| ctx.sample_error(k, s));
        let changed: Vec<usize> = centres.iter().chain(&rims).copied().collect();
        let new: Vec<Option<V3>> = at_centres.into_iter().chain(at_rims).collect();
        self.discs_hold(&changed, &new, eps)
    }

    /// Puts the errors `new` of samples `changed` in place tentatively, then bounds each disc
    /// touched: keeps them and returns true where every bound is within `eps`, else restores
    /// the old errors.
    fn discs_hold(&mut self, changed: &[usize], new: &[Option<V3>], eps: f64) -> bool {
        let old: Vec<Option<V3>> = changed.iter().map(|&k| self.errors[k]).collect();
        for (&k, e) in changed.iter().zip(new) {
            self.errors[k] = *e;
        }
        let holds = changed.iter().all(|&k| {
            let d = k / DISC;
            disc_bound(&self.errors[d * DISC..(d + 1) * DISC]) <= eps
        });
        if !holds {
            for (&k, e) in changed.iter().zip(old) {
                self.errors[k] = e;
            }
        }
        holds
    }

    /// Makes the removal of point `i` final: the guard records it, and the contributions of
    /// the live points within the gather radius are recomputed (in parallel, applied in id
    /// order) and queued again, or taken off the queue where infinite or pinned.
    fn remove<W, D>(&mut self, ctx: &Context<'_, S, W, D>, i: usize)
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        if let Some(guard) = self.cover.as_mut() {
            guard.commit(i);
        }
        self.remaining -= 1;
        self.contributions[i] = f64::NAN;
        self.affected.clear();
        self.affected.extend(
            ctx.cache
                .row(i)
                .iter()
                .map(|nb| nb.index)
                .filter(|&j| ctx.is_live(j)),
        );
        let updated = evaluate(&self.affected, &mut self.pool, |&j, s| {
            ctx.contribution(j, s)
        });
        self.evaluations += self.affected.len();
        for (&j, c) in self.affected.iter().zip(updated) {
            self.contributions[j] = c;
            if c.is_finite() && !self.cover.as_ref().is_some_and(|g| g.pinned(j)) {
                self.heap.set(j, c);
            } else {
                self.heap.remove(j);
            }
        }
    }

    /// The result: the points left in R, in id order, with their contributions, and the
    /// counts.
    fn report<W, D>(
        self,
        ctx: &Context<'_, S, W, D>,
        options: &DownsampleOptions,
        stop: StopReason,
    ) -> Downsampled<S>
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let kept: Vec<usize> = (0..ctx.work.len()).filter(|&i| ctx.is_live(i)).collect();
        Downsampled {
            points: kept.iter().map(|&i| ctx.work[i]).collect(),
            contributions: kept.iter().map(|&i| self.contributions[i]).collect(),
            kept,
            stop,
            evaluations: self.evaluations,
            refused: self.refused,
            cover: self.cover.as_ref().map(Cover::radius),
            max_error: options
                .error
                .map(|_| self.errors.chunks(DISC).map(disc_bound).fold(0.0, f64::max)),
        }
    }
}

/// The error of each check sample before any removal: zero for R = P (the same surface, the
/// same bits), measured for a projected set, whose surface differs from S_P before any
/// removal. With an error bound, fails where the projected set itself breaks it.
fn initial_errors<S, W, D>(
    ctx: &Context<'_, S, W, D>,
    options: &DownsampleOptions,
) -> Result<Vec<Option<V3>>, ResampleError>
where
    S: Real,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    let samples = ctx.positions.len();
    let errors: Vec<Option<V3>> = if options.project_first && options.error.is_some() {
        (0..samples)
            .into_par_iter()
            .map_init(Scratch::default, |s, k| ctx.sample_error(k, s))
            .collect()
    } else {
        vec![Some(V3::zeros()); samples]
    };
    if let Some(eps) = options.error {
        let worst = (0..samples / DISC)
            .map(|d| disc_bound(&errors[d * DISC..(d + 1) * DISC]))
            .fold(0.0, f64::max);
        if worst > eps {
            return Err(ResampleError::InvalidParameter {
                name: "error bound",
                value: eps.to_string(),
                reason: "is below the error of the projected set itself (use a larger bound, or keep the input's positions)",
            });
        }
    }
    Ok(errors)
}

/// `f` of every item, in parallel over one chunk per scratch of `pool`, whose buffers are
/// kept from one call to the next (a down-sampling makes tens of thousands of calls of a
/// few dozen items each, and fresh buffers per call would be regrown every time). Each
/// value depends on its item only, so the result is the same for any pool size.
fn evaluate<T: Sync, R: Send + Default + Clone, S: Real>(
    items: &[T],
    pool: &mut [Scratch<S>],
    f: impl Fn(&T, &mut Scratch<S>) -> R + Sync,
) -> Vec<R> {
    let mut out = vec![R::default(); items.len()];
    if items.len() < 2 || pool.len() < 2 {
        let s = &mut pool[0];
        for (o, t) in out.iter_mut().zip(items) {
            *o = f(t, s);
        }
    } else {
        let chunk = items.len().div_ceil(pool.len());
        out.par_chunks_mut(chunk)
            .zip(items.par_chunks(chunk))
            .zip(pool.par_iter_mut())
            .for_each(|((o, t), s)| {
                for (o, t) in o.iter_mut().zip(t) {
                    *o = f(t, s);
                }
            });
    }
    out
}

/// Colours for points by contribution, as in the thesis's Figure 2.6: blue points add
/// little to the shape, red points much.
///
/// Each contribution c is scaled to t = c / `scale`, clamped to [0, 1] (an infinite one is
/// 1, a NaN 0), and mapped through the piecewise-linear ramp blue (0, 0, 255) → cyan
/// (0, 255, 255) → green (0, 255, 0) → yellow (255, 255, 0) → red (255, 0, 0) at t = 0,
/// ¼, ½, ¾, 1. A `scale` that is not positive and finite is replaced by the largest finite
/// contribution (or 1).
pub fn contribution_colors(contributions: &[f64], scale: f64) -> Vec<Rgb> {
    let scale = if scale.is_finite() && scale > 0.0 {
        scale
    } else {
        let top = contributions
            .iter()
            .copied()
            .filter(|c| c.is_finite())
            .fold(0.0, f64::max);
        if top > 0.0 { top } else { 1.0 }
    };
    const STOPS: [[f64; 3]; 5] = [
        [0.0, 0.0, 255.0],
        [0.0, 255.0, 255.0],
        [0.0, 255.0, 0.0],
        [255.0, 255.0, 0.0],
        [255.0, 0.0, 0.0],
    ];
    contributions
        .iter()
        .map(|&c| {
            let t = if c.is_nan() {
                0.0
            } else {
                (c / scale).clamp(0.0, 1.0)
            };
            let x = t * 4.0;
            let k = (x.floor() as usize).min(3);
            let f = x - k as f64;
            let (a, b) = (STOPS[k], STOPS[k + 1]);
            [0, 1, 2].map(|j| (a[j] + (b[j] - a[j]) * f).round() as u8)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_ramp_ends_and_middle() {
        let c = contribution_colors(&[0.0, 0.5, 1.0, 7.0, f64::INFINITY, f64::NAN], 1.0);
        assert_eq!(c[0], [0, 0, 255]);
        assert_eq!(c[1], [0, 255, 0]);
        assert_eq!(c[2], [255, 0, 0]);
        assert_eq!(c[3], [255, 0, 0]);
        assert_eq!(c[4], [255, 0, 0]);
        assert_eq!(c[5], [0, 0, 255]);
        // Scale from the data.
        assert_eq!(contribution_colors(&[1.0, 2.0], 0.0)[1], [255, 0, 0]);
    }
}
