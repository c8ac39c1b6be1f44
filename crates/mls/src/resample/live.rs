//! A view of a fixed index that hides removed points: the changing point set of a
//! down-sampling, seen through one [`SpatialIndex`] so that one [`crate::MlsSurface`] serves
//! the whole process; the neighbour lists of fixed query positions, computed once; and a
//! view that answers the radius queries of one up-sampling refinement's settling points
//! from one search about its pick.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use pss_core::spatial::sort_neighbours;

use super::{of_f64, to_f64};
use pss_core::{Neighbour, Point3, Real, SpatialIndex};
use rayon::prelude::*;

/// The radius neighbourhoods of a fixed list of query positions in a fixed index, computed
/// once: a memo of [`SpatialIndex::radius`].
///
/// A down-sampling projects the same positions (its points) onto a shrinking set again and
/// again (dozens of times each); only the set changes, so the neighbours within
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

/// A [`SpatialIndex`] over a complete index (built over `points`, by position) that answers
/// the radius queries near a *focus*, set by the caller, from one search there: the settling
/// projections of one refinement's centres (see `upsample`), dozens of queries within a
/// small part of the gather radius of one another, gather nearly the same neighbours.
///
/// [`FocusedQueries::focus`] searches the inner index once, at a centre c and a radius R,
/// and keeps the list as the calling thread's focus. A later query of that thread at q of
/// radius r with ‖q − c‖ + r ≤ R·(1 − 10⁻³) (in `f64`) is answered from the list: every point
/// within r of q lies within R of c, with a margin of 10⁻³ of R that covers the rounding of
/// squared distances in `S` (a few of S's epsilons). The list is filtered by the inner
/// index's own predicate, the squared distance (p − q)·(p − q) in `S` at most r², so the
/// answer holds the same points as the inner index's. [`SpatialIndex::radius`] then sorts
/// it into the shared (squared distance, index) order, the inner index's answer to the bit;
/// [`SpatialIndex::radius_unordered`] keeps the list's order, the inner index's unordered
/// answer at the focus, with no sort. A query outside the focus goes to the inner index.
///
/// So `radius` is the inner index's whatever the focus, and `radius_unordered` is a function
/// of the query and the calling thread's focus: deterministic where each group of queries
/// runs on one thread after its own `focus` call, as the up-sampling's do (one rayon task
/// per refinement, which focuses first).
///
/// One focus per rayon worker (by [`rayon::current_thread_index`]), and one more for other
/// threads, each behind a mutex that only its thread takes (other threads share theirs).
pub(crate) struct FocusedQueries<'a, S: Real, I: ?Sized> {
    inner: &'a I,
    points: &'a [Point3<S>],
    foci: Vec<Mutex<Focus<S>>>,
}

/// One thread's focus: its centre (in `f64`), its radius (the `S` radius searched, in `f64`;
/// negative for none) and the inner index's unordered answer there, as the points' indices
/// and, alongside, copies of their positions (a query scans them in order, with no
/// indirection).
struct Focus<S: Real> {
    centre: nalgebra::Point3<f64>,
    radius: f64,
    found: Vec<Neighbour<S>>,
    positions: Vec<Point3<S>>,
}

impl<'a, S: Real, I: SpatialIndex<S> + ?Sized> FocusedQueries<'a, S, I> {
    /// The view of `inner`, which must be complete over `points`
    /// ([`SpatialIndex::is_complete`]), with a focus for each thread of the current rayon
    /// pool, none set.
    pub(crate) fn new(inner: &'a I, points: &'a [Point3<S>]) -> Self {
        let foci = (0..=rayon::current_num_threads())
            .map(|_| {
                Mutex::new(Focus {
                    centre: nalgebra::Point3::origin(),
                    radius: -1.0,
                    found: Vec::new(),
                    positions: Vec::new(),
                })
            })
            .collect();
        FocusedQueries {
            inner,
            points,
            foci,
        }
    }

    /// Sets the calling thread's focus: the points within `radius` of `centre`. Without
    /// effect (the thread's queries all go to the inner index) for an index that is not
    /// complete or a centre or radius that is not finite.
    pub(crate) fn focus(&self, centre: &nalgebra::Point3<f64>, radius: f64) {
        let mut focus = self.thread_focus();
        focus.radius = -1.0;
        let wide = S::of_f64(radius);
        if !(self.inner.is_complete()
            && centre.iter().all(|c| c.is_finite())
            && radius >= 0.0
            && wide.as_f64().is_finite())
        {
            return;
        }
        let focus = &mut *focus;
        self.inner
            .radius_unordered(&of_f64(centre), wide, &mut focus.found);
        focus.positions.clear();
        focus
            .positions
            .extend(focus.found.iter().map(|nb| self.points[nb.index]));
        focus.centre = *centre;
        focus.radius = wide.as_f64();
    }

