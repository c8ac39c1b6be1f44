//! The thesis's uniform grid (section 2.2.4): cells of side 2·d_n, so that a query of radius
//! d_n touches at most 2×2×2 cells.

use super::cells::{
    Bounds, Cell, CellGeometry, CellKey, CellMap, CellStore, knn_query, radius_query,
};
use super::{Neighbour, SpatialIndex, search_reach, valid_point, valid_radius_query};
use crate::simd::with_avx2;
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
        let bounds = sort_by_cell(&mut keyed);
        let mut grid = UniformGrid {
            cell_size,
            geometry,
            points: keyed.iter().map(|&(_, i)| points[i]).collect(),
            ids: keyed.iter().map(|&(_, i)| i).collect(),
            cell_z: Vec::new(),
            cell_start: Vec::new(),
            rows: CellMap::default(),
            bounds,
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

    /// A grid for k-nearest queries ([`SpatialIndex::knn`]) of about `k` neighbours, with
    /// its cell size estimated from the points ([`knn_cell_size`]). The answers are those of
    /// any index (the shared order); the cell size decides only how many cells a query
    /// visits. Fails as [`Self::new`] does, or when no point is finite.
    pub fn for_knn(points: &[Point3<S>], k: usize) -> Result<Self, CoreError> {
        let size = knn_cell_size(points, k).ok_or(CoreError::InvalidParameter {
            name: "points",
            value: format!("{} points, none finite", points.len()),
            reason: "a grid needs at least one finite point",
        })?;
        Self::new(points, S::of_f64(size))
    }

    /// Calls `f` with each of the grid's own points (its index), its `k` nearest points
    /// (itself among them) as [`SpatialIndex::knn`] answers them (the same points in the
    /// same order, to the bit), and the point's `width` slots of the output, which holds
    /// the points in the grid's order ([`Self::ids`]). The points are taken cell by cell
    /// through a [`GridCursor`] per worker (rayon): a radius query of one cell side, which
    /// on a grid sized by [`Self::for_knn`] usually holds the `k` nearest, serves from the
    /// block the cursor holds; where it holds fewer, the point falls back to
    /// [`SpatialIndex::knn`]. Where the radius query holds at least `k` points, its first
    /// `k` (sorted by squared distance, then index) are the `k` nearest, since every other
    /// point lies farther than all of them.
    pub fn knn_of_own_points<O: Clone + Default + Send>(
        &self,
        k: usize,
        width: usize,
        f: impl Fn(usize, &[Neighbour<S>], &mut [O]) + Sync,
    ) -> Vec<O> {
        use rayon::prelude::*;
        const CHUNK: usize = 4096;
        let mut out = vec![O::default(); self.points.len() * width];
        if width == 0 {
            return out;
        }
        let reach = self.cell_size;
        out.par_chunks_mut(CHUNK * width)
            .zip(
                self.points
                    .par_chunks(CHUNK)
                    .zip(self.ids.par_chunks(CHUNK)),
            )
            .for_each_init(
                || (self.cursor(), Vec::new()),
                |(cursor, buf), (slots, (points, ids))| {
                    for ((p, &id), slots) in points.iter().zip(ids).zip(slots.chunks_mut(width)) {
                        cursor.radius(p, reach, buf);
                        if buf.len() >= k {
                            buf.truncate(k);
                        } else {
                            self.knn(p, k, buf);
                        }
                        f(id, buf, slots);
                    }
                },
            );
        out
    }

    /// The side of a cell.
    pub fn cell_size(&self) -> S {
        self.cell_size
    }

    /// Number of occupied cells.
    pub fn occupied_cells(&self) -> usize {
        self.cell_z.len()
    }

    /// The indices of the grid's points in its order: sorted by (cell, index), the
    /// order of [`Self::cell_key`] then the index (the non-finite points left out).
    pub fn ids(&self) -> &[usize] {
        &self.ids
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
            xs: Vec::new(),
            ys: Vec::new(),
            zs: Vec::new(),
            ids: Vec::new(),
            dist2: Vec::new(),
            hits: Vec::new(),
            kept: 0,
            keys: Vec::new(),
            bucket: Vec::new(),
            sorted: Vec::new(),
            sorted_keys: Vec::new(),
            counts: Vec::new(),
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

/// A cell size for k-nearest queries of about `k` neighbours: one whose occupied cells
/// hold about `0.75·k` points each, so that a query's 3×3×3 block of cells usually holds
/// its `k` nearest. Estimated from at most 2^16 of the points (every n-th): the occupied
/// cells are counted at halving sizes while the sample still fills them (at least 8
/// sampled points a cell), the set's dimension `d` is read from how the count grows
/// (clamped to 1..3: a curve, a surface, a volume), and the size is scaled by
/// `(target·occupied / n)^(1/d)`. `None` when no point is finite; a set of one point, or of
/// equal points, gets a size of 1.
pub fn knn_cell_size<S: Real>(points: &[Point3<S>], k: usize) -> Option<f64> {
    let finite: Vec<[f64; 3]> = points
        .iter()
        .filter(|p| valid_point(p))
        .map(|p| [p.x.as_f64(), p.y.as_f64(), p.z.as_f64()])
        .collect();
    let n = finite.len();
    if n == 0 {
        return None;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in &finite {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
    if !(extent > 0.0 && extent.is_finite()) {
        return Some(1.0);
    }
    let step = n.div_ceil(1 << 16);
    let sample: Vec<[f64; 3]> = finite.iter().step_by(step).copied().collect();
    let occupied = |size: f64| {
        let mut cells: Vec<[i64; 3]> = sample
            .iter()
            .map(|p| std::array::from_fn(|a| ((p[a] - lo[a]) / size).floor() as i64))
            .collect();
        cells.sort_unstable();
        cells.dedup();
        cells.len() as f64
    };
    let target = (0.75 * k.max(1) as f64).max(1.0);
    // The finest size considered: 2^-(MAX_HALVINGS + 2) of the extent, so that the grid's
    // cell coordinates stay far below its limit of 2^52 (a set of many equal points and a
    // few far ones fills no finer cell however small they get).
    const MAX_HALVINGS: usize = 40;
    let finest = extent / (4.0 * (1u64 << MAX_HALVINGS) as f64);
    let mut size = extent / 4.0;
    let mut occ = occupied(size);
    let mut dimension = 2.0;
    // Halve while the sample still fills the finer cells and they still hold more points
    // than the target.
    for _ in 0..MAX_HALVINGS {
        if n as f64 / occ <= target {
            break;
        }
        let finer = occupied(size / 2.0);
        if (sample.len() as f64) < 8.0 * finer {
            break;
        }
        dimension = (finer / occ).log2().clamp(1.0, 3.0);
        size /= 2.0;
        occ = finer;
    }
    let size = size * (target * occ / n as f64).powf(1.0 / dimension);
    Some(size.clamp(finest, extent))
}

/// The widest block a [`GridCursor`] holds around a cell, in cells each way.
const MAX_BLOCK: f64 = 8.0;

/// The most moves per hit that the insertion pass of a [`GridCursor`]'s bucket sort makes
/// (about the number of hits in one bucket): past it (many points at nearly one distance) a
/// comparison sort takes over, so a query never costs more than O(k log k) in its k
/// neighbours.
const MAX_BUCKET: usize = 32;

/// Radius queries into a [`UniformGrid`] that reuse their candidates from one query to the
/// next: the cursor holds a copy of the points of the block of cells around the cell of a
/// query that holds the query's ball wherever it lies in its cell (3 × 3 × 3 cells for cells
/// at least as large as the radius), as coordinate arrays, and answers every later query whose
/// search ball lies inside that block from them, without touching the grid. Queries taken cell
/// by cell (ordered by [`UniformGrid::cell_key`]) then cost one block gather per cell, and per
/// query one branch-free pass over the block's coordinates and a bucket sort of the result:
/// the batch path of the thesis's grid (section 2.2.4).
///
/// The results are those of [`SpatialIndex::radius`] to the bit (the same exact predicate,
/// the same (squared distance, index) order), whatever the queries before: the block only
/// proposes candidates, and it is used only when it holds the whole ball.
#[derive(Clone, Debug)]
pub struct GridCursor<'g, S: Real> {
    grid: &'g UniformGrid<S>,
    /// The block of cells held, inclusive.
    block: Option<(Cell, Cell)>,
    /// The coordinates of the block's points, one array an axis.
    xs: Vec<S>,
    ys: Vec<S>,
    zs: Vec<S>,
    /// The callers' indices of the block's points.
    ids: Vec<usize>,
    /// The squared distance of each held point to one query.
    dist2: Vec<S>,
    /// The positions in the block of one query's neighbours, in block order.
    hits: Vec<usize>,
    /// The number of hits of the last query, `hits[..kept]`: the buffer keeps its length
    /// from one query to the next, so that the compaction of [`Self::scan`] writes into it
    /// without clearing it first.
    kept: usize,
    /// The squared distance of each hit, in `f64`, in the order of `hits`.
    keys: Vec<f64>,
    /// The bucket of each hit in the bucket sort.
    bucket: Vec<usize>,
    /// The hits sorted by (squared distance, index).
    sorted: Vec<usize>,
    /// The squared distances of `sorted` while the insertion pass settles it.
    sorted_keys: Vec<f64>,
    /// Bucket starts of the bucket sort.
    counts: Vec<usize>,
}

/// The neighbours of one query of a [`GridCursor`], in the order of
/// [`SpatialIndex::radius`] ([`GridCursor::radius_view`]) or in [`CellOrder`]
/// ([`GridCursor::radius_view_in_cell_order`]).
#[derive(Clone, Copy, Debug)]
pub struct RadiusView<'c, 'g, S: Real> {
    cursor: &'c GridCursor<'g, S>,
    /// The held positions of the neighbours, in the view's order.
    order: &'c [usize],
}

impl<S: Real> RadiusView<'_, '_, S> {
    /// The number of neighbours.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// The callers' indices of the neighbours, in order.
    pub fn indices(&self) -> impl ExactSizeIterator<Item = usize> + '_ {
        let ids = &self.cursor.ids;
        self.order.iter().map(move |&at| ids[at])
    }

    /// Where the neighbours are held, in order: positions in [`Self::held_coordinates`] and
    /// [`Self::held_indices`], for a caller that copies them out with its own loop.
    pub fn order(&self) -> &[usize] {
        self.order
    }

    /// The coordinate arrays (x, y, z) of every point the cursor holds, neighbours or not.
    pub fn held_coordinates(&self) -> [&[S]; 3] {
        let c = self.cursor;
        [&c.xs, &c.ys, &c.zs]
    }

    /// The callers' indices of every point the cursor holds, neighbours or not.
    pub fn held_indices(&self) -> &[usize] {
        &self.cursor.ids
    }

    /// The neighbours' positions, in order.
    pub fn positions(&self) -> impl ExactSizeIterator<Item = Point3<S>> + '_ {
        let c = self.cursor;
        self.order
            .iter()
            .map(move |&at| Point3::new(c.xs[at], c.ys[at], c.zs[at]))
    }
}

/// The order of a [`UniformGrid`]'s points, as a key to sort by: the point's cell (x, then
/// y, then z, for cells of the grid's side), then its index. A [`GridCursor`] holds its
/// points in this order, so the neighbours it finds come in it without a sort
/// ([`GridCursor::radius_view_in_cell_order`]); a caller that gathers the same neighbours
/// another way (from a tree, say) sorts them by this key to sum them in the same order.
#[derive(Clone, Copy, Debug)]
pub struct CellOrder {
    geometry: CellGeometry,
}

impl CellOrder {
    /// The order of a grid of cells of side `cell_size` ([`UniformGrid::new`]); fails where
    /// the grid would.
    pub fn new<S: Real>(cell_size: S) -> Result<Self, CoreError> {
        Ok(CellOrder {
            geometry: CellGeometry::new(cell_size.as_f64())?,
        })
    }

    /// The key of the finite point `p` of index `index`: for a point of the grid, its
    /// cell there and its index.
    pub fn key<S: Real>(&self, p: &Point3<S>, index: usize) -> ([i64; 3], usize) {
        let c = |v: S| self.geometry.axis(v.as_f64());
        ([c(p.x), c(p.y), c(p.z)], index)
    }
}

impl<'g, S: Real> GridCursor<'g, S> {
    /// Writes into `out` every point within `radius` of `query`, sorted by (squared distance,
    /// index): [`SpatialIndex::radius`] of the grid.
    pub fn radius(&mut self, query: &Point3<S>, radius: S, out: &mut Vec<Neighbour<S>>) {
        out.clear();
        self.radius_with(query, radius, |n, _| out.push(n));
    }

    /// Calls `visit` with every point within `radius` of `query` and its position, in the
    /// order of [`Self::radius`]: the neighbours of [`SpatialIndex::radius`] with the
    /// coordinates the caller would otherwise look up by index.
    pub fn radius_with(
        &mut self,
        query: &Point3<S>,
        radius: S,
        mut visit: impl FnMut(Neighbour<S>, Point3<S>),
    ) {
        self.find(query, radius);
        self.sort(radius * radius);
        for &at in &self.sorted {
            let (index, dist2) = (self.ids[at], self.dist2[at]);
            visit(
                Neighbour { index, dist2 },
                Point3::new(self.xs[at], self.ys[at], self.zs[at]),
            );
        }
    }

    /// The points within `radius` of `query`, in the order of [`Self::radius`], as a view
    /// of the cursor's arrays: [`Self::radius_with`] for a caller that copies them out in
    /// bulk (one tight loop an array, where a visit per point interleaves them).
    pub fn radius_view(&mut self, query: &Point3<S>, radius: S) -> RadiusView<'_, 'g, S> {
        self.find(query, radius);
        self.sort(radius * radius);
        RadiusView {
            cursor: self,
            order: &self.sorted,
        }
    }

    /// The points within `radius` of `query` (those of [`Self::radius`]), in [`CellOrder`]
    /// of the grid instead of by distance: the order the cursor holds them in, with no
    /// sort, for a caller that needs a deterministic order but not that one.
    pub fn radius_view_in_cell_order(
        &mut self,
        query: &Point3<S>,
        radius: S,
    ) -> RadiusView<'_, 'g, S> {
        self.find(query, radius);
        RadiusView {
            cursor: self,
            order: &self.hits[..self.kept],
        }
    }

    /// Leaves in `hits[..kept]` the held positions of the points within `radius` of `query`, in
    /// [`CellOrder`] (for [`Self::sort`] to sort), refilling the block first where it does
    /// not hold the query's ball.
    fn find(&mut self, query: &Point3<S>, radius: S) {
        self.kept = 0;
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
            // The block of the cells within ⌈radius / cell⌉ of the query's cell, when it
            // holds the ball (always but within a rounding margin of a cell border: the
            // search reach exceeds the radius by ~10⁻¹⁵ relative, and ⌈reach / cell⌉ would
            // take a block of 5 × 5 × 5 cells for a radius of one cell); otherwise the cells
            // of the ball alone, or every point when those are more rows than points.
            let c = grid.cell_key(query).unwrap_or(a);
            let m = (radius.as_f64() / grid.cell_size.as_f64())
                .ceil()
                .clamp(1.0, MAX_BLOCK) as i64;
            let around = (
                c.map(|v| v.saturating_sub(m)),
                c.map(|v| v.saturating_add(m)),
            );
            let block = if inside(around) { around } else { (a, b) };
            let rows = (block.1[0] - block.0[0] + 1) as f64 * (block.1[1] - block.0[1] + 1) as f64;
            if rows > grid.points.len() as f64 {
                self.fill_all();
            } else {
                self.fill(block);
            }
        }
        self.scan(query, radius * radius);
    }

    /// Finds the held points with `dist2 <= r2` and writes their positions in the block,
    /// in block order, into `hits[..kept]`; `dist2` holds every held point's squared distance to `q`,
    /// `(p − q).norm_squared()` to the bit: (dx² + dy²) + dz². Two branch-free passes, each
    /// compiled for AVX2 where the CPU has it ([`with_avx2`]): the distances over the
    /// coordinate arrays (which vectorise), then a compaction of the positions within r²,
    /// four at a time ([`within`]).
    fn scan(&mut self, q: &Point3<S>, r2: S) {
        let n = self.ids.len();
        self.dist2.resize(n, S::zero());
        let held = [&self.xs[..], &self.ys[..], &self.zs[..]];
        let dist2 = &mut self.dist2[..n];
        if self.hits.len() < n {
            self.hits.resize(n, 0);
        }
        let hits = &mut self.hits[..n];
        with_avx2(|| squared_distances(held, q, dist2));
        self.kept = with_avx2(|| within(dist2, r2, hits));
    }

    /// Sorts the hits into `sorted` by (squared distance, index): a counting sort into
    /// 2·hits buckets of equal width in d² over [0, r²] (on a sampled surface the neighbours
    /// spread evenly in d², so buckets hold one or none), then an insertion pass that settles
    /// each bucket exactly. The bucket of a distance is monotone in it, so the buckets are
    /// already in order among themselves, and the insertion pass moves each hit only past
    /// the others of its bucket: linear time unless many hits share a bucket (many points at
    /// nearly one distance), where a comparison sort takes over once the pass has made
    /// [`MAX_BUCKET`] moves per hit, so a query never costs more than O(k log k).
    ///
    /// The distances are read once, widened to `f64` (exactly), and travel with the
    /// positions, so that the passes compare contiguous numbers rather than look them up. A
    /// squared distance is never negative, −0 or NaN (the hits passed `d² <= r²`), so on them
    /// the numeric order of `f64` is the order of the bits that [`super::sort_neighbours`]
    /// compares, and equal numbers are equal bits: ties go to the index.
    fn sort(&mut self, r2: S) {
        let kept = self.kept;
        let (dist2, ids) = (&self.dist2, &self.ids);
        let key = |&at: &usize| (dist2[at].as_f64().to_bits(), ids[at]);
        self.sorted.clear();
        let buckets = (2 * kept).max(1);
        let scale = buckets as f64 / r2.as_f64();
        if !(scale.is_finite() && scale > 0.0) {
            self.sorted.extend_from_slice(&self.hits[..kept]);
            self.sorted.sort_unstable_by_key(key);
            return;
        }
        // The bucket of d is d·scale, clamped to the last bucket and rounded to the nearest
        // integer by adding 2^52 (where the spacing of f64 is 1): each step is monotone and
        // the result lies in 0..buckets, for an addition where a conversion to an integer
        // would cost a range check.
        let last = (buckets - 1) as f64;
        const ROUND: f64 = (1u64 << 52) as f64;
        const MANTISSA: u64 = (1 << 52) - 1;
        let bucket_of = |d: f64| {
            let x = d * scale;
            let x = if x < last { x } else { last };
            ((x + ROUND).to_bits() & MANTISSA) as usize
        };
        self.keys.resize(kept, 0.0);
        self.bucket.resize(kept, 0);
        self.counts.clear();
        self.counts.resize(buckets + 1, 0);
        // Local slices keep the passes' pointers in registers.
        let (hits, keys, bucket) = (&self.hits[..kept], &mut self.keys[..], &mut self.bucket[..]);
        let counts = &mut self.counts[..];
        for ((&at, k), b) in hits.iter().zip(keys.iter_mut()).zip(bucket.iter_mut()) {
            *k = dist2[at].as_f64();
            *b = bucket_of(*k);
        }
        for &b in bucket.iter() {
            counts[b + 1] += 1;
        }
        let mut start = 0;
        for c in counts.iter_mut() {
            start += *c;
            *c = start;
        }
        self.sorted.resize(kept, 0);
        self.sorted_keys.resize(kept, 0.0);
        let (sorted, sorted_keys) = (&mut self.sorted[..], &mut self.sorted_keys[..]);
        for ((&at, &d), &b) in hits.iter().zip(keys.iter()).zip(bucket.iter()) {
            let slot = &mut counts[b];
            sorted[*slot] = at;
            sorted_keys[*slot] = d;
            *slot += 1;
        }
        let mut budget = MAX_BUCKET * kept;
        for i in 1..kept {
            let (at, d) = (sorted[i], sorted_keys[i]);
            let mut j = i;
            while j > 0
                && (d < sorted_keys[j - 1]
                    || (d == sorted_keys[j - 1] && ids[at] < ids[sorted[j - 1]]))
            {
                sorted[j] = sorted[j - 1];
                sorted_keys[j] = sorted_keys[j - 1];
                j -= 1;
            }
            sorted[j] = at;
            sorted_keys[j] = d;
            budget = budget.saturating_sub(i - j);
            if budget == 0 {
                sorted.sort_unstable_by_key(key);
                return;
            }
        }
    }

    /// Holds the points of the cells in `block` (clamped to the occupied ones).
    fn fill(&mut self, (lo, hi): (Cell, Cell)) {
        let grid = self.grid;
        self.clear();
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
                    self.hold(grid.cell_start[a], grid.cell_start[b]);
                }
            }
        }
        self.block = Some((lo, hi));
    }

    /// Holds every point of the grid.
    fn fill_all(&mut self) {
        self.clear();
        self.hold(0, self.grid.points.len());
        self.block = Some((self.grid.bounds.lo, self.grid.bounds.hi));
    }

    fn clear(&mut self) {
        self.xs.clear();
        self.ys.clear();
        self.zs.clear();
        self.ids.clear();
    }

    /// Appends the grid's points `start..end`.
    fn hold(&mut self, start: usize, end: usize) {
        let grid = self.grid;
        let points = &grid.points[start..end];
        self.xs.extend(points.iter().map(|p| p.x));
        self.ys.extend(points.iter().map(|p| p.y));
        self.zs.extend(points.iter().map(|p| p.z));
        self.ids.extend_from_slice(&grid.ids[start..end]);
    }
}

