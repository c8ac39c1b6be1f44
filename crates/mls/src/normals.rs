//! Normals for clouds that have none: weighted-PCA estimation at every point, then a
//! consistent orientation by propagation over a minimum spanning tree of the
//! k-nearest-neighbour graph (Hoppe, DeRose, Duchamp, McDonald and Stuetzle, "Surface
//! reconstruction from unorganized points", SIGGRAPH 1992, section 3.3).
//!
//! The two steps are separate functions, so that either can be used alone:
//!
//! - [`pca_normals`]: the unoriented normal at each point, the eigenvector of the smallest
//!   eigenvalue of the weighted covariance of its neighbours ([`PcaPlane`], the covariance of
//!   Eq. 2.5 about the weighted centroid);
//! - [`orient_normals`]: flips normals so that neighbours agree, for normals from anywhere
//!   (PCA, or [`crate::Projection::normal`] of the MLS operator, whose sign follows a fixed
//!   per-point rule and is not consistent across the surface);
//! - [`estimate_normals`]: both, with the default radius of the cloud.
//!
//! Everything is deterministic: per-point work runs in parallel but depends on its point
//! alone, the graph's edges are sorted (in parallel) into a strict total order, and the
//! tree and the traversal are built serially in that order, so the bits are the same at
//! any thread count.
//!
//! ```
//! use pss_core::{Point3, prelude::KdTreeIndex};
//! use pss_mls::normals::{Orientation, estimate_normals};
//!
//! // A sphere of 2,000 points: every estimated normal points outwards.
//! let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
//! let points: Vec<Point3<f64>> = (0..2000)
//!     .map(|i| {
//!         let z = 1.0 - (2.0 * i as f64 + 1.0) / 2000.0;
//!         let rho = (1.0 - z * z).sqrt();
//!         let phi = golden * i as f64;
//!         Point3::new(rho * phi.cos(), rho * phi.sin(), z)
//!     })
//!     .collect();
//! let index = KdTreeIndex::new(&points);
//! let estimated = estimate_normals(&points, &index, None, Orientation::default())?;
//! assert!(estimated.normals.iter().zip(&points).all(|(n, p)| n.dot(&p.coords) > 0.0));
//! assert_eq!(estimated.orientation.map(|o| o.components), Some(1));
//! # Ok::<(), pss_mls::MlsError>(())
//! ```

use nalgebra::Vector3 as V3;
use pss_core::spatial::UniformGrid;
use pss_core::{Neighbour, Point3, Real, SpatialIndex, Vector3};
use rayon::prelude::*;

use crate::domain::{PcaPlane, QueryNeighbourhood, ReferenceDomain};
use crate::error::{MlsError, QueryPoint};
use crate::surface::default_radius;
use crate::weight::{Gaussian, Weight};

/// Neighbours per point of the orientation graph: k = 10, within the 8 to 15 that Hoppe et
/// al. recommend. Fewer break thin parts into pieces; more add edges across thin slabs.
pub const DEFAULT_ORIENTATION_NEIGHBOURS: usize = 10;

/// Nearest neighbours, equally weighted, from which [`pca_normals`] estimates the normal of
/// a point that has fewer than three neighbours within the weight's radius (an outlier, or
/// a sparse border).
pub const FALLBACK_NEIGHBOURS: usize = 10;

/// How [`estimate_normals`] orients the normals it estimates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Orientation {
    /// Each normal by itself, by the fixed sign rule of [`crate::domain::orient`] (largest
    /// component positive): the same plane always gets the same normal, but neighbours on a
    /// curved surface need not agree.
    Canonical,
    /// Hoppe's propagation over the minimum spanning tree of the symmetric k-nearest
    /// graph ([`orient_normals`]), with `k` neighbours per point.
    Mst {
        /// Neighbours per point of the graph ([`DEFAULT_ORIENTATION_NEIGHBOURS`]).
        k: usize,
    },
}

impl Default for Orientation {
    /// [`Orientation::Mst`] with [`DEFAULT_ORIENTATION_NEIGHBOURS`].
    fn default() -> Self {
        Orientation::Mst {
            k: DEFAULT_ORIENTATION_NEIGHBOURS,
        }
    }
}

