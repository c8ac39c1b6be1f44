//! Axis-aligned bounding boxes.

use crate::{Point3, Real, Vector3};

/// An axis-aligned box, `min <= max` on every axis once it holds a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundingBox<S: Real> {
    /// The corner with the smallest coordinates.
    pub min: Point3<S>,
    /// The corner with the largest coordinates.
    pub max: Point3<S>,
}

impl<S: Real> BoundingBox<S> {
    /// The box of the given points, or `None` when there are none.
    pub fn of_points<'a, I>(points: I) -> Option<Self>
    where
        I: IntoIterator<Item = &'a Point3<S>>,
    {
        let mut iter = points.into_iter();
        let first = iter.next()?;
        let mut b = BoundingBox {
            min: *first,
            max: *first,
        };
        for p in iter {
            b.grow(p);
        }
        Some(b)
    }

    /// Extends the box to contain `p`.
    pub fn grow(&mut self, p: &Point3<S>) {
        for a in 0..3 {
            if p[a] < self.min[a] {
                self.min[a] = p[a];
            }
            if p[a] > self.max[a] {
                self.max[a] = p[a];
            }
        }
    }

    /// The edge lengths `max - min`.
    pub fn extent(&self) -> Vector3<S> {
        self.max - self.min
    }

    /// The length of the diagonal, the usual unit for relative tolerances.
    pub fn diagonal(&self) -> S {
        self.extent().norm()
    }

    /// The centre of the box.
    pub fn center(&self) -> Point3<S> {
        nalgebra::center(&self.min, &self.max)
    }

    /// True when `p` lies inside or on the box.
    pub fn contains(&self, p: &Point3<S>) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_of_points() {
        let pts = [Point3::new(0.0, 1.0, 2.0), Point3::new(-1.0, 3.0, 2.5)];
        let b = BoundingBox::<f64>::of_points(&pts).unwrap();
        assert_eq!(b.min, Point3::new(-1.0, 1.0, 2.0));
        assert_eq!(b.max, Point3::new(0.0, 3.0, 2.5));
        assert!((b.diagonal() - (1.0f64 + 4.0 + 0.25).sqrt()).abs() < 1e-12);
        assert!(b.contains(&Point3::new(-0.5, 2.0, 2.2)));
        assert!(!b.contains(&Point3::new(0.5, 2.0, 2.2)));
        assert!(BoundingBox::<f32>::of_points(&[]).is_none());
    }
}