    fn thread_focus(&self) -> std::sync::MutexGuard<'_, Focus<S>> {
        let slot = rayon::current_thread_index()
            .unwrap_or(usize::MAX)
            .min(self.foci.len() - 1);
        self.foci[slot]
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The points of the thread's focus within `radius` of `query`, in the focus's order,
    /// when the focus covers that ball; false (and `out` untouched) when it does not.
    fn answer_in_focus(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) -> bool {
        let q = to_f64(query);
        let r = radius.as_f64();
        let focus = self.thread_focus();
        if !(q.iter().all(|c| c.is_finite())
            && r.is_finite()
            && r >= 0.0
            && (q - focus.centre).norm() + r <= focus.radius * (1.0 - 1e-3))
        {
            return false;
        }
        // Every candidate is written, and the count moves on only for those within the
        // radius: a loop without branches on the data.
        let r2 = radius * radius;
        out.clear();
        out.resize(
            focus.found.len(),
            Neighbour {
                index: 0,
                dist2: S::zero(),
            },
        );
        let mut kept = 0;
        for (nb, p) in focus.found.iter().zip(&focus.positions) {
            let dist2 = (p - query).norm_squared();
            out[kept] = Neighbour {
                index: nb.index,
                dist2,
            };
            kept += usize::from(dist2 <= r2);
        }
        out.truncate(kept);
        true
    }
}

impl<S: Real, I: SpatialIndex<S> + ?Sized> SpatialIndex<S> for FocusedQueries<'_, S, I> {
    fn len(&self) -> usize {
        self.inner.len()
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        if self.answer_in_focus(query, radius, out) {
            sort_neighbours(out);
        } else {
            self.inner.radius(query, radius, out);
        }
    }

    fn radius_unordered(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        if !self.answer_in_focus(query, radius, out) {
            self.inner.radius_unordered(query, radius, out);
        }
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

    /// A side × side grid of spacing 0.1 on a gentle saddle, jittered in x by up to 1e-3.
    fn jittered_grid(side: usize) -> Vec<Point3<f64>> {
        (0..side * side)
            .map(|i| {
                let (x, y) = ((i % side) as f64 * 0.1, (i / side) as f64 * 0.1);
                Point3::new(x + 1e-3 * (i as f64 * 0.7).sin(), y, 0.05 * (x * y).sin())
            })
            .collect()
    }

    #[test]
    fn cached_queries_answer_as_the_index_does() {
        // With a duplicate, so that distances tie and differ in the last bits.
        let mut points = jittered_grid(20);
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
    fn focused_queries_answer_as_the_index_does() {
        // With duplicates: distances tie and differ in the last bits.
        let mut points = jittered_grid(30);
        points.push(points[17]);
        points.push(points[400]);
        let index = KdTreeIndex::new(&points);
        let view = FocusedQueries::new(&index, &points);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let sorted = |mut v: Vec<Neighbour<f64>>| {
            v.sort_by_key(|n| n.index);
            v
        };
        let mut answered = 0;
        for i in 0..300 {
            // Queries creeping from a focus, some beyond it, at three radii.
            let start = points[(i * 7) % points.len()] + nalgebra::Vector3::new(0.01, -0.02, 0.03);
            view.focus(&start, 0.4);
            for step in 0..6 {
                let q = start + nalgebra::Vector3::new(1.0, 0.5, -0.3) * (0.02 * step as f64);
                for r in [0.3, 0.31, 0.45] {
                    // Sorted: the index's answer to the bit; unordered: the same points, in
                    // the order of the focus's list (or the index's own where it is not
                    // covered), and the same again for the same focus.
                    index.radius(&q, r, &mut a);
                    view.radius(&q, r, &mut b);
                    assert_eq!(a, b, "{q:?} {r}");
                    view.radius_unordered(&q, r, &mut b);
                    let first = b.clone();
                    assert_eq!(sorted(a.clone()), sorted(b.clone()), "{q:?} {r}");
                    view.focus(&start, 0.4);
                    view.radius_unordered(&q, r, &mut b);
                    assert_eq!(first, b);
                    answered += usize::from(view.answer_in_focus(&q, r, &mut b));
                }
            }
        }
        // Both the focus and the index answered some.
        assert!(answered > 300 && answered < 300 * 18, "{answered}");
        view.knn(&points[3], 5, &mut b);
        index.knn(&points[3], 5, &mut a);
        assert_eq!(a, b);
        // A focus that is not finite is no focus.
        view.focus(&nalgebra::Point3::new(f64::NAN, 0.0, 0.0), 0.4);
        assert!(!view.answer_in_focus(&points[5], 0.1, &mut b));
        // In parallel, each task focusing first: the same answers at any thread count.
        let run = |threads: usize| -> Vec<Vec<Neighbour<f64>>> {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let view = FocusedQueries::new(&index, &points);
                    (0..points.len())
                        .into_par_iter()
                        .map_init(Vec::new, |out, i| {
                            let c = points[(i / 10) * 10];
                            view.focus(&nalgebra::Point3::new(c.x, c.y, c.z), 0.5);
                            view.radius_unordered(&points[i], 0.25, out);
                            out.clone()
                        })
                        .collect()
                })
        };
        let one = run(1);
        assert_eq!(one, run(3));
        for (i, got) in one.iter().enumerate() {
            index.radius(&points[i], 0.25, &mut a);
            assert_eq!(sorted(a.clone()), sorted(got.clone()));
        }
    }
}
