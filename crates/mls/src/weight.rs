//! Weight functions θ of the MLS sums (Eqs. 2.1–2.3): the Gaussian (Eq. 2.4), the compact
//! cubic (Eq. 2.8) and the interpolating weight (Eq. 2.9), behind one trait that users can
//! implement outside the crate (see `examples/custom_weight.rs`).

use pss_core::Real;
use pss_core::batch_exp::{exp_neg_estrin, exp_neg_estrin_scaled, exp_neg_estrin_scaled_within};

use crate::MlsError;

/// Default neglect threshold τ of the Gaussian-tailed weights: beyond the neglect distance
/// d_n = h·√ln(1/τ) ≈ 2.63·h the weight is below τ = 10⁻³ of its peak and is taken as zero
/// (section 2.2.4).
pub const DEFAULT_NEGLECT_THRESHOLD: f64 = 1e-3;

/// A weight function θ of the distance between a data point and the origin q of the local
/// reference domain (Eqs. 2.1–2.3).
///
/// The operator evaluates weights as functions of the *squared* distance d², with the
/// derivative dθ/d(d²): that needs no square root, and stays finite at d = 0 for every smooth
/// weight (θ'(d) = 2d·dθ/d(d²)). The data point's index is passed so that a weight may depend
/// on the point, as the interpolating weight (Eq. 2.9) does through its per-point ε.
///
/// The trait is object safe: `Box<dyn Weight<S>>` works (at the cost of a virtual call per
/// neighbour); generic use is monomorphised.
pub trait Weight<S: Real>: Send + Sync {
    /// The scale h: the anticipated spacing of features kept (Eq. 2.4), which also sets the
    /// t bracket ±h/2 of the thesis solver (section 2.2.3).
    fn h(&self) -> S;

    /// The neglect distance d_n (or the support radius, for a compactly supported weight):
    /// data points farther than this from q get weight zero (section 2.2.4).
    fn radius(&self) -> S;

    /// θ and dθ/d(d²) at squared distance `d2` (with `0 ≤ d2 ≤ radius²`) for the data point
    /// `index`. The value must be finite and non-negative; the operator calls this only for
    /// indices below the point count that [`Weight::check`] accepted.
    fn eval(&self, d2: S, index: usize) -> (S, S);

    /// Checks that the weight can be evaluated for every index below `points` (a per-point
    /// weight has one parameter per point). The default accepts any count.
    fn check(&self, points: usize) -> Result<(), MlsError> {
        let _ = points;
        Ok(())
    }

    /// θ(d), the weight at distance `d` (not squared) from q.
    fn theta(&self, d: S, index: usize) -> S {
        self.eval(d * d, index).0
    }

    /// θ'(d) = dθ/dd, the derivative with respect to the distance.
    fn theta_prime(&self, d: S, index: usize) -> S {
        (d + d) * self.eval(d * d, index).1
    }

    /// The weight's evaluation of a whole neighbourhood at once, where it has one faster
    /// than [`Weight::eval`] a point at a time ([`WeightInBulk`]). `None`, the default: the
    /// operator calls `eval` for each neighbour. The trait's only speed hook; what the
    /// operator computes is the same bits either way.
    fn in_bulk(&self) -> Option<&dyn WeightInBulk<S>> {
        None
    }
}

/// A weight's evaluation of many points at once, for [`Weight::in_bulk`]: loops that
/// vectorise, each giving, to the bit, what [`Weight::eval`] gives a point at a time.
pub trait WeightInBulk<S: Real>: Send + Sync {
    /// `out[k] = eval(d2[k], indices[k])` for `k` below the shortest of the three lengths.
    fn eval_many(&self, d2: &[S], indices: &[usize], out: &mut [(S, S)]);

    /// θ alone, from squared distances given in `f64`, cut at `r2`: `out[k]` is
    /// `eval(S::of_f64(d2[k]), indices[k]).0` widened to `f64` where `d2[k] ≤ r2` and that
    /// value is above zero, and 0 elsewhere (beyond `r2`, NaN, or not above zero), for `k`
    /// below the shortest of the three lengths.
    fn weights_within(&self, d2: &[f64], indices: &[usize], r2: f64, out: &mut [f64]);
}

