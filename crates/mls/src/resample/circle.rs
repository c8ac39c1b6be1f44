//! The largest empty circle of a local Voronoi diagram (section 2.4.2), through spade's
//! Delaunay triangulation: the circumcentres of its triangles are the Voronoi vertices, and
//! their circumcircles are empty.

use nalgebra::{Point3, Vector3};
use spade::{DelaunayTriangulation, Point2, PositionInTriangulation, Triangulation};

use crate::frame::tangents;

/// Coordinates this close to zero (in units of the reach) are snapped to zero: spade
/// rejects non-zero coordinates below about 10⁻¹⁹ in magnitude.
const SNAP: f64 = 1e-15;

/// An empty circle found on a local plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmptyCircle {
    /// Its centre, a Voronoi vertex, on the plane.
    pub centre: Point3<f64>,
    /// Its radius.
    pub radius: f64,
}

/// The largest circle, on the plane through `origin` with unit normal `normal`, that is empty
/// of the orthogonal projections of `neighbours` onto the plane, has its centre inside their
/// convex hull, and lies within the disc of radius `reach` about `origin`.
///
/// The candidates are the circumcircles of the Delaunay triangulation of the projected
/// points: their centres are the vertices of the Voronoi diagram and they contain no point
/// (section 2.4.2). The hull keeps circles off the surface's boundary; the disc keeps them
/// where `neighbours` holds every point, when `neighbours` are all the points within
/// `reach` of `origin` (a k-nearest query's k-th distance, say). `None` when no triangle
/// qualifies: fewer than three points, all on a line, or no circle within the disc.
pub fn largest_empty_circle(
    origin: &Point3<f64>,
    normal: &Vector3<f64>,
    neighbours: &[Point3<f64>],
    reach: f64,
) -> Option<EmptyCircle> {
    if !(reach.is_finite() && reach > 0.0) || neighbours.len() < 3 {
        return None;
    }
    let (u, v) = tangents(normal);
    let snap = |x: f64| if x.abs() < SNAP { 0.0 } else { x };
    let planar: Vec<Point2<f64>> = neighbours
        .iter()
        .map(|p| {
            let d = (p - origin) / reach;
            Point2::new(snap(u.dot(&d)), snap(v.dot(&d)))
        })
        .collect();
    let tri = DelaunayTriangulation::<Point2<f64>>::bulk_load(planar).ok()?;
    let mut best: Option<(Point2<f64>, f64)> = None;
    for face in tri.inner_faces() {
        let (c, r2) = face.circumcircle();
        let r = r2.sqrt();
        if !r.is_finite() || (c.x * c.x + c.y * c.y).sqrt() + r > 1.0 {
            continue;
        }
        if best.is_some_and(|(_, b)| b >= r) {
            continue;
        }
        if matches!(
            tri.locate(c),
            PositionInTriangulation::OutsideOfConvexHull(_)
                | PositionInTriangulation::NoTriangulation
        ) {
            continue;
        }
        best = Some((c, r));
    }
    best.map(|(c, r)| EmptyCircle {
        centre: origin + (u * c.x + v * c.y) * reach,
        radius: r * reach,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_grid_with_a_missing_point() {
        // A 5 × 5 grid of spacing 1 on a tilted plane, its centre point removed.
        let n = Vector3::new(0.0, 1.0, 1.0).normalize();
        let (u, v) = tangents(&n);
        let origin = Point3::new(1.0, 2.0, 3.0);
        let grid: Vec<Point3<f64>> = (0..25)
            .filter(|&i| i != 12)
            .map(|i| origin + u * ((i % 5) as f64 - 2.0) + v * ((i / 5) as f64 - 2.0))
            .collect();
        let c = largest_empty_circle(&origin, &n, &grid, 3.0).unwrap();
        // The hole: a circle of radius 1 through the four points around the centre.
        assert!((c.radius - 1.0).abs() < 1e-12, "{c:?}");
        assert!((c.centre - origin).norm() < 1e-12);
        // Without the hole, the grid's cells give circles of radius √2/2.
        let full: Vec<Point3<f64>> = (0..25)
            .map(|i| origin + u * ((i % 5) as f64 - 2.0) + v * ((i / 5) as f64 - 2.0))
            .collect();
        let c = largest_empty_circle(&origin, &n, &full, 3.0).unwrap();
        assert!((c.radius - 0.5f64.sqrt()).abs() < 1e-12);
        // A line has no circle.
        let line: Vec<Point3<f64>> = (0..5).map(|i| origin + u * i as f64).collect();
        assert!(largest_empty_circle(&origin, &n, &line, 3.0).is_none());
    }
}
