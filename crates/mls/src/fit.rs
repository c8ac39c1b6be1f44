//! The weighted least-squares fit of the local polynomial g (Eq. 2.3).
//!
//! The normal equations A c = b, A = Σ θ_i φ(x_i/h, y_i/h) φᵀ, b = Σ θ_i (f_i/h) φ, are
//! accumulated in `f64` with the coordinates scaled by 1/h (column scaling: every entry is
//! O(1) whatever the units), solved by Cholesky, and judged by the exact 1-norm condition
//! number ‖A‖₁‖A⁻¹‖₁ (A is at most 15 × 15, so the inverse costs less than the sums).

use nalgebra::{SMatrix, SVector};

use crate::basis::{Degree, EXPONENTS, MAX_COEFFICIENTS, Polynomial, monomials};
use crate::error::{MlsError, QueryPoint};

/// Default largest condition number accepted: 10¹⁰. The solve is in `f64`, so an accepted
/// fit keeps at least ~6 significant digits in its scaled coefficients; well-spread
/// neighbourhoods give 10¹ to 10⁶ (printed by the tests).
pub const DEFAULT_MAX_CONDITION: f64 = 1e10;

/// One data point in the local frame: tangent coordinates (x, y), height f over H, and its
/// weight θ(‖p − q‖) (Eq. 2.3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalSample {
    /// ⟨u, p − q⟩.
    pub x: f64,
    /// ⟨v, p − q⟩.
    pub y: f64,
    /// f = ⟨n, p − q⟩.
    pub f: f64,
    /// θ(‖p − q‖).
    pub w: f64,
}

/// How the fit treats a neighbourhood that cannot support the requested degree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// The largest condition number accepted ([`DEFAULT_MAX_CONDITION`]).
    pub max_condition: f64,
    /// When true, a fit that has too few neighbours or is ill-conditioned is retried at the
    /// next lower degree, down to 0; the degree used is reported in [`Fit::polynomial`] and
    /// the diagnostics. When false (the default) such a fit is an error.
    pub degree_fallback: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_condition: DEFAULT_MAX_CONDITION,
            degree_fallback: false,
        }
    }
}

/// A solved fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    /// The polynomial, in world units; its degree is the one actually used.
    pub polynomial: Polynomial<f64>,
    /// The 1-norm condition number of the scaled normal equations.
    pub condition: f64,
}

/// Fits g of total degree `degree` to `samples` by weighted least squares (Eq. 2.3), with
/// coordinates scaled by `h`. Samples of zero weight count for nothing. Errors name `at`.
pub fn fit_polynomial(
    samples: &[LocalSample],
    degree: Degree,
    h: f64,
    options: &FitOptions,
    at: QueryPoint,
) -> Result<Fit, MlsError> {
    let live = samples.iter().filter(|s| s.w > 0.0).count();
    let mut degree = degree;
    loop {
        let needed = degree.coefficients();
        let attempt = if live < needed {
            Err(MlsError::TooFewNeighbours {
                at,
                found: live,
                needed,
                step: format!("a degree-{} fit", degree.get()),
            })
        } else {
            solve_degree(samples, degree, h, options.max_condition, at)
        };
        match (attempt, degree.lower()) {
            (Err(_), Some(lower)) if options.degree_fallback => degree = lower,
            (result, _) => return result,
        }
    }
}

/// Dispatches to the fixed-size solver of the degree's coefficient count.
fn solve_degree(
    samples: &[LocalSample],
    degree: Degree,
    h: f64,
    max_condition: f64,
    at: QueryPoint,
) -> Result<Fit, MlsError> {
    let solved = match degree.coefficients() {
        1 => solve::<1>(samples, degree, h),
        3 => solve::<3>(samples, degree, h),
        6 => solve::<6>(samples, degree, h),
        10 => solve::<10>(samples, degree, h),
        _ => solve::<15>(samples, degree, h),
    };
    let ill = |condition| MlsError::IllConditioned {
        at,
        degree: degree.get(),
        condition,
        limit: max_condition,
    };
    let (scaled, condition) = solved.ok_or_else(|| ill(f64::INFINITY))?;
    if condition.is_nan() || condition > max_condition {
        return Err(ill(condition));
    }
    // Undo the scaling: g(x, y) = h·g'(x/h, y/h), so c_j = c'_j·h^(1 − a − b).
    let mut coefficients = [0.0; MAX_COEFFICIENTS];
    for (j, c) in scaled.iter().enumerate().take(degree.coefficients()) {
        let (a, b) = EXPONENTS[j];
        coefficients[j] = c * h.powi(1 - i32::from(a + b));
    }
    Ok(Fit {
        polynomial: Polynomial {
            degree,
            coefficients,
        },
        condition,
    })
}