/// [`WeightInBulk::eval_many`] through the weight's bulk evaluation, or [`Weight::eval`] a
/// point at a time where it has none.
pub(crate) fn eval_many<S: Real, W: Weight<S> + ?Sized>(
    weight: &W,
    d2: &[S],
    indices: &[usize],
    out: &mut [(S, S)],
) {
    match weight.in_bulk() {
        Some(bulk) => bulk.eval_many(d2, indices, out),
        None => {
            for ((o, &d), &i) in out.iter_mut().zip(d2).zip(indices) {
                *o = weight.eval(d, i);
            }
        }
    }
}

/// [`WeightInBulk::weights_within`] through the weight's bulk evaluation, or
/// [`Weight::eval`] a point at a time where it has none.
pub(crate) fn weights_within<S: Real, W: Weight<S> + ?Sized>(
    weight: &W,
    d2: &[f64],
    indices: &[usize],
    r2: f64,
    out: &mut [f64],
) {
    match weight.in_bulk() {
        Some(bulk) => bulk.weights_within(d2, indices, r2, out),
        None => {
            for ((o, &d), &i) in out.iter_mut().zip(d2).zip(indices) {
                *o = if d <= r2 {
                    let v = weight.eval(S::of_f64(d), i).0.as_f64();
                    if v > 0.0 { v } else { 0.0 }
                } else {
                    0.0
                };
            }
        }
    }
}

impl<S: Real, W: Weight<S> + ?Sized> Weight<S> for &W {
    fn h(&self) -> S {
        (**self).h()
    }
    fn radius(&self) -> S {
        (**self).radius()
    }
    fn eval(&self, d2: S, index: usize) -> (S, S) {
        (**self).eval(d2, index)
    }
    fn in_bulk(&self) -> Option<&dyn WeightInBulk<S>> {
        (**self).in_bulk()
    }
    fn check(&self, points: usize) -> Result<(), MlsError> {
        (**self).check(points)
    }
}

impl<S: Real, W: Weight<S> + ?Sized> Weight<S> for Box<W> {
    fn h(&self) -> S {
        (**self).h()
    }
    fn radius(&self) -> S {
        (**self).radius()
    }
    fn eval(&self, d2: S, index: usize) -> (S, S) {
        (**self).eval(d2, index)
    }
    fn in_bulk(&self) -> Option<&dyn WeightInBulk<S>> {
        (**self).in_bulk()
    }
    fn check(&self, points: usize) -> Result<(), MlsError> {
        (**self).check(points)
    }
}

/// Checks that a length-like parameter is positive and finite.
fn positive(name: &'static str, value: f64) -> Result<(), MlsError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(MlsError::InvalidParameter {
            name,
            value: value.to_string(),
            reason: "must be positive and finite",
        })
    }
}

/// The neglect distance of a Gaussian tail e^{-d²/h²} at threshold τ: h·√ln(1/τ).
fn neglect_distance(h: f64, tau: f64) -> Result<f64, MlsError> {
    if !(tau > 0.0 && tau < 1.0) {
        return Err(MlsError::InvalidParameter {
            name: "neglect threshold",
            value: tau.to_string(),
            reason: "must lie in (0, 1)",
        });
    }
    Ok(h * (1.0 / tau).ln().sqrt())
}

/// The Gaussian weight θ(d) = e^{-d²/h²} of Levin, Eq. 2.4, neglected beyond
/// d_n = h·√ln(1/τ) (section 2.2.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gaussian<S: Real> {
    h: S,
    inv_h2: S,
    radius: S,
}

impl<S: Real> Gaussian<S> {
    /// The Gaussian of scale `h`, neglected below τ = [`DEFAULT_NEGLECT_THRESHOLD`].
    pub fn new(h: S) -> Result<Self, MlsError> {
        Self::with_threshold(h, DEFAULT_NEGLECT_THRESHOLD)
    }

