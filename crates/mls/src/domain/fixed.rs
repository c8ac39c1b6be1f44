//! The fast reference domain: the plane through r (end of section 2.2.4).

use nalgebra::Vector3;
use pss_core::Real;

use super::pca::smallest_eigenvector_3;
use super::{
    DirectPlane, QueryNeighbourhood, ReferenceDomain, ReferencePlane, SpeedPaths, WeightedSums,
    find_direct, orient, require_live,
};
use crate::error::{MlsError, QueryPoint};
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
        hood: &QueryNeighbourhood<'_>,
        weight: &W,
    ) -> Result<ReferencePlane, MlsError> {
        find_direct(self, hood, weight)
    }

    /// The direct path: the plane is made of the sums at r.
    fn speed_paths(&self) -> SpeedPaths<'_> {
        SpeedPaths {
            first_reach: None,
            direct: Some(self),
        }
    }
}

impl DirectPlane for FixedPlane {
    fn plane(
        &self,
        sums: &dyn WeightedSums,
        hint: Option<&Vector3<f64>>,
        at: QueryPoint,
    ) -> Result<ReferencePlane, MlsError> {
        require_live(sums.live(), at)?;
        let normal = match hint {
            Some(n) => *n,
            None => orient(
                smallest_eigenvector_3(&sums.covariance_about(&Vector3::zeros()), at)?,
                None,
            ),
        };
        Ok(through_r(normal))
    }
}

/// The plane through r of normal `normal`.
fn through_r(normal: Vector3<f64>) -> ReferencePlane {
    ReferencePlane {
        offset: Vector3::zeros(),
        normal,
        iterations: 1,
        converged: true,
    }
}