/// What [`orient_normals`] did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OrientationReport {
    /// Connected components of the k-nearest graph, each oriented from its own seed.
    pub components: usize,
    /// The seed of each component not grown from fixed normals ([`orient_normals_from`]),
    /// in order of the components' smallest point index: the
    /// point of largest z among those with a normal (ties to the smaller index), whose
    /// normal is turned to +z.
    pub seeds: Vec<usize>,
    /// Normals whose sign was changed.
    pub flipped: usize,
    /// Points that had no normal and took their tree parent's.
    pub inherited: usize,
}

/// Normals with a consistent orientation, from [`orient_normals`].
#[derive(Clone, Debug, PartialEq)]
pub struct Oriented<S: Real> {
    /// One unit normal per point.
    pub normals: Vec<Vector3<S>>,
    /// How the orientation went.
    pub report: OrientationReport,
}

/// Normals from [`estimate_normals`].
#[derive(Clone, Debug, PartialEq)]
pub struct EstimatedNormals<S: Real> {
    /// One unit normal per point.
    pub normals: Vec<Vector3<S>>,
    /// The neglect radius of the Gaussian weight used (given or default).
    pub radius: S,
    /// Points estimated from their [`FALLBACK_NEIGHBOURS`] nearest, having had fewer than
    /// three neighbours within the radius.
    pub from_nearest: usize,
    /// The first point whose normal was undefined even from its nearest neighbours
    /// (duplicates or collinear points); with [`Orientation::Mst`] such points take their
    /// tree parent's normal, counted in [`OrientationReport::inherited`].
    pub first_undefined: Option<MlsError>,
    /// The orientation report, for [`Orientation::Mst`].
    pub orientation: Option<OrientationReport>,
}

/// The weight of the fallback: every one of the nearest neighbours counts the same.
struct Uniform;

impl<S: Real> Weight<S> for Uniform {
    fn h(&self) -> S {
        S::one()
    }
    fn radius(&self) -> S {
        S::of_f64(f64::INFINITY)
    }
    fn eval(&self, _d2: S, _index: usize) -> (S, S) {
        (S::one(), S::zero())
    }
}

/// Fails unless every point is finite and `index` is built over exactly `points`.
fn check_input<S: Real, I: SpatialIndex<S> + ?Sized>(
    points: &[Point3<S>],
    index: &I,
) -> Result<(), MlsError> {
    if let Some(i) = points
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite_value()))
    {
        return Err(MlsError::NonFinite {
            what: "data point",
            at: query(points, i),
        });
    }
    if index.len() != points.len() {
        return Err(MlsError::InvalidParameter {
            name: "spatial index",
            value: format!("{} points for {} points", index.len(), points.len()),
            reason: "must be built over exactly the points",
        });
    }
    Ok(())
}

/// The unoriented unit normal at every point: the smallest-eigenvalue eigenvector of the
/// covariance of its neighbours within `weight`'s radius, weighted by θ(‖p_j − p_i‖), about
/// their weighted centroid ([`PcaPlane`]; Eq. 2.5 with the centroid for r). Its sign
/// follows the fixed rule of [`crate::domain::orient`]; use [`orient_normals`] for a
/// consistent one.
///
/// A point with fewer than three neighbours of non-zero weight is estimated from its
/// [`FALLBACK_NEIGHBOURS`] nearest, equally weighted (the second value of each pair is
/// `true` then). A point whose neighbours do not define a plane either way (duplicates,
/// collinear points) gets the error, naming it. Parallel and deterministic.
///
/// `index` must be built over `points`; a non-finite point or a mismatched index fails the
/// whole call.
#[allow(clippy::type_complexity)]
pub fn pca_normals<S, I, W>(
    points: &[Point3<S>],
    index: &I,
    weight: &W,
) -> Result<Vec<Result<(Vector3<S>, bool), MlsError>>, MlsError>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S> + ?Sized,
{
    check_input(points, index)?;
    weight.check(points.len())?;
    let radius = weight.radius();
    let h = weight.h().as_f64();
    Ok(points
        .par_iter()
        .enumerate()
        .map_init(PcaScratch::default, |scratch, (i, p)| {
            index.radius(p, radius, &mut scratch.neighbours);
            match scratch.normal(points, i, weight, h, radius.as_f64()) {
                Err(MlsError::TooFewNeighbours { .. }) => {
                    index.knn(p, FALLBACK_NEIGHBOURS + 1, &mut scratch.neighbours);
                    scratch
                        .normal(points, i, &Uniform, 1.0, f64::INFINITY)
                        .map(|n| (n, true))
                }
                other => other.map(|n| (n, false)),
            }
        })
        .collect())
}

