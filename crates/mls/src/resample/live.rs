//! A view of a fixed index that hides removed points: the changing point set of a
//! down-sampling, seen through one [`SpatialIndex`] so that one [`crate::MlsSurface`] serves
//! the whole process; the neighbour lists of fixed query positions, computed once; and a
//! view that answers the nearly repeated radius queries of a settling up-sampled point from
//! one wider query.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use pss_core::spatial::neighbour_key;
use pss_core::{Neighbour, Point3, Real, SpatialIndex};
use rayon::prelude::*;

/// The radius neighbourhoods of a fixed list of query positions in a fixed index, computed
/// once: a memo of [`SpatialIndex::radius`].
///
/// A down-sampling projects the same positions (its points) onto a shrinking set again and
/// again (about 35 times each for the bunny); only the set changes, so the neighbours within
/// the gather radius, in the index's (squared distance, index) order, can be looked up instead
/// of searched. A query is recognised as one of the cache's positions by its address: a
/// reference into the borrowed slice of queries is that element (a lookup by value, hashing
/// the coordinates, cost as much as filtering the row, in cache misses). The memory is one
/// [`Neighbour`] per neighbour of each query (about 40 for the default radius, so some
/// 640 bytes a point in `f64`).
#[derive(Debug)]
pub struct NeighbourCache<'a, S: Real> {
    queries: &'a [Point3<S>],
    radius: S,
    /// Row q's neighbours are `entries[starts[q]..starts[q + 1]]`.
    starts: Vec<usize>,
    entries: Vec<Neighbour<S>>,
}

impl<'a, S: Real> NeighbourCache<'a, S> {
    /// The neighbours in `index` within `radius` of each of `queries` (in parallel; the
    /// lists are the index's own, so the same at any thread count).
    pub fn new<I: SpatialIndex<S> + ?Sized>(
        index: &I,
        queries: &'a [Point3<S>],
        radius: S,
    ) -> Self {
        let lists: Vec<Vec<Neighbour<S>>> = queries
            .par_iter()
            .map(|q| {
                let mut out = Vec::new();
                index.radius(q, radius, &mut out);
                out
            })
            .collect();
        let mut starts = Vec::with_capacity(queries.len() + 1);
        starts.push(0);
        let mut entries = Vec::with_capacity(lists.iter().map(Vec::len).sum());
        for list in lists {
            entries.extend(list);
            starts.push(entries.len());
        }
        NeighbourCache {
            queries,
            radius,
            starts,
            entries,
        }
    }

    /// The neighbours of query `q` within the cache's radius, in the index's order.
    pub fn row(&self, q: usize) -> &[Neighbour<S>] {
        &self.entries[self.starts[q]..self.starts[q + 1]]
    }

    /// The cached row of `query` if it is an element of the cache's queries and the row
    /// covers `radius`.
    fn lookup(&self, query: &Point3<S>, radius: S) -> Option<&[Neighbour<S>]> {
        let size = std::mem::size_of::<Point3<S>>();
        let offset =
            (query as *const Point3<S> as usize).checked_sub(self.queries.as_ptr() as usize)?;
        let q = offset / size;
        (radius <= self.radius && offset % size == 0 && q < self.queries.len()).then(|| self.row(q))
    }
}

/// A [`SpatialIndex`] over the live points of a fixed index: queries return only the points
/// whose flag in `live` is set, and, with `exclude_query`, not the points at distance zero
/// from the query.
///
/// The second rule projects a point p_i onto S_{P−{p_i}}, the surface of the other points
/// (section 2.4.1), through the same surface as every other query: a query at p_i's own
/// position does not see p_i (nor exact duplicates of it, whose removal is then estimated
/// together, a conservative estimate).
///
/// With a [`NeighbourCache`] ([`LiveIndex::with_cache`]), a radius query at one of its
/// positions (by reference), within its radius, filters the cached row instead of searching: the same
/// neighbours in the same order, since the row holds the index's answer at a larger radius
/// in the index's (squared distance, index) order and the smaller radius is the same test
/// on the same squared distances.
///
/// [`SpatialIndex::len`] is the number of ids (live or not), so that an
/// [`crate::MlsSurface`] accepts the view over the full array of positions, which it
/// addresses by id. Flags are atomics so that the set can change between queries while a
/// surface borrows the view; the down-sampling changes them only between parallel phases.
pub struct LiveIndex<'a, S: Real, I: ?Sized> {
    inner: &'a I,
    live: &'a [AtomicBool],
    exclude_query: bool,
    cache: Option<&'a NeighbourCache<'a, S>>,
}

