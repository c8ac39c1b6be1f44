//! A mutable index with insertion and removal, for resampling: down-sampling removes a point
//! and requeries its neighbours, up-sampling inserts projected points and queries them.
//!
//! It is a hashed uniform grid: a hash map from each occupied cell to the ids of its points.
//! Insertion and removal are O(1) (plus the few ids of one cell); queries are the grid's.
//! An R-tree (rstar) was the other candidate; the hashed grid was faster at queries, removal
//! and insertion alike (BENCHMARKS.md, "Spatial indexes"). Its one parameter, the cell size, is the caller's
//! (resampling knows its radius); ids are never reused, so they stay valid handles.

use super::cells::{Bounds, CellGeometry, CellKey, CellMap, CellStore, knn_query, radius_query};
use super::{Neighbour, SpatialIndex, valid_point};
use crate::{CoreError, Point3, Real};

/// A hashed uniform grid over a changing point set, addressed by stable ids.
///
/// Queries return ids (in [`Neighbour::index`]) with the semantics shared by every index
/// (see the [module documentation](super)), over the live points only.
///
/// ```
/// use pss_core::spatial::DynamicIndex;
/// use pss_core::{Point3, SpatialIndex};
///
/// let mut index = DynamicIndex::new(0.5).unwrap();
/// let a = index.insert(Point3::new(0.0, 0.0, 0.0)).unwrap();
/// let b = index.insert(Point3::new(0.1, 0.0, 0.0)).unwrap();
/// let mut out = Vec::new();
/// index.radius(&Point3::new(0.0, 0.0, 0.0), 0.2, &mut out);
/// assert_eq!(out.iter().map(|n| n.index).collect::<Vec<_>>(), [a, b]);
/// assert!(index.remove(a));
/// index.knn(&Point3::new(0.0, 0.0, 0.0), 5, &mut out);
/// assert_eq!(out.len(), 1);
/// assert_eq!(out[0].index, b);
/// ```
#[derive(Clone, Debug)]
pub struct DynamicIndex<S: Real> {
    cell_size: S,
    geometry: CellGeometry,
    /// Position of each id; `None` once removed.
    slots: Vec<Option<Point3<S>>>,
    /// Occupied cell → ids of its live points (never empty: an emptied cell is dropped).
    cells: CellMap<3, Vec<usize>>,
    /// A box holding every occupied cell: grown on insertion, not shrunk on removal.
    bounds: Bounds,
    live: usize,
}

impl<S: Real> DynamicIndex<S> {
    /// An empty index with cells of side `cell_size`: about twice the radius of the queries
    /// to come is a good choice (the thesis's grid). Fails when `cell_size` is not positive
    /// and finite.
    pub fn new(cell_size: S) -> Result<Self, CoreError> {
        Ok(DynamicIndex {
            cell_size,
            geometry: CellGeometry::new(cell_size.as_f64())?,
            slots: Vec::new(),
            cells: CellMap::default(),
            bounds: Bounds::EMPTY,
            live: 0,
        })
    }

    /// An index holding `points`, point `i` with id `i`. Fails as [`Self::new`] does, or on
    /// the first point that [`Self::insert`] rejects.
    pub fn from_points(points: &[Point3<S>], cell_size: S) -> Result<Self, CoreError> {
        let mut index = Self::new(cell_size)?;
        index.slots.reserve(points.len());
        for p in points {
            index.insert(*p)?;
        }
        Ok(index)
    }

    /// Adds a point and returns its id: the number of points inserted before it. Fails, and
    /// changes nothing, when the point is not finite or lies over 2^52 cells from the
    /// origin.
    pub fn insert(&mut self, point: Point3<S>) -> Result<usize, CoreError> {
        let id = self.slots.len();
        if !valid_point(&point) {
            return Err(CoreError::NonFinite {
                what: "position".to_string(),
                index: id,
            });
        }
        let cell = self
            .geometry
            .cell_of(&point)
            .ok_or_else(|| self.geometry.too_far())?;
        self.cells.entry(CellKey(cell)).or_default().push(id);
        self.bounds.include(&cell);
        self.slots.push(Some(point));
        self.live += 1;
        Ok(id)
    }

