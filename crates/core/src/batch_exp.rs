//! `exp(−x)` over a slice, in a form the compiler vectorises: the Gaussian weights of a
//! neighbourhood (the bilateral filter's `W_c · W_s`, Eq. 4.2 of the thesis) are a few dozen
//! independent exponentials, and calling libm's scalar `exp` for each is the largest single
//! cost of a filter pass.
//!
//! Use it over a batch, not one value at a time: its polynomial is a chain of 26 dependent
//! operations without fused multiply–adds, longer in latency than libm's table-driven `exp`,
//! so it pays only where a loop runs several lanes at once. (One value at a time it is slower
//! than libm's; [`exp_neg_estrin`] evaluates the same series with a chain less than half as
//! long, fit for one value and for batches alike: [`exp_neg_estrin_scaled`] and
//! [`exp_neg_estrin_scaled_within`] take a neighbourhood's Gaussian weights in one call.)
//!
//! The method is the textbook one (Cody and Waite's reduction):
//!
//! - `k = round(x / ln 2)`, by adding and subtracting 1.5·2⁵² (exact for `|x / ln 2| < 2⁵¹`);
//! - `r = k·ln 2 − x`, with ln 2 split into a high part of 32 significant bits (so `k·ln2_hi`
//!   is exact for `|k| < 2²¹`) and the rest, so `|r| ≤ ln 2 / 2` to within an ulp;
//! - `exp(r)` by its Taylor series to degree 13, whose truncation error is below
//!   `(ln 2 / 2)¹⁴ / 14! ≈ 4·10⁻¹⁹`, far below an ulp;
//! - `exp(−x) = 2⁻ᵏ · exp(r)`, with `2⁻ᵏ` built from its exponent bits.
//!
//! Every step is plain arithmetic and bit operations without branches or table lookups, so a
//! loop over a slice runs two lanes at a time on SSE2 (and wider where the target allows).
//! The result is within 2·10⁻¹⁶ relative of the exact value over the whole range (the tests
//! check 4·10⁻¹⁶ against libm on a dense sweep) and the same bits on every machine and thread
//! count, since it uses no fused operations and no lookup of the CPU.

use crate::Real;
use crate::simd::with_avx2;

/// Above this, `exp(−x)` is taken as zero. libm would still return subnormals up to 745;
/// a weight below 10⁻³⁰⁷ next to any other weight changes no sum.
pub const EXP_NEG_CUTOFF: f64 = 708.0;

/// Replaces every `x` of `values` by `exp(−x)`. The inputs are exponents of weights, so
/// `x ≥ 0`; a NaN stays NaN and `x > EXP_NEG_CUTOFF` (infinity included) gives zero.
///
/// In `f32` the values are computed in `f64` and rounded once.
pub fn exp_neg_in_place<S: Real>(values: &mut [S]) {
    for v in values {
        *v = S::of_f64(exp_neg(v.as_f64()));
    }
}

/// `exp(−x)` for `x ≥ 0` (see the [module documentation](self)). Always inlined, so that a
/// caller's loop over its neighbours vectorises.
#[inline(always)]
pub fn exp_neg(x: f64) -> f64 {
    // 1 / i! for i = 13 down to 2.
    const INV_FACT: [f64; 12] = [
        1.0 / 6_227_020_800.0,
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
    ];
    let (r, t) = reduce(x);
    let mut p = INV_FACT[0];
    for c in &INV_FACT[1..] {
        p = p * r + c;
    }
    p = (p * r + 1.0) * r + 1.0;
    scale_back(x, p, t)
}

/// 1.5 · 2⁵²: added to x·log₂e, it rounds k = round(x·log₂e) into the significand's low bits.
const SHIFTER: f64 = 6_755_399_441_055_744.0;

/// The Cody–Waite reduction of both exps: r = k·ln 2 − x with k = round(x·log₂e), |r| ≤ ln 2 / 2,
/// in two steps of ln 2 = LN2_HI + LN2_LO (LN2_HI with its low 21 bits zero, fdlibm's split,
/// by bits), and t = x·log₂e + [`SHIFTER`], which carries k. NaN and values past the cut-off
/// are handled by [`scale_back`]; the arithmetic runs on a value in range so that every
/// lane stays finite.
#[inline(always)]
fn reduce(x: f64) -> (f64, f64) {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    let clamped = if x < EXP_NEG_CUTOFF {
        x
    } else {
        EXP_NEG_CUTOFF
    };
    let t = clamped * LOG2E + SHIFTER;
    let k = t - SHIFTER;
    ((k * LN2_HI - clamped) + k * LN2_LO, t)
}

