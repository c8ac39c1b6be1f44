//! Up-sampling at the largest empty circles of local Voronoi diagrams (section 2.4.2).

use pss_core::spatial::{DynamicIndex, KdTreeIndex};
use pss_core::{BoundingBox, Point3, Real, SpatialIndex, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::circle::{EmptyCircle, Planar, RefineLimits};
use super::live::FocusedQueries;
use super::{Mls, ResampleError, check_finite, of_f64, to_f64};
use crate::basis::Polynomial;
use crate::domain::ReferenceDomain;
use crate::frame::Frame;
use crate::surface::{MlsSurface, Projection, Scratch};
use crate::weight::Weight;

/// Default number of neighbours in each local Delaunay triangulation.
pub const DEFAULT_UPSAMPLE_NEIGHBOURS: usize = 24;

/// The most neighbours a local triangulation may take. The empty circles need only the
/// ring about a point (about 6 neighbours, 24 by default for margin); each triangulation
/// costs O(k log k) and is built for every point of every round, so a k near the point
/// count turns seconds into many minutes while adding nothing to the circles found.
pub const MAX_UPSAMPLE_NEIGHBOURS: usize = 256;
// The refusal's message names the bound.
const _: () = assert!(MAX_UPSAMPLE_NEIGHBOURS == 256);

/// The parameters of an up-sampling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpsampleOptions {
    /// The bound: stop when no empty circle has a radius above this (the thesis's
    /// "user-specified threshold"). The nearest-neighbour spacing then ends between about
    /// this and √3 times it.
    pub max_radius: f64,
    /// The seed of the generator that picks the points (ChaCha8).
    pub seed: u64,
    /// Neighbours in each local triangulation, the point itself included
    /// ([`DEFAULT_UPSAMPLE_NEIGHBOURS`]): 4 to [`MAX_UPSAMPLE_NEIGHBOURS`]. A count above
    /// the number of points takes them all.
    pub neighbours: usize,
    /// Most points to insert; `None` for no limit.
    pub max_inserted: Option<usize>,
    /// Each inserted point is projected again until the projection moves it by at most
    /// this, in units of h ([`DEFAULT_SETTLE_TOLERANCE`]), so that it lies on the surface
    /// as the operator defines it even for a domain that is not an exact projection.
    pub tolerance: f64,
}

/// Default [`UpsampleOptions::tolerance`]: 10⁻⁵·h.
///
/// An inserted point is one whose own projection was computed and moved it by at most
/// this, so projecting it again moves it by at most 10⁻⁵·h, up to the rounding by which a
/// batch projection differs from a single one: under the 10⁻⁶ of the diagonal that the
/// tests ask for wherever h is under a tenth of the diagonal. A smaller tolerance costs
/// more projections and moves nothing that matters.
pub const DEFAULT_SETTLE_TOLERANCE: f64 = 1e-5;

/// Picks handled together: their circles, refinements and projections are computed in
/// parallel against the set as it was before the batch, then applied in order. A constant,
/// so that results depend on the seed only, not on the thread count.
const BATCH: usize = 64;

/// Where two plain moves of a settling point in a row, from its second projection on, lie
/// along nearly one line (|cosine| above [`MIN_ALIGNMENT`]) and the second is ρ times the
/// first with |ρ| between this and [`MAX_EXTRAPOLATED_RATIO`] (ρ < 0 where the iterates
/// overshoot and alternate about the fixed point), the next projection starts from the fixed
/// point that a linear convergence at that ρ predicts (Aitken's extrapolation) rather than
/// from the last point (see [`settle`]). Below this |ρ| plain steps converge fast enough.
const MIN_EXTRAPOLATED_RATIO: f64 = 0.03;

/// See [`MIN_EXTRAPOLATED_RATIO`].
const MAX_EXTRAPOLATED_RATIO: f64 = 0.95;

/// See [`MIN_EXTRAPOLATED_RATIO`].
const MIN_ALIGNMENT: f64 = 0.99;

/// Most projections of one inserted point while it settles (see [`settle`]).
const MAX_SETTLE_STEPS: usize = 12;

/// The focus of a refinement's settling projections (see [`Set::settle_centres`]) reaches
/// this fraction of the gather radius beyond the farthest start: the iterates typically move
/// far less than that from their starts, and a query beyond the focus is answered by the
/// index, only slower.
const FOCUS_SLACK: f64 = 0.05;

/// An inserted point must lie at least this fraction of the bound from every point already
/// in the set. Together with the bounding box this caps the insertions (see [`upsample`]),
/// and it refuses a projection that lands back on an existing point.
const MIN_SEPARATION: f64 = 0.5;

impl UpsampleOptions {
    /// Up-sampling to empty circles of radius at most `max_radius`, seed 0, the default
    /// neighbourhood, no limit.
    pub fn new(max_radius: f64) -> Self {
        UpsampleOptions {
            max_radius,
            seed: 0,
            neighbours: DEFAULT_UPSAMPLE_NEIGHBOURS,
            max_inserted: None,
            tolerance: DEFAULT_SETTLE_TOLERANCE,
        }
    }
}

