//! A view of a fixed index that hides removed points: the changing point set of a
//! down-sampling, seen through one [`SpatialIndex`] so that one [`crate::MlsSurface`] serves
//! the whole process.

use std::sync::atomic::{AtomicBool, Ordering};

use pss_core::{Neighbour, Point3, Real, SpatialIndex};

/// A [`SpatialIndex`] over the live points of a fixed index: queries return only the points
/// whose flag in `live` is set, and, with `exclude_query`, not the points at distance zero
/// from the query.
///
/// The second rule projects a point p_i onto S_{P−{p_i}}, the surface of the other points
/// (section 2.4.1), through the same surface as every other query: a query at p_i's own
/// position does not see p_i (nor exact duplicates of it, whose removal is then estimated
/// together, a conservative estimate).
///
/// [`SpatialIndex::len`] is the number of ids (live or not), so that an
/// [`crate::MlsSurface`] accepts the view over the full array of positions, which it
/// addresses by id. Flags are atomics so that the set can change between queries while a
/// surface borrows the view; the down-sampling changes them only between parallel phases.
pub struct LiveIndex<'a, I: ?Sized> {
    inner: &'a I,
    live: &'a [AtomicBool],
    exclude_query: bool,
}

impl<'a, I: ?Sized> LiveIndex<'a, I> {
    /// The view of `inner` (built over `live.len()` points) through the flags `live`.
    pub fn new(inner: &'a I, live: &'a [AtomicBool], exclude_query: bool) -> Self {
        LiveIndex {
            inner,
            live,
            exclude_query,
        }
    }

    fn keeps<S: Real>(&self, n: &Neighbour<S>) -> bool {
        self.live[n.index].load(Ordering::Relaxed) && !(self.exclude_query && n.dist2 == S::zero())
    }
}

impl<S: Real, I: SpatialIndex<S> + ?Sized> SpatialIndex<S> for LiveIndex<'_, I> {
    fn len(&self) -> usize {
        self.live.len()
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        self.inner.radius(query, radius, out);
        out.retain(|n| self.keeps(n));
    }

    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>) {
        // Widen the inner query until k points survive the filter or nothing is left.
        let mut ask = k;
        loop {
            self.inner.knn(query, ask, out);
            let found = out.len();
            out.retain(|n| self.keeps(n));
            if out.len() >= k || found < ask {
                out.truncate(k);
                return;
            }
            ask = ask.saturating_mul(2);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pss_core::spatial::BruteForce;

    #[test]
    fn hides_removed_points_and_the_query() {
        let points: Vec<Point3<f64>> = (0..10).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        let index = BruteForce::new(&points);
        let live: Vec<AtomicBool> = (0..10).map(|i| AtomicBool::new(i % 3 != 0)).collect();
        let view = LiveIndex::new(&index, &live, true);
        let mut out = Vec::new();
        view.radius(&Point3::new(4.0, 0.0, 0.0), 2.0, &mut out);
        assert_eq!(out.iter().map(|n| n.index).collect::<Vec<_>>(), [5, 2]);
        view.knn(&Point3::new(0.0, 0.0, 0.0), 3, &mut out);
        assert_eq!(out.iter().map(|n| n.index).collect::<Vec<_>>(), [1, 2, 4]);
        view.knn(&Point3::new(0.0, 0.0, 0.0), 20, &mut out);
        assert_eq!(out.len(), 6);
        assert_eq!(SpatialIndex::<f64>::len(&view), 10);
    }
}
