//! Step 1's input, for one query: the neighbours of r gathered within the weight's radius
//! plus the domain's reach, from the exact index (through the batch's grid cursor where there
//! is one) or another [`NeighbourSource`], in the order the domain needs, and handed to the
//! model as a [`QueryNeighbourhood`] or, for a direct domain, as columns weighed at r.

use nalgebra::Vector3 as V3;
use pss_core::spatial::batch::{CellOrder, GridCursor};
use pss_core::{Point3, Real, SpatialIndex, Vector3};

use super::model::{FitBuffers, LocalModel, weigh_in_bulk};
use super::{MlsSurface, to_f64};
use crate::domain::{
    DirectPlane, OffsetColumns, QueryNeighbourhood, ReferenceDomain, weight_lanes_with,
};
use crate::error::{MlsError, QueryPoint};
use crate::source::{Exact, Gathered, NeighbourSource};
use crate::weight::Weight;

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

/// A weight times each gathered term's multiplicity: count·θ(d) for a cluster of `count`
/// points at one position (section 2.2.4), θ(d) itself for a single point. Its `index` is
/// the term's number in the gathered lists, mapped to the data point's index for the inner
/// weight.
pub(super) struct Counted<'g, W> {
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

/// The neighbours' radius around r for a domain reach of `reach`·h: the weight's radius
/// plus that reach, enlarged by a relative 1e-5 so that rounding of distances in S cannot
/// drop a point that is within the radius of q in f64.
pub(super) fn gather_radius<S: Real, W: Weight<S>>(weight: &W, reach: f64) -> f64 {
    let h = weight.h().as_f64();
    let radius = weight.radius().as_f64();
    (radius + reach * h) * (1.0 + 1e-5)
}

/// One query as the gather and the model see it: r, in `S` and in `f64`, its name for
/// errors, and the unit normal known there.
struct Query<'q, S: Real> {
    r: &'q Point3<S>,
    r64: V3<f64>,
    at: QueryPoint,
    hint: Option<V3<f64>>,
}

impl<'q, S: Real> Query<'q, S> {
    /// The query at `r` (the `index`-th of a batch) with the normal `normal` known there,
    /// normalised; fails where either is not finite or the normal is zero.
    fn new(
        r: &'q Point3<S>,
        normal: Option<&Vector3<S>>,
        index: Option<usize>,
    ) -> Result<Self, MlsError> {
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
        Ok(Query { r, r64, at, hint })
    }
}

/// How far one gather reaches: the radius around r it gathers within, and how far q may
/// move from r with every neighbour within the weight's radius of q gathered
/// ([`QueryNeighbourhood::covered`]).
struct Reach {
    gather: f64,
    covered: f64,
}

