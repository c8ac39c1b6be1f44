//! A kd-tree built on its first query, for code that must hand an index to a consumer
//! that may answer every query through its own structure (a grid over the same slice, once
//! it sees a complete index: [`SpatialIndex::is_complete`]) and never ask it.

use std::sync::OnceLock;

use super::{KdTreeIndex, Neighbour, SpatialIndex, valid_point};
use crate::{Point3, Real};

/// A [`KdTreeIndex`] over `points`, built when first queried (once, whichever thread asks
/// first); its answers are the tree's, to the bit.
pub struct LazyKdTree<'a, S: Real> {
    points: &'a [Point3<S>],
    finite: usize,
    tree: OnceLock<KdTreeIndex<S>>,
}

impl<'a, S: Real> LazyKdTree<'a, S> {
    /// The index of `points`, not built yet.
    pub fn new(points: &'a [Point3<S>]) -> Self {
        LazyKdTree {
            points,
            finite: points.iter().filter(|p| valid_point(p)).count(),
            tree: OnceLock::new(),
        }
    }

    /// True once a query has built the tree.
    pub fn is_built(&self) -> bool {
        self.tree.get().is_some()
    }

    fn tree(&self) -> &KdTreeIndex<S> {
        self.tree.get_or_init(|| KdTreeIndex::new(self.points))
    }
}

impl<S: Real> SpatialIndex<S> for LazyKdTree<'_, S> {
    fn len(&self) -> usize {
        self.finite
    }

    fn is_complete(&self) -> bool {
        true
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        self.tree().radius(query, radius, out);
    }

    fn radius_unordered(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        self.tree().radius_unordered(query, radius, out);
    }

    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>) {
        self.tree().knn(query, k, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_as_the_tree_and_builds_only_when_asked() {
        let points: Vec<Point3<f64>> = (0..500)
            .map(|i| {
                let t = i as f64 * 0.37;
                Point3::new(t.sin(), t.cos(), 0.01 * t)
            })
            .chain([Point3::new(f64::NAN, 0.0, 0.0)])
            .collect();
        let lazy = LazyKdTree::new(&points);
        let tree = KdTreeIndex::new(&points);
        assert_eq!(lazy.len(), tree.len());
        assert!(lazy.is_complete() && !lazy.is_built());
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for q in points.iter().step_by(7) {
            lazy.radius(q, 0.3, &mut a);
            tree.radius(q, 0.3, &mut b);
            assert_eq!(a, b);
            lazy.radius_unordered(q, 0.3, &mut a);
            tree.radius_unordered(q, 0.3, &mut b);
            assert_eq!(a, b);
            lazy.knn(q, 9, &mut a);
            tree.knn(q, 9, &mut b);
            assert_eq!(a, b);
        }
        assert!(lazy.is_built());
    }
}