/// The result of an up-sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct Upsampled<S: Real> {
    /// The input points, then the inserted ones in insertion order.
    pub points: Vec<Point3<S>>,
    /// The surface normal at each inserted point (from its projection), in the same order
    /// as the inserted points.
    pub normals: Vec<Vector3<S>>,
    /// Points inserted.
    pub inserted: usize,
    /// Points picked (each either inserts a point or is found done).
    pub steps: usize,
    /// Circle centres whose projection failed, did not settle, left the circle or the
    /// region, or came within half the bound of an existing point; the picked point was
    /// then retired.
    pub failed: usize,
    /// The retired points whose largest empty circle is still above the bound in the final
    /// set, by index into `points`, largest circle first: the places the up-sampling could
    /// not fill (a boundary's or a hole's edge where the surface folds away, say).
    pub unfilled: Vec<UnfilledCircle>,
    /// Input points that could not start a triangulation: their own projection onto S_P
    /// failed.
    pub unprojected: usize,
    /// True when it stopped at [`UpsampleOptions::max_inserted`] with circles left.
    pub capped: bool,
}

/// A point whose largest empty circle stayed above the bound: its projected centre could
/// not be inserted (see [`Upsampled::unfilled`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnfilledCircle {
    /// The point's index in [`Upsampled::points`].
    pub point: usize,
    /// The radius of its largest empty circle in the final set.
    pub radius: f64,
}

impl<S: Real> Upsampled<S> {
    /// The largest circle left unfilled, if any.
    pub fn largest_unfilled(&self) -> Option<f64> {
        self.unfilled.first().map(|u| u.radius)
    }
}