    /// The Gaussian of scale `h`, neglected where θ < `tau` (0 < τ < 1).
    pub fn with_threshold(h: S, tau: f64) -> Result<Self, MlsError> {
        positive("h", h.as_f64())?;
        let radius = neglect_distance(h.as_f64(), tau)?;
        Ok(Gaussian {
            h,
            inv_h2: S::one() / (h * h),
            radius: S::of_f64(radius),
        })
    }

    /// The Gaussian whose neglect distance at τ = [`DEFAULT_NEGLECT_THRESHOLD`] is `radius`
    /// (h = radius / √ln(1/τ)); see [`crate::default_radius`].
    pub fn from_radius(radius: S) -> Result<Self, MlsError> {
        positive("radius", radius.as_f64())?;
        let h = radius.as_f64() / (1.0 / DEFAULT_NEGLECT_THRESHOLD).ln().sqrt();
        Self::new(S::of_f64(h))
    }
}

impl<S: Real> Weight<S> for Gaussian<S> {
    fn h(&self) -> S {
        self.h
    }
    fn radius(&self) -> S {
        self.radius
    }
    #[inline]
    fn eval(&self, d2: S, _index: usize) -> (S, S) {
        self.at(d2)
    }

    fn in_bulk(&self) -> Option<&dyn WeightInBulk<S>> {
        Some(self)
    }
}

impl<S: Real> WeightInBulk<S> for Gaussian<S> {
    /// The same bits as [`Weight::eval`], in loops that vectorise in `f64`: the exponential
    /// is then [`exp_neg_estrin`]'s branch-free polynomial, which runs two lanes at a time
    /// (SSE2), four on a CPU with AVX2 ([`exp_neg_estrin_scaled`]).
    fn eval_many(&self, d2: &[S], indices: &[usize], out: &mut [(S, S)]) {
        let n = d2.len().min(indices.len()).min(out.len());
        let pair = |t: S| (t, -t * self.inv_h2);
        if narrower::<S>() {
            for (o, &d) in out[..n].iter_mut().zip(&d2[..n]) {
                *o = pair((-(d * self.inv_h2)).exp());
            }
            return;
        }
        // θ in chunks through exp_neg_estrin_scaled (AVX2 where the CPU has it), then the
        // pairs.
        let (mut x, mut theta) = ([0.0f64; 64], [0.0f64; 64]);
        for (d, o) in d2[..n].chunks(x.len()).zip(out[..n].chunks_mut(x.len())) {
            let m = d.len();
            for (x, d) in x.iter_mut().zip(d) {
                *x = d.as_f64();
            }
            exp_neg_estrin_scaled(&x[..m], self.inv_h2.as_f64(), &mut theta[..m]);
            for (o, &t) in o.iter_mut().zip(&theta[..m]) {
                *o = pair(S::of_f64(t));
            }
        }
    }

    /// The same bits as [`Weight::eval`]'s θ within `r2`, cut there, in one
    /// pass of [`exp_neg_estrin_scaled_within`] (in `f64`): a loop that vectorises without the
    /// interleaving of (θ, dθ) pairs, four lanes wide on a CPU with AVX2.
    fn weights_within(&self, d2: &[f64], indices: &[usize], r2: f64, out: &mut [f64]) {
        let n = d2.len().min(indices.len()).min(out.len());
        exp_neg_scaled_within(&d2[..n], self.inv_h2, r2, &mut out[..n]);
    }
}

/// True where `S` is narrower than `f64` (a constant after monomorphisation): the Gaussian
/// then takes `S`'s own exponential (libm's `expf`), which costs fewer instructions than
/// [`exp_neg_estrin`] with its conversions.
fn narrower<S: Real>() -> bool {
    S::EPSILON.as_f64() > f64::EPSILON
}

