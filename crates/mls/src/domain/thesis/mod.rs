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

mod fast;
use fast::{Batch, FIRST_REACH, fast_at_q, moments_at_r};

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
    use super::fast::pass_at;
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
