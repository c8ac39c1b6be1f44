//! The thesis's uniform grid (section 2.2.4): cells of side 2·d_n, so that a query of radius
//! d_n touches at most 2×2×2 cells.

use super::cells::{
    Bounds, Cell, CellGeometry, CellKey, CellMap, CellStore, knn_query, radius_query,
};
use super::{
    Neighbour, SpatialIndex, neighbour_order, search_reach, valid_point, valid_radius_query,
};
use crate::{CoreError, Point3, Real};

/// A regular grid over the points, in compressed rows: the points are stored sorted by cell
/// (x, then y, then z), so the cells of one row `(x, y, ·)` are contiguous, and so are their
/// points. A hash map from each occupied row to its cells, and per cell its `z` and its first
/// point, are all the structure there is: memory is one entry per point, per occupied cell
/// and per occupied row, whatever the extent of the set.
///
/// A radius query makes one lookup per row it touches (2×2 for the thesis's radius of half a
/// cell), a binary search of the row's few cells, and one linear pass over the points of the
/// cells in range. Any radius can be queried; one of many cells (a cell size much too small
/// for the radius) falls back to a scan of every point rather than of every cell.
///
/// k-nearest queries scan growing rings of cells until the k-th distance is certain.
#[derive(Clone, Debug)]
pub struct UniformGrid<S: Real> {
    cell_size: S,
    geometry: CellGeometry,
    /// The finite points, sorted by cell.
    points: Vec<Point3<S>>,
    /// `ids[i]` is the caller's index of `points[i]`.
    ids: Vec<usize>,
    /// Per occupied cell, in sorted order: its `z` coordinate.
    cell_z: Vec<i64>,
    /// Per occupied cell, the start of its points; one more entry, `points.len()`, at the end.
    cell_start: Vec<usize>,
    /// Occupied row `(x, y)` → its range in `cell_z`.
    rows: CellMap<2, (usize, usize)>,
    /// Bounds of the occupied cells.
    bounds: Bounds,
}

impl<S: Real> UniformGrid<S> {
    /// A grid of cells of side `cell_size` over a copy of `points`. Non-finite points are
    /// left out and never returned. Fails when `cell_size` is not positive and finite, or so
    /// small for the set's extent that a cell coordinate would exceed 2^52.
    pub fn new(points: &[Point3<S>], cell_size: S) -> Result<Self, CoreError> {
        let geometry = CellGeometry::new(cell_size.as_f64())?;
        let mut keyed: Vec<(Cell, usize)> = Vec::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            if valid_point(p) {
                keyed.push((geometry.cell_of(p).ok_or_else(|| geometry.too_far())?, i));
            }
        }
        keyed.sort_unstable();
        let mut grid = UniformGrid {
            cell_size,
            geometry,
            points: keyed.iter().map(|&(_, i)| points[i]).collect(),
            ids: keyed.iter().map(|&(_, i)| i).collect(),
            cell_z: Vec::new(),
            cell_start: Vec::new(),
            rows: CellMap::default(),
            bounds: Bounds::EMPTY,
        };
        let mut previous: Option<Cell> = None;
        let mut row_start = 0;
        for (i, &(c, _)) in keyed.iter().enumerate() {
            if previous == Some(c) {
                continue;
            }
            if let Some(p) = previous.filter(|p| p[..2] != c[..2]) {
                grid.rows
                    .insert(CellKey([p[0], p[1]]), (row_start, grid.cell_z.len()));
                row_start = grid.cell_z.len();
            }
            grid.cell_z.push(c[2]);
            grid.cell_start.push(i);
            grid.bounds.include(&c);
            previous = Some(c);
        }
        if let Some(p) = previous {
            grid.rows
                .insert(CellKey([p[0], p[1]]), (row_start, grid.cell_z.len()));
        }
        grid.cell_start.push(keyed.len());
        Ok(grid)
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
        self.cell_z.len()
    }

    /// The integer coordinates of the cell holding `p`, `None` for a point that is not
    /// finite: a key to order queries by, so that a [`GridCursor`] sees them cell by cell.
    pub fn cell_key(&self, p: &Point3<S>) -> Option<[i64; 3]> {
        valid_point(p).then(|| {
            let c = |v: S| self.geometry.axis(v.as_f64());
            [c(p.x), c(p.y), c(p.z)]
        })
    }

    /// A cursor for many radius queries into this grid.
    pub fn cursor(&self) -> GridCursor<'_, S> {
        GridCursor {
            grid: self,
            block: None,
            points: Vec::new(),
            keys: Vec::new(),
            dist2: Vec::new(),
        }
    }

    /// Appends the points `points[range]` that pass `dist2 <= r2`.
    fn scan_points(
        &self,
        q: &Point3<S>,
        start: usize,
        end: usize,
        r2: S,
        out: &mut Vec<Neighbour<S>>,
    ) {
        for (p, &index) in self.points[start..end].iter().zip(&self.ids[start..end]) {
            let dist2 = (p - q).norm_squared();
            if dist2 <= r2 {
                out.push(Neighbour { index, dist2 });
            }
        }
    }
}

