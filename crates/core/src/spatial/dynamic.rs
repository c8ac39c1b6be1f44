//! A mutable index with insertion and removal (for resampling). TO BE WRITTEN by the spatial helper.

use super::{Neighbour, SpatialIndex};
use crate::{Point3, Real};

/// Placeholder being replaced in this session.
pub struct DynamicIndex<S: Real> {
    points: Vec<Option<Point3<S>>>,
}

impl<S: Real> SpatialIndex<S> for DynamicIndex<S> {
    fn len(&self) -> usize {
        self.points.len()
    }
    fn radius(&self, _query: &Point3<S>, _radius: S, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        unimplemented!()
    }
    fn knn(&self, _query: &Point3<S>, _k: usize, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        unimplemented!()
    }
}