/// Adds points to `points` until no empty circle on the MLS surface is larger than the
/// bound (section 2.4.2).
///
/// **The criterion.** A point c's largest empty circle is found on the plane through c
/// orthogonal to the surface normal there, among its k nearest points in the current set
/// (a [`DynamicIndex`]): they are projected onto the plane and triangulated (Delaunay, by
/// spade); each triangle's circumcentre is a Voronoi vertex, the centre of an empty circle,
/// and the largest circle with its centre in the neighbours' convex hull and inside the
/// disc that the k nearest cover is c's (see
/// [`largest_empty_circle`](super::largest_empty_circle)). The up-sampling ends when every
/// point's circle is at most the bound, or belongs to a point whose centre was refused
/// ([`Upsampled::unfilled`]).
///
/// **A pick.** A point c is picked at random (a seeded ChaCha8 generator, among the open
/// points). If its circle is above the bound (or, in the first round, if c is an input
/// point about which the input alone leaves a circle above the bound: its k nearest may
/// all lie on one side by then; only while that hole is open: not once it lies inside the
/// trust disc, defined below, of an earlier refinement of the round whose centres were
/// all inserted, nor once the largest empty circle about its centre, among that centre's
/// k nearest on c's plane, is within the bound), the neighbourhood of c is refined on the
/// same plane, in one local triangulation: c's circle's centre is inserted, then the centre of the
/// largest circle left, and so on (spade's incremental insertion), until no circle is
/// above the bound within a disc about c where the plane is trusted (0.35 of the radius of
/// curvature, and at most 4 times the circle's radius). A circle's radius is measured
/// there as the surface stretches it (by 1/cos of the angle between c's normal and the
/// surface's normal under the centre, from c's local polynomial). The new centres are
/// lifted onto c's local polynomial (Eq. 2.3) and projected onto S_P, the MLS surface of
/// the input, again until a projection moves them by at most
/// [`UpsampleOptions::tolerance`] (two or three projections, typically, from the lifted
/// point); the point inserted is the last one projected, whose own projection is that
/// close, so it lies on S_P as a plain projection defines it. c's own centre, where it does
/// not settle within its circle from the lifted point, is settled again from the plane.
///
/// **Checks.** A projected centre is inserted only when it lands within the weight's
/// radius of the input's bounding box, within the gathered neighbourhood of c, at least
/// half the bound from every point of the set, and, for c's own circle's centre, within
/// that circle (so that it breaks it). When c's own centre is refused, c is retired (the
/// same neighbourhood gives the same circle again) and counted in [`Upsampled::failed`],
/// as is every refused later centre (dropped; a later centre is also dropped when its
/// projections stop shrinking as a convergent sequence does).
///
/// **Rounds and bounds.** The input points are the open points of the first round. When no
/// point is open, a sweep judges again every point whose k nearest may have changed (every
/// point inserted in the round, and every point within its k-th neighbour's distance of one)
/// and reopens those above the bound that were not refused: the next round. Every
/// insertion is at least half the bound from the others, inside the grown box: balls of a
/// quarter of the bound about them are disjoint, which bounds the insertions by the box's
/// volume (grown by that quarter) over the volume of one such ball; the loop stops there, or
/// at [`UpsampleOptions::max_inserted`] when smaller ([`Upsampled::capped`]). A round that
/// inserts nothing leaves no point to judge again, so there are at most as many rounds as
/// insertions, plus one; in a round, each batch retires at least its first pick, and no
/// point joins the open ones, so a round has at most as many batches as it opens points. A
/// refinement inserts at most 4096 centres.
///
/// **Determinism.** Picks are drawn in batches of a fixed size (64) by the generator. Their
/// circles are computed in parallel (rayon) against the set as it was before the batch;
/// then, in draw order, a pick is kept unless its gathered neighbourhood meets that of a
/// pick kept before it in the batch; the kept ones are refined and projected in parallel,
/// one task a pick (whose settling projections gather from one search about the pick, see
/// `FocusedQueries`), and applied in draw order. Kept neighbourhoods are disjoint and insertions stay within
/// their own, so the refinements do not see each other. The result depends on the seed
/// only, not on the thread count. Projections use `mls.domain`: the thesis's solver
/// ([`crate::ThesisSolver::exact_projection`]) puts the points on S_P to its tolerance.
pub fn upsample<S, W, D>(
    points: &[Point3<S>],
    mls: &Mls<W, D>,
    options: &UpsampleOptions,
) -> Result<Upsampled<S>, ResampleError>
where
    S: Real,
    W: Weight<S> + Clone,
    D: ReferenceDomain<S> + Clone,
{
    check_finite(points)?;
    let bound = options.max_radius;
    if !(bound.is_finite() && bound > 0.0) {
        return Err(ResampleError::InvalidParameter {
            name: "largest empty circle",
            value: bound.to_string(),
            reason: "must be positive and finite",
        });
    }
    if !(options.tolerance.is_finite() && options.tolerance > 0.0) {
        return Err(ResampleError::InvalidParameter {
            name: "tolerance",
            value: options.tolerance.to_string(),
            reason: "must be positive and finite",
        });
    }
    if options.neighbours < 4 {
        return Err(ResampleError::InvalidParameter {
            name: "neighbours",
            value: options.neighbours.to_string(),
            reason: "a triangulation needs the point and at least 3 others",
        });
    }
    if options.neighbours > MAX_UPSAMPLE_NEIGHBOURS {
        return Err(ResampleError::InvalidParameter {
            name: "neighbours",
            value: options.neighbours.to_string(),
            reason: "at most 256: the circles need only the ring about each point, and each local triangulation's cost grows with it",
        });
    }
    if points.len() < 3 {
        return Err(ResampleError::TooFewPoints {
            what: "up-sampling",
            found: points.len(),
            needed: 3,
        });
    }
    let index = KdTreeIndex::new(points);
    let surface = mls.surface(points, &index)?;
    // The same surface for the settling projections, gathering through a view that answers
    // each settling point's nearly repeated queries from one wider search: the same
    // neighbours, to the bit.
    let focused = FocusedQueries::new(&index, points);
    let settling = mls.surface(points, &focused)?;
    let gather = mls.gather_radius::<S>();
    let tolerance = options.tolerance * mls.weight.h().as_f64();
    let n = points.len();
    let mut set = Set {
        positions: points.iter().map(to_f64).collect(),
        normals: Vec::with_capacity(n),
        models: Vec::with_capacity(n),
        judged: vec![Judged::Open; n],
        refused: vec![false; n],
    };
    let mut active = Vec::with_capacity(n);
    for (i, r) in surface.project_all(points, None)?.into_iter().enumerate() {
        match r {
            Ok(p) => {
                set.normals.push(vec_f64(&p.normal));
                set.models.push(Some(Model::of(&p)));
                active.push(i);
            }
            Err(_) => {
                set.normals.push(nalgebra::Vector3::zeros());
                set.models.push(None);
                // Never judged: it has no plane.
                set.judged[i] = Judged::Within { reach: 0.0 };
            }
        }
    }
    let unprojected = n - active.len();
    let separation = MIN_SEPARATION * bound;
    let region = region(points, mls.weight.radius().as_f64());
    let inside =
        |p: &nalgebra::Point3<f64>| (0..3).all(|i| region.0[i] <= p[i] && p[i] <= region.1[i]);
    let packing = packing_bound(&region, separation);
    let cap = options.max_inserted.map_or(packing, |m| m.min(packing));
    // Cells of about the final k-neighbourhood's radius: √(k/π) spacings of ~√3·bound.
    let cell = S::of_f64(bound * (3.0 * options.neighbours as f64 / std::f64::consts::PI).sqrt());
    let mut dynamic = DynamicIndex::from_points(points, cell)?;
    let mut out: Vec<Point3<S>> = points.to_vec();
    let mut inserted_normals = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut found = Vec::new();
    let (mut steps, mut failed, mut capped) = (0, 0, false);
    let k = options.neighbours;
    // Rounds (see the bounds above): at most one more than the insertions.
    // The largest empty circle of each input point in the input alone.
    let input_circle: Vec<Option<EmptyCircle>> = (0..n)
        .into_par_iter()
        .map_init(Work::default, |w, c| {
            set.models[c]
                .is_some()
                .then(|| set.circle(&dynamic, c, k, w).0)
                .flatten()
        })
        .collect();
    // Input points whose input hole lies inside the trust disc of a refinement that
    // inserted all its centres: the hole is filled, the first round's rule need not refine
    // it again.
    let mut filled = vec![false; n];
    let mut first_round = true;
    'rounds: loop {
        let round_start = out.len();
        // Each batch retires at least its first pick; no point joins `active` in a round.
        while !active.is_empty() {
            if out.len() - n >= cap {
                capped = true;
                break 'rounds;
            }
            // Draw the batch: a partial Fisher–Yates shuffle of `active` by the seeded
            // generator, so that the picks depend on the seed only.
            let b = active.len().min(BATCH);
            for t in 0..b {
                let j = rng.random_range(t..active.len());
                active.swap(t, j);
            }
            steps += b;
            // Each pick's circle, and whether the hole the input leaves about it (the first
            // round's rule below) is still open: whether the largest empty circle about the
            // hole's centre, among its k nearest on the pick's plane, is above the bound.
            let judged: Vec<(Option<EmptyCircle>, f64, bool)> = active[..b]
                .par_iter()
                .map_init(Work::default, |w, &c| {
                    let (circle, reach) = set.circle(&dynamic, c, k, w);
                    let open = match input_circle.get(c) {
                        Some(Some(e)) if first_round && !filled[c] && e.radius > bound => set
                            .circle_at(&dynamic, &e.centre, &set.normals[c], k, w)
                            .0
                            .is_some_and(|h| h.radius > bound),
                        _ => false,
                    };
                    (circle, reach, open)
                })
                .collect();
            // Keep, in draw order, the picks above the bound whose neighbourhoods are
            // disjoint from those kept before; retire the others that are done.
            let mut kept: Vec<Kept> = Vec::new();
            let mut retire = Vec::new();
            for (t, (circle, reach, open)) in judged.into_iter().enumerate() {
                let c = active[t];
                let circle = circle.filter(|e| e.radius > bound);
                // In the first round an input point refines the hole the input leaves about
                // it even when its own circle is within the bound (its k nearest may all lie
                // on one side), while that hole is open.
                let hole = match input_circle.get(c) {
                    Some(Some(e)) if open => e.radius,
                    _ => 0.0,
                };
                if c < n && !open {
                    // Points are only added: a closed hole stays closed.
                    filled[c] = true;
                }
                if circle.is_none() {
                    set.judged[c] = Judged::Within { reach };
                    if hole <= bound {
                        retire.push(t);
                        continue;
                    }
                }
                let kept_pick = set.plan(c, circle, hole, reach);
                let pc = set.positions[c];
                if kept
                    .iter()
                    .all(|o| (set.positions[o.point] - pc).norm() > o.gather + kept_pick.gather)
                {
                    kept.push(kept_pick);
                    retire.push(t);
                }
            }
            // Refine and settle each pick's centres in one task per pick, in parallel.
            let refined: Vec<Refinement<S>> = kept
                .par_iter()
                .map_init(
                    || (Work::default(), Scratch::default()),
                    |(w, scratch), pick| {
                        let centres = set.refine(&dynamic, pick, bound, w);
                        let patch = set.settle_centres(
                            &settling, &focused, pick, &centres, gather, tolerance, scratch,
                        );
                        (centres, patch)
                    },
                )
                .collect();
            // Apply in draw order.
            for (pick, (centres, patch)) in kept.iter().zip(refined) {
                let c = pick.point;
                let pc = set.positions[c];
                let whole = centres.len() < MAX_REFINED && patch.iter().all(Option::is_some);
                let before = failed;
                for (i, projection) in patch.into_iter().enumerate() {
                    let own = pick.circle.filter(|_| i == 0);
                    let accepted = projection.filter(|p| {
                        let q = to_f64(&p.point);
                        // A later centre need not break the circle it came from: it adds a
                        // point wherever it lands, half the bound from the others.
                        let landed = own.is_none_or(|e| (q - e.centre).norm() < e.radius);
                        landed && inside(&q) && (q - pc).norm() <= pick.gather && {
                            // No point nearer than the separation (the nearest's test,
                            // by a radius query a little wider, so that rounding in S
                            // cannot hide a point just inside).
                            let wide = S::of_f64(separation * (1.0 + 1e-6));
                            dynamic.radius(&p.point, wide, &mut found);
                            found
                                .iter()
                                .all(|nb| nb.dist2.as_f64().sqrt() >= separation)
                        }
                    });
                    let Some(p) = accepted else {
                        failed += 1;
                        if let Some(e) = own {
                            set.refused[c] = true;
                            set.judged[c] = Judged::Above {
                                reach: pick.reach,
                                radius: e.radius,
                            };
                            break;
                        }
                        continue;
                    };
                    let id = dynamic.insert(p.point)?;
                    debug_assert_eq!(id, out.len());
                    out.push(p.point);
                    set.push(&p);
                    inserted_normals.push(p.projection.normal);
                    set.judged[c] = Judged::Open;
                    if out.len() - n >= cap {
                        capped = true;
                        break 'rounds;
                    }
                }
                if first_round && whole && failed == before {
                    index.radius(&of_f64(&pc), S::of_f64(pick.trust), &mut found);
                    for nb in &found {
                        if let Some(e) = input_circle[nb.index]
                            && (e.centre - pc).norm() + e.radius <= pick.trust
                        {
                            filled[nb.index] = true;
                        }
                    }
                }
            }
            // Descending, so that each swap_remove moves in a slot not yet handled.
            for &t in retire.iter().rev() {
                active.swap_remove(t);
            }
        }
        first_round = false;
        if out.len() == round_start {
            break;
        }
        // The sweep: judge again every point whose k nearest may have changed: a point of
        // the round lies within the reach of its last judgement.
        // The dynamic index holds the same points and answers as a tree built over them
        // would (the shared order); a tree's queries are faster, which pays for building
        // one only where many points are judged again.
        let stale = stale_points(&set, &out, round_start, &dynamic);
        let judge = |index: &dyn SpatialIndex<S>| -> Vec<Option<(Option<EmptyCircle>, f64)>> {
            (0..out.len())
                .into_par_iter()
                .map_init(Work::default, |w, c| {
                    stale[c].then(|| set.circle(index, c, k, w))
                })
                .collect()
        };
        let again = if 8 * stale.iter().filter(|s| **s).count() > out.len() {
            judge(&KdTreeIndex::new(&out))
        } else {
            judge(&dynamic)
        };
        for (c, j) in again.into_iter().enumerate() {
            let Some((circle, reach)) = j else {
                continue;
            };
            set.judged[c] = match circle.filter(|e| e.radius > bound) {
                Some(e) => {
                    if !set.refused[c] {
                        active.push(c);
                    }
                    Judged::Above {
                        reach,
                        radius: e.radius,
                    }
                }
                None => Judged::Within { reach },
            };
        }
        if active.is_empty() {
            break;
        }
    }
    let mut unfilled: Vec<UnfilledCircle> = if capped {
        Vec::new()
    } else {
        (0..out.len())
            .filter_map(|c| match set.judged[c] {
                Judged::Above { radius, .. } if set.refused[c] => {
                    Some(UnfilledCircle { point: c, radius })
                }
                _ => None,
            })
            .collect()
    };
    unfilled.sort_by(|a, b| b.radius.total_cmp(&a.radius).then(a.point.cmp(&b.point)));
    Ok(Upsampled {
        inserted: out.len() - n,
        points: out,
        normals: inserted_normals,
        steps,
        failed,
        unfilled,
        unprojected,
        capped,
    })
}