impl<S, I, W, D> MlsSurface<'_, S, I, W, D>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    /// The radius within which neighbours are gathered around r for a domain reach of
    /// `reach`·h: the weight's radius plus that reach, enlarged by a relative 1e-5 so that
    /// rounding of distances in S cannot drop a point that is within the radius of q in f64.
    pub(super) fn gather_radius(&self, reach: f64) -> f64 {
        gather_radius(&self.weight, reach)
    }

    /// The cell side of the batch's grid ([`Self::batch_in_cell_order`]) and of its
    /// [`CellOrder`]: the radius of the first gather ([`SpeedPaths::first_reach`](crate::domain::SpeedPaths::first_reach)), the one nearly every
    /// query takes, so that its block of 3 × 3 × 3 cells holds as few candidates as it can
    /// (cells of the thesis solver's full reach would be wider, and hold many more
    /// candidates); a query gathered again at the full reach takes a larger block.
    pub(super) fn batch_cell_size(&self) -> f64 {
        self.gather_radius(self.first_reach())
    }

    /// The reach of the first gather, in units of h: the domain's
    /// [`SpeedPaths::first_reach`](crate::domain::SpeedPaths::first_reach) where it has one (at most its full reach), its full reach
    /// otherwise.
    pub(super) fn first_reach(&self) -> f64 {
        let full = self.domain.reach();
        self.domain
            .speed_paths()
            .first_reach
            .map_or(full, |first| first.min(full))
    }

    /// Steps 1 and 2 of section 2.2.1 for `r`: gathers its neighbourhood, finds the
    /// reference plane and fits the polynomial over it, checking the domain's reach. With the
    /// exact gather, `cursor` (over a grid of the same points) stands in for the index.
    pub(super) fn local_model(
        &self,
        r: &Point3<S>,
        normal: Option<&Vector3<S>>,
        index: Option<usize>,
        scratch: &mut Scratch<S>,
        mut cursor: Option<&mut GridCursor<'_, S>>,
    ) -> Result<LocalModel, MlsError> {
        let query = Query::new(r, normal, index)?;
        // Gathered first within the domain's first reach, and again within its full reach
        // where the domain reports that q would leave the first (SpeedPaths::first_reach).
        let (first, full) = (self.first_reach(), self.domain.reach());
        let h = self.weight.h().as_f64();
        let reach = |reach: f64| Reach {
            gather: self.gather_radius(reach),
            covered: if reach < full {
                reach * h
            } else {
                f64::INFINITY
            },
        };
        match self.gather_and_model(&query, reach(first), scratch, cursor.as_deref_mut()) {
            Err(MlsError::Uncovered { .. }) if first < full => {
                self.gather_and_model(&query, reach(full), scratch, cursor)
            }
            result => result,
        }
    }

    /// [`Self::local_model`] with the neighbours gathered within `reach`: from the exact
    /// index or the surface's other source.
    ///
    /// A direct domain sums over every neighbour: it takes them in the grid's cell order
    /// where the cursor gives it without a sort, and from the octree sorted into it
    /// ([`SpeedPaths::direct`](crate::domain::SpeedPaths::direct)); one exact query takes
    /// the index's unordered answer: a sort there would cost the per-point users (the
    /// resamplers) 15–25% for bits that only the batch's rounding would match.
    fn gather_and_model(
        &self,
        query: &Query<'_, S>,
        reach: Reach,
        scratch: &mut Scratch<S>,
        cursor: Option<&mut GridCursor<'_, S>>,
    ) -> Result<LocalModel, MlsError> {
        let direct = self.domain.speed_paths().direct;
        match self.source {
            None => self.model_exact(query, reach, direct, scratch, cursor),
            Some(source) => self.model_from_source(source, query, reach, direct, scratch),
        }
    }

    /// The model over the exact gather: the data points within the gather radius, from the
    /// batch's grid `cursor` where there is one, from the index otherwise. A direct domain's
    /// neighbours go into columns weighed at r, in one bulk call; any other domain's are
    /// terms weighed by the surface's own weight.
    fn model_exact(
        &self,
        query: &Query<'_, S>,
        reach: Reach,
        direct: Option<&dyn DirectPlane>,
        scratch: &mut Scratch<S>,
        cursor: Option<&mut GridCursor<'_, S>>,
    ) -> Result<LocalModel, MlsError> {
        let (r, r64) = (query.r, query.r64);
        let Scratch {
            gathered,
            at_r,
            ids,
            fit,
            ..
        } = scratch;
        match cursor {
            // The terms of the exact gather, from the grid's equal neighbours.
            Some(cursor) => {
                let gather = S::of_f64(reach.gather);
                if direct.is_some() {
                    let found = cursor.radius_view_in_cell_order(r, gather);
                    at_r.set_gathered(found.order(), found.held_coordinates(), &r64);
                    let held = found.held_indices();
                    ids.clear();
                    ids.extend(found.order().iter().map(|&at| held[at]));
                } else {
                    let found = cursor.radius_view(r, gather);
                    gathered.clear();
                    gathered.extend_singles(
                        found.positions().map(|p| to_f64(&p.coords) - r64),
                        found.indices(),
                    );
                }
            }
            None => {
                let exact = Exact(self.index);
                if direct.is_some() {
                    exact.gather_unordered(self.points, r, reach.gather, gathered);
                    at_r.set_offsets(gathered.offsets(), &V3::zeros());
                    ids.clear();
                    ids.extend_from_slice(gathered.indices());
                } else {
                    exact.gather(self.points, r, reach.gather, gathered);
                }
            }
        }
        let Some(direct) = direct else {
            // Single points only: the weight as it is, indexed by data point, and the fit's
            // weights at q in one call.
            let hood = self.hood(query, &reach, gathered.offsets(), gathered.indices());
            let batch = Some(gathered.indices());
            return self.model_in(&hood, &self.weight, r64, batch, fit);
        };
        // A direct domain weighs from r: the weights there, computed once, serve every sum
        // that asks for them (the plane's and, for q = r, the fit's).
        let radius = self.weight.radius().as_f64();
        let r2 = radius * radius;
        let weigh = |d2: &[f64], out: &mut Vec<[f64; 2]>| {
            weigh_in_bulk(&self.weight, d2, ids, r2, out);
        };
        self.direct_model(direct, at_r, query.at, query.hint, r64, weigh, fit)
    }

    /// The model over the terms of `source` (clusters with their multiplicities, say), each
    /// weighed by the surface's weight times its multiplicity ([`Counted`]); for a direct
    /// domain in the grid's cell order, so that an exact source gives the batch's bits.
    fn model_from_source(
        &self,
        source: &dyn NeighbourSource<S>,
        query: &Query<'_, S>,
        reach: Reach,
        direct: Option<&dyn DirectPlane>,
        scratch: &mut Scratch<S>,
    ) -> Result<LocalModel, MlsError> {
        let Scratch {
            gathered,
            spare,
            order,
            terms,
            at_r,
            fit,
            ..
        } = scratch;
        source.gather(self.points, query.r, reach.gather, gathered);
        if direct.is_some() {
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
            // The terms in columns, weighed one by one, the same bits as the batch's bulk
            // evaluation.
            let radius = self.weight.radius().as_f64();
            let r2 = radius * radius;
            let weigh = |d2: &[f64], out: &mut Vec<[f64; 2]>| {
                weight_lanes_with(d2, r2, out, |k, d| weight.eval(S::of_f64(d), k).0.as_f64());
            };
            at_r.set_offsets(gathered.offsets(), &V3::zeros());
            return self.direct_model(direct, at_r, query.at, query.hint, query.r64, weigh, fit);
        }
        let hood = self.hood(query, &reach, gathered.offsets(), &terms[..count]);
        self.model_in(&hood, &weight, query.r64, None, fit)
    }

    /// The neighbourhood a domain sees for `query`: `offsets` p_i − r with the weight's
    /// `indices`, what `reach` covers, and the weight's scales.
    fn hood<'h>(
        &self,
        query: &Query<'_, S>,
        reach: &Reach,
        offsets: &'h [V3<f64>],
        indices: &'h [usize],
    ) -> QueryNeighbourhood<'h> {
        QueryNeighbourhood {
            at: query.at,
            offsets,
            indices,
            hint: query.hint,
            h: self.weight.h().as_f64(),
            radius: self.weight.radius().as_f64(),
            covered: reach.covered,
        }
    }

    /// Reorders the terms of a [`NeighbourSource`]'s gather into the [`CellOrder`] of the
    /// batch's grid (cells of the gather radius, [`Self::batch`]), through `spare` and the
    /// key buffer `order`: the order in which its cursor finds them, so that a domain that
    /// does not need the distance order sums the same terms in the same order as the batch
    /// (the octree at an opening of 0 gives its bits). A cluster is keyed by the point whose index it
    /// carries. Where no grid of that size exists the terms stay as they are: no gather then
    /// uses one.
    pub(super) fn sort_into_cell_order(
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
}
