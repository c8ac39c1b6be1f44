//! Where the MLS sums get their terms (section 2.2.4): a [`NeighbourSource`] lists, for a
//! query r, the data within a radius of it as (position, multiplicity) pairs.
//!
//! [`Exact`] over any [`SpatialIndex`] gives each data point within the radius, with
//! multiplicity 1 (the thesis's first device, neglecting points beyond d_n). It is what
//! [`crate::MlsSurface`] uses unless [`crate::MlsSurface::with_source`] gives it another
//! source, such as the clustering [`crate::octree::Octree`] (the thesis's second device).
//! The surface multiplies each term's weight by its multiplicity, in every sum of the
//! reference domain (Eqs. 2.1–2.7) and of the fit (Eq. 2.3).

use nalgebra::Vector3 as V3;
use pss_core::{Neighbour, Point3, Real, SpatialIndex};

/// The terms gathered for one query: offsets p − r in `f64`, the data point index of each
/// (for per-point weights; a cluster gives one of its points), and multiplicities. Reused
/// from one query to the next, so that gathering allocates nothing once it has grown.
#[derive(Clone, Debug, Default)]
pub struct Gathered<S: Real> {
    neighbours: Vec<Neighbour<S>>,
    pub(crate) items: Vec<Item>,
    pub(crate) stack: Vec<u32>,
    offsets: Vec<V3<f64>>,
    indices: Vec<usize>,
    counts: Vec<f64>,
}

/// One gathered term, with its sort key (squared distance to r).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Item {
    pub(crate) key: f64,
    pub(crate) index: usize,
    pub(crate) count: f64,
    pub(crate) offset: V3<f64>,
}

impl<S: Real> Gathered<S> {
    /// Empties the lists.
    pub fn clear(&mut self) {
        self.offsets.clear();
        self.indices.clear();
        self.counts.clear();
    }

    /// Appends a term: offset p − r, the data point index for the weight, multiplicity.
    pub fn push(&mut self, offset: V3<f64>, index: usize, count: f64) {
        self.offsets.push(offset);
        self.indices.push(index);
        self.counts.push(count);
    }

    /// Appends single points (multiplicity 1): their offsets p − r and, in the same order,
    /// their data point indices (as many of each).
    pub fn extend_singles(
        &mut self,
        offsets: impl Iterator<Item = V3<f64>>,
        indices: impl Iterator<Item = usize>,
    ) {
        self.offsets.extend(offsets);
        self.indices.extend(indices);
        debug_assert_eq!(self.offsets.len(), self.indices.len());
        self.counts.resize(self.offsets.len(), 1.0);
    }

    /// The number of terms.
    pub fn len(&self) -> usize {
        self.offsets.len()
    }

    /// True when there are no terms.
    pub fn is_empty(&self) -> bool {
        self.offsets.is_empty()
    }

    /// The offsets p − r.
    pub fn offsets(&self) -> &[V3<f64>] {
        &self.offsets
    }

    /// The data point index of each term.
    pub fn indices(&self) -> &[usize] {
        &self.indices
    }

    /// The multiplicity of each term (1 for a single point).
    pub fn counts(&self) -> &[f64] {
        &self.counts
    }
}

/// A source of the terms of the MLS sums near a query point r (section 2.2.4).
///
/// Implemented by [`Exact`] over any [`SpatialIndex`] and by [`crate::octree::Octree`] (hierarchical);
/// plugged into the operator by [`crate::MlsSurface::with_source`]. Results must be
/// deterministic: the same query gives the same terms in the same order. Object safe: the
/// operator calls it once per query, through `dyn`.
pub trait NeighbourSource<S: Real>: Send + Sync {
    /// The number of data points the source was built over.
    fn len(&self) -> usize;

    /// True when the source holds no points.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes into `out` (cleared first) terms standing for every data point within
    /// `radius` of `r`, each exactly once, alone or in a cluster; `points` are the points
    /// the source was built over.
    fn gather(&self, points: &[Point3<S>], r: &Point3<S>, radius: f64, out: &mut Gathered<S>);
}

/// The exact source over a [`SpatialIndex`]: every data point within the radius, alone.
/// [`crate::MlsSurface`] gathers through this over its index unless given another source.
#[derive(Clone, Copy, Debug)]
pub struct Exact<'a, I: ?Sized>(pub &'a I);

impl<S: Real, I: SpatialIndex<S> + ?Sized> NeighbourSource<S> for Exact<'_, I> {
    fn len(&self) -> usize {
        self.0.len()
    }

    /// The points within `radius` (the index's predicate, in `S`), with multiplicity 1, in
    /// the index's (squared distance, index) order.
    fn gather(&self, points: &[Point3<S>], r: &Point3<S>, radius: f64, out: &mut Gathered<S>) {
        self.0.radius(r, S::of_f64(radius), &mut out.neighbours);
        Self::singles(points, r, out);
    }
}

impl<I: ?Sized> Exact<'_, I> {
    /// As [`NeighbourSource::gather`], in the index's unordered order
    /// ([`SpatialIndex::radius_unordered`]): for a domain that sums over every neighbour,
    /// where the order changes only the rounding.
    pub(crate) fn gather_unordered<S: Real>(
        &self,
        points: &[Point3<S>],
        r: &Point3<S>,
        radius: f64,
        out: &mut Gathered<S>,
    ) where
        I: SpatialIndex<S>,
    {
        self.0
            .radius_unordered(r, S::of_f64(radius), &mut out.neighbours);
        Self::singles(points, r, out);
    }

    /// The terms of the neighbours in `out.neighbours`, each alone, in their order.
    fn singles<S: Real>(points: &[Point3<S>], r: &Point3<S>, out: &mut Gathered<S>) {
        out.clear();
        let r64 = to_f64(r);
        for k in 0..out.neighbours.len() {
            let i = out.neighbours[k].index;
            out.push(to_f64(&points[i]) - r64, i, 1.0);
        }
    }
}

/// A point in `f64`.
pub(crate) fn to_f64<S: Real>(p: &Point3<S>) -> V3<f64> {
    V3::new(p.x.as_f64(), p.y.as_f64(), p.z.as_f64())
}
