//! Quality metrics of a denoised mesh against its ground truth (issue 5, "Metrics"):
//!
//! - the mean angular error of the face normals, in degrees, between two meshes of the same
//!   connectivity ([`normal_error`]);
//! - the mean and the largest distance from the denoised vertices to the ground-truth
//!   *surface*, point to triangle, not vertex to vertex ([`MeshDistance`]);
//! - the change of enclosed volume, in percent ([`volume_change_percent`]);
//! - the symmetric Hausdorff distance between the two surfaces, vertices to surface both
//!   ways ([`hausdorff`]);
//! - the mean error of the dihedral angles on the ground truth's sharp edges, between two
//!   meshes of the same connectivity ([`sharp_edge_error`]), where a smoother that blurs
//!   creases loses even when its mean normal error is small.
//!
//! [`compare`] gathers them in one [`Metrics`] value, as `pss compare` prints it.

use pss_core::{Point3, Polygons, Real, Vector3};
use rayon::prelude::*;
use rstar::{AABB, PointDistance, RTree, RTreeObject};

use crate::error::DenoiseError;
use crate::params::greater;
use crate::surface::{self, point_triangle_distance2, polygon_area_vector};

/// The mean angle, in degrees, between the face normals of `denoised` and of `truth`, two
/// position sets over the same `faces`.
///
/// Each face's normal is its Newell normal (the cross product of two edges, for a triangle).
/// Faces that are degenerate (zero area) in either mesh have no normal and are left out; at
/// least one face must remain.
pub fn normal_error<S: Real>(
    denoised: &[Point3<S>],
    truth: &[Point3<S>],
    faces: &Polygons,
) -> Result<f64, DenoiseError> {
    if denoised.len() != truth.len() {
        return Err(DenoiseError::ConnectivityMismatch {
            what: "vertices".into(),
            expected: truth.len(),
            found: denoised.len(),
        });
    }
    let angles: Vec<Option<f64>> = faces
        .iter()
        .collect::<Vec<_>>()
        .par_iter()
        .map(|f| {
            let a = to_f64(&polygon_area_vector(denoised, f));
            let b = to_f64(&polygon_area_vector(truth, f));
            let (na, nb) = (a.norm(), b.norm());
            (na > 0.0 && nb > 0.0).then(|| {
                // atan2 of |a×b| and a·b is accurate at small angles, where acos is not.
                a.cross(&b).norm().atan2(a.dot(&b)).to_degrees()
            })
        })
        .collect();
    let (sum, count) = angles
        .iter()
        .flatten()
        .fold((0.0, 0usize), |(s, c), a| (s + a, c + 1));
    if count == 0 {
        return Err(DenoiseError::Empty(
            "no face has a normal in both meshes: every face is degenerate",
        ));
    }
    Ok(sum / count as f64)
}

fn to_f64<S: Real>(v: &Vector3<S>) -> Vector3<f64> {
    v.map(|c| c.as_f64())
}

/// One triangle of the ground truth, in `f64`, as the R-tree stores it.
struct Triangle {
    corners: [Point3<f64>; 3],
}

impl RTreeObject for Triangle {
    type Envelope = AABB<[f64; 3]>;

    fn envelope(&self) -> Self::Envelope {
        let [a, b, c] = &self.corners;
        AABB::from_points([&[a.x, a.y, a.z], &[b.x, b.y, b.z], &[c.x, c.y, c.z]])
    }
}

impl PointDistance for Triangle {
    fn distance_2(&self, point: &[f64; 3]) -> f64 {
        let [a, b, c] = &self.corners;
        point_triangle_distance2(&Point3::from(*point), a, b, c)
    }
}

/// Distances from points to a triangle mesh (the ground truth), exact: the mesh's triangles
/// in an R-tree (rstar), the nearest found by its bounding box and then measured exactly
/// ([`surface::point_triangle_distance2`]). (The distance between two MLS surfaces is
/// another measure: [`pss_mls::resample::SurfaceDistance`].)
pub struct MeshDistance {
    tree: RTree<Triangle>,
}

/// Summary of the distances from a set of points to a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistanceStats {
    /// The mean distance.
    pub mean: f64,
    /// The root mean square distance.
    pub rms: f64,
    /// The largest distance.
    pub max: f64,
}

