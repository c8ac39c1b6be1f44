//! Up-sampling at the largest empty circles of local Voronoi diagrams (section 2.4.2).

use pss_core::spatial::{DynamicIndex, KdTreeIndex};
use pss_core::{BoundingBox, Point3, Real, SpatialIndex, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::circle::{EmptyCircle, largest_empty_circle};
use super::{Mls, ResampleError, check_finite, of_f64, to_f64};
use crate::domain::ReferenceDomain;
use crate::surface::{MlsSurface, Projection, Scratch};
use crate::weight::Weight;

/// Default number of neighbours in each local Delaunay triangulation.
pub const DEFAULT_UPSAMPLE_NEIGHBOURS: usize = 24;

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
    /// ([`DEFAULT_UPSAMPLE_NEIGHBOURS`]).
    pub neighbours: usize,
    /// Most points to insert; `None` for no limit.
    pub max_inserted: Option<usize>,
    /// Each inserted point is projected again until the projection moves it by at most
    /// this, in units of h ([`DEFAULT_SETTLE_TOLERANCE`]), so that it lies on the surface
    /// as the operator defines it even for a domain that is not an exact projection.
    pub tolerance: f64,
}

/// Default [`UpsampleOptions::tolerance`]: 10⁻⁶·h.
pub const DEFAULT_SETTLE_TOLERANCE: f64 = 1e-6;

/// Picks handled together: their circles and projections are computed in parallel against
/// the set as it was before the batch, then applied in order. A constant, so that results
/// depend on the seed only, not on the thread count.
const BATCH: usize = 64;

/// What one pick of a batch found.
enum Pick<S: Real> {
    /// No circle above the bound: the point is done.
    Done,
    /// The circle's centre could not be inserted.
    Refused(EmptyCircle),
    /// The circle and the settled projection of its centre.
    Insert(EmptyCircle, Projection<S>),
}