    /// Removes the point with this id; false when there is none (never inserted, or
    /// already removed).
    pub fn remove(&mut self, id: usize) -> bool {
        let Some(point) = self.slots.get_mut(id).and_then(Option::take) else {
            return false;
        };
        // Inserted points always have a cell, and their cell always lists them.
        if let Some(key) = self.geometry.cell_of(&point).map(CellKey) {
            if let Some(ids) = self.cells.get_mut(&key) {
                if let Some(at) = ids.iter().position(|&i| i == id) {
                    ids.swap_remove(at);
                }
                if ids.is_empty() {
                    self.cells.remove(&key);
                }
            }
        }
        self.live -= 1;
        true
    }

    /// The position of a live point.
    pub fn position(&self, id: usize) -> Option<Point3<S>> {
        self.slots.get(id).copied().flatten()
    }

    /// True when `id` names a live point.
    pub fn contains(&self, id: usize) -> bool {
        self.position(id).is_some()
    }

    /// The live points with their ids, in id order.
    pub fn iter(&self) -> impl Iterator<Item = (usize, Point3<S>)> + '_ {
        self.slots
            .iter()
            .enumerate()
            .filter_map(|(id, p)| p.map(|p| (id, p)))
    }

    /// One more than the largest id handed out so far (ids are never reused).
    pub fn id_bound(&self) -> usize {
        self.slots.len()
    }

    /// The side of a cell.
    pub fn cell_size(&self) -> S {
        self.cell_size
    }

    /// Number of occupied cells.
    pub fn occupied_cells(&self) -> usize {
        self.cells.len()
    }

    fn push_within(&self, q: &Point3<S>, id: usize, r2: S, out: &mut Vec<Neighbour<S>>) {
        if let Some(p) = self.slots[id] {
            let dist2 = (p - q).norm_squared();
            if dist2 <= r2 {
                out.push(Neighbour { index: id, dist2 });
            }
        }
    }
}

impl<S: Real> CellStore<S> for DynamicIndex<S> {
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
        for z in z.0..=z.1 {
            if let Some(ids) = self.cells.get(&CellKey([x, y, z])) {
                for &id in ids {
                    self.push_within(q, id, r2, out);
                }
            }
        }
    }

    fn row_cost(&self, z: (i64, i64)) -> f64 {
        (z.1 - z.0 + 1).max(0) as f64
    }

    fn scan_all(&self, q: &Point3<S>, r2: S, out: &mut Vec<Neighbour<S>>) {
        for id in 0..self.slots.len() {
            self.push_within(q, id, r2, out);
        }
    }

    fn scan_all_cost(&self) -> f64 {
        self.slots.len() as f64
    }
}

impl<S: Real> SpatialIndex<S> for DynamicIndex<S> {
    fn len(&self) -> usize {
        self.live
    }

    fn radius(&self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        radius_query(self, query, radius, out);
    }

    fn knn(&self, query: &Point3<S>, k: usize, out: &mut Vec<Neighbour<S>>) {
        knn_query(self, query, k, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::BruteForce;

    /// k-nearest queries on a jittered grid on a tilted plane (a surface through the cells,
    /// with many ties at equal distances in the unjittered half), for cell sizes from much
    /// smaller to much larger than the k-th distance: the query stops by the covered
    /// distance, by the last pass over the k-th distance's box, or by scanning every point,
    /// and always agrees with brute force to the bit.
    #[test]
    fn knn_agrees_with_brute_force_on_a_surface() {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut points = Vec::new();
        for i in 0..30 {
            for j in 0..30 {
                let (x, y) = (i as f64 * 0.1, j as f64 * 0.1);
                let jitter = if i < 15 { 0.0 } else { 0.03 * (next() - 0.5) };
                points.push(Point3::new(x + jitter, y, 0.3 * x + 0.2 * y));
            }
        }
        // Duplicates.
        points.extend_from_within(100..110);
        let brute = BruteForce::new(&points);
        let (mut got, mut want) = (Vec::new(), Vec::new());
        for cell in [0.02, 0.07, 0.15, 0.3, 0.6, 2.0] {
            let index = DynamicIndex::from_points(&points, cell).unwrap();
            for q in 0..60 {
                let query = if q % 3 == 0 {
                    points[(q * 37) % points.len()]
                } else {
                    Point3::new(next() * 3.4 - 0.2, next() * 3.4 - 0.2, next() * 1.6 - 0.1)
                };
                for k in [1, 4, 24, 25, 80] {
                    index.knn(&query, k, &mut got);
                    brute.knn(&query, k, &mut want);
                    assert_eq!(got, want, "cell {cell}, query {query:?}, k {k}");
                }
            }
        }
    }
}
