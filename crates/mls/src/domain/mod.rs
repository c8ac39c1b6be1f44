//! Reference domains: finding the local plane H = (q, n) for a point r (section 2.2.1,
//! step 1), behind [`ReferenceDomain`].
//!
//! - [`ThesisSolver`]: the thesis's non-linear minimisation of Eq. 2.2 (section 2.2.3);
//! - [`FixedPlane`]: the plane through r (the speed trade-off at the end of section 2.2.4);
//! - [`PcaPlane`]: one weighted-PCA plane fitted at r, as PCL's MLS does.
//!
//! All work is in `f64` on the neighbours' offsets p_i − r (exact for `f32` input), whatever
//! the cloud's scalar type; only the weights are evaluated in it.

mod fixed;
mod offsets;
mod pca;
mod thesis;

pub use fixed::FixedPlane;
pub(crate) use offsets::OffsetColumns;
pub(crate) use offsets::weight_lanes_with;
pub use pca::PcaPlane;
pub use thesis::{NormalStep, ThesisSolver};

use std::cmp::Ordering;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use pss_core::Real;

use crate::error::{MlsError, QueryPoint};
use crate::weight::Weight;

/// Two eigenvalues of a covariance closer than this, relative to the largest, do not single
/// out a normal (Eq. 2.6): the points lie on a line or the matrix is zero.
pub const DEGENERACY_GAP: f64 = 1e-10;

/// The neighbours of a query point r, as a reference domain sees them: offsets p_i − r in
/// `f64`, the data points' indices (for per-point weights), and an optional unit normal hint.
#[derive(Clone, Copy, Debug)]
pub struct QueryNeighbourhood<'a> {
    /// The query, for error messages.
    pub at: QueryPoint,
    /// Offsets p_i − r of every gathered neighbour, sorted by (distance, index), or, for a
    /// direct domain, which sums over every neighbour ([`SpeedPaths::direct`]), in
    /// some deterministic order (the batch's grid's cell order, or the index's).
    pub offsets: &'a [Vector3<f64>],
    /// The index to pass to the weight for each offset: the data point's index for the
    /// exact gather; the term's number for another [`crate::source::NeighbourSource`],
    /// whose weight then maps it to a data point and scales by the term's multiplicity.
    pub indices: &'a [usize],
    /// A unit normal known at r (from the input, say): a starting point or an orientation.
    pub hint: Option<Vector3<f64>>,
    /// The weights' scale h.
    pub h: f64,
    /// The weights' neglect (or support) radius: neighbours farther than this from q have
    /// weight zero.
    pub radius: f64,
    /// How far q may move from r with every neighbour within `radius` of q gathered:
    /// [`SpeedPaths::first_reach`]·h for the first gather of [`crate::MlsSurface`] where the
    /// domain has one, `f64::INFINITY` once everything its [`ReferenceDomain::reach`] needs
    /// is there. A domain that would take q farther says so with
    /// [`QueryNeighbourhood::check_covered`], and the surface gathers again with the full reach.
    pub covered: f64,
}

impl QueryNeighbourhood<'_> {
    /// θ and dθ/d(d²) for neighbour `k` at offset `c` = q − r from r, with the neglect
    /// radius applied: (0, 0) beyond it. Returns the squared distance too.
    #[inline(always)]
    pub fn weight_at<S: Real, W: Weight<S> + ?Sized>(
        &self,
        weight: &W,
        k: usize,
        d: &Vector3<f64>,
    ) -> (f64, f64, f64) {
        let d2 = d.norm_squared();
        if d2 > self.radius * self.radius {
            return (d2, 0.0, 0.0);
        }
        let (w, dw) = weight.eval(S::of_f64(d2), self.indices[k]);
        (d2, w.as_f64(), dw.as_f64())
    }

    /// The number of neighbours with non-zero weight at q = r + `c`.
    pub fn live_count<S: Real, W: Weight<S> + ?Sized>(
        &self,
        weight: &W,
        c: &Vector3<f64>,
    ) -> usize {
        (0..self.reachable(c))
            .filter(|&k| self.weight_at(weight, k, &(self.offsets[k] - c)).1 > 0.0)
            .count()
    }

    /// Fails with [`MlsError::Uncovered`] where q at `distance` from r would leave what was
    /// gathered ([`Self::covered`]): the surface then gathers again at the domain's full
    /// reach ([`SpeedPaths::first_reach`]). Never fails once the full reach is gathered.
    pub fn check_covered(&self, distance: f64) -> Result<(), MlsError> {
        if distance > self.covered {
            return Err(MlsError::Uncovered {
                at: self.at,
                distance,
                covered: self.covered,
            });
        }
        Ok(())
    }

    /// The length of the prefix of [`QueryNeighbourhood::offsets`] that can have weight at
    /// q = r + `c`: the offsets are sorted by distance from r, and ‖p_i − q‖ ≤ radius needs
    /// ‖p_i − r‖ ≤ radius + ‖c‖. The bound is widened by a relative 10⁻⁵ (on the squared
    /// distance) so that an order computed in `f32` (relative error ~10⁻⁷) cannot put a
    /// neighbour of weight after the cut; every offset past it has zero weight, so sums over
    /// the prefix are those over the whole list, bit for bit.
    pub fn reachable(&self, c: &Vector3<f64>) -> usize {
        let reach = self.radius + c.norm();
        let bound = reach * reach * (1.0 + 1e-5);
        self.offsets.partition_point(|o| o.norm_squared() <= bound)
    }
}

