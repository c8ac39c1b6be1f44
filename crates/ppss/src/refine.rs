//! The refinement operator (section 3.3.1): the points A that a level P gains.
//!
//! For each p_i of P, in order, the plane H_P(p_i) is sampled on a regular grid of spacing
//! ρ around its origin and the samples are lifted onto g_P(p_i). A sample a is kept when
//!
//! 1. no point of P, nor a sample kept before it, is closer than ρ, and
//! 2. it lies in the convex hull of the points of P within h of it, seen in the plane of
//!    H_P(p_i): no line through a has all of them on one side, i.e. the largest angular gap
//!    between them around a is below π.
//!
//! The grid's samples are visited nearest first. The visit is sequential (each kept sample
//! changes what follows); the local models come from the batch projection, in blocks. The
//! encoder and the decoder run exactly this code on exactly the same P, so they keep the
//! same samples.

use pss_core::prelude::KdTreeIndex;
use pss_core::{Neighbour, Point3, SpatialIndex};
use rayon::prelude::*;
use rustc_hash::FxHashMap;

use crate::error::PpssError;
use crate::surface::{BATCH, LocalModel, Recipe, local_models};

/// Grid steps on each side of p_i: the samples cover ±2ρ, about one spacing of P when ρ is
/// half of it.
const GRID_HALF_WIDTH: i32 = 2;

/// The parameters of one refinement: the sampling interval ρ and the neglect radius of the
/// surface S_P (whose h also bounds the hull test's neighbourhood).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelParams {
    /// ρ: the grid interval and the smallest distance between points.
    pub rho: f64,
    /// The neglect radius of the Gaussian weight of S_P.
    pub radius: f64,
    /// How far under ρ a distance may fall and still count as ρ in the spacing test (test
    /// 1), and how close to a line a point counts as on it in the hull test (test 2):
    /// [`spacing_slack`] from format version 2, 0 in version 1.
    pub slack: f64,
}

/// The spacing and hull tests' allowance at ρ = `rho` for points within `grid`'s cube: a
/// millionth of ρ, plus 64 ulps of the cube's largest coordinate.
///
/// Two samples of one grid that are ρ apart in the plane are ρ·√(1 + s²) apart once lifted
/// (s the polynomial's rise between them over ρ): more than ρ by about s²/2, which is below
/// 1e-8 where the surface is flat along the grid. The lifted positions are rounded to
/// their coordinates' ulps, 1.9e-9 at 1e7: without an allowance, whether such a sample
/// counts as closer than ρ turned on that rounding, and a file of points far from the
/// origin kept other samples than the same points at the origin (1 to 2 of 840 at the
/// second level of a unit-sized set at 1e7). The allowance is far above the rounding
/// and far below any spacing that matters (a millionth of ρ).
pub fn spacing_slack(rho: f64, grid: &crate::octree::Grid) -> f64 {
    let side = grid.cell * f64::from(1u32 << grid.depth.min(31));
    let largest = grid
        .min
        .iter()
        .map(|&m| m.abs().max((m + side).abs()))
        .fold(0.0, f64::max);
    1e-6 * rho + 64.0 * f64::EPSILON * largest
}

impl LevelParams {
    /// h of the weight of S_P: radius/2.63 (the Gaussian's neglect threshold of 10⁻³).
    pub fn h(&self) -> f64 {
        self.radius / (1e3f64).ln().sqrt()
    }
}

/// A kept sample: its position on g_P(p_i) and the index in P of the point p_i it came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// a = q + x·u + y·v + g(x, y)·n over H_P(p_i).
    pub position: Point3<f64>,
    /// i, where the sample came from p_i.
    pub parent: usize,
}

/// The grid offsets (in units of ρ) around a point, nearest first, the centre left out.
fn grid_offsets() -> Vec<(i32, i32)> {
    let w = GRID_HALF_WIDTH;
    let mut offsets: Vec<(i32, i32)> = (-w..=w)
        .flat_map(|a| (-w..=w).map(move |b| (a, b)))
        .filter(|&o| o != (0, 0))
        .collect();
    offsets.sort_by_key(|&(a, b)| (a * a + b * b, a, b));
    offsets
}

