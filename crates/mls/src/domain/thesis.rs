//! The thesis's reference domain: the non-linear minimisation of Eq. 2.2 (section 2.2.3).

use nalgebra::{Matrix3, Vector3};
use pss_core::Real;

use super::{
    MIN_PLANE_NEIGHBOURS, Moments, QueryNeighbourhood, ReferenceDomain, ReferencePlane, SpeedPaths,
    find_root, moments, orient, require_plane_neighbours, smallest_eigenvector_near,
};
use crate::error::MlsError;
use crate::frame::tangents;
#[cfg(doc)]
use crate::weight::WeightInBulk;
use crate::weight::{Weight, eval_many};

/// The thesis's bracket for t, ±h/2 (section 2.2.3), in units of h.
const BRACKET: f64 = 0.5;

/// The bracket searched where [`BRACKET`] holds no minimum, in units of h: a data point of
/// a surface thicker than h (overlapping, slightly misregistered range scans) can lie
/// farther than h/2 from the minimum of E.
const EXTENDED_BRACKET: f64 = 1.0;

/// Intervals of the scan of ∂E/∂t over the bracket [−h/2, h/2] (width h/8 each): minima
/// closer together than that may be merged into one.
const SCAN_INTERVALS: usize = 8;
/// Conjugate-gradient steps per plane minimisation (the problem is two-dimensional).
const MAX_CG_STEPS: usize = 8;
/// Largest tangential move of the normal chart in one normal step, ‖(a, b)‖ ≤ 0.5 (about
/// 27°); a longer move is finished by the next outer iteration.
const CHART_MAX: f64 = 0.5;
/// Most steps of one t-minimisation before it gives up and scans the bracket.
const MAX_T_STEPS: usize = 60;
/// First trial step of the first line search, in chart units (radians, near the origin);
/// later line searches start from the length of the previous step.
const INITIAL_STEP: f64 = 0.05;

/// The thesis's solver for the reference plane (section 2.2.3): minimises Eq. 2.2,
/// E(n, t) = Σ θ_i ⟨n, p_i − r − t n⟩² / Σ θ_i, with θ_i = θ(‖p_i − q‖) measured from
/// q = r + t n, so that the operator is a true projection (section 2.2.2).
///
/// 1. The initial normal is the hint where one is given, otherwise that of the weighted PCA
///    at r: the eigenvector of the smallest eigenvalue of the weighted covariance about the
///    weighted centroid, B − Σθ_i m̄ m̄ᵀ with B about r (Eqs. 2.5, 2.6) and m̄ the centroid's
///    offset from r; t = 0. The thesis leaves this estimate open ("might be given as part
///    of the input ... or could be computed"); B alone is its fallback, where the PCA
///    covariance is degenerate. B's own eigenvector is tangential where r lies farther from
///    the surface than about half the tangential reach of its weights (queries 0.6·h off
///    with PCL's weight, e^{−d²/R²} cut at R = h), and along a tangential normal E(t) has no
///    minimum, so that start finds none there.
/// 2. With n fixed, t is minimised by descending from the current t (0 at first) to the
///    nearest local minimum of E(t) in [−h/2, h/2]: a Newton step on ∂E/∂t (Eq. 2.7, here
///    for any weight and normalised by Σ θ_i) with ∂²E/∂t² ≈ 2 (exact for constant
///    weights), then secant steps kept inside the sign change from − to + once it is
///    bracketed (the scheme of Press et al. §10.3, using the derivative). Only where that
///    descent leaves the bracket is the whole bracket searched as the thesis describes:
///    ∂E/∂t scanned at 9 points, every sign change from − to + refined by a root finder
///    (Illinois regula falsi with bisection safeguards), and the local minimum with the
///    smallest |t| taken. Where ±h/2 holds no minimum, the same descent and scan (at the same
///    spacing h/8) are repeated in the extended bracket ±h ([`EXTENDED_BRACKET`]): the
///    thesis assumes r within h/2 of its projection, which fails for data points of a
///    surface thicker than h, as where overlapping range scans are slightly misregistered. No
///    minimum in ±h is [`MlsError::NoMinimum`]. Since the thesis finds a single minimum in
///    ±h/2 in practice (section 2.2.3), the descent and the scan agree there; where there
///    are several, the descent takes the one downhill of t.
/// 3. The normal is minimised with q fixed or on the plane, by [`ThesisSolver::normal_step`]:
///
///    - [`NormalStep::AtQ`] (the default) turns n about the current q: weights θ(‖p_i − q‖)
///      and lever arms p_i − q are then both fixed, and E is the Rayleigh quotient of the
///      weighted covariance about q, so its minimiser is Eq. 2.6 with r replaced by q: the
///      eigenvector of the smallest eigenvalue, found directly. The next t-step moves q
///      along the new normal. Its fixed points depend on q alone, so P(P(r)) = P(r) to the
///      solver tolerance: an exact projection, as section 2.2.2 requires (the tests
///      assert 10⁻¹¹·h).
///    - [`NormalStep::OnPlane`] is the thesis's literal scheme: q is moved on the current
///      plane H = (t, n) by Polak–Ribière conjugate gradients, and the new q gives the new
///      pair (t, n) = (±‖q − r‖, (q − r)/t). The plane is charted as
///      q = r + t·(n + a u + b v), (u, v) the tangents of n: this is the thesis's point
///      q + t·(a u + b v) on H, written in units of t, so that it stays well defined at
///      t = 0. It is not an exact projection: the stationarity it reaches depends on r
///      through the chart (q moves with the normal by t·δn), so the plane found from P(r)
///      differs slightly from the one found from r (as Amenta and Kil, "Defining point-set
///      surfaces", 2004, observed of this definition); the tests assert
///      ‖P(P(r)) − P(r)‖ ≤ 10⁻⁵·h where it converges. With a compact weight (the cubic
///      of Eq. 2.8) the conjugate gradients can also leave the reach where few points carry
///      weight (queries 0.2–0.3·h off the surface), which is reported as
///      [`MlsError::OutOfReach`](crate::MlsError::OutOfReach).
///
///    Either step turns n by at most atan(0.5) ≈ 27° per iteration.
/// 4. Steps 2–3 repeat until t, n (times h) and q each change by less than the tolerance ε,
///    or `max_iterations` is reached, or the state returns to within ε of that two to four
///    iterations back (a cycle across a jump of E, which a weight cut off where it is not
///    zero produces); the last two are reported, not errors: see
///    [`ReferencePlane::converged`].
///
/// For [`NormalStep::AtQ`], steps 2–4 are first tried by the fast path [`fast_at_q`], which
/// reaches the same fixed point with one pass over the neighbourhood per iteration (a few
/// passes on scanned data, where the alternation above takes several times as many),
/// starting from the foot of r on the PCA plane at r; the alternation runs only where that
/// path gives up (a step out of the bracket, a degenerate covariance, no convergence in 16
/// passes).
///
/// Every step sums over the neighbourhood as given, in its order, and allocates nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThesisSolver {
    /// How step 3 moves the normal. Default [`NormalStep::AtQ`], the exact projection.
    pub normal_step: NormalStep,
    /// Most outer iterations (steps 2–3). Default 50.
    pub max_iterations: usize,
    /// ε as a fraction of h. `None` (the default) takes 0.01·√ε_S of the scalar type:
    /// about 1.5·10⁻¹⁰ for `f64`, 3.5·10⁻⁶ for `f32`, whose weights carry only ~7 digits.
    pub tolerance: Option<f64>,
}