/// The local plane H found for a query point r: q = r + `offset`, unit normal `normal`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferencePlane {
    /// q − r.
    pub offset: Vector3<f64>,
    /// The plane's unit normal n.
    pub normal: Vector3<f64>,
    /// Iterations the domain took (1 for a direct one).
    pub iterations: usize,
    /// Whether an iterative domain met its tolerance (always true for a direct one).
    pub converged: bool,
}

/// Finds the local reference plane H = (q, n) for a query point r (section 2.2.1, step 1).
///
/// Implement this to add a domain (APSS, RIMLS, …): [`Self::reach`] and [`Self::find`] are
/// what a domain must say; `examples/custom_domain.rs` writes one outside the crate. `find` is
/// generic over the weight so that weight evaluation is monomorphised on the hot path; the
/// trait is therefore used through generics, not `dyn`. [`Self::speed_paths`] is the one
/// optional hook: a domain that opts into a faster path there answers the same, to the
/// rounding its [`SpeedPaths`] field states, and a domain that does not is correct as it is.
pub trait ReferenceDomain<S: Real>: Send + Sync {
    /// How far q can move from r (≥ 0), in units of h: neighbours are gathered within
    /// `radius + reach·h` of r, so that every point within `radius` of any q is seen.
    fn reach(&self) -> f64;

    /// The largest ‖P(r) − r‖, in units of h, for which the domain's assumptions hold; a
    /// projection that moves r farther is [`MlsError::OutOfReach`]. `None` (the default)
    /// limits the move to the weight's radius, beyond which a fit weighed from r has no data.
    fn max_displacement(&self) -> Option<f64> {
        None
    }

    /// The plane for the neighbourhood. Errors say why no plane exists (too few neighbours,
    /// degenerate covariance, no minimum) and name `hood.at`.
    fn find<W: Weight<S> + ?Sized>(
        &self,
        hood: &QueryNeighbourhood<'_>,
        weight: &W,
    ) -> Result<ReferencePlane, MlsError>;

    /// The faster paths the domain opts into; none by default.
    fn speed_paths(&self) -> SpeedPaths<'_> {
        SpeedPaths::default()
    }
}

/// The faster paths a [`ReferenceDomain`] may opt into ([`ReferenceDomain::speed_paths`]).
/// Each changes how the surface computes a projection, never what it computes beyond the
/// rounding stated.
#[derive(Clone, Copy, Default)]
pub struct SpeedPaths<'a> {
    /// A first gather narrower than the full reach, in units of h (at most
    /// [`ReferenceDomain::reach`]): [`crate::MlsSurface`] first gathers within
    /// `radius + first_reach·h` of r only, and again within the full reach where the domain
    /// returns [`MlsError::Uncovered`] (through [`QueryNeighbourhood::check_covered`]) because q
    /// would leave [`QueryNeighbourhood::covered`]. The domain must answer the same, to the bit,
    /// from either gather wherever it does not: the neighbours it sees with weight are the
    /// same. `None`: every gather takes the full reach.
    pub first_reach: Option<f64>,
    /// The domain's plane from the sums of its neighbours weighed at r alone, for a domain of
    /// reach 0 that needs nothing else ([`DirectPlane`]). The surface then evaluates the
    /// weights of a neighbourhood once, in bulk, and sums over the neighbours in the order its
    /// batch's grid holds them (no sort by distance); its answers agree with
    /// [`ReferenceDomain::find`]'s to rounding (a few units of 10⁻¹⁶ relative), as
    /// [`find_direct`] gives them. `None`: the surface calls `find`, with the neighbours in
    /// (distance, index) order.
    pub direct: Option<&'a dyn DirectPlane>,
}

