//! The samples of a fit in columns, and the sums of its normal equations (Eq. 2.3) over them.
//!
//! The samples' scaled coordinates x/h, y/h, f/h and weights θ are stored two samples side
//! by side ([`Pair`], structure of arrays two lanes wide: what one SSE2 register of the
//! x86-64 baseline holds), so that every sum runs over two samples at once. The sums are
//! organised by total degree, one pass over the samples each ([`SampleColumns::sums`]), so
//! that a pass keeps only a few running sums in registers: summing all 21 of a degree-2 fit
//! (15 moments, 6 right-hand sides) in one loop spills them to memory on SSE2's 16
//! registers and keeps the loop scalar. Degree 2 sums its last two rows (3 and 4) in one
//! pass. Each sum adds the even and the odd samples in two lanes, added at the end: the sum
//! order differs from a sequential one, so the results differ from it in the last bits.

use nalgebra::Vector3;
use pss_core::simd::with_avx2;

use super::lanes::Lanes;
use crate::basis::Degree;
use crate::domain::OffsetColumns;
use crate::frame::Frame;

/// Two samples' scaled coordinates x/h, y/h, heights f/h and weights θ, lane by lane.
#[derive(Clone, Copy, Debug, Default)]
struct Pair {
    x: Lanes,
    y: Lanes,
    f: Lanes,
    w: Lanes,
}

/// The samples of a fit in columns (see the module's documentation), with the buffers that
/// the sums pass from one total degree to the next. Kept in a projection's scratch and
/// refilled for each query, so that the hot path allocates nothing once it has grown.
///
/// A sample of weight not above zero (zero, negative or NaN) is stored as zeros, and counts
/// for nothing in any sum, as in Eq. 2.3 (θ = 0 beyond the neglect distance).
#[derive(Clone, Debug, Default)]
pub(crate) struct SampleColumns {
    pairs: Vec<Pair>,
    /// Samples stored; the second lane of the last pair is a zero sample when odd.
    len: usize,
    /// Samples of non-zero weight.
    live: usize,
    /// Row t − 1 and row t of the weighted monomials θxᵃyᵇ (a + b = t) of every pair, in
    /// the pass of total degree t ([`SampleColumns::sums`]).
    rows: [Vec<Row>; 2],
}

/// One pair's row of weighted monomials of one total degree t < 2m, in its first t + 1
/// entries (at most 8, for t = 7 of degree 4; row 2m is summed, not stored).
type Row = [Lanes; 2 * Degree::MAX];

impl SampleColumns {
    /// The samples at the offsets d_k = p_k − r − `shift` from the frame's origin q
    /// (`offsets` holds p_k − r, and q = r + `shift`), of weights `weights` (two a pair of
    /// `offsets`, or its own weights at r where `None`), replacing any held: coordinates
    /// (⟨u, d⟩, ⟨v, d⟩, ⟨n, d⟩)/h, computed with the axes scaled by 1/h.
    pub(crate) fn fill(
        &mut self,
        frame: &Frame<f64>,
        h: f64,
        offsets: &OffsetColumns,
        shift: &Vector3<f64>,
        weights: Option<&[[f64; 2]]>,
    ) {
        let inv_h = 1.0 / h;
        let axes = [frame.u, frame.v, frame.normal].map(|a| (a * inv_h).map(Lanes::splat));
        let s = shift.map(Lanes::splat);
        let weights = weights.unwrap_or(offsets.weights());
        debug_assert_eq!(weights.len(), offsets.pairs().len());
        let n = weights.len();
        if self.pairs.len() < n {
            self.pairs.resize(n, Pair::default());
        }
        self.pairs.truncate(n);
        let out = &mut self.pairs[..];
        let live = with_avx2(|| fill_pairs(out, offsets.pairs(), weights, &axes, &s));
        self.len = offsets.len();
        self.live = live;
    }