/// Which points of `out` the sweep judges again: those not judged since their neighbourhood
/// changed, and those with a point inserted in this round (from `round_start` on, `all`
/// indexing every point) within the reach of their last judgement. Where the round
/// inserted many points, each point asks for its nearest new one; where it inserted few,
/// each new point marks the points whose reach it lies in, by a radius query of the
/// largest reach. Both compare the same squared distances (a difference and its negative
/// square alike), so they mark the same points.
fn stale_points<S: Real>(
    set: &Set,
    out: &[Point3<S>],
    round_start: usize,
    all: &DynamicIndex<S>,
) -> Vec<bool> {
    // The reach of a point's last judgement, where a new point within it makes it stale.
    let reach = |c: usize| match set.judged[c] {
        Judged::Open => None,
        Judged::Within { reach } | Judged::Above { reach, .. } => {
            set.models[c].is_some().then_some(reach)
        }
    };
    let open = |c: usize| matches!(set.judged[c], Judged::Open);
    let fresh = out.len() - round_start;
    if 4 * fresh >= out.len() {
        let index = KdTreeIndex::new(&out[round_start..]);
        return (0..out.len())
            .into_par_iter()
            .map_init(Vec::new, |nearest, c| {
                open(c)
                    || reach(c).is_some_and(|reach| {
                        index.knn(&out[c], 1, nearest);
                        nearest
                            .first()
                            .is_some_and(|nb| nb.dist2.as_f64().sqrt() <= reach)
                    })
            })
            .collect();
    }
    let mut stale: Vec<bool> = (0..out.len()).map(open).collect();
    let widest = (0..out.len()).filter_map(reach).fold(0.0, f64::max);
    // A little wider, so that rounding in S cannot drop a point just within a reach.
    let wide = S::of_f64(widest * (1.0 + 1e-6));
    let mut found = Vec::new();
    for q in &out[round_start..] {
        all.radius(q, wide, &mut found);
        for nb in &found {
            if reach(nb.index).is_some_and(|reach| nb.dist2.as_f64().sqrt() <= reach) {
                stale[nb.index] = true;
            }
        }
    }
    stale
}