/// A plane made from the weighted sums of a neighbourhood at r ([`WeightedSums`]), the
/// whole of what a direct domain (one that weighs every neighbour from r alone, of reach 0)
/// computes: see [`SpeedPaths::direct`]. Its [`ReferenceDomain::find`] is then
/// [`find_direct`] of the same plane, so that both paths share one construction.
pub trait DirectPlane: Send + Sync {
    /// The plane, with `hint` a unit normal known at r and `at` the query for errors
    /// (fewer than [`MIN_PLANE_NEIGHBOURS`] of weight, a degenerate covariance).
    fn plane(
        &self,
        sums: &dyn WeightedSums,
        hint: Option<&Vector3<f64>>,
        at: QueryPoint,
    ) -> Result<ReferencePlane, MlsError>;
}

/// The weighted sums of a neighbourhood at r, θ_i = θ(‖d_i‖) with d_i = p_i − r (zero beyond
/// the weight's radius), that a [`DirectPlane`] is made of. The surface computes them, from
/// the weight one neighbour at a time ([`find_direct`]) or from its bulk evaluation.
pub trait WeightedSums {
    /// The number of neighbours of non-zero weight.
    fn live(&self) -> usize;
    /// Σ θ_i and Σ θ_i d_i.
    fn first_moments(&self) -> (f64, Vector3<f64>);
    /// Σ θ_i (d_i − c)(d_i − c)ᵀ (Eq. 2.5 about r + c; B about r for c = 0).
    fn covariance_about(&self, c: &Vector3<f64>) -> Matrix3<f64>;
}

/// [`ReferenceDomain::find`] of a direct domain: `plane` over the sums of `hood` weighed at r
/// by `weight`, a neighbour at a time.
pub fn find_direct<S: Real, W: Weight<S> + ?Sized>(
    plane: &dyn DirectPlane,
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
) -> Result<ReferencePlane, MlsError> {
    let weight = |k: usize, d: &Vector3<f64>| hood.weight_at(weight, k, d).1;
    let sums = HoodSums {
        moments: plane_moments(hood.offsets, weight),
        offsets: hood.offsets,
        weight,
    };
    plane.plane(&sums, hood.hint.as_ref(), hood.at)
}

/// The [`WeightedSums`] of a [`QueryNeighbourhood`], from its weight a neighbour at a time: the
/// moments about r in one pass, a covariance about another point in another.
struct HoodSums<'a, F> {
    moments: PlaneMoments,
    offsets: &'a [Vector3<f64>],
    weight: F,
}

impl<F: Fn(usize, &Vector3<f64>) -> f64> WeightedSums for HoodSums<'_, F> {
    fn live(&self) -> usize {
        self.moments.live
    }

    fn first_moments(&self) -> (f64, Vector3<f64>) {
        (self.moments.sum, self.moments.first)
    }

    fn covariance_about(&self, c: &Vector3<f64>) -> Matrix3<f64> {
        if *c == Vector3::zeros() {
            return self.moments.second();
        }
        // A second pass, Σ θ_i (d_i − c)(d_i − c)ᵀ: B_r − (Σ θ_i) c cᵀ from the first would
        // cancel, and the down-sampler's error bounds are sensitive to the last bits of a
        // normal. Each entry rounded as nalgebra's rank-one update rounds it.
        let mut b = [0.0f64; 6];
        for (k, o) in self.offsets.iter().enumerate() {
            let w = (self.weight)(k, o);
            if w > 0.0 {
                add_outer_upper(&mut b, w, &(o - c));
            }
        }
        upper_matrix(&b)
    }
}

impl WeightedSums for OffsetColumns {
    fn live(&self) -> usize {
        OffsetColumns::live(self)
    }

    fn first_moments(&self) -> (f64, Vector3<f64>) {
        OffsetColumns::first_moments(self)
    }

    fn covariance_about(&self, c: &Vector3<f64>) -> Matrix3<f64> {
        upper_matrix(&OffsetColumns::covariance_about(self, c))
    }
}

