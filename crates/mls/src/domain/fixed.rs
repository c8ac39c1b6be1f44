//! The fast reference domain: the plane through r (end of section 2.2.4).

use nalgebra::Vector3;
use pss_core::Real;

use super::pca::smallest_eigenvector_3;
use super::{
    Neighbourhood, OffsetColumns, ReferenceDomain, ReferencePlane, orient, plane_moments,
    require_live, upper_matrix,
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
        hood: &Neighbourhood<'_>,
        weight: &W,
    ) -> Result<ReferencePlane, MlsError> {
        plane(hood, |k, d| hood.weight_at(weight, k, d).1)
    }

    /// False: the plane's sums and the fit run over every neighbour.
    fn needs_distance_order(&self) -> bool {
        false
    }

    fn find_at_r(
        &self,
        at: QueryPoint,
        hint: Option<&Vector3<f64>>,
        columns: &OffsetColumns,
    ) -> Option<Result<ReferencePlane, MlsError>> {
        let normal = || {
            require_live(columns.live(), at)?;
            match hint {
                Some(n) => Ok(*n),
                None => {
                    let b = upper_matrix(&columns.covariance_about(&Vector3::zeros()));
                    Ok(orient(smallest_eigenvector_3(&b, at)?, None))
                }
            }
        };
        Some(normal().map(through_r))
    }
}

/// The plane through r, with `weight(k, d)` the weight at r of the neighbour at offset d.
#[inline(always)]
fn plane(
    hood: &Neighbourhood<'_>,
    weight: impl Fn(usize, &Vector3<f64>) -> f64,
) -> Result<ReferencePlane, MlsError> {
    let m = plane_moments(hood.offsets, weight);
    m.require_plane(hood.at)?;
    let normal = match hood.hint {
        Some(n) => n,
        None => orient(smallest_eigenvector_3(&m.second(), hood.at)?, None),
    };
    Ok(through_r(normal))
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