impl MeshDistance {
    /// Indexes the triangles of `faces` over `positions` (polygons fanned into triangles).
    /// Fails when there is no triangle, or when a face names a vertex that does not exist.
    pub fn new<S: Real>(positions: &[Point3<S>], faces: &Polygons) -> Result<Self, DenoiseError> {
        let tris = surface::triangles(faces);
        let mut objects = Vec::with_capacity(tris.len());
        for t in &tris {
            let Some(c) = surface::corners(positions, t) else {
                return Err(DenoiseError::VertexOutOfRange {
                    vertex: t.iter().copied().max().unwrap_or(0) as usize,
                    count: positions.len(),
                });
            };
            objects.push(Triangle {
                corners: c.map(|p| p.map(|x| x.as_f64())),
            });
        }
        if objects.is_empty() {
            return Err(DenoiseError::Empty(
                "the ground-truth surface has no triangle",
            ));
        }
        Ok(MeshDistance {
            tree: RTree::bulk_load(objects),
        })
    }

    /// The distance from `p` to the surface.
    pub fn distance<S: Real>(&self, p: &Point3<S>) -> f64 {
        self.tree
            .nearest_neighbor_with_distance_2([p.x.as_f64(), p.y.as_f64(), p.z.as_f64()])
            .map_or(f64::INFINITY, |(_, d2)| d2.sqrt())
    }

    /// The mean, RMS and largest distance of `points` to the surface; in parallel, summed in
    /// point order, so the result does not depend on the thread count.
    pub fn stats<S: Real>(&self, points: &[Point3<S>]) -> Result<DistanceStats, DenoiseError> {
        if points.is_empty() {
            return Err(DenoiseError::Empty("no points to measure"));
        }
        let d: Vec<f64> = points.par_iter().map(|p| self.distance(p)).collect();
        let n = d.len() as f64;
        Ok(DistanceStats {
            mean: d.iter().sum::<f64>() / n,
            rms: (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
            max: d.iter().copied().fold(0.0, f64::max),
        })
    }
}

/// The change of enclosed volume from `before` to `after`, in percent of `before`
/// (negative: the mesh shrank). Fails when `before` is too close to zero to divide by.
pub fn volume_change_percent(before: f64, after: f64) -> Result<f64, DenoiseError> {
    if !greater(before.abs(), f64::MIN_POSITIVE) || !before.is_finite() || !after.is_finite() {
        return Err(DenoiseError::DegenerateVolume {
            volume: before,
            action: "compare",
        });
    }
    Ok(100.0 * (after - before) / before)
}

/// The enclosed volume of a closed surface, or `None` when `faces` is not closed and
/// consistently oriented ([`surface::is_closed`]), where the volume is not defined.
pub fn enclosed_volume<S: Real>(positions: &[Point3<S>], faces: &Polygons) -> Option<f64> {
    surface::is_closed(faces)
        .then(|| surface::volume_and_centroid(positions, &surface::triangles(faces)).0)
}

/// Every metric of a denoised mesh against its ground truth, as `pss compare` reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    /// Mean angular error of the face normals, degrees; `None` when the two meshes do not
    /// share their connectivity.
    pub normal_error_deg: Option<f64>,
    /// Distances from the denoised vertices to the ground-truth surface.
    pub distance: DistanceStats,
    /// The ground truth's bounding-box diagonal, to read the distances relative to size.
    pub truth_diagonal: f64,
    /// Enclosed volume change from the ground truth to the denoised mesh, percent; `None`
    /// when either is not closed, or the ground truth encloses no volume to divide by.
    pub volume_change_percent: Option<f64>,
    /// The symmetric Hausdorff distance between the two surfaces ([`hausdorff`]).
    pub hausdorff: f64,
    /// The dihedral-angle error on the ground truth's sharp edges ([`sharp_edge_error`]);
    /// `None` without shared connectivity or without a sharp edge.
    pub sharp_edges: Option<SharpEdgeError>,
}

/// The dihedral angle, in degrees, above which [`compare`] counts an edge of the ground
/// truth as sharp: 30°, the crease threshold of `BENCHMARKS.md` (fandisk's creases are
/// 40–90°; the facets of a smooth mesh at a typical resolution stay under 20°).
pub const SHARP_EDGE_DEG: f64 = 30.0;

/// The error of the dihedral angles on the sharp edges of a ground truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SharpEdgeError {
    /// The mean of `|θ_denoised − θ_truth|` over the sharp edges, degrees; θ is the angle
    /// between the normals of the edge's two faces (0 for a flat edge).
    pub mean_deg: f64,
    /// The number of sharp edges of the ground truth.
    pub edges: usize,
}

