//! Down-sampling by least contribution (section 2.4.1).

use std::sync::atomic::{AtomicBool, Ordering};

use pss_core::spatial::KdTreeIndex;
use pss_core::{Point3, Real, Rgb, SpatialIndex};
use rayon::prelude::*;

use super::cover::{Cover, DEFAULT_COVER, target_spacing};
use super::live::{LiveIndex, NeighbourCache};
use super::queue::IndexedHeap;
use super::{DistanceOptions, Mls, ResampleError, check_finite, of_f64, to_f64};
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
    /// (see [`bounded_error`]).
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
    /// check discs (every one checked when last affected); [`bounded_error`] recomputes it
    /// from scratch.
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
/// within which [`super::distance`] samples (see [`bounded_error`]). Every sample within the
/// gather radius of the removed point is projected onto the reduced surface, and the
/// removal is undone if the first-order bound of the error over any disc it touches
/// exceeds ε, or a sample cannot be projected. No other projection changes, so when it
/// stops the bound holds over every disc; an independent sampling of d(S_P, S_R) then stays
/// below ε (the tests measure it with seeds of their own, on a torus and the bunny). The
/// checks cost some seven projections per input point near each tried removal, several
/// times the contributions' cost.
///
/// With a count and [`DownsampleOptions::cover`], a removal is also refused when it would
/// leave an input point farther than the covering radius from every kept point (the
/// guard of [`super::cover`]): least contribution alone thins flat regions most, and on
/// thin sheets (the bunny's ears) the holes it leaves let the reduced set's surface reach
/// across the sheet. The guard only refuses removals, so it never weakens the error bound.
///
/// The contribution and the check both use `mls.domain`: the thesis's solver
/// ([`crate::ThesisSolver::exact_projection`]) or a fast plane ([`crate::PcaPlane`],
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
    let n = points.len();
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
    if n < 2 {
        return Err(ResampleError::TooFewPoints {
            what: "down-sampling",
            found: n,
            needed: 2,
        });
    }
    let index = KdTreeIndex::new(points);
    let reference = mls.surface(points, &index)?;
    let work: Vec<Point3<S>> = if options.project_first {
        reference
            .project_points(points, None)?
            .into_iter()
            .zip(points)
            .map(|(r, p)| r.map_or(*p, |(y, _)| y))
            .collect()
    } else {
        points.to_vec()
    };
    let work_tree = options.project_first.then(|| KdTreeIndex::new(&work));
    let work_index = work_tree.as_ref().unwrap_or(&index);
    let gather = S::of_f64(mls.gather_radius::<S>());
    // Every contribution is a projection at a point of `work`: its neighbourhood is looked
    // up rather than searched.
    let cache = NeighbourCache::new(work_index, &work, gather);
    let live: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(true)).collect();
    let others_view = LiveIndex::new(work_index, &live, true).with_cache(&cache);
    let others = mls.surface(&work, &others_view)?;
    let contribution = |i: usize, scratch: &mut Scratch<S>| -> f64 {
        match others.project_with(&work[i], None, Some(i), scratch) {
            Ok(p) => (to_f64(&p.point) - to_f64(&work[i])).norm(),
            Err(_) => f64::INFINITY,
        }
    };

    let (positions, targets) = match options.error {
        Some(_) => check_discs(points, &reference, mls.weight.h().as_f64())?,
        None => (Vec::new(), Vec::new()),
    };
    let sample_tree = KdTreeIndex::new(&positions);
    // The samples each removal can change, and each sample's neighbours in the set.
    let near = NeighbourCache::new(&sample_tree, &work, gather);
    let hood = NeighbourCache::new(work_index, &positions, gather);
    let check_view = LiveIndex::new(work_index, &live, false).with_cache(&hood);
    let check_surface = mls.surface(&work, &check_view)?;
    // The error of check sample k on the current surface: P_R(x_k) − P_P(x_k), or `None`
    // where S_R is undefined at x_k.
    let sample_error = |k: usize, scratch: &mut Scratch<S>| -> Option<V3> {
        check_surface
            .project_with(&positions[k], None, Some(k), scratch)
            .ok()
            .map(|p| to_f64(&p.point) - to_f64(&targets[k]))
    };
    let mut pool: Vec<Scratch<S>> = (0..rayon::current_num_threads().max(1))
        .map(|_| Scratch::default())
        .collect();

    let mut contributions: Vec<f64> = (0..n)
        .into_par_iter()
        .map_init(Scratch::default, |s, i| contribution(i, s))
        .collect();
    let mut evaluations = n;
    let mut heap = IndexedHeap::new(n);
    for (i, &c) in contributions.iter().enumerate() {
        if c.is_finite() {
            heap.set(i, c);
        }
    }

    // Per-sample errors: zero for R = P (the same surface, the same bits), measured for a
    // projected set, whose surface differs from S_P before any removal.
    let mut errors: Vec<Option<V3>> = if options.project_first && options.error.is_some() {
        (0..positions.len())
            .into_par_iter()
            .map_init(Scratch::default, |s, k| sample_error(k, s))
            .collect()
    } else {
        vec![Some(V3::zeros()); positions.len()]
    };
    if let Some(eps) = options.error {
        let worst = (0..positions.len() / DISC)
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

    let mut cover: Option<Cover<S>> = options
        .cover
        .zip(options.count)
        .and_then(|(k, count)| target_spacing(&cache, n, count).map(|s| Cover::new(k * s, n)));
    let mut remaining = n;
    let mut refused = 0;
    let mut affected = Vec::new();
    let stop = loop {
        if options.count.is_some_and(|c| remaining <= c) {
            break StopReason::Count;
        }
        let Some((i, c)) = heap.pop() else {
            if let Some(freed) = cover.as_mut().and_then(Cover::relax) {
                for j in freed {
                    if contributions[j].is_finite() {
                        heap.set(j, contributions[j]);
                    }
                }
                continue;
            }
            break StopReason::Exhausted;
        };
        if options.error.is_some_and(|e| c > e) {
            heap.set(i, c);
            break StopReason::ErrorBound;
        }
        live[i].store(false, Ordering::Relaxed);
        if let Some(guard) = cover.as_mut()
            && !guard.allows(i, &live, &cache, gather, work_index, &work)
        {
            // Pinned: off the queue until the radius grows.
            live[i].store(true, Ordering::Relaxed);
            refused += 1;
            continue;
        }
        if let Some(eps) = options.error {
            // The centres first: a disc's bound is at least its centre's error, and most
            // refusals show there, at a seventh of the cost.
            let (centres, rims): (Vec<usize>, Vec<usize>) = near
                .row(i)
                .iter()
                .map(|nb| nb.index)
                .partition(|k| k % DISC == 0);
            let at_centres = evaluate(&centres, &mut pool, |&k, s| sample_error(k, s));
            let holds = at_centres
                .iter()
                .all(|e| e.is_some_and(|e| e.norm() <= eps))
                && {
                    let at_rims = evaluate(&rims, &mut pool, |&k, s| sample_error(k, s));
                    // Tentatively in place, then each disc touched is bounded.
                    let changed: Vec<usize> = centres.iter().chain(&rims).copied().collect();
                    let old: Vec<Option<V3>> = changed.iter().map(|&k| errors[k]).collect();
                    for (&k, e) in changed.iter().zip(at_centres.iter().chain(&at_rims)) {
                        errors[k] = *e;
                    }
                    let holds = changed.iter().all(|&k| {
                        let d = k / DISC;
                        disc_bound(&errors[d * DISC..(d + 1) * DISC]) <= eps
                    });
                    if !holds {
                        for (&k, e) in changed.iter().zip(old) {
                            errors[k] = e;
                        }
                    }
                    holds
                };
            if !holds {
                // Undo: the point stays, off the queue until a neighbour's removal
                // recomputes it.
                live[i].store(true, Ordering::Relaxed);
                refused += 1;
                continue;
            }
        }
        if let Some(guard) = cover.as_mut() {
            guard.commit(i);
        }
        remaining -= 1;
        contributions[i] = f64::NAN;
        affected.clear();
        affected.extend(
            cache
                .row(i)
                .iter()
                .map(|nb| nb.index)
                .filter(|&j| live[j].load(Ordering::Relaxed)),
        );
        let updated = evaluate(&affected, &mut pool, |&j, s| contribution(j, s));
        evaluations += affected.len();
        for (&j, c) in affected.iter().zip(updated) {
            contributions[j] = c;
            if c.is_finite() && !cover.as_ref().is_some_and(|g| g.pinned(j)) {
                heap.set(j, c);
            } else {
                heap.remove(j);
            }
        }
    };

    let kept: Vec<usize> = (0..n)
        .filter(|&i| live[i].load(Ordering::Relaxed))
        .collect();
    Ok(Downsampled {
        points: kept.iter().map(|&i| work[i]).collect(),
        contributions: kept.iter().map(|&i| contributions[i]).collect(),
        kept,
        stop,
        evaluations,
        refused,
        cover: cover.as_ref().map(Cover::radius),
        max_error: options
            .error
            .map(|_| errors.chunks(DISC).map(disc_bound).fold(0.0, f64::max)),
    })
}