/// The disc about a picked point where its plane is trusted for refinement: this fraction
/// of the radius of curvature (1/max |κ|) at the point. There the surface's normal turns by
/// at most about this many radians from the plane's.
const TRUST_CURVATURE: f64 = 0.35;

/// The disc about a picked point where its plane is trusted for refinement is also at most
/// this many times the radius of its largest empty circle: a refinement fills about that
/// hole, not the whole neighbourhood.
const TRUST_CIRCLES: f64 = 4.0;

/// Most centres one refinement inserts.
const MAX_REFINED: usize = 4096;

/// Circles of a refinement must lie within this fraction of the gathered radius: a point
/// outside the gathered ball can project onto the plane only beyond it where the surface
/// rises from the plane by less than about 0.3 of that radius.
const COMPLETE: f64 = 0.95;

/// What is known about one point of the set.
struct Set {
    positions: Vec<nalgebra::Point3<f64>>,
    /// The surface normal at each point (zero for an input point whose projection failed).
    normals: Vec<nalgebra::Vector3<f64>>,
    /// The local model of each point's projection; `None` where it failed.
    models: Vec<Option<Model>>,
    judged: Vec<Judged>,
    /// Points whose own circle's centre was refused; they stay retired.
    refused: Vec<bool>,
}

/// A point's last judgement, with the distance of its k-th nearest then: its circle stays
/// the same until a point is inserted within that distance.
#[derive(Clone, Copy, Debug)]
enum Judged {
    /// Not judged since its neighbourhood last changed.
    Open,
    /// Its largest empty circle is at most the bound.
    Within { reach: f64 },
    /// Its largest empty circle has this radius, above the bound.
    Above { reach: f64, radius: f64 },
}