/// The squared distances of [`GridCursor::scan`]: those of the held coordinates `held`
/// (x, y, z) to `q` into `dist2` (of their length), inlined into each of its builds
/// ([`with_avx2`]).
#[inline(always)]
fn squared_distances<S: Real>(held: [&[S]; 3], q: &Point3<S>, dist2: &mut [S]) {
    let n = dist2.len();
    // An indexed loop over slices of one known length: no capacity checks, so the
    // distances vectorise.
    let [xs, ys, zs] = held.map(|c| &c[..n]);
    for i in 0..n {
        let (dx, dy, dz) = (xs[i] - q.x, ys[i] - q.y, zs[i] - q.z);
        dist2[i] = dx * dx + dy * dy + dz * dz;
    }
}

/// For each set of four candidates (bit k of the index set when candidate k is kept):
/// the positions among the four of those kept, first ([`PACKED_COUNTS`] of them).
static PACKED: [[usize; 4]; 16] = packed_positions().0;
/// The number of candidates kept of each set of four ([`PACKED`]).
static PACKED_COUNTS: [usize; 16] = packed_positions().1;

const fn packed_positions() -> ([[usize; 4]; 16], [usize; 16]) {
    let (mut positions, mut counts) = ([[0; 4]; 16], [0; 16]);
    let mut mask = 0;
    while mask < 16 {
        let mut k = 0;
        while k < 4 {
            if mask & (1 << k) != 0 {
                positions[mask][counts[mask]] = k;
                counts[mask] += 1;
            }
            k += 1;
        }
        mask += 1;
    }
    (positions, counts)
}

