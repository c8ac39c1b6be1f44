//! The largest empty circle of a local Voronoi diagram (section 2.4.2), through a Delaunay
//! triangulation: the circumcentres of its triangles are the Voronoi vertices, and their
//! circumcircles are empty. The circle of a point is found with a [`SmallDelaunay`] (the hot
//! path of up-sampling builds one per point); a refinement, which inserts centres one by one
//! into a larger neighbourhood, uses spade's triangulation.

use nalgebra::{Point3, Vector3};
use std::collections::BinaryHeap;

use spade::handles::{FixedFaceHandle, FixedVertexHandle, InnerTag};
use spade::{DelaunayTriangulation, Point2, PositionInTriangulation, Triangulation};

use super::delaunay::SmallDelaunay;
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
    Planar::default().largest_empty_circle(origin, normal, neighbours, reach)
}

/// Delaunay triangulations on a local plane, kept between calls so that their buffers are
/// reused (one per thread): the hot path of up-sampling builds one per point.
#[derive(Default)]
pub(crate) struct Planar {
    tri: DelaunayTriangulation<Point2<f64>>,
    /// The small triangulation of [`Planar::largest_empty_circle`].
    small: SmallDelaunay,
    /// Circumcircles of its triangles, as (r², centre).
    faces: Vec<(f64, Point2<f64>)>,
    /// The faces around a vertex just inserted by [`Planar::refine`].
    around: Vec<FixedFaceHandle<InnerTag>>,
}

/// The plane through `origin` with unit normal `normal`, in units of `scale`: its tangent
/// axes and a map to them.
struct LocalPlane {
    origin: Point3<f64>,
    u: Vector3<f64>,
    v: Vector3<f64>,
    scale: f64,
}

impl LocalPlane {
    fn new(origin: &Point3<f64>, normal: &Vector3<f64>, scale: f64) -> Self {
        let (u, v) = tangents(normal);
        LocalPlane {
            origin: *origin,
            u,
            v,
            scale,
        }
    }

    fn to_plane(&self, p: &Point3<f64>) -> Point2<f64> {
        let snap = |x: f64| if x.abs() < SNAP { 0.0 } else { x };
        let d = (p - self.origin) / self.scale;
        Point2::new(snap(self.u.dot(&d)), snap(self.v.dot(&d)))
    }

    fn to_world(&self, c: Point2<f64>) -> Point3<f64> {
        self.origin + (self.u * c.x + self.v * c.y) * self.scale
    }
}

/// What bounds the refinement of one local Delaunay triangulation ([`Planar::refine`]).
pub(crate) struct RefineLimits {
    /// Centres farther than this from the origin (on the plane) are not inserted.
    pub trust: f64,
    /// Circles reaching farther than this from the origin are not inserted: the disc where
    /// the neighbourhood holds every point.
    pub complete: f64,
    /// Most centres to insert.
    pub max: usize,
}

impl Planar {
    /// Triangulates the projections of `points` onto `plane`; false when spade rejects one.
    fn triangulate(&mut self, plane: &LocalPlane, points: &[Point3<f64>]) -> bool {
        self.tri.clear();
        let mut hint = None;
        // In the given order, nearest first for a k-nearest query: each point then lands
        // next to the one before, where the walk from the hint is short (about a fifth
        // faster than farthest first for 24 neighbours).
        for p in points {
            let q = plane.to_plane(p);
            let h = match hint {
                Some(h) => self.tri.insert_with_hint(q, h),
                None => self.tri.insert(q),
            };
            match h {
                Ok(h) => hint = Some(h),
                Err(_) => return false,
            }
        }
        true
    }