/// The built-in reference domains, by name: what a command line, a parameter set or a file
/// records of the domain. [`with_builtin_domain!`](crate::with_builtin_domain) turns one into
/// its domain, monomorphised.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum BuiltinDomain {
    /// [`ThesisSolver`]: the thesis's non-linear minimisation of Eq. 2.2, a true projection.
    #[default]
    Thesis,
    /// [`FixedPlane`]: the plane through the point itself (the speed trade-off of section
    /// 2.2.4).
    Fixed,
    /// [`PcaPlane`]: one weighted-PCA plane at the point (PCL's MLS).
    Pca,
}

impl BuiltinDomain {
    /// Every built-in domain.
    pub const ALL: [BuiltinDomain; 3] = [Self::Thesis, Self::Fixed, Self::Pca];

    /// The domain's name: `thesis`, `fixed` or `pca`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Thesis => "thesis",
            Self::Fixed => "fixed",
            Self::Pca => "pca",
        }
    }
}

impl std::fmt::Display for BuiltinDomain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for BuiltinDomain {
    type Err = MlsError;

    /// A domain by [`BuiltinDomain::name`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|d| d.name() == s)
            .ok_or_else(|| MlsError::InvalidParameter {
                name: "reference domain",
                value: s.to_string(),
                reason: "must be thesis, fixed or pca",
            })
    }
}

/// Binds `$d` to the domain of the [`BuiltinDomain`] `$domain` (the thesis solver with its
/// defaults, the fixed plane or the PCA plane) and evaluates `$body` with it, once per
/// domain type, so that the body is monomorphised for each.
///
/// ```
/// use pss_mls::{BuiltinDomain, ReferenceDomain, with_builtin_domain};
/// let reach = with_builtin_domain!(BuiltinDomain::Pca, |d| ReferenceDomain::<f64>::reach(&d));
/// assert_eq!(reach, 0.0);
/// ```
#[macro_export]
macro_rules! with_builtin_domain {
    ($domain:expr, |$d:ident| $body:expr) => {
        match $domain {
            $crate::BuiltinDomain::Thesis => {
                let $d = $crate::ThesisSolver::default();
                $body
            }
            $crate::BuiltinDomain::Fixed => {
                let $d = $crate::FixedPlane;
                $body
            }
            $crate::BuiltinDomain::Pca => {
                let $d = $crate::PcaPlane;
                $body
            }
        }
    };
}

/// The fewest neighbours with non-zero weight that define a plane.
pub const MIN_PLANE_NEIGHBOURS: usize = 3;

/// Fails unless at least [`MIN_PLANE_NEIGHBOURS`] neighbours have weight at q = r + `c`.
fn require_plane_neighbours<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    c: &Vector3<f64>,
) -> Result<(), MlsError> {
    let found = hood.live_count(weight, c);
    if found < MIN_PLANE_NEIGHBOURS {
        return Err(MlsError::TooFewNeighbours {
            at: hood.at,
            found,
            needed: MIN_PLANE_NEIGHBOURS,
            step: "the reference plane".into(),
        });
    }
    Ok(())
}

/// Weighted moments of the neighbourhood about c = q − r, weights θ(‖p_i − q‖) measured
/// from q = r + c: the number of neighbours of non-zero weight, Σ θ_i, Σ θ_i d_i and
/// B = Σ θ_i d_i d_iᵀ with d_i = p_i − q (Eq. 2.5 about q; about r for c = 0). One pass.
struct Moments {
    live: usize,
    sum: f64,
    first: Vector3<f64>,
    second: Matrix3<f64>,
}

fn moments<S: Real, W: Weight<S> + ?Sized>(
    hood: &QueryNeighbourhood<'_>,
    weight: &W,
    c: &Vector3<f64>,
) -> Moments {
    let mut m = Moments {
        live: 0,
        sum: 0.0,
        first: Vector3::zeros(),
        second: Matrix3::zeros(),
    };
    for (k, o) in hood.offsets[..hood.reachable(c)].iter().enumerate() {
        let d = o - c;
        let (_, w, _) = hood.weight_at(weight, k, &d);
        if w > 0.0 {
            m.live += 1;
            m.sum += w;
            m.first += d * w;
            m.second.ger(w, &d, &d, 1.0);
        }
    }
    m
}