/// Samples per check disc: the centre and [`RING`] points around it.
const DISC: usize = 1 + RING;

/// Points on the rim of a check disc, evenly spaced.
const RING: usize = 6;

/// The check discs of a down-sampling with an error bound, and their targets P_P(x).
///
/// The independent measure of d(S_P, S_R) ([`super::distance`]) samples S_P within
/// `jitter`·h (¼h by default) of each input point; so does the check. Around each input
/// point p the disc has its centre y = P_P(p) and [`RING`] points P_P(y + ρ t_j) with
/// ρ = ¼h and t_j unit tangents at angles 2πj/[`RING`] about the normal of S_P at y: the
/// samples are on S_P (projected), their targets are P_P(x) again (the fast domains are not
/// idempotent projections, and the independent measure takes the same second step). A disc
/// any of whose samples fails to project is left out. Positions come in groups of [`DISC`],
/// centre first.
#[allow(clippy::type_complexity)]
fn check_discs<S, I, W, D>(
    points: &[Point3<S>],
    reference: &MlsSurface<'_, S, I, W, D>,
    h: f64,
) -> Result<(Vec<Point3<S>>, Vec<Point3<S>>), ResampleError>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    let rho = DistanceOptions::default().jitter * h;
    let centres = reference.project_points(points, None)?;
    let mut rims = Vec::with_capacity(points.len() * DISC);
    for (y, n) in centres.iter().flatten() {
        let (y, n) = (to_f64(y), to_f64(&Point3::from(*n)).coords);
        // A tangent frame from the axis least aligned with n.
        let axis = if n.x.abs() <= n.y.abs() && n.x.abs() <= n.z.abs() {
            V3::x()
        } else if n.y.abs() <= n.z.abs() {
            V3::y()
        } else {
            V3::z()
        };
        let t1 = n.cross(&axis).normalize();
        let t2 = n.cross(&t1);
        rims.push(of_f64(&y));
        for j in 0..RING {
            let a = std::f64::consts::TAU * j as f64 / RING as f64;
            rims.push(of_f64(&(y + (t1 * a.cos() + t2 * a.sin()) * rho)));
        }
    }
    // Centres are projected already; the rim points once more, then every target.
    let on: Vec<Option<Point3<S>>> = reference
        .project_points(&rims, None)?
        .into_iter()
        .enumerate()
        .map(|(k, r)| {
            if k % DISC == 0 {
                Some(rims[k])
            } else {
                r.ok().map(|(x, _)| x)
            }
        })
        .collect();
    let samples: Vec<Point3<S>> = on
        .chunks(DISC)
        .filter(|d| d.iter().all(Option::is_some))
        .flatten()
        .flatten()
        .copied()
        .collect();
    let targets = reference.project_points(&samples, None)?;
    let mut positions = Vec::with_capacity(samples.len());
    let mut goals = Vec::with_capacity(samples.len());
    for (disc, goal) in samples.chunks(DISC).zip(targets.chunks(DISC)) {
        if goal.iter().all(Result::is_ok) {
            positions.extend_from_slice(disc);
            goals.extend(goal.iter().flatten().map(|(t, _)| *t));
        }
    }
    Ok((positions, goals))
}

