//! A kd-tree index over kiddo's immutable tree.

use std::num::NonZeroUsize;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use super::{Neighbour, SpatialIndex, sort_neighbours, valid_point, valid_radius_query};
use crate::{Point3, Real};

/// A static kd-tree: the default index for MLS neighbourhoods.
///
/// kiddo's tree is built over `f64` copies of the coordinates, so one code path serves both
/// precisions; it only proposes candidates, from a slightly enlarged radius, and the final
/// membership and order use the exact predicate in `S` shared by every index (see the
/// [module documentation](super)).
pub struct KdTreeIndex<S: Real> {
    tree: Option<ImmutableKdTree<f64, 3>>,
    /// The indexed points, in `S`, for the exact predicate.
    points: Vec<Point3<S>>,
    /// Tree item → index in the caller's slice (non-finite points are left out of the tree).
    items: Vec<usize>,
    /// Bound on the rounding error of a distance in `S` at this set's coordinate scale.
    slack: f64,
}

impl<S: Real> KdTreeIndex<S> {
    /// Builds the tree over a copy of `points`. Non-finite points are never returned.
    pub fn new(points: &[Point3<S>]) -> Self {
        let mut coords = Vec::with_capacity(points.len());
        let mut items = Vec::with_capacity(points.len());
        let mut scale = 0.0f64;
        for (i, p) in points.iter().enumerate() {
            if valid_point(p) {
                let c = [p.x.as_f64(), p.y.as_f64(), p.z.as_f64()];
                scale = c.iter().fold(scale, |m, v| m.max(v.abs()));
                coords.push(c);
                items.push(i);
            }
        }
        let tree = if coords.is_empty() {
            None
        } else {
            ImmutableKdTree::new_from_slice(&coords).ok()
        };
        KdTreeIndex {
            tree,
            points: points.to_vec(),
            items,
            slack: 8.0 * S::EPSILON.as_f64() * scale.max(f64::MIN_POSITIVE),
        }
    }

    /// The candidate search radius, squared, for an exact radius `r`: enlarged by the rounding
    /// error of a distance in `S`, so no point the exact predicate accepts is missed.
    fn candidate_radius2(&self, r: f64) -> f64 {
        let r = r * (1.0 + 1e-6) + self.slack;
        r * r
    }

    /// Exact-predicate filter of the tree's candidates within `radius` (in `S`).
    fn collect_within(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        let Some(tree) = &self.tree else { return };
        let q = [query.x.as_f64(), query.y.as_f64(), query.z.as_f64()];
        let r2 = radius * radius;
        let found = tree
            .query(&q)
            .within::<SquaredEuclidean<f64>>(self.candidate_radius2(radius.as_f64()))
            .unsorted()
            .execute();
        for hit in found {
            let index = self.items[hit.item as usize];
            let dist2 = (self.points[index] - query).norm_squared();
            if dist2 <= r2 {
                out.push(Neighbour { index, dist2 });
            }
        }
        sort_neighbours(out);
    }
}

impl<S: Real> SpatialIndex<S> for KdTreeIndex<S> {
    fn len(&self) -> usize {
        self.items.len()
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        if !valid_radius_query(query, radius) {
            return;
        }
        self.collect_within(query, radius, out);
    }

    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        let (Some(tree), Some(k_nz)) = (&self.tree, NonZeroUsize::new(k)) else {
            return;
        };
        if !valid_point(query) {
            return;
        }
        let q = [query.x.as_f64(), query.y.as_f64(), query.z.as_f64()];
        let nearest = tree
            .query(&q)
            .nearest_n::<SquaredEuclidean<f64>>(k_nz)
            .execute();
        let Some(kth) = nearest.iter().map(|n| n.distance).reduce(f64::max) else {
            return;
        };
        // Gather every point that could tie with, or under exact arithmetic in `S` beat,
        // the k-th candidate; then the shared order decides.
        let reach = S::of_f64(kth.sqrt() * (1.0 + 1e-6) + self.slack);
        self.collect_within(query, reach, out);
        out.truncate(k);
    }
}