/// The moments of the direct domains, from a weight per offset (`weight(k, d)` for the
/// offset d = p_k − r; 0 for none): the count of non-zero weights, Σ θ_i, Σ θ_i d_i and the
/// upper triangle of B = Σ θ_i d_i d_iᵀ, (0,0), (0,1), (0,2), (1,1), (1,2), (2,2). Each
/// entry is rounded as [`moments`] (nalgebra's rank-one update) rounds it, (θ d_j)·d_i
/// added, so a matrix read from its upper triangle is the same bits; the lower triangle,
/// which no direct domain reads, is not computed.
pub(crate) struct PlaneMoments {
    pub(crate) live: usize,
    pub(crate) sum: f64,
    pub(crate) first: Vector3<f64>,
    pub(crate) upper: [f64; 6],
}

#[inline(always)]
pub(crate) fn plane_moments(
    offsets: &[Vector3<f64>],
    weight: impl Fn(usize, &Vector3<f64>) -> f64,
) -> PlaneMoments {
    let (mut live, mut sum) = (0, 0.0);
    let mut first = [0.0f64; 3];
    let mut upper = [0.0f64; 6];
    for (k, d) in offsets.iter().enumerate() {
        let w = weight(k, d);
        if w > 0.0 {
            live += 1;
            sum += w;
            let wd = add_outer_upper(&mut upper, w, d);
            for (f, v) in first.iter_mut().zip(wd) {
                *f += v;
            }
        }
    }
    PlaneMoments {
        live,
        sum,
        first: first.into(),
        upper,
    }
}

/// Adds θ d dᵀ to the upper triangle `upper` (in the order of [`PlaneMoments::upper`]), each
/// entry rounded as nalgebra's rank-one update rounds it, (θ d_j)·d_i; returns θ d.
#[inline(always)]
pub(crate) fn add_outer_upper(upper: &mut [f64; 6], w: f64, d: &Vector3<f64>) -> [f64; 3] {
    let wd = [w * d.x, w * d.y, w * d.z];
    upper[0] += wd[0] * d.x;
    upper[1] += wd[1] * d.x;
    upper[2] += wd[2] * d.x;
    upper[3] += wd[1] * d.y;
    upper[4] += wd[2] * d.y;
    upper[5] += wd[2] * d.z;
    wd
}

impl PlaneMoments {
    /// B as a symmetric matrix (the lower triangle mirrored from the upper).
    pub(crate) fn second(&self) -> Matrix3<f64> {
        upper_matrix(&self.upper)
    }
}

/// The symmetric 3 × 3 matrix of an upper triangle in the order of [`PlaneMoments::upper`].
pub(crate) fn upper_matrix(u: &[f64; 6]) -> Matrix3<f64> {
    Matrix3::new(u[0], u[1], u[2], u[1], u[3], u[4], u[2], u[4], u[5])
}

/// Fails unless `live` ≥ [`MIN_PLANE_NEIGHBOURS`].
fn require_live(live: usize, at: QueryPoint) -> Result<(), MlsError> {
    if live < MIN_PLANE_NEIGHBOURS {
        return Err(MlsError::TooFewNeighbours {
            at,
            found: live,
            needed: MIN_PLANE_NEIGHBOURS,
            step: "the reference plane".into(),
        });
    }
    Ok(())
}

impl Moments {
    /// Fails unless at least [`MIN_PLANE_NEIGHBOURS`] neighbours have weight.
    fn require_plane(&self, at: QueryPoint) -> Result<(), MlsError> {
        require_live(self.live, at)
    }
}

/// The eigenvector of the smallest eigenvalue of a symmetric positive semi-definite `b`
/// (Eq. 2.6), or [`MlsError::DegenerateCovariance`] when the two smallest are not separated.
fn smallest_eigenvector(b: &Matrix3<f64>, at: QueryPoint) -> Result<Vector3<f64>, MlsError> {
    let eig = SymmetricEigen::new(*b);
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let lambda = order.map(|i| eig.eigenvalues[i]);
    let finite = lambda.iter().all(|l| l.is_finite());
    if !finite || lambda[2] <= 0.0 || lambda[1] - lambda[0] <= DEGENERACY_GAP * lambda[2] {
        return Err(MlsError::DegenerateCovariance {
            at,
            eigenvalues: lambda,
        });
    }
    Ok(eig.eigenvectors.column(order[0]).normalize())
}

/// Most power-iteration steps of [`smallest_eigenvector_near`] before it hands over to the
/// QR algorithm.
const POWER_STEPS: usize = 24;

