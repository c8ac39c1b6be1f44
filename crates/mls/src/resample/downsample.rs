//! Down-sampling by least contribution (section 2.4.1).

use std::sync::atomic::{AtomicBool, Ordering};

use pss_core::spatial::KdTreeIndex;
use pss_core::{Point3, Real, Rgb, SpatialIndex};
use rayon::prelude::*;

use super::live::{LiveIndex, NeighbourCache};
use super::queue::IndexedHeap;
use super::{Mls, ResampleError, check_finite, to_f64};
use crate::domain::ReferenceDomain;
use crate::surface::Scratch;
use crate::weight::Weight;

/// When a down-sampling stops: at a point count, at an error bound, or both (whichever
/// comes first).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DownsampleOptions {
    /// Stop when this many points remain.
    pub count: Option<usize>,
    /// The bound ε on the error, as an absolute distance: stop when every remaining point's
    /// contribution exceeds ε, and never remove a point whose removal would move the
    /// projection of an input point onto the reduced surface farther than ε from its
    /// projection onto the input's surface S_P.
    pub error: Option<f64>,
    /// Project the points onto S_P first, as the thesis does (Figure 2.7), so that the
    /// result holds projected points; otherwise the result is a subset of the input.
    pub project_first: bool,
}

impl DownsampleOptions {
    /// Reduce to `count` points, keeping the input's positions.
    pub fn count(count: usize) -> Self {
        DownsampleOptions {
            count: Some(count),
            error: None,
            project_first: false,
        }
    }

    /// Reduce while the error stays within `epsilon`, keeping the input's positions.
    pub fn error(epsilon: f64) -> Self {
        DownsampleOptions {
            count: None,
            error: Some(epsilon),
            project_first: false,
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
    /// Contributions computed (initial ones included).
    pub evaluations: usize,
    /// Removals refused because they would break the error bound.
    pub refused: usize,
    /// With an error bound: the largest distance, over the input points, between their
    /// projections onto S_P and onto the reduced surface (every one checked when last
    /// affected).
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
/// projection sees the removed point. Recomputations run in parallel and are applied in id
/// order, so the result is the same at any thread count.
///
/// With an error bound ε, each removal is checked before it is made: every input point p_k
/// within the gather radius of the removed point is projected onto the reduced surface, and
/// the removal is undone if any lands farther than ε from its projection onto S_P (or
/// cannot be projected). No other projection changes, so when it stops every input point
/// projects within ε, which is the bound for the sampled distance d(S_P, S_R) at the input
/// points (see [`super::distance`] for an independent check).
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

    let checks = match options.error {
        Some(_) => Some(Checks::new(points, &reference, &work, work_index, gather)?),
        None => None,
    };
    let check_view = checks
        .as_ref()
        .map(|c| LiveIndex::new(work_index, &live, false).with_cache(&c.hood));
    let check_surface = match &check_view {
        Some(v) => Some(mls.surface(&work, v)?),
        None => None,
    };
    // The error of check sample k on the current surface: ‖P_R(x_k) − P_P(x_k)‖.
    let sample_error = |k: usize, scratch: &mut Scratch<S>| -> f64 {
        let (Some(c), Some(surface)) = (&checks, &check_surface) else {
            return 0.0;
        };
        match surface.project_with(&c.positions[k], None, Some(k), scratch) {
            Ok(p) => (to_f64(&p.point) - to_f64(&c.targets[k])).norm(),
            Err(_) => f64::INFINITY,
        }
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
    let mut errors: Option<Vec<f64>> = None;
    if let (Some(eps), Some(c)) = (options.error, &checks) {
        let initial: Vec<f64> = if options.project_first {
            (0..c.positions.len())
                .into_par_iter()
                .map_init(Scratch::default, |s, k| sample_error(k, s))
                .collect()
        } else {
            vec![0.0; c.positions.len()]
        };
        let worst = initial.iter().copied().fold(0.0, f64::max);
        if !(worst <= eps) {
            return Err(ResampleError::InvalidParameter {
                name: "error bound",
                value: eps.to_string(),
                reason: "is below the error of the projected set itself (use a larger bound, or keep the input's positions)",
            });
        }
        errors = Some(initial);
    }

    let mut remaining = n;
    let mut refused = 0;
    let mut affected = Vec::new();
    let stop = loop {
        if options.count.is_some_and(|c| remaining <= c) {
            break StopReason::Count;
        }
        let Some((i, c)) = heap.pop() else {
            break StopReason::Exhausted;
        };
        if options.error.is_some_and(|e| c > e) {
            heap.set(i, c);
            break StopReason::ErrorBound;
        }
        live[i].store(false, Ordering::Relaxed);
        if let (Some(eps), Some(ch), Some(errors)) = (options.error, &checks, errors.as_mut()) {
            let near = ch.near.row(i);
            let checked = evaluate(near, &mut pool, |nb, s| sample_error(nb.index, s));
            if !checked.iter().all(|e| *e <= eps) {
                // Undo: the point stays, off the queue until a neighbour's removal
                // recomputes it.
                live[i].store(true, Ordering::Relaxed);
                refused += 1;
                continue;
            }
            for (nb, e) in near.iter().zip(checked) {
                errors[nb.index] = e;
            }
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
            if c.is_finite() {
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
        max_error: errors.map(|e| e.iter().copied().fold(0.0, f64::max)),
    })
}

/// The samples at which a down-sampling checks its error bound, with their neighbourhoods.
struct Checks<S: Real> {
    /// Sample positions x_k.
    positions: Vec<Point3<S>>,
    /// P_P(x_k).
    targets: Vec<Point3<S>>,
    /// For each point of the set, the samples within the gather radius: the checks its
    /// removal can change.
    near: NeighbourCache<S>,
    /// For each sample, the points of the set within the gather radius.
    hood: NeighbourCache<S>,
}

impl<S: Real> Checks<S> {
    fn new<I, J, W, D>(
        points: &[Point3<S>],
        reference: &crate::MlsSurface<'_, S, J, W, D>,
        work: &[Point3<S>],
        work_index: &I,
        gather: S,
    ) -> Result<Self, ResampleError>
    where
        I: SpatialIndex<S> + ?Sized,
        J: SpatialIndex<S> + ?Sized,
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let candidates: Vec<Point3<S>> = points.to_vec();
        let mut positions = Vec::with_capacity(candidates.len());
        let mut targets = Vec::with_capacity(candidates.len());
        for (x, r) in candidates
            .iter()
            .zip(reference.project_points(&candidates, None)?)
        {
            if let Ok((y, _)) = r {
                positions.push(*x);
                targets.push(y);
            }
        }
        let sample_tree = KdTreeIndex::new(&positions);
        let near = NeighbourCache::new(&sample_tree, work, gather);
        let hood = NeighbourCache::new(work_index, &positions, gather);
        Ok(Checks {
            positions,
            targets,
            near,
            hood,
        })
    }
}

/// `f` of every item, in parallel over one chunk per scratch of `pool`, whose buffers are
/// kept from one call to the next (a down-sampling makes some 26,000 calls of about 35
/// items each, and fresh buffers per call would be regrown every time). Each value depends
/// on its item only, so the result is the same for any pool size.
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
