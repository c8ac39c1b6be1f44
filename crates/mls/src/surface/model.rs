//! Steps 1 and 2 of section 2.2.1 over a gathered neighbourhood: the domain's reference
//! plane, the frame on it, the weighted polynomial fit (Eq. 2.3), the domain's reach checked,
//! and what follows from the model (the projected point, its normal, its curvature).

use nalgebra::Vector3 as V3;
use pss_core::{Real, SpatialIndex};

use super::{Curvature, MlsSurface};
use crate::basis::Polynomial;
use crate::domain::{
    DirectPlane, OffsetColumns, QueryNeighbourhood, ReferenceDomain, ReferencePlane,
};
use crate::error::{MlsError, QueryPoint};
use crate::fit::{Fit, SampleColumns, fit_columns};
use crate::frame::Frame;
use crate::weight::{Weight, weights_within};

/// The buffers of a fit: the offsets from q and weights at q of its samples where they are
/// not those at r ([`MlsSurface::fit_model`]), the weights at q alone where the offsets
/// are those at r, and the samples in columns.
#[derive(Clone, Debug, Default)]
pub(super) struct FitBuffers {
    at_q: OffsetColumns,
    dist2: Vec<f64>,
    weights: Vec<[f64; 2]>,
    columns: SampleColumns,
}

/// What [`MlsSurface::model_in`] needs to evaluate the fit's weights in bulk: the data
/// point index of each neighbour.
pub(super) type Batch<'b> = &'b [usize];

/// The local model found for one query: the domain's plane, the frame on it and the fit.
pub(super) struct LocalModel {
    pub(super) plane: ReferencePlane,
    pub(super) frame: Frame<f64>,
    pub(super) fit: Fit,
    pub(super) neighbours: usize,
}

impl<S, I, W, D> MlsSurface<'_, S, I, W, D>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    /// The plane, frame and fit for the neighbourhood `hood` of r (at `r64`) under `weight`,
    /// with the domain's reach checked.
    ///
    /// `batch` carries the data point index of each neighbour where `weight` is the surface's
    /// own weight at those points: the fit's weights at a q other than r are then evaluated
    /// in one bulk call ([`Weight::in_bulk`]), the same bits as one by one.
    pub(super) fn model_in<V: Weight<S>>(
        &self,
        hood: &QueryNeighbourhood<'_>,
        weight: &V,
        r64: V3<f64>,
        batch: Option<Batch<'_>>,
        buffers: &mut FitBuffers,
    ) -> Result<LocalModel, MlsError> {
        let plane = self.domain.find(hood, weight)?;
        self.fit_model(hood, plane, weight, r64, batch, buffers)
    }

    /// The frame and fit on `plane` for the neighbourhood `hood` of r (at `r64`) under
    /// `weight`, with the domain's reach checked; `batch` as for [`Self::model_in`]. The
    /// samples' offsets from q and weights at q go into columns first.
    pub(super) fn fit_model<V: Weight<S>>(
        &self,
        hood: &QueryNeighbourhood<'_>,
        plane: ReferencePlane,
        weight: &V,
        r64: V3<f64>,
        batch: Option<Batch<'_>>,
        buffers: &mut FitBuffers,
    ) -> Result<LocalModel, MlsError> {
        let FitBuffers { at_q, columns, .. } = buffers;
        let offset = plane.offset;
        at_q.set_offsets(hood.offsets, &offset);
        match batch {
            Some(data) if offset != V3::zeros() => {
                let r2 = hood.radius * hood.radius;
                at_q.weigh(|d2, out| weigh_in_bulk(&self.weight, d2, data, r2, out));
            }
            _ => at_q.set_weights(|k| hood.weight_at(weight, k, &(hood.offsets[k] - offset)).1),
        }
        let frame = Frame::new(nalgebra::Point3::from(r64 + offset), plane.normal);
        columns.fill(&frame, hood.h, at_q, &V3::zeros(), None);
        self.solve_model(plane, frame, columns, r64, hood.at, hood.radius)
    }

    /// The model of the direct domain `direct` for the neighbours `at_r` of r (at `r64`):
    /// `weigh(d², out)` writes the weights at the squared distances d² (one per neighbour,
    /// zero beyond the radius) two a pair into `out`, for those at r and, where q ≠ r, at q.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn direct_model(
        &self,
        direct: &dyn DirectPlane,
        at_r: &mut OffsetColumns,
        at: QueryPoint,
        hint: Option<V3<f64>>,
        r64: V3<f64>,
        mut weigh: impl FnMut(&[f64], &mut Vec<[f64; 2]>),
        buffers: &mut FitBuffers,
    ) -> Result<LocalModel, MlsError> {
        at_r.weigh(&mut weigh);
        let plane = direct.plane(at_r, hint.as_ref(), at)?;
        let FitBuffers {
            dist2: d2,
            weights,
            columns,
            ..
        } = buffers;
        let (h, radius) = (self.weight.h().as_f64(), self.weight.radius().as_f64());
        let offset = plane.offset;
        let frame = Frame::new(nalgebra::Point3::from(r64 + offset), plane.normal);
        if offset == V3::zeros() {
            columns.fill(&frame, h, at_r, &offset, None);
        } else {
            at_r.norms_squared(&offset, d2);
            weigh(d2, weights);
            columns.fill(&frame, h, at_r, &offset, Some(weights));
        }
        self.solve_model(plane, frame, columns, r64, at, radius)
    }

    /// The fit of `columns` on `plane` (frame `frame`), with the domain's reach checked.
    pub(super) fn solve_model(
        &self,
        plane: ReferencePlane,
        frame: Frame<f64>,
        columns: &mut SampleColumns,
        r64: V3<f64>,
        at: QueryPoint,
        radius: f64,
    ) -> Result<LocalModel, MlsError> {
        let h = self.weight.h().as_f64();
        let neighbours = columns.live();
        let fit = fit_columns(columns, self.degree, h, &self.fit, at)?;
        let m = LocalModel {
            plane,
            frame,
            fit,
            neighbours,
        };
        // A domain that states no limit weighs from r, so its fit holds data only within the
        // weight's radius of r: a projection beyond that radius extrapolates the polynomial
        // outside its data (a nearly ill-conditioned fit can send it anywhere) and is
        // reported, not returned.
        let limit = self
            .domain
            .max_displacement()
            .map_or(radius, |limit| limit * h);
        let distance = (projected_point(&m).coords - r64).norm();
        if distance > limit {
            return Err(MlsError::OutOfReach {
                at,
                distance,
                limit,
            });
        }
        Ok(m)
    }
}

