//! The fast reference domain: the plane through r (end of section 2.2.4).

use nalgebra::Vector3;
use pss_core::Real;

use super::pca::smallest_eigenvector_3;
use super::{Neighbourhood, ReferenceDomain, ReferencePlane, moments, orient};
use crate::error::MlsError;
use crate::weight::Weight;

/// The plane through r itself (q = r, t = 0): the thesis's way to trade accuracy for speed
/// when the points to project lie close to the surface already (section 2.2.4). Its normal is
/// the hint where one is given, otherwise the eigenvector of the smallest eigenvalue of the
/// weighted covariance B about r (Eqs. 2.5, 2.6).
///
/// The operator is then not a projection for points off the surface: it moves r along n only
/// by the polynomial's value, and B about an off-surface r is tilted by the offset. A plane is
/// still reproduced exactly for degree ≥ 1, whose fit absorbs the tilt.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FixedPlane;

impl<S: Real> ReferenceDomain<S> for FixedPlane {
    fn reach(&self) -> f64 {
        0.0
    }

    fn find<W: Weight<S> + ?Sized>(
        &self,
        hood: &Neighbourhood<'_>,
        weight: &W,
    ) -> Result<ReferencePlane, MlsError> {
        let origin = Vector3::zeros();
        let m = moments(hood, weight, &origin);
        m.require_plane(hood.at)?;
        let normal = match hood.hint {
            Some(n) => n,
            None => orient(smallest_eigenvector_3(&m.second, hood.at)?, None),
        };
        Ok(ReferencePlane {
            offset: origin,
            normal,
            iterations: 1,
            converged: true,
        })
    }
}