/// The error that [`downsample`]'s bound holds, computed from scratch: the largest, over the
/// check discs of `points` (the input, on S_P), of the first-order bound of
/// ‖P_R(x) − P_P(x)‖ over the disc, where R is `reduced` (the kept positions, with their
/// own index) and both surfaces are built by `mls`. Infinite where S_R is undefined at a
/// sample.
///
/// A check disc is centred at the projection y = P_P(p) of an input point and has six rim
/// points P_P(y + ¼h·t_j) about it (unit tangents 60° apart); its bound is the largest error
/// at its samples plus ⅔ of the largest change from the centre to the rim, a Lipschitz
/// estimate of the error between samples (exact in its assumptions for an error linear over
/// the disc). Discs with a sample that does not project onto S_P are left out.
pub fn bounded_error<S, W, D>(
    points: &[Point3<S>],
    reduced: &[Point3<S>],
    mls: &Mls<W, D>,
) -> Result<f64, ResampleError>
where
    S: Real,
    W: Weight<S> + Clone,
    D: ReferenceDomain<S> + Clone,
{
    check_finite(points)?;
    check_finite(reduced)?;
    let index = KdTreeIndex::new(points);
    let reference = mls.surface(points, &index)?;
    let (positions, targets) = check_discs(points, &reference, mls.weight.h().as_f64())?;
    let reduced_index = KdTreeIndex::new(reduced);
    let surface = mls.surface(reduced, &reduced_index)?;
    let errors: Vec<Option<V3>> = surface
        .project_points(&positions, None)?
        .into_iter()
        .zip(&targets)
        .map(|(r, t)| r.ok().map(|(p, _)| to_f64(&p) - to_f64(t)))
        .collect();
    Ok(errors.chunks(DISC).map(disc_bound).fold(0.0, f64::max))
}

