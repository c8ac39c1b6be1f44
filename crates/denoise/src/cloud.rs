//! The point-cloud variant of the bilateral filter, for scans that have no faces (section
//! 4.4: "the only property of the mesh that we use is the topological information, and
//! therefore, the algorithm can be adapted to point-based representations").
//!
//! The mesh's connected neighbourhood becomes a radius neighbourhood from a kd-tree
//! ([`KdTreeIndex`]), and the area-weighted face normal becomes a PCA normal: the direction
//! of least spread of the same neighbourhood (the initial normal of the MLS reference
//! plane, Eq. 2.5, without the iterations). A PCA normal has no orientation, and needs none
//! here: flipping `n` flips every offset, so `v + d·n` is the same point.

use nalgebra::{Matrix3, SymmetricEigen};
use pss_core::spatial::KdTreeIndex;
use pss_core::{Neighbour, Point3, PointCloud, Real, SpatialIndex, Vector3};
use rayon::prelude::*;

use crate::error::{DenoiseError, positive};
use crate::kernel::{BilateralKernel, offset_statistics};
use crate::params::{greater, median};

/// Fewest neighbours (the point itself not counted) that define a PCA normal: a plane needs
/// three points, the point and two others.
pub const MIN_PCA_NEIGHBOURS: usize = 2;

/// Parameters of [`CloudDenoiser`]: σ_c, σ_s and the number of iterations, as for meshes
/// (section 4.2.5). The neighbourhood radius is ρ = 2σ_c, for the normal and for the filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudParams<S: Real> {
    /// The closeness scale σ_c (distance).
    pub sigma_c: S,
    /// The similarity scale σ_s (offset).
    pub sigma_s: S,
    /// Filtering passes; each rebuilds the kd-tree over the previous pass's points (Jacobi).
    pub iterations: usize,
}

impl<S: Real> CloudParams<S> {
    /// Defaults from the data, the rule of [`crate::BilateralParams::from_mesh`] with the
    /// mean point spacing in place of the mean edge length:
    ///
    /// - σ_c = the mean spacing ([`PointCloud::mean_spacing`], 6 neighbours);
    /// - σ_s = the median, over the points, of the standard deviation of the offsets within
    ///   σ_c of each point over its PCA plane (section 4.2.5's rule applied everywhere);
    /// - 3 iterations.
    pub fn from_cloud(cloud: &PointCloud<S>) -> Result<Self, DenoiseError> {
        let spacing = cloud
            .mean_spacing()
            .ok_or(DenoiseError::Empty("the cloud needs at least two points"))?;
        let sigma_c = positive("mean spacing", spacing)?;
        let index = KdTreeIndex::new(cloud.positions());
        let points = cloud.positions();
        let sds: Vec<Option<f64>> = (0..points.len())
            .into_par_iter()
            .map_init(Vec::new, |buf, i| {
                let p = &points[i];
                index.radius(p, sigma_c + sigma_c, buf);
                let n = pca_normal(points, p, buf)?;
                index.radius(p, sigma_c, buf);
                if buf.iter().filter(|n| n.index != i).count() < 2 {
                    return None;
                }
                offset_statistics(p, &n, others(points, buf, i)).map(|(_, sd)| sd.as_f64())
            })
            .collect();
        let sd = median(sds.into_iter().flatten().filter(|s| *s > 0.0).collect()).ok_or(
            DenoiseError::Empty(
                "no point has a neighbourhood within the mean spacing to set sigma-s",
            ),
        )?;
        Ok(CloudParams {
            sigma_c,
            sigma_s: S::of_f64(sd),
            iterations: 3,
        })
    }
}

/// The positions of the neighbours in `found`, the point `me` itself left out, in the
/// index's deterministic order.
fn others<'a, S: Real>(
    points: &'a [Point3<S>],
    found: &'a [Neighbour<S>],
    me: usize,
) -> impl Iterator<Item = Point3<S>> + 'a {
    found
        .iter()
        .filter(move |n| n.index != me)
        .map(move |n| points[n.index])
}

