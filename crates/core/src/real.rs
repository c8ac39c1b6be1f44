//! The one scalar trait of the project.

use std::fmt::{Debug, Display};

/// The floating-point scalar that every algorithm in pss is generic over: `f32` or `f64`.
///
/// It is nalgebra's [`nalgebra::RealField`] (so vectors, matrices and decompositions work)
/// plus the few conversions that reading files and printing reports need. Conversions go
/// through `f64`, which represents every `f32` exactly.
pub trait Real:
    nalgebra::RealField + Copy + Default + Debug + Display + PartialOrd + Send + Sync + 'static
{
    /// Short name for reports: `"f32"` or `"f64"`.
    const NAME: &'static str;
    /// Machine epsilon of the type.
    const EPSILON: Self;
    /// Largest finite value of the type.
    const MAX: Self;

    /// Converts from `f64`, rounding to nearest where the type is narrower.
    fn of_f64(value: f64) -> Self;
    /// Converts to `f64`, exactly.
    fn as_f64(self) -> f64;
    /// Converts from `f32`, exactly.
    fn of_f32(value: f32) -> Self;
    /// Converts to `f32`, rounding to nearest where the type is wider.
    fn as_f32(self) -> f32;
    /// Converts a count or an index, rounding to nearest above 2^24 (f32) or 2^53 (f64).
    fn of_usize(value: usize) -> Self {
        Self::of_f64(value as f64)
    }
    /// True when the value is neither NaN nor infinite.
    fn is_finite_value(self) -> bool {
        self.as_f64().is_finite()
    }
    /// `out[k] = e^{−d[k]·scale}` for `k` below the shorter length, the kernel of a
    /// Gaussian weight over a neighbourhood: in `f64` by
    /// [`crate::batch_exp::exp_neg_estrin_scaled`] (the bits of
    /// [`crate::batch_exp::exp_neg_estrin`] of each product), in `f32` by libm's `expf` of
    /// each negated product.
    fn exp_neg_scaled_many(d: &[Self], scale: Self, out: &mut [Self]);
    /// [`Self::exp_neg_scaled_many`] of squared distances given in `f64`, cut at `limit`:
    /// `out[k]` is e^{−S(d[k])·scale}, widened to `f64`, where `d[k] ≤ limit` and that value
    /// is above zero, and 0 elsewhere (beyond the limit, NaN, underflowed); a neighbourhood's
    /// Gaussian weights cut at its squared radius, in one pass. In `f64` by
    /// [`crate::batch_exp::exp_neg_estrin_scaled_within`], in `f32` by libm's `expf` of each
    /// negated product of the distance rounded to `f32`.
    fn exp_neg_scaled_within(d: &[f64], scale: Self, limit: f64, out: &mut [f64]);
}

macro_rules! impl_real {
    ($t:ty, $name:literal, $exp_neg_scaled_many:expr, $exp_neg_scaled_within:expr) => {
        impl Real for $t {
            const NAME: &'static str = $name;
            const EPSILON: Self = <$t>::EPSILON;
            const MAX: Self = <$t>::MAX;
            #[inline]
            fn of_f64(value: f64) -> Self {
                value as $t
            }
            #[inline]
            fn as_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn of_f32(value: f32) -> Self {
                value as $t
            }
            #[inline]
            fn as_f32(self) -> f32 {
                self as f32
            }
            #[inline]
            fn is_finite_value(self) -> bool {
                self.is_finite()
            }
            #[inline]
            fn exp_neg_scaled_many(d: &[Self], scale: Self, out: &mut [Self]) {
                $exp_neg_scaled_many(d, scale, out)
            }
            #[inline]
            fn exp_neg_scaled_within(d: &[f64], scale: Self, limit: f64, out: &mut [f64]) {
                $exp_neg_scaled_within(d, scale, limit, out)
            }
        }
    };
}

impl_real!(
    f32,
    "f32",
    |d: &[f32], scale: f32, out: &mut [f32]| {
        for (o, &x) in out.iter_mut().zip(d) {
            *o = (-(x * scale)).exp();
        }
    },
    |d: &[f64], scale: f32, limit: f64, out: &mut [f64]| {
        for (o, &x) in out.iter_mut().zip(d) {
            let inside = if x < limit { x } else { limit };
            let v = f64::from((-(inside as f32 * scale)).exp());
            *o = if x <= limit && v > 0.0 { v } else { 0.0 };
        }
    }
);
impl_real!(
    f64,
    "f64",
    crate::batch_exp::exp_neg_estrin_scaled,
    crate::batch_exp::exp_neg_estrin_scaled_within
);

#[cfg(test)]
mod tests {
    use super::Real;

    fn round_trip<S: Real>() {
        for v in [0.0, 1.5, -3.25, 0.125] {
            assert_eq!(S::of_f64(v).as_f64(), (v as f32) as f64);
        }
        assert!(!S::of_f64(f64::NAN).is_finite_value());
        assert!(S::of_f64(1.0).is_finite_value());
    }

    #[test]
    fn conversions_in_both_precisions() {
        // The test values are exact in f32, so both precisions give the same f64 back.
        round_trip::<f32>();
        round_trip::<f64>();
        assert_eq!(f64::NAME, "f64");
        assert_eq!(f32::of_usize(3), 3.0);
    }
}