impl Default for ThesisSolver {
    fn default() -> Self {
        ThesisSolver {
            normal_step: NormalStep::AtQ,
            max_iterations: 50,
            tolerance: None,
        }
    }
}

/// How the thesis solver's step 3 minimises over the normal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalStep {
    /// n turns about the current q, which stays fixed (a direct eigenvector solve); the next
    /// t-step then moves q along the new normal. An exact projection; the default.
    AtQ,
    /// q moves on the current plane H = (t, n) and the normal follows it,
    /// n = (q − r)/‖q − r‖ (section 2.2.3, literally), by conjugate gradients. Not exactly
    /// idempotent (the tests ask 10⁻⁵·h where it converges).
    OnPlane,
}

impl ThesisSolver {
    /// The thesis's literal scheme, [`NormalStep::OnPlane`].
    pub fn literal() -> Self {
        ThesisSolver {
            normal_step: NormalStep::OnPlane,
            ..Self::default()
        }
    }
}

impl<S: Real> ReferenceDomain<S> for ThesisSolver {
    fn reach(&self) -> f64 {
        match self.normal_step {
            // q = r + t n with |t| ≤ h (the extended bracket): the normal step keeps q where
            // it is.
            NormalStep::AtQ => EXTENDED_BRACKET,
            // |t| ≤ h and the chart's ‖(a, b)‖ ≤ CHART_MAX.
            NormalStep::OnPlane => EXTENDED_BRACKET * (1.0 + CHART_MAX * CHART_MAX).sqrt(),
        }
    }

    /// A first gather narrower than the full reach: most queries stay within it.
    fn speed_paths(&self) -> SpeedPaths<'_> {
        let first_reach = match self.normal_step {
            // Where the fast path stays: |t| ≤ FIRST_REACH·h.
            NormalStep::AtQ => FIRST_REACH,
            // The thesis's bracket ±h/2 with the chart's reach.
            NormalStep::OnPlane => BRACKET * (1.0 + CHART_MAX * CHART_MAX).sqrt(),
        };
        SpeedPaths {
            first_reach: Some(first_reach),
            direct: None,
        }
    }

    fn max_displacement(&self) -> Option<f64> {
        // The bracket assumes r within h/2 of its projection; the polynomial may move P(r)
        // a little beyond q, as the literal chart may move q itself.
        Some(EXTENDED_BRACKET * (1.0 + CHART_MAX * CHART_MAX).sqrt())
    }

    fn find<W: Weight<S> + ?Sized>(
        &self,
        hood: &QueryNeighbourhood<'_>,
        weight: &W,
    ) -> Result<ReferencePlane, MlsError> {
        let h = hood.h;
        let rel = self
            .tolerance
            .unwrap_or_else(|| 0.01 * S::EPSILON.as_f64().sqrt());
        let tol = rel * h;
        let mut batch = Batch::new();
        let start = moments_at_r(hood, weight, &mut batch);
        start.require_plane(hood.at)?;
        // The weighted-PCA plane at r: the covariance about the weighted centroid m̄,
        // B_r − Σθ_i m̄ m̄ᵀ, whose normal is right even where r is so far off the surface
        // that the smallest spread of B_r about r (Eq. 2.5) is tangential (r farther from the
        // surface than about half the tangential reach of its weights); t where E(t) is
        // least with the weights frozen at r, the foot of r on that plane ⟨n, m̄⟩.
        let centroid = start.first / start.sum;
        let pca = match hood.hint {
            Some(n) => Some(n),
            None => smallest_eigenvector_near(
                &(start.second - centroid * centroid.transpose() * start.sum),
                None,
                hood.at,
            )
            .ok(),
        };
        // The normal of the alternation's start: the PCA normal where there is one (the
        // thesis leaves the initial estimate open, section 2.2.3; from B_r's tangential
        // eigenvector the descent along t finds no minimum), else that of B_r (Eq. 2.6).
        let n0 = || match pca {
            Some(n) => Ok(n),
            None => smallest_eigenvector_near(&start.second, None, hood.at),
        };
        if self.normal_step == NormalStep::AtQ {
            if let Some(n) = pca {
                let t0 = n.dot(&centroid);
                let t0 = if t0.abs() < BRACKET * h { t0 } else { 0.0 };
                if let Some(plane) =
                    fast_at_q(hood, weight, n, t0, tol, self.max_iterations, &mut batch)?
                {
                    return Ok(plane);
                }
            }
        }
        // The alternation searches whole brackets: each needs every neighbour q may reach
        // in it.
        let chart = match self.normal_step {
            NormalStep::AtQ => 1.0,
            NormalStep::OnPlane => (1.0 + CHART_MAX * CHART_MAX).sqrt(),
        };
        let covers = |bracket: f64| hood.check_covered(bracket * chart * h);
        covers(BRACKET)?;
        let mut n = n0()?;
        let mut t = 0.0;
        let mut iterations = 0;
        let mut converged = false;
        // The length of the last conjugate-gradient step, the next line search's first trial.
        let mut cg_step = INITIAL_STEP;
        // The states of the last four iterations, for the cycle test.
        let mut back: [Option<(Vector3<f64>, f64)>; 4] = [None; 4];
        while iterations < self.max_iterations {
            iterations += 1;
            let mut t1 = None;
            for b in [BRACKET, EXTENDED_BRACKET] {
                covers(b)?;
                t1 = track_t(hood, weight, &n, t, tol, b * h)
                    .or_else(|| minimise_t(hood, weight, &n, tol, b * h));
                if t1.is_some() {
                    break;
                }
            }
            let t1 = t1.ok_or(MlsError::NoMinimum {
                at: hood.at,
                half_bracket: EXTENDED_BRACKET * h,
            })?;
            let (n2, t2) = match self.normal_step {
                NormalStep::AtQ => turn_about_q(hood, weight, &n, t1),
                NormalStep::OnPlane => minimise_on_plane(hood, weight, &n, t1, rel, &mut cg_step),
            };
            let dq = (n2 * t2 - n * t).norm();
            let dn = (n2 - n).norm() * h;
            let dt = (t2 - t).abs();
            n = n2;
            t = t2;
            if dq < tol && dn < tol && dt < tol {
                converged = true;
                break;
            }
            if back[..3]
                .iter()
                .flatten()
                .any(|(n1, t1)| (n - n1).norm() * h < tol && (t - t1).abs() < tol)
            {
                // A cycle of two to four iterations across a jump of E (see `fast_at_q`): it
                // will not converge.
                break;
            }
            back = [back[1], back[2], back[3], Some((n, t))];
        }
        let offset = n * t;
        require_plane_neighbours(hood, weight, &offset)?;
        Ok(ReferencePlane {
            offset,
            normal: orient(n, hood.hint.as_ref()),
            iterations,
            converged,
        })
    }
}