    /// [`largest_empty_circle`], reusing the buffers: the same circle.
    ///
    /// The triangulation is a [`SmallDelaunay`]: exact predicates, like spade's, the same
    /// triangles, and the circumcircles computed as it builds them.
    pub(crate) fn largest_empty_circle(
        &mut self,
        origin: &Point3<f64>,
        normal: &Vector3<f64>,
        neighbours: &[Point3<f64>],
        reach: f64,
    ) -> Option<EmptyCircle> {
        if !(reach.is_finite() && reach > 0.0) || neighbours.len() < 3 {
            return None;
        }
        let plane = LocalPlane::new(origin, normal, reach);
        let small = &mut self.small;
        if !small.build(neighbours.iter().map(|p| {
            let q = plane.to_plane(p);
            [q.x, q.y]
        })) {
            return None;
        }
        self.faces.clear();
        for (c, r2) in small.circles() {
            // Where r² or |c|² exceeds 1 (with a margin for the rounding of the square
            // roots), the circle does not lie within the disc.
            if !(r2 <= 1.0 + 1e-9 && c[0] * c[0] + c[1] * c[1] <= 1.0 + 1e-9) {
                continue;
            }
            let r = r2.sqrt();
            if r.is_finite() && (c[0] * c[0] + c[1] * c[1]).sqrt() + r <= 1.0 {
                self.faces.push((r2, Point2::new(c[0], c[1])));
            }
        }
        // Largest first (ties by position, for determinism): the first in the hull wins.
        let order = |a: &(f64, Point2<f64>), b: &(f64, Point2<f64>)| {
            a.0.total_cmp(&b.0)
                .then(b.1.x.total_cmp(&a.1.x))
                .then(b.1.y.total_cmp(&a.1.y))
        };
        let (r2, c) = loop {
            let (i, f) = self
                .faces
                .iter()
                .enumerate()
                .max_by(|a, b| order(a.1, b.1))?;
            if small.in_hull([f.1.x, f.1.y]) {
                break *f;
            }
            self.faces.swap_remove(i);
        };
        Some(EmptyCircle {
            centre: plane.to_world(c),
            radius: r2.sqrt() * reach,
        })
    }