/// A first-order bound on ‖E‖ over a check disc, from E = P_R − P_P at its centre and
/// rim ([`check_discs`]): max_j ‖E_j‖ + ⅔·max_j ‖E_j − E_0‖, infinite where S_R is undefined
/// at a sample.
///
/// Every point of a disc of radius ρ lies within ρ/√3 of its centre or of one of the six
/// rim points (the covering radius of the pattern, reached at ρ/√3 from the centre midway
/// between two rim directions). If E is Lipschitz over the disc with constant L, ‖E‖ is at
/// most the sampled maximum plus L·ρ/√3; L is estimated by the differences from the centre
/// along the six directions, max_j ‖E_j − E_0‖/ρ, divided by cos 30° because the direction
/// of steepest change is within 30° of a sampled one (exact for a linear E). Together:
/// ρ/√3 · 1/(ρ cos 30°) = ⅔.
fn disc_bound(disc: &[Option<V3>]) -> f64 {
    let Some(Some(centre)) = disc.first() else {
        return f64::INFINITY;
    };
    let mut largest = centre.norm();
    let mut change: f64 = 0.0;
    for e in &disc[1..] {
        match e {
            Some(e) => {
                largest = largest.max(e.norm());
                change = change.max((e - centre).norm());
            }
            None => return f64::INFINITY,
        }
    }
    largest + change * (2.0 / 3.0)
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
