//! Cell arithmetic shared by [`UniformGrid`](super::UniformGrid) and
//! [`DynamicIndex`](super::DynamicIndex): cell coordinates, the cells a ball touches, a fast
//! hash for cell keys, and the two queries written once over a [`CellStore`].
//!
//! Cells are addressed by rows: a row is the column of cells `(x, y, z0..=z1)`. The grid
//! answers a whole row with one lookup (its cells are contiguous), the dynamic index with one
//! lookup per cell; the shared query code only asks for rows.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hash, Hasher};

use super::{
    Neighbour, dist2_lower, dist2_upper, keep_nearest, neighbour_key, search_reach,
    sort_neighbours, valid_point, valid_radius_query,
};
use crate::{CoreError, Point3, Real};

/// Integer cell coordinates.
pub(crate) type Cell = [i64; 3];

/// Largest cell coordinate magnitude: cell coordinates are exact integers in `f64` below it,
/// and products of three ranges stay far from overflowing the cost arithmetic.
const MAX_CELL: f64 = (1u64 << 52) as f64;

/// A cell key with a cheap hash. std's default SipHash is built against adversarial keys,
/// which cell coordinates are not; one multiply–rotate round per coordinate (FxHash's
/// scheme) is enough, and it has no random state. The grid makes one lookup per row, so
/// hashing is a small part of a query either way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct CellKey<const N: usize>(pub(crate) [i64; N]);

/// FxHash's multiplier (2^64 / golden ratio).
const HASH_MUL: u64 = 0x9E37_79B9_7F4A_7C15;

impl<const N: usize> Hash for CellKey<N> {
    fn hash<H: Hasher>(&self, state: &mut H) {
        let mut h = 0u64;
        for &c in &self.0 {
            h = (h.rotate_left(26) ^ c as u64).wrapping_mul(HASH_MUL);
        }
        state.write_u64(h);
    }
}

/// The hasher behind [`CellMap`]: it takes the one word that [`CellKey`] writes and folds
/// its well-mixed high half into the low bits that the table indexes by.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct CellHasher(u64);

impl Hasher for CellHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(b)).wrapping_mul(HASH_MUL);
        }
    }

    fn write_u64(&mut self, value: u64) {
        self.0 = (self.0 ^ value).wrapping_mul(HASH_MUL);
    }

    fn finish(&self) -> u64 {
        self.0 ^ (self.0 >> 32)
    }
}

/// A hash map from cell keys, with [`CellHasher`]. It is only ever looked up, never
/// iterated into results, so its order cannot leak into them.
pub(crate) type CellMap<const N: usize, V> = HashMap<CellKey<N>, V, BuildHasherDefault<CellHasher>>;

/// The box of occupied cells, inclusive; empty when `lo > hi` on an axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Bounds {
    pub(crate) lo: Cell,
    pub(crate) hi: Cell,
}

impl Bounds {
    /// The empty box.
    pub(crate) const EMPTY: Bounds = Bounds {
        lo: [i64::MAX; 3],
        hi: [i64::MIN; 3],
    };

    /// Grows the box to hold `c`.
    pub(crate) fn include(&mut self, c: &Cell) {
        for ((lo, hi), &v) in self.lo.iter_mut().zip(&mut self.hi).zip(c) {
            *lo = (*lo).min(v);
            *hi = (*hi).max(v);
        }
    }

    fn is_empty(&self) -> bool {
        (0..3).any(|a| self.lo[a] > self.hi[a])
    }
}

/// Cell size and the conversion from coordinates to cells.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CellGeometry {
    cell_size: f64,
    inv_cell: f64,
}

impl CellGeometry {
    /// Fails when `cell_size` is not positive and finite, or so small that its inverse
    /// overflows.
    pub(crate) fn new(cell_size: f64) -> Result<Self, CoreError> {
        let inv_cell = 1.0 / cell_size;
        if !(cell_size > 0.0 && cell_size.is_finite() && inv_cell.is_finite()) {
            return Err(CoreError::InvalidParameter {
                name: "cell size",
                value: format!("{cell_size:e}"),
                reason: "must be positive and finite, with a finite inverse",
            });
        }
        Ok(CellGeometry {
            cell_size,
            inv_cell,
        })
    }

    /// The error for a point too far from the origin, in cells, for this cell size.
    pub(crate) fn too_far(&self) -> CoreError {
        CoreError::InvalidParameter {
            name: "cell size",
            value: format!("{:e}", self.cell_size),
            reason: "too small for the extent of the points (over 2^52 cells from the origin)",
        }
    }