/// The bound on the angle (radians) between the eigenvector of [`smallest_eigenvector_near`]
/// and the exact one, from its residual: ‖B x − λ₀ x‖/(λ₁ − λ₀) ≤ this (Davis–Kahan). The
/// residual of the trace-normalised B rounds to ~10⁻¹⁶, so this is met wherever the gap is
/// above ~10⁻³ of the trace.
const POWER_ANGLE: f64 = 1e-13;

/// Most steps of the Rayleigh-shifted adjugate iteration ([`shifted_adjugate`]): it
/// converges cubically, so two steps suffice from a guess within ~10⁻² rad; a third is the
/// margin before a slower solver takes over.
const SHIFTED_STEPS: usize = 3;

/// The adjugate (transposed cofactor matrix) of a symmetric 3 × 3 matrix: adj(M)·M = det(M)·I,
/// with the eigenvectors of M and the eigenvalues λ_j·λ_k (j, k the other two indices).
pub(crate) fn adjugate(m: &Matrix3<f64>) -> Matrix3<f64> {
    let (a, b, c) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (d, e, f) = (m[(1, 1)], m[(1, 2)], m[(2, 2)]);
    let (x01, x02, x12) = (c * e - b * f, b * e - c * d, b * c - a * e);
    Matrix3::new(
        d * f - e * e,
        x01,
        x02,
        x01,
        a * f - c * c,
        x12,
        x02,
        x12,
        a * d - b * b,
    )
}

/// The invariants of a symmetric 3 × 3 matrix m that give the two eigenvalues other than
/// one known λ₀: λ₁ + λ₂ = tr m − λ₀ and λ₁λ₂ = tr adj(m) − λ₀(λ₁ + λ₂).
struct Invariants {
    trace: f64,
    minors: f64,
}

impl Invariants {
    fn of(m: &Matrix3<f64>) -> Self {
        let (a, b, c) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
        let (d, e, f) = (m[(1, 1)], m[(1, 2)], m[(2, 2)]);
        Invariants {
            trace: a + d + f,
            minors: (d * f - e * e) + (a * f - c * c) + (a * d - b * b),
        }
    }

    /// λ₁ − λ₀ for λ₀ ≈ `l0` = xᵀmx (x near the eigenvector of the smallest eigenvalue, so
    /// that l0 exceeds λ₀ by the square of the angle), with λ₁ ≤ λ₂ the roots of
    /// λ² − sλ + p for the invariants' s and p (λ₂ = s/2 + √(s²/4 − p), λ₁ = p/λ₂, without
    /// cancellation); NaN where the two smallest are not separated by
    /// [`DEGENERACY_GAP`]·λ₂ (a negative gap, for an x that went to the eigenvector of λ₁,
    /// included), or, for the unshifted power iteration (`slow` set), where its convergence
    /// would be slow (λ₀/λ₁ > 1/2), for the QR algorithm to decide.
    fn gap(&self, l0: f64, slow: bool) -> f64 {
        let s = self.trace - l0;
        let p = self.minors - l0 * s;
        let l2 = 0.5 * s + (0.25 * s * s - p).max(0.0).sqrt();
        let l1 = p / l2;
        // Written so that a NaN is not separated either.
        let separated = (l1 - l0).partial_cmp(&(DEGENERACY_GAP * l2)) == Some(Ordering::Greater);
        if !separated || (slow && l0 > 0.5 * l1) {
            f64::NAN
        } else {
            l1 - l0
        }
    }
}

/// B/trace(B), so that the adjugate (products of two entries) neither overflows nor
/// underflows; `None` where the trace is not positive and finite.
pub(crate) fn trace_normalised(b: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let scale = b.trace();
    (scale.is_finite() && scale > 0.0).then(|| b * (1.0 / scale))
}

/// The column of largest norm of `adj`, not normalised: for the adjugate of a positive
/// semi-definite B, a multiple of the eigenvector of B's smallest eigenvalue λ₀ to within an
/// angle of about λ₀/λ₁ (the adjugate's eigenvalues are λ₁λ₂, λ₀λ₂, λ₀λ₁); zero where
/// adj(B) is.
pub(crate) fn largest_column(adj: &Matrix3<f64>) -> Vector3<f64> {
    let norms = [0, 1, 2].map(|j| adj.column(j).norm_squared());
    let j = if norms[0] >= norms[1] && norms[0] >= norms[2] {
        0
    } else if norms[1] >= norms[2] {
        1
    } else {
        2
    };
    adj.column(j).into_owned()
}