/// Neighbours whose weights one [`WeightInBulk::eval_many`] call evaluates: one or two calls a
/// pass with ~50 neighbours within the radius. The batch size does not change the bits.
const BATCH: usize = 64;

/// Buffers for [`Batch::for_each`], on the stack and reused from pass to pass.
struct Batch<S: Real> {
    d2: [f64; BATCH],
    keys: [S; BATCH],
    values: [(S, S); BATCH],
}

impl<S: Real> Batch<S> {
    fn new() -> Self {
        Batch {
            d2: [0.0; BATCH],
            keys: [S::zero(); BATCH],
            values: [(S::zero(), S::zero()); BATCH],
        }
    }

    /// Calls `f(d_i, θ_i, θ'_i)` for every offset that can reach q = r + `c`
    /// ([`QueryNeighbourhood::reachable`]), in order, with d_i = p_i − q and the values of
    /// [`QueryNeighbourhood::weight_at`] (zero beyond the radius), bit for bit: the weights of
    /// [`BATCH`] neighbours at a time are evaluated by one [`WeightInBulk::eval_many`] call (a
    /// loop that vectorises for the Gaussian), those beyond the radius at the radius (to
    /// stay in the weight's domain) and then dropped.
    #[inline(always)]
    fn for_each<W: Weight<S> + ?Sized>(
        &mut self,
        hood: &QueryNeighbourhood<'_>,
        weight: &W,
        c: &Vector3<f64>,
        mut f: impl FnMut(&Vector3<f64>, f64, f64),
    ) {
        let reachable = hood.reachable(c);
        let r2 = hood.radius * hood.radius;
        let mut start = 0;
        while start < reachable {
            let end = reachable.min(start + BATCH);
            let offsets = &hood.offsets[start..end];
            let len = offsets.len();
            for ((o, d2), key) in offsets.iter().zip(&mut self.d2).zip(&mut self.keys) {
                let x = (o - c).norm_squared();
                *d2 = x;
                *key = S::of_f64(x.min(r2));
            }
            eval_many(
                weight,
                &self.keys[..len],
                &hood.indices[start..end],
                &mut self.values[..len],
            );
            for ((o, &d2), &(w, dw)) in offsets.iter().zip(&self.d2).zip(&self.values) {
                let (w, dw) = if d2 > r2 {
                    (0.0, 0.0)
                } else {
                    (w.as_f64(), dw.as_f64())
                };
                f(&(o - c), w, dw);
            }
            start = end;
        }
    }
}

/// The weighted moments of one pass over the neighbourhood at q = r + c, for [`fast_at_q`]:
/// with d_i = p_i − q, θ_i = θ(‖d_i‖²) and θ'_i = dθ/d(d²) there, Σ θ_i, Σ θ_i d_i,
/// B_q = Σ θ_i d_i d_iᵀ (Eq. 2.5 about q), Σ θ'_i d_i and the symmetric third moment
/// Σ θ'_i d_i ⊗ d_i ⊗ d_i, from which ∂E/∂t follows along any normal ([`Pass::slope`]).
struct Pass {
    /// Neighbours of non-zero weight.
    live: usize,
    sum: f64,
    first: Vector3<f64>,
    covariance: Matrix3<f64>,
    first_prime: Vector3<f64>,
    /// xxx, xxy, xxz, xyy, xyz, xzz, yyy, yyz, yzz, zzz.
    third_prime: [f64; 10],
}

impl Pass {
    /// ∂n/∂q: how the eigenvector `n` of the smallest eigenvalue λ₀ of B_q (Eq. 2.6 about q)
    /// turns as q moves. With d_i = p_i − q, moving q by δ changes θ_i by −2θ'_i⟨d_i, δ⟩ and
    /// d_i by −δ, so δB·n = −M δ with M = 2 Σ θ'_i ⟨d_i, n⟩ d_i d_iᵀ + ⟨n, Σ θ_i d_i⟩ I +
    /// (Σ θ_i d_i) nᵀ (the first term from the third moment), and first-order perturbation
    /// of the eigenvector gives δn = (B − λ₀ I)⁺ M δ, the pseudo-inverse on the tangent plane
    /// of n (tangents u, v). `None` where that 2 × 2 block is singular.
    fn normal_jacobian(&self, n: &Vector3<f64>) -> Option<Matrix3<f64>> {
        // T·n, T the symmetric third moment: (T·n)_jk = Σ_i n_i T_ijk, from its 10 distinct
        // entries xxx, xxy, xxz, xyy, xyz, xzz, yyy, yyz, yzz, zzz.
        let [xxx, xxy, xxz, xyy, xyz, xzz, yyy, yyz, yzz, zzz] = self.third_prime;
        let row = |a: f64, b: f64, c: f64| n.x * a + n.y * b + n.z * c;
        let (t00, t01, t02) = (row(xxx, xxy, xxz), row(xxy, xyy, xyz), row(xxz, xyz, xzz));
        let (t11, t12, t22) = (row(xyy, yyy, yyz), row(xyz, yyz, yzz), row(xzz, yzz, zzz));
        let tn = Matrix3::new(t00, t01, t02, t01, t11, t12, t02, t12, t22);
        let m = tn * 2.0 + Matrix3::identity() * n.dot(&self.first) + self.first * n.transpose();
        let b = &self.covariance;
        let l0 = n.dot(&(b * n));
        let (u, v) = tangents(n);
        let (buu, buv, bvv) = (u.dot(&(b * u)) - l0, u.dot(&(b * v)), v.dot(&(b * v)) - l0);
        let det = buu * bvv - buv * buv;
        if !(det.is_finite() && det > 0.0) {
            return None;
        }
        // (B − λ₀ I)⁺ = [u v] A⁻¹ [u v]ᵀ with A the 2 × 2 block.
        let (iuu, iuv, ivv) = (bvv / det, -buv / det, buu / det);
        let pinv = u * u.transpose() * iuu
            + (u * v.transpose() + v * u.transpose()) * iuv
            + v * v.transpose() * ivv;
        Some(pinv * m)
    }