/// [`super::domain::QueryNeighbourhood::weight_at`] in bulk: the weights θ of the data points
/// `ids` at the squared distances `d2`, two a pair into `out`, in one
/// bulk call ([`Weight::in_bulk`]: a loop that vectorises for the Gaussian), zero beyond
/// `r2`; an odd count gets a zero lane.
pub(super) fn weigh_in_bulk<S: Real, W: Weight<S>>(
    weight: &W,
    d2: &[f64],
    ids: &[usize],
    r2: f64,
    out: &mut Vec<[f64; 2]>,
) {
    let n = d2.len().min(ids.len());
    // Resized, not cleared: weights_within overwrites every value it is given, and the
    // odd count's last lane is set here.
    out.resize(n.div_ceil(2), [0.0; 2]);
    let flat = out.as_flattened_mut();
    weights_within(weight, &d2[..n], &ids[..n], r2, &mut flat[..n]);
    if let Some(pad) = flat.get_mut(n) {
        *pad = 0.0;
    }
}

/// P(r) = q + g(0, 0)·n.
pub(super) fn projected_point(m: &LocalModel) -> nalgebra::Point3<f64> {
    m.frame.origin + m.frame.normal * m.fit.polynomial.coefficients[0]
}

/// P(r) and the surface normal there, (n − g_x u − g_y v)/‖·‖.
pub(super) fn point_and_normal(m: &LocalModel) -> (nalgebra::Point3<f64>, V3<f64>) {
    let (f, c) = (&m.frame, &m.fit.polynomial.coefficients);
    let normal = (f.normal - f.u * c[1] - f.v * c[2]).normalize();
    (projected_point(m), normal)
}

/// Curvature of the height field z = g(x, y) over `frame` at the origin: the principal
/// curvatures are the eigenvalues of the shape operator I⁻¹·II, with the first fundamental
/// form I = [[1 + g_x², g_x g_y], [g_x g_y, 1 + g_y²]] and the second II = Hess(g)/√(1 + g_x²
/// + g_y²), solved as the symmetric problem L⁻¹ II L⁻ᵀ with I = L Lᵀ (Cholesky).
pub(super) fn curvature(frame: &Frame<f64>, g: &Polynomial<f64>) -> Curvature<f64> {
    let [gx, gy] = g.gradient(0.0, 0.0);
    let [[gxx, gxy], [_, gyy]] = g.hessian(0.0, 0.0);
    let w = (1.0 + gx * gx + gy * gy).sqrt();
    // II with the sign flipped, so that bending away from the normal is positive.
    let (l, m, n) = (-gxx / w, -gxy / w, -gyy / w);
    let l11 = (1.0 + gx * gx).sqrt();
    let l21 = gx * gy / l11;
    let l22 = (1.0 + gy * gy - l21 * l21).sqrt();
    // A = L⁻¹ II L⁻ᵀ, with L = [[l11, 0], [l21, l22]].
    let b11 = l / l11;
    let b21 = (m - l21 * b11) / l22;
    let b12 = m / l11;
    let b22 = (n - l21 * b12) / l22;
    let a11 = b11 / l11;
    let a12 = (b12 - l21 * a11) / l22;
    let a22 = (b22 - l21 * b21 / l11) / l22;
    // The eigen-decomposition of the symmetric 2 × 2 matrix [[a11, a12], [a12, a22]].
    let mean = 0.5 * (a11 + a22);
    let rad = (0.5 * (a11 - a22)).hypot(a12);
    let angle = 0.5 * (2.0 * a12).atan2(a11 - a22);
    let (s, c) = angle.sin_cos();
    // Back to parameter space, w = L⁻ᵀ w', then to 3-space tangents (u + g_x n, v + g_y n).
    let direction = |w0: f64, w1: f64| {
        let p1 = w1 / l22;
        let p0 = (w0 - l21 * p1) / l11;
        (frame.u * p0 + frame.v * p1 + frame.normal * (gx * p0 + gy * p1)).normalize()
    };
    let (k1, k2) = (mean + rad, mean - rad);
    Curvature {
        k1,
        k2,
        d1: direction(c, s),
        d2: direction(-s, c),
        mean: 0.5 * (k1 + k2),
        gaussian: k1 * k2,
    }
}
