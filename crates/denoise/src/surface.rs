//! Triangle geometry on plain arrays: face normals, enclosed volume and its centroid,
//! closedness, and the exact distance from a point to a triangle.
//!
//! These work on a position slice and [`Polygons`], so the metrics can read any ground-truth
//! surface (even one that is not manifold) and volume restoration can run on the positions
//! of an iteration without building a mesh. Polygons with more than three corners are
//! fanned from their first corner.

use std::collections::HashMap;

use pss_core::{Point3, Polygons, Real, Vector3};
use rayon::prelude::*;

/// The triangles of `faces`, each polygon fanned from its first corner; polygons with fewer
/// than three corners are left out.
pub fn triangles(faces: &Polygons) -> Vec<[u32; 3]> {
    let mut out = Vec::with_capacity(faces.corner_count().saturating_sub(2 * faces.len()));
    for f in faces.iter() {
        for i in 1..f.len().saturating_sub(1) {
            out.push([f[0], f[i], f[i + 1]]);
        }
    }
    out
}

/// The corners of triangle `t`, or `None` when an index is out of range.
#[inline]
pub(crate) fn corners<S: Real>(positions: &[Point3<S>], t: &[u32; 3]) -> Option<[Point3<S>; 3]> {
    Some([
        *positions.get(t[0] as usize)?,
        *positions.get(t[1] as usize)?,
        *positions.get(t[2] as usize)?,
    ])
}

/// Twice the area-weighted normal of a polygon, by Newell's method: `Σ p_i × p_{i+1}`.
/// For a triangle it is the cross product of two edges; its length is twice the area.
/// Out-of-range indices count as absent corners.
pub fn polygon_area_vector<S: Real>(positions: &[Point3<S>], polygon: &[u32]) -> Vector3<S> {
    let mut n = Vector3::zeros();
    let Some(&first) = polygon.first() else {
        return n;
    };
    let Some(origin) = positions.get(first as usize) else {
        return n;
    };
    for w in polygon.windows(2).skip(1) {
        if let (Some(a), Some(b)) = (positions.get(w[0] as usize), positions.get(w[1] as usize)) {
            n += (a - origin).cross(&(b - origin));
        }
    }
    n
}

/// The signed volume enclosed by a set of consistently oriented triangles (divergence
/// theorem: `Σ ⟨p0 − o, (p1 − o) × (p2 − o)⟩ / 6`), and the centroid of the enclosed solid
/// (the same sum weighted by each tetrahedron's centroid). Both are taken about a local
/// origin `o`, the centre of the positions' bounding box ([`local_origin`]), so they do not
/// depend on where the mesh sits: a mesh in survey coordinates (10⁷ from the origin) gets
/// the volume of the same mesh at the origin to the rounding of its coordinates, where sums
/// of raw coordinates would cancel all their digits. Each triangle's terms are computed in
/// parallel, then summed in `f64` in triangle order on one thread, so the result does not
/// depend on the thread count. The centroid is `None` when the volume is zero.
pub fn volume_and_centroid<S: Real>(
    positions: &[Point3<S>],
    tris: &[[u32; 3]],
) -> (f64, Option<Point3<f64>>) {
    let o = local_origin(positions);
    let terms: Vec<Option<(f64, Vector3<f64>)>> = tris
        .par_iter()
        .with_min_len(1024)
        .map(|t| {
            let [a, b, c] = corners(positions, t)?.map(|p| p.coords.map(|x| x.as_f64()) - o);
            let det = a.dot(&b.cross(&c));
            Some((det, (a + b + c) * det))
        })
        .collect();
    let mut six_v = 0.0f64;
    let mut moment = Vector3::<f64>::zeros();
    for (det, m) in terms.into_iter().flatten() {
        six_v += det;
        moment += m;
    }
    let volume = six_v / 6.0;
    let centroid = (six_v != 0.0).then(|| Point3::from(o + moment / (4.0 * six_v)));
    (volume, centroid)
}

/// The centre of the bounding box of the finite positions, in `f64` (the origin when there
/// are none): the local origin about which geometric sums are taken, so that they keep
/// their digits however far from the coordinate origin the data sit.
pub fn local_origin<S: Real>(positions: &[Point3<S>]) -> Vector3<f64> {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in positions {
        let q = p.coords.map(|x| x.as_f64());
        if q.iter().all(|x| x.is_finite()) {
            lo = lo.inf(&q);
            hi = hi.sup(&q);
        }
    }
    if lo.x > hi.x {
        return Vector3::zeros();
    }
    // Halves first: (lo + hi) could overflow near f64::MAX.
    lo * 0.5 + hi * 0.5
}