    /// ∂E/∂t of Eq. 2.2 at q along the unit normal m (Eq. 2.7 for any weight, normalised by
    /// Σ θ_i). With h_i = ⟨m, d_i⟩, E = Σ θ_i h_i²/Σ θ_i, ∂θ_i/∂t = −2 θ'_i h_i and
    /// ∂h_i/∂t = −1, so
    /// ∂E/∂t = [(−2 Σ θ'_i h_i³ − 2 Σ θ_i h_i) Σ θ_i + 2 Σ θ_i h_i² Σ θ'_i h_i]/(Σ θ_i)².
    fn slope(&self, m: &Vector3<f64>) -> f64 {
        let t = &self.third_prime;
        let (x, y, z) = (m.x, m.y, m.z);
        let cubic = t[0] * x * x * x
            + 3.0 * (t[1] * x * x * y + t[2] * x * x * z + t[3] * x * y * y + t[5] * x * z * z)
            + 6.0 * t[4] * x * y * z
            + t[6] * y * y * y
            + 3.0 * (t[7] * y * y * z + t[8] * y * z * z)
            + t[9] * z * z * z;
        let sw = self.sum;
        let swh = m.dot(&self.first);
        let swhh = m.dot(&(self.covariance * m));
        let sdh = m.dot(&self.first_prime);
        ((-2.0 * cubic - 2.0 * swh) * sw + 2.0 * swhh * sdh) / (sw * sw)
    }
}

/// The [`Pass`] at q = r + `c`, over the offsets that can reach q
/// ([`QueryNeighbourhood::reachable`]).
fn pass_at<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    c: &Vector3<f64>,
    batch: &mut Batch<S>,
) -> Pass {
    let mut live = 0;
    let mut sum = 0.0;
    let mut first = Vector3::zeros();
    let mut first_prime = Vector3::zeros();
    let mut b = [0.0; 6];
    let mut t = [0.0; 10];
    // Branch-free: a neighbour beyond the radius adds zeros.
    batch.for_each(hood, weight, c, |d, w, dw| {
        live += usize::from(w > 0.0);
        let (xx, xy, xz, yy, yz, zz) = (
            d.x * d.x,
            d.x * d.y,
            d.x * d.z,
            d.y * d.y,
            d.y * d.z,
            d.z * d.z,
        );
        sum += w;
        first += d * w;
        b[0] += w * xx;
        b[1] += w * xy;
        b[2] += w * xz;
        b[3] += w * yy;
        b[4] += w * yz;
        b[5] += w * zz;
        let p = d * dw;
        first_prime += p;
        t[0] += p.x * xx;
        t[1] += p.x * xy;
        t[2] += p.x * xz;
        t[3] += p.x * yy;
        t[4] += p.x * yz;
        t[5] += p.x * zz;
        t[6] += p.y * yy;
        t[7] += p.y * yz;
        t[8] += p.y * zz;
        t[9] += p.z * zz;
    });
    Pass {
        live,
        sum,
        first,
        covariance: Matrix3::new(b[0], b[1], b[2], b[1], b[3], b[4], b[2], b[4], b[5]),
        first_prime,
        third_prime: t,
    }
}

/// The moments of [`moments`] about r itself (c = 0), for the start: Σ θ_i, Σ θ_i d_i and
/// B_r = Σ θ_i d_i d_iᵀ (Eq. 2.5) with d_i = p_i − r, the covariance summed in its six
/// distinct entries (as [`pass_at`] does) instead of by a rank-one update of all nine.
fn moments_at_r<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    batch: &mut Batch<S>,
) -> Moments {
    let (mut live, mut sum) = (0, 0.0);
    let mut first = Vector3::zeros();
    let mut b = [0.0; 6];
    // Branch-free: a neighbour beyond the radius adds zeros.
    batch.for_each(hood, weight, &Vector3::zeros(), |d, w, _| {
        let wd = d * w;
        live += usize::from(w > 0.0);
        sum += w;
        first += wd;
        b[0] += wd.x * d.x;
        b[1] += wd.x * d.y;
        b[2] += wd.x * d.z;
        b[3] += wd.y * d.y;
        b[4] += wd.y * d.z;
        b[5] += wd.z * d.z;
    });
    Moments {
        live,
        sum,
        first,
        second: Matrix3::new(b[0], b[1], b[2], b[1], b[3], b[4], b[2], b[4], b[5]),
    }
}

/// Smallest t-step, in units of h, from which [`fast_at_q`] takes a secant curvature: below
/// it the difference of two slopes is dominated by their rounding.
const SECANT_MIN: f64 = 1e-6;

/// The range [`fast_at_q`] keeps its curvature estimate of E(t) in: 2 is exact for constant
/// weights, and the weights' own variation changes it by O(max height²/h²).
const CURVATURE_RANGE: (f64, f64) = (0.05, 8.0);

/// How far q goes from r, in units of h, in most queries of the fast path (the first
/// gather, [`ReferenceDomain::first_reach`]): chosen so that nearly every query of a
/// scanned surface stays within it, while the first gather stays small; the others are
/// gathered again with the full reach, with the same result.
const FIRST_REACH: f64 = 0.25;

/// The largest contraction ρ of the Newton steps of [`fast_at_q`] (the ratio of one step
/// to the last) at which it estimates the error left by the geometric series, ρ/(1 − ρ)
/// times the last step: the iteration converges superlinearly there (ρ falls from pass to
/// pass), so the estimate is an upper bound.
const EARLY_RHO: f64 = 0.1;

/// Crossings of the cut-off after which [`fast_at_q`] takes its iteration to straddle a
/// jump of E: the count of neighbours with weight changed this often after steps longer than
/// [`SECANT_MIN`]·h, where a converging iteration takes shorter steps after a few passes.
const JUMP_CROSSINGS: usize = 4;

/// Most passes of [`fast_at_q`] before it hands over to the robust alternation: it
/// typically converges in 3 to 5, and in up to ~14 where the normal turns far at a large |t|
/// and the count of neighbours with weight changes on the way.
const FAST_PASSES: usize = 16;

