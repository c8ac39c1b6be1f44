//! [`ExactSum`]: the sum of non-negative `f64`s, exact until rounded once, so that it is the
//! same whatever order (or grouping, across tiles and threads) the terms arrive in.

/// Limbs of the accumulator: 2⁻¹⁰⁷⁴ (the least subnormal) is bit 0, the largest finite
/// `f64` ends below bit 2098, and 64 more bits hold the carries of 2⁶⁴ terms.
const LIMBS: usize = 35;

/// An exact sum of non-negative finite `f64` values, as a fixed-point integer of 2240
/// bits in units of 2⁻¹⁰⁷⁴, rounded to the nearest `f64` (ties to even) only by
/// [`ExactSum::value`]. Adding costs a few integer operations; the result is the correctly
/// rounded sum, independent of the order of the terms.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExactSum {
    limbs: [u64; LIMBS],
}

impl Default for ExactSum {
    fn default() -> Self {
        Self::new()
    }
}

impl ExactSum {
    /// Zero.
    pub fn new() -> Self {
        ExactSum { limbs: [0; LIMBS] }
    }

    /// Adds `x`. Returns false (and adds nothing) where `x` is negative, NaN or infinite.
    pub fn add(&mut self, x: f64) -> bool {
        if !(x.is_finite() && x >= 0.0) {
            return false;
        }
        let bits = x.to_bits();
        let exponent = ((bits >> 52) & 0x7ff) as usize;
        let fraction = bits & ((1 << 52) - 1);
        // x = mantissa × 2^(shift − 1074).
        let (mantissa, shift) = if exponent == 0 {
            (fraction, 0)
        } else {
            (fraction | (1 << 52), exponent - 1)
        };
        let (limb, offset) = (shift / 64, shift % 64);
        let wide = (mantissa as u128) << offset;
        self.add_at(limb, wide as u64);
        self.add_at(limb + 1, (wide >> 64) as u64);
        true
    }

    /// Adds another sum.
    pub fn merge(&mut self, other: &ExactSum) {
        for (k, &v) in other.limbs.iter().enumerate() {
            self.add_at(k, v);
        }
    }

    fn add_at(&mut self, mut k: usize, v: u64) {
        let (sum, mut carry) = self.limbs[k].overflowing_add(v);
        self.limbs[k] = sum;
        while carry && k + 1 < LIMBS {
            k += 1;
            let (sum, c) = self.limbs[k].overflowing_add(1);
            self.limbs[k] = sum;
            carry = c;
        }
    }

    fn bit(&self, i: usize) -> bool {
        (self.limbs[i / 64] >> (i % 64)) & 1 == 1
    }

    /// The sum rounded to the nearest `f64`, ties to even; infinity beyond the largest.
    pub fn value(&self) -> f64 {
        let Some(top_limb) = self.limbs.iter().rposition(|&l| l != 0) else {
            return 0.0;
        };
        let top = top_limb * 64 + 63 - self.limbs[top_limb].leading_zeros() as usize;
        if top < 53 {
            // At most 53 bits: exact as an integer times 2^−1074 (a subnormal or the least
            // normals), which the multiplication by a power of two keeps exact.
            let m = self.limbs[0];
            return m as f64 * f64::from_bits(1);
        }
        // The 53 bits from `top` down, the next bit, and whether any below is set.
        let low = top - 52;
        let mut m = 0u64;
        for i in (low..=top).rev() {
            m = (m << 1) | self.bit(i) as u64;
        }
        let round = self.bit(low - 1);
        let sticky = (0..low - 1).any(|i| self.bit(i));
        let mut top = top;
        if round && (sticky || m & 1 == 1) {
            m += 1;
            if m == 1 << 53 {
                m >>= 1;
                top += 1;
            }
        }
        // m × 2^(top − 52 − 1074), m in [2^52, 2^53): biased exponent top − 51.
        let biased = top - 51;
        if biased >= 0x7ff {
            return f64::INFINITY;
        }
        f64::from_bits(((biased as u64) << 52) | (m & ((1 << 52) - 1)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn small_sums_are_the_float_sums_where_those_are_exact() {
        let mut s = ExactSum::new();
        for x in [1.0, 2.0, 0.5, 0.25, 1e-300, 0.0] {
            assert!(s.add(x));
        }
        assert_eq!(s.value(), 3.75 + 1e-300);
        assert!(!s.add(-1.0) && !s.add(f64::NAN) && !s.add(f64::INFINITY));
        assert_eq!(ExactSum::new().value(), 0.0);
        let mut tiny = ExactSum::new();
        tiny.add(f64::from_bits(1));
        tiny.add(f64::from_bits(3));
        assert_eq!(tiny.value(), f64::from_bits(4));
        let mut big = ExactSum::new();
        big.add(f64::MAX);
        big.add(f64::MAX);
        assert_eq!(big.value(), f64::INFINITY);
    }

    #[test]
    fn rounds_to_nearest_even() {
        // 1 + 2^−53 is a tie: rounds to 1; with a further 2^−105 it rounds up.
        let mut s = ExactSum::new();
        s.add(1.0);
        s.add(2f64.powi(-53));
        assert_eq!(s.value(), 1.0);
        s.add(2f64.powi(-105));
        assert_eq!(s.value(), 1.0 + f64::EPSILON);
        // 1 + 3·2^−53 is a tie between 1 + ε and 1 + 2ε: to even, 1 + 2ε.
        let mut t = ExactSum::new();
        t.add(1.0);
        t.add(3.0 * 2f64.powi(-53));
        assert_eq!(t.value(), 1.0 + 2.0 * f64::EPSILON);
    }

    proptest! {
        #[test]
        fn the_sum_is_independent_of_order_and_grouping(
            values in proptest::collection::vec(0.0f64..1e6, 1..200),
            split in 0usize..200,
        ) {
            let mut forward = ExactSum::new();
            for &v in &values {
                forward.add(v);
            }
            let mut backward = ExactSum::new();
            for &v in values.iter().rev() {
                backward.add(v);
            }
            let split = split.min(values.len());
            let (mut a, mut b) = (ExactSum::new(), ExactSum::new());
            values[..split].iter().for_each(|&v| { a.add(v); });
            values[split..].iter().for_each(|&v| { b.add(v); });
            a.merge(&b);
            prop_assert_eq!(forward.value(), backward.value());
            prop_assert_eq!(forward.value(), a.value());
            // Within half an ulp of a sum taken in a wider compensated form.
            let (mut hi, mut lo) = (0.0f64, 0.0f64);
            for &v in &values {
                let t = hi + v;
                lo += if hi.abs() >= v.abs() { (hi - t) + v } else { (v - t) + hi };
                hi = t;
            }
            let reference = hi + lo;
            prop_assert!((forward.value() - reference).abs() <= reference * f64::EPSILON);
        }
    }
}
