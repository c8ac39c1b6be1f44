//! A linear scan over all points: the reference index in tests, and the fastest choice for a
//! few dozen points.

use super::{
    Neighbour, SpatialIndex, keep_nearest, sort_neighbours, valid_point, valid_radius_query,
};
use crate::{Point3, Real};

/// Brute-force search: every query visits every point.
#[derive(Clone, Debug)]
pub struct BruteForce<S: Real> {
    /// The finite points, with their index in the caller's slice.
    points: Vec<(usize, Point3<S>)>,
}

impl<S: Real> BruteForce<S> {
    /// An index over a copy of `points`. Non-finite points are left out and never returned.
    pub fn new(points: &[Point3<S>]) -> Self {
        BruteForce {
            points: points
                .iter()
                .copied()
                .enumerate()
                .filter(|(_, p)| valid_point(p))
                .collect(),
        }
    }
}

impl<S: Real> SpatialIndex<S> for BruteForce<S> {
    fn len(&self) -> usize {
        self.points.len()
    }

    fn is_complete(&self) -> bool {
        true
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        if !valid_radius_query(query, radius) {
            return;
        }
        let r2 = radius * radius;
        for &(index, p) in &self.points {
            let dist2 = (p - query).norm_squared();
            if dist2 <= r2 {
                out.push(Neighbour { index, dist2 });
            }
        }
        sort_neighbours(out);
    }

    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        if k == 0 || !valid_point(query) {
            return;
        }
        out.extend(self.points.iter().map(|&(index, p)| Neighbour {
            index,
            dist2: (p - query).norm_squared(),
        }));
        keep_nearest(out, k);
    }
}
