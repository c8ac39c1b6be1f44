//! The bilateral filter of one vertex over the offsets of its neighbours (section 4.2.2).

use pss_core::batch_exp::{exp_neg, exp_neg_in_place};
use pss_core::{Point3, Real, Vector3};

use crate::error::{DenoiseError, positive};

/// The two Gaussian weights of the bilateral filter (Eq. 4.2), for one pair (σ_c, σ_s).
///
/// - the closeness weight `W_c(t) = exp(−t² / 2σ_c²)`, over the distance `t = ‖v − q‖`;
/// - the similarity weight `W_s(h) = exp(−h² / 2σ_s²)`, over the offset `h`.
///
/// The product is evaluated as one exponential, `exp(−t²/2σ_c² − h²/2σ_s²)`, by
/// [`pss_core::batch_exp`] (within 2·10⁻¹⁶ relative of libm's, and vectorised over a
/// neighbourhood by [`Accumulator`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BilateralKernel<S: Real> {
    sigma_c: S,
    sigma_s: S,
    /// 1 / 2σ_c².
    closeness: S,
    /// 1 / 2σ_s².
    similarity: S,
}

impl<S: Real> BilateralKernel<S> {
    /// The kernel for `sigma_c` and `sigma_s`; both must be finite and positive.
    pub fn new(sigma_c: S, sigma_s: S) -> Result<Self, DenoiseError> {
        let sigma_c = positive("sigma-c", sigma_c)?;
        let sigma_s = positive("sigma-s", sigma_s)?;
        let two = S::of_f64(2.0);
        Ok(BilateralKernel {
            sigma_c,
            sigma_s,
            closeness: S::one() / (two * sigma_c * sigma_c),
            similarity: S::one() / (two * sigma_s * sigma_s),
        })
    }

    /// σ_c, the spatial (closeness) scale.
    pub fn sigma_c(&self) -> S {
        self.sigma_c
    }

    /// σ_s, the offset (similarity) scale.
    pub fn sigma_s(&self) -> S {
        self.sigma_s
    }

    /// The kernel radius ρ = 2σ_c (sections 4.2.1 and 4.2.5): neighbours farther than this
    /// from the vertex are not gathered.
    pub fn radius(&self) -> S {
        self.sigma_c + self.sigma_c
    }

    /// The weight `W_c(t) · W_s(h)` for a squared distance `t²` and an offset `h`.
    #[inline]
    pub fn weight(&self, dist2: S, offset: S) -> S {
        S::of_f64(exp_neg(self.exponent(dist2, offset).as_f64()))
    }

    /// `−ln(W_c(t) · W_s(h)) = t²/2σ_c² + h²/2σ_s²`.
    #[inline]
    fn exponent(&self, dist2: S, offset: S) -> S {
        dist2 * self.closeness + offset * offset * self.similarity
    }

    /// The filtered offset `d` of vertex `v` with unit normal `n` (section 4.2.2), given its
    /// neighbours `q_i` (the vertex itself not among them), in the order they are summed.
    ///
    /// Each neighbour's offset is its signed height over the tangent plane (v, n),
    /// `h_i = ⟨n, q_i − v⟩`, and `d = Σ w_i h_i / Σ w_i` with `w_i = W_c(‖v − q_i‖) W_s(h_i)`.
    /// The new position is `v + d·n` (Eq. 4.1).
    ///
    /// **Sign.** The thesis's pseudo-code writes `h = ⟨n, v − q_i⟩` and then `v + n·d`; taken
    /// literally that pushes a vertex *away* from its neighbours' plane and amplifies noise.
    /// The height of the neighbour over the plane, `⟨n, q_i − v⟩`, moves the vertex towards
    /// the weighted mean of its neighbours' heights, which is what the filter means (the
    /// tests `displaced_vertex_moves_back` and `noisy_plane_gets_flatter` check it).
    ///
    /// Returns zero when there are no neighbours (or every weight underflows): a vertex
    /// with nothing to average stays where it is.
    pub fn offset<I>(&self, v: &Point3<S>, n: &Vector3<S>, neighbours: I) -> S
    where
        I: IntoIterator<Item = Point3<S>>,
    {
        let (mut acc, mut batch) = (Accumulator::new(), Batch::new());
        let mut waiting = 0;
        for q in neighbours {
            let d = q - v;
            batch.put(waiting, self, n, &d, d.norm_squared());
            waiting += 1;
            if waiting == BATCH {
                acc.add_batch(&mut batch, waiting);
                waiting = 0;
            }
        }
        acc.add_batch(&mut batch, waiting);
        acc.offset()
    }
}

/// Neighbours a [`Batch`] holds: more than a typical neighbourhood within ρ = 2σ_c at the
/// defaults, so that most vertices take one batch.
pub const BATCH: usize = 32;

/// The offsets and weight exponents of up to [`BATCH`] neighbours of a vertex, waiting for
/// their weights: [`Accumulator::add_batch`] takes the exponentials of a whole batch in one
/// vectorised loop ([`pss_core::batch_exp`]), where one libm call per neighbour was about a
/// third of a filter pass.
#[derive(Clone, Debug, PartialEq)]
pub struct Batch<S: Real> {
    offsets: [S; BATCH],
    /// The weights' exponents, replaced by the weights in [`Accumulator::add_batch`].
    weights: [S; BATCH],
}

impl<S: Real> Batch<S> {
    /// An empty batch.
    #[inline]
    pub fn new() -> Self {
        Batch {
            offsets: [S::zero(); BATCH],
            weights: [S::zero(); BATCH],
        }
    }

