//! One weighted-PCA plane at r, as PCL's `MovingLeastSquares` computes it.

use nalgebra::{Matrix3, Vector3};
use pss_core::Real;

use super::{
    Neighbourhood, ReferenceDomain, ReferencePlane, moments, orient, smallest_eigenvector,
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
        let m = moments(hood, weight, &Vector3::zeros());
        m.require_plane(hood.at)?;
        let centroid = m.first / m.sum;
        // The covariance about the centroid in a second pass, Σ θ_i (p_i − c)(p_i − c)ᵀ:
        // B_r − (Σ θ_i) c cᵀ from the first would cancel, and the down-sampler's error
        // bounds are sensitive to the last bits of the normal.
        let mut b = Matrix3::zeros();
        for (k, o) in hood.offsets.iter().enumerate() {
            let (_, w, _) = hood.weight_at(weight, k, o);
            if w > 0.0 {
                let d = o - centroid;
                b.ger(w, &d, &d, 1.0);
            }
        }
        let normal = orient(smallest_eigenvector(&b, hood.at)?, hood.hint.as_ref());
        Ok(ReferencePlane {
            offset: normal * normal.dot(&centroid),
            normal,
            iterations: 1,
            converged: true,
        })
    }
}
