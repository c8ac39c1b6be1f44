//! A kd-tree index over kiddo's immutable tree.

use std::num::NonZeroUsize;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use super::{
    Neighbour, SpatialIndex, dist2_upper, keep_nearest, neighbour_key, sort_neighbours,
    valid_point, valid_radius_query,
};
use crate::{Point3, Real};

/// A static kd-tree: the default index for MLS neighbourhoods.
///
/// kiddo's tree is built over `f64` copies of the coordinates, so one code path serves both
/// precisions; it only proposes candidates, from a radius widened by the rounding error of a
/// distance in `S`, and the final membership and order use the exact predicate in `S` shared
/// by every index (see the [module documentation](super)).
///
/// Radius queries stream kiddo's candidates through a visitor, so they allocate nothing
/// beyond the caller's buffer. A k-nearest query asks kiddo for `k + 1` candidates (kiddo
/// returns them in a `Vec`, the one allocation per query); when the `k`-th and `(k + 1)`-th
/// are further apart than rounding can blur, the `k` are certain, otherwise a radius pass
/// settles ties.
#[derive(Debug)]
pub struct KdTreeIndex<S: Real> {
    /// `None` when there are no finite points, or when kiddo cannot build a tree (more
    /// than `u32::MAX` points); queries then scan `points`.
    tree: Option<ImmutableKdTree<f64, 3>>,
    /// The finite points, in tree item order, for the exact predicate.
    points: Vec<Point3<S>>,
    /// Tree item → index in the caller's slice (non-finite points are left out).
    items: Vec<usize>,
}

fn coords<S: Real>(p: &Point3<S>) -> [f64; 3] {
    [p.x.as_f64(), p.y.as_f64(), p.z.as_f64()]
}

impl<S: Real> KdTreeIndex<S> {
    /// Builds the tree over a copy of `points`. Non-finite points are left out and never
    /// returned.
    pub fn new(points: &[Point3<S>]) -> Self {
        let (items, points): (Vec<usize>, Vec<Point3<S>>) = points
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, p)| valid_point(p))
            .unzip();
        let flat: Vec<[f64; 3]> = points.iter().map(coords).collect();
        let tree = if flat.is_empty() {
            None
        } else {
            ImmutableKdTree::new_from_slice(&flat).ok()
        };
        KdTreeIndex {
            tree,
            points,
            items,
        }
    }

    /// The candidate for tree item `item`, with its squared distance in `S`.
    fn neighbour(&self, item: usize, query: &Point3<S>) -> Neighbour<S> {
        Neighbour {
            index: self.items[item],
            dist2: (self.points[item] - query).norm_squared(),
        }
    }

    /// Appends every point whose `f64` squared distance (kiddo's) is at most `reach2` and
    /// whose squared distance in `S` is at most `r2`.
    fn collect_within(&self, query: &Point3<S>, reach2: f64, r2: S, out: &mut Vec<Neighbour<S>>) {
        let mut keep = |item: usize| {
            let n = self.neighbour(item, query);
            if n.dist2 <= r2 {
                out.push(n);
            }
        };
        match &self.tree {
            Some(tree) => tree
                .query(&coords(query))
                .within::<SquaredEuclidean<f64>>(reach2)
                .unsorted()
                .visit(|hit| keep(hit.item as usize)),
            None => (0..self.points.len()).for_each(keep),
        }
    }
}

/// Sorts nearly sorted neighbours into the shared order (see [`sort_neighbours`]): by
/// insertion, in time linear in the length plus the moves.
fn insertion_sort<S: Real>(out: &mut [Neighbour<S>]) {
    for i in 1..out.len() {
        let n = out[i];
        let key = neighbour_key(&n);
        let mut j = i;
        while j > 0 && neighbour_key(&out[j - 1]) > key {
            out[j] = out[j - 1];
            j -= 1;
        }
        out[j] = n;
    }
}

impl<S: Real> SpatialIndex<S> for KdTreeIndex<S> {
    fn len(&self) -> usize {
        self.items.len()
    }

    fn is_complete(&self) -> bool {
        true
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        self.radius_unordered(query, radius, out);
        sort_neighbours(out);
    }

    /// The points within `radius` in the order kiddo's tree visits them from `query`: a
    /// function of the tree and the query.
    fn radius_unordered(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        if !valid_radius_query(query, radius) {
            return;
        }
        let r2 = radius * radius;
        let reach2 = if r2.is_finite_value() {
            dist2_upper::<S>(r2.as_f64())
        } else {
            f64::INFINITY
        };
        self.collect_within(query, reach2, r2, out);
    }

    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        if k == 0 || !valid_point(query) {
            return;
        }
        let everything = S::of_f64(f64::INFINITY);
        let tree = match &self.tree {
            Some(tree) if k < self.points.len() => tree,
            // Every point is among the k nearest (or there is no tree to ask).
            _ => {
                self.collect_within(query, f64::INFINITY, everything, out);
                keep_nearest(out, k);
                return;
            }
        };
        let Some(k1) = NonZeroUsize::new(k + 1) else {
            return;
        };
        // Sorted by kiddo's distance, which orders nearly as the shared order does: the
        // insertion sort below then makes few moves.
        let mut nearest = tree
            .query(&coords(query))
            .nearest_n::<SquaredEuclidean<f64>>(k1)
            .execute();
        // Split off the (k + 1)-th: kiddo's k nearest are the rest.
        let Some(next) = nearest.pop().map(|n| n.distance) else {
            return;
        };
        let kth = nearest.last().map_or(0.0, |n| n.distance);
        // In S, a point of kiddo's k is at most `upper(kth)` and any other point at least
        // `lower(next)`: when these are apart, kiddo's k are the k nearest in S too (unless
        // their distances overflow S, where they would tie at +inf).
        let reach2 = dist2_upper::<S>(dist2_upper::<S>(kth));
        let reach2 = if reach2 < S::MAX.as_f64() {
            reach2
        } else {
            f64::INFINITY
        };
        if reach2 < super::dist2_lower::<S>(next) {
            out.extend(
                nearest
                    .iter()
                    .map(|n| self.neighbour(n.item as usize, query)),
            );
            insertion_sort(out);
        } else {
            // Near-ties at the k-th distance: gather every point that could rank among the
            // k nearest in S, and let the shared order decide.
            self.collect_within(query, reach2, everything, out);
            keep_nearest(out, k);
        }
    }
}