/// The positions `i` with `dist2[i] <= r2`, in order, into the front of `hits` (of the
/// length of `dist2`); returns their count. Branch-free, four candidates at a time: their
/// four comparisons make an index into [`PACKED`], whose four positions are all written
/// (those past the kept ones are overwritten by the next four, or lie past the count), so
/// that the count, the one value carried from one step to the next, moves once per four.
/// Inlined into each of [`GridCursor::scan`]'s builds ([`with_avx2`]).
#[inline(always)]
fn within<S: Real>(dist2: &[S], r2: S, hits: &mut [usize]) -> usize {
    let quads = dist2.chunks_exact(4);
    let rest = quads.remainder();
    let mut kept = 0;
    let mut start = 0;
    for d in quads {
        let mask = usize::from(d[0] <= r2)
            | usize::from(d[1] <= r2) << 1
            | usize::from(d[2] <= r2) << 2
            | usize::from(d[3] <= r2) << 3;
        // kept ≤ start, and start + 4 ≤ the length: the four slots are within `hits`.
        if let Some(slots) = hits.get_mut(kept..kept + 4) {
            for (slot, p) in slots.iter_mut().zip(PACKED[mask]) {
                *slot = start + p;
            }
        }
        kept += PACKED_COUNTS[mask];
        start += 4;
    }
    for &d in rest {
        hits[kept] = start;
        kept += usize::from(d <= r2);
        start += 1;
    }
    kept
}

