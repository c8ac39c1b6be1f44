//! Triangulation of polygons: a fan from the first corner when the polygon is convex in its
//! best-fit plane, ear clipping in that plane otherwise.
//!
//! The best-fit plane's normal is Newell's (the sum of the edges' cross terms, exact for
//! planar polygons and robust for nearly planar ones). The work is done in `f64`, whatever the
//! mesh's scalar, since it only decides which diagonals to use.

use super::pairing::Flat;
use crate::{Point3, Real};

/// The triangles of `flat`'s faces, each keeping its polygon's source index and orientation.
///
/// Triangles come out in face order, and a triangle face is copied as it is.
pub(super) fn triangulate<S: Real>(positions: &[Point3<S>], flat: &Flat) -> Flat {
    let corners = flat.idx.len();
    let triangles = corners.saturating_sub(2 * flat.face_count());
    let mut out = Flat::with_capacity(triangles, 3 * triangles);
    let mut plane = Vec::new();
    let mut ring = Vec::new();
    for f in 0..flat.face_count() {
        let polygon = &flat.idx[flat.corners(f)];
        let source = flat.source[f];
        if polygon.len() == 3 {
            out.push(polygon, source);
            continue;
        }
        project(positions, polygon, &mut plane);
        let emit = &mut |a: usize, b: usize, c: usize| {
            out.push(&[polygon[a], polygon[b], polygon[c]], source);
        };
        if plane.is_empty() || is_convex(&plane) {
            (1..polygon.len() - 1).for_each(|k| emit(0, k, k + 1));
        } else {
            clip_ears(&plane, &mut ring, emit);
        }
    }
    out
}

/// The polygon's corners in 2-D coordinates of its best-fit plane, counter-clockwise about
/// the Newell normal; left empty when that normal is zero or not finite.
fn project<S: Real>(positions: &[Point3<S>], polygon: &[u32], plane: &mut Vec<[f64; 2]>) {
    plane.clear();
    let point = |k: usize| {
        let p = positions[polygon[k] as usize];
        [p.x.as_f64(), p.y.as_f64(), p.z.as_f64()]
    };
    let n = polygon.len();
    if n == 0 {
        return;
    }
    // The mean of the offsets from the first corner, then back: a sum of raw coordinates
    // would lose the polygon's size to its distance from the origin.
    let base = point(0);
    let mut centre = [0.0; 3];
    for k in 0..n {
        let p = point(k);
        (0..3).for_each(|i| centre[i] += (p[i] - base[i]) / n as f64);
    }
    (0..3).for_each(|i| centre[i] += base[i]);
    let mut normal = [0.0f64; 3];
    for k in 0..n {
        let (p, q) = (point(k), point((k + 1) % n));
        let (p, q) = (sub(p, centre), sub(q, centre));
        normal[0] += (p[1] - q[1]) * (p[2] + q[2]);
        normal[1] += (p[2] - q[2]) * (p[0] + q[0]);
        normal[2] += (p[0] - q[0]) * (p[1] + q[1]);
    }
    let length = dot(normal, normal).sqrt();
    if !(length.is_finite() && length > 0.0) {
        return;
    }
    let normal = normal.map(|x| x / length);
    // The axis least aligned with the normal gives the first tangent.
    let axis = if normal[0].abs() <= normal[1].abs() && normal[0].abs() <= normal[2].abs() {
        [1.0, 0.0, 0.0]
    } else if normal[1].abs() <= normal[2].abs() {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let u = cross(normal, axis);
    let u = u.map(|x| x / dot(u, u).sqrt());
    let w = cross(normal, u);
    plane.extend((0..n).map(|k| {
        let d = sub(point(k), centre);
        [dot(d, u), dot(d, w)]
    }));
}

/// True when every corner turns left (or goes straight, within rounding).
fn is_convex(plane: &[[f64; 2]]) -> bool {
    let n = plane.len();
    let tolerance = 1e-12 * extent2(plane);
    (0..n).all(|k| turn(plane[(k + n - 1) % n], plane[k], plane[(k + 1) % n]) >= -tolerance)
}

/// Ear clipping: repeatedly cuts off a convex corner whose triangle holds no other remaining
/// corner. A polygon without ears (self-intersecting or degenerate) has its current corner cut
/// off anyway, so the loop always ends with `n - 2` triangles.
fn clip_ears(plane: &[[f64; 2]], ring: &mut Vec<usize>, mut emit: impl FnMut(usize, usize, usize)) {
    ring.clear();
    ring.extend(0..plane.len());
    let tolerance = 1e-12 * extent2(plane);
    let mut k = 0;
    let mut failures = 0;
    while ring.len() > 3 {
        let m = ring.len();
        let (a, b, c) = (ring[(k + m - 1) % m], ring[k], ring[(k + 1) % m]);
        let ear = turn(plane[a], plane[b], plane[c]) > tolerance
            && ring.iter().all(|&p| {
                p == a || p == b || p == c || !inside(plane[p], plane[a], plane[b], plane[c])
            });
        if ear || failures >= m {
            emit(a, b, c);
            ring.remove(k);
            k %= ring.len();
            failures = 0;
        } else {
            k = (k + 1) % m;
            failures += 1;
        }
    }
    emit(ring[0], ring[1], ring[2]);
}

/// Twice the signed area of the triangle `a b c`: positive for a left turn.
fn turn(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
}

/// True when `p` is inside or on the counter-clockwise triangle `a b c`.
fn inside(p: [f64; 2], a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    turn(a, b, p) >= 0.0 && turn(b, c, p) >= 0.0 && turn(c, a, p) >= 0.0
}

/// The squared size of the polygon's bounding box, to scale tolerances.
fn extent2(plane: &[[f64; 2]]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in plane {
        for i in 0..2 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    (hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(points: &[[f64; 2]]) -> Vec<[u32; 3]> {
        let positions: Vec<Point3<f64>> = points
            .iter()
            .map(|p| Point3::new(p[0], p[1], 0.0))
            .collect();
        let mut flat = Flat::with_capacity(1, points.len());
        let polygon: Vec<u32> = (0..points.len() as u32).collect();
        flat.push(&polygon, 0);
        let out = triangulate(&positions, &flat);
        out.idx.chunks(3).map(|t| [t[0], t[1], t[2]]).collect()
    }

    fn area(points: &[[f64; 2]], t: &[u32; 3]) -> f64 {
        let p = |k: u32| points[k as usize];
        turn(p(t[0]), p(t[1]), p(t[2])) / 2.0
    }

    #[test]
    fn convex_quad_is_a_fan() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(run(&square), vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn concave_polygon_is_ear_clipped_with_positive_triangles() {
        // A pentagon whose first corner is reflex, so a fan from it would fold over.
        let l = &[[1.0, 1.0], [0.0, 2.0], [0.0, 0.0], [2.0, 0.0], [2.0, 1.0]];
        let triangles = run(l);
        assert_eq!(triangles.len(), 3);
        let total: f64 = triangles.iter().map(|t| area(l, t)).sum();
        assert!(triangles.iter().all(|t| area(l, t) > 0.0), "{triangles:?}");
        let shoelace: f64 = (0..l.len())
            .map(|k| {
                let (p, q) = (l[k], l[(k + 1) % l.len()]);
                p[0] * q[1] - q[0] * p[1]
            })
            .sum::<f64>()
            / 2.0;
        assert!((total - shoelace).abs() < 1e-12);
    }
}