/// The Gaussian's kernel over squared distances given in `f64`, cut at `limit`: `out[k]` is
/// e^{−S(d[k])·scale}, widened to `f64`, where `d[k] ≤ limit` and that value is above zero,
/// and 0 elsewhere (beyond the limit, NaN, underflowed). In `f64` by
/// [`exp_neg_estrin_scaled_within`], in a narrower `S` by its own exponential of each
/// negated product of the distance rounded to `S`.
fn exp_neg_scaled_within<S: Real>(d: &[f64], scale: S, limit: f64, out: &mut [f64]) {
    if !narrower::<S>() {
        exp_neg_estrin_scaled_within(d, scale.as_f64(), limit, out);
        return;
    }
    for (o, &x) in out.iter_mut().zip(d) {
        let inside = if x < limit { x } else { limit };
        let v = (-(S::of_f64(inside) * scale)).exp().as_f64();
        *o = if x <= limit && v > 0.0 { v } else { 0.0 };
    }
}

impl<S: Real> Gaussian<S> {
    /// θ = e^{−d²/h²} (Eq. 2.4) and dθ/d(d²) = −θ/h². In `f64` the exponential is
    /// [`exp_neg_estrin`] (within 4·10⁻¹⁶ relative of libm's, and of a short enough chain of
    /// operations to cost about as much as libm's one value at a time). In `f32` it stays
    /// libm's `expf`, which takes fewer instructions than the `f64` polynomial with its
    /// conversions.
    #[inline(always)]
    fn at(&self, d2: S) -> (S, S) {
        let x = d2 * self.inv_h2;
        let theta = if narrower::<S>() {
            (-x).exp()
        } else {
            S::of_f64(exp_neg_estrin(x.as_f64()))
        };
        (theta, -theta * self.inv_h2)
    }
}

/// The compactly supported cubic θ = 2x³ − 3x² + 1 with x = d/h clamped to [0, 1] (Eq. 2.8):
/// smooth (θ'(0) = θ'(h) = 0, θ(h) = 0) and exactly zero beyond its support h.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompactCubic<S: Real> {
    h: S,
    inv_h: S,
}

impl<S: Real> CompactCubic<S> {
    /// The cubic of support `h`.
    pub fn new(h: S) -> Result<Self, MlsError> {
        positive("h", h.as_f64())?;
        Ok(CompactCubic {
            h,
            inv_h: S::one() / h,
        })
    }
}

impl<S: Real> Weight<S> for CompactCubic<S> {
    fn h(&self) -> S {
        self.h
    }
    fn radius(&self) -> S {
        self.h
    }
    #[inline]
    fn eval(&self, d2: S, _index: usize) -> (S, S) {
        let x = d2.sqrt() * self.inv_h;
        if x >= S::one() {
            return (S::zero(), S::zero());
        }
        let two = S::of_f64(2.0);
        let three = S::of_f64(3.0);
        // θ'(d) = (6x² − 6x)/h, and dθ/d(d²) = θ'(d)/(2d) = 3(x − 1)/h².
        let theta = (two * x - three) * x * x + S::one();
        (theta, three * (x - S::one()) * self.inv_h * self.inv_h)
    }
}

/// The ε of the interpolating weight (Eq. 2.9): one constant, or one value per data point.
#[derive(Clone, Debug, PartialEq)]
pub enum Epsilon<S: Real> {
    /// The same ε for every point.
    Constant(S),
    /// ε_i for point i.
    PerPoint(Vec<S>),
}

/// The interpolating weight θ = e^{-d²/h²} / (1 − e^{-d²/h²} + ε) of Eq. 2.9. It peaks at
/// (1/ε) on a data point, so a small ε makes the surface pass (nearly) through the point and a
/// large one approximates it; ε may be set per point from the cloud's confidence
/// ([`Interpolating::from_confidence`]). Neglected beyond d_n = h·√ln(1/τ), where
/// θ < τ/(1 − τ).
#[derive(Clone, Debug, PartialEq)]
pub struct Interpolating<S: Real> {
    h: S,
    inv_h2: S,
    radius: S,
    epsilon: Epsilon<S>,
}

