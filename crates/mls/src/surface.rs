//! The MLS projection operator P (section 2.2.1) and the differential quantities of its
//! local polynomial.

use nalgebra::Vector3 as V3;
use pss_core::spatial::{CellOrder, GridCursor, UniformGrid};
use pss_core::{Point3, Real, SpatialIndex, Vector3, mean_spacing_with};
use rayon::prelude::*;

use crate::basis::{Degree, Polynomial};
use crate::domain::{
    DirectPlane, OffsetColumns, QueryNeighbourhood, ReferenceDomain, ReferencePlane,
    weight_lanes_with,
};
use crate::error::{MlsError, QueryPoint};
use crate::fit::{Fit, FitOptions, SampleColumns, fit_columns};
use crate::frame::Frame;
use crate::source::{Exact, Gathered, NeighbourSource};
use crate::weight::{Weight, weights_within};

mod many;
pub use many::{LocalView, PROGRESS_STEP, Progress};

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

/// Per-thread buffers of a projection, reused from one point to the next so that the hot
/// path allocates nothing once they have grown.
#[derive(Clone, Debug, Default)]
pub struct Scratch<S: Real> {
    gathered: Gathered<S>,
    /// The terms of `gathered` reordered by [`MlsSurface::sort_into_cell_order`], and their
    /// (cell-order key, term number).
    spare: Gathered<S>,
    order: Vec<(([i64; 3], usize), usize)>,
    /// 0, 1, 2, …: the term numbers the domain passes to [`Counted`] for a source other
    /// than the exact one.
    terms: Vec<usize>,
    /// The offsets of the gathered points and their θ at r (0 beyond the radius), in
    /// columns, and their data point indices, for a direct domain.
    at_r: OffsetColumns,
    ids: Vec<usize>,
    fit: FitBuffers,
}

/// The buffers of a fit: the offsets from q and weights at q of its samples where they are
/// not those at r ([`MlsSurface::fit_model`]), the weights at q alone where the offsets
/// are those at r, and the samples in columns.
#[derive(Clone, Debug, Default)]
struct FitBuffers {
    at_q: OffsetColumns,
    dist2: Vec<f64>,
    weights: Vec<[f64; 2]>,
    columns: SampleColumns,
}

/// A weight times each gathered term's multiplicity: count·θ(d) for a cluster of `count`
/// points at one position (section 2.2.4), θ(d) itself for a single point. Its `index` is
/// the term's number in the gathered lists, mapped to the data point's index for the inner
/// weight.
struct Counted<'g, W> {
    weight: &'g W,
    indices: &'g [usize],
    counts: &'g [f64],
}

impl<S: Real, W: Weight<S>> Weight<S> for Counted<'_, W> {
    fn h(&self) -> S {
        self.weight.h()
    }
    fn radius(&self) -> S {
        self.weight.radius()
    }
    #[inline]
    fn eval(&self, d2: S, term: usize) -> (S, S) {
        let (w, dw) = self.weight.eval(d2, self.indices[term]);
        let count = self.counts[term];
        if count == 1.0 {
            (w, dw)
        } else {
            let c = S::of_f64(count);
            (w * c, dw * c)
        }
    }
}

/// What [`MlsSurface::model_in`] needs to evaluate the fit's weights in bulk: the data
/// point index of each neighbour.
type Batch<'b> = &'b [usize];

/// The local model found for one query: the domain's plane, the frame on it and the fit.
struct LocalModel {
    plane: ReferencePlane,
    frame: Frame<f64>,
    fit: Fit,
    neighbours: usize,
}

/// The radius around a query beyond which no data point changes its projection under
/// `weight` and `domain`: the weight's radius plus the domain's full reach
/// ([`ReferenceDomain::reach`]) in units of h, with the gather's margin for rounding. A
/// computation over a tile's points gives the whole set's projection at every query of
/// the tile's core when its halo is at least this ([`pss_core::tiles`]).
pub fn support_radius<S: Real, W: Weight<S>, D: ReferenceDomain<S>>(weight: &W, domain: &D) -> f64 {
    gather_radius(weight, domain.reach())
}