/// Most projections of one inserted point while it settles.
const MAX_SETTLE_STEPS: usize = 12;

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
/// Each step picks a point c of the current set at random (a seeded ChaCha8 generator,
/// among the points not yet done) and takes its k nearest points in the current set
/// (a [`DynamicIndex`]). They are projected onto the plane through c orthogonal to the
/// surface normal there, and triangulated (Delaunay, by spade); each triangle's circumcentre
/// is a Voronoi vertex, the centre of an empty circle. The largest circle with its centre in
/// the neighbours' convex hull, and inside the disc that the k nearest points cover, is
/// chosen. If its radius exceeds the bound, its centre is projected onto S_P, the MLS
/// surface of the input, projected again until it moves by at
/// most [`UpsampleOptions::tolerance`] (one more projection for an exact one, a few for a
/// fast plane, which is not idempotent), and inserted; otherwise c is done.
/// Inserting points only shrinks empty circles, so a point once done stays done.
///
/// A centre is inserted only when its projection lands within the circle's radius of the
/// centre (in space, so that it is one of c's k nearest and breaks the circle) and at least
/// half the bound from every point of the set, and within the input's bounding box grown by
/// the weight's radius; otherwise c is retired (after one attempt:
/// the same neighbourhood gives the same circle and the same projection again) and counted
/// in [`Upsampled::failed`]. So every step either inserts a point or retires one, and the
/// points stay half a bound apart in that box: balls of a quarter of the bound about them
/// are disjoint, which bounds the insertions by the box's volume (grown by that quarter)
/// over the volume of one such ball. When every point is done, every point is checked
/// again and those whose circle is above the bound are reopened (an insertion can widen
/// a done neighbour's hull); a round that inserts nothing refuses all it reopened, so
/// there are at most that many rounds plus two, each of at most the set's size plus twice
/// its insertions steps. The loop is capped at that count, or at
/// [`UpsampleOptions::max_inserted`] when smaller ([`Upsampled::capped`]). At the end, the
/// retired points whose circle is still above the bound are reported in
/// [`Upsampled::unfilled`].
///
/// Picks are drawn in batches of a fixed size (64) by the generator; their circles and
/// projections are computed in parallel (rayon) against the set as it was before the batch,
/// then applied in draw order, a pick that an earlier insertion of the batch touches
/// staying open for a later batch. So the result depends on the seed only, not on the
/// thread count. Projections use `mls.domain`: the thesis's solver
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
    if points.len() < 3 {
        return Err(ResampleError::TooFewPoints {
            what: "up-sampling",
            found: points.len(),
            needed: 3,
        });
    }
    let index = KdTreeIndex::new(points);
    let surface = mls.surface(points, &index)?;
    let tolerance = options.tolerance * mls.weight.h().as_f64();
    let mut positions: Vec<nalgebra::Point3<f64>> = points.iter().map(to_f64).collect();
    let mut normals: Vec<nalgebra::Vector3<f64>> = Vec::with_capacity(points.len());
    let mut active = Vec::with_capacity(points.len());
    for (i, r) in surface.project_all(points, None)?.into_iter().enumerate() {
        match r {
            Ok(p) => {
                normals.push(nalgebra::Vector3::new(
                    p.normal.x.as_f64(),
                    p.normal.y.as_f64(),
                    p.normal.z.as_f64(),
                ));
                active.push(i);
            }
            Err(_) => normals.push(nalgebra::Vector3::zeros()),
        }
    }
    let unprojected = points.len() - active.len();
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
    let mut near = Vec::new();
    let (mut steps, mut failed, mut capped) = (0, 0, false);
    // Points whose centre was refused; they stay retired.
    let mut refused = vec![false; points.len()];
    let on_surface: Vec<bool> = normals
        .iter()
        .map(|n| *n != nalgebra::Vector3::zeros())
        .collect();
    let mut unfilled = Vec::new();
    // Rounds: pick until every point is done, then sweep every point and reopen those whose
    // circle is above the bound again (an insertion can widen a done neighbour's hull). A
    // round that inserts nothing refuses every point it reopened, so the next sweep reopens
    // none: at most `cap` + 2 rounds.
    loop {
        // Each batch inserts or retires at least its first pick (nothing inserted before it
        // in the batch can conflict); at most `cap` insertions (see above).
        while !active.is_empty() {
            if out.len() - points.len() >= cap {
                capped = true;
                break;
            }
            // Draw the batch: a partial Fisher–Yates shuffle of `active` by the seeded
            // generator, so that the picks depend on the seed only.
            let b = active.len().min(BATCH);
            for t in 0..b {
                let j = rng.random_range(t..active.len());
                active.swap(t, j);
            }
            steps += b;
            let found_circles: Vec<Pick<S>> = active[..b]
                .par_iter()
                .map_init(
                    || (Vec::new(), Vec::new(), Scratch::default()),
                    |(found, near, scratch), &c| {
                        let Some(circle) = circle_at(
                            &dynamic,
                            &positions,
                            &normals,
                            c,
                            options.neighbours,
                            found,
                            near,
                        )
                        .filter(|e| e.radius > bound) else {
                            return Pick::Done;
                        };
                        // The point must land within the circle, so that it is one of c's
                        // neighbours and the circle no longer empty, and away from every
                        // point, so that it adds one.
                        match settle(&surface, of_f64(&circle.centre), tolerance, scratch).filter(
                            |p| {
                                let q = to_f64(&p.point);
                                (q - circle.centre).norm() < circle.radius && inside(&q) && {
                                    dynamic.knn(&p.point, 1, found);
                                    found
                                        .first()
                                        .is_none_or(|nb| nb.dist2.as_f64().sqrt() >= separation)
                                }
                            },
                        ) {
                            Some(p) => Pick::Insert(circle, p),
                            None => Pick::Refused(circle),
                        }
                    },
                )
                .collect();
            // Apply in batch order. A pick whose circle (or, for an insertion, whose
            // separation) an earlier insertion of this batch affects stays active for a
            // later batch.
            let batch_start = out.len();
            let mut retire = Vec::new();
            for (t, pick) in found_circles.into_iter().enumerate() {
                let c = active[t];
                let touched = |centre: &nalgebra::Point3<f64>, r: f64| {
                    positions[batch_start..]
                        .iter()
                        .any(|q| (q - centre).norm() < r)
                };
                match pick {
                    Pick::Done => retire.push(t),
                    Pick::Refused(e) => {
                        if !touched(&e.centre, e.radius) {
                            failed += 1;
                            refused[c] = true;
                            retire.push(t);
                        }
                    }
                    Pick::Insert(e, p) => {
                        let q = to_f64(&p.point);
                        if touched(&e.centre, e.radius) || touched(&q, separation) {
                            continue;
                        }
                        let id = dynamic.insert(p.point)?;
                        debug_assert_eq!(id, out.len());
                        out.push(p.point);
                        positions.push(q);
                        normals.push(nalgebra::Vector3::new(
                            p.normal.x.as_f64(),
                            p.normal.y.as_f64(),
                            p.normal.z.as_f64(),
                        ));
                        inserted_normals.push(p.normal);
                        refused.push(false);
                        active.push(id);
                        if out.len() - points.len() >= cap {
                            break;
                        }
                    }
                }
            }
            // Descending, so that each swap_remove moves in a slot not yet handled.
            for &t in retire.iter().rev() {
                active.swap_remove(t);
            }
        }
        unfilled.clear();
        if capped {
            break;
        }
        for c in (0..out.len()).filter(|&c| c >= points.len() || on_surface[c]) {
            let circle = circle_at(
                &dynamic,
                &positions,
                &normals,
                c,
                options.neighbours,
                &mut found,
                &mut near,
            );
            if let Some(e) = circle.filter(|e| e.radius > bound) {
                if refused[c] {
                    unfilled.push(UnfilledCircle {
                        point: c,
                        radius: e.radius,
                    });
                } else {
                    active.push(c);
                }
            }
        }
        if active.is_empty() {
            break;
        }
    }
    unfilled.sort_by(|a, b| b.radius.total_cmp(&a.radius).then(a.point.cmp(&b.point)));
    Ok(Upsampled {
        inserted: out.len() - points.len(),
        points: out,
        normals: inserted_normals,
        steps,
        failed,
        unfilled,
        unprojected,
        capped,
    })
}