/// Buffers of one thread of [`pca_normals`].
#[derive(Default)]
struct PcaScratch<S: Real> {
    neighbours: Vec<Neighbour<S>>,
    offsets: Vec<V3<f64>>,
    indices: Vec<usize>,
}

impl<S: Real> PcaScratch<S> {
    /// The PCA normal of point `i` from the neighbours gathered in `self.neighbours`.
    fn normal<W: Weight<S> + ?Sized>(
        &mut self,
        points: &[Point3<S>],
        i: usize,
        weight: &W,
        h: f64,
        radius: f64,
    ) -> Result<Vector3<S>, MlsError> {
        let r = to_f64(&points[i].coords);
        self.offsets.clear();
        self.indices.clear();
        for nb in &self.neighbours {
            self.offsets.push(to_f64(&points[nb.index].coords) - r);
            self.indices.push(nb.index);
        }
        let hood = QueryNeighbourhood {
            at: query(points, i),
            offsets: &self.offsets,
            indices: &self.indices,
            hint: None,
            h,
            radius,
            covered: f64::INFINITY,
        };
        let plane = <PcaPlane as ReferenceDomain<S>>::find(&PcaPlane, &hood, weight)?;
        Ok(of_f64(&plane.normal))
    }
}

/// Orients `normals` consistently over the surface (Hoppe et al. 1992, section 3.3).
///
/// 1. The graph: an edge between i and j when either is among the other's `k` nearest
///    points (the symmetric k-nearest graph), of cost 1 − |n_i·n_j|, so that the tree
///    prefers to pass between nearly parallel normals, where the sign is unambiguous. A
///    point without a normal (`None`, zero or not finite) costs 1 on each of its edges.
/// 2. Its minimum spanning forest (Kruskal over the edges sorted in parallel), with ties in
///    cost broken by the edge's (smaller, larger) point index, so the forest is unique.
/// 3. In each connected component, a seed: the point of largest z with a normal (ties to
///    the smaller index), its normal turned to n_z ≥ 0, which is outward at the top of a
///    closed surface. From it, a breadth-first traversal of the tree turns each child's
///    normal to agree with its parent's (n_child·n_parent ≥ 0); a child without a normal
///    takes its parent's.
///
/// `index` must be built over `points`. Fails on a length mismatch, `k = 0`, a non-finite
/// point, or a component in which no point has a normal.
pub fn orient_normals<S, I>(
    points: &[Point3<S>],
    index: &I,
    normals: &[Option<Vector3<S>>],
    k: usize,
) -> Result<Oriented<S>, MlsError>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
{
    orient_normals_from(points, index, normals, k, None)
}