    /// The cell of a finite point; `None` when a cell coordinate would exceed 2^52.
    pub(crate) fn cell_of<S: Real>(&self, p: &Point3<S>) -> Option<Cell> {
        let mut c = [0i64; 3];
        for a in 0..3 {
            let x = p[a].as_f64() * self.inv_cell;
            // NaN fails this test too; within it the truncation is exact, and one step
            // down where it rounded up is the floor (a compare, where `f64::floor` is a
            // library call on the x86-64 baseline), as in `axis`.
            if x.abs().partial_cmp(&MAX_CELL) != Some(std::cmp::Ordering::Less) {
                return None;
            }
            let t = x as i64;
            let v = if t as f64 > x { t - 1 } else { t };
            if v.unsigned_abs() >= MAX_CELL as u64 {
                return None;
            }
            c[a] = v;
        }
        Some(c)
    }

    /// The cell coordinate of `v` on one axis, clamped to ±2^52 (for query points, which
    /// may lie anywhere). Rounding is monotone, so `u <= v` gives `axis(u) <= axis(v)`.
    pub(crate) fn axis(&self, v: f64) -> i64 {
        // floor(clamp(x)) = clamp(floor(x)) for integer bounds, and below 2^52 in magnitude
        // the truncation is exact, so one step down where it rounded up is the floor: a
        // compare where `f64::floor` is a library call on the x86-64 baseline (no SSE4.1).
        // A NaN stays NaN through the clamp and converts to 0, as before.
        let x = (v * self.inv_cell).clamp(-MAX_CELL, MAX_CELL);
        let t = x as i64;
        if t as f64 > x { t - 1 } else { t }
    }

    /// The cells, clamped to `bounds`, that hold every point within exact distance `reach`
    /// of `q`; `None` when that range is empty.
    pub(crate) fn ball<S: Real>(
        &self,
        q: &Point3<S>,
        reach: f64,
        bounds: &Bounds,
    ) -> Option<(Cell, Cell)> {
        let (mut a, mut b) = ([0i64; 3], [0i64; 3]);
        for ax in 0..3 {
            let c = q[ax].as_f64();
            // A point with |p - q| <= reach has p >= c - reach exactly, so by monotone
            // rounding its cell is at least the cell of the rounded c - reach.
            a[ax] = self.axis(c - reach).max(bounds.lo[ax]);
            b[ax] = self.axis(c + reach).min(bounds.hi[ax]);
            if a[ax] > b[ax] {
                return None;
            }
        }
        Some((a, b))
    }

    /// A lower bound on the exact distance from `q` (in cell `c0`) to any point in a cell
    /// outside the block of cells within Chebyshev distance `m` of `c0`. The cell of a
    /// point at coordinate `v` is `floor(v / cell)` up to a rounding of about `|v / cell|`
    /// ulps, hence the margin.
    fn covered(&self, q: &[f64; 3], c0: &Cell, m: i64) -> f64 {
        let cs = self.cell_size;
        let mut gap = f64::INFINITY;
        let mut far = 0.0f64;
        for a in 0..3 {
            let below = q[a] - (c0[a] - m) as f64 * cs;
            let above = (c0[a] + m + 1) as f64 * cs - q[a];
            gap = gap.min(below).min(above);
            far = far.max((c0[a].abs() + m + 2) as f64);
        }
        gap - 16.0 * f64::EPSILON * far * cs
    }
}

/// Points stored by cell, as the grid and the dynamic index hold them.
pub(crate) trait CellStore<S: Real> {
    /// The cell geometry.
    fn geometry(&self) -> &CellGeometry;

    /// A box holding every occupied cell.
    fn bounds(&self) -> Bounds;

    /// Appends every point of the cells `(x, y, z.0..=z.1)` with `dist2 <= r2`.
    fn scan_row(
        &self,
        q: &Point3<S>,
        x: i64,
        y: i64,
        z: (i64, i64),
        r2: S,
        out: &mut Vec<Neighbour<S>>,
    );

    /// What scanning `z.0..=z.1` of one row costs, in lookups.
    fn row_cost(&self, z: (i64, i64)) -> f64;

    /// Appends every point with `dist2 <= r2`, visiting the whole store.
    fn scan_all(&self, q: &Point3<S>, r2: S, out: &mut Vec<Neighbour<S>>);

    /// What [`Self::scan_all`] costs, in lookups (about one per point).
    fn scan_all_cost(&self) -> f64;
}