/// The local model of a projection: the frame and polynomial of Eq. 2.3, and the largest
/// principal curvature's magnitude.
#[derive(Clone, Copy, Debug)]
struct Model {
    frame: Frame<f64>,
    polynomial: Polynomial<f64>,
    curvature: f64,
}

impl Model {
    fn of<S: Real>(p: &Projection<S>) -> Self {
        Model {
            frame: p.frame.cast(),
            polynomial: p.polynomial.cast(),
            curvature: p
                .curvature
                .k1
                .as_f64()
                .abs()
                .max(p.curvature.k2.as_f64().abs()),
        }
    }

    /// `w` moved along the frame's normal onto the polynomial's graph, and the surface's
    /// unit normal there.
    fn lift(&self, w: &nalgebra::Point3<f64>) -> (nalgebra::Point3<f64>, nalgebra::Vector3<f64>) {
        let l = self.frame.to_local(w);
        let g = self.polynomial.value(l.x, l.y);
        let [gx, gy] = self.polynomial.gradient(l.x, l.y);
        let n = (self.frame.normal - self.frame.u * gx - self.frame.v * gy).normalize();
        (self.frame.to_world(l.x, l.y, g), n)
    }
}

/// The centres of one pick's refinement, lifted onto its polynomial, and what each settled
/// to (`None` where it did not).
type Refinement<S> = (Vec<nalgebra::Point3<f64>>, Vec<Option<Settled<S>>>);

/// A point that [`settle`] accepted, with its projection onto the surface, which moves it by
/// at most the settle tolerance; the normal and local model are the projection's.
struct Settled<S: Real> {
    point: Point3<S>,
    projection: Projection<S>,
}

/// A pick kept for refinement.
struct Kept {
    point: usize,
    /// The point's own circle, when above the bound: its centre is inserted first.
    circle: Option<EmptyCircle>,
    reach: f64,
    /// The radius of the ball gathered about the point.
    gather: f64,
    /// The radius of the disc where centres are inserted.
    trust: f64,
}

/// Per-thread buffers.
#[derive(Default)]
struct Work<S: Real> {
    found: Vec<pss_core::Neighbour<S>>,
    near: Vec<nalgebra::Point3<f64>>,
    planar: Planar,
}

impl Set {
    /// Appends an inserted point.
    fn push<S: Real>(&mut self, p: &Settled<S>) {
        self.positions.push(to_f64(&p.point));
        self.normals.push(vec_f64(&p.projection.normal));
        self.models.push(Some(Model::of(&p.projection)));
        self.judged.push(Judged::Open);
        self.refused.push(false);
    }

    /// The largest empty circle about point `c`: its k nearest points on the plane of its
    /// normal, within the disc that they cover (see [`largest_empty_circle`](super::largest_empty_circle)), and the
    /// distance of the k-th nearest.
    fn circle<S: Real, I: SpatialIndex<S> + ?Sized>(
        &self,
        index: &I,
        c: usize,
        k: usize,
        w: &mut Work<S>,
    ) -> (Option<EmptyCircle>, f64) {
        self.circle_at(index, &self.positions[c], &self.normals[c], k, w)
    }

