//! One weighted-PCA plane at r, as PCL's `MovingLeastSquares` computes it.

use nalgebra::{Matrix3, Vector3};
use pss_core::Real;

#[cfg(test)]
use super::upper_matrix;
use super::{
    DEGENERACY_GAP, DirectPlane, QueryNeighbourhood, ReferenceDomain, ReferencePlane, SpeedPaths,
    WeightedSums, adjugate, find_direct, largest_column, orient, require_live, shifted_adjugate,
    trace_normalised,
};
use crate::error::{MlsError, QueryPoint};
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

impl DirectPlane for PcaPlane {
    fn plane(
        &self,
        sums: &dyn WeightedSums,
        hint: Option<&Vector3<f64>>,
        at: QueryPoint,
    ) -> Result<ReferencePlane, MlsError> {
        require_live(sums.live(), at)?;
        let (sum, first) = sums.first_moments();
        let centroid = first / sum;
        let b = sums.covariance_about(&centroid);
        let normal = orient(smallest_eigenvector_3(&b, at)?, hint);
        Ok(through_centroid(normal, &centroid))
    }
}

/// The plane of normal `normal` through the centroid c (offset from r): q is the projection
/// of r onto it, q − r = n⟨n, c⟩.
fn through_centroid(normal: Vector3<f64>, centroid: &Vector3<f64>) -> ReferencePlane {
    ReferencePlane {
        offset: normal * normal.dot(centroid),
        normal,
        iterations: 1,
        converged: true,
    }
}

/// Most cyclic Jacobi sweeps: convergence is quadratic, and a 3 × 3 matrix needs 3 to 5.
const MAX_SWEEPS: usize = 16;

/// The eigenvector of the smallest eigenvalue of a symmetric positive semi-definite 3 × 3
/// `b` (Eq. 2.6), or [`MlsError::DegenerateCovariance`] when the two smallest eigenvalues are
/// not [`DEGENERACY_GAP`] apart relative to the largest: first by the Rayleigh-shifted
/// adjugate iteration ([`shifted_adjugate`]) from the largest column of adj(B), accepted
/// only once its Davis–Kahan bound puts it within 10⁻¹³ rad of the exact eigenvector (two or
/// three steps on a sampled surface, a few square roots where Jacobi takes dozens of
/// dependent ones), otherwise by [`jacobi_smallest_eigenvector`], which also decides every
/// degenerate case.
pub(super) fn smallest_eigenvector_3(
    b: &Matrix3<f64>,
    at: QueryPoint,
) -> Result<Vector3<f64>, MlsError> {
    if let Some(m) = trace_normalised(b) {
        if let Some(x) = shifted_adjugate(&m, largest_column(&adjugate(&m))) {
            return Ok(x);
        }
    }
    jacobi_smallest_eigenvector(b, at)
}