impl<S: Real> CellStore<S> for UniformGrid<S> {
    fn geometry(&self) -> &CellGeometry {
        &self.geometry
    }

    fn bounds(&self) -> Bounds {
        self.bounds
    }

    fn scan_row(
        &self,
        q: &Point3<S>,
        x: i64,
        y: i64,
        z: (i64, i64),
        r2: S,
        out: &mut Vec<Neighbour<S>>,
    ) {
        let Some(&(first, end)) = self.rows.get(&CellKey([x, y])) else {
            return;
        };
        let cells = &self.cell_z[first..end];
        let a = first + cells.partition_point(|&c| c < z.0);
        let b = first + cells.partition_point(|&c| c <= z.1);
        if a < b {
            self.scan_points(q, self.cell_start[a], self.cell_start[b], r2, out);
        }
    }

    fn row_cost(&self, _z: (i64, i64)) -> f64 {
        1.0
    }

    fn scan_all(&self, q: &Point3<S>, r2: S, out: &mut Vec<Neighbour<S>>) {
        self.scan_points(q, 0, self.points.len(), r2, out);
    }

    fn scan_all_cost(&self) -> f64 {
        self.points.len() as f64
    }
}

impl<S: Real> SpatialIndex<S> for UniformGrid<S> {
    fn len(&self) -> usize {
        self.points.len()
    }

    fn is_complete(&self) -> bool {
        true
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        radius_query(self, query, radius, out);
    }

    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>) {
        knn_query(self, query, k, out);
    }
}

/// The low bits of a [`GridCursor`]'s sort key that hold a point's position in its block.
const POSITION_MASK: u64 = 0xFFFF;

/// The widest block a [`GridCursor`] holds around a cell, in cells each way.
const MAX_BLOCK: f64 = 8.0;

/// Radius queries into a [`UniformGrid`] that reuse their candidates from one query to the
/// next: the cursor holds the points of the block of cells around the cell of a query that
/// holds the query's ball wherever it lies in its cell (3 × 3 × 3 cells for cells at least as
/// large as the radius), and answers every later query whose search ball lies inside that
/// block from them, without touching the grid. Queries taken cell by cell (ordered by
/// [`UniformGrid::cell_key`]) then cost one block gather per cell, and per query one
/// branch-free pass over the block's points and the sort of the result: the batch path of
/// the thesis's grid (section 2.2.4).
///
/// The results are those of [`SpatialIndex::radius`] to the bit (the same exact predicate,
/// the same (squared distance, index) order), whatever the queries before: the block only
/// proposes candidates, and it is used only when it holds the whole ball.
#[derive(Clone, Debug)]
pub struct GridCursor<'g, S: Real> {
    grid: &'g UniformGrid<S>,
    /// The block of cells held, inclusive.
    block: Option<(Cell, Cell)>,
    /// The points of the block with their callers' indices.
    points: Vec<(usize, Point3<S>)>,
    /// Sort keys of one query's neighbours.
    keys: Vec<u64>,
    /// The squared distance of each point of the block to the query.
    dist2: Vec<S>,
}