/// The neighbours' radius around r for a domain reach of `reach`·h: the weight's radius
/// plus that reach, enlarged by a relative 1e-5 so that rounding of distances in S cannot
/// drop a point that is within the radius of q in f64.
fn gather_radius<S: Real, W: Weight<S>>(weight: &W, reach: f64) -> f64 {
    let h = weight.h().as_f64();
    let radius = weight.radius().as_f64();
    (radius + reach * h) * (1.0 + 1e-5)
}

/// The MLS surface of a point set: composes the points, a [`SpatialIndex`] over them, a
/// [`Weight`], a [`ReferenceDomain`] and a polynomial [`Degree`] into the projection
/// operator P of section 2.2.1.
///
/// Neighbours are gathered once per query, within the weight's radius plus the domain's
/// reach of r, through a [`NeighbourSource`]: exactly from the index by default
/// ([`Exact`]), or from another source such as the hierarchical
/// [`crate::octree::Octree`] ([`MlsSurface::with_source`]). They are summed in the
/// source's (distance, index) order, or, for a domain that sums over every neighbour
/// (a direct one, [`SpeedPaths::direct`](crate::domain::SpeedPaths::direct)), in the
/// [`CellOrder`] of a grid of cells of the gather radius where the batch's grid gathers
/// them (and the octree's gather is sorted into it, so that θ = 0 gives the batch's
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

    /// `f(scratch, cursor, i)` for every query `i`, in parallel (rayon), in the order the
    /// batch takes them, and that order (`results[k]` is query `order[k]`'s), or `None`
    /// where it is the queries' own.
    ///
    /// With the exact gather from a complete index ([`SpatialIndex::is_complete`]: not a
    /// view that hides points), the queries are taken cell by cell of a [`UniformGrid`] over
    /// the points, with cells as large as the gather radius, through a [`GridCursor`] per
    /// worker: the candidates of one block of 3 × 3 × 3 cells serve every query of its
    /// middle cell (the thesis's grid, section 2.2.4), where a tree query per point costs a
    /// descent each. The cursor returns the index's own neighbours, in its order to the bit
    /// or, for a domain that does not need that order, in the grid's [`CellOrder`] (the
    /// order it holds them in, with no sort); so the results are those of the per-query
    /// path (to the bit, or for the direct domains to rounding), whatever the order or
    /// thread count. Another source, or a grid that cannot be built (a radius far too
    /// small for the points' extent), takes the queries one by one through the source, in
    /// their order. The grid is dropped on return.
    #[allow(clippy::type_complexity)]
    fn batch_in_cell_order<T: Send>(
        &self,
        queries: &[Point3<S>],
        f: impl Fn(&mut Scratch<S>, Option<&mut GridCursor<'_, S>>, usize) -> T + Sync,
    ) -> (Vec<T>, Option<Vec<usize>>) {
        let grid = match self.source {
            None if self.index.is_complete() => {
                UniformGrid::new(self.points, S::of_f64(self.batch_cell_size())).ok()
            }
            _ => None,
        };
        let Some(grid) = grid else {
            let results = (0..queries.len())
                .into_par_iter()
                .map_init(Scratch::default, |scratch, i| f(scratch, None, i))
                .collect();
            return (results, None);
        };
        // The queries sorted by (cell, index): where they are the surface's own points (the
        // same slice), the grid's order of its points is that order already.
        let order: Vec<usize> = if std::ptr::eq(queries, self.points) {
            grid.ids().to_vec()
        } else {
            let mut keyed: Vec<([i64; 3], usize)> = queries
                .iter()
                .enumerate()
                .map(|(i, q)| (grid.cell_key(q).unwrap_or([i64::MAX; 3]), i))
                .collect();
            keyed.sort_unstable();
            keyed.iter().map(|&(_, i)| i).collect()
        };
        let results = order
            .par_iter()
            .map_init(
                || (Scratch::default(), grid.cursor()),
                |(scratch, cursor), &i| f(scratch, Some(cursor), i),
            )
            .collect();
        (results, Some(order))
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

    /// The radius within which neighbours are gathered around r for a domain reach of
    /// `reach`·h: the weight's radius plus that reach, enlarged by a relative 1e-5 so that
    /// rounding of distances in S cannot drop a point that is within the radius of q in f64.
    fn gather_radius(&self, reach: f64) -> f64 {
        gather_radius(&self.weight, reach)
    }

    /// The cell side of the batch's grid ([`Self::batch_in_cell_order`]) and of its
    /// [`CellOrder`]: the radius of the first gather ([`SpeedPaths::first_reach`](crate::domain::SpeedPaths::first_reach)), the one nearly every
    /// query takes, so that its block of 3 × 3 × 3 cells holds as few candidates as it can
    /// (cells of the thesis solver's full reach would be wider, and hold many more
    /// candidates); a query gathered again at the full reach takes a larger block.
    fn batch_cell_size(&self) -> f64 {
        self.gather_radius(self.first_reach())
    }

    /// The reach of the first gather, in units of h: the domain's
    /// [`SpeedPaths::first_reach`](crate::domain::SpeedPaths::first_reach) where it has one (at most its full reach), its full reach
    /// otherwise.
    fn first_reach(&self) -> f64 {
        let full = self.domain.reach();
        self.domain
            .speed_paths()
            .first_reach
            .map_or(full, |first| first.min(full))
    }

    /// Steps 1 and 2 of section 2.2.1 for `r`: gathers its neighbourhood, finds the
    /// reference plane and fits the polynomial over it, checking the domain's reach. With the
    /// exact gather, `cursor` (over a grid of the same points) stands in for the index.
    fn local_model(
        &self,
        r: &Point3<S>,
        normal: Option<&Vector3<S>>,
        index: Option<usize>,
        scratch: &mut Scratch<S>,
        cursor: Option<&mut GridCursor<'_, S>>,
    ) -> Result<LocalModel, MlsError> {
        let r64 = to_f64(&r.coords);
        let at = QueryPoint {
            index,
            position: r64.into(),
        };
        if !r64.iter().all(|c| c.is_finite()) {
            return Err(MlsError::NonFinite {
                what: "query point",
                at,
            });
        }
        let hint = match normal {
            Some(n) => {
                let n = to_f64(n);
                let len = n.norm();
                if !(len.is_finite() && len > 0.0) {
                    return Err(MlsError::NonFinite { what: "normal", at });
                }
                Some(n / len)
            }
            None => None,
        };
        // Gathered first within the domain's first reach, and again within its full reach
        // where the domain reports that q would leave the first (SpeedPaths::first_reach).
        let (first, full) = (self.first_reach(), self.domain.reach());
        let mut cursor = cursor;
        let mut gather = |reach: f64, cursor: Option<&mut GridCursor<'_, S>>| {
            self.gather_and_model(r, r64, at, hint, reach, reach < full, scratch, cursor)
        };
        match gather(first, cursor.as_deref_mut()) {
            Err(MlsError::Uncovered { .. }) if first < full => gather(full, cursor),
            result => result,
        }
    }

    /// [`Self::local_model`] with neighbours gathered within the weight's radius plus
    /// `reach`·h of r; `partial` where that is less than the domain's full reach.
    #[allow(clippy::too_many_arguments)]
    fn gather_and_model(
        &self,
        r: &Point3<S>,
        r64: V3<f64>,
        at: QueryPoint,
        hint: Option<V3<f64>>,
        reach: f64,
        partial: bool,
        scratch: &mut Scratch<S>,
        cursor: Option<&mut GridCursor<'_, S>>,
    ) -> Result<LocalModel, MlsError> {
        let h = self.weight.h().as_f64();
        let radius = self.weight.radius().as_f64();
        let gather = self.gather_radius(reach);
        let covered = if partial { reach * h } else { f64::INFINITY };
        // A direct domain sums over every neighbour: it takes them in the grid's cell order
        // where the cursor gives it without a sort, and from the octree sorted into it
        // (SpeedPaths::direct); one exact query takes the index's unordered answer: a sort
        // there would cost the per-point users (the resamplers) 15–25% for bits that only
        // the batch's rounding would match.
        let direct = self.domain.speed_paths().direct;
        let cell_order = direct.is_some();
        let Scratch {
            gathered,
            spare,
            order,
            terms,
            at_r,
            ids,
            fit,
        } = scratch;
        let hood = |offsets, indices| QueryNeighbourhood {
            at,
            offsets,
            indices,
            hint,
            h,
            radius,
            covered,
        };
        match self.source {
            None => {
                // A direct domain weighs from r: its neighbours go into columns for its sums;
                // any other takes them as terms.
                match cursor {
                    // The terms of the exact gather, from the grid's equal neighbours.
                    Some(cursor) => {
                        let found = if cell_order {
                            cursor.radius_view_in_cell_order(r, S::of_f64(gather))
                        } else {
                            cursor.radius_view(r, S::of_f64(gather))
                        };
                        if direct.is_some() {
                            at_r.set_gathered(found.order(), found.held_coordinates(), &r64);
                            let held = found.held_indices();
                            ids.clear();
                            ids.extend(found.order().iter().map(|&at| held[at]));
                        } else {
                            gathered.clear();
                            gathered.extend_singles(
                                found.positions().map(|p| to_f64(&p.coords) - r64),
                                found.indices(),
                            );
                        }
                    }
                    None => {
                        if cell_order {
                            Exact(self.index).gather_unordered(self.points, r, gather, gathered);
                        } else {
                            Exact(self.index).gather(self.points, r, gather, gathered);
                        }
                        if direct.is_some() {
                            at_r.set_offsets(gathered.offsets(), &V3::zeros());
                            ids.clear();
                            ids.extend_from_slice(gathered.indices());
                        }
                    }
                }
                let Some(direct) = direct else {
                    // Single points only: the weight as it is, indexed by data point, and
                    // the fit's weights at q in one call.
                    let hood = hood(gathered.offsets(), gathered.indices());
                    let batch = Some(gathered.indices());
                    return self.model_in(&hood, &self.weight, r64, batch, fit);
                };
                // A direct domain weighs from r: the weights there, computed once, serve
                // every sum that asks for them (the plane's and, for q = r, the fit's).
                let r2 = radius * radius;
                let weigh = |d2: &[f64], out: &mut Vec<[f64; 2]>| {
                    weigh_in_bulk(&self.weight, d2, ids, r2, out);
                };
                self.direct_model(direct, at_r, at, hint, r64, weigh, fit)
            }
            Some(source) => {
                source.gather(self.points, r, gather, gathered);
                if cell_order {
                    self.sort_into_cell_order(gathered, spare, order);
                }
                let count = gathered.len();
                if terms.len() < count {
                    terms.extend(terms.len()..count);
                }
                let weight = Counted {
                    weight: &self.weight,
                    indices: gathered.indices(),
                    counts: gathered.counts(),
                };
                if let Some(direct) = direct {
                    // A direct domain: the terms in columns, weighed one by one, the same
                    // bits as the batch's bulk evaluation.
                    let r2 = radius * radius;
                    let weigh = |d2: &[f64], out: &mut Vec<[f64; 2]>| {
                        weight_lanes_with(d2, r2, out, |k, d| {
                            weight.eval(S::of_f64(d), k).0.as_f64()
                        });
                    };
                    at_r.set_offsets(gathered.offsets(), &V3::zeros());
                    return self.direct_model(direct, at_r, at, hint, r64, weigh, fit);
                }
                self.model_in(
                    &hood(gathered.offsets(), &terms[..count]),
                    &weight,
                    r64,
                    None,
                    fit,
                )
            }
        }
    }

    /// Reorders the terms of a [`NeighbourSource`]'s gather into the [`CellOrder`] of the
    /// batch's grid (cells of the gather radius, [`Self::batch`]), through `spare` and the
    /// key buffer `order`: the order in which its cursor finds them, so that a domain that
    /// does not need the distance order sums the same terms in the same order as the batch
    /// (the octree at θ = 0 gives its bits). A cluster is keyed by the point whose index it
    /// carries. Where no grid of that size exists the terms stay as they are: no gather then
    /// uses one.
    fn sort_into_cell_order(
        &self,
        gathered: &mut Gathered<S>,
        spare: &mut Gathered<S>,
        order: &mut Vec<(([i64; 3], usize), usize)>,
    ) {
        let Ok(cells) = CellOrder::new(S::of_f64(self.batch_cell_size())) else {
            return;
        };
        order.clear();
        order.extend(
            gathered
                .indices()
                .iter()
                .enumerate()
                .map(|(k, &i)| (cells.key(&self.points[i], i), k)),
        );
        order.sort_unstable();
        spare.clear();
        let (offsets, indices, counts) =
            (gathered.offsets(), gathered.indices(), gathered.counts());
        for &(_, k) in order.iter() {
            spare.push(offsets[k], indices[k], counts[k]);
        }
        std::mem::swap(gathered, spare);
    }

    /// The plane, frame and fit for the neighbourhood `hood` of r (at `r64`) under `weight`,
    /// with the domain's reach checked.
    ///
    /// `batch` carries the data point index of each neighbour where `weight` is the surface's
    /// own weight at those points: the fit's weights at a q other than r are then evaluated
    /// in one bulk call ([`Weight::in_bulk`]), the same bits as one by one.
    fn model_in<V: Weight<S>>(
        &self,
        hood: &QueryNeighbourhood<'_>,
        weight: &V,
        r64: V3<f64>,
        batch: Option<Batch<'_>>,
        buffers: &mut FitBuffers,
    ) -> Result<LocalModel, MlsError> {
        let plane = self.domain.find(hood, weight)?;
        self.fit_model(hood, plane, weight, r64, batch, buffers)
    }

    /// The frame and fit on `plane` for the neighbourhood `hood` of r (at `r64`) under
    /// `weight`, with the domain's reach checked; `batch` as for [`Self::model_in`]. The
    /// samples' offsets from q and weights at q go into columns first.
    fn fit_model<V: Weight<S>>(
        &self,
        hood: &QueryNeighbourhood<'_>,
        plane: ReferencePlane,
        weight: &V,
        r64: V3<f64>,
        batch: Option<Batch<'_>>,
        buffers: &mut FitBuffers,
    ) -> Result<LocalModel, MlsError> {
        let FitBuffers { at_q, columns, .. } = buffers;
        let offset = plane.offset;
        at_q.set_offsets(hood.offsets, &offset);
        match batch {
            Some(data) if offset != V3::zeros() => {
                let r2 = hood.radius * hood.radius;
                at_q.weigh(|d2, out| weigh_in_bulk(&self.weight, d2, data, r2, out));
            }
            _ => at_q.set_weights(|k| hood.weight_at(weight, k, &(hood.offsets[k] - offset)).1),
        }
        let frame = Frame::new(nalgebra::Point3::from(r64 + offset), plane.normal);
        columns.fill(&frame, hood.h, at_q, &V3::zeros(), None);
        self.solve_model(plane, frame, columns, r64, hood.at, hood.radius)
    }

    /// The model of the direct domain `direct` for the neighbours `at_r` of r (at `r64`):
    /// `weigh(d², out)` writes the weights at the squared distances d² (one per neighbour,
    /// zero beyond the radius) two a pair into `out`, for those at r and, where q ≠ r, at q.
    #[allow(clippy::too_many_arguments)]
    fn direct_model(
        &self,
        direct: &dyn DirectPlane,
        at_r: &mut OffsetColumns,
        at: QueryPoint,
        hint: Option<V3<f64>>,
        r64: V3<f64>,
        mut weigh: impl FnMut(&[f64], &mut Vec<[f64; 2]>),
        buffers: &mut FitBuffers,
    ) -> Result<LocalModel, MlsError> {
        at_r.weigh(&mut weigh);
        let plane = direct.plane(at_r, hint.as_ref(), at)?;
        let FitBuffers {
            dist2: d2,
            weights,
            columns,
            ..
        } = buffers;
        let (h, radius) = (self.weight.h().as_f64(), self.weight.radius().as_f64());
        let offset = plane.offset;
        let frame = Frame::new(nalgebra::Point3::from(r64 + offset), plane.normal);
        if offset == V3::zeros() {
            columns.fill(&frame, h, at_r, &offset, None);
        } else {
            at_r.norms_squared(&offset, d2);
            weigh(d2, weights);
            columns.fill(&frame, h, at_r, &offset, Some(weights));
        }
        self.solve_model(plane, frame, columns, r64, at, radius)
    }

    /// The fit of `columns` on `plane` (frame `frame`), with the domain's reach checked.
    fn solve_model(
        &self,
        plane: ReferencePlane,
        frame: Frame<f64>,
        columns: &mut SampleColumns,
        r64: V3<f64>,
        at: QueryPoint,
        radius: f64,
    ) -> Result<LocalModel, MlsError> {
        let h = self.weight.h().as_f64();
        let neighbours = columns.live();
        let fit = fit_columns(columns, self.degree, h, &self.fit, at)?;
        let m = LocalModel {
            plane,
            frame,
            fit,
            neighbours,
        };
        // A domain that states no limit weighs from r, so its fit holds data only within the
        // weight's radius of r: a projection beyond that radius extrapolates the polynomial
        // outside its data (a nearly ill-conditioned fit can send it anywhere) and is
        // reported, not returned.
        let limit = self
            .domain
            .max_displacement()
            .map_or(radius, |limit| limit * h);
        let distance = (projected_point(&m).coords - r64).norm();
        if distance > limit {
            return Err(MlsError::OutOfReach {
                at,
                distance,
                limit,
            });
        }
        Ok(m)
    }
}