impl<S: Real> Interpolating<S> {
    /// The weight of scale `h` with ε for every point; ε must be positive and finite.
    /// Neglected at τ = [`DEFAULT_NEGLECT_THRESHOLD`].
    pub fn new(h: S, epsilon: Epsilon<S>) -> Result<Self, MlsError> {
        positive("h", h.as_f64())?;
        match &epsilon {
            Epsilon::Constant(e) => positive("epsilon", e.as_f64())?,
            Epsilon::PerPoint(v) => {
                for e in v {
                    positive("epsilon", e.as_f64())?;
                }
            }
        }
        let radius = neglect_distance(h.as_f64(), DEFAULT_NEGLECT_THRESHOLD)?;
        Ok(Interpolating {
            h,
            inv_h2: S::one() / (h * h),
            radius: S::of_f64(radius),
            epsilon,
        })
    }

    /// Per-point ε_i = `epsilon_scale` / c_i from confidences c_i > 0: points of high
    /// confidence are interpolated, points of low confidence approximated (Eq. 2.9).
    pub fn from_confidence(h: S, confidence: &[S], epsilon_scale: S) -> Result<Self, MlsError> {
        positive("epsilon scale", epsilon_scale.as_f64())?;
        let mut eps = Vec::with_capacity(confidence.len());
        for &c in confidence {
            positive("confidence", c.as_f64())?;
            eps.push(epsilon_scale / c);
        }
        Self::new(h, Epsilon::PerPoint(eps))
    }

    /// The ε of the weight.
    pub fn epsilon(&self) -> &Epsilon<S> {
        &self.epsilon
    }
}

impl<S: Real> Weight<S> for Interpolating<S> {
    fn h(&self) -> S {
        self.h
    }
    fn radius(&self) -> S {
        self.radius
    }
    #[inline]
    fn eval(&self, d2: S, index: usize) -> (S, S) {
        let eps = match &self.epsilon {
            Epsilon::Constant(e) => *e,
            Epsilon::PerPoint(v) => v[index],
        };
        let g = (-d2 * self.inv_h2).exp();
        let den = S::one() - g + eps;
        // dθ/dg = (1 + ε)/(1 − g + ε)², dg/d(d²) = −g/h².
        (g / den, -(S::one() + eps) / (den * den) * g * self.inv_h2)
    }

