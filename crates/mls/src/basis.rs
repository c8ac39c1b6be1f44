//! Bivariate polynomial bases of total degree 0 to 4 over the local frame (Eq. 2.3).

use pss_core::Real;

use crate::MlsError;

/// The most coefficients a supported polynomial has: 15, for total degree 4.
pub const MAX_COEFFICIENTS: usize = 15;

/// The total degree m of the local polynomial g (Eq. 2.3), 0 to 4. The thesis recommends 3
/// or 4 (section 2.2.3); 2 is the usual speed trade-off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Degree(u8);

impl Degree {
    /// The highest supported degree.
    pub const MAX: usize = 4;

    /// Degree `m`; fails unless `m ≤ 4`.
    pub fn new(m: usize) -> Result<Self, MlsError> {
        if m <= Self::MAX {
            Ok(Degree(m as u8))
        } else {
            Err(MlsError::InvalidParameter {
                name: "polynomial degree",
                value: m.to_string(),
                reason: "must be 0 to 4",
            })
        }
    }

    /// The degree as a number.
    pub fn get(self) -> usize {
        self.0 as usize
    }

    /// The number of monomials of total degree ≤ m: (m + 1)(m + 2)/2.
    pub fn coefficients(self) -> usize {
        let m = self.get();
        (m + 1) * (m + 2) / 2
    }

    /// The next lower degree, if any.
    pub fn lower(self) -> Option<Degree> {
        self.0.checked_sub(1).map(Degree)
    }
}

/// The exponents (a, b) of monomial j, xᵃyᵇ, in the basis order: by total degree, then by
/// rising power of y: 1, x, y, x², xy, y², x³, x²y, xy², y³, x⁴, …, y⁴.
pub const EXPONENTS: [(u8, u8); MAX_COEFFICIENTS] = [
    (0, 0),
    (1, 0),
    (0, 1),
    (2, 0),
    (1, 1),
    (0, 2),
    (3, 0),
    (2, 1),
    (1, 2),
    (0, 3),
    (4, 0),
    (3, 1),
    (2, 2),
    (1, 3),
    (0, 4),
];

/// Writes the first `degree.coefficients()` monomials at (x, y) into `out`, in the order of
/// [`EXPONENTS`].
#[inline]
pub fn monomials<T: Real>(degree: Degree, x: T, y: T, out: &mut [T; MAX_COEFFICIENTS]) {
    out[0] = T::one();
    let mut start = 0;
    for k in 1..=degree.get() {
        // Row k is row k − 1 times x, plus its last entry times y.
        let next = start + k;
        for j in 0..k {
            out[next + j] = out[start + j] * x;
        }
        out[next + k] = out[start + k - 1] * y;
        start = next;
    }
}

/// The first `N` monomials at (x, y), in the order of [`EXPONENTS`], as [`monomials`] writes
/// them (the same products in the same order, so the same bits), for a number of
/// coefficients known at compile time: the loops unroll and the values stay in registers.
#[inline(always)]
pub fn monomials_n<const N: usize>(x: f64, y: f64) -> [f64; N] {
    scaled_monomials_n(1.0, x, y)
}

/// `w` times the first `N` monomials at (x, y), in the order of [`EXPONENTS`]: each is the
/// product of an earlier one and x or y (one product a monomial, none for the scale), so with
/// `w = 1` these are [`monomials_n`]'s values and the weighted moments of a fit need no
/// separate multiplication by the weight.
#[inline(always)]
pub fn scaled_monomials_n<const N: usize>(w: f64, x: f64, y: f64) -> [f64; N] {
    let mut out = [0.0; N];
    out[0] = w;
    let (mut start, mut k) = (0, 1);
    while start + k < N {
        let next = start + k;
        for j in 0..k {
            out[next + j] = out[start + j] * x;
        }
        out[next + k] = out[start + k - 1] * y;
        start = next;
        k += 1;
    }
    out
}

/// A bivariate polynomial g(x, y) = Σ c_j xᵃʲ yᵇʲ of total degree ≤ m over a [`Frame`]
/// (Eq. 2.3), coefficients in world units and in the order of [`EXPONENTS`].
///
/// [`Frame`]: crate::Frame
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polynomial<S: Real> {
    /// The total degree m.
    pub degree: Degree,
    /// The coefficients c_j; entries past `degree.coefficients()` are zero.
    pub coefficients: [S; MAX_COEFFICIENTS],
}

impl<S: Real> Polynomial<S> {
    /// The coefficients in use.
    pub fn used(&self) -> &[S] {
        &self.coefficients[..self.degree.coefficients()]
    }

