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
}

macro_rules! impl_real {
    ($t:ty, $name:literal) => {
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
        }
    };
}

impl_real!(f32, "f32");
impl_real!(f64, "f64");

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