    fn check(&self, points: usize) -> Result<(), MlsError> {
        match &self.epsilon {
            Epsilon::PerPoint(v) if v.len() != points => Err(MlsError::InvalidParameter {
                name: "per-point epsilon",
                value: format!("{} values", v.len()),
                reason: "must have one value per data point",
            }),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central difference of θ in d² against the analytic derivative.
    fn check_derivative<W: Weight<f64>>(w: &W, index: usize) {
        let r = w.radius();
        for k in 1..20 {
            let d2 = (r * k as f64 / 20.0).powi(2);
            let step = 1e-6 * r * r;
            let num = (w.eval(d2 + step, index).0 - w.eval(d2 - step, index).0) / (2.0 * step);
            let (_, ana) = w.eval(d2, index);
            // Central differences are accurate to O(step²·θ''') ≈ 1e-12 relative here; 1e-6
            // leaves room for cancellation in the difference quotient.
            assert!(
                (num - ana).abs() <= 1e-6 * (ana.abs() + 1.0),
                "d2 {d2}: {num} vs {ana}"
            );
        }
    }

    /// The bulk evaluations give `eval`'s bits, for an overriding weight (the Gaussian, in
    /// both precisions) and one with the defaults (the cubic), through a reference too; the
    /// cut one zero beyond its limit and for NaN.
    #[test]
    fn bulk_evaluations_match_eval_bit_for_bit() {
        fn check<S: Real, W: Weight<S>>(w: &W) {
            let r = w.radius().as_f64();
            let mut d2: Vec<f64> = (0..37)
                .map(|k| S::of_f64((r * k as f64 / 36.0).powi(2)).as_f64())
                .collect();
            d2.extend([f64::NAN, 1.5 * r * r, f64::INFINITY]);
            let keys: Vec<S> = d2.iter().map(|&d| S::of_f64(d)).collect();
            let ids: Vec<usize> = (0..d2.len()).collect();
            let mut pairs = vec![(S::zero(), S::zero()); 37];
            eval_many(w, &keys[..37], &ids, &mut pairs);
            let cut = 0.8 * r * r;
            let mut within = vec![f64::NAN; d2.len()];
            weights_within(&w, &d2, &ids, cut, &mut within);
            for k in 0..d2.len() {
                if k < 37 {
                    assert_eq!(pairs[k], w.eval(keys[k], k));
                }
                let want = if d2[k] <= cut {
                    w.eval(keys[k], k).0.as_f64()
                } else {
                    0.0
                };
                assert_eq!(within[k].to_bits(), want.to_bits(), "d² {}", d2[k]);
            }
        }
        check(&Gaussian::new(0.7f64).unwrap());
        check(&Gaussian::new(0.7f32).unwrap());
        check(&CompactCubic::new(1.3f64).unwrap());
    }

    #[test]
    fn gaussian_matches_eq_2_4_and_its_neglect_distance() {
        let g = Gaussian::new(2.0f64).unwrap();
        assert_eq!(g.theta(0.0, 0), 1.0);
        assert!((g.theta(2.0, 0) - (-1.0f64).exp()).abs() < 1e-15);
        // At d_n the weight equals τ.
        assert!((g.theta(g.radius(), 0) - DEFAULT_NEGLECT_THRESHOLD).abs() < 1e-15);
        check_derivative(&g, 0);
        let from_r = Gaussian::from_radius(g.radius()).unwrap();
        assert!((from_r.h() - 2.0).abs() < 1e-12);
        assert!(Gaussian::new(0.0f64).is_err());
        assert!(Gaussian::with_threshold(1.0f64, 1.5).is_err());
    }

    #[test]
    fn cubic_matches_eq_2_8() {
        let c = CompactCubic::new(1.0f32).unwrap();
        assert_eq!(c.theta(0.0, 0), 1.0);
        assert_eq!(c.theta(0.5, 0), 0.5);
        assert_eq!(c.theta(1.0, 0), 0.0);
        assert_eq!(c.theta(3.0, 0), 0.0);
        // θ'(d) = (6x² − 6x)/h: −1.5 at x = 1/2, 0 at both ends.
        assert!((c.theta_prime(0.5, 0) + 1.5).abs() < 1e-6);
        assert_eq!(c.theta_prime(0.0, 0), 0.0);
        check_derivative(&CompactCubic::new(1.5f64).unwrap(), 0);
    }

    #[test]
    fn interpolating_matches_eq_2_9_per_point() {
        let w = Interpolating::from_confidence(1.0f64, &[1.0, 0.1], 1e-3).unwrap();
        // On the point itself θ = 1/ε: 1000 for confidence 1, 100 for confidence 0.1.
        assert!((w.theta(0.0, 0) - 1000.0).abs() < 1e-9);
        assert!((w.theta(0.0, 1) - 100.0).abs() < 1e-9);
        let g = (-0.25f64).exp();
        assert!((w.theta(0.5, 0) - g / (1.0 - g + 1e-3)).abs() < 1e-12);
        check_derivative(&w, 0);
        check_derivative(&w, 1);
        assert!(w.check(2).is_ok());
        assert!(w.check(3).is_err());
        assert!(Interpolating::from_confidence(1.0f64, &[0.0], 1e-3).is_err());
        assert!(Interpolating::new(1.0f64, Epsilon::Constant(-1.0)).is_err());
    }

    #[test]
    fn boxed_weights_are_weights() {
        let b: Box<dyn Weight<f64>> = Box::new(CompactCubic::new(2.0).unwrap());
        assert_eq!(b.radius(), 2.0);
        assert_eq!(b.theta(1.0, 0), 0.5);
    }
}