/// The eigenvector of the smallest eigenvalue of a symmetric positive semi-definite 3 × 3
/// `b`, or [`MlsError::DegenerateCovariance`] as for [`smallest_eigenvector_3`], by cyclic
/// Jacobi rotations (Golub & Van Loan §8.5; the rotation of Numerical
/// Recipes §11.1) instead of a general QR eigen-solver. Jacobi is backward stable with small
/// relative errors in the eigenvalues, so the eigenvector is as accurate as the gap allows.
/// It stops once the smallest diagonal entry is decoupled, its two off-diagonal entries
/// below 10⁻¹⁸ of the diagonal's norm (squared, 10⁻³⁶), and below both eigenvalues of the
/// 2 × 2 block of the other two (in closed form): the eigenvector's error from the coupling
/// left is then below 10⁻¹⁸‖B‖/gap (Davis–Kahan), far under rounding, and the block's own
/// coupling (slow to vanish when the two larger eigenvalues are close, as on an evenly
/// sampled surface) does not matter. Otherwise it stops when all the off-diagonal mass is
/// below 10⁻³⁶ of the diagonal's (to rounding, a diagonal matrix), or after [`MAX_SWEEPS`].
fn jacobi_smallest_eigenvector(b: &Matrix3<f64>, at: QueryPoint) -> Result<Vector3<f64>, MlsError> {
    let mut a = [[0.0f64; 3]; 3];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            // Symmetrised from the upper triangle.
            *v = b[(i.min(j), i.max(j))];
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..MAX_SWEEPS {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        // Also stops on a NaN, which the degeneracy test below then reports.
        if off.partial_cmp(&(1e-36 * diag)) != Some(std::cmp::Ordering::Greater) {
            break;
        }
        let (k, coupling, lo, _) = split(&a);
        if coupling <= 1e-36 * diag && a[k][k] < lo {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            let apq = a[p][q];
            if apq == 0.0 {
                continue;
            }
            let r = 3 - p - q;
            let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
            // t = tan of the rotation angle, the smaller root of t² + 2θt − 1 = 0.
            let t = if theta.abs() > 1e150 {
                0.5 / theta
            } else {
                theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
            };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            a[p][p] -= t * apq;
            a[q][q] += t * apq;
            a[p][q] = 0.0;
            a[q][p] = 0.0;
            let (arp, arq) = (a[r][p], a[r][q]);
            a[r][p] = c * arp - s * arq;
            a[p][r] = a[r][p];
            a[r][q] = s * arp + c * arq;
            a[q][r] = a[r][q];
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let (k, _, lo, hi) = split(&a);
    let mut lambda = [a[k][k], lo, hi];
    let finite = lambda.iter().all(|l| l.is_finite());
    // A smallest diagonal entry above the block's smaller eigenvalue is left only where
    // those two are within the coupling of each other (after full convergence): degenerate.
    if !finite || hi <= 0.0 || lo - a[k][k] <= DEGENERACY_GAP * hi {
        lambda.sort_by(f64::total_cmp);
        return Err(MlsError::DegenerateCovariance {
            at,
            eigenvalues: lambda,
        });
    }
    Ok(Vector3::new(v[0][k], v[1][k], v[2][k]).normalize())
}

/// For a symmetric 3 × 3 `a`: the index k of its smallest diagonal entry, the squared
/// norm of k's off-diagonal entries, and the eigenvalues (lower, upper) of the 2 × 2 block
/// of the other two indices, mean ∓ √(((a_pp − a_qq)/2)² + a_pq²).
fn split(a: &[[f64; 3]; 3]) -> (usize, f64, f64, f64) {
    let k = if a[0][0] <= a[1][1] && a[0][0] <= a[2][2] {
        0
    } else if a[1][1] <= a[2][2] {
        1
    } else {
        2
    };
    let (p, q) = match k {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let coupling = a[k][p] * a[k][p] + a[k][q] * a[k][q];
    let mean = 0.5 * (a[p][p] + a[q][q]);
    let half = 0.5 * (a[p][p] - a[q][q]);
    let rad = (half * half + a[p][q] * a[p][q]).sqrt();
    (k, coupling, mean - rad, mean + rad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, SymmetricEigen};

    /// The fast path agrees with Jacobi wherever it answers, on spectra from an evenly
    /// sampled plane (λ₀ ≪ λ₁ ≈ λ₂) to a nearly isotropic blob, in many orientations, and
    /// hands the near-degenerate and poorly separated ones to Jacobi, which reports the
    /// degenerate.
    #[test]
    fn shifted_adjugate_agrees_with_jacobi() {
        let at = QueryPoint::new([0.0; 3]);
        let mut fast = 0;
        for (i, spectrum) in [
            [1e-4, 0.5, 0.5],
            [1e-2, 0.3, 0.6],
            [0.1, 0.4, 0.5],
            [0.3, 0.35, 0.35],
            [1e-12, 1.0, 2.0],
            [0.0, 1e-3, 1.0],
            [0.2, 0.2 + 1e-9, 1.0],
        ]
        .into_iter()
        .enumerate()
        {
            for k in 0..20 {
                let separated = [0, 1, 2, 4].contains(&i);
                let t = (i * 20 + k) as f64;
                let rot = Rotation3::from_euler_angles(0.7 * t, 1.3 * t + 0.2, -0.4 * t);
                let d = Matrix3::from_diagonal(&Vector3::from(spectrum));
                let b = rot.matrix() * d * rot.matrix().transpose();
                let b = upper_matrix(&[
                    b[(0, 0)],
                    b[(0, 1)],
                    b[(0, 2)],
                    b[(1, 1)],
                    b[(1, 2)],
                    b[(2, 2)],
                ]);
                let m = trace_normalised(&b).unwrap();
                let quick = shifted_adjugate(&m, largest_column(&adjugate(&m)));
                let slow = jacobi_smallest_eigenvector(&b, at);
                let n = smallest_eigenvector_3(&b, at);
                match quick {
                    Some(x) => {
                        fast += 1;
                        let slow = slow.expect("Jacobi finds what the fast path found");
                        // Both within ~1e-13 rad of the exact eigenvector.
                        assert!(x.cross(&slow).norm() < 3e-13, "{spectrum:?}: {x} {slow}");
                        assert_eq!(n.unwrap(), x);
                    }
                    None => {
                        assert!(!separated, "{spectrum:?} left to Jacobi");
                        assert_eq!(n.ok(), slow.ok(), "{spectrum:?}");
                    }
                }
            }
        }
        // The well-separated spectra always take the fast path; a gap of 10⁻³ of the trace
        // (a nearly collinear neighbourhood) or a nearly isotropic one mostly does not.
        assert!(fast >= 80, "{fast}");
    }

    #[test]
    fn jacobi_matches_the_general_solver() {
        let at = QueryPoint::new([0.0; 3]);
        let rot = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
        for spectrum in [
            [1e-6, 0.5, 1.0],
            [0.0, 1.0, 1.0],
            [1e-3, 1e-3 + 1e-6, 2.0],
            [3.0, 2.0, 1e-9],
        ] {
            let d = Matrix3::from_diagonal(&Vector3::from(spectrum));
            let b = rot.matrix() * d * rot.matrix().transpose();
            let b = 0.5 * (b + b.transpose());
            let n = smallest_eigenvector_3(&b, at).unwrap();
            let eig = SymmetricEigen::new(b);
            let k = eig.eigenvalues.imin();
            let want = eig.eigenvectors.column(k).normalize();
            // Accurate to ε·λ_max/gap (Davis–Kahan), 1e-10 here for the smallest gap.
            assert!((n.dot(&want).abs() - 1.0).abs() < 1e-10, "{spectrum:?}");
            assert!((b * n - n * n.dot(&(b * n))).norm() < 1e-12 * b.norm());
        }
        // Collinear points: the two smallest eigenvalues vanish together.
        let line = Vector3::new(1.0, 2.0, -0.5);
        let e = smallest_eigenvector_3(&(line * line.transpose()), at).unwrap_err();
        assert!(matches!(e, MlsError::DegenerateCovariance { .. }));
        assert!(smallest_eigenvector_3(&Matrix3::zeros(), at).is_err());
    }
}