/// The mean of `|θ_denoised − θ_truth|` over the edges of `faces` (fanned into triangles)
/// with exactly two triangles whose dihedral angle θ in `truth` is above `sharp_deg`
/// degrees, θ being the angle between the two triangles' normals. `None` when there is no
/// such edge, or an edge has a degenerate triangle in either mesh (it is skipped).
pub fn sharp_edge_error<S: Real>(
    denoised: &[Point3<S>],
    truth: &[Point3<S>],
    faces: &Polygons,
    sharp_deg: f64,
) -> Result<Option<SharpEdgeError>, DenoiseError> {
    if denoised.len() != truth.len() {
        return Err(DenoiseError::ConnectivityMismatch {
            what: "vertices".into(),
            expected: truth.len(),
            found: denoised.len(),
        });
    }
    let tris = surface::triangles(faces);
    if let Some(bad) = tris.iter().flatten().find(|&&c| c as usize >= truth.len()) {
        return Err(DenoiseError::VertexOutOfRange {
            vertex: *bad as usize,
            count: truth.len(),
        });
    }
    // The edges with their triangles: sorted (lower corner, upper corner, triangle).
    let mut edges: Vec<(u32, u32, u32)> = Vec::with_capacity(3 * tris.len());
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), t as u32));
        }
    }
    edges.sort_unstable();
    let normal = |p: &[Point3<S>], t: u32| {
        let [a, b, c] = tris[t as usize].map(|i| p[i as usize].coords.map(|x| x.as_f64()));
        (b - a).cross(&(c - a))
    };
    let angle = |p: &[Point3<S>], s: u32, t: u32| {
        let (m, n) = (normal(p, s), normal(p, t));
        (m.norm() > 0.0 && n.norm() > 0.0).then(|| m.cross(&n).norm().atan2(m.dot(&n)).to_degrees())
    };
    let (mut sum, mut count) = (0.0, 0usize);
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        if j == i + 2 {
            let (s, t) = (edges[i].2, edges[i + 1].2);
            if let (Some(before), Some(after)) = (angle(truth, s, t), angle(denoised, s, t))
                && before > sharp_deg
            {
                sum += (after - before).abs();
                count += 1;
            }
        }
        i = j;
    }
    Ok((count > 0).then(|| SharpEdgeError {
        mean_deg: sum / count as f64,
        edges: count,
    }))
}

/// The symmetric Hausdorff distance between two surfaces, measured from the vertices:
/// the larger of the largest distance from `a`'s vertices to `b`'s surface and from `b`'s
/// vertices to `a`'s surface (point to triangle, exact). On meshes of about the same
/// resolution this is within a fraction of an edge of the distance between the continuous
/// surfaces.
pub fn hausdorff<S: Real>(
    a: (&[Point3<S>], &Polygons),
    b: (&[Point3<S>], &Polygons),
) -> Result<f64, DenoiseError> {
    let ab = MeshDistance::new(b.0, b.1)?.stats(a.0)?.max;
    let ba = MeshDistance::new(a.0, a.1)?.stats(b.0)?.max;
    Ok(ab.max(ba))
}

/// Measures `denoised` against `truth` (see [`Metrics`]). The face normal error needs the
/// same faces in both; the distances and the volume do not.
pub fn compare<S: Real>(
    denoised: (&[Point3<S>], &Polygons),
    truth: (&[Point3<S>], &Polygons),
) -> Result<Metrics, DenoiseError> {
    let same_connectivity = denoised.0.len() == truth.0.len() && denoised.1 == truth.1;
    let (normal_error_deg, sharp_edges) = if same_connectivity {
        (
            Some(normal_error(denoised.0, truth.0, truth.1)?),
            sharp_edge_error(denoised.0, truth.0, truth.1, SHARP_EDGE_DEG)?,
        )
    } else {
        (None, None)
    };
    let distance = MeshDistance::new(truth.0, truth.1)?.stats(denoised.0)?;
    let back = MeshDistance::new(denoised.0, denoised.1)?.stats(truth.0)?;
    let volume_change_percent = match (
        enclosed_volume(truth.0, truth.1),
        enclosed_volume(denoised.0, denoised.1),
    ) {
        // A ground truth that encloses no volume (flat, or degenerate) has no volume change
        // to report: n/a, like an open mesh, rather than a failure of the whole comparison.
        (Some(before), Some(after)) => volume_change_percent(before, after).ok(),
        _ => None,
    };
    Ok(Metrics {
        normal_error_deg,
        distance,
        truth_diagonal: diagonal(truth.0),
        volume_change_percent,
        hausdorff: distance.max.max(back.max),
        sharp_edges,
    })
}

