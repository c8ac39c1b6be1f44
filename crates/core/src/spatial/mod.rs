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
//!   index); ties at the k-th distance are broken by the smaller index. Every finite indexed
//!   point is a candidate, whatever its distance (a squared distance that overflows `S` is
//!   `+∞` and sorts last).
//! - Results are written into the caller's buffer (cleared first), sorted by (squared
//!   distance, index): a deterministic order, whatever the index or the thread count.
//! - A query point that is not finite, a negative, infinite or NaN radius, or `k = 0` gives an
//!   empty result; nothing panics. Non-finite points are never indexed nor returned.
//!
//! The indexes search in `f64` (kiddo's tree, the grid's cell coordinates) and widen their
//! search by a bound on the rounding error of a distance in `S`, so their
//! candidates always include every point the exact predicate accepts; the predicate in `S`
//! then decides. This is what makes every index return the same bits.

mod brute;
mod cells;
mod dynamic;
mod grid;
mod kdtree;
mod lazy;
mod order;

pub use brute::BruteForce;
pub use dynamic::DynamicIndex;
pub use grid::{UniformGrid, knn_cell_size};
pub use kdtree::KdTreeIndex;
pub use lazy::LazyKdTree;
pub use order::locality_order;

use crate::{Point3, Real};

/// Advanced: batched radius queries over a [`UniformGrid`], for an operator that runs one
/// query per point of a large set and wants the grid's block of cells to serve many queries
/// in turn. Most code wants [`SpatialIndex`] alone.
///
/// - [`GridCursor`](batch::GridCursor): a per-thread cursor that holds one block of 3 × 3 × 3
///   cells and answers [`SpatialIndex::radius`]'s sets from it, bit for bit, while the
///   queries stay in the block's middle cell;
/// - [`RadiusView`](batch::RadiusView): one answer, as a view into the block's columns of
///   coordinates (no copy);
/// - [`CellOrder`](batch::CellOrder): the grid's deterministic order of points, cell by cell,
///   in which a cursor can hand its answers over without a sort.
pub mod batch {
    pub use super::grid::{CellOrder, GridCursor, RadiusView};
}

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

    /// Writes into `out` the same points as [`SpatialIndex::radius`], in an order that need
    /// not be sorted but is deterministic: a function of the index's state and the query
    /// alone, so the same at any thread count. For callers whose use of the neighbours
    /// depends on their order only through rounding (sums over all of them), which then
    /// skip the sort. The default sorts, as `radius` does; [`KdTreeIndex`] gives its tree's
    /// visiting order.
    fn radius_unordered(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        self.radius(query, radius, out);
    }

    /// True when the index answers for every finite point of the slice it was built over,
    /// under its position in that slice, and nothing else: then any other index built over
    /// the same slice returns the same sets, and a caller holding the slice may answer a
    /// batch of radius queries through its own structure (a [`batch::GridCursor`], say).
    /// True for the indexes of this module built from a slice ([`KdTreeIndex`],
    /// [`UniformGrid`], [`BruteForce`]); the default, false, is for views that filter or
    /// renumber points.
    fn is_complete(&self) -> bool {
        false
    }

    /// Writes into `out` the `k` nearest points to `query` (fewer when the set is smaller),
    /// sorted by (squared distance, index).
    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>);
}

/// The shared deterministic order: squared distance, then index. Squared distances between
/// finite points are never NaN (at worst `+∞`), so the order is total.
pub fn neighbour_order<S: Real>(a: &Neighbour<S>, b: &Neighbour<S>) -> std::cmp::Ordering {
    a.dist2
        .partial_cmp(&b.dist2)
        .unwrap_or(std::cmp::Ordering::Equal)
        .then(a.index.cmp(&b.index))
}

/// Sorts neighbours into the shared deterministic order: squared distance, then index.
///
/// Sorted by an integer key: a squared distance is never negative nor NaN (and never −0, as
/// a sum of squares), and on non-negative floats the order of the IEEE bit patterns is the
/// numeric order, so (bits of the distance widened to `f64`, index) orders exactly as
/// [`neighbour_order`], with cheaper comparisons.
pub fn sort_neighbours<S: Real>(out: &mut [Neighbour<S>]) {
    out.sort_unstable_by_key(neighbour_key);
}

/// The integer key of [`sort_neighbours`]: (bits of the squared distance widened to `f64`,
/// index), which orders as [`neighbour_order`] does.
pub fn neighbour_key<S: Real>(n: &Neighbour<S>) -> (u64, usize) {
    (n.dist2.as_f64().to_bits(), n.index)
}

/// Keeps the `k` first neighbours of `out` in the shared order, sorted: a selection, then a
/// sort of the `k` kept.
pub(crate) fn keep_nearest<S: Real>(out: &mut Vec<Neighbour<S>>, k: usize) {
    if out.len() > k {
        if k == 0 {
            out.clear();
            return;
        }
        out.select_nth_unstable_by_key(k - 1, neighbour_key);
        out.truncate(k);
    }
    sort_neighbours(out);
}

/// Relative bound on the rounding error of a squared distance computed in `S` (or in `f64`
/// by kiddo): each coordinate difference is rounded once, each square and sum once more, so
/// the error is below `5·ε_S/2` of the exact value; 32·ε leaves a wide margin.
fn dist2_rel_error<S: Real>() -> f64 {
    32.0 * S::EPSILON.as_f64()
}

/// Absolute bound for squared distances that underflow into `S`'s subnormals.
fn dist2_abs_error<S: Real>() -> f64 {
    4.0 / S::MAX.as_f64()
}

/// An upper bound, in exact arithmetic, on the squared distance of any point whose squared
/// distance computed in `S` (or in `f64`) is at most `d2`. Searching up to it in `f64` finds
/// every point that the exact predicate `dist2 <= d2` accepts.
pub(crate) fn dist2_upper<S: Real>(d2: f64) -> f64 {
    d2 * (1.0 + dist2_rel_error::<S>()) + dist2_abs_error::<S>()
}

/// A lower bound, in `S`, on the computed squared distance of any point at exact squared
/// distance at least `d2`: the converse of [`dist2_upper`].
pub(crate) fn dist2_lower<S: Real>(d2: f64) -> f64 {
    d2 * (1.0 - dist2_rel_error::<S>()) - dist2_abs_error::<S>()
}

/// The exact distance to search, in `f64`, for a radius query of `radius` in `S`: every point
/// with `dist2 <= radius²` (both in `S`) lies within it. Infinite when `radius²` overflows
/// `S`, as the predicate then accepts every point.
pub(crate) fn search_reach<S: Real>(radius: S) -> f64 {
    let r2 = radius * radius;
    if r2.is_finite_value() {
        dist2_upper::<S>(r2.as_f64()).sqrt()
    } else {
        f64::INFINITY
    }
}

/// True when a query point and radius can return anything at all: the point is finite and
/// the radius finite and non-negative.
pub(crate) fn valid_radius_query<S: Real>(query: &Point3<S>, radius: S) -> bool {
    query.iter().all(|c| c.is_finite_value()) && radius >= S::zero() && radius.is_finite_value()
}

/// True when a query point can return anything at all.
pub(crate) fn valid_point<S: Real>(query: &Point3<S>) -> bool {
    query.iter().all(|c| c.is_finite_value())
}
