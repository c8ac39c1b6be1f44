//! The weighted least-squares fit of the local polynomial g (Eq. 2.3).
//!
//! The normal equations A c = b, A = Σ θ_i φ(x_i/h, y_i/h) φᵀ, b = Σ θ_i (f_i/h) φ, are
//! accumulated in `f64` with the coordinates scaled by 1/h (column scaling: every entry is
//! O(1) whatever the units), solved by square-root-free Cholesky (A = L D Lᵀ), and judged by
//! the exact 1-norm condition number ‖A‖₁‖A⁻¹‖₁ (A is at most 15 × 15, so the inverse costs
//! less than the sums).
//!
//! The samples are held in columns, two samples side by side (`SampleColumns`), and the
//! sums run one pass per total degree of the monomials, two samples at once, so that each
//! pass keeps few running sums in registers (see `columns`); the sums' order is fixed by
//! the samples' order, so the bits are the same at any thread count.

mod columns;
mod lanes;

pub(crate) use columns::SampleColumns;
pub(crate) use lanes::Lanes;

use pss_core::simd::with_avx2;

use crate::basis::{Degree, EXPONENTS, MAX_COEFFICIENTS, Polynomial};
use crate::error::{MlsError, QueryPoint};

/// Default largest condition number accepted: 10¹⁰. The solve is in `f64`, so an accepted
/// fit keeps at least ~6 significant digits in its scaled coefficients; well-spread
/// neighbourhoods stay far below it (the tests print theirs).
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
    let inv_h = 1.0 / h;
    let mut columns = SampleColumns::default();
    for s in samples {
        columns.push_scaled(s.x * inv_h, s.y * inv_h, s.f * inv_h, s.w);
    }
    fit_columns(&mut columns, degree, h, options, at)
}

/// [`fit_polynomial`] of the samples in `columns`, which keep the buffers of the sums.
pub(crate) fn fit_columns(
    columns: &mut SampleColumns,
    degree: Degree,
    h: f64,
    options: &FitOptions,
    at: QueryPoint,
) -> Result<Fit, MlsError> {
    let live = columns.live();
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
            solve_degree(columns, degree, h, options.max_condition, at)
        };
        match (attempt, degree.lower()) {
            (Err(_), Some(lower)) if options.degree_fallback => degree = lower,
            (result, _) => return result,
        }
    }
}