/// The radius query over a cell store, with the shared semantics.
pub(crate) fn radius_query<S: Real, C: CellStore<S>>(
    store: &C,
    query: &Point3<S>,
    radius: S,
    out: &mut Vec<Neighbour<S>>,
) {
    out.clear();
    if !valid_radius_query(query, radius) {
        return;
    }
    let r2 = radius * radius;
    let Some((a, b)) = store
        .geometry()
        .ball(query, search_reach(radius), &store.bounds())
    else {
        return;
    };
    let rows = (b[0] - a[0] + 1) as f64 * (b[1] - a[1] + 1) as f64;
    if rows * store.row_cost((a[2], b[2])) > store.scan_all_cost() {
        // A radius of many cells (a tiny cell size): visiting every point is cheaper.
        store.scan_all(query, r2, out);
    } else {
        for x in a[0]..=b[0] {
            for y in a[1]..=b[1] {
                store.scan_row(query, x, y, (a[2], b[2]), r2, out);
            }
        }
    }
    sort_neighbours(out);
}

/// The k-nearest query over a cell store, with the shared semantics.
///
/// It scans rings of cells around the query's cell, the ring `m` being the cells at
/// Chebyshev distance `m`, and stops once the k-th smallest distance found is below the
/// distance that the scanned block certainly covers, or the block covers every occupied
/// cell. Should the rings cost more lookups than visiting every point (a query far from a
/// sparse set, or a cell size far too small), it visits every point instead, so a query
/// never costs much more than brute force.
pub(crate) fn knn_query<S: Real, C: CellStore<S>>(
    store: &C,
    query: &Point3<S>,
    k: usize,
    out: &mut Vec<Neighbour<S>>,
) {
    out.clear();
    let bounds = store.bounds();
    if k == 0 || !valid_point(query) || bounds.is_empty() {
        return;
    }
    let geo = store.geometry();
    let everything = S::of_f64(f64::INFINITY);
    let q = [query.x.as_f64(), query.y.as_f64(), query.z.as_f64()];
    let c0 = [geo.axis(q[0]), geo.axis(q[1]), geo.axis(q[2])];
    // Rings closer than the occupied box are empty: start at the box.
    let mut m = (0..3)
        .map(|a| (bounds.lo[a] - c0[a]).max(c0[a] - bounds.hi[a]).max(0))
        .max()
        .unwrap_or(0);
    let budget = store.scan_all_cost();
    let mut spent = 0.0;
    loop {
        let ring = Ring::new(&c0, m, &bounds);
        let cost = ring.cost(store);
        if spent + cost > budget {
            out.clear();
            store.scan_all(query, everything, out);
            break;
        }
        spent += cost;
        ring.scan(store, query, everything, out);
        if ring.covers(&bounds) {
            break;
        }
        if out.len() >= k {
            out.select_nth_unstable_by_key(k - 1, neighbour_key);
            let kth = out[k - 1].dist2;
            let g = geo.covered(&q, &c0, m);
            if g > 0.0 && kth.as_f64() < dist2_lower::<S>(g * g) {
                // The selection put the k nearest first.
                out.truncate(k);
                break;
            }
            // The k nearest all have dist2 <= kth: the k found are nearer than the rest
            // found, and every point not yet scanned that could rank among them lies in the
            // box of cells about the ball of that squared distance. Where that box adds
            // fewer lookups than the next ring, scan its cells outside the block, for
            // points within that distance only, and stop.
            let rest = Outside::new(geo, query, kth, &c0, m, &bounds);
            let cost = rest.as_ref().map_or(0.0, |r| r.cost(store));
            if spent + cost <= budget && cost <= Ring::new(&c0, m + 1, &bounds).cost(store) {
                out.truncate(k);
                if let Some(rest) = rest {
                    rest.scan(store, query, kth, out);
                }
                break;
            }
        }
        m += 1;
    }
    keep_nearest(out, k);
}

/// The cells of the box about a ball that lie outside the block of cells within Chebyshev
/// distance `m` of `c0` (which a k-nearest query has scanned).
struct Outside {
    c0: Cell,
    m: i64,
    /// The box, clamped to the occupied box.
    lo: Cell,
    hi: Cell,
}

impl Outside {
    /// The box of every point whose squared distance from `q`, computed in `S`, is at most
    /// `d2` (exactly: within `√dist2_upper(d2)`), outside the block `c0 ± m`; `None` when
    /// the box is empty.
    fn new<S: Real>(
        geo: &CellGeometry,
        q: &Point3<S>,
        d2: S,
        c0: &Cell,
        m: i64,
        bounds: &Bounds,
    ) -> Option<Self> {
        let d2 = d2.as_f64();
        let reach = if d2.is_finite() {
            dist2_upper::<S>(d2).sqrt()
        } else {
            f64::INFINITY
        };
        let (lo, hi) = geo.ball(q, reach, bounds)?;
        Some(Outside { c0: *c0, m, lo, hi })
    }