/// [`orient_normals`] where some normals are oriented already (`fixed[i]`, with a normal):
/// a component of the graph that holds any of them grows from all of them (breadth-first,
/// starting in index order) and keeps their signs; the others are seeded as in
/// [`orient_normals`]. For work in tiles: the points of a tile's seams, oriented with an
/// earlier tile, carry its orientation on.
pub fn orient_normals_from<S, I>(
    points: &[Point3<S>],
    index: &I,
    normals: &[Option<Vector3<S>>],
    k: usize,
    fixed: Option<&[bool]>,
) -> Result<Oriented<S>, MlsError>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
{
    check_input(points, index)?;
    if let Some(fixed) = fixed
        && fixed.len() != points.len()
    {
        return Err(MlsError::InvalidParameter {
            name: "fixed",
            value: format!("{} for {} points", fixed.len(), points.len()),
            reason: "must have one flag per point",
        });
    }
    if normals.len() != points.len() {
        return Err(MlsError::InvalidParameter {
            name: "normals",
            value: format!("{} for {} points", normals.len(), points.len()),
            reason: "must have one (optional) normal per point",
        });
    }
    if k == 0 {
        return Err(MlsError::InvalidParameter {
            name: "orientation neighbours k",
            value: k.to_string(),
            reason: "must be at least 1",
        });
    }
    if u32::try_from(points.len()).is_err() {
        return Err(MlsError::InvalidParameter {
            name: "point count",
            value: points.len().to_string(),
            reason: "orientation handles at most 2^32 − 1 points",
        });
    }
    let unit: Vec<Option<V3<f64>>> = normals
        .iter()
        .map(|n| {
            n.map(|n| to_f64(&n)).and_then(|n| {
                let len = n.norm();
                (len.is_finite() && len > 0.0).then(|| n / len)
            })
        })
        .collect();
    let tree = spanning_forest(points, index, &unit, k);
    let mut out: Vec<Option<V3<f64>>> = vec![None; points.len()];
    let mut report = OrientationReport {
        components: 0,
        seeds: Vec::new(),
        flipped: 0,
        inherited: 0,
    };
    let mut component = vec![usize::MAX; points.len()];
    let mut members = Vec::new();
    let mut queue = std::collections::VecDeque::new();
    for start in 0..points.len() {
        if component[start] != usize::MAX {
            continue;
        }
        // Collect the component of `start`.
        let c = report.components;
        report.components += 1;
        members.clear();
        component[start] = c;
        members.push(start);
        let mut head = 0;
        while head < members.len() {
            let v = members[head];
            head += 1;
            for &w in tree.neighbours(v) {
                if component[w] == usize::MAX {
                    component[w] = c;
                    members.push(w);
                }
            }
        }
        queue.clear();
        let mut held: Vec<usize> = members
            .iter()
            .copied()
            .filter(|&v| fixed.is_some_and(|f| f[v]) && unit[v].is_some())
            .collect();
        held.sort_unstable();
        for &v in &held {
            out[v] = unit[v];
            queue.push_back(v);
        }
        if !held.is_empty() {
            grow(&tree, &unit, &mut out, &mut queue, &mut report);
            continue;
        }
        let seed = members
            .iter()
            .copied()
            .filter(|&v| unit[v].is_some())
            .max_by(|&a, &b| {
                points[a]
                    .z
                    .as_f64()
                    .total_cmp(&points[b].z.as_f64())
                    .then(b.cmp(&a))
            })
            .ok_or_else(|| MlsError::InvalidParameter {
                name: "normals",
                value: format!(
                    "none among the {} points of the component of point {start}",
                    members.len()
                ),
                reason: "every connected component of the k-nearest graph needs a normal",
            })?;
        report.seeds.push(seed);
        let n = unit[seed].unwrap_or_else(V3::z);
        let oriented = if n.z < 0.0 { -n } else { n };
        if oriented != n {
            report.flipped += 1;
        }
        out[seed] = Some(oriented);
        queue.push_back(seed);
        grow(&tree, &unit, &mut out, &mut queue, &mut report);
    }
    Ok(Oriented {
        normals: out
            .into_iter()
            .map(|n| of_f64(&n.unwrap_or_else(V3::z)))
            .collect(),
        report,
    })
}

/// The breadth-first traversal of the tree from the points in `queue`: turns each child's
/// normal to agree with its parent's (n_child·n_parent ≥ 0); a child without a normal takes
/// its parent's.
fn grow(
    tree: &Forest,
    unit: &[Option<V3<f64>>],
    out: &mut [Option<V3<f64>>],
    queue: &mut std::collections::VecDeque<usize>,
    report: &mut OrientationReport,
) {
    while let Some(v) = queue.pop_front() {
        let parent = out[v].unwrap_or_else(V3::z);
        for &w in tree.neighbours(v) {
            if out[w].is_some() {
                continue;
            }
            out[w] = Some(match unit[w] {
                Some(n) if n.dot(&parent) < 0.0 => {
                    report.flipped += 1;
                    -n
                }
                Some(n) => n,
                None => {
                    report.inherited += 1;
                    parent
                }
            });
            queue.push_back(w);
        }
    }
}

/// A forest as adjacency lists in compressed rows, each row sorted.
struct Forest {
    offsets: Vec<usize>,
    targets: Vec<usize>,
}

impl Forest {
    fn neighbours(&self, v: usize) -> &[usize] {
        &self.targets[self.offsets[v]..self.offsets[v + 1]]
    }
}

/// Union–find over point indices, by size with path halving.
struct DisjointSets {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl DisjointSets {
    fn new(n: usize) -> Self {
        DisjointSets {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
        }
    }

    fn find(&mut self, mut v: u32) -> u32 {
        while self.parent[v as usize] != v {
            let grandparent = self.parent[self.parent[v as usize] as usize];
            self.parent[v as usize] = grandparent;
            v = grandparent;
        }
        v
    }