/// Points hashed into cubes of side ρ, for the spacing test: any point closer than ρ to x
/// lies in the 27 cubes around x's. Each cube holds the head of a list threaded through
/// the points (32 bytes a point and one map entry a cube, several times less than a vector
/// a cube). Keys are hashed with rustc's Fx hash: the test runs for every
/// grid sample, and SipHash's cost showed in the profile.
struct SpacingGrid {
    cell: f64,
    /// The squared distance under which a point counts as closer than the cell side:
    /// (ρ − slack)².
    closer2: f64,
    heads: FxHashMap<[i64; 3], u32>,
    /// Each point and the next in its cube's list (`u32::MAX` ends it).
    points: Vec<(Point3<f64>, u32)>,
}

impl SpacingGrid {
    /// An empty grid of cubes of side `cell`, with room for `capacity` points, whose test
    /// counts a point as closer than `cell` when it is closer than `cell − slack`.
    fn new(cell: f64, slack: f64, capacity: usize) -> Self {
        let mut heads = FxHashMap::default();
        heads.reserve(capacity);
        let closer = (cell - slack).max(0.0);
        SpacingGrid {
            cell,
            closer2: closer * closer,
            heads,
            points: Vec::with_capacity(capacity),
        }
    }

    fn key(&self, p: &Point3<f64>) -> [i64; 3] {
        let k = |c: f64| (c / self.cell).floor() as i64;
        [k(p.x), k(p.y), k(p.z)]
    }

    fn insert(&mut self, p: Point3<f64>) {
        let at = self.points.len() as u32;
        let head = self.heads.entry(self.key(&p)).or_insert(u32::MAX);
        self.points.push((p, *head));
        *head = at;
    }

    /// Whether a point of the cube `key` is closer than the cell side (less the slack) to
    /// `p`.
    fn cube_has_within(&self, key: &[i64; 3], p: &Point3<f64>) -> bool {
        let r2 = self.closer2;
        let mut at = self.heads.get(key).copied().unwrap_or(u32::MAX);
        while at != u32::MAX {
            let (q, next) = &self.points[at as usize];
            if (q - p).norm_squared() < r2 {
                return true;
            }
            at = *next;
        }
        false
    }