/// The PCA normal of the neighbourhood `found` (which includes the query point): the unit
/// eigenvector of the smallest eigenvalue of the covariance about the neighbours' centroid.
/// `None` with fewer than [`MIN_PCA_NEIGHBOURS`] other points, or when the covariance has
/// no distinct least direction (all points on a line or at one place).
pub fn pca_normal<S: Real>(
    points: &[Point3<S>],
    query: &Point3<S>,
    found: &[Neighbour<S>],
) -> Option<Vector3<S>> {
    if found.len() < MIN_PCA_NEIGHBOURS + 1 {
        return None;
    }
    // Centred on the query first, so the covariance does not lose digits to far origins.
    let mut mean = Vector3::zeros();
    for n in found {
        mean += points[n.index] - query;
    }
    mean /= S::of_usize(found.len());
    let mut cov = Matrix3::zeros();
    for n in found {
        let d = points[n.index] - query - mean;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| {
        eig.eigenvalues[a]
            .partial_cmp(&eig.eigenvalues[b])
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let (l0, l1) = (eig.eigenvalues[order[0]], eig.eigenvalues[order[1]]);
    // A line (or a point) has two vanishing eigenvalues: no plane, no normal.
    if !greater(l1, l0) || !greater(l1, S::EPSILON * eig.eigenvalues[order[2]].abs()) {
        return None;
    }
    let n: Vector3<S> = eig.eigenvectors.column(order[0]).into_owned();
    let len = n.norm();
    (len > S::zero() && len.is_finite_value()).then(|| n / len)
}

/// Bilateral denoising of a point cloud (sections 4.2.2 and 4.4): each point moves along its
/// PCA normal by the bilateral mean of its neighbours' offsets, all points of one pass from
/// the previous pass's positions (Jacobi), in parallel, with the same bits at any thread
/// count (each point reads only the previous positions; neighbours are summed in the
/// index's order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudDenoiser<S: Real> {
    params: CloudParams<S>,
    kernel: BilateralKernel<S>,
}

impl<S: Real> CloudDenoiser<S> {
    /// A denoiser with `params`; σ_c and σ_s must be finite and positive.
    pub fn new(params: CloudParams<S>) -> Result<Self, DenoiseError> {
        Ok(CloudDenoiser {
            kernel: BilateralKernel::new(params.sigma_c, params.sigma_s)?,
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &CloudParams<S> {
        &self.params
    }

    /// The denoised positions of `cloud`, one per point, in its order. Points with too few
    /// neighbours for a normal stay where they are.
    pub fn denoise(&self, cloud: &PointCloud<S>) -> Result<Vec<Point3<S>>, DenoiseError> {
        let mut current = cloud.positions().to_vec();
        let rho = self.kernel.radius();
        for iteration in 1..=self.params.iterations {
            let index = KdTreeIndex::new(&current);
            let points = &current;
            let next: Vec<Point3<S>> = (0..points.len())
                .into_par_iter()
                .map_init(Vec::new, |buf, i| {
                    let p = &points[i];
                    index.radius(p, rho, buf);
                    match pca_normal(points, p, buf) {
                        Some(n) => p + n * self.kernel.offset(p, &n, others(points, buf, i)),
                        None => *p,
                    }
                })
                .collect();
            if let Some(vertex) = next
                .iter()
                .position(|p| !p.iter().all(|c| c.is_finite_value()))
            {
                return Err(DenoiseError::NonFinite { vertex, iteration });
            }
            current = next;
        }
        Ok(current)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    /// A 40×40 grid of spacing 1 on the plane z = 0, with Gaussian noise of σ = 0.1 in z.
    fn noisy_plane<S: Real>() -> PointCloud<S> {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let noise = Normal::new(0.0, 0.1).unwrap();
        let mut p = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let z: f64 = noise.sample(&mut rng);
                p.push(Point3::new(S::of_usize(i), S::of_usize(j), S::of_f64(z)));
            }
        }
        PointCloud::new(p).unwrap()
    }

    fn rms_z<S: Real>(p: &[Point3<S>]) -> f64 {
        (p.iter().map(|q| q.z.as_f64().powi(2)).sum::<f64>() / p.len() as f64).sqrt()
    }

    fn flattens<S: Real>() {
        let cloud = noisy_plane::<S>();
        let params = CloudParams::from_cloud(&cloud).unwrap();
        assert!(
            (params.sigma_c.as_f64() - 1.2).abs() < 0.3,
            "spacing {}",
            params.sigma_c
        );
        let out = CloudDenoiser::new(params).unwrap().denoise(&cloud).unwrap();
        let (before, after) = (rms_z(cloud.positions()), rms_z(&out));
        // Averaging over ~12 neighbours cuts the RMS height by well over half in 3 passes.
        assert!(after < 0.5 * before, "{} -> {after}", before);
    }

    #[test]
    fn cloud_variant_flattens_a_noisy_plane() {
        flattens::<f32>();
        flattens::<f64>();
    }

    #[test]
    fn pca_normal_of_a_plane_and_of_a_line() {
        let pts: Vec<Point3<f64>> = (0..9)
            .map(|i| Point3::new((i % 3) as f64, (i / 3) as f64, 0.0))
            .collect();
        let all: Vec<Neighbour<f64>> = (0..9)
            .map(|index| Neighbour { index, dist2: 0.0 })
            .collect();
        let n = pca_normal(&pts, &pts[4], &all).unwrap();
        assert!((n.z.abs() - 1.0).abs() < 1e-12);
        let line: Vec<Point3<f64>> = (0..5).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        assert!(pca_normal(&line, &line[0], &all[..5]).is_none());
        assert!(pca_normal(&pts, &pts[0], &all[..2]).is_none());
    }

    #[test]
    fn rejects_bad_parameters_and_tiny_clouds() {
        let one = PointCloud::new(vec![Point3::new(0.0f64, 0.0, 0.0)]).unwrap();
        assert!(CloudParams::from_cloud(&one).is_err());
        let bad = CloudParams {
            sigma_c: 0.0f64,
            sigma_s: 1.0,
            iterations: 1,
        };
        assert!(CloudDenoiser::new(bad).is_err());
    }
}