impl<'a, S: Real, I: ?Sized> LiveIndex<'a, S, I> {
    /// The view of `inner` (built over `live.len()` points) through the flags `live`.
    pub fn new(inner: &'a I, live: &'a [AtomicBool], exclude_query: bool) -> Self {
        LiveIndex {
            inner,
            live,
            exclude_query,
            cache: None,
        }
    }

    /// Answers radius queries at the cache's positions from `cache`, which must have been
    /// built over the same inner index.
    pub fn with_cache(mut self, cache: &'a NeighbourCache<'a, S>) -> Self {
        self.cache = Some(cache);
        self
    }

    fn keeps(&self, n: &Neighbour<S>) -> bool {
        self.live[n.index].load(Ordering::Relaxed) && !(self.exclude_query && n.dist2 == S::zero())
    }
}

impl<S: Real, I: SpatialIndex<S> + ?Sized> SpatialIndex<S> for LiveIndex<'_, S, I> {
    fn len(&self) -> usize {
        self.live.len()
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        match self.cache.and_then(|c| c.lookup(query, radius)) {
            Some(row) => {
                out.clear();
                let r2 = radius * radius;
                out.extend(row.iter().filter(|n| n.dist2 <= r2 && self.keeps(n)));
            }
            None => {
                self.inner.radius(query, radius, out);
                out.retain(|n| self.keeps(n));
            }
        }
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

/// How much wider than asked [`NearbyQueries`] searches, as a fraction of the radius: the
/// later queries it can answer from that search lie within about this fraction of the radius
/// from the first.
const NEARBY_SLACK: f64 = 0.02;

/// A [`SpatialIndex`] over a complete index (built over `points`, by position) that answers
/// a radius query near an earlier one from that query's answer: the projections of one
/// settling point (about three, each within a small fraction of the gather radius of the one
/// before, see `upsample::settle`) gather nearly the same neighbours.
///
/// A radius query at q of radius r that misses the memo searches the inner index at radius
/// R = r·(1 + [`NEARBY_SLACK`]) and keeps that list, with q, as the calling thread's memo. A
/// later query at q′ of radius r′ with ‖q′ − q‖ + r′ ≤ R·(1 − 10⁻³) (in `f64`) is answered
/// from the list: every point within r′ of q′ lies within R of q, with a margin of 10⁻³ of
/// R that covers the rounding of squared distances in `S` (a few of S's epsilons). The list
/// is filtered by the inner index's own predicate, the squared distance (p − q′)·(p − q′)
/// in `S` at most r′², and sorted in the shared (squared distance, index) order
/// ([`pss_core::spatial::sort_neighbours`]'s key): the same
/// neighbours in the same order, to the bit, as the inner index's answer (for an index that
/// computes its squared distances in `S` so, as [`pss_core::spatial::KdTreeIndex`] does).
/// The results are therefore those of the inner index whatever the memo holds, so they do
/// not depend on which thread ran what before.
///
/// One memo per rayon worker (by [`rayon::current_thread_index`]), and one more for other
/// threads, each behind a mutex that only its thread takes (other threads share theirs).
pub(crate) struct NearbyQueries<'a, S: Real, I: ?Sized> {
    inner: &'a I,
    points: &'a [Point3<S>],
    memos: Vec<Mutex<Memo<S>>>,
}

/// The last wide search of one thread: its centre (in `f64`), its radius (the `S` radius
/// searched, in `f64`) and its answer.
struct Memo<S: Real> {
    centre: nalgebra::Point3<f64>,
    radius: f64,
    list: Vec<Neighbour<S>>,
}

impl<'a, S: Real, I: SpatialIndex<S> + ?Sized> NearbyQueries<'a, S, I> {
    /// The view of `inner`, which must be complete over `points`
    /// ([`SpatialIndex::is_complete`]), with a memo for each thread of the current rayon pool.
    pub(crate) fn new(inner: &'a I, points: &'a [Point3<S>]) -> Self {
        let memos = (0..=rayon::current_num_threads())
            .map(|_| {
                Mutex::new(Memo {
                    centre: nalgebra::Point3::origin(),
                    radius: -1.0,
                    list: Vec::new(),
                })
            })
            .collect();
        NearbyQueries {
            inner,
            points,
            memos,
        }
    }
}

