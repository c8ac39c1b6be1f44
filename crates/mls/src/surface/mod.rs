//! The MLS projection operator P (section 2.2.1) and the differential quantities of its
//! local polynomial.

use nalgebra::Vector3 as V3;
use pss_core::{Point3, Real, SpatialIndex, Vector3, mean_spacing_with};

use crate::basis::{Degree, Polynomial};
use crate::domain::ReferenceDomain;
use crate::error::{MlsError, QueryPoint};
use crate::fit::FitOptions;
use crate::frame::Frame;
use crate::source::NeighbourSource;
use crate::weight::Weight;

mod gather;
mod many;
mod model;
pub use gather::Scratch;
use gather::gather_radius;
pub use many::{LocalView, PROGRESS_STEP, Progress};
use model::{LocalModel, curvature, point_and_normal};

/// The default neglect radius is this many mean spacings: 3.6 (see [`default_radius`]).
pub const DEFAULT_RADIUS_FACTOR: f64 = 3.6;

/// Neighbours per point in the mean spacing of [`default_radius`] (CGAL's choice).
pub const SPACING_NEIGHBOURS: usize = 6;

/// The default neglect (or support) radius of the weight for a cloud:
/// [`DEFAULT_RADIUS_FACTOR`] × the mean distance from each point to its
/// [`SPACING_NEIGHBOURS`] nearest others.
///
/// On a surface sampled at density ρ, the mean 6-neighbour distance s is ≈ 0.98/√ρ for
/// uniform random samples and ≈ 1.14/√ρ on a square grid, so a disc of radius 3.6·s holds
/// π(3.6 s)²ρ ≈ 38 to 52 points: within the 20–60 neighbours that MLS fits want. Build the
/// weight from it with [`crate::Gaussian::from_radius`] (h = radius/2.63) or
/// [`crate::CompactCubic::new`] (h = radius). `index` must be built over `points`.
pub fn default_radius<S: Real, I: SpatialIndex<S> + ?Sized>(
    points: &[Point3<S>],
    index: &I,
) -> Result<S, MlsError> {
    let spacing = mean_spacing_with(points, index, SPACING_NEIGHBOURS)
        .map(|s| s.as_f64())
        .filter(|s| *s > 0.0)
        .ok_or(MlsError::InvalidParameter {
            name: "point count",
            value: points.len().to_string(),
            reason: "the mean spacing needs at least two distinct points",
        })?;
    Ok(S::of_f64(DEFAULT_RADIUS_FACTOR * spacing))
}

/// The radius holding about `k` neighbours: the mean, over the points, of the distance to
/// the `k`-th nearest other point. A weight whose neglect distance it is
/// ([`crate::Gaussian::from_radius`]) sees about `k` points around each data point. `index`
/// must be built over `points`; fails for `k = 0` or fewer than `k + 1` points.
pub fn neighbour_radius<S: Real, I: SpatialIndex<S> + ?Sized>(
    points: &[Point3<S>],
    index: &I,
    k: usize,
) -> Result<S, MlsError> {
    if k == 0 || points.len() <= k {
        return Err(MlsError::InvalidParameter {
            name: "neighbour count",
            value: k.to_string(),
            reason: "must be at least 1 and below the point count",
        });
    }
    let mut found = Vec::with_capacity(k + 1);
    let mut total = 0.0;
    for p in points {
        // The point itself is the nearest, at distance 0.
        index.knn(p, k + 1, &mut found);
        total += found.last().map_or(0.0, |n| n.dist2.as_f64().sqrt());
    }
    Ok(S::of_f64(total / points.len() as f64))
}

/// Principal curvatures and directions, mean and Gaussian curvature of the MLS surface at
/// the projected point, from the polynomial's first and second derivatives at the origin.
///
/// Signs follow the surface normal: curvature is positive where the surface bends away from
/// the normal, so a sphere with outward normals has k1 = k2 = 1/R.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Curvature<S: Real> {
    /// The larger principal curvature.
    pub k1: S,
    /// The smaller principal curvature.
    pub k2: S,
    /// The unit principal direction of `k1`, tangent to the surface.
    pub d1: Vector3<S>,
    /// The unit principal direction of `k2`.
    pub d2: Vector3<S>,
    /// The mean curvature (k1 + k2)/2.
    pub mean: S,
    /// The Gaussian curvature k1·k2.
    pub gaussian: S,
}