/// The Rayleigh-shifted adjugate iteration on a symmetric positive semi-definite `m` (of
/// trace about 1) from `start` (any non-zero multiple of a guess): y ← adj(m − σI)·y with
/// σ = yᵀmy/yᵀy, whose dominant eigenvector is m's eigenvector of the smallest eigenvalue
/// λ₀ with the ratio |λ₀ − σ|/(λ₁ − σ) per step, σ − λ₀ falling with the square of the
/// angle: cubic convergence, as Rayleigh quotient iteration, without a linear solve (the
/// adjugate of the nearly singular m − σI is well conditioned, its entries products of
/// entries of m). y is normalised only on return: the adjugate's entries are products of
/// two of m's, so a few steps neither overflow nor underflow. `Some(x)`, a unit vector, once
/// the Davis–Kahan bound ‖m x − λ₀ x‖/(λ₁ − λ₀) on the angle to the exact eigenvector is
/// below [`POWER_ANGLE`] (λ₁, λ₂ from m's invariants, [`Invariants::gap`]), within
/// [`SHIFTED_STEPS`]; `None` where it is not, or where λ₀ and λ₁ are not
/// [`DEGENERACY_GAP`]·λ₂ apart, for a slower solver to decide.
pub(crate) fn shifted_adjugate(m: &Matrix3<f64>, start: Vector3<f64>) -> Option<Vector3<f64>> {
    let spectrum = Invariants::of(m);
    let rayleigh = |y: &Vector3<f64>| {
        let (my, yy) = (m * y, y.norm_squared());
        (my, yy, y.dot(&my) / yy)
    };
    let (_, _, mut sigma) = rayleigh(&start);
    let mut y = start;
    for _ in 0..SHIFTED_STEPS {
        y = adjugate(&(m - Matrix3::identity() * sigma)) * y;
        let (my, yy, l0) = rayleigh(&y);
        if !(yy.is_finite() && yy > 0.0) {
            return None;
        }
        // ‖m x − λ₀ x‖ ≤ POWER_ANGLE·gap for x = y/‖y‖, squared. The gap is at most the
        // trace, so a residual above POWER_ANGLE·trace needs another step without it (the
        // first step from adj(m)'s column nearly always does).
        let residual = (my - y * l0).norm_squared();
        if residual <= (POWER_ANGLE * spectrum.trace).powi(2) * yy {
            // A shift past the midpoint of λ₀ and λ₁ would have converged to the
            // eigenvector of λ₁, which the gap (then negative) rejects.
            let gap = spectrum.gap(l0, false);
            if gap.is_nan() {
                return None;
            }
            if residual <= (POWER_ANGLE * gap).powi(2) * yy {
                return Some(y * (1.0 / yy.sqrt()));
            }
        }
        sigma = l0;
    }
    None
}

/// [`smallest_eigenvector`] of a symmetric positive semi-definite `b`, started from `guess`
/// (a unit vector near the answer; the largest column of adj(B) where `None`).
///
/// From a guess, first Rayleigh-shifted adjugate iteration: x ← adj(B − σI)·x with
/// σ = xᵀBx, whose dominant eigenvector is B's eigenvector of the smallest eigenvalue λ₀
/// with the ratio |λ₀ − σ|/(λ₁ − σ) per step, σ − λ₀ falling with the square of the angle
/// (cubic convergence, as Rayleigh quotient iteration, without a linear solve: the
/// adjugate of the nearly singular B − σI is well conditioned, its entries products of
/// entries of B). Then, or without a guess, power iteration on adj(B), with the ratio
/// λ₀/λ₁ per step (10⁻³ to 10⁻¹ on a sampled surface, so a few steps). Either stops once
/// the Davis–Kahan bound ‖B x − λ₀ x‖/(λ₁ − λ₀) on the angle to the exact eigenvector is
/// below [`POWER_ANGLE`] (λ₁, λ₂ from [`Invariants::gap`]), and the QR
/// algorithm of [`smallest_eigenvector`] decides after [`POWER_STEPS`] steps or when B is
/// near degenerate. The same degeneracy test: the result is
/// [`MlsError::DegenerateCovariance`] where that of [`smallest_eigenvector`] is.
fn smallest_eigenvector_near(
    b: &Matrix3<f64>,
    guess: Option<&Vector3<f64>>,
    at: QueryPoint,
) -> Result<Vector3<f64>, MlsError> {
    let Some(m) = trace_normalised(b) else {
        return smallest_eigenvector(b, at);
    };
    let adj = adjugate(&m);
    let start = match guess {
        Some(g) => *g,
        None => largest_column(&adj),
    };
    if let Some(x) = shifted_adjugate(&m, start) {
        return Ok(x);
    }
    let mut x = start;
    let spectrum = Invariants::of(&m);
    // λ₁ − λ₀, from the invariants of B and λ₀ after the first step.
    let mut gap = None;
    for _ in 0..POWER_STEPS {
        let y = adj * x;
        let len = y.norm();
        if !(len.is_finite() && len > 0.0) {
            break;
        }
        x = y / len;
        let mx = m * x;
        let l0 = x.dot(&mx);
        let gap = *gap.get_or_insert_with(|| spectrum.gap(l0, true));
        if gap.is_nan() {
            break;
        }
        if (mx - x * l0).norm() <= POWER_ANGLE * gap {
            return Ok(x);
        }
    }
    smallest_eigenvector(b, at)
}

