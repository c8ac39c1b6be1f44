//! The coverage guard of a down-sampling to a count: no removal may leave an input point
//! farther than a radius from every kept point.
//!
//! Least contribution alone (section 2.4.1) thins flat regions most, and on thin sheets
//! (the bunny's ears) it leaves holes across which the reduced set's surface, built with a
//! radius set by its mean spacing, reaches to the other side of the sheet. The guard keeps
//! the thesis's order of removal and refuses only the removals that would open a hole: the
//! kept set stays an r-cover of the input, every input point within r of a kept point.

use std::sync::atomic::{AtomicBool, Ordering};

use pss_core::{Neighbour, Point3, Real, SpatialIndex};

use super::live::NeighbourCache;

/// The default covering radius of a down-sampling to N points, in target spacings (see
/// [`target_spacing`]): every input point stays within one target spacing of a kept point,
/// so no hole is wider than two spacings of a uniform sampling of N points.
pub const DEFAULT_COVER: f64 = 1.0;

/// How much the covering radius grows when the guard has refused every remaining removal
/// before the count is reached.
const RELAX: f64 = 1.1;

/// The mean spacing of N points sampled like the input: s̄·√(n/N), where s̄ is the input's
/// mean nearest-neighbour distance (over the points with another point in their cached
/// row) and n its size; spacing scales as √(area / count). `None` if no point has a
/// neighbour in its row.
pub(super) fn target_spacing<S: Real>(
    cache: &NeighbourCache<'_, S>,
    n: usize,
    count: usize,
) -> Option<f64> {
    let (mut sum, mut found) = (0.0, 0usize);
    for i in 0..n {
        if let Some(nb) = cache.row(i).iter().find(|nb| nb.index != i) {
            sum += nb.dist2.as_f64().sqrt();
            found += 1;
        }
    }
    (found > 0 && sum > 0.0).then(|| sum / found as f64 * (n as f64 / count as f64).sqrt())
}

/// The state of the guard: each kept point's orphans (the removed points whose nearest
/// kept point it is), and the points it has refused to remove at the current radius.
///
/// A removed point's nearest kept point stays its nearest until it is removed itself (the
/// set only shrinks), so the removal of p_i can uncover only p_i and its orphans: the guard
/// looks for each of them the nearest other kept point within r and refuses the removal if
/// one has none. A refusal is final at that radius (later removals only shrink the set),
/// so the point is pinned: kept off the queue. If the queue runs dry before the count, the
/// radius grows by [`RELAX`] and the pinned points return to the queue.
pub(super) struct Cover<S: Real> {
    radius: f64,
    orphans: Vec<Vec<usize>>,
    pinned: Vec<bool>,
    /// The new nearest kept point of each point a tried removal uncovers, (owner, point).
    moves: Vec<(usize, usize)>,
    scan: Vec<Neighbour<S>>,
}

impl<S: Real> Cover<S> {
    /// The guard over `n` points with covering radius `radius`.
    pub(super) fn new(radius: f64, n: usize) -> Self {
        Cover {
            radius,
            orphans: vec![Vec::new(); n],
            pinned: vec![false; n],
            moves: Vec::new(),
            scan: Vec::new(),
        }
    }

    /// The covering radius now.
    pub(super) fn radius(&self) -> f64 {
        self.radius
    }

    /// Whether the guard has refused to remove `j` at the current radius.
    pub(super) fn pinned(&self, j: usize) -> bool {
        self.pinned[j]
    }

    /// Whether `i`, already marked removed in `live`, may go: p_i and each of its orphans
    /// has a kept point within the radius. Neighbours come from `cache` (rows of `gather`
    /// in `index`) when the radius is within it, else from `index`. On refusal `i` is
    /// pinned; on success [`Cover::commit`] must follow if the removal is made.
    pub(super) fn allows<I: SpatialIndex<S> + ?Sized>(
        &mut self,
        i: usize,
        live: &[AtomicBool],
        cache: &NeighbourCache<'_, S>,
        gather: S,
        index: &I,
        points: &[Point3<S>],
    ) -> bool {
        self.moves.clear();
        let r = S::of_f64(self.radius);
        let r2 = r * r;
        for &k in self.orphans[i].iter().chain(std::iter::once(&i)) {
            let row: &[Neighbour<S>] = if r <= gather {
                cache.row(k)
            } else {
                index.radius(&points[k], r, &mut self.scan);
                &self.scan
            };
            // Rows are in (squared distance, index) order: the first live one is the nearest.
            match row
                .iter()
                .find(|nb| nb.dist2 <= r2 && live[nb.index].load(Ordering::Relaxed))
            {
                Some(nb) => self.moves.push((nb.index, k)),
                None => {
                    self.pinned[i] = true;
                    return false;
                }
            }
        }
        true
    }

    /// Records the removal of `i` that [`Cover::allows`] just allowed.
    pub(super) fn commit(&mut self, i: usize) {
        self.orphans[i].clear();
        for &(owner, k) in &self.moves {
            self.orphans[owner].push(k);
        }
    }

    /// Grows the radius by [`RELAX`] and unpins every pinned point, returning them in id
    /// order; `None` (and no change) if none was pinned.
    pub(super) fn relax(&mut self) -> Option<Vec<usize>> {
        let freed: Vec<usize> = (0..self.pinned.len())
            .filter(|&j| std::mem::take(&mut self.pinned[j]))
            .collect();
        if freed.is_empty() {
            return None;
        }
        self.radius *= RELAX;
        Some(freed)
    }
}
