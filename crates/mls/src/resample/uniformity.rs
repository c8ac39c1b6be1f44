//! The uniformity of a sampling: its nearest-neighbour distances and its largest empty
//! circle on the surface (section 2.4.2's criterion).

use nalgebra::{Matrix3, SymmetricEigen};
use pss_core::spatial::KdTreeIndex;
use pss_core::{Point3, Real, SpatialIndex};
use rayon::prelude::*;

use super::circle::largest_empty_circle;
use super::{ResampleError, check_finite, to_f64};
use crate::domain::DEGENERACY_GAP;

/// Neighbours used by [`uniformity`] for each point's tangent plane and local Delaunay
/// triangulation.
pub const DEFAULT_UNIFORMITY_NEIGHBOURS: usize = 24;

/// How evenly a point set samples its surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uniformity {
    /// Points measured.
    pub points: usize,
    /// Smallest distance from a point to its nearest other point.
    pub min: f64,
    /// Median of the nearest-neighbour distances.
    pub median: f64,
    /// Mean of the nearest-neighbour distances: the mean spacing.
    pub mean: f64,
    /// Largest nearest-neighbour distance.
    pub max: f64,
    /// Radius of the largest empty circle found on any point's tangent plane (see
    /// [`super::largest_empty_circle`]): the largest hole in the sampling.
    pub largest_empty_circle: f64,
    /// Median over the points of each one's largest empty circle.
    pub median_empty_circle: f64,
    /// `largest_empty_circle / mean`: about 0.6 for a hexagonal sampling, larger where the
    /// sampling has holes.
    pub circle_to_spacing: f64,
}

/// Measures the sampling `points` with `neighbours` neighbours per point.
///
/// Each point's tangent plane is the plane of least squares of its k nearest points (the
/// eigenvector of the smallest eigenvalue of their covariance, as Eq. 2.5 with unit
/// weights); its largest empty circle is found on that plane among the same points. Points
/// where the k nearest do not define a plane are left out of the circle figures. Runs in
/// parallel; the figures do not depend on the thread count.
pub fn uniformity<S: Real>(
    points: &[Point3<S>],
    neighbours: usize,
) -> Result<Uniformity, ResampleError> {
    check_finite(points)?;
    if points.len() < 4 {
        return Err(ResampleError::TooFewPoints {
            what: "uniformity",
            found: points.len(),
            needed: 4,
        });
    }
    if neighbours < 4 {
        return Err(ResampleError::InvalidParameter {
            name: "neighbours",
            value: neighbours.to_string(),
            reason: "a triangulation needs the point and at least 3 others",
        });
    }
    let index = KdTreeIndex::new(points);
    let per_point: Vec<(f64, Option<f64>)> = (0..points.len())
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(found, near), i| {
                index.knn(&points[i], neighbours, found);
                near.clear();
                near.extend(found.iter().map(|nb| to_f64(&points[nb.index])));
                // The nearest other point: the first neighbour that is not i itself.
                let nearest = found
                    .iter()
                    .find(|nb| nb.index != i)
                    .map_or(f64::INFINITY, |nb| nb.dist2.as_f64().sqrt());
                let reach = found.last().map_or(0.0, |nb| nb.dist2.as_f64().sqrt());
                let circle = plane_normal(near).and_then(|n| {
                    largest_empty_circle(&to_f64(&points[i]), &n, near, reach).map(|c| c.radius)
                });
                (nearest, circle)
            },
        )
        .collect();
    let mut nn: Vec<f64> = per_point.iter().map(|p| p.0).collect();
    nn.sort_unstable_by(f64::total_cmp);
    let mut circles: Vec<f64> = per_point.iter().filter_map(|p| p.1).collect();
    circles.sort_unstable_by(f64::total_cmp);
    let mean = nn.iter().sum::<f64>() / nn.len() as f64;
    let largest = circles.last().copied().unwrap_or(0.0);
    Ok(Uniformity {
        points: points.len(),
        min: nn[0],
        median: median(&nn),
        mean,
        max: nn[nn.len() - 1],
        largest_empty_circle: largest,
        median_empty_circle: if circles.is_empty() {
            0.0
        } else {
            median(&circles)
        },
        circle_to_spacing: largest / mean,
    })
}

fn median(sorted: &[f64]) -> f64 {
    let m = sorted.len() / 2;
    if sorted.len() % 2 == 1 {
        sorted[m]
    } else {
        0.5 * (sorted[m - 1] + sorted[m])
    }
}

/// The normal of the plane of least squares through `points`, if they define one.
fn plane_normal(points: &[nalgebra::Point3<f64>]) -> Option<nalgebra::Vector3<f64>> {
    let k = points.len() as f64;
    // The mean of the offsets from the first point: sums of raw coordinates would lose the
    // neighbourhood's scale to its distance from the origin.
    let base = points.first()?.coords;
    let centre = base
        + points
            .iter()
            .fold(nalgebra::Vector3::zeros(), |a, p| a + (p.coords - base))
            / k;
    let mut b = Matrix3::zeros();
    for p in points {
        let d = p.coords - centre;
        b.ger(1.0, &d, &d, 1.0);
    }
    let eig = SymmetricEigen::new(b);
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let l = order.map(|i| eig.eigenvalues[i]);
    (l[2] > 0.0 && l[1] - l[0] > DEGENERACY_GAP * l[2])
        .then(|| eig.eigenvectors.column(order[0]).normalize())
}