impl<S: Real> GridCursor<'_, S> {
    /// Writes into `out` every point within `radius` of `query`, sorted by (squared distance,
    /// index): [`SpatialIndex::radius`] of the grid.
    pub fn radius(&mut self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        if !valid_radius_query(query, radius) {
            return;
        }
        let grid = self.grid;
        let reach = search_reach(radius);
        let Some((a, b)) = grid.geometry.ball(query, reach, &grid.bounds) else {
            return;
        };
        let inside = |(lo, hi): (Cell, Cell)| (0..3).all(|k| lo[k] <= a[k] && b[k] <= hi[k]);
        if !self.block.is_some_and(inside) {
            // The block of the cells within ⌈reach / cell⌉ of the query's cell, when it holds
            // the ball (always, up to rounding at a cell border); otherwise the cells of the
            // ball alone, or the plain query when those are many.
            let c = grid.cell_key(query).unwrap_or(a);
            let m = (reach / grid.cell_size.as_f64()).ceil().min(MAX_BLOCK) as i64;
            let around = (
                c.map(|v| v.saturating_sub(m)),
                c.map(|v| v.saturating_add(m)),
            );
            let block = if inside(around) { around } else { (a, b) };
            let rows = (block.1[0] - block.0[0] + 1) as f64 * (block.1[1] - block.0[1] + 1) as f64;
            if rows > grid.points.len() as f64 || !self.fill(block) {
                self.block = None;
                grid.radius(query, radius, out);
                return;
            }
        }
        // One integer key a candidate, written branch-free and kept by advancing past it: the
        // bits of its squared distance in f64 (which order as the value: a sum of squares is
        // never −0 nor NaN), less the lowest 16, over its position in the block. Sorting the
        // keys orders by distance up to those 16 bits; an insertion pass then settles the
        // near-ties exactly, in the shared order, in linear time when there are none.
        let r2 = radius * radius;
        let n = self.points.len();
        self.keys.resize(n, 0);
        self.dist2.resize(n, S::zero());
        let (keys, dist2s) = (&mut self.keys[..n], &mut self.dist2[..n]);
        let mut kept = 0;
        for (at, (&(_, p), d)) in self.points.iter().zip(dist2s.iter_mut()).enumerate() {
            let dist2 = (p - query).norm_squared();
            *d = dist2;
            keys[kept] = (dist2.as_f64().to_bits() & !POSITION_MASK) | at as u64;
            kept += usize::from(dist2 <= r2);
        }
        let keys = &mut keys[..kept];
        keys.sort_unstable();
        out.extend(keys.iter().map(|&k| {
            let at = (k & POSITION_MASK) as usize;
            Neighbour {
                index: self.points[at].0,
                dist2: self.dist2[at],
            }
        }));
        for i in 1..out.len() {
            let mut j = i;
            while j > 0 && neighbour_order(&out[j - 1], &out[j]) == std::cmp::Ordering::Greater {
                out.swap(j - 1, j);
                j -= 1;
            }
        }
    }

    /// Holds the points of the cells in `block` (clamped to the occupied ones); false, holding
    /// nothing, when they are more than a key's position field can number.
    fn fill(&mut self, (lo, hi): (Cell, Cell)) -> bool {
        let grid = self.grid;
        self.points.clear();
        let lo = [0, 1, 2].map(|k| lo[k].max(grid.bounds.lo[k]));
        let hi = [0, 1, 2].map(|k| hi[k].min(grid.bounds.hi[k]));
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                let Some(&(first, end)) = grid.rows.get(&CellKey([x, y])) else {
                    continue;
                };
                let cells = &grid.cell_z[first..end];
                let a = first + cells.partition_point(|&c| c < lo[2]);
                let b = first + cells.partition_point(|&c| c <= hi[2]);
                if a < b {
                    let (s, e) = (grid.cell_start[a], grid.cell_start[b]);
                    let ids = grid.ids[s..e].iter().copied();
                    self.points
                        .extend(ids.zip(grid.points[s..e].iter().copied()));
                }
            }
        }
        if self.points.len() > POSITION_MASK as usize {
            self.points.clear();
            return false;
        }
        self.block = Some((lo, hi));
        true
    }
}
