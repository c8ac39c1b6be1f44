//! The thesis's uniform grid (section 2.2.4): cells of side 2·d_n, so that a query of radius
//! d_n touches at most 2×2×2 cells.

use std::collections::HashMap;

use super::{Neighbour, SpatialIndex, sort_neighbours, valid_point, valid_radius_query};
use crate::{CoreError, Point3, Real};

/// Integer cell coordinates.
type Cell = [i64; 3];

/// A regular grid over the points. Points are stored sorted by cell, each occupied cell maps
/// to its range (compressed rows), so memory is one index per point plus one entry per
/// occupied cell, whatever the extent of the set.
///
/// Any radius can be queried; the grid is fastest when the radius is about half the cell
/// size, the thesis's choice. k-nearest queries grow a shell of cells until the k-th
/// distance is certain.
pub struct UniformGrid<S: Real> {
    cell_size: S,
    inv_cell: f64,
    points: Vec<Point3<S>>,
    /// Point indices sorted by cell.
    order: Vec<usize>,
    /// Occupied cell → range in `order`.
    cells: HashMap<Cell, (usize, usize)>,
    /// Bounds of the occupied cells, to stop k-nearest searches.
    lo: Cell,
    hi: Cell,
    live: usize,
}

impl<S: Real> UniformGrid<S> {
    /// A grid of cells of side `cell_size` over a copy of `points`. Non-finite points are
    /// never returned. Fails when `cell_size` is not positive and finite, or so small for
    /// the set's extent that cell coordinates would overflow.
    pub fn new(points: &[Point3<S>], cell_size: S) -> Result<Self, CoreError> {
        let cs = cell_size.as_f64();
        if !(cs > 0.0 && cs.is_finite()) {
            return Err(CoreError::InvalidParameter {
                name: "cell size",
                value: cs.to_string(),
                reason: "must be positive and finite",
            });
        }
        let inv_cell = 1.0 / cs;
        let mut keyed: Vec<(Cell, usize)> = Vec::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            if !valid_point(p) {
                continue;
            }
            let c = cell_of(p, inv_cell).ok_or(CoreError::InvalidParameter {
                name: "cell size",
                value: cs.to_string(),
                reason: "too small for the extent of the points",
            })?;
            keyed.push((c, i));
        }
        keyed.sort_unstable();
        let mut cells = HashMap::new();
        let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
        let mut start = 0;
        while start < keyed.len() {
            let c = keyed[start].0;
            let mut end = start + 1;
            while end < keyed.len() && keyed[end].0 == c {
                end += 1;
            }
            cells.insert(c, (start, end));
            for a in 0..3 {
                lo[a] = lo[a].min(c[a]);
                hi[a] = hi[a].max(c[a]);
            }
            start = end;
        }
        Ok(UniformGrid {
            cell_size,
            inv_cell,
            points: points.to_vec(),
            live: keyed.len(),
            order: keyed.into_iter().map(|(_, i)| i).collect(),
            cells,
            lo,
            hi,
        })
    }

    /// The thesis's grid for an MLS neglect distance `d_n`: cells of side `2·d_n`.
    pub fn for_neglect_distance(points: &[Point3<S>], neglect: S) -> Result<Self, CoreError> {
        Self::new(points, neglect + neglect)
    }

    /// The side of a cell.
    pub fn cell_size(&self) -> S {
        self.cell_size
    }

    /// Number of occupied cells.
    pub fn occupied_cells(&self) -> usize {
        self.cells.len()
    }

    /// Appends the points of the cells in `[a, b]` (inclusive, per axis) that pass the exact
    /// predicate `dist2 <= r2`.
    fn scan(&self, q: &Point3<S>, a: Cell, b: Cell, r2: S, out: &mut Vec<Neighbour<S>>) {
        for x in a[0]..=b[0] {
            for y in a[1]..=b[1] {
                for z in a[2]..=b[2] {
                    if let Some(&(s, e)) = self.cells.get(&[x, y, z]) {
                        for &index in &self.order[s..e] {
                            let dist2 = (self.points[index] - q).norm_squared();
                            if dist2 <= r2 {
                                out.push(Neighbour { index, dist2 });
                            }
                        }
                    }
                }
            }
        }
    }

    /// The cell range covering the ball (q, r), clamped to the occupied bounds.
    fn cell_range(&self, q: &Point3<S>, r: f64) -> Option<(Cell, Cell)> {
        let mut a = [0i64; 3];
        let mut b = [0i64; 3];
        for ax in 0..3 {
            let c = q[ax].as_f64();
            let lo = ((c - r) * self.inv_cell).floor();
            let hi = ((c + r) * self.inv_cell).floor();
            a[ax] = clamp_cell(lo).max(self.lo[ax]);
            b[ax] = clamp_cell(hi).min(self.hi[ax]);
            if a[ax] > b[ax] {
                return None;
            }
        }
        Some((a, b))
    }
}

fn clamp_cell(v: f64) -> i64 {
    v.clamp(-(1i64 << 52) as f64, (1i64 << 52) as f64) as i64
}

fn cell_of<S: Real>(p: &Point3<S>, inv_cell: f64) -> Option<Cell> {
    let mut c = [0i64; 3];
    for a in 0..3 {
        let v = (p[a].as_f64() * inv_cell).floor();
        if v.abs() > (1i64 << 52) as f64 {
            return None;
        }
        c[a] = v as i64;
    }
    Some(c)
}

impl<S: Real> SpatialIndex<S> for UniformGrid<S> {
    fn len(&self) -> usize {
        self.live
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        if !valid_radius_query(query, radius) || self.live == 0 {
            return;
        }
        // The cell range is widened by a rounding margin; the exact predicate decides.
        let r = radius.as_f64() * (1.0 + 1e-9) + 1e-12 * self.cell_size.as_f64();
        if let Some((a, b)) = self.cell_range(query, r) {
            self.scan(query, a, b, radius * radius, out);
        }
        sort_neighbours(out);
    }

    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        if k == 0 || !valid_point(query) || self.live == 0 {
            return;
        }
        // Grow the search radius by one cell at a time until k points lie within it; the
        // k-th distance is then certain, since every closer point lies inside the ball.
        let cs = self.cell_size.as_f64();
        let mut r = cs;
        loop {
            self.radius(query, S::of_f64(r), out);
            let covers_all = self.cell_range(query, r).is_some_and(|(a, b)| {
                (0..3).all(|ax| a[ax] <= self.lo[ax] && b[ax] >= self.hi[ax])
            });
            if out.len() >= k || covers_all {
                if out.len() < k && !covers_all {
                    continue;
                }
                if covers_all && out.len() < k {
                    // The ball spans the occupied cells but not every point: take all.
                    let far = (0..3)
                        .map(|ax| {
                            let span = (self.hi[ax] - self.lo[ax] + 2) as f64 * cs;
                            span + (query[ax].as_f64() - self.lo[ax] as f64 * cs).abs()
                        })
                        .fold(0.0f64, |m, v| m + v * v)
                        .sqrt();
                    self.radius(query, S::of_f64(far), out);
                }
                out.truncate(k);
                return;
            }
            r *= 2.0;
        }
    }
}