    /// Joins the sets of `a` and `b`; false where they were one already.
    fn union(&mut self, a: u32, b: u32) -> bool {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return false;
        }
        if self.size[a as usize] < self.size[b as usize] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
        true
    }
}

/// The minimum spanning forest of the symmetric k-nearest graph, edge cost 1 − |n_i·n_j|
/// with ties broken by the edge's point indices.
fn spanning_forest<S: Real, I: SpatialIndex<S> + ?Sized>(
    points: &[Point3<S>],
    index: &I,
    unit: &[Option<V3<f64>>],
    k: usize,
) -> Forest {
    let n = points.len();
    let nearest = NearestTable::new(points, index, k);
    // Each undirected edge once: from the smaller end, or from the larger where the
    // smaller does not list it. Packed as (cost bits, i, j) in one u128, whose integer
    // order is the order (cost, i, j) since costs are finite and non-negative. The point
    // count fits u32 (checked by the caller).
    let mut edges: Vec<u128> = (0..n)
        .into_par_iter()
        .with_min_len(1024)
        .flat_map_iter(|i| {
            let nearest = &nearest;
            nearest.of(i).iter().filter_map(move |&j| {
                let j = j as usize;
                (i < j || !nearest.of(j).contains(&(i as u32))).then(|| {
                    let (a, b) = (i.min(j), i.max(j));
                    let cost = match (unit[a], unit[b]) {
                        (Some(p), Some(q)) => (1.0 - p.dot(&q).abs()).max(0.0),
                        _ => 1.0,
                    };
                    (u128::from(cost.to_bits()) << 64) | ((a as u128) << 32) | b as u128
                })
            })
        })
        .collect();
    drop(nearest);
    edges.par_sort_unstable();
    // Kruskal: the edges in that strict total order, so the forest is unique; each edge
    // joining two trees of a union-find joins the forest, until n − 1 have.
    let mut sets = DisjointSets::new(n);
    let mut tree: Vec<(u32, u32)> = Vec::with_capacity(n.saturating_sub(1));
    for key in edges {
        let (i, j) = ((key >> 32) as u32, key as u32);
        if sets.union(i, j) {
            tree.push((i, j));
            if tree.len() + 1 == n {
                break;
            }
        }
    }
    drop(sets);
    // Compressed rows, each sorted.
    let mut offsets = vec![0usize; n + 1];
    for &(a, b) in &tree {
        offsets[a as usize + 1] += 1;
        offsets[b as usize + 1] += 1;
    }
    for v in 0..n {
        offsets[v + 1] += offsets[v];
    }
    let mut targets = vec![0usize; 2 * tree.len()];
    let mut next = offsets.clone();
    for &(a, b) in &tree {
        for (from, to) in [(a, b), (b, a)] {
            targets[next[from as usize]] = to as usize;
            next[from as usize] += 1;
        }
    }
    for v in 0..n {
        targets[offsets[v]..offsets[v + 1]].sort_unstable();
    }
    Forest { offsets, targets }
}

/// Each point's k nearest other points (fewer where the set has fewer), as rows of a
/// table padded with `u32::MAX`, the rows in locality order.
struct NearestTable {
    k: usize,
    rows: Vec<u32>,
    /// The row of each point.
    row_of: Vec<u32>,
}

impl NearestTable {
    /// Points per parallel task.
    const CHUNK: usize = 2048;

    fn new<S: Real, I: SpatialIndex<S> + ?Sized>(
        points: &[Point3<S>],
        index: &I,
        k: usize,
    ) -> Self {
        // A complete index answers as any index over the points would: a grid of the
        // table's own, asked cell by cell, answers the same faster.
        if index.is_complete()
            && let Ok(grid) = UniformGrid::for_knn(points, k + 1)
        {
            return Self::from_grid(points.len(), &grid, k);
        }
        // Asked in locality order, which keeps the index's memory warm between consecutive
        // queries; each row depends on its point alone.
        let order = pss_core::spatial::locality_order(points);
        let mut rows = vec![u32::MAX; order.len() * k];
        rows.par_chunks_mut(Self::CHUNK * k)
            .zip(order.par_chunks(Self::CHUNK))
            .for_each(|(rows, chunk)| {
                let mut buf: Vec<Neighbour<S>> = Vec::new();
                for (row, &i) in rows.chunks_mut(k).zip(chunk) {
                    index.knn(&points[i], k + 1, &mut buf);
                    let found = buf.iter().filter(|nb| nb.index != i).take(k);
                    for (slot, nb) in row.iter_mut().zip(found) {
                        *slot = nb.index as u32;
                    }
                }
            });
        let mut row_of = vec![0u32; order.len()];
        for (r, &i) in order.iter().enumerate() {
            row_of[i] = r as u32;
        }
        NearestTable { k, rows, row_of }
    }