/// Orients a unit normal: along the hint where one is given, otherwise by the canonical sign
/// rule of pss (its largest-magnitude component positive; ties go to x, then y), so that the
/// same plane always gets the same frame.
pub fn orient(n: Vector3<f64>, hint: Option<&Vector3<f64>>) -> Vector3<f64> {
    let flip = match hint {
        Some(h) => n.dot(h) < 0.0,
        None => {
            let k = if n.x.abs() >= n.y.abs() && n.x.abs() >= n.z.abs() {
                0
            } else if n.y.abs() >= n.z.abs() {
                1
            } else {
                2
            };
            n[k] < 0.0
        }
    };
    if flip { -n } else { n }
}

/// Finds a root of `f` between `a` and `b`, where `f(a)` and `f(b)` have opposite signs, to
/// an interval narrower than `tol`: the Illinois variant of regula falsi (superlinear, about
/// 1.44 per evaluation), safeguarded by a bisection whenever two steps have not halved the
/// interval, so that it at least halves every three evaluations (Press et al. §9.2–9.3).
fn find_root(
    mut f: impl FnMut(f64) -> f64,
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    tol: f64,
) -> f64 {
    // 200 steps take any bracket of f64 numbers below any tolerance.
    let mut side = 0;
    // The interval width two steps ago and one step ago.
    let mut widths = [f64::INFINITY; 2];
    for _ in 0..200 {
        let width = (b - a).abs();
        if width <= tol {
            break;
        }
        let secant = (a * fb - b * fa) / (fb - fa);
        let stalled = width > 0.5 * widths[0];
        widths = [widths[1], width];
        let c = if stalled || !(secant - a.min(b) > 0.0 && a.max(b) - secant > 0.0) {
            0.5 * (a + b)
        } else {
            secant
        };
        let fc = f(c);
        if fc == 0.0 {
            return c;
        }
        if (fc < 0.0) == (fb < 0.0) {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn root_finder_meets_its_tolerance() {
        let f = |x: f64| x.powi(3) - 2.0;
        let r = find_root(f, (0.0, -2.0), (3.0, 25.0), 1e-13);
        assert!((r - 2f64.cbrt()).abs() < 1e-12, "{r}");
        // Reversed bracket, and a root at the end.
        let r = find_root(|x| 1.0 - x, (0.0, 1.0), (2.0, -1.0), 1e-12);
        assert!((r - 1.0).abs() < 1e-12);
    }

    #[test]
    fn orientation_rule() {
        let n = Vector3::new(0.1, -0.9, 0.2).normalize();
        assert_eq!(orient(n, None), -n);
        assert_eq!(orient(-n, None), -n);
        assert_eq!(orient(n, Some(&Vector3::new(0.0, 1.0, 0.0))), -n);
        assert_eq!(orient(n, Some(&Vector3::new(0.0, -1.0, 0.0))), n);
    }

    #[test]
    fn collinear_covariance_is_degenerate() {
        let mut b = Matrix3::zeros();
        for i in 0..5 {
            let d = Vector3::new(i as f64, 2.0 * i as f64, 0.0);
            b.ger(1.0, &d, &d, 1.0);
        }
        let e = smallest_eigenvector(&b, QueryPoint::new([0.0; 3])).unwrap_err();
        assert!(matches!(e, MlsError::DegenerateCovariance { .. }));
        b[(2, 2)] += 1.0;
        b[(0, 0)] += 2.0;
        let n = smallest_eigenvector(&b, QueryPoint::new([0.0; 3])).unwrap();
        assert!(n.norm() > 0.99);
    }
}