    /// Whether a point is closer than the cell side to `p`: its own cube first, where a
    /// near point most often is.
    fn has_within(&self, p: &Point3<f64>) -> bool {
        let [x, y, z] = self.key(p);
        if self.cube_has_within(&[x, y, z], p) {
            return true;
        }
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if (dx, dy, dz) != (0, 0, 0)
                        && self.cube_has_within(&[x + dx, y + dy, z + dz], p)
                    {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// Whether the origin lies strictly inside the convex hull of the 2-D offsets `dirs`: no
/// line through the origin has every offset on one side (or on it, or within `slack` of
/// it). Outside exactly when some offset d_j has every d_k to its left or within `slack`
/// of the line along it: cross(d_j, d_k) ≥ 0, or cross² ≤ slack²·|d_j|² (cross(d_j, d_k)
/// is |d_j| times d_k's signed distance from that line). Products and differences only,
/// so the answer is the same on every IEEE-754 machine (no libm). Fewer than three
/// offsets, or one at the origin, answer false.
///
/// The slack (format version 2, [`spacing_slack`]) matters where P's points are collinear
/// with the sample, as the base set's octree cell centres are on a plane: there the
/// rounding of positions far from the origin decided the side.
fn inside_hull(dirs: &[[f64; 2]], slack: f64) -> bool {
    if dirs.len() < 3 || dirs.iter().any(|d| d[0] == 0.0 && d[1] == 0.0) {
        return false;
    }
    let cross = |a: &[f64; 2], b: &[f64; 2]| a[0] * b[1] - a[1] * b[0];
    let s2 = slack * slack;
    !dirs.iter().any(|dj| {
        let reach = s2 * (dj[0] * dj[0] + dj[1] * dj[1]);
        dirs.iter().all(|dk| {
            let c = cross(dj, dk);
            c >= 0.0 || c * c <= reach
        })
    })
}

/// The samples that refine `level` (with `index` over it) under `params` (section 3.3.1).
/// The kept samples, in order; the visit stops once more than `limit` are kept (the
/// decoder's bound from the file's count).
///
/// The tests against P alone (spacing from P's points, the hull) do not depend on the
/// samples kept before, so they run in parallel for a block of points; the sequential
/// visit then tests each survivor against the samples kept so far only. The result is
/// that of the plain sequential visit.
pub fn refine(
    level: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    recipe: Recipe,
    params: &LevelParams,
    limit: usize,
) -> Result<Vec<Sample>, PpssError> {
    let rho = params.rho;
    let hull_radius = params.h();
    let offsets = grid_offsets();
    let mut from_level = SpacingGrid::new(rho, params.slack, level.len());
    for p in level {
        from_level.insert(*p);
    }
    let mut kept_grid = SpacingGrid::new(rho, params.slack, 0);
    let mut kept = Vec::new();
    for (block, chunk) in level.chunks(BATCH).enumerate() {
        let models = local_models(level, index, params.radius, recipe, chunk)?;
        // The samples of each point that pass the tests against P, in grid order.
        let survivors: Vec<Vec<Point3<f64>>> = models
            .par_iter()
            .map_init(
                || (Vec::new(), Vec::new()),
                |(found, dirs), model| {
                    let Some(model) = model else {
                        return Vec::new();
                    };
                    offsets
                        .iter()
                        .map(|&(a, b)| model.lift(f64::from(a) * rho, f64::from(b) * rho, 0.0))
                        .filter(|sample| {
                            sample.iter().all(|c| c.is_finite())
                                && !from_level.has_within(sample)
                                && in_local_hull(
                                    level,
                                    index,
                                    model,
                                    sample,
                                    (hull_radius, params.slack),
                                    found,
                                    dirs,
                                )
                        })
                        .collect()
                },
            )
            .collect();
        for (k, samples) in survivors.into_iter().enumerate() {
            let parent = block * BATCH + k;
            for sample in samples {
                if kept_grid.has_within(&sample) {
                    continue;
                }
                kept_grid.insert(sample);
                kept.push(Sample {
                    position: sample,
                    parent,
                });
                if kept.len() > limit {
                    return Ok(kept);
                }
            }
        }
    }
    Ok(kept)
}

/// Test 2 of [`refine`]: `sample` in the convex hull of the points of `level` within
/// `radius` of it, projected onto the tangent plane of `model`.
fn in_local_hull(
    level: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    model: &LocalModel,
    sample: &Point3<f64>,
    (radius, slack): (f64, f64),
    found: &mut Vec<Neighbour<f64>>,
    dirs: &mut Vec<[f64; 2]>,
) -> bool {
    index.radius(sample, radius, found);
    dirs.clear();
    dirs.extend(found.iter().map(|nb| {
        let d = level[nb.index] - sample;
        [model.frame.u.dot(&d), model.frame.v.dot(&d)]
    }));
    inside_hull(dirs, slack)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_test_by_angular_gap() {
        assert!(inside_hull(&[[1.0, 0.0], [-1.0, 1.0], [-1.0, -1.0]], 0.0));
        // All on one side of the line x = 0.5·y, and on the boundary.
        assert!(!inside_hull(&[[1.0, 0.0], [1.0, 1.0], [0.5, -1.0]], 0.0));
        assert!(!inside_hull(&[[1.0, 0.0], [-1.0, 0.0], [2.0, 0.0]], 0.0));
        assert!(!inside_hull(&[[1.0, 0.0], [-1.0, 0.0]], 0.0));
        assert!(inside_hull(
            &[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]],
            0.0
        ));
        // Within the slack of the line along [1, 0]: on it, so outside.
        let near = [[1.0, 0.0], [-1.0, -1e-9], [0.3, 1.0]];
        assert!(inside_hull(&near, 0.0));
        assert!(!inside_hull(&near, 1e-8));
    }

    #[test]
    fn grid_offsets_are_nearest_first_without_the_centre() {
        let o = grid_offsets();
        assert_eq!(o.len(), 24);
        assert!(!o.contains(&(0, 0)));
        assert!(
            o.windows(2)
                .all(|w| w[0].0.pow(2) + w[0].1.pow(2) <= w[1].0.pow(2) + w[1].1.pow(2))
        );
    }
}