    /// Adds a sample of scaled coordinates (x/h, y/h, f/h) and weight `w`; one of weight
    /// not above zero counts for nothing, and is not stored.
    pub(super) fn push_scaled(&mut self, x: f64, y: f64, f: f64, w: f64) {
        if w.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return;
        }
        let lane = self.len % 2;
        if lane == 0 {
            self.pairs.push(Pair::default());
        }
        if let Some(pair) = self.pairs.last_mut() {
            pair.x.0[lane] = x;
            pair.y.0[lane] = y;
            pair.f.0[lane] = f;
            pair.w.0[lane] = w;
        }
        self.len += 1;
        self.live += 1;
    }

    /// The number of samples of non-zero weight.
    pub(crate) fn live(&self) -> usize {
        self.live
    }

    /// The sums of the scaled normal equations of degree m (Eq. 2.3): the `M` =
    /// (2m + 1)(2m + 2)/2 distinct moments Σ θ xᵃyᵇ (a + b ≤ 2m) and the `N` right-hand
    /// sides Σ θ f xᵃyᵇ (a + b ≤ m), in the order of [`crate::basis::EXPONENTS`] (by total
    /// degree, then by rising power of y), of the scaled coordinates.
    ///
    /// One pass over the samples per total degree t = 1 … 2m builds row t of the weighted
    /// monomials θxᵃyᵇ (a + b = t) from row t − 1, which the pass before stored, by one
    /// product each, θxᵃ⁻¹yᵇ·x and, for the last, θyᵗ⁻¹·y (the recurrence of
    /// [`crate::basis::monomials`], so that each term is the product of the same numbers in
    /// the same order as there), and sums the row (and, for t ≤ m, f times it) two samples
    /// at once. Each sum adds the even samples and the odd samples in two lanes, added at
    /// the end: a fixed order for a given sample order, so the same bits at any thread count.
    pub(super) fn sums<const N: usize, const M: usize>(
        &mut self,
        degree: Degree,
    ) -> ([f64; M], [f64; N]) {
        let m = degree.get();
        debug_assert_eq!(degree.coefficients(), N);
        debug_assert_eq!(M, (2 * m + 1) * (2 * m + 2) / 2);
        let mut moments = [0.0f64; M];
        let mut b = [0.0f64; N];
        let pairs = &self.pairs[..];
        if m == 0 {
            let (mut w, mut fw) = (Lanes::default(), Lanes::default());
            for p in pairs {
                w = w + p.w;
                fw = fw + p.f * p.w;
            }
            moments[0] = w.total();
            b[0] = fw.total();
            return (moments, b);
        }
        for rows in &mut self.rows {
            if rows.len() < pairs.len() {
                rows.resize(pairs.len(), Row::default());
            }
        }
        let [even, odd] = &mut self.rows;
        first_row(pairs, odd, &mut moments, &mut b);
        type Pass = fn(&[Pair], &[Row], Option<&mut [Row]>, bool, &mut [f64], &mut [f64]);
        const PASSES: [Pass; 2 * Degree::MAX - 1] = [
            row::<2, 3>,
            row::<3, 4>,
            row::<4, 5>,
            row::<5, 6>,
            row::<6, 7>,
            row::<7, 8>,
            row::<8, 9>,
        ];
        // Degree 2 sums its last two rows (3 and 4, 9 sums) in one pass, from row 2: few
        // enough to stay in registers, and row 3 is then neither stored nor read back.
        let last = if m == 2 { 2 * m - 2 } else { 2 * m };
        for (t, pass) in (2..=last).zip(PASSES) {
            // Row t − 1 is in `odd` for even t.
            let (prev, next) = if t % 2 == 0 {
                (&*odd, &mut *even)
            } else {
                (&*even, &mut *odd)
            };
            let next = (t < 2 * m).then_some(&mut next[..]);
            let base = t * (t + 1) / 2;
            let rhs = if t <= m { &mut b[base..] } else { &mut [][..] };
            pass(pairs, prev, next, t <= m, &mut moments[base..], rhs);
        }
        if m == 2 {
            // Row 2 is in `even`.
            let sums = last_rows::<3, 4, 5>(pairs, even);
            for (moment, sum) in moments[6..].iter_mut().zip(sums) {
                *moment = sum.total();
            }
        }
        (moments, b)
    }
}

/// The loop of [`SampleColumns::fill`], inlined into each of its builds ([`with_avx2`]):
/// each pair of samples' coordinates on `axes` (pre-scaled) of their offsets `d` less
/// `s`, and their weights, zero where the weight is not above zero. Returns the number of
/// samples of non-zero weight.
#[inline(always)]
fn fill_pairs(
    out: &mut [Pair],
    offsets: &[[Lanes; 3]],
    weights: &[[f64; 2]],
    axes: &[Vector3<Lanes>; 3],
    s: &Vector3<Lanes>,
) -> usize {
    // The count of non-zero weights in lanes too, in f64 (exact): a floating-point sum
    // keeps the compiler from vectorising the loop across pairs (which transposes every
    // pair), and its lanes then map onto the pairs' own.
    let mut count = Lanes::default();
    for (pair, (d, &w)) in out.iter_mut().zip(offsets.iter().zip(weights)) {
        let w = Lanes(w);
        let keep = w.positive();
        count = count + Lanes([1.0, 1.0]).keep(keep);
        let d = [d[0] - s.x, d[1] - s.y, d[2] - s.z];
        let dot = |a: &Vector3<Lanes>| (a.x * d[0] + a.y * d[1] + a.z * d[2]).keep(keep);
        *pair = Pair {
            x: dot(&axes[0]),
            y: dot(&axes[1]),
            f: dot(&axes[2]),
            w: w.keep(keep),
        };
    }
    count.total() as usize
}

/// Rows 0 and 1 of the weighted monomials: θ and (θx, θy); their sums and right-hand sides
/// go to `moments` and `b` (entries 0 to 2), row 1 to `next`.
fn first_row(pairs: &[Pair], next: &mut [Row], moments: &mut [f64], b: &mut [f64]) {
    let (sums, rhs) = first_row_loop(pairs, next);
    for j in 0..3 {
        moments[j] = sums[j].total();
        b[j] = rhs[j].total();
    }
}