    /// The largest empty circle about `origin` on the plane of `normal` among its k
    /// nearest points, as [`Set::circle`] finds it about a point of the set.
    fn circle_at<S: Real, I: SpatialIndex<S> + ?Sized>(
        &self,
        index: &I,
        origin: &nalgebra::Point3<f64>,
        normal: &nalgebra::Vector3<f64>,
        k: usize,
        w: &mut Work<S>,
    ) -> (Option<EmptyCircle>, f64) {
        index.knn(&of_f64(origin), k, &mut w.found);
        w.near.clear();
        w.near
            .extend(w.found.iter().map(|nb| self.positions[nb.index]));
        let farthest = w.found.last().map_or(0.0, |nb| nb.dist2.as_f64().sqrt());
        // With fewer points than asked for, every point is a neighbour: nothing lies beyond.
        let reach = if w.found.len() < k {
            2.0 * farthest
        } else {
            farthest
        };
        let circle = w
            .planar
            .largest_empty_circle(origin, normal, &w.near, reach);
        (circle, reach)
    }

    /// The discs of a refinement about point `c`, whose circle is `circle` (when above the
    /// bound) and about which the input leaves a hole of radius `hole`.
    fn plan(&self, c: usize, circle: Option<EmptyCircle>, hole: f64, reach: f64) -> Kept {
        let curvature = self.models[c].map_or(0.0, |m| m.curvature);
        let radius = circle.map_or(0.0, |e| e.radius).max(hole);
        let trust =
            (TRUST_CIRCLES * radius).min(TRUST_CURVATURE / curvature.max(f64::MIN_POSITIVE));
        // c's circle lies within its k nearest's reach, which the gathered ball covers.
        let gather = ((trust + radius) / COMPLETE).max(reach / COMPLETE);
        Kept {
            point: c,
            circle,
            reach,
            gather,
            trust,
        }
    }

    /// The centres of the refinement of pick `pick` (see [`Planar::refine`]), its own
    /// circle's first, each lifted onto the pick's local polynomial.
    fn refine<S: Real>(
        &self,
        dynamic: &DynamicIndex<S>,
        pick: &Kept,
        bound: f64,
        w: &mut Work<S>,
    ) -> Vec<nalgebra::Point3<f64>> {
        let c = pick.point;
        let Some(model) = self.models[c] else {
            return pick.circle.map(|e| e.centre).into_iter().collect();
        };
        let origin = self.positions[c];
        let normal = self.normals[c];
        dynamic.radius(&of_f64(&origin), S::of_f64(pick.gather), &mut w.found);
        w.near.clear();
        w.near
            .extend(w.found.iter().map(|nb| self.positions[nb.index]));
        let limits = RefineLimits {
            trust: pick.trust,
            complete: COMPLETE * pick.gather,
            max: MAX_REFINED,
        };
        let mut centres = Vec::new();
        w.planar.refine(
            &origin,
            &normal,
            &w.near,
            pick.circle.as_ref().map(|e| &e.centre),
            bound,
            &limits,
            |x| 1.0 / model.lift(x).1.dot(&normal).abs().max(0.5),
            &mut centres,
        );
        centres.into_iter().map(|t| model.lift(&t).0).collect()
    }
}

impl Set {
    /// Settles the centres of the refinement of `pick` (`centres`, lifted, its own circle's
    /// first) onto the surface ([`settle`]), from the lifted points, and a pick's own centre,
    /// where it does not settle within its circle from there, again from the plane. The
    /// calling thread's focus of `focused` is set first to the ball about the pick that
    /// holds every start and every point within the gather radius `gather` of one, with a
    /// margin of [`FOCUS_SLACK`] of `gather` for the iterates' moves.
    #[allow(clippy::too_many_arguments)]
    fn settle_centres<S, I, W, D>(
        &self,
        surface: &MlsSurface<'_, S, FocusedQueries<'_, S, I>, W, D>,
        focused: &FocusedQueries<'_, S, I>,
        pick: &Kept,
        centres: &[nalgebra::Point3<f64>],
        gather: f64,
        tolerance: f64,
        scratch: &mut Scratch<S>,
    ) -> Vec<Option<Settled<S>>>
    where
        S: Real,
        I: SpatialIndex<S> + ?Sized,
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let pc = self.positions[pick.point];
        let farthest = centres
            .iter()
            .chain(pick.circle.as_ref().map(|e| &e.centre))
            .map(|x| (x - pc).norm())
            .fold(0.0, f64::max);
        focused.focus(&pc, farthest + gather * (1.0 + FOCUS_SLACK));
        // The centres settled so far, with their local models.
        let mut done: Vec<(nalgebra::Point3<f64>, Model)> = Vec::new();
        let mut out = Vec::with_capacity(centres.len());
        for (i, l) in centres.iter().enumerate() {
            // The start: the lifted centre, moved onto the local polynomial of the nearest
            // centre settled before it where that is nearer than the pick (the surface's
            // fixed points follow a nearer fit more closely: fewer projections to settle).
            let start = done
                .iter()
                .map(|(p, m)| ((p - l).norm_squared(), m))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .filter(|(d2, _)| *d2 < (l - pc).norm_squared())
                .map_or(*l, |(_, m)| m.lift(l).0);
            // A pick's own centre is given every step, and a second start, on the plane,
            // where the lifted one does not settle within its circle; a later centre, which
            // only adds to the refinement, is dropped once its iterates stop shrinking.
            let own = pick.circle.filter(|_| i == 0);
            let lifted = settle(surface, of_f64(&start), tolerance, own.is_some(), scratch);
            let settled = match own {
                Some(e)
                    if lifted
                        .as_ref()
                        .is_none_or(|p| (to_f64(&p.point) - e.centre).norm() >= e.radius) =>
                {
                    settle(surface, of_f64(&e.centre), tolerance, true, scratch).or(lifted)
                }
                _ => lifted,
            };
            if let Some(p) = &settled {
                done.push((to_f64(&p.point), Model::of(&p.projection)));
            }
            out.push(settled);
        }
        out
    }
}