    /// g(x, y).
    pub fn value(&self, x: S, y: S) -> S {
        let mut m = [S::zero(); MAX_COEFFICIENTS];
        monomials(self.degree, x, y, &mut m);
        self.used()
            .iter()
            .zip(&m)
            .fold(S::zero(), |s, (c, m)| s + *c * *m)
    }

    /// The gradient (∂g/∂x, ∂g/∂y) at (x, y).
    pub fn gradient(&self, x: S, y: S) -> [S; 2] {
        let mut g = [S::zero(); 2];
        for (c, &(a, b)) in self.used().iter().zip(&EXPONENTS) {
            g[0] += *c * deriv_term(x, a, 1) * powi(y, b);
            g[1] += *c * powi(x, a) * deriv_term(y, b, 1);
        }
        g
    }

    /// The Hessian [[g_xx, g_xy], [g_xy, g_yy]] at (x, y).
    pub fn hessian(&self, x: S, y: S) -> [[S; 2]; 2] {
        let (mut xx, mut xy, mut yy) = (S::zero(), S::zero(), S::zero());
        for (c, &(a, b)) in self.used().iter().zip(&EXPONENTS) {
            xx += *c * deriv_term(x, a, 2) * powi(y, b);
            xy += *c * deriv_term(x, a, 1) * deriv_term(y, b, 1);
            yy += *c * powi(x, a) * deriv_term(y, b, 2);
        }
        [[xx, xy], [xy, yy]]
    }

    /// The same polynomial in another precision.
    pub fn cast<T: Real>(&self) -> Polynomial<T> {
        Polynomial {
            degree: self.degree,
            coefficients: self.coefficients.map(|c| T::of_f64(c.as_f64())),
        }
    }
}

/// xⁿ for a small exponent (x⁰ = 1, also for x = 0).
fn powi<S: Real>(x: S, n: u8) -> S {
    (0..n).fold(S::one(), |p, _| p * x)
}

/// The `order`-th derivative of xᵃ: a(a−1)…(a−order+1)·x^(a−order), zero when order > a.
fn deriv_term<S: Real>(x: S, a: u8, order: u8) -> S {
    if order > a {
        return S::zero();
    }
    let factor = (0..order).fold(1.0, |f, i| f * f64::from(a - i));
    S::of_f64(factor) * powi(x, a - order)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monomials_follow_the_exponent_table() {
        let (x, y) = (1.5f64, -0.75);
        let mut m = [0.0; MAX_COEFFICIENTS];
        monomials(Degree::new(4).unwrap(), x, y, &mut m);
        for (j, &(a, b)) in EXPONENTS.iter().enumerate() {
            assert_eq!(m[j], x.powi(a.into()) * y.powi(b.into()), "monomial {j}");
            assert!(usize::from(a + b) == (0..=4).find(|k| j < (k + 1) * (k + 2) / 2).unwrap());
        }
        assert_eq!(Degree::new(3).unwrap().coefficients(), 10);
        assert_eq!(monomials_n::<15>(x, y), m);
        assert_eq!(monomials_n::<6>(x, y), m[..6]);
        assert_eq!(monomials_n::<1>(x, y), [1.0]);
        assert!(Degree::new(5).is_err());
        assert_eq!(Degree::new(0).unwrap().lower(), None);
    }

    #[test]
    fn derivatives_of_a_known_polynomial() {
        // g = 1 + 2x − y + 3xy + x²y − 0.5y⁴
        let mut c = [0.0f64; MAX_COEFFICIENTS];
        c[0] = 1.0;
        c[1] = 2.0;
        c[2] = -1.0;
        c[4] = 3.0;
        c[7] = 1.0;
        c[14] = -0.5;
        let p = Polynomial {
            degree: Degree::new(4).unwrap(),
            coefficients: c,
        };
        let (x, y) = (0.5, -2.0);
        assert_eq!(p.value(x, y), 1.0 + 1.0 + 2.0 - 3.0 - 0.5 - 8.0);
        let [gx, gy] = p.gradient(x, y);
        assert_eq!(gx, 2.0 + 3.0 * y + 2.0 * x * y);
        assert_eq!(gy, -1.0 + 3.0 * x + x * x - 2.0 * y.powi(3));
        let h = p.hessian(x, y);
        assert_eq!(h, [[2.0 * y, 3.0 + 2.0 * x], [3.0 + 2.0 * x, -6.0 * y * y]]);
    }
}