/// exp(−x) = exp(r)·2⁻ᵏ from p = exp(r) and [`reduce`]'s t, built from the exponent bits;
/// zero past the cut-off, NaN for NaN.
#[inline(always)]
fn scale_back(x: f64, p: f64, t: f64) -> f64 {
    // k as an integer: the low bits of t's significand (t = 1.5·2⁵² + k exactly).
    let k_int = t.to_bits().wrapping_sub(SHIFTER.to_bits()) as i64;
    let scale = f64::from_bits(((1023 - k_int) as u64) << 52);
    let y = p * scale;
    if x <= EXP_NEG_CUTOFF {
        y
    } else if x > EXP_NEG_CUTOFF {
        0.0
    } else {
        x
    }
}

/// [`exp_neg`] with its polynomial evaluated by Estrin's scheme instead of Horner's: the
/// same reduction and the same degree-13 Taylor series, split into independent pairs of
/// terms combined by powers r², r⁴ of the reduced argument, and 1 + (r + r²·q) summed last
/// so that the leading terms round once. Its chain of dependent operations is 11 long instead
/// of 28, so it costs little more than libm's `exp` where it is called one value at a time,
/// and still vectorises over a slice. Within 4·10⁻¹⁶ relative of libm (the tests check a
/// dense sweep); not the same bits as [`exp_neg`].
#[inline(always)]
pub fn exp_neg_estrin(x: f64) -> f64 {
    // 1 / i! for i = 2 to 13.
    const C: [f64; 12] = [
        0.5,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let (r, t) = reduce(x);
    let r2 = r * r;
    let r4 = r2 * r2;
    let a = |i: usize| C[i] + C[i + 1] * r;
    let b0 = a(0) + r2 * a(2);
    let b1 = a(4) + r2 * a(6);
    let b2 = a(8) + r2 * a(10);
    let q = b0 + r4 * (b1 + r4 * b2);
    scale_back(x, 1.0 + (r + r2 * q), t)
}

/// `out[k] = exp_neg_estrin(d[k] · scale)` for `k` below the shorter length: a
/// neighbourhood's Gaussian weights e^{−d²/h²} in one call. On x86-64 with AVX2 (detected
/// at run time, [`with_avx2`]) the same loop runs compiled for AVX2, four lanes at a time
/// where the baseline target (SSE2) takes two: the same operations in the same order on
/// each value, and no fused multiply–add (Rust never contracts on its own, and FMA is not
/// enabled), so the same bits on every x86-64 machine.
pub fn exp_neg_estrin_scaled(d: &[f64], scale: f64, out: &mut [f64]) {
    with_avx2(|| scaled_loop::<false>(d, scale, f64::INFINITY, out));
}

/// [`exp_neg_estrin_scaled`] cut at `limit`: `out[k] = exp_neg_estrin(d[k] · scale)` where
/// `d[k] ≤ limit` and that value is above zero, and 0 elsewhere (beyond the limit, NaN, or
/// underflowed), for `k` below the shorter length. The weights of a neighbourhood at its
/// squared distances, cut at the squared radius, in one pass (dispatched as
/// [`exp_neg_estrin_scaled`] is): an exponent beyond the limit is evaluated at the limit
/// and discarded, so that every lane runs the same branch-free operations.
pub fn exp_neg_estrin_scaled_within(d: &[f64], scale: f64, limit: f64, out: &mut [f64]) {
    with_avx2(|| scaled_loop::<true>(d, scale, limit, out));
}

/// The loop of [`exp_neg_estrin_scaled`] (`WITHIN` false, `limit` unused) and of
/// [`exp_neg_estrin_scaled_within`], inlined into each of their builds.
#[inline(always)]
fn scaled_loop<const WITHIN: bool>(d: &[f64], scale: f64, limit: f64, out: &mut [f64]) {
    for (o, &x) in out.iter_mut().zip(d) {
        *o = if WITHIN {
            let inside = if x < limit { x } else { limit };
            let v = exp_neg_estrin(inside * scale);
            // `&` rather than `&&`: both comparisons in every lane, no branch.
            if (x <= limit) & (v > 0.0) { v } else { 0.0 }
        } else {
            exp_neg_estrin(x * scale)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn relative(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    /// The worst relative error of `f` against libm (itself within an ulp) over a dense
    /// sweep of [0, 708] plus the small values where weights live (offsets of a few σ).
    fn worst_against_libm(f: fn(f64) -> f64) -> f64 {
        let mut worst: f64 = 0.0;
        let mut x = 0.0;
        while x <= EXP_NEG_CUTOFF {
            worst = worst.max(relative(f(x), (-x).exp()));
            x += 1.0e-3 * (1.0 + x).sqrt();
        }
        for i in 0..100_000 {
            let x = i as f64 * 1e-4;
            worst = worst.max(relative(f(x), (-x).exp()));
        }
        worst
    }

    /// The dispatched bulk call (AVX2 where the CPU has it) gives the one-value function's
    /// bits, on a sweep with NaN, infinity, the cut-off and odd lengths.
    #[test]
    fn bulk_call_gives_the_scalar_bits() {
        let mut d: Vec<f64> = (0..4001).map(|i| i as f64 * 0.37e-3).collect();
        d.extend([f64::NAN, f64::INFINITY, EXP_NEG_CUTOFF, 1e300, 0.0]);
        for len in [0, 1, 3, 4, 7, d.len()] {
            for scale in [1.0, 2.5, 1e-3] {
                let mut out = vec![0.0; len];
                exp_neg_estrin_scaled(&d[..len], scale, &mut out);
                for (o, &x) in out.iter().zip(&d) {
                    assert_eq!(
                        o.to_bits(),
                        exp_neg_estrin(x * scale).to_bits(),
                        "{x} · {scale}"
                    );
                }
            }
        }
    }

    /// The cut call gives the one-value function's bits within the limit and zero beyond
    /// it, for NaN, underflow and odd lengths too.
    #[test]
    fn cut_bulk_call_gives_the_scalar_bits_within_the_limit() {
        let mut d: Vec<f64> = (0..4001).map(|i| i as f64 * 0.37e-3).collect();
        d.extend([f64::NAN, f64::INFINITY, EXP_NEG_CUTOFF, 1e300, 0.0]);
        for len in [0, 1, 3, 4, 7, d.len()] {
            for (scale, limit) in [(1.0, 0.8), (2.5, 1e301), (1e-3, 0.0), (1.0, f64::INFINITY)] {
                let mut out = vec![f64::NAN; len];
                exp_neg_estrin_scaled_within(&d[..len], scale, limit, &mut out);
                for (o, &x) in out.iter().zip(&d) {
                    let v = exp_neg_estrin(x * scale);
                    let want = if x <= limit && v > 0.0 { v } else { 0.0 };
                    assert_eq!(o.to_bits(), want.to_bits(), "{x} · {scale} within {limit}");
                }
            }
        }
    }

    #[test]
    fn agrees_with_libm_over_the_range() {
        let worst = worst_against_libm(exp_neg);
        assert!(worst < 4e-16, "worst relative error {worst:e}");
        assert_eq!(exp_neg(0.0), 1.0);
    }

    #[test]
    fn estrin_agrees_with_libm_over_the_range() {
        let worst = worst_against_libm(exp_neg_estrin);
        assert!(worst < 4e-16, "worst relative error {worst:e}");
        assert_eq!(exp_neg_estrin(0.0), 1.0);
        assert!(exp_neg_estrin(EXP_NEG_CUTOFF) > 0.0);
        assert_eq!(exp_neg_estrin(EXP_NEG_CUTOFF + 1e-9), 0.0);
        assert_eq!(exp_neg_estrin(f64::INFINITY), 0.0);
        assert!(exp_neg_estrin(f64::NAN).is_nan());
    }

    #[test]
    fn edges_underflow_to_zero_and_keep_nan() {
        assert!(exp_neg(EXP_NEG_CUTOFF) > 0.0);
        assert_eq!(exp_neg(EXP_NEG_CUTOFF + 1e-9), 0.0);
        assert_eq!(exp_neg(1e300), 0.0);
        assert_eq!(exp_neg(f64::INFINITY), 0.0);
        assert!(exp_neg(f64::NAN).is_nan());
    }

    #[test]
    fn slices_of_either_precision() {
        let mut a = [0.0f64, 0.5, 2.0, 800.0];
        exp_neg_in_place(&mut a);
        assert_eq!(a[0], 1.0);
        assert!(relative(a[1], (-0.5f64).exp()) < 4e-16);
        assert!(relative(a[2], (-2.0f64).exp()) < 4e-16);
        assert_eq!(a[3], 0.0);
        let mut b = [0.25f32, 3.0];
        exp_neg_in_place(&mut b);
        assert_eq!(b[0], (-0.25f64).exp() as f32);
        assert_eq!(b[1], (-3.0f64).exp() as f32);
    }
}