/// [`super::domain::QueryNeighbourhood::weight_at`] in bulk: the weights θ of the data points
/// `ids` at the squared distances `d2`, two a pair into `out`, in one
/// bulk call ([`Weight::in_bulk`]: a loop that vectorises for the Gaussian), zero beyond
/// `r2`; an odd count gets a zero lane.
fn weigh_in_bulk<S: Real, W: Weight<S>>(
    weight: &W,
    d2: &[f64],
    ids: &[usize],
    r2: f64,
    out: &mut Vec<[f64; 2]>,
) {
    let n = d2.len().min(ids.len());
    // Resized, not cleared: weights_within overwrites every value it is given, and the
    // odd count's last lane is set here.
    out.resize(n.div_ceil(2), [0.0; 2]);
    let flat = out.as_flattened_mut();
    weights_within(weight, &d2[..n], &ids[..n], r2, &mut flat[..n]);
    if let Some(pad) = flat.get_mut(n) {
        *pad = 0.0;
    }
}

/// `results[k]` belongs at `order[k]` (a permutation): moves each there, in place, one
/// cycle of the permutation at a time. Each cycle's positions are listed first, walking
/// `order` alone (8 bytes a step, where the results are 80 or more), and the results then move
/// along it by swaps with its first position, whose addresses are all known before any
/// moves, so the random accesses overlap instead of waiting on each other in turn.
fn unpermute<T>(mut results: Vec<T>, mut order: Vec<usize>) -> Vec<T> {
    let mut cycle = Vec::new();
    for start in 0..results.len() {
        if order[start] == start {
            continue;
        }
        cycle.clear();
        let mut k = start;
        loop {
            cycle.push(k);
            let next = order[k];
            // Marks k as placed.
            order[k] = k;
            if next == start {
                break;
            }
            k = next;
        }
        // The result at cycle[i] belongs at cycle[i + 1] (cycle[0] after the last): swapping
        // each of them in turn with the first position leaves every one where it belongs.
        for &at in &cycle[1..] {
            results.swap(start, at);
        }
    }
    results
}