    /// The table from the grid's batch of k-nearest queries
    /// ([`UniformGrid::knn_of_own_points`]), the rows in the grid's order; the points the
    /// grid leaves out (not finite) share one empty row at the end.
    fn from_grid<S: Real>(n: usize, grid: &UniformGrid<S>, k: usize) -> Self {
        let mut rows = grid.knn_of_own_points(k + 1, k, |i, found, row: &mut [u32]| {
            row.fill(u32::MAX);
            let found = found.iter().filter(|nb| nb.index != i).take(k);
            for (slot, nb) in row.iter_mut().zip(found) {
                *slot = nb.index as u32;
            }
        });
        let empty = grid.ids().len() as u32;
        rows.extend(std::iter::repeat_n(u32::MAX, k));
        let mut row_of = vec![empty; n];
        for (r, &i) in grid.ids().iter().enumerate() {
            row_of[i] = r as u32;
        }
        NearestTable { k, rows, row_of }
    }

    /// The listed neighbours of point `i`.
    fn of(&self, i: usize) -> &[u32] {
        let r = self.row_of[i] as usize;
        let row = &self.rows[r * self.k..(r + 1) * self.k];
        let len = row.iter().position(|&j| j == u32::MAX).unwrap_or(self.k);
        &row[..len]
    }
}

/// Estimates and orients a unit normal at every point: [`pca_normals`] with the Gaussian
/// weight whose neglect radius is `radius` (default: [`default_radius`], about 40
/// neighbours), then [`orient_normals`] for [`Orientation::Mst`].
///
/// Points whose normal is undefined even from their nearest neighbours take their tree
/// parent's normal under [`Orientation::Mst`] (reported in
/// [`EstimatedNormals::first_undefined`]); under [`Orientation::Canonical`] the first such
/// point's error is returned, and under [`Orientation::Mst`] too when no point has a
/// normal. `index` must be built over `points`.
pub fn estimate_normals<S, I>(
    points: &[Point3<S>],
    index: &I,
    radius: Option<S>,
    orientation: Orientation,
) -> Result<EstimatedNormals<S>, MlsError>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
{
    check_input(points, index)?;
    let radius = match radius {
        Some(r) => r,
        None => default_radius(points, index)?,
    };
    let weight = Gaussian::from_radius(radius)?;
    let estimated = pca_normals(points, index, &weight)?;
    let from_nearest = estimated
        .iter()
        .filter(|r| matches!(r, Ok((_, true))))
        .count();
    let first_undefined = estimated.iter().find_map(|r| r.as_ref().err()).cloned();
    let (normals, report) = match orientation {
        Orientation::Canonical => {
            if let Some(e) = first_undefined {
                return Err(e);
            }
            let normals = estimated
                .into_iter()
                .filter_map(|r| r.ok().map(|(n, _)| n))
                .collect();
            (normals, None)
        }
        Orientation::Mst { k } => {
            // With no normal anywhere there is nothing to propagate: the reason is the
            // points' own.
            if estimated.iter().all(Result::is_err)
                && let Some(e) = first_undefined
            {
                return Err(e);
            }
            let unoriented: Vec<Option<Vector3<S>>> = estimated
                .into_iter()
                .map(|r| r.ok().map(|(n, _)| n))
                .collect();
            let oriented = orient_normals(points, index, &unoriented, k)?;
            (oriented.normals, Some(oriented.report))
        }
    };
    Ok(EstimatedNormals {
        normals,
        radius,
        from_nearest,
        first_undefined,
        orientation: report,
    })
}

fn query<S: Real>(points: &[Point3<S>], i: usize) -> QueryPoint {
    QueryPoint {
        index: Some(i),
        position: to_f64(&points[i].coords).into(),
    }
}