/// Most cells of the cells' bounding box per point for which [`sort_by_cell`] counts into
/// the box's cells: its counts then take at most 8 bytes a point.
const DENSE_CELLS_PER_POINT: usize = 1;

/// Sorts `keyed` (built in index order) by (cell, index), the lexicographic order of the
/// pairs: where the bounding box of the cells has at most [`DENSE_CELLS_PER_POINT`] cells a
/// point, by a stable counting sort over the box's cells numbered in that order (x, then y,
/// then z), which keeps equal cells in index order, in linear time; otherwise by a
/// comparison sort. Returns that bounding box.
fn sort_by_cell(keyed: &mut Vec<(Cell, usize)>) -> Bounds {
    let mut bounds = Bounds::EMPTY;
    for (c, _) in keyed.iter() {
        bounds.include(c);
    }
    let span = |a: usize| (bounds.hi[a] as i128 - bounds.lo[a] as i128 + 1).max(0) as u128;
    let cells = span(0) * span(1) * span(2);
    let dense_limit = (keyed.len() * DENSE_CELLS_PER_POINT) as u128;
    if keyed.len() < 2 || cells > dense_limit {
        keyed.sort_unstable();
        return bounds;
    }
    let (ny, nz) = (span(1) as usize, span(2) as usize);
    let lo = bounds.lo;
    let number = |c: &Cell| {
        let offset = |a: usize| (c[a] - lo[a]) as usize;
        (offset(0) * ny + offset(1)) * nz + offset(2)
    };
    // starts[k + 1] counts cell k; the prefix sums then give each cell's first slot.
    let mut starts = vec![0usize; cells as usize + 1];
    for (c, _) in keyed.iter() {
        starts[number(c) + 1] += 1;
    }
    for k in 1..starts.len() {
        starts[k] += starts[k - 1];
    }
    let mut sorted = vec![([0i64; 3], 0usize); keyed.len()];
    for &(c, i) in keyed.iter() {
        let slot = &mut starts[number(&c)];
        sorted[*slot] = (c, i);
        *slot += 1;
    }
    *keyed = sorted;
    bounds
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The batch of every point's k nearest answers as one query at a time does, for
    /// cells that hold the k nearest and cells that do not (falling back), in both
    /// precisions, on points with exact ties (a lattice).
    #[test]
    fn own_points_knn_answers_as_single_queries() {
        fn check<S: Real>(points: &[Point3<S>], cell: f64, k: usize) {
            let grid = UniformGrid::new(points, S::of_f64(cell)).unwrap();
            // Each point's slots: its index, then its neighbours' (usize::MAX past them).
            let got = grid.knn_of_own_points(k, k + 1, |i, nbs, slots: &mut [usize]| {
                slots[0] = i;
                for (s, nb) in slots[1..].iter_mut().zip(nbs) {
                    *s = nb.index;
                }
                for s in &mut slots[1 + nbs.len()..] {
                    *s = usize::MAX;
                }
            });
            assert_eq!(got.len(), grid.len() * (k + 1));
            let mut want = Vec::new();
            for (row, &id) in got.chunks(k + 1).zip(grid.ids()) {
                assert_eq!(row[0], id);
                grid.knn(&points[id], k, &mut want);
                let found: Vec<usize> = row[1..]
                    .iter()
                    .copied()
                    .filter(|&j| j != usize::MAX)
                    .collect();
                let wanted: Vec<usize> = want.iter().map(|n| n.index).collect();
                assert_eq!(found, wanted, "point {id}, cell {cell}, k {k}");
            }
        }
        let lattice: Vec<Point3<f64>> = (0..20)
            .flat_map(|i| (0..20).map(move |j| Point3::new(i as f64, j as f64, 0.0)))
            .collect();
        let mut rng = 7u64;
        let mut next = || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let random: Vec<Point3<f64>> = (0..3000)
            .map(|_| Point3::new(next(), next(), 0.1 * next()))
            .collect();
        for k in [1, 7, 11, 40] {
            for cell in [0.5, 1.0, 3.0] {
                check(&lattice, cell, k);
            }
            for cell in [0.01, 0.05, 0.2] {
                check(&random, cell, k);
                let single: Vec<Point3<f32>> = random.iter().map(|p| p.cast::<f32>()).collect();
                check(&single, cell, k);
            }
        }
    }

    /// Points per occupied cell of a grid of `size` over `points`.
    fn fill(points: &[Point3<f64>], size: f64) -> f64 {
        let grid = UniformGrid::new(points, size).unwrap();
        points.len() as f64 / grid.occupied_cells() as f64
    }

    /// On a curve, a surface and a volume, sampled regularly and far more densely than the
    /// estimate's sample, the estimated cells hold about the target of 0.75·k points
    /// (within a factor of 2: the cells are not aligned with the samples); a set of one
    /// point, of equal points or of no finite point gets a size anyway (or `None`).
    #[test]
    fn knn_cells_hold_about_the_target_whatever_the_dimension() {
        let k = 12;
        let target = 0.75 * k as f64;
        let line: Vec<Point3<f64>> = (0..400_000)
            .map(|i| Point3::new(i as f64 * 1e-3, 0.5 * (i as f64 * 1e-4).sin(), 0.0))
            .collect();
        let plane: Vec<Point3<f64>> = (0..600)
            .flat_map(|i| (0..600).map(move |j| Point3::new(i as f64, j as f64, 0.1 * i as f64)))
            .collect();
        let volume: Vec<Point3<f64>> = (0..70)
            .flat_map(|i| {
                (0..70).flat_map(move |j| {
                    (0..70).map(move |l| Point3::new(i as f64, j as f64, l as f64))
                })
            })
            .collect();
        for (name, points) in [("line", &line), ("plane", &plane), ("volume", &volume)] {
            let size = knn_cell_size(points, k).unwrap();
            let got = fill(points, size);
            assert!(
                got > target / 2.0 && got < target * 2.0,
                "{name}: cells of {size} hold {got} points each, for a target of {target}"
            );
        }
        // Many equal points and a few far ones: no finer cell fills, however small; the
        // estimate ends, and a grid of its size can be built and answers.
        let mut clumped = vec![Point3::new(0.5, 0.5, 0.5); 100_000];
        clumped.extend([Point3::new(1e6, 0.0, 0.0), Point3::new(-1e6, 3.0, 0.0)]);
        let size = knn_cell_size(&clumped, k).unwrap();
        assert!(size > 0.0 && size <= 2e6, "{size}");
        let grid = UniformGrid::for_knn(&clumped, k).unwrap();
        let mut found = Vec::new();
        grid.knn(&clumped[100_000], k, &mut found);
        assert_eq!(found.len(), k);
        let one = [Point3::new(1.0, 2.0, 3.0)];
        assert_eq!(knn_cell_size(&one, k), Some(1.0));
        assert_eq!(knn_cell_size(&[one[0]; 5], k), Some(1.0));
        assert_eq!(knn_cell_size(&[Point3::new(f64::NAN, 0.0, 0.0)], k), None);
        assert!(UniformGrid::for_knn(&[Point3::new(f64::NAN, 0.0, 0.0)], k).is_err());
    }

    /// The four-at-a-time compaction keeps the positions a plain filter keeps, in order, for
    /// every length from empty to a few quads past the tail, on both sides of r² (ties, NaN
    /// and infinity included), in both precisions.
    #[test]
    fn within_keeps_what_a_filter_keeps() {
        use rand::{RngExt, SeedableRng};
        fn check<S: Real>(rng: &mut rand_chacha::ChaCha8Rng) {
            let r2 = S::of_f64(0.5);
            for n in 0..40 {
                let dist2: Vec<S> = (0..n)
                    .map(|_| match rng.random_range(0..10) {
                        0 => r2,
                        1 => S::of_f64(f64::NAN),
                        2 => S::of_f64(f64::INFINITY),
                        _ => S::of_f64(rng.random_range(0.0..1.0)),
                    })
                    .collect();
                let mut hits = vec![usize::MAX; n];
                let kept = within(&dist2, r2, &mut hits);
                let want: Vec<usize> = (0..n).filter(|&i| dist2[i] <= r2).collect();
                assert_eq!(&hits[..kept], &want[..], "{n} candidates");
            }
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        check::<f64>(&mut rng);
        check::<f32>(&mut rng);
    }

    /// The counting sort gives the comparison sort's order, on dense boxes (with many points
    /// a cell, negative cells and one axis flat) and on sparse ones, where it hands over.
    #[test]
    fn sort_by_cell_matches_the_comparison_sort() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut next = |m: i64| rng.random_range(0..m);
        for (n, extent) in [
            (0, 1),
            (1, 1),
            (2, 1),
            (500, 3),
            (5000, 8),
            (300, 1000),
            (40, 2),
        ] {
            let mut keyed: Vec<(Cell, usize)> = (0..n)
                .map(|i| {
                    let c = [next(extent) - extent / 2, next(extent) - 7, 0];
                    (c, i)
                })
                .collect();
            let mut want = keyed.clone();
            want.sort_unstable();
            sort_by_cell(&mut keyed);
            assert_eq!(keyed, want, "{n} points over {extent}");
        }
    }
}