/// True when every edge of `faces` is shared by exactly two faces that traverse it in
/// opposite directions: a closed, consistently oriented surface, whose volume is defined.
pub fn is_closed(faces: &Polygons) -> bool {
    if faces.is_empty() {
        return false;
    }
    // Directed edge → number of times it is traversed.
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(faces.corner_count());
    for f in faces.iter() {
        for i in 0..f.len() {
            let (a, b) = (f[i], f[(i + 1) % f.len()]);
            *directed.entry((a, b)).or_insert(0) += 1;
        }
    }
    directed
        .iter()
        .all(|(&(a, b), &count)| count == 1 && directed.get(&(b, a)) == Some(&1))
}

/// The squared distance from `p` to the triangle `(a, b, c)`, exactly (the closest point
/// may lie inside the triangle, on an edge or at a corner), by the Voronoi-region walk of
/// Ericson, *Real-Time Collision Detection*, section 5.1.5. Degenerate triangles work: the
/// walk then ends on an edge or corner.
pub fn point_triangle_distance2(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> f64 {
    let closest = closest_point_on_triangle(p, a, b, c);
    (p - closest).norm_squared()
}

/// The point of triangle `(a, b, c)` closest to `p` (Ericson, section 5.1.5).
pub fn closest_point_on_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Point3<f64> {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return a + ab * v;
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return a + ac * w;
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return b + (c - b) * w;
    }
    let denom = va + vb + vc;
    if denom == 0.0 {
        // Collinear corners that the edge tests above did not catch (all three coincide).
        return *a;
    }
    let v = vb / denom;
    let w = vc / denom;
    a + ab * v + ac * w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> (Vec<Point3<f64>>, Polygons) {
        let mut p = Vec::new();
        for i in 0..8 {
            p.push(Point3::new(
                (i & 1) as f64,
                ((i >> 1) & 1) as f64,
                ((i >> 2) & 1) as f64,
            ));
        }
        // Outward-facing quads of the unit cube.
        let mut f = Polygons::new();
        for q in [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ] {
            f.push(&q);
        }
        (p, f)
    }

    #[test]
    fn cube_volume_centroid_and_closedness() {
        let (p, f) = cube();
        let tris = triangles(&f);
        assert_eq!(tris.len(), 12);
        let (v, c) = volume_and_centroid(&p, &tris);
        assert!((v - 1.0).abs() < 1e-12, "volume {v}");
        let c = c.unwrap();
        assert!((c - Point3::new(0.5, 0.5, 0.5)).norm() < 1e-12);
        assert!(is_closed(&f));
        let mut open = Polygons::new();
        for q in f.iter().take(5) {
            open.push(q);
        }
        assert!(!is_closed(&open));
        let n = polygon_area_vector(&p, f.get(1).unwrap());
        assert!((n - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-12);
    }

    #[test]
    fn point_triangle_regions() {
        let a = Point3::new(0.0, 0.0, 0.0);
        let b = Point3::new(1.0, 0.0, 0.0);
        let c = Point3::new(0.0, 1.0, 0.0);
        let d =
            |x: f64, y: f64, z: f64| point_triangle_distance2(&Point3::new(x, y, z), &a, &b, &c);
        assert!(
            (d(0.2, 0.2, 0.5) - 0.25).abs() < 1e-15,
            "inside: the height"
        );
        assert!((d(-1.0, -1.0, 0.0) - 2.0).abs() < 1e-15, "corner a");
        assert!((d(0.5, -2.0, 0.0) - 4.0).abs() < 1e-15, "edge ab");
        assert!((d(1.0, 1.0, 0.0) - 0.5).abs() < 1e-15, "edge bc");
        assert!((d(3.0, 0.0, 1.0) - 5.0).abs() < 1e-15, "corner b");
        // A degenerate triangle (a segment) still gives the distance to the segment.
        let e = point_triangle_distance2(&Point3::new(0.5, 1.0, 0.0), &a, &b, &b);
        assert!((e - 1.0).abs() < 1e-15);
        let f = point_triangle_distance2(&Point3::new(0.0, 0.0, 2.0), &a, &a, &a);
        assert!((f - 4.0).abs() < 1e-15);
    }
}
