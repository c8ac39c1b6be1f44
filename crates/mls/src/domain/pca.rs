//! One weighted-PCA plane at r, as PCL's `MovingLeastSquares` computes it.

use nalgebra::Vector3;
use pss_core::Real;

use super::{
    Neighbourhood, ReferenceDomain, ReferencePlane, covariance, orient, require_plane_neighbours,
    smallest_eigenvector,
};
use crate::error::MlsError;
use crate::weight::Weight;

/// A single weighted principal-component fit at r: weights θ(‖p_i − r‖) measured from r,
/// the weighted centroid c, the covariance about c, n its eigenvector of the smallest
/// eigenvalue, and q the projection of r onto the plane through c (PCL's MLS). No iteration:
/// like [`super::FixedPlane`] it is not a projection for points off the surface, but it
/// reproduces a plane exactly at every degree. A hint only orients n.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PcaPlane;

impl<S: Real> ReferenceDomain<S> for PcaPlane {
    fn reach(&self) -> f64 {
        0.0
    }

    fn find<W: Weight<S> + ?Sized>(
        &self,
        hood: &Neighbourhood<'_>,
        weight: &W,
    ) -> Result<ReferencePlane, MlsError> {
        let origin = Vector3::zeros();
        require_plane_neighbours(hood, weight, &origin)?;
        let mut centroid = Vector3::zeros();
        let mut total = 0.0;
        for (k, o) in hood.offsets.iter().enumerate() {
            let (_, w, _) = hood.weight_at(weight, k, o);
            centroid += o * w;
            total += w;
        }
        centroid /= total;
        let b = covariance(hood, weight, &centroid);
        let normal = orient(smallest_eigenvector(&b, hood.at)?, hood.hint.as_ref());
        Ok(ReferencePlane {
            offset: normal * normal.dot(&centroid),
            normal,
            iterations: 1,
            converged: true,
        })
    }
}
