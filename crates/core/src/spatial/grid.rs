//! The thesis's uniform grid (section 2.2.4): cells of side 2·d_n, so that a query of radius
//! d_n touches at most 2×2×2 cells.

use super::cells::{
    Bounds, Cell, CellGeometry, CellKey, CellMap, CellStore, knn_query, radius_query,
};
use super::{Neighbour, SpatialIndex, valid_point};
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

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        radius_query(self, query, radius, out);
    }

    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>) {
        knn_query(self, query, k, out);
    }
}
