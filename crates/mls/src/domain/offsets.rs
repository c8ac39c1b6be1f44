//! A neighbourhood's offsets and weights at r in two-lane columns, for the direct domains.

use nalgebra::Vector3;
use pss_core::Real;
use pss_core::simd::with_avx2;

use crate::fit::Lanes;

/// The offsets d_i = p_i − r of a neighbourhood and their weights θ_i = θ(‖d_i‖) at r (0
/// beyond the radius), in columns two neighbours wide (structure of arrays: dx, dy, dz and
/// θ of two neighbours side by side), so that the sums over them run two neighbours at once
/// in SSE2 registers without shuffles. A weight not above zero (or NaN) is stored as zero,
/// so that the sums need no test; an odd count is padded with a neighbour at r of weight
/// zero, which counts for nothing in any sum.
#[derive(Clone, Debug, Default)]
pub(crate) struct OffsetColumns {
    d: Vec<[Lanes; 3]>,
    /// ‖d_i‖², as `Vector3::norm_squared` rounds it, two a pair.
    d2: Vec<[f64; 2]>,
    w: Vec<[f64; 2]>,
    len: usize,
}

impl OffsetColumns {
    /// The number of neighbours.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Replaces the offsets by `offsets` less `shift`, with zero weights.
    pub(crate) fn set_offsets(&mut self, offsets: &[Vector3<f64>], shift: &Vector3<f64>) {
        let shift = *shift;
        let pair = move |a: &Vector3<f64>, b: &Vector3<f64>| {
            let (a, b) = (a - shift, b - shift);
            [Lanes([a.x, b.x]), Lanes([a.y, b.y]), Lanes([a.z, b.z])]
        };
        let pairs = offsets.chunks_exact(2);
        let rest = pairs.remainder();
        self.d.clear();
        self.d.extend(pairs.map(move |p| pair(&p[0], &p[1])));
        if let [a] = rest {
            // The odd one out, beside a neighbour at r.
            self.d.push(pair(a, &shift));
        }
        self.len = offsets.len();
        self.d2.clear();
        self.d2.extend(self.d.iter().map(|d| norm2(d).0));
        self.w.clear();
        self.w.resize(self.d.len(), [0.0; 2]);
    }

    /// Writes ‖d_i‖² of every neighbour into `out` (one per neighbour), as
    /// `Vector3::norm_squared` rounds it.
    pub(crate) fn norms_squared(&self, shift: &Vector3<f64>, out: &mut Vec<f64>) {
        let (sx, sy, sz) = (
            Lanes::splat(shift.x),
            Lanes::splat(shift.y),
            Lanes::splat(shift.z),
        );
        // Resized, not cleared: every value is overwritten, and only a longer list than the
        // last one writes zeros first.
        out.resize(2 * self.d.len(), 0.0);
        let (out2, d) = (&mut out[..], &self.d[..]);
        with_avx2(|| {
            for (o, d) in out2.chunks_exact_mut(2).zip(d) {
                o.copy_from_slice(&norm2(&[d[0] - sx, d[1] - sy, d[2] - sz]).0);
            }
        });
        out.truncate(self.len);
    }

    /// Replaces the offsets by those of the points `order` of the coordinate arrays
    /// `coordinates` (x, y, z), less `r`: a gather's neighbours copied out of the arrays
    /// that hold them, two at a time. The weights are then to be set by [`Self::weigh`].
    pub(crate) fn set_gathered<S: Real>(
        &mut self,
        order: &[usize],
        coordinates: [&[S]; 3],
        r: &Vector3<f64>,
    ) {
        // One length for the three arrays, so that one bounds check serves them.
        let n = coordinates[0].len();
        let [xs, ys, zs] = coordinates.map(|c| &c[..n]);
        let (rx, ry, rz) = (Lanes::splat(r.x), Lanes::splat(r.y), Lanes::splat(r.z));
        // A closure by value: its captures stay in registers across the copy.
        let at = move |a: usize, b: usize| {
            [
                Lanes([xs[a].as_f64(), xs[b].as_f64()]) - rx,
                Lanes([ys[a].as_f64(), ys[b].as_f64()]) - ry,
                Lanes([zs[a].as_f64(), zs[b].as_f64()]) - rz,
            ]
        };
        let pairs = order.chunks_exact(2);
        let rest = pairs.remainder();
        self.d.clear();
        self.d.extend(pairs.map(move |p| at(p[0], p[1])));
        if let &[a] = rest {
            // The odd one out, beside a neighbour at r.
            let d = at(a, a);
            self.d.push(d.map(|c| Lanes([c.0[0], 0.0])));
        }
        self.d2.clear();
        self.d2.extend(self.d.iter().map(|d| norm2(d).0));
        self.len = order.len();
        // The weights are left for Self::weigh to write.
    }

    /// Sets the weights from one value per neighbour, `weight(k)`; a value not above zero
    /// (or NaN) is stored as zero.
    pub(crate) fn set_weights(&mut self, weight: impl Fn(usize) -> f64) {
        let len = self.len;
        let w = |k: usize| {
            let v = if k < len { weight(k) } else { 0.0 };
            if v > 0.0 { v } else { 0.0 }
        };
        for (p, lanes) in self.w.iter_mut().enumerate() {
            *lanes = [w(2 * p), w(2 * p + 1)];
        }
    }