impl<S: Real, I: SpatialIndex<S> + ?Sized> SpatialIndex<S> for NearbyQueries<'_, S, I> {
    fn len(&self) -> usize {
        self.inner.len()
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        let q = nalgebra::Point3::new(query.x.as_f64(), query.y.as_f64(), query.z.as_f64());
        let r = radius.as_f64();
        let wide = S::of_f64(r * (1.0 + NEARBY_SLACK));
        if !(self.inner.is_complete()
            && q.iter().all(|c| c.is_finite())
            && r.is_finite()
            && r >= 0.0
            && wide.as_f64().is_finite())
        {
            self.inner.radius(query, radius, out);
            return;
        }
        let slot = rayon::current_thread_index()
            .unwrap_or(usize::MAX)
            .min(self.memos.len() - 1);
        let mut memo = self.memos[slot]
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if (q - memo.centre).norm() + r > memo.radius * (1.0 - 1e-3) {
            let memo = &mut *memo;
            self.inner.radius(query, wide, &mut memo.list);
            memo.centre = q;
            memo.radius = wide.as_f64();
        }
        out.clear();
        let r2 = radius * radius;
        out.extend(memo.list.iter().filter_map(|nb| {
            let dist2 = (self.points[nb.index] - query).norm_squared();
            (dist2 <= r2).then_some(Neighbour {
                index: nb.index,
                dist2,
            })
        }));
        // The list is in the order of distance from the memo's centre, a small move away:
        // nearly the order from the query, which an insertion sort restores in about one
        // pass. The keys are distinct (by index), so any sort gives this order.
        let key = neighbour_key::<S>;
        for i in 1..out.len() {
            let mut j = i;
            while j > 0 && key(&out[j - 1]) > key(&out[j]) {
                out.swap(j - 1, j);
                j -= 1;
            }
        }
        debug_assert!(out.windows(2).all(|w| key(&w[0]) < key(&w[1])));
    }

    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>) {
        self.inner.knn(query, k, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pss_core::spatial::{BruteForce, KdTreeIndex};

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

    #[test]
    fn cached_queries_answer_as_the_index_does() {
        // A jittered grid with a duplicate, so that distances tie and differ in the last bits.
        let mut points: Vec<Point3<f64>> = (0..400)
            .map(|i| {
                let (x, y) = ((i % 20) as f64 * 0.1, (i / 20) as f64 * 0.1);
                Point3::new(x + 1e-3 * (i as f64 * 0.7).sin(), y, 0.05 * (x * y).sin())
            })
            .collect();
        points.push(points[17]);
        let index = KdTreeIndex::new(&points);
        let cache = NeighbourCache::new(&index, &points, 0.35);
        let live: Vec<AtomicBool> = (0..points.len())
            .map(|i| AtomicBool::new(i % 7 != 3))
            .collect();
        for exclude in [false, true] {
            let plain = LiveIndex::new(&index, &live, exclude);
            let cached = LiveIndex::new(&index, &live, exclude).with_cache(&cache);
            let (mut a, mut b) = (Vec::new(), Vec::new());
            // At the cache's positions (within and beyond its radius), at copies of them (not
            // looked up) and elsewhere.
            let mut copies = points.clone();
            copies.push(Point3::new(0.55, 0.45, 0.0));
            for q in points.iter().chain(&copies) {
                for r in [0.1, 0.25, 0.35, 0.5] {
                    plain.radius(q, r, &mut a);
                    cached.radius(q, r, &mut b);
                    assert_eq!(a, b, "{q:?} {r}");
                }
            }
        }
        assert_eq!(cache.row(17), cache.row(400));
    }

    #[test]
    fn nearby_queries_answer_as_the_index_does() {
        // A jittered grid with duplicates: distances tie and differ in the last bits.
        let mut points: Vec<Point3<f64>> = (0..900)
            .map(|i| {
                let (x, y) = ((i % 30) as f64 * 0.1, (i / 30) as f64 * 0.1);
                Point3::new(x + 1e-3 * (i as f64 * 0.7).sin(), y, 0.05 * (x * y).sin())
            })
            .collect();
        points.push(points[17]);
        points.push(points[400]);
        let index = KdTreeIndex::new(&points);
        let view = NearbyQueries::new(&index, &points);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for i in 0..300 {
            // Runs of queries creeping from one start, at two radii, as a settling point's.
            let start = points[(i * 7) % points.len()] + nalgebra::Vector3::new(0.01, -0.02, 0.03);
            for step in 0..6 {
                let q = start + nalgebra::Vector3::new(1.0, 0.5, -0.3) * (1e-3 * step as f64);
                for r in [0.3, 0.31, 0.45] {
                    index.radius(&q, r, &mut a);
                    view.radius(&q, r, &mut b);
                    assert_eq!(a, b, "{q:?} {r}");
                }
            }
        }
        view.knn(&points[3], 5, &mut b);
        index.knn(&points[3], 5, &mut a);
        assert_eq!(a, b);
        // In parallel, from the pool's workers.
        let all: Vec<Vec<Neighbour<f64>>> = (0..points.len())
            .into_par_iter()
            .map_init(Vec::new, |out, i| {
                view.radius(&points[i], 0.25, out);
                out.clone()
            })
            .collect();
        for (i, got) in all.iter().enumerate() {
            index.radius(&points[i], 0.25, &mut a);
            assert_eq!(&a, got);
        }
    }
}