/// The length of the bounding-box diagonal of `points` (zero when empty).
pub fn diagonal<S: Real>(points: &[Point3<S>]) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        let q = p.coords.map(|c| c.as_f64());
        lo = lo.inf(&q);
        hi = hi.sup(&q);
    }
    if points.is_empty() {
        0.0
    } else {
        (hi - lo).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> (Vec<Point3<f64>>, Polygons) {
        let p = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ];
        (p, Polygons::from_triangles(&[[0, 1, 2], [0, 2, 3]]))
    }

    #[test]
    fn normal_error_of_a_tilted_face() {
        let (p, f) = square();
        let mut q = p.clone();
        assert_eq!(normal_error(&q, &p, &f).unwrap(), 0.0);
        // Lift corner 3 so that the second triangle tilts by 45 degrees about the diagonal
        // direction: its normal turns by atan(√2) ≈ 54.7°, the first stays; the mean is half.
        q[3].z = 1.0;
        let e = normal_error(&q, &p, &f).unwrap();
        let expected = 2f64.sqrt().atan().to_degrees() / 2.0;
        assert!((e - expected).abs() < 1e-9, "{e} vs {expected}");
        assert!(normal_error(&q[..3], &p, &f).is_err());
    }

    #[test]
    fn distance_is_to_the_surface_not_the_vertices() {
        let (p, f) = square();
        let s = MeshDistance::new(&p, &f).unwrap();
        // Above the middle of the square: 0.1 from the surface, ~0.71 from every vertex.
        assert!((s.distance(&Point3::new(0.5, 0.5, 0.1)) - 0.1).abs() < 1e-12);
        let st = s
            .stats(&[Point3::new(0.5, 0.5, 0.1), Point3::new(0.5, 0.5, -0.3)])
            .unwrap();
        assert!((st.mean - 0.2).abs() < 1e-12 && (st.max - 0.3).abs() < 1e-12);
        assert!(MeshDistance::new(&p, &Polygons::new()).is_err());
        assert!(MeshDistance::new(&p[..2], &f).is_err());
    }

    #[test]
    fn hausdorff_is_the_larger_way() {
        let (p, f) = square();
        // The same square lifted by 0.25: every vertex is 0.25 from the other surface.
        let q: Vec<_> = p.iter().map(|x| Point3::new(x.x, x.y, 0.25)).collect();
        assert!((hausdorff((&q, &f), (&p, &f)).unwrap() - 0.25).abs() < 1e-12);
        // A square of half the size inside the first: its vertices lie on the big one
        // (0 that way), but the big one's far corner is √2/2 from the small one.
        let small: Vec<_> = p
            .iter()
            .map(|x| Point3::new(x.x / 2.0, x.y / 2.0, 0.0))
            .collect();
        let d = hausdorff((&small, &f), (&p, &f)).unwrap();
        assert!((d - 0.5f64.hypot(0.5)).abs() < 1e-12, "{d}");
    }

    #[test]
    fn sharp_edges_of_a_folded_square() {
        let (p, f) = square();
        // Flat: no sharp edge.
        assert_eq!(sharp_edge_error(&p, &p, &f, 30.0).unwrap(), None);
        // Fold along the diagonal (0, 2): lifting corner 3 by 1 turns its triangle by
        // atan(√2) = 54.74°, a sharp edge in the truth; the flat square misses all of it.
        let mut folded = p.clone();
        folded[3].z = 1.0;
        let e = sharp_edge_error(&p, &folded, &f, 30.0).unwrap().unwrap();
        assert_eq!(e.edges, 1);
        assert!(
            (e.mean_deg - 2f64.sqrt().atan().to_degrees()).abs() < 1e-9,
            "{e:?}"
        );
        assert_eq!(
            sharp_edge_error(&folded, &folded, &f, 30.0)
                .unwrap()
                .unwrap()
                .mean_deg,
            0.0
        );
        assert!(sharp_edge_error(&p[..3], &folded, &f, 30.0).is_err());
    }

    #[test]
    fn volume_change() {
        assert_eq!(volume_change_percent(2.0, 1.0).unwrap(), -50.0);
        assert!(volume_change_percent(0.0, 1.0).is_err());
        let (p, f) = square();
        assert_eq!(
            enclosed_volume(&p, &f),
            None,
            "an open square has no volume"
        );
    }
}