/// The fast path of [`NormalStep::AtQ`]: the same fixed point as the alternation of
/// [`track_t`] and [`turn_about_q`] (n the eigenvector of the smallest eigenvalue of B_q,
/// ∂E/∂t = 0 along n at q, and q = r + t n), reached with one pass over the neighbourhood
/// per iteration instead of several. Each pass at q gives the moments of [`Pass`]; n turns
/// about q to the eigenvector of B_q (as [`turn_about_q`]); ∂E/∂t along the new n at q
/// follows from the same moments; and t takes a Newton step on it, with the curvature
/// ∂²E/∂t² from the secant through the last two passes (2 at first: exact for constant
/// weights, where ∂E/∂t = −2(h̄ − t)), kept in [`CURVATURE_RANGE`]. The next q is
/// r + t n, reached by a Newton step on the fixed point of that map (its Jacobian from the
/// turn of the normal with q, [`Pass::normal_jacobian`]), as n and q converge together only
/// linearly where |t| is large and the plain iteration is followed. The secant uses only
/// passes between which the count of neighbours with weight did not change (no jump of E
/// between them, see below). It stops at the first of:
///
/// - the Newton steps contract by ρ < [`EARLY_RHO`] between passes without such a jump:
///   the error left in the next q is then about ρ/(1 − ρ) times its step, and that of the
///   normal extrapolated to it along ∂n/∂q about its turn per unit move of q times that;
///   both below `tol`, it returns that q and that normal;
/// - t and q each moved less than `tol`, the Newton step with curvature 2 is below `tol`
///   too, and so is the error left in n times h: the normal is that of the pass's q, so
///   its error is about its turn per unit move of q (the turn since the last pass over the
///   move of q since then) times q's remaining distance, the last step of q; it returns
///   the q of the plain step and that normal.
///
/// Either plane is checked (by [`has_plane_neighbours`], not another pass) to have
/// [`MIN_PLANE_NEIGHBOURS`]. Starting at q = r + `t0`·`n`, the foot of r on the PCA plane
/// at r, it descends to the nearest local minimum of E(t) (each step is downhill, its
/// curvature being positive).
///
/// `Err(Uncovered)` where q would go farther from r than [`QueryNeighbourhood::covered`] (the
/// surface then gathers again). `None` hands over to the robust alternation, which searches
/// the whole bracket: where a step leaves ±h/2, B_q is degenerate, too few neighbours remain, or [`FAST_PASSES`] (at
/// most `max`) passes did not meet `tol`.
///
/// A weight cut off where it is not zero (PCL's e^{−d²/R²} within R, say) makes E jump where
/// a neighbour crosses the cut-off. Where the minimum falls on such a jump there is no
/// stationary point: the iteration alternates between planes on either side. When a pass
/// returns to within `tol` of the state two or three passes back, when the count of
/// neighbours with weight has changed [`JUMP_CROSSINGS`] times after long steps, or when
/// the passes run out while that count changed in the last three, the plane is returned
/// with `converged: false` (as the robust alternation returns it after `max_iterations`).
fn fast_at_q<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    mut n: Vector3<f64>,
    t0: f64,
    tol: f64,
    max: usize,
    batch: &mut Batch<S>,
) -> Result<Option<ReferencePlane>, MlsError> {
    let (h, half) = (hood.h, BRACKET * hood.h);
    let mut c = n * t0;
    let mut curvature = 2.0;
    let mut last: Option<(f64, f64)> = None;
    // The states of the last three passes, for the cycle test (against those three and two
    // passes back).
    let mut back: [Option<(Vector3<f64>, Vector3<f64>)>; 3] = [None, None, None];
    // The count of neighbours with weight at the last pass, and the last pass it changed.
    let mut last_live = usize::MAX;
    let mut jumped = 0;
    // Passes at which that count changed after a step longer than SECANT_MIN·h, and the
    // last pass's q.
    let mut crossings = 0;
    let mut c_prev = c;
    let limit = max.min(FAST_PASSES);
    for passes in 1..=limit {
        hood.check_covered(c.norm())?;
        let pass = pass_at(hood, weight, &c, batch);
        if pass.live < MIN_PLANE_NEIGHBOURS || pass.sum.is_nan() || pass.sum <= 0.0 {
            return Ok(None);
        }
        let plane = ReferencePlane {
            offset: c,
            normal: orient(n, hood.hint.as_ref()),
            iterations: passes,
            converged: false,
        };
        // How far q moved since the last pass (infinite at the first).
        let moved = if passes > 1 {
            (c - c_prev).norm()
        } else {
            f64::INFINITY
        };
        if last_live != pass.live {
            jumped = passes;
            if passes > 1 && moved > SECANT_MIN * h {
                crossings += 1;
            }
        }
        last_live = pass.live;
        c_prev = c;
        if crossings >= JUMP_CROSSINGS {
            // Back and forth across the cut-off: no stationary point (see above).
            return Ok(Some(plane));
        }
        // The same neighbours have weight as at the last pass: E is smooth between the two
        // (no jump at a cut-off), so their slopes may be combined and their steps compared.
        let smooth = jumped < passes;
        if passes == limit {
            // Out of passes: where the set of neighbours with weight changed in the last
            // three, the iteration straddles a jump of E (see above) and has no stationary
            // point to find; otherwise the robust alternation takes over.
            return Ok((jumped + 3 > passes).then_some(plane));
        }
        let Some(n1) = turned_normal(&pass.covariance, &n, hood) else {
            return Ok(None);
        };
        let slope = pass.slope(&n1);
        // The plane through q with normal n1 is at t from r.
        let t = c.dot(&n1);
        if let Some((tp, sp)) = last
            && smooth
            && (t - tp).abs() > SECANT_MIN * h
        {
            let secant = (slope - sp) / (t - tp);
            if secant.is_finite() {
                curvature = secant.clamp(CURVATURE_RANGE.0, CURVATURE_RANGE.1);
            }
        }
        last = Some((t, slope));
        let t1 = t - slope / curvature;
        if t1.is_nan() || t1.abs() >= half {
            return Ok(None);
        }
        let c1 = n1 * t1;
        let dq = (c1 - c).norm();
        let dn = (n1 - n).norm() * h;
        let dt = (t1 - c.dot(&n)).abs();
        // A Newton step on the fixed point c = G(c) of the map G: c ↦ c1 = t1·n1, whose
        // plain iteration converges only linearly where n and q are coupled (a large |t|):
        // with t held at its Newton value, ∂G/∂c ≈ t1·∂n/∂q ([`Pass::normal_jacobian`]; the
        // turn of n moves the t-step's q sideways, ∂t1/∂c is second order there), so the
        // next q is c + (I − t1·∂n/∂q)⁻¹ (c1 − c). Where that is singular or leaves the
        // bracket, the plain step c1.
        let newton = pass.normal_jacobian(&n1).and_then(|jn| {
            let step = (Matrix3::identity() - jn * t1).try_inverse()? * (c1 - c);
            let next = c + step;
            (next.iter().all(|x| x.is_finite()) && next.norm() < half).then_some((next, jn))
        });
        // The error of n1 = n(q): the normal follows q, so it is about the turn per unit move
        // of q (dn over the move since the last pass) times q's remaining distance to the
        // fixed point, about dq. No larger than dn where q moved farther than it still has
        // to go, as it does when converging.
        let turn = if moved > 0.0 {
            dn / moved
        } else {
            f64::INFINITY
        };
        let dn_left = dn.min(turn * dq);
        // Converged, at the plane to return: where the Newton steps contract by ρ < EARLY_RHO
        // between passes without a jump of E, the error left in the next q is about
        // ρ/(1 − ρ) times its step, and that of the normal extrapolated to it along
        // ∂n/∂q is the turn per unit move times that; both below `tol`. Otherwise where t, q
        // and n each moved less than `tol`.
        let early = newton.and_then(|(next, jn)| {
            let rho = (next - c).norm() / moved;
            let left = (next - c).norm() * rho / (1.0 - rho);
            let normal = (n1 + jn * (next - c)).normalize();
            (smooth && rho < EARLY_RHO && left < tol && turn * left < tol).then_some((next, normal))
        });
        let strict = dq < tol && dn_left < tol && dt < tol && 0.5 * slope.abs() < tol;
        let done = if let Some(plane) = early {
            Some((plane, true))
        } else if strict {
            Some(((c1, n1), true))
        } else {
            // Back where it was two or three passes ago: a jump of E (see above), not a
            // minimum.
            back[..2]
                .iter()
                .flatten()
                .any(|(n2, c2)| (n1 - n2).norm() * h < tol && (c1 - c2).norm() < tol)
                .then_some(((c1, n1), false))
        };
        if let Some(((offset, normal), converged)) = done {
            // The plane at the last step's q, checked for neighbours with weight there
            // without another pass of moments.
            hood.check_covered(offset.norm())?;
            return Ok(
                has_plane_neighbours(hood, weight, &offset).then_some(ReferencePlane {
                    offset,
                    normal: orient(normal, hood.hint.as_ref()),
                    iterations: passes + 1,
                    converged,
                }),
            );
        }
        back = [back[1], back[2], Some((n1, c1))];
        let next = newton.map_or(c1, |(next, _)| next);
        (n, c) = (n1, next);
    }
    Ok(None)
}

