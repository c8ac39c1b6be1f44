//! The fast path of [`NormalStep::AtQ`]: one pass over the neighbourhood per iteration
//! ([`fast_at_q`]), its moments ([`Pass`]) and the bulk weight evaluation they share
//! ([`Batch`]).

use super::*;

/// Neighbours whose weights one [`WeightInBulk::eval_many`] call evaluates: one or two calls a
/// pass with ~50 neighbours within the radius. The batch size does not change the bits.
pub(super) const BATCH: usize = 64;

/// Buffers for [`Batch::for_each`], on the stack and reused from pass to pass.
pub(super) struct Batch<S: Real> {
    d2: [f64; BATCH],
    keys: [S; BATCH],
    values: [(S, S); BATCH],
}

impl<S: Real> Batch<S> {
    pub(super) fn new() -> Self {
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
    pub(super) fn for_each<W: Weight<S> + ?Sized>(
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
pub(super) struct Pass {
    /// Neighbours of non-zero weight.
    pub(super) live: usize,
    pub(super) sum: f64,
    pub(super) first: Vector3<f64>,
    pub(super) covariance: Matrix3<f64>,
    pub(super) first_prime: Vector3<f64>,
    /// xxx, xxy, xxz, xyy, xyz, xzz, yyy, yyz, yzz, zzz.
    pub(super) third_prime: [f64; 10],
}

impl Pass {
    /// ∂n/∂q: how the eigenvector `n` of the smallest eigenvalue λ₀ of B_q (Eq. 2.6 about q)
    /// turns as q moves. With d_i = p_i − q, moving q by δ changes θ_i by −2θ'_i⟨d_i, δ⟩ and
    /// d_i by −δ, so δB·n = −M δ with M = 2 Σ θ'_i ⟨d_i, n⟩ d_i d_iᵀ + ⟨n, Σ θ_i d_i⟩ I +
    /// (Σ θ_i d_i) nᵀ (the first term from the third moment), and first-order perturbation
    /// of the eigenvector gives δn = (B − λ₀ I)⁺ M δ, the pseudo-inverse on the tangent plane
    /// of n (tangents u, v). `None` where that 2 × 2 block is singular.
    pub(super) fn normal_jacobian(&self, n: &Vector3<f64>) -> Option<Matrix3<f64>> {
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
    pub(super) fn slope(&self, m: &Vector3<f64>) -> f64 {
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
pub(super) fn pass_at<S: Real, W: Weight<S> + ?Sized>(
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
pub(super) fn moments_at_r<S: Real, W: Weight<S> + ?Sized>(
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
pub(super) const SECANT_MIN: f64 = 1e-6;

/// The range [`fast_at_q`] keeps its curvature estimate of E(t) in: 2 is exact for constant
/// weights, and the weights' own variation changes it by O(max height²/h²).
pub(super) const CURVATURE_RANGE: (f64, f64) = (0.05, 8.0);

/// How far q goes from r, in units of h, in most queries of the fast path (the first
/// gather, [`ReferenceDomain::first_reach`]): chosen so that nearly every query of a
/// scanned surface stays within it, while the first gather stays small; the others are
/// gathered again with the full reach, with the same result.
pub(super) const FIRST_REACH: f64 = 0.25;

/// The largest contraction ρ of the Newton steps of [`fast_at_q`] (the ratio of one step
/// to the last) at which it estimates the error left by the geometric series, ρ/(1 − ρ)
/// times the last step: the iteration converges superlinearly there (ρ falls from pass to
/// pass), so the estimate is an upper bound.
pub(super) const EARLY_RHO: f64 = 0.1;

/// Crossings of the cut-off after which [`fast_at_q`] takes its iteration to straddle a
/// jump of E: the count of neighbours with weight changed this often after steps longer than
/// [`SECANT_MIN`]·h, where a converging iteration takes shorter steps after a few passes.
pub(super) const JUMP_CROSSINGS: usize = 4;

/// Most passes of [`fast_at_q`] before it hands over to the robust alternation: it
/// typically converges in 3 to 5, and in up to ~14 where the normal turns far at a large |t|
/// and the count of neighbours with weight changes on the way.
pub(super) const FAST_PASSES: usize = 16;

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
pub(super) fn fast_at_q<S: Real, W: Weight<S> + ?Sized>(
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