    /// Writes slot `slot` (`< BATCH`) with the neighbour at `d = q − v` from the vertex,
    /// `dist2 = ‖d‖²`, over the tangent plane of unit normal `n`. Callers may write a slot
    /// and then not count it (a neighbour beyond ρ), so that the loop has no branch.
    #[inline(always)]
    pub fn put(
        &mut self,
        slot: usize,
        kernel: &BilateralKernel<S>,
        n: &Vector3<S>,
        d: &Vector3<S>,
        dist2: S,
    ) {
        let h = n.dot(d);
        self.offsets[slot] = h;
        self.weights[slot] = kernel.exponent(dist2, h);
    }
}

impl<S: Real> Default for Batch<S> {
    fn default() -> Self {
        Self::new()
    }
}

/// The running sums of [`BilateralKernel::offset`], for callers that meet the neighbours in
/// batches (the mesh filter, over its gathered neighbourhoods). Adding the same neighbours in
/// the same order gives the same bits as [`BilateralKernel::offset`], however they are split
/// into batches: the sums run in the neighbours' order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accumulator<S: Real> {
    sum: S,
    normaliser: S,
}

impl<S: Real> Accumulator<S> {
    /// Empty sums.
    #[inline]
    pub fn new() -> Self {
        Accumulator {
            sum: S::zero(),
            normaliser: S::zero(),
        }
    }

    /// Adds the first `len` neighbours of `batch`, in order.
    #[inline]
    pub fn add_batch(&mut self, batch: &mut Batch<S>, len: usize) {
        let (weights, offsets) = (&mut batch.weights[..len], &batch.offsets[..len]);
        exp_neg_in_place(weights);
        for (&w, &h) in weights.iter().zip(offsets) {
            self.sum += w * h;
            self.normaliser += w;
        }
    }

    /// The filtered offset `Σ w_i h_i / Σ w_i`; zero when nothing was added (or every weight
    /// underflowed).
    #[inline]
    pub fn offset(&self) -> S {
        if self.normaliser > S::zero() {
            self.sum / self.normaliser
        } else {
            S::zero()
        }
    }
}

impl<S: Real> Default for Accumulator<S> {
    fn default() -> Self {
        Self::new()
    }
}

/// The mean and the population standard deviation of the offsets `⟨n, q_i − v⟩` of the
/// points `q_i` over the tangent plane (v, n): the statistic of section 4.2.5 that sets σ_s.
/// `None` when there are no points.
pub fn offset_statistics<S, I>(v: &Point3<S>, n: &Vector3<S>, points: I) -> Option<(S, S)>
where
    S: Real,
    I: IntoIterator<Item = Point3<S>>,
{
    // Accumulated in f64: the statistic picks a parameter, and a long neighbourhood in f32
    // would otherwise lose digits to cancellation.
    let (mut count, mut sum, mut sum2) = (0usize, 0.0f64, 0.0f64);
    let (vx, nx) = (v.coords.map(|c| c.as_f64()), n.map(|c| c.as_f64()));
    for q in points {
        let h = nx.dot(&(q.coords.map(|c| c.as_f64()) - vx));
        count += 1;
        sum += h;
        sum2 += h * h;
    }
    if count == 0 {
        return None;
    }
    let mean = sum / count as f64;
    let var = (sum2 / count as f64 - mean * mean).max(0.0);
    Some((S::of_f64(mean), S::of_f64(var.sqrt())))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kernel_sign<S: Real>() {
        let k = BilateralKernel::new(S::one(), S::one()).unwrap();
        let v = Point3::new(S::zero(), S::zero(), S::of_f64(0.3));
        let n = Vector3::z();
        let ring = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)]
            .map(|(x, y)| Point3::new(S::of_f64(x), S::of_f64(y), S::zero()));
        // The vertex sits 0.3 above its neighbours' plane: the filter moves it down.
        let d = k.offset(&v, &n, ring);
        assert!(d < S::zero(), "offset {d} must point back to the plane");
        assert!(
            (d.as_f64() + 0.3).abs() < 1e-6,
            "all neighbours agree: d = -0.3, got {d}"
        );
        assert_eq!(k.offset(&v, &n, []), S::zero());
    }

    #[test]
    fn offset_points_towards_the_neighbours() {
        kernel_sign::<f32>();
        kernel_sign::<f64>();
    }

    #[test]
    fn similarity_weight_damps_outliers() {
        let k = BilateralKernel::new(1.0f64, 0.1).unwrap();
        let v = Point3::origin();
        let n = Vector3::z();
        // Three neighbours on the plane and one a far outlier (a feature across a crease):
        // the outlier's weight exp(-50) barely counts.
        let q = [
            Point3::new(0.5, 0.0, 0.0),
            Point3::new(-0.5, 0.0, 0.0),
            Point3::new(0.0, 0.5, 0.0),
            Point3::new(0.0, -0.5, 1.0),
        ];
        assert!(k.offset(&v, &n, q).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_sigmas() {
        assert!(BilateralKernel::new(0.0f64, 1.0).is_err());
        assert!(BilateralKernel::new(1.0f64, f64::NAN).is_err());
        assert!(BilateralKernel::new(-1.0f32, 1.0).is_err());
        assert_eq!(BilateralKernel::new(0.5f64, 1.0).unwrap().radius(), 1.0);
    }

    #[test]
    fn statistics_of_offsets() {
        let v = Point3::origin();
        let n = Vector3::z();
        let pts = [1.0, -1.0, 1.0, -1.0].map(|z| Point3::new(1.0f64, 0.0, z));
        let (mean, sd) = offset_statistics(&v, &n, pts).unwrap();
        assert_eq!((mean, sd), (0.0, 1.0));
        assert!(offset_statistics::<f64, _>(&v, &n, []).is_none());
    }
}