/// Whether at least [`MIN_PLANE_NEIGHBOURS`] neighbours have weight at q = r + `c`: the
/// check [`fast_at_q`] makes of its last q, which stops at the first
/// [`MIN_PLANE_NEIGHBOURS`] positive weights (with the offsets sorted by distance from r and
/// q near r, after about as many weight evaluations) instead of summing a whole pass of
/// moments. A NaN weight met before that fails the check, as a NaN Σ θ_i fails a pass.
fn has_plane_neighbours<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    c: &Vector3<f64>,
) -> bool {
    let mut live = 0;
    for (k, o) in hood.offsets[..hood.reachable(c)].iter().enumerate() {
        let (_, w, _) = hood.weight_at(weight, k, &(o - c));
        if w.is_nan() {
            return false;
        }
        live += usize::from(w > 0.0);
        if live >= MIN_PLANE_NEIGHBOURS {
            return true;
        }
    }
    false
}

/// E(t) and ∂E/∂t of Eq. 2.2 (normalised by Σ θ_i) for a fixed normal; `None` when no
/// neighbour has weight at q = r + t n.
fn energy_t<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    n: &Vector3<f64>,
    t: f64,
) -> Option<(f64, f64)> {
    let (mut sw, mut sn, mut dsw, mut dsn) = (0.0, 0.0, 0.0, 0.0);
    // Branch-free: a neighbour beyond the radius adds zeros.
    Batch::<S>::new().for_each(hood, weight, &(n * t), |d, w, dw| {
        let hk = n.dot(d);
        // ∂‖d‖²/∂t = −2⟨d, n⟩ and ∂h/∂t = −1.
        let dw_dt = -2.0 * dw * hk;
        sw += w;
        sn += w * hk * hk;
        dsw += dw_dt;
        dsn += dw_dt * hk * hk - 2.0 * w * hk;
    });
    (sw > 0.0).then(|| (sn / sw, (dsn * sw - sn * dsw) / (sw * sw)))
}

/// The local minimum of E(t) in [−h/2, h/2] with the smallest |t|, to within `tol`.
fn minimise_t<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    n: &Vector3<f64>,
    tol: f64,
    half: f64,
) -> Option<f64> {
    let slope = |t: f64| energy_t(hood, weight, n, t).map(|e| e.1);
    let step = hood.h / SCAN_INTERVALS as f64;
    let intervals = (2.0 * half / step).round() as usize;
    let mut best: Option<f64> = None;
    let mut prev: Option<(f64, f64)> = None;
    for j in 0..=intervals {
        let t = -half + step * j as f64;
        let Some(s) = slope(t) else {
            prev = None;
            continue;
        };
        if let Some((tp, sp)) = prev
            && sp < 0.0
            && s >= 0.0
        {
            let root = if s == 0.0 {
                t
            } else {
                // A gap without neighbours inside the bracket reads as a root; the caller
                // checks that the final q has neighbours.
                find_root(|x| slope(x).unwrap_or(0.0), (tp, sp), (t, s), tol)
            };
            if best.is_none_or(|b| root.abs() < b.abs()) {
                best = Some(root);
            }
        }
        prev = Some((t, s));
    }
    best
}

/// The local minimum of E(t) reached downhill from `t0`, to within `tol`: a Newton step
/// with ∂²E/∂t² ≈ 2 (exact for constant weights, where ∂E/∂t = −2(h̄ − t), h̄ the weighted
/// mean height), then secant steps on ∂E/∂t (Eq. 2.7), kept inside the bracket of the sign
/// change from − to + once one is known (bisecting where a secant step leaves it) and
/// doubling downhill before that. Stops when a step is shorter than `tol`. `None` when the
/// search leaves [−h/2, h/2] or meets a point without neighbours, for the caller to scan
/// the whole bracket instead.
fn track_t<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    n: &Vector3<f64>,
    t0: f64,
    tol: f64,
    half: f64,
) -> Option<f64> {
    if t0.is_nan() || t0.abs() > half {
        // Started outside this bracket (found in the extended one): scan instead.
        return None;
    }
    let slope = |t: f64| energy_t(hood, weight, n, t).map(|e| e.1);
    // The sign change of a minimum lies in (lo, hi): ∂E/∂t < 0 at lo, > 0 at hi.
    let (mut lo, mut hi) = (-half, half);
    let (mut lo_seen, mut hi_seen) = (false, false);
    let (mut a, mut sa) = (t0, slope(t0)?);
    let mut x = t0 - 0.5 * sa;
    for _ in 0..MAX_T_STEPS {
        if sa == 0.0 {
            return Some(a);
        }
        if sa < 0.0 && a >= lo {
            (lo, lo_seen) = (a, true);
        } else if sa > 0.0 && a <= hi {
            (hi, hi_seen) = (a, true);
        }
        let bracketed = lo_seen && hi_seen && lo < hi;
        if !(x > lo && x < hi) {
            x = if bracketed {
                0.5 * (lo + hi)
            } else if sa < 0.0 {
                // Downhill is up in t; the bracket's end is a last resort.
                x.clamp(a, half)
            } else {
                x.clamp(-half, a)
            };
            if x == a {
                // Pinned at the bracket's end, or a step back uphill: scan instead.
                return None;
            }
        }
        if (x - a).abs() < tol {
            return Some(x);
        }
        let sx = slope(x)?;
        let curvature = (sx - sa) / (x - a);
        let next = if curvature > 0.0 {
            x - sx / curvature
        } else {
            // Not convex here: double the step downhill.
            x + 2.0 * (x - a).abs() * if sx < 0.0 { 1.0 } else { -1.0 }
        };
        (a, sa) = (x, sx);
        x = next;
        if (x - a).abs() < tol && (!bracketed || (x > lo && x < hi)) {
            return Some(x);
        }
        if a.abs() >= half && ((a > 0.0 && sa < 0.0) || (a < 0.0 && sa > 0.0)) {
            // At the bracket's end and still downhill outwards: no minimum inside.
            return None;
        }
    }
    None
}