fn to_f64<S: Real>(v: &Vector3<S>) -> V3<f64> {
    V3::new(v.x.as_f64(), v.y.as_f64(), v.z.as_f64())
}

fn of_f64<S: Real>(v: &V3<f64>) -> Vector3<S> {
    Vector3::new(S::of_f64(v.x), S::of_f64(v.y), S::of_f64(v.z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use pss_core::prelude::BruteForce;

    /// Two separate squares of a grid, the second above the first: two components.
    fn two_patches() -> Vec<Point3<f64>> {
        let mut pts = Vec::new();
        for (dz, dx) in [(0.0, 0.0), (5.0, 10.0)] {
            for i in 0..8 {
                for j in 0..8 {
                    pts.push(Point3::new(dx + i as f64 * 0.1, j as f64 * 0.1, dz));
                }
            }
        }
        pts
    }

    #[test]
    fn components_get_one_seed_each_and_missing_normals_are_inherited() {
        let pts = two_patches();
        let index = BruteForce::new(&pts);
        let mut normals: Vec<Option<Vector3<f64>>> = (0..pts.len())
            .map(|i| Some(Vector3::z() * if i % 3 == 0 { -1.0 } else { 1.0 }))
            .collect();
        normals[5] = None;
        normals[70] = Some(Vector3::zeros());
        let o = orient_normals(&pts, &index, &normals, 6).unwrap();
        assert_eq!(o.report.components, 2);
        assert_eq!(o.report.inherited, 2);
        assert!(o.normals.iter().all(|n| *n == Vector3::z()), "{o:?}");
        // Exactly the normals with i % 3 == 0 were flipped, the first seed's among them.
        let down = (0..pts.len()).filter(|i| i % 3 == 0).count();
        assert_eq!(o.report.flipped, down);
        // The seeds are the highest points of each patch, ties to the smaller index.
        assert_eq!(o.report.seeds, vec![0, 64]);
    }

    #[test]
    fn errors_name_their_cause() {
        let pts = two_patches();
        let index = BruteForce::new(&pts);
        let none = vec![None; pts.len()];
        let e = orient_normals(&pts, &index, &none, 6).unwrap_err();
        assert!(e.to_string().contains("component of point 0"), "{e}");
        let some = vec![Some(Vector3::z()); pts.len()];
        assert!(orient_normals(&pts, &index, &some, 0).is_err());
        assert!(orient_normals(&pts, &index, &some[1..], 6).is_err());
        let other = BruteForce::new(&pts[1..]);
        assert!(orient_normals(&pts, &other, &some, 6).is_err());
        let mut bad = pts.clone();
        bad[3].x = f64::NAN;
        let e = estimate_normals(&bad, &index, None, Orientation::default()).unwrap_err();
        assert!(matches!(e, MlsError::NonFinite { .. }), "{e}");
        let e = estimate_normals(
            &pts[..1],
            &BruteForce::new(&pts[..1]),
            None,
            Orientation::Canonical,
        );
        assert!(e.is_err());
    }

    #[test]
    fn sparse_points_fall_back_to_their_nearest_and_lines_are_undefined() {
        // A plane patch with one far outlier below it, and twelve collinear points far away.
        let mut pts: Vec<Point3<f64>> = (0..100)
            .map(|i| Point3::new((i % 10) as f64 * 0.1, (i / 10) as f64 * 0.1, 0.0))
            .collect();
        pts.push(Point3::new(0.5, 0.5, -3.0));
        let index = BruteForce::new(&pts);
        let r = estimate_normals(&pts, &index, Some(0.35), Orientation::default()).unwrap();
        assert_eq!(r.from_nearest, 1);
        assert!(r.first_undefined.is_none());
        assert!(r.normals[..100].iter().all(|n| (n.z - 1.0).abs() < 1e-12));
        for i in 0..12 {
            pts.push(Point3::new(50.0 + i as f64, 0.0, 0.0));
        }
        let index = BruteForce::new(&pts);
        let e = estimate_normals(&pts, &index, Some(0.35), Orientation::Canonical).unwrap_err();
        assert!(matches!(e, MlsError::DegenerateCovariance { .. }), "{e}");
        // The line is a component of its own with no normal: orientation cannot help.
        let e = estimate_normals(&pts, &index, Some(0.35), Orientation::default()).unwrap_err();
        assert!(e.to_string().contains("component of point 101"), "{e}");
    }
}