/// How a projection went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics {
    /// Neighbours with non-zero weight in the polynomial fit.
    pub neighbours: usize,
    /// Iterations of the reference domain.
    pub iterations: usize,
    /// Whether the reference domain met its tolerance.
    pub converged: bool,
    /// The 1-norm condition number of the fit's scaled normal equations.
    pub condition: f64,
    /// The polynomial degree used: lower than asked only with
    /// [`FitOptions::degree_fallback`].
    pub degree: Degree,
}

/// The result of projecting a point r onto the MLS surface: the local model (frame and
/// polynomial, as PCL's `MLSResult`, for later stages to reuse) and what follows from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection<S: Real> {
    /// P(r) = q + g(0, 0)·n (section 2.2.1).
    pub point: Point3<S>,
    /// The unit surface normal at P(r), from the polynomial's gradient:
    /// (n − g_x u − g_y v)/‖·‖, oriented like the frame's normal.
    pub normal: Vector3<S>,
    /// The reference domain H: origin q, normal n, tangents u, v.
    pub frame: Frame<S>,
    /// The local polynomial g over the frame (Eq. 2.3).
    pub polynomial: Polynomial<S>,
    /// Curvature at P(r).
    pub curvature: Curvature<S>,
    /// How the projection went.
    pub diagnostics: Diagnostics,
}

/// The radius around a query beyond which no data point changes its projection under
/// `weight` and `domain`: the weight's radius plus the domain's full reach
/// ([`ReferenceDomain::reach`]) in units of h, with the gather's margin for rounding. A
/// computation over a tile's points gives the whole set's projection at every query of
/// the tile's core when its halo is at least this ([`pss_core::tiles`]).
pub fn support_radius<S: Real, W: Weight<S>, D: ReferenceDomain<S>>(weight: &W, domain: &D) -> f64 {
    gather_radius(weight, domain.reach())
}

/// The MLS surface of a point set: composes the points, a [`SpatialIndex`] over them, a
/// [`Weight`], a [`ReferenceDomain`] and a polynomial [`Degree`] into the projection
/// operator P of section 2.2.1.
///
/// Neighbours are gathered once per query, within the weight's radius plus the domain's
/// reach of r, through a [`NeighbourSource`]: exactly from the index by default
/// ([`crate::source::Exact`]), or from another source such as the hierarchical
/// [`crate::octree::Octree`] ([`MlsSurface::with_source`]). They are summed in the
/// source's (distance, index) order, or, for a domain that sums over every neighbour
/// (a direct one, [`SpeedPaths::direct`](crate::domain::SpeedPaths::direct)), in the
/// [`CellOrder`](pss_core::spatial::batch::CellOrder) of a grid of cells of the gather
/// radius where the batch's grid gathers them (and the octree's gather is sorted into it,
/// so that an opening of 0 gives the batch's
/// bits); a single query's exact gather takes the index's unordered answer
/// ([`SpatialIndex::radius_unordered`]: the kd-tree's visiting order, sorted for the other
/// indexes). So results are deterministic and independent of the thread count; for the
/// direct domains a single query and the batch sum the same terms in two orders, and agree
/// to rounding (a few units of 10⁻¹⁶ relative), not to the bit.
pub struct MlsSurface<'a, S: Real, I: SpatialIndex<S> + ?Sized, W: Weight<S>, D: ReferenceDomain<S>>
{
    points: &'a [Point3<S>],
    index: &'a I,
    source: Option<&'a dyn NeighbourSource<S>>,
    weight: W,
    domain: D,
    degree: Degree,
    fit: FitOptions,
}