/// The normal step of [`NormalStep::AtQ`]: with q = r + t0·n0 fixed, E(n) is the Rayleigh
/// quotient nᵀ B_q n / Σ θ_i of the weighted covariance B_q = Σ θ_i (p_i − q)(p_i − q)ᵀ,
/// θ_i = θ(‖p_i − q‖) (Eq. 2.5 about q), minimised by its eigenvector of the smallest
/// eigenvalue (Eq. 2.6), turned towards n0 and by at most atan([`CHART_MAX`]) from it.
/// Returns the new (n, t), t = ⟨q − r, n⟩ the signed distance from r to the new plane. A
/// degenerate B_q (no single smallest eigenvalue) leaves n as it is.
fn turn_about_q<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    n0: &Vector3<f64>,
    t0: f64,
) -> (Vector3<f64>, f64) {
    let b = moments(hood, weight, &(n0 * t0)).second;
    match turned_normal(&b, n0, hood) {
        Some(n) => (n, t0 * n0.dot(&n)),
        None => (*n0, t0),
    }
}

/// The eigenvector of the smallest eigenvalue of `b` (Eq. 2.6), turned towards `n0` and by
/// at most atan([`CHART_MAX`]) from it; `None` where `b` is degenerate.
fn turned_normal(
    b: &Matrix3<f64>,
    n0: &Vector3<f64>,
    hood: &QueryNeighbourhood<'_>,
) -> Option<Vector3<f64>> {
    let mut n = smallest_eigenvector_near(b, Some(n0), hood.at).ok()?;
    let cos = n.dot(n0);
    if cos < 0.0 {
        n = -n;
    }
    // tan of the angle to n0 beyond CHART_MAX: take the chart point at CHART_MAX instead.
    let tangential = n - n0 * cos.abs();
    let tan = tangential.norm() / cos.abs();
    if tan.is_nan() || tan > CHART_MAX {
        let dir = tangential.normalize();
        n = if dir.iter().all(|c| c.is_finite()) {
            (n0 + dir * CHART_MAX).normalize()
        } else {
            *n0
        };
    }
    Some(n)
}

/// E and its gradient over the chart (a, b) of the plane H = (t0, n0) through r + t0·n0:
/// the normal is n = m/‖m‖ and q = r + t0·m, with m = n0 + a u + b v.
fn energy_plane<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    chart: &Chart,
    x: [f64; 2],
) -> (f64, [f64; 2]) {
    let m = chart.n0 + chart.u * x[0] + chart.v * x[1];
    let s = m.norm();
    let n = m / s;
    let c = m * chart.t0;
    // ⟨n, u⟩ and ⟨n, v⟩: u, v are orthonormal and orthogonal to n0.
    let (nu, nv) = (x[0] / s, x[1] / s);
    let (mut sw, mut sn) = (0.0, 0.0);
    let (mut dsw, mut dsn) = ([0.0; 2], [0.0; 2]);
    // Branch-free: a neighbour beyond the radius adds zeros.
    Batch::<S>::new().for_each(hood, weight, &c, |d, w, dw| {
        let hk = n.dot(d);
        let du = chart.u.dot(d);
        let dv = chart.v.dot(d);
        // ∂h/∂a = ⟨∂n/∂a, d⟩ + ⟨n, ∂d/∂a⟩ with ∂n/∂a = (u − n⟨n, u⟩)/s, ∂d/∂a = −t0 u;
        // ∂‖d‖²/∂a = −2 t0 ⟨d, u⟩. The same for b with v.
        let ha = (du - nu * hk) / s - chart.t0 * nu;
        let hb = (dv - nv * hk) / s - chart.t0 * nv;
        let wa = -2.0 * chart.t0 * dw * du;
        let wb = -2.0 * chart.t0 * dw * dv;
        sw += w;
        sn += w * hk * hk;
        dsw[0] += wa;
        dsw[1] += wb;
        dsn[0] += wa * hk * hk + 2.0 * w * hk * ha;
        dsn[1] += wb * hk * hk + 2.0 * w * hk * hb;
    });
    if sw <= 0.0 {
        return (0.0, [0.0; 2]);
    }
    let g = |i: usize| (dsn[i] * sw - sn * dsw[i]) / (sw * sw);
    (sn / sw, [g(0), g(1)])
}

