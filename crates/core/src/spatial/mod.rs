//! Spatial indexes: radius and k-nearest-neighbour queries over a fixed or changing point set.
//!
//! Every index answers the same two queries through [`SpatialIndex`], with the same
//! semantics, so algorithms are written once and the index is a choice:
//!
//! - [`KdTreeIndex`]: a kd-tree (kiddo), the general default;
//! - [`UniformGrid`]: the thesis's regular grid (section 2.2.4), cell size 2·d_n;
//! - [`BruteForce`]: a linear scan, the reference in tests;
//! - [`DynamicIndex`]: supports insertion and removal, for resampling.
//!
//! ## Semantics shared by every index
//!
//! - A radius query returns every indexed point `p` with `‖p − q‖² ≤ r²`, the squared distance
//!   computed in `S` as `(p − q).norm_squared()`. All indexes use this one predicate, so they
//!   return the same sets, bit for bit.
//! - A k-nearest query returns the `k` smallest points under the order (squared distance,
//!   index); ties at the k-th distance are broken by the smaller index.
//! - Results are written into the caller's buffer (cleared first), sorted by (squared
//!   distance, index): a deterministic order, whatever the index or the thread count.
//! - A query point that is not finite, a negative or NaN radius, or `k = 0` gives an empty
//!   result; nothing panics.

mod brute;
mod dynamic;
mod grid;
mod kdtree;

pub use brute::BruteForce;
pub use dynamic::DynamicIndex;
pub use grid::UniformGrid;
pub use kdtree::KdTreeIndex;

use crate::{Point3, Real};

/// One query result: the index of a point and its squared distance to the query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbour<S: Real> {
    /// The point's index in the indexed set (its id, for [`DynamicIndex`]).
    pub index: usize,
    /// The squared distance `‖p − q‖²`.
    pub dist2: S,
}

/// Radius and k-nearest queries into a buffer the caller owns, in a deterministic order.
/// See the [module documentation](self) for the exact semantics.
pub trait SpatialIndex<S: Real>: Send + Sync {
    /// Number of points that queries can return.
    fn len(&self) -> usize;

    /// True when queries always return nothing.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes into `out` every point within `radius` of `query` (inclusive), sorted by
    /// (squared distance, index).
    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>);

    /// Writes into `out` the `k` nearest points to `query` (fewer when the set is smaller),
    /// sorted by (squared distance, index).
    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>);
}

/// Sorts neighbours into the shared deterministic order: squared distance, then index.
/// Squared distances of finite points are never NaN, so the order is total.
pub fn sort_neighbours<S: Real>(out: &mut [Neighbour<S>]) {
    out.sort_unstable_by(|a, b| {
        a.dist2
            .partial_cmp(&b.dist2)
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.index.cmp(&b.index))
    });
}

/// True when a query point and radius can return anything at all.
pub(crate) fn valid_radius_query<S: Real>(query: &Point3<S>, radius: S) -> bool {
    query.iter().all(|c| c.is_finite_value()) && radius >= S::zero() && radius.is_finite_value()
}

/// True when a query point can return anything at all.
pub(crate) fn valid_point<S: Real>(query: &Point3<S>) -> bool {
    query.iter().all(|c| c.is_finite_value())
}