fn vec_f64<S: Real>(v: &Vector3<S>) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(v.x.as_f64(), v.y.as_f64(), v.z.as_f64())
}

/// The region where points are inserted: the bounding box of `points` grown by `margin` on
/// every side (the weight's radius: S_P is not defined farther out), as `(min, max)`.
fn region<S: Real>(
    points: &[Point3<S>],
    margin: f64,
) -> (nalgebra::Point3<f64>, nalgebra::Point3<f64>) {
    let b = BoundingBox::of_points(points.iter()).map_or(
        (nalgebra::Point3::origin(), nalgebra::Point3::origin()),
        |b| (to_f64(&b.min), to_f64(&b.max)),
    );
    let m = nalgebra::Vector3::repeat(margin);
    (b.0 - m, b.1 + m)
}

/// The most points that fit in `region` `separation` apart: its volume grown by half the
/// separation on every side over the volume of a ball of that radius, since such balls
/// about the points are disjoint and lie in the grown box. A bound on the loop, not an
/// estimate.
fn packing_bound(
    region: &(nalgebra::Point3<f64>, nalgebra::Point3<f64>),
    separation: f64,
) -> usize {
    let q = 0.5 * separation;
    let e = region.1 - region.0;
    let volume: f64 = e.iter().map(|x| x + 2.0 * q).product();
    let ball = 4.0 / 3.0 * std::f64::consts::PI * q.powi(3);
    let n = (volume / ball).ceil();
    if n.is_finite() && n < usize::MAX as f64 {
        n as usize
    } else {
        usize::MAX
    }
}

/// Projects `x` until a projection moves it by at most `tolerance`, and returns the point
/// it started from: a point whose own projection is verified to move it by at most
/// `tolerance` (not that projection's unverified result). No normal hint is given, so that
/// the point settles under the operator exactly as a later plain projection applies it.
/// `None` when a projection fails, or it does not settle in [`MAX_SETTLE_STEPS`], or,
/// unless `patient`, from the third projection on a move is over half the one before
/// (where the operator jumps, its iterates can cycle).
///
/// The iterates converge linearly: each move is about ρ times the one before (|ρ| small
/// typically, larger where the weights change fast; ρ < 0 on many centres: the iterates
/// alternate about the fixed point along the normal). The first move, from the lifted
/// start, follows no such rate. Where two later plain moves in a row show a slow ρ along
/// one line, the next projection starts from the fixed point that ρ predicts (see
/// [`MIN_EXTRAPOLATED_RATIO`]).
/// Whichever way a point was reached, it is accepted only once its own projection has been
/// computed and moves it by at most `tolerance`: where the operator jumps (at the weight's
/// neglect radius, say) neither a prediction nor a projection's result can be trusted
/// unseen, but a projected-again point moves by exactly what was checked.
fn settle<S, I, W, D>(
    surface: &MlsSurface<'_, S, I, W, D>,
    mut x: Point3<S>,
    tolerance: f64,
    patient: bool,
    scratch: &mut Scratch<S>,
) -> Option<Settled<S>>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    let mut previous = f64::INFINITY;
    // The move of the last projection that started where the one before it ended.
    let mut plain: Option<nalgebra::Vector3<f64>> = None;
    for step in 0..MAX_SETTLE_STEPS {
        let p = surface.project_with(&x, None, None, scratch).ok()?;
        let d = to_f64(&p.point) - to_f64(&x);
        let m = d.norm();
        if m <= tolerance {
            return Some(Settled {
                point: x,
                projection: p,
            });
        }
        // Near a fixed point the moves shrink by a factor of about 0.02 a projection; moves
        // that stop halving from the third on are a cycle, not a slow approach.
        if !patient && step >= 2 && m > 0.5 * previous {
            return None;
        }
        previous = m;
        // The signed ratio of this move to the one before, when both were plain steps after
        // the first, and the cosine between them.
        let ratio = plain.filter(|_| step >= 2).map(|q| {
            let cos = d.dot(&q) / (m * q.norm());
            ((m / q.norm()).copysign(cos), cos.abs())
        });
        match ratio {
            Some((rho, cos))
                if rho.abs() > MIN_EXTRAPOLATED_RATIO
                    && rho.abs() < MAX_EXTRAPOLATED_RATIO
                    && cos > MIN_ALIGNMENT =>
            {
                x = of_f64(&(to_f64(&p.point) + d * (rho / (1.0 - rho))));
                plain = None;
            }
            _ => {
                x = p.point;
                plain = Some(d);
            }
        }
    }
    None
}