/// Accumulates and solves the scaled normal equations of `N` coefficients, returning them
/// padded with zeros. `None` when the system is not positive definite to working precision.
fn solve<const N: usize>(
    samples: &[LocalSample],
    degree: Degree,
    h: f64,
) -> Option<([f64; MAX_COEFFICIENTS], f64)> {
    let inv_h = 1.0 / h;
    let mut a = SMatrix::<f64, N, N>::zeros();
    let mut b = SVector::<f64, N>::zeros();
    let mut m = [0.0; MAX_COEFFICIENTS];
    for s in samples.iter().filter(|s| s.w > 0.0) {
        monomials(degree, s.x * inv_h, s.y * inv_h, &mut m);
        let phi = SVector::<f64, N>::from_fn(|i, _| m[i]);
        a.ger(s.w, &phi, &phi, 1.0);
        b.axpy(s.w * s.f * inv_h, &phi, 1.0);
    }
    let chol = a.cholesky()?;
    let condition = norm1(&a) * norm1(&chol.inverse());
    let c = chol.solve(&b);
    if !c.iter().all(|v| v.is_finite()) || !condition.is_finite() {
        return None;
    }
    let mut out = [0.0; MAX_COEFFICIENTS];
    out[..N].copy_from_slice(c.as_slice());
    Some((out, condition))
}

/// The matrix 1-norm: the largest column sum of absolute values.
fn norm1<const N: usize>(a: &SMatrix<f64, N, N>) -> f64 {
    a.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_samples(g: impl Fn(f64, f64) -> f64) -> Vec<LocalSample> {
        let mut s = Vec::new();
        for i in -6..=6 {
            for j in -6..=6 {
                let (x, y) = (i as f64 * 0.13, j as f64 * 0.11);
                let w = (-(x * x + y * y)).exp();
                s.push(LocalSample {
                    x,
                    y,
                    f: g(x, y),
                    w,
                });
            }
        }
        s
    }

    #[test]
    fn reproduces_polynomials_of_its_degree() {
        let at = QueryPoint::new([0.0; 3]);
        let g = |x: f64, y: f64| 0.3 - 0.2 * x + 0.5 * y * y - 0.1 * x * x * y + 0.05 * y.powi(4);
        let fit = fit_polynomial(
            &grid_samples(g),
            Degree::new(4).unwrap(),
            0.7,
            &FitOptions::default(),
            at,
        )
        .unwrap();
        let c = fit.polynomial.coefficients;
        // Exact data: the residual is zero and only rounding in the solve remains, bounded by
        // condition × 1e-16 relative; the condition here is well under 1e6.
        assert!(fit.condition < 1e6, "condition {}", fit.condition);
        for (j, want) in [(0, 0.3), (1, -0.2), (5, 0.5), (7, -0.1), (14, 0.05)] {
            assert!((c[j] - want).abs() < 1e-9, "c{j} = {}", c[j]);
        }
        assert!((fit.polynomial.value(0.2, -0.3) - g(0.2, -0.3)).abs() < 1e-10);
    }

    #[test]
    fn collinear_samples_are_ill_conditioned_or_fall_back() {
        let at = QueryPoint::new([1.0, 2.0, 3.0]);
        let line: Vec<_> = (0..20)
            .map(|i| LocalSample {
                x: i as f64 * 0.1,
                y: 0.0,
                f: 1.0,
                w: 1.0,
            })
            .collect();
        let two = Degree::new(2).unwrap();
        let e = fit_polynomial(&line, two, 1.0, &FitOptions::default(), at).unwrap_err();
        assert!(
            matches!(e, MlsError::IllConditioned { degree: 2, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("query (1, 2, 3)"));
        let options = FitOptions {
            degree_fallback: true,
            ..FitOptions::default()
        };
        let fit = fit_polynomial(&line, two, 1.0, &options, at).unwrap();
        assert_eq!(fit.polynomial.degree.get(), 0);
        assert!((fit.polynomial.coefficients[0] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn too_few_samples_is_an_error() {
        let at = QueryPoint {
            index: Some(7),
            position: [0.0; 3],
        };
        let few = [LocalSample {
            x: 0.0,
            y: 0.0,
            f: 0.0,
            w: 1.0,
        }; 4];
        let e = fit_polynomial(
            &few,
            Degree::new(2).unwrap(),
            1.0,
            &FitOptions::default(),
            at,
        )
        .unwrap_err();
        assert!(matches!(
            e,
            MlsError::TooFewNeighbours {
                found: 4,
                needed: 6,
                ..
            }
        ));
        assert!(e.to_string().contains("point 7"));
    }
}