impl<'a, S, I, W, D> MlsSurface<'a, S, I, W, D>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    /// The surface of `points`, with `index` built over exactly those points.
    ///
    /// Fails when a point is not finite, the index does not hold every point, or the weight
    /// rejects the point count.
    pub fn new(
        points: &'a [Point3<S>],
        index: &'a I,
        weight: W,
        domain: D,
        degree: Degree,
    ) -> Result<Self, MlsError> {
        if let Some(i) = points
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite_value()))
        {
            return Err(MlsError::NonFinite {
                what: "data point",
                at: QueryPoint {
                    index: Some(i),
                    position: to_f64(&points[i].coords).into(),
                },
            });
        }
        if index.len() != points.len() {
            return Err(MlsError::InvalidParameter {
                name: "spatial index",
                value: format!("{} points", index.len()),
                reason: "must be built over exactly the surface's points",
            });
        }
        weight.check(points.len())?;
        Ok(MlsSurface {
            points,
            index,
            source: None,
            weight,
            domain,
            degree,
            fit: FitOptions::default(),
        })
    }

    /// Gathers neighbourhoods from `source` instead of exactly from the index: the
    /// hierarchical [`crate::octree::Octree`] (section 2.2.4), say. Fails unless the
    /// source was built over as many points as the surface has.
    pub fn with_source(mut self, source: &'a dyn NeighbourSource<S>) -> Result<Self, MlsError> {
        if source.len() != self.points.len() {
            return Err(MlsError::InvalidParameter {
                name: "neighbour source",
                value: format!("{} points", source.len()),
                reason: "must be built over exactly the surface's points",
            });
        }
        self.source = Some(source);
        Ok(self)
    }

    /// Replaces the fit options (condition limit, degree fallback).
    pub fn with_fit_options(mut self, fit: FitOptions) -> Self {
        self.fit = fit;
        self
    }

    /// The weight.
    pub fn weight(&self) -> &W {
        &self.weight
    }

    /// The reference domain.
    pub fn domain(&self) -> &D {
        &self.domain
    }

    /// Projects `r` onto the surface (section 2.2.1).
    pub fn project(&self, r: &Point3<S>) -> Result<Projection<S>, MlsError> {
        self.project_with(r, None, None, &mut Scratch::default())
    }

    /// Projects `r`, with a normal known there: the thesis solver starts from it and every
    /// domain orients its plane along it.
    pub fn project_with_normal(
        &self,
        r: &Point3<S>,
        normal: &Vector3<S>,
    ) -> Result<Projection<S>, MlsError> {
        self.project_with(r, Some(normal), None, &mut Scratch::default())
    }

    /// Projects every query, in parallel (rayon), with an optional normal per query. The
    /// outer error is a length mismatch; each inner result names its query's index. The
    /// bits are the same at any thread count. [`MlsSurface::project_many`] keeping
    /// everything.
    #[allow(clippy::type_complexity)]
    pub fn project_all(
        &self,
        queries: &[Point3<S>],
        normals: Option<&[Vector3<S>]>,
    ) -> Result<Vec<Result<Projection<S>, MlsError>>, MlsError> {
        self.project_many(queries, normals, None, |m| m.projection())
    }

    /// Projects every query, in parallel (rayon), with an optional normal per query, and
    /// returns only the projected point and the surface normal of each: the lean batch
    /// projection (48 bytes a point in `f64` where [`Projection`] takes over 400). The outer
    /// error is a length mismatch; each inner result names its query's index. The bits are
    /// those of [`MlsSurface::project_all`], at any thread count.
    /// [`MlsSurface::project_many`] keeping [`LocalView::point_and_normal`].
    #[allow(clippy::type_complexity)]
    pub fn project_points(
        &self,
        queries: &[Point3<S>],
        normals: Option<&[Vector3<S>]>,
    ) -> Result<Vec<Result<(Point3<S>, Vector3<S>), MlsError>>, MlsError> {
        self.project_many(queries, normals, None, |m| m.point_and_normal())
    }

    /// Projects `r` with an optional normal, reusing `scratch`; `index` is the query's
    /// position in a batch, for error messages.
    pub fn project_with(
        &self,
        r: &Point3<S>,
        normal: Option<&Vector3<S>>,
        index: Option<usize>,
        scratch: &mut Scratch<S>,
    ) -> Result<Projection<S>, MlsError> {
        let m = self.local_model(r, normal, index, scratch, None)?;
        Ok(LocalView::new(&m).projection())
    }
}

