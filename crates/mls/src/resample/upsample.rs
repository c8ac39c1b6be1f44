//! Up-sampling at the largest empty circles of local Voronoi diagrams (section 2.4.2).

use pss_core::spatial::{DynamicIndex, KdTreeIndex};
use pss_core::{Point3, Real, SpatialIndex, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::circle::largest_empty_circle;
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

/// Most projections of one inserted point while it settles.
const MAX_SETTLE_STEPS: usize = 12;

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
    /// Circle centres whose projection failed, did not settle, or left the circle (seen
    /// along the picked point's normal); the picked point was then taken as done.
    pub failed: usize,
    /// Input points that could not start a triangulation: their own projection onto S_P
    /// failed.
    pub unprojected: usize,
    /// True when it stopped at [`UpsampleOptions::max_inserted`] with circles left.
    pub capped: bool,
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
/// Inserting points only shrinks empty circles, so a point once done stays done. It ends
/// when every point is done.
///
/// The process is sequential, so the result depends on the seed only, not on the thread
/// count. Projections use `mls.domain`: the thesis's solver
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
    // Cells of about the final k-neighbourhood's radius: √(k/π) spacings of ~√3·bound.
    let cell = S::of_f64(bound * (3.0 * options.neighbours as f64 / std::f64::consts::PI).sqrt());
    let mut dynamic = DynamicIndex::from_points(points, cell)?;
    let mut out: Vec<Point3<S>> = points.to_vec();
    let mut inserted_normals = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut found = Vec::new();
    let mut near = Vec::new();
    let mut scratch = Scratch::default();
    let (mut steps, mut failed, mut capped) = (0, 0, false);
    while !active.is_empty() {
        if options
            .max_inserted
            .is_some_and(|m| out.len() - points.len() >= m)
        {
            capped = true;
            break;
        }
        steps += 1;
        let a = rng.random_range(0..active.len());
        let c = active[a];
        dynamic.knn(&out[c], options.neighbours, &mut found);
        near.clear();
        near.extend(found.iter().map(|nb| positions[nb.index]));
        let farthest = found.last().map_or(0.0, |nb| nb.dist2.as_f64().sqrt());
        // With fewer points than asked for, every point is a neighbour: nothing lies beyond.
        let reach = if found.len() < options.neighbours {
            2.0 * farthest
        } else {
            farthest
        };
        let circle = largest_empty_circle(&positions[c], &normals[c], &near, reach);
        let Some(circle) = circle.filter(|e| e.radius > bound) else {
            active.swap_remove(a);
            continue;
        };
        // The point must land inside the circle, seen along c's normal, so that the circle
        // shrinks: the projection moves it mostly along the normal.
        let projected =
            settle(&surface, of_f64(&circle.centre), tolerance, &mut scratch).filter(|p| {
                let d = to_f64(&p.point) - circle.centre;
                (d - normals[c] * normals[c].dot(&d)).norm() < circle.radius
            });
        let Some(p) = projected else {
            failed += 1;
            active.swap_remove(a);
            continue;
        };
        let id = dynamic.insert(p.point)?;
        debug_assert_eq!(id, out.len());
        out.push(p.point);
        positions.push(to_f64(&p.point));
        let n = nalgebra::Vector3::new(
            p.normal.x.as_f64(),
            p.normal.y.as_f64(),
            p.normal.z.as_f64(),
        );
        normals.push(n);
        inserted_normals.push(p.normal);
        active.push(id);
    }
    Ok(Upsampled {
        inserted: out.len() - points.len(),
        points: out,
        normals: inserted_normals,
        steps,
        failed,
        unprojected,
        capped,
    })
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