    /// Calls `f` with each row `(x, y)` and its `z` range outside the block.
    fn rows(&self, mut f: impl FnMut(i64, i64, (i64, i64))) {
        let (z_lo, z_hi) = (
            self.c0[2].saturating_sub(self.m),
            self.c0[2].saturating_add(self.m),
        );
        for x in self.lo[0]..=self.hi[0] {
            for y in self.lo[1]..=self.hi[1] {
                let in_block = x.abs_diff(self.c0[0]) <= self.m as u64
                    && y.abs_diff(self.c0[1]) <= self.m as u64;
                if !in_block {
                    f(x, y, (self.lo[2], self.hi[2]));
                    continue;
                }
                if self.lo[2] < z_lo {
                    f(x, y, (self.lo[2], self.hi[2].min(z_lo - 1)));
                }
                if self.hi[2] > z_hi {
                    f(x, y, (self.lo[2].max(z_hi + 1), self.hi[2]));
                }
            }
        }
    }

    /// Lookups that [`Self::scan`] makes.
    fn cost<S: Real, C: CellStore<S>>(&self, store: &C) -> f64 {
        let mut cost = 0.0;
        self.rows(|_, _, z| cost += store.row_cost(z));
        cost
    }

    /// Appends the points of the cells outside the block with `dist2 <= r2`.
    fn scan<S: Real, C: CellStore<S>>(
        &self,
        store: &C,
        q: &Point3<S>,
        r2: S,
        out: &mut Vec<Neighbour<S>>,
    ) {
        self.rows(|x, y, z| store.scan_row(q, x, y, z, r2, out));
    }
}

/// One ring of cells, clamped to the occupied box: the rows of the block's `x, y` range,
/// each scanned over the block's full `z` range when it lies on the ring's `x, y` border, and
/// over its two end cells only otherwise.
struct Ring {
    c0: Cell,
    m: i64,
    /// The block `c0 ± m` clamped to the occupied box (possibly empty).
    lo: Cell,
    hi: Cell,
}

impl Ring {
    fn new(c0: &Cell, m: i64, bounds: &Bounds) -> Self {
        let mut lo = [0i64; 3];
        let mut hi = [0i64; 3];
        for a in 0..3 {
            lo[a] = c0[a].saturating_sub(m).max(bounds.lo[a]);
            hi[a] = c0[a].saturating_add(m).min(bounds.hi[a]);
        }
        Ring { c0: *c0, m, lo, hi }
    }

    fn is_empty(&self) -> bool {
        (0..3).any(|a| self.lo[a] > self.hi[a])
    }

    /// True when the block holds the whole occupied box.
    fn covers(&self, bounds: &Bounds) -> bool {
        (0..3).all(|a| {
            self.c0[a].saturating_sub(self.m) <= bounds.lo[a]
                && self.c0[a].saturating_add(self.m) >= bounds.hi[a]
        })
    }

    /// True when row `(x, y)` lies on the ring's border in `x, y`.
    fn on_border(&self, x: i64, y: i64) -> bool {
        (x - self.c0[0]).abs() == self.m || (y - self.c0[1]).abs() == self.m
    }

    /// The ring's two end cells in `z` that lie in the clamped block.
    fn z_ends(&self) -> impl Iterator<Item = i64> + '_ {
        let (z_lo, z_hi) = (self.c0[2] - self.m, self.c0[2] + self.m);
        [Some(z_lo), (self.m > 0).then_some(z_hi)]
            .into_iter()
            .flatten()
            .filter(|z| (self.lo[2]..=self.hi[2]).contains(z))
    }

    /// Lookups that [`Self::scan`] makes, counted by area rather than row by row.
    fn cost<S: Real, C: CellStore<S>>(&self, store: &C) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        let span = |lo: i64, hi: i64| (hi - lo + 1).max(0) as f64;
        let outer = span(self.lo[0], self.hi[0]) * span(self.lo[1], self.hi[1]);
        let inner = span(
            self.lo[0].max(self.c0[0] - self.m + 1),
            self.hi[0].min(self.c0[0] + self.m - 1),
        ) * span(
            self.lo[1].max(self.c0[1] - self.m + 1),
            self.hi[1].min(self.c0[1] + self.m - 1),
        );
        let ends: f64 = self.z_ends().map(|z| store.row_cost((z, z))).sum();
        (outer - inner) * store.row_cost((self.lo[2], self.hi[2])) + inner * ends
    }

    fn scan<S: Real, C: CellStore<S>>(
        &self,
        store: &C,
        q: &Point3<S>,
        r2: S,
        out: &mut Vec<Neighbour<S>>,
    ) {
        if self.is_empty() {
            return;
        }
        for x in self.lo[0]..=self.hi[0] {
            for y in self.lo[1]..=self.hi[1] {
                if self.on_border(x, y) {
                    store.scan_row(q, x, y, (self.lo[2], self.hi[2]), r2, out);
                } else {
                    for z in self.z_ends() {
                        store.scan_row(q, x, y, (z, z), r2, out);
                    }
                }
            }
        }
    }
}