/// Dispatches to the fixed-size solver of the degree's coefficient count.
fn solve_degree(
    columns: &mut SampleColumns,
    degree: Degree,
    h: f64,
    max_condition: f64,
    at: QueryPoint,
) -> Result<Fit, MlsError> {
    let solved = match degree.coefficients() {
        1 => solve::<1, 1>(columns, degree),
        3 => solve::<3, 6>(columns, degree),
        6 => solve::<6, 15>(columns, degree),
        10 => solve::<10, 28>(columns, degree),
        _ => solve::<15, 45>(columns, degree),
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
    // h^(1 − t) for each total degree t: h, 1, 1/h, …
    let mut scale = [h; Degree::MAX + 1];
    for t in 1..scale.len() {
        scale[t] = if t == 1 { 1.0 } else { scale[t - 1] / h };
    }
    let mut coefficients = [0.0; MAX_COEFFICIENTS];
    for (j, c) in scaled.iter().enumerate().take(degree.coefficients()) {
        let (a, b) = EXPONENTS[j];
        coefficients[j] = c * scale[usize::from(a + b)];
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
/// padded with zeros and the exact 1-norm condition number. `None` when the system is not
/// positive definite to working precision (a pivot of A = L D Lᵀ ≤ 0) or the solve
/// overflows.
///
/// A_ij = Σ θ φ_i φ_j is the weighted moment Σ θ xᵃyᵇ of the monomial φ_i φ_j, of total
/// degree up to 2m: only the `M` distinct moments are accumulated ([`SampleColumns::sums`]: 15 for
/// degree 2, where the upper triangle of A has 21 entries), and A is read out of them. The
/// factors of A = L D Lᵀ give c by two unit-triangular solves and a scaling, and
/// A⁻¹ = L⁻ᵀ D⁻¹ L⁻¹ from the triangular inverse L⁻¹, for ‖A⁻¹‖₁.
///
/// Here and in the helpers below the loops index the matrices as the formulas do, over
/// triangular ranges, rather than through iterators.
#[allow(clippy::needless_range_loop)]
fn solve<const N: usize, const M: usize>(
    columns: &mut SampleColumns,
    degree: Degree,
) -> Option<([f64; MAX_COEFFICIENTS], f64)> {
    debug_assert_eq!(degree.coefficients(), N);
    debug_assert_eq!(M, (2 * degree.get() + 1) * (2 * degree.get() + 2) / 2);
    let (moments, b) = columns.sums::<N, M>(degree);
    with_avx2(|| solve_normal_equations::<N, M>(&moments, &b))
}

/// The normal equations of [`solve`] read out of their moments and solved, with the
/// condition number; inlined into each of its builds ([`with_avx2`]).
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn solve_normal_equations<const N: usize, const M: usize>(
    moments: &[f64; M],
    b: &[f64; N],
) -> Option<([f64; MAX_COEFFICIENTS], f64)> {
    let mut a = [[0.0f64; N]; N];
    for i in 0..N {
        for j in 0..N {
            let (ai, bi) = EXPONENTS[i];
            let (aj, bj) = EXPONENTS[j];
            a[i][j] = moments[moment_index(ai + aj, bi + bj)];
        }
    }
    let (l, inv_d) = ldl(&a)?;
    // Forward substitution, scaling and back substitution: L z = b, D y = z, Lᵀ c = y.
    let mut c = [0.0f64; N];
    for i in 0..N {
        let mut v = b[i];
        for k in 0..i {
            v -= l[i][k] * c[k];
        }
        c[i] = v;
    }
    for i in (0..N).rev() {
        let mut v = c[i] * inv_d[i];
        for k in i + 1..N {
            v -= l[k][i] * c[k];
        }
        c[i] = v;
    }
    let condition = norm1(&a) * norm1(&inverse_from_ldl(&l, &inv_d));
    if !c.iter().all(|v| v.is_finite()) || !condition.is_finite() {
        return None;
    }
    let mut out = [0.0; MAX_COEFFICIENTS];
    out[..N].copy_from_slice(&c);
    Some((out, condition))
}

/// The position of xᵃyᵇ among the monomials ordered as [`EXPONENTS`] (by total degree, then
/// by rising power of y), of any total degree.
fn moment_index(a: u8, b: u8) -> usize {
    let (a, b) = (usize::from(a), usize::from(b));
    (a + b) * (a + b + 1) / 2 + b
}

/// The unit lower-triangular L (its diagonal left out) and the reciprocals of the pivots D
/// with A = L D Lᵀ, the square-root-free Cholesky factorisation (Golub & Van Loan §4.1.2),
/// or `None` when a pivot is not positive (A is not positive definite to working
/// precision). One division a column and no square root: those are what the small solves
/// wait on.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn ldl<const N: usize>(a: &[[f64; N]; N]) -> Option<([[f64; N]; N], [f64; N])> {
    let mut l = [[0.0f64; N]; N];
    // ld[i][k] = l_ik·d_k, kept so that each product l_ik·d_k·l_jk takes one multiplication.
    let mut ld = [[0.0f64; N]; N];
    let mut inv = [0.0f64; N];
    for j in 0..N {
        let mut d = a[j][j];
        for k in 0..j {
            d -= ld[j][k] * l[j][k];
        }
        // Not positive, or NaN.
        if d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        inv[j] = 1.0 / d;
        for i in j + 1..N {
            let mut v = a[i][j];
            for k in 0..j {
                v -= ld[i][k] * l[j][k];
            }
            ld[i][j] = v;
            l[i][j] = v * inv[j];
        }
    }
    Some((l, inv))
}

/// A⁻¹ = L⁻ᵀ D⁻¹ L⁻¹ from the factors of [`ldl`], through the unit lower-triangular
/// X = L⁻¹.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn inverse_from_ldl<const N: usize>(l: &[[f64; N]; N], inv_d: &[f64; N]) -> [[f64; N]; N] {
    let mut x = [[0.0f64; N]; N];
    for j in 0..N {
        x[j][j] = 1.0;
        for i in j + 1..N {
            let mut v = -l[i][j];
            for k in j + 1..i {
                v -= l[i][k] * x[k][j];
            }
            x[i][j] = v;
        }
    }
    let mut inv = [[0.0f64; N]; N];
    for i in 0..N {
        for j in i..N {
            // (Xᵀ D⁻¹ X)_ij = Σ_k x_ki x_kj / d_k, over k ≥ max(i, j) = j.
            let mut v = 0.0;
            for k in j..N {
                v += x[k][i] * x[k][j] * inv_d[k];
            }
            inv[i][j] = v;
            inv[j][i] = v;
        }
    }
    inv
}

/// The matrix 1-norm: the largest column sum of absolute values.
#[inline(always)]
fn norm1<const N: usize>(a: &[[f64; N]; N]) -> f64 {
    (0..N)
        .map(|j| a.iter().map(|row| row[j].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::monomials_n;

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
    fn ldl_inverse_and_condition_match_nalgebra() {
        // A symmetric positive definite 6 × 6 from the degree-2 sums of the grid samples.
        let mut a = nalgebra::SMatrix::<f64, 6, 6>::zeros();
        for s in grid_samples(|x, _| x) {
            let m = monomials_n::<6>(s.x, s.y);
            let phi = nalgebra::SVector::<f64, 6>::from_fn(|i, _| m[i]);
            a.ger(s.w, &phi, &phi, 1.0);
        }
        let arr: [[f64; 6]; 6] = std::array::from_fn(|i| std::array::from_fn(|j| a[(i, j)]));
        let (l, inv_d) = ldl(&arr).unwrap();
        let inv = inverse_from_ldl(&l, &inv_d);
        let want = a.cholesky().unwrap().inverse();
        // Both are backward-stable inverses: they agree to condition × ε relative.
        let cond = norm1(&arr) * norm1(&inv);
        for i in 0..6 {
            for j in 0..6 {
                assert!((inv[i][j] - want[(i, j)]).abs() <= 1e-14 * cond * want.amax());
            }
        }
        let nalgebra_cond = a.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max)
            * want
                .column_iter()
                .map(|c| c.abs().sum())
                .fold(0.0, f64::max);
        assert!(
            (cond / nalgebra_cond - 1.0).abs() < 1e-10,
            "{cond} vs {nalgebra_cond}"
        );
        let mut singular = arr;
        singular[5] = singular[4];
        for row in &mut singular {
            row[5] = row[4];
        }
        assert!(ldl(&singular).is_none());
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