/// Fails unless there is one normal per query.
fn check_normals<S: Real>(
    queries: &[Point3<S>],
    normals: Option<&[Vector3<S>]>,
) -> Result<(), MlsError> {
    match normals {
        Some(n) if n.len() != queries.len() => Err(MlsError::InvalidParameter {
            name: "normals",
            value: format!("{} for {} queries", n.len(), queries.len()),
            reason: "must have one normal per query",
        }),
        _ => Ok(()),
    }
}

fn to_f64<S: Real>(v: &Vector3<S>) -> V3<f64> {
    V3::new(v.x.as_f64(), v.y.as_f64(), v.z.as_f64())
}

fn of_f64<S: Real>(v: &V3<f64>) -> Vector3<S> {
    Vector3::new(S::of_f64(v.x), S::of_f64(v.y), S::of_f64(v.z))
}

#[cfg(test)]
mod tests {
    use super::many::unpermute;
    use super::*;
    use crate::basis::MAX_COEFFICIENTS;

    fn poly(c: &[(usize, f64)]) -> Polynomial<f64> {
        let mut coefficients = [0.0; MAX_COEFFICIENTS];
        for &(j, v) in c {
            coefficients[j] = v;
        }
        Polynomial {
            degree: Degree::new(2).unwrap(),
            coefficients,
        }
    }

    /// Every result lands at its query's position, for permutations with fixed points, many
    /// cycles, one long cycle, and none at all.
    #[test]
    fn unpermute_places_each_result_at_its_query() {
        use rand::SeedableRng;
        use rand::seq::SliceRandom;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for n in [0usize, 1, 2, 7, 100, 1000] {
            // A shuffle, the identity, and one n-cycle.
            let mut shuffled: Vec<usize> = (0..n).collect();
            shuffled.shuffle(&mut rng);
            let identity: Vec<usize> = (0..n).collect();
            let rotated: Vec<usize> = (0..n).map(|k| (k + 1) % n.max(1)).collect();
            for order in [shuffled, identity, rotated] {
                // results[k] is the query order[k]'s own result.
                let results: Vec<String> = order.iter().map(|i| format!("query {i}")).collect();
                let placed = unpermute(results, order);
                let want: Vec<String> = (0..n).map(|i| format!("query {i}")).collect();
                assert_eq!(placed, want);
            }
        }
    }

    #[test]
    fn curvature_of_a_saddle_and_a_tilted_cylinder() {
        let frame = Frame::new(nalgebra::Point3::origin(), V3::z());
        // g = −x²/2 + y²/4: bends away from +z along x (k = 1), towards it along y (−1/2).
        let k = curvature(&frame, &poly(&[(3, -0.5), (5, 0.25)]));
        assert!(
            (k.k1 - 1.0).abs() < 1e-14 && (k.k2 + 0.5).abs() < 1e-14,
            "{k:?}"
        );
        assert!((k.d1.x.abs() - 1.0).abs() < 1e-14 && (k.d2.y.abs() - 1.0).abs() < 1e-14);
        assert!((k.gaussian + 0.5).abs() < 1e-14 && (k.mean - 0.25).abs() < 1e-14);
        // A cylinder of radius 2 about the y axis, seen from a point where its slope along x
        // is 1 (45°): z = −√(4 − x²) shifted, at x0 = √2. The curvature is still 1/2.
        let x0 = 2f64.sqrt();
        let gx = x0 / (4.0 - x0 * x0).sqrt();
        let gxx = 4.0 / (4.0 - x0 * x0).powf(1.5);
        let k = curvature(&frame, &poly(&[(1, gx), (3, 0.5 * gxx)]));
        // The cylinder bends towards +z here, so its curvature is −1/2 with this sign rule.
        assert!((k.k2 + 0.5).abs() < 1e-13 && k.k1.abs() < 1e-13, "{k:?}");
        let t = k.d2;
        assert!((t.dot(&V3::new(1.0, 0.0, 1.0).normalize()).abs() - 1.0).abs() < 1e-13);
    }
}
