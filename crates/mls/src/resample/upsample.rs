//! Up-sampling at the largest empty circles of local Voronoi diagrams (section 2.4.2).
//!
//! [`upsample`] checks its options, builds the surfaces it projects onto (a `Context`) and
//! hands them to `rounds`: the set seeded from the input, then rounds of batches, each of
//! which draws its picks, judges them, keeps those with disjoint neighbourhoods, refines and
//! settles them in parallel and applies the accepted centres in draw order; a sweep ends
//! each round. What is known of each point of the set, the circles and the refinement of
//! one pick are in `set`; the settling projections in `settle`.

mod rounds;
mod set;
mod settle;

use pss_core::spatial::KdTreeIndex;
use pss_core::{BoundingBox, Point3, Real, Vector3};

use super::live::FocusedQueries;
use super::{Mls, ResampleError, check_finite, to_f64};
use crate::domain::ReferenceDomain;
use crate::surface::MlsSurface;
use crate::weight::Weight;
use rounds::State;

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
/// orthogonal to the surface normal there, among its k nearest points in the current set (a
/// [`DynamicIndex`](pss_core::spatial::DynamicIndex)): they are projected onto the plane
/// and triangulated (Delaunay, by spade); each triangle's circumcentre is a Voronoi vertex,
/// the centre of an empty circle, and the largest circle with its centre in the neighbours'
/// convex hull and inside the disc that the k nearest cover is c's (see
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
/// ([`crate::ThesisSolver::default`]) puts the points on S_P to its tolerance.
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
    check_options(points, options)?;
    let index = KdTreeIndex::new(points);
    let surface = mls.surface(points, &index)?;
    // The same surface for the settling projections, gathering through a view that answers
    // each settling point's nearly repeated queries from one wider search: the same
    // neighbours, to the bit.
    let focused = FocusedQueries::new(&index, points);
    let settling = mls.surface(points, &focused)?;
    let ctx = Context::new(points, mls, options, &index, &focused, settling);
    let mut state = State::seed(points, &surface, &ctx, options.seed)?;
    state.rounds(&ctx)?;
    Ok(state.report(ctx.n))
}

/// Refuses a bound or tolerance that is not positive and finite, a neighbourhood outside 4
/// to [`MAX_UPSAMPLE_NEIGHBOURS`], a non-finite point and fewer than 3 points.
fn check_options<S: Real>(
    points: &[Point3<S>],
    options: &UpsampleOptions,
) -> Result<(), ResampleError> {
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
    Ok(())
}

/// What stays fixed through one up-sampling: the settings, in absolute units, the input's
/// index and the surface the inserted points settle onto.
struct Context<'a, S: Real, W: Weight<S>, D: ReferenceDomain<S>> {
    /// Input points: the first `n` of the set.
    n: usize,
    /// Neighbours in each local triangulation.
    k: usize,
    /// The bound on the radius of an empty circle.
    bound: f64,
    /// How near to another point a point may be inserted ([`MIN_SEPARATION`] of the bound).
    separation: f64,
    /// How far a settled point's own projection may move it (the tolerance times h).
    tolerance: f64,
    /// The gather radius of the surface ([`Mls::gather_radius`]).
    gather: f64,
    /// Where points may be inserted (see [`region`]).
    region: (nalgebra::Point3<f64>, nalgebra::Point3<f64>),
    /// The most points to insert: the packing bound of the region, or the caller's limit.
    cap: usize,
    /// The kd-tree of the input.
    index: &'a KdTreeIndex<S>,
    /// The view of `index` through which `settling` gathers.
    focused: &'a FocusedQueries<'a, S, KdTreeIndex<S>>,
    /// S_P, the MLS surface of the input, for the settling projections.
    settling: MlsSurface<'a, S, FocusedQueries<'a, S, KdTreeIndex<S>>, W, D>,
}

impl<'a, S: Real, W: Weight<S>, D: ReferenceDomain<S>> Context<'a, S, W, D> {
    /// The context of an up-sampling of `points` by `mls` with `options`: `index` is the
    /// input's kd-tree, `focused` a view of it, and `settling` the input's surface through
    /// that view.
    fn new(
        points: &[Point3<S>],
        mls: &Mls<W, D>,
        options: &UpsampleOptions,
        index: &'a KdTreeIndex<S>,
        focused: &'a FocusedQueries<'a, S, KdTreeIndex<S>>,
        settling: MlsSurface<'a, S, FocusedQueries<'a, S, KdTreeIndex<S>>, W, D>,
    ) -> Self {
        let bound = options.max_radius;
        let separation = MIN_SEPARATION * bound;
        let region = region(points, mls.weight.radius().as_f64());
        let packing = packing_bound(&region, separation);
        Context {
            n: points.len(),
            k: options.neighbours,
            bound,
            separation,
            tolerance: options.tolerance * mls.weight.h().as_f64(),
            gather: mls.gather_radius::<S>(),
            region,
            cap: options.max_inserted.map_or(packing, |m| m.min(packing)),
            index,
            focused,
            settling,
        }
    }

    /// Whether `p` lies in the region where points are inserted.
    fn inside(&self, p: &nalgebra::Point3<f64>) -> bool {
        let (lo, hi) = &self.region;
        (0..3).all(|i| lo[i] <= p[i] && p[i] <= hi[i])
    }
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