    /// Sets the weights by `weigh(d², out)`, which writes those at the squared distances d²
    /// ([`Self::squared_norms`]) two a pair into `out` (one per pair of offsets), none of
    /// them negative or NaN ([`crate::Weight::weights_within`] writes them so).
    pub(crate) fn weigh(&mut self, weigh: impl FnOnce(&[f64], &mut Vec<[f64; 2]>)) {
        let d2 = &self.d2.as_flattened()[..self.len];
        weigh(d2, &mut self.w);
    }

    /// The offsets' columns.
    pub(crate) fn pairs(&self) -> &[[Lanes; 3]] {
        &self.d
    }

    /// The weights' column.
    pub(crate) fn weights(&self) -> &[[f64; 2]] {
        &self.w
    }

    /// Σ θ_i and Σ θ_i d_i, the weights at r, summed two neighbours at once (the even and
    /// the odd ones in two lanes, added at the end).
    pub(crate) fn first_moments(&self) -> (f64, Vector3<f64>) {
        let (sum, first) = first_sums(&self.d, &self.w);
        (sum.total(), first.map(Lanes::total).into())
    }

    /// The upper triangle of Σ θ_i (d_i − c)(d_i − c)ᵀ (Eq. 2.5; B about r for c = 0), the
    /// weights at r, in the order of [`super::PlaneMoments::upper`], each term as
    /// (θ (d − c)_j)·(d − c)_i, summed as in [`Self::first_moments`].
    pub(crate) fn covariance_about(&self, c: &Vector3<f64>) -> [f64; 6] {
        upper_sums(&self.d, &self.w, c).map(Lanes::total)
    }

    /// The number of neighbours of non-zero weight.
    pub(crate) fn live(&self) -> usize {
        self.w
            .iter()
            .map(|&w| {
                let p = Lanes(w).positive();
                usize::from(p[0]) + usize::from(p[1])
            })
            .sum()
    }
}

/// ‖d‖² of a pair, (x² + y²) + z².
#[inline(always)]
fn norm2(d: &[Lanes; 3]) -> Lanes {
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Σ θ and Σ θ d in lanes (the weights are never negative or NaN). Not inlined: returned
/// through memory, the sums stay in vector registers across the loop.
#[inline(never)]
fn first_sums(d: &[[Lanes; 3]], w: &[[f64; 2]]) -> (Lanes, [Lanes; 3]) {
    with_avx2(|| first_sums_loop(d, w))
}

/// The body of [`first_sums`], inlined into each of its builds ([`with_avx2`]).
#[inline(always)]
fn first_sums_loop(d: &[[Lanes; 3]], w: &[[f64; 2]]) -> (Lanes, [Lanes; 3]) {
    debug_assert_eq!(d.len(), w.len());
    let mut sum = Lanes::default();
    let mut first = [Lanes::default(); 3];
    for (d, &w) in d.iter().zip(w) {
        let w = Lanes(w);
        sum = sum + w;
        for i in 0..3 {
            first[i] = first[i] + w * d[i];
        }
    }
    (sum, first)
}

/// The upper triangle of Σ θ (d − c)(d − c)ᵀ in lanes, in the order of
/// [`super::PlaneMoments::upper`]. Not inlined, as [`first_sums`].
#[inline(never)]
fn upper_sums(d: &[[Lanes; 3]], w: &[[f64; 2]], c: &Vector3<f64>) -> [Lanes; 6] {
    with_avx2(|| upper_sums_loop(d, w, c))
}

/// The body of [`upper_sums`], inlined into each of its builds ([`with_avx2`]).
#[inline(always)]
fn upper_sums_loop(d: &[[Lanes; 3]], w: &[[f64; 2]], c: &Vector3<f64>) -> [Lanes; 6] {
    debug_assert_eq!(d.len(), w.len());
    let c = [c.x, c.y, c.z].map(Lanes::splat);
    let mut upper = [Lanes::default(); 6];
    for (d, &w) in d.iter().zip(w) {
        let w = Lanes(w);
        // Products first, then the sums in a loop of their own: written as six running sums
        // of products of d, the compiler pairs lanes of different entries and shuffles.
        let (x, y, z) = (d[0] - c[0], d[1] - c[1], d[2] - c[2]);
        let (wx, wy, wz) = (w * x, w * y, w * z);
        let terms = [wx * x, wy * x, wz * x, wy * y, wz * y, wz * z];
        for (u, t) in upper.iter_mut().zip(terms) {
            *u = *u + t;
        }
    }
    upper
}

/// The weights of the neighbours at squared distances `d2`, two a pair into `out`: that of
/// neighbour k within `r2` given by `weight(k, d²)`, one call each, and zero beyond `r2`
/// and for values not above zero (or NaN), as [`crate::Weight::weights_within`] writes
/// them. An odd count gets a zero lane.
pub(crate) fn weight_lanes_with(
    d2: &[f64],
    r2: f64,
    out: &mut Vec<[f64; 2]>,
    weight: impl Fn(usize, f64) -> f64,
) {
    let w = |k: usize| match d2.get(k) {
        Some(&d) if d <= r2 => {
            let v = weight(k, d);
            if v > 0.0 { v } else { 0.0 }
        }
        _ => 0.0,
    };
    out.clear();
    out.extend((0..d2.len().div_ceil(2)).map(|p| [w(2 * p), w(2 * p + 1)]));
}
