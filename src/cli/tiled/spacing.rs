//! The exact default h of a tiled run: the same exact sum of the same per-point spacings
//! as the whole set's ([`pss_core::mean_spacing_with`]), taken tile by tile.

use pss_core::prelude::KdTreeIndex;
use pss_core::spatial::UniformGrid;
use pss_core::{BoundingBox, ExactSum, Neighbour, Point3, SpatialIndex};
use pss_mls::surface::SPACING_NEIGHBOURS;
use rayon::prelude::*;

use super::work::TileStore;

/// The exact default h: each point's mean distance to its nearest neighbours, from the
/// tile whose core holds it, summed exactly. A point's value is certain where its
/// neighbours lie within the halo (every point there is in the tile); the others (isolated
/// points) are found by a scan of the tiles within their neighbours' distance.
pub(super) fn exact_spacing<T: TileStore>(store: &T, count: usize) -> Result<f64, String> {
    let plan = store.plan();
    let k = SPACING_NEIGHBOURS;
    let halo2 = plan.halo() * plan.halo();
    let mut total = ExactSum::new();
    // (index, position, squared distance bound) of the uncertain points.
    let mut uncertain: Vec<(u64, Point3<f64>, f64)> = Vec::new();
    for tile in 0..plan.tiles().len() {
        let data = store.load(tile)?;
        // Per core point: the squared distance of its (k+1)-th nearest (infinite where it
        // has fewer) and its mean where that is certain.
        let of = |i: usize, buf: &[Neighbour<f64>]| {
            let bound = buf.last().map_or(f64::INFINITY, |nb| nb.dist2);
            let certain = buf.len() == k + 1 && bound <= halo2;
            let mean =
                certain.then(|| mean_distance(buf.iter().map(|nb| (nb.index, nb.dist2)), i, k));
            let bound = if buf.len() == k + 1 {
                bound
            } else {
                f64::INFINITY
            };
            (bound, mean)
        };
        // Asked cell by cell through a grid where one can be built (the sum is exact, so
        // the order does not show), else one at a time through a tree.
        let found: Vec<(usize, (f64, Option<f64>))> =
            match UniformGrid::for_knn(&data.positions, k + 1) {
                Ok(grid) => {
                    let found = grid.knn_of_own_points(
                        k + 1,
                        1,
                        |i, buf, out: &mut [Option<(f64, Option<f64>)>]| {
                            if data.core[i] {
                                out[0] = Some(of(i, buf));
                            }
                        },
                    );
                    grid.ids()
                        .iter()
                        .zip(found)
                        .filter_map(|(&i, f)| f.map(|f| (i, f)))
                        .collect()
                }
                Err(_) => {
                    let tree = KdTreeIndex::new(&data.positions);
                    (0..data.positions.len())
                        .into_par_iter()
                        .filter(|&i| data.core[i])
                        .map_init(Vec::new, |buf, i| {
                            tree.knn(&data.positions[i], k + 1, buf);
                            (i, of(i, buf))
                        })
                        .collect()
                }
            };
        for (i, f) in found {
            match f {
                (_, Some(mean)) => {
                    total.add(mean);
                }
                (bound, None) => uncertain.push((data.indices[i], data.positions[i], bound)),
            }
        }
    }
    for mean in uncertain_spacings(store, &uncertain, k)? {
        total.add(mean);
    }
    Ok(total.value() / count as f64)
}

/// The mean of the first `k` distances of `neighbours` (sorted by distance) other than
/// point `me`'s own: as [`pss_core::mean_spacing_with`] takes them.
fn mean_distance(neighbours: impl Iterator<Item = (usize, f64)>, me: usize, k: usize) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (_, d2) in neighbours.filter(|&(j, _)| j != me).take(k) {
        sum += d2.sqrt();
        n += 1;
    }
    if n > 0 { sum / n as f64 } else { 0.0 }
}

/// The spacings of the uncertain points, by a scan of every tile's core within each one's
/// distance bound, keeping the k + 1 nearest by (squared distance, index).
fn uncertain_spacings<T: TileStore>(
    store: &T,
    uncertain: &[(u64, Point3<f64>, f64)],
    k: usize,
) -> Result<Vec<f64>, String> {
    if uncertain.is_empty() {
        return Ok(Vec::new());
    }
    let mut nearest: Vec<Vec<(f64, u64)>> = vec![Vec::new(); uncertain.len()];
    for (tile, t) in store.plan().tiles().iter().enumerate() {
        let wanted: Vec<usize> = (0..uncertain.len())
            .filter(|&u| box_distance2(&t.core, &uncertain[u].1) <= uncertain[u].2)
            .collect();
        if wanted.is_empty() {
            continue;
        }
        let data = store.load(tile)?;
        for &u in &wanted {
            let (_, q, bound) = uncertain[u];
            let list = &mut nearest[u];
            for (i, p) in data.positions.iter().enumerate() {
                let d2 = (p - q).norm_squared();
                if data.core[i] && d2 <= bound {
                    list.push((d2, data.indices[i]));
                }
            }
            list.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            list.truncate(k + 1);
        }
    }
    Ok(uncertain
        .iter()
        .zip(&nearest)
        .map(|(&(me, _, _), list)| {
            mean_distance(list.iter().map(|&(d2, j)| (j as usize, d2)), me as usize, k)
        })
        .collect())
}

fn box_distance2(b: &BoundingBox<f64>, p: &Point3<f64>) -> f64 {
    (0..3)
        .map(|a| {
            let d = (b.min[a] - p[a]).max(p[a] - b.max[a]).max(0.0);
            d * d
        })
        .sum()
}