/// The largest empty circle about point `c` of the current set: its k nearest points on the
/// plane of its normal, within the disc that they cover (see [`largest_empty_circle`]).
fn circle_at<S: Real>(
    dynamic: &DynamicIndex<S>,
    positions: &[nalgebra::Point3<f64>],
    normals: &[nalgebra::Vector3<f64>],
    c: usize,
    k: usize,
    found: &mut Vec<pss_core::Neighbour<S>>,
    near: &mut Vec<nalgebra::Point3<f64>>,
) -> Option<EmptyCircle> {
    dynamic.knn(&of_f64(&positions[c]), k, found);
    near.clear();
    near.extend(found.iter().map(|nb| positions[nb.index]));
    let farthest = found.last().map_or(0.0, |nb| nb.dist2.as_f64().sqrt());
    // With fewer points than asked for, every point is a neighbour: nothing lies beyond.
    let reach = if found.len() < k {
        2.0 * farthest
    } else {
        farthest
    };
    largest_empty_circle(&positions[c], &normals[c], near, reach)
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

/// Projects `x` until a projection moves it by at most `tolerance`: the fixed point of the
/// operator near `x`. No normal hint is given, so that the point settles under the operator
/// exactly as a later plain projection applies it. `None` when a projection fails or it
/// does not settle.
fn settle<S, I, W, D>(
    surface: &MlsSurface<'_, S, I, W, D>,
    mut x: Point3<S>,
    tolerance: f64,
    scratch: &mut Scratch<S>,
) -> Option<Projection<S>>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    for _ in 0..MAX_SETTLE_STEPS {
        let p = surface.project_with(&x, None, None, scratch).ok()?;
        if (to_f64(&p.point) - to_f64(&x)).norm() <= tolerance {
            return Some(p);
        }
        x = p.point;
    }
    None
}