    /// Local Delaunay refinement (section 2.4.2, many centres per triangulation): triangulates
    /// `neighbours` on the plane through `origin` with normal `normal`, inserts `first` if
    /// given, then repeatedly inserts the centre of the largest remaining empty circle whose
    /// centre lies in the neighbours' convex hull within `limits.trust` of the origin, whose
    /// circle lies within `limits.complete`, and whose radius times `stretch(centre)` exceeds
    /// `bound` (`stretch` is the factor by which the surface there lengthens distances on the
    /// plane; 1 for a flat surface). Appends the inserted centres, in order, to `out` (on the
    /// plane, in world coordinates; `first`, when given, always, even where the triangulation
    /// fails).
    ///
    /// Bounded: every centre is that of an empty circle of radius above `bound / stretch`, so
    /// it lies that far from every vertex; at most `limits.max` are inserted. Circles are kept
    /// in a max-heap of faces, checked on removal against the face's current vertices (a flip
    /// reuses a face), so each insertion costs the faces it creates.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn refine(
        &mut self,
        origin: &Point3<f64>,
        normal: &Vector3<f64>,
        neighbours: &[Point3<f64>],
        first: Option<&Point3<f64>>,
        bound: f64,
        limits: &RefineLimits,
        stretch: impl Fn(&Point3<f64>) -> f64,
        out: &mut Vec<Point3<f64>>,
    ) {
        out.extend(first);
        let scale = limits.complete;
        if !(scale.is_finite() && scale > 0.0) || limits.max == 0 {
            return;
        }
        let plane = LocalPlane::new(origin, normal, scale);
        if !self.triangulate(&plane, neighbours) {
            return;
        }
        let (trust, bound) = (limits.trust / scale, bound / scale);
        let mut inserted = 0;
        if let Some(first) = first {
            if self.tri.insert(plane.to_plane(first)).is_err() {
                return;
            }
            inserted = 1;
        }
        type Entry = (u64, [FixedVertexHandle; 3], FixedFaceHandle<InnerTag>);
        let mut heap: BinaryHeap<Entry> = BinaryHeap::new();
        let push = |tri: &DelaunayTriangulation<Point2<f64>>,
                    heap: &mut BinaryHeap<Entry>,
                    face: FixedFaceHandle<InnerTag>| {
            let face = tri.face(face);
            let (c, r2) = face.circumcircle();
            let r = r2.sqrt();
            let from_origin = (c.x * c.x + c.y * c.y).sqrt();
            if !r.is_finite() || r <= bound || from_origin > trust || from_origin + r > 1.0 {
                return;
            }
            let v = face.vertices().map(|v| v.fix());
            if r * stretch(&plane.to_world(c)) <= bound
                || matches!(
                    tri.locate_with_hint(c, v[0]),
                    PositionInTriangulation::OutsideOfConvexHull(_)
                        | PositionInTriangulation::NoTriangulation
                )
            {
                return;
            }
            // Positive squares order as their bits.
            heap.push((r2.to_bits(), v, face.fix()));
        };
        // Every face to begin with; then, after each insertion, the faces around the new
        // vertex: the ones its insertion made.
        for f in self.tri.fixed_inner_faces() {
            push(&self.tri, &mut heap, f);
        }
        let mut last = None;
        loop {
            if let Some(h) = last.take() {
                self.around.clear();
                self.around.extend(
                    self.tri
                        .vertex(h)
                        .out_edges()
                        .filter_map(|e| e.face().as_inner().map(|f| f.fix())),
                );
                for &f in &self.around {
                    push(&self.tri, &mut heap, f);
                }
            }
            if inserted >= limits.max {
                break;
            }
            // The largest circle whose face still stands.
            let next = loop {
                let Some((_, v, f)) = heap.pop() else {
                    break None;
                };
                let face = self.tri.face(f);
                if face.vertices().map(|v| v.fix()) == v {
                    break Some((face.circumcircle().0, v[0]));
                }
            };
            let Some((c, hint)) = next else {
                break;
            };
            match self.tri.insert_with_hint(c, hint) {
                Ok(h) => {
                    last = Some(h);
                    out.push(plane.to_world(c));
                    inserted += 1;
                }
                Err(_) => break,
            }
        }
    }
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

    #[test]
    fn refinement_fills_a_hole_to_the_bound() {
        // A 9 × 9 grid of spacing 1 on a tilted plane, its 5 × 5 centre removed: a hole of
        // radius about 3.
        let n = Vector3::new(0.3, -0.2, 1.0).normalize();
        let (u, v) = tangents(&n);
        let origin = Point3::new(-1.0, 0.5, 2.0);
        let grid: Vec<Point3<f64>> = (0..81)
            .filter(|i| !((2..7).contains(&(i % 9)) && (2..7).contains(&(i / 9))))
            .map(|i| origin + u * ((i % 9) as f64 - 4.0) + v * ((i / 9) as f64 - 4.0))
            .collect();
        let mut planar = Planar::default();
        let hole = planar
            .largest_empty_circle(&origin, &n, &grid, 6.0)
            .expect("the hole");
        assert!(hole.radius > 2.5, "{hole:?}");
        let bound = 0.6;
        let limits = RefineLimits {
            trust: 4.0,
            complete: 5.9,
            max: 1000,
        };
        let mut out = Vec::new();
        planar.refine(
            &origin,
            &n,
            &grid,
            Some(&hole.centre),
            bound,
            &limits,
            |_| 1.0,
            &mut out,
        );
        assert_eq!(out[0], hole.centre);
        assert!(out.len() > 20 && out.len() < 1000, "{} centres", out.len());
        // Each centre was that of an empty circle above the bound: it lies that far from
        // every point before it.
        let all: Vec<Point3<f64>> = grid.iter().chain(&out).copied().collect();
        for (k, c) in out.iter().enumerate() {
            let before = &all[..grid.len() + k];
            let nearest = before
                .iter()
                .map(|p| (p - c).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest > bound * (1.0 - 1e-9), "centre {k}: {nearest}");
        }
        // Afterwards, no circle about the hole's centre is above the bound.
        let left = planar
            .largest_empty_circle(&origin, &n, &all, 3.0)
            .expect("a circle");
        assert!(left.radius <= bound * (1.0 + 1e-9), "{left:?}");
        // Without a first centre, the same hole is refined as well; a second refinement
        // finds nothing left.
        let mut again = Vec::new();
        planar.refine(
            &origin,
            &n,
            &grid,
            None,
            bound,
            &limits,
            |_| 1.0,
            &mut again,
        );
        assert!(again.len() > 20);
        let mut none = Vec::new();
        planar.refine(&origin, &n, &all, None, bound, &limits, |_| 1.0, &mut none);
        assert!(none.is_empty(), "{none:?}");
    }
}