/// The chart of the current plane H = (t0, n0).
struct Chart {
    n0: Vector3<f64>,
    u: Vector3<f64>,
    v: Vector3<f64>,
    t0: f64,
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// The normal step of [`NormalStep::OnPlane`]: minimises E over q on the plane
/// H = (t0, n0) by Polak–Ribière conjugate gradients in the chart (a, b), to steps shorter
/// than `tol` (radians). Each line search starts from the length of the previous step,
/// `step` (kept across calls), doubling until the directional derivative turns positive,
/// and the root finder refines it. Returns the new (n, t), t = ‖q − r‖ signed along n.
fn minimise_on_plane<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    n0: &Vector3<f64>,
    t0: f64,
    tol: f64,
    step: &mut f64,
) -> (Vector3<f64>, f64) {
    let (u, v) = tangents(n0);
    let chart = Chart { n0: *n0, u, v, t0 };
    let grad = |x: [f64; 2]| energy_plane(hood, weight, &chart, x).1;
    let mut x = [0.0; 2];
    let mut g = grad(x);
    let mut d = [-g[0], -g[1]];
    for _ in 0..MAX_CG_STEPS {
        let mut slope0 = dot(g, d);
        if slope0.is_nan() || slope0 >= 0.0 {
            // Not a descent direction: restart along the steepest descent.
            d = [-g[0], -g[1]];
            slope0 = -dot(g, g);
            if slope0.is_nan() || slope0 >= 0.0 {
                break;
            }
        }
        let len = dot(d, d).sqrt();
        // The largest α with ‖x + α d‖ ≤ CHART_MAX.
        let (xd, xx) = (dot(x, d), dot(x, x));
        let alpha_max = ((xd * xd + len * len * (CHART_MAX * CHART_MAX - xx))
            .max(0.0)
            .sqrt()
            - xd)
            / (len * len);
        if alpha_max.is_nan() || alpha_max <= 0.0 {
            break;
        }
        let phi = |alpha: f64| dot(grad([x[0] + alpha * d[0], x[1] + alpha * d[1]]), d);
        let mut hi = (step.max(tol) / len).min(alpha_max);
        let mut slope_hi = phi(hi);
        while slope_hi < 0.0 && hi < alpha_max {
            hi = (2.0 * hi).min(alpha_max);
            slope_hi = phi(hi);
        }
        let alpha = if slope_hi < 0.0 {
            hi
        } else {
            find_root(phi, (0.0, slope0), (hi, slope_hi), tol / len)
        };
        x = [x[0] + alpha * d[0], x[1] + alpha * d[1]];
        *step = (alpha * len).max(INITIAL_STEP * 1e-3);
        let g_new = grad(x);
        let beta = (dot(g_new, [g_new[0] - g[0], g_new[1] - g[1]]) / dot(g, g)).max(0.0);
        d = [-g_new[0] + beta * d[0], -g_new[1] + beta * d[1]];
        g = g_new;
        if alpha * len < tol || alpha >= alpha_max {
            break;
        }
    }
    let m = chart.n0 + chart.u * x[0] + chart.v * x[1];
    let s = m.norm();
    (m / s, t0 * s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::QueryPoint;
    use crate::weight::{CompactCubic, Gaussian};

    fn hood_data() -> (Vec<Vector3<f64>>, Vec<usize>) {
        // A bumpy patch around r = 0, with r 0.1 above it.
        let mut o = Vec::new();
        for i in -8..=8 {
            for j in -8..=8 {
                let (x, y) = (i as f64 * 0.2 + 0.01 * j as f64, j as f64 * 0.2);
                o.push(Vector3::new(
                    x,
                    y,
                    0.2 * x * x - 0.1 * x * y + 0.05 * y - 0.1,
                ));
            }
        }
        let idx = (0..o.len()).collect();
        (o, idx)
    }

    /// The neighbourhood of [`hood_data`]'s offsets about the origin, under `w` (h = 0.6).
    fn hood_of<'a>(
        o: &'a [Vector3<f64>],
        idx: &'a [usize],
        w: &Gaussian<f64>,
    ) -> QueryNeighbourhood<'a> {
        QueryNeighbourhood {
            at: QueryPoint::new([0.0; 3]),
            offsets: o,
            indices: idx,
            hint: None,
            h: 0.6,
            radius: w.radius(),
            covered: f64::INFINITY,
        }
    }

    #[test]
    fn analytic_gradients_match_finite_differences() {
        let (o, idx) = hood_data();
        let w = Gaussian::new(0.6f64).unwrap();
        let hood = hood_of(&o, &idx, &w);
        let n = Vector3::new(0.1, -0.2, 1.0).normalize();
        for t in [-0.2, 0.0, 0.13] {
            let e = |t| energy_t(&hood, &w, &n, t).unwrap();
            let step = 1e-6;
            let num = (e(t + step).0 - e(t - step).0) / (2.0 * step);
            // Central differences: O(step²) ≈ 1e-12 truncation plus ~1e-10 cancellation.
            assert!((num - e(t).1).abs() < 1e-7, "t {t}: {num} vs {}", e(t).1);
            let (u, v) = tangents(&n);
            let chart = Chart { n0: n, u, v, t0: t };
            let x = [0.05, -0.03];
            let (_, g) = energy_plane(&hood, &w, &chart, x);
            for i in 0..2 {
                let mut xp = x;
                let mut xm = x;
                xp[i] += step;
                xm[i] -= step;
                let num = (energy_plane(&hood, &w, &chart, xp).0
                    - energy_plane(&hood, &w, &chart, xm).0)
                    / (2.0 * step);
                assert!(
                    (num - g[i]).abs() < 1e-7,
                    "t {t} axis {i}: {num} vs {}",
                    g[i]
                );
            }
        }
    }

    #[test]
    fn normal_jacobian_matches_finite_differences() {
        let (o, idx) = hood_data();
        let w = Gaussian::new(0.6f64).unwrap();
        let hood = hood_of(&o, &idx, &w);
        let normal_at = |c: &Vector3<f64>| {
            let b = pass_at(&hood, &w, c, &mut Batch::new()).covariance;
            let n = smallest_eigenvector_near(&b, Some(&Vector3::z()), hood.at).unwrap();
            if n.z < 0.0 { -n } else { n }
        };
        for c in [
            Vector3::new(0.0, 0.0, -0.05),
            Vector3::new(0.1, -0.05, 0.02),
        ] {
            let n = normal_at(&c);
            let jn = pass_at(&hood, &w, &c, &mut Batch::new())
                .normal_jacobian(&n)
                .unwrap();
            let step = 1e-6;
            for axis in 0..3 {
                let mut e = Vector3::zeros();
                e[axis] = step;
                let num = (normal_at(&(c + e)) - normal_at(&(c - e))) / (2.0 * step);
                // Central differences: O(step²) ≈ 1e-12 truncation plus ~1e-10 cancellation.
                let err = (num - jn.column(axis)).norm();
                assert!(
                    err < 1e-7,
                    "c {c:?} axis {axis}: {num:?} vs {:?}",
                    jn.column(axis)
                );
            }
        }
    }

    #[test]
    fn finds_a_tilted_plane_from_above_it() {
        // Points on the plane z = 0.1x − 0.2y − 0.05; r = 0 is above it.
        let mut o = Vec::new();
        for i in -10..=10 {
            for j in -10..=10 {
                let (x, y) = (i as f64 * 0.1, j as f64 * 0.1);
                o.push(Vector3::new(x, y, 0.1 * x - 0.2 * y - 0.05));
            }
        }
        let idx: Vec<usize> = (0..o.len()).collect();
        let w = CompactCubic::new(0.8f64).unwrap();
        let hood = QueryNeighbourhood {
            at: QueryPoint::new([0.0; 3]),
            offsets: &o,
            indices: &idx,
            hint: None,
            h: 0.8,
            radius: 0.8,
            covered: f64::INFINITY,
        };
        let plane =
            <ThesisSolver as ReferenceDomain<f64>>::find(&ThesisSolver::default(), &hood, &w)
                .unwrap();
        let exact = Vector3::new(-0.1, 0.2, 1.0).normalize();
        assert!(plane.converged, "{plane:?}");
        // The plane is a zero of E, found to the tolerance 1.5e-10·h.
        assert!((plane.normal - exact).norm() < 1e-8, "{plane:?}");
        let q = plane.offset;
        assert!(
            (q.z - (0.1 * q.x - 0.2 * q.y - 0.05)).abs() < 1e-9,
            "{plane:?}"
        );
        // q − r is along the normal: q is the foot of r on the plane.
        assert!(q.cross(&exact).norm() < 1e-9);
    }
}