/// The loop of [`first_row`], not inlined for the reason given at [`row_loop`].
#[inline(never)]
fn first_row_loop(pairs: &[Pair], next: &mut [Row]) -> ([Lanes; 3], [Lanes; 3]) {
    let mut sums = [Lanes::default(); 3];
    let mut rhs = [Lanes::default(); 3];
    for (p, n) in pairs.iter().zip(next) {
        let row = [p.w, p.w * p.x, p.w * p.y];
        for j in 0..3 {
            sums[j] = sums[j] + row[j];
            rhs[j] = rhs[j] + p.f * row[j];
        }
        n[0] = row[1];
        n[1] = row[2];
    }
    (sums, rhs)
}

/// The pass of total degree t = `P` (`Q` = t + 1 entries a row) of
/// [`SampleColumns::sums`]: row t from row t − 1 (`prev`, `P` lanes a pair); its sums go to
/// `moments[..Q]`, with `with_rhs` those of f times it to `b[..Q]`, and the row to `next`
/// where given (`Q` lanes a pair).
fn row<const P: usize, const Q: usize>(
    pairs: &[Pair],
    prev: &[Row],
    next: Option<&mut [Row]>,
    with_rhs: bool,
    moments: &mut [f64],
    b: &mut [f64],
) {
    let (sums, rhs) = if with_rhs {
        row_loop::<P, Q, true>(pairs, prev, next)
    } else {
        row_loop::<P, Q, false>(pairs, prev, next)
    };
    for j in 0..Q {
        moments[j] = sums[j].total();
        if with_rhs {
            b[j] = rhs[j].total();
        }
    }
}

/// The monomials of total degree t = `P` (`Q` = t + 1 of them) of a pair of samples from
/// those of degree t − 1 (`before`, `P` of them, rising in y): each times x, and the last
/// also times y.
#[inline(always)]
fn next_row<const P: usize, const Q: usize>(before: &[Lanes], p: &Pair) -> [Lanes; Q] {
    let mut row = [Lanes::default(); Q];
    for j in 0..P {
        row[j] = before[j] * p.x;
    }
    row[P] = before[P - 1] * p.y;
    row
}

/// The loop of [`row`]: its lane sums, with `RHS` those of f times the row. Not inlined:
/// returned through memory, the sums stay in vector registers across the loop, where
/// inlined into the lanes' final addition they were split into scalars every iteration.
#[inline(never)]
fn row_loop<const P: usize, const Q: usize, const RHS: bool>(
    pairs: &[Pair],
    prev: &[Row],
    next: Option<&mut [Row]>,
) -> ([Lanes; Q], [Lanes; Q]) {
    with_avx2(|| row_sums::<P, Q, RHS>(pairs, prev, next))
}

/// The body of [`row_loop`], inlined into each of its builds.
#[inline(always)]
fn row_sums<const P: usize, const Q: usize, const RHS: bool>(
    pairs: &[Pair],
    prev: &[Row],
    next: Option<&mut [Row]>,
) -> ([Lanes; Q], [Lanes; Q]) {
    let mut sums = [Lanes::default(); Q];
    let mut rhs = [Lanes::default(); Q];
    let mut step = |p: &Pair, before: &Row| {
        let row = next_row::<P, Q>(before, p);
        for j in 0..Q {
            sums[j] = sums[j] + row[j];
            if RHS {
                rhs[j] = rhs[j] + p.f * row[j];
            }
        }
        row
    };
    match next {
        Some(next) => {
            for ((p, before), n) in pairs.iter().zip(prev).zip(next) {
                n[..Q].copy_from_slice(&step(p, before));
            }
        }
        None => {
            for (p, before) in pairs.iter().zip(prev) {
                step(p, before);
            }
        }
    }
    (sums, rhs)
}

/// The sums of rows t and t + 1 (`Q` = t + 1 and `R` = t + 2 entries) from row t − 1
/// (`P` = t entries, in `prev`), in one pass and in the order of the moments (row t, then
/// row t + 1), each entry of both rows the product of [`row_loop`]; neither row is stored.
/// Not inlined, for the reason given at [`row_loop`].
#[inline(never)]
fn last_rows<const P: usize, const Q: usize, const R: usize>(
    pairs: &[Pair],
    prev: &[Row],
) -> [Lanes; 9] {
    with_avx2(|| last_row_sums::<P, Q, R>(pairs, prev))
}

/// The body of [`last_rows`], inlined into each of its builds.
#[inline(always)]
fn last_row_sums<const P: usize, const Q: usize, const R: usize>(
    pairs: &[Pair],
    prev: &[Row],
) -> [Lanes; 9] {
    debug_assert!(Q == P + 1 && R == Q + 1 && Q + R <= 9);
    let mut sums = [Lanes::default(); 9];
    for (p, before) in pairs.iter().zip(prev) {
        let row = next_row::<P, Q>(before, p);
        let next = next_row::<Q, R>(&row, p);
        for j in 0..Q {
            sums[j] = sums[j] + row[j];
        }
        for j in 0..R {
            sums[Q + j] = sums[Q + j] + next[j];
        }
    }
    sums
}