/// P(r) = q + g(0, 0)·n.
fn projected_point(m: &LocalModel) -> nalgebra::Point3<f64> {
    m.frame.origin + m.frame.normal * m.fit.polynomial.coefficients[0]
}

/// P(r) and the surface normal there, (n − g_x u − g_y v)/‖·‖.
fn point_and_normal(m: &LocalModel) -> (nalgebra::Point3<f64>, V3<f64>) {
    let (f, c) = (&m.frame, &m.fit.polynomial.coefficients);
    let normal = (f.normal - f.u * c[1] - f.v * c[2]).normalize();
    (projected_point(m), normal)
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

/// Curvature of the height field z = g(x, y) over `frame` at the origin: the principal
/// curvatures are the eigenvalues of the shape operator I⁻¹·II, with the first fundamental
/// form I = [[1 + g_x², g_x g_y], [g_x g_y, 1 + g_y²]] and the second II = Hess(g)/√(1 + g_x²
/// + g_y²), solved as the symmetric problem L⁻¹ II L⁻ᵀ with I = L Lᵀ (Cholesky).
fn curvature(frame: &Frame<f64>, g: &Polynomial<f64>) -> Curvature<f64> {
    let [gx, gy] = g.gradient(0.0, 0.0);
    let [[gxx, gxy], [_, gyy]] = g.hessian(0.0, 0.0);
    let w = (1.0 + gx * gx + gy * gy).sqrt();
    // II with the sign flipped, so that bending away from the normal is positive.
    let (l, m, n) = (-gxx / w, -gxy / w, -gyy / w);
    let l11 = (1.0 + gx * gx).sqrt();
    let l21 = gx * gy / l11;
    let l22 = (1.0 + gy * gy - l21 * l21).sqrt();
    // A = L⁻¹ II L⁻ᵀ, with L = [[l11, 0], [l21, l22]].
    let b11 = l / l11;
    let b21 = (m - l21 * b11) / l22;
    let b12 = m / l11;
    let b22 = (n - l21 * b12) / l22;
    let a11 = b11 / l11;
    let a12 = (b12 - l21 * a11) / l22;
    let a22 = (b22 - l21 * b21 / l11) / l22;
    // The eigen-decomposition of the symmetric 2 × 2 matrix [[a11, a12], [a12, a22]].
    let mean = 0.5 * (a11 + a22);
    let rad = (0.5 * (a11 - a22)).hypot(a12);
    let angle = 0.5 * (2.0 * a12).atan2(a11 - a22);
    let (s, c) = angle.sin_cos();
    // Back to parameter space, w = L⁻ᵀ w', then to 3-space tangents (u + g_x n, v + g_y n).
    let direction = |w0: f64, w1: f64| {
        let p1 = w1 / l22;
        let p0 = (w0 - l21 * p1) / l11;
        (frame.u * p0 + frame.v * p1 + frame.normal * (gx * p0 + gy * p1)).normalize()
    };
    let (k1, k2) = (mean + rad, mean - rad);
    Curvature {
        k1,
        k2,
        d1: direction(c, s),
        d2: direction(-s, c),
        mean: 0.5 * (k1 + k2),
        gaussian: k1 * k2,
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
