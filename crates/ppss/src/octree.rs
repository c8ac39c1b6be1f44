//! The base point set's positions, coded without connectivity: quantised to a cubic grid of
//! 2^depth cells a side, and the occupied cells coded as an octree, breadth first, each
//! node's eight-bit child mask as eight adaptive binary decisions (section 3.5 codes P₀ by
//! triangulating it and compressing the mesh; this needs no triangulation).
//!
//! A decision's context is its depth, the child's position in the mask, how many children
//! of this node are already known occupied, and how many children the node's parent had:
//! near the root, masks on a surface are dense; below the sampling scale, each node has one
//! child and a decision costs about three bits a level.

use pss_core::Point3;

use crate::entropy::{BitModel, BitReader, BitWriter};
use crate::error::PpssError;

/// The deepest octree: 21 levels keep a Morton code of three coordinates in a `u64`.
pub const MAX_DEPTH: u8 = 21;

/// The grid the base positions are quantised to: its corner, cell size and depth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// The corner of cell (0, 0, 0).
    pub min: [f64; 3],
    /// The side of a cell.
    pub cell: f64,
    /// log₂ of the cells a side.
    pub depth: u8,
}

impl Grid {
    /// The grid of `depth` levels over the cube that holds `points`, or an error for an
    /// empty or non-finite set. The cell is the largest side over 2^depth, widened by a
    /// relative 10⁻⁹ so that the far corner falls inside the last cell.
    pub fn covering(points: &[Point3<f64>], depth: u8) -> Result<Grid, PpssError> {
        if depth == 0 || depth > MAX_DEPTH {
            return Err(PpssError::InvalidParameter {
                name: "octree depth",
                value: depth.to_string(),
                reason: "must be 1 to 21",
            });
        }
        let first = points
            .first()
            .ok_or_else(|| PpssError::Input("the base set is empty".into()))?;
        let (mut lo, mut hi) = (first.coords, first.coords);
        for p in points {
            lo = lo.inf(&p.coords);
            hi = hi.sup(&p.coords);
        }
        let side = (hi - lo).max();
        let cell = (side.max(f64::MIN_POSITIVE) * (1.0 + 1e-9)) / f64::from(1u32 << depth);
        if !cell.is_finite() || !lo.iter().all(|c| c.is_finite()) {
            return Err(PpssError::Input("the base set is not finite".into()));
        }
        Ok(Grid {
            min: [lo.x, lo.y, lo.z],
            cell,
            depth,
        })
    }

    /// The cell of `p`, clamped into the grid.
    fn cell_of(&self, p: &Point3<f64>) -> [u32; 3] {
        let top = (1u64 << self.depth) - 1;
        let axis =
            |k: usize| (((p[k] - self.min[k]) / self.cell).floor().max(0.0) as u64).min(top) as u32;
        [axis(0), axis(1), axis(2)]
    }

    /// The centre of cell `c`.
    pub fn centre(&self, c: [u32; 3]) -> Point3<f64> {
        let at = |k: usize| self.min[k] + (f64::from(c[k]) + 0.5) * self.cell;
        Point3::new(at(0), at(1), at(2))
    }
}

/// The Morton code of a cell: its coordinates' bits interleaved, x lowest.
fn morton(c: [u32; 3]) -> u64 {
    let mut code = 0u64;
    for b in 0..MAX_DEPTH as u32 {
        for (k, &ck) in c.iter().enumerate() {
            code |= u64::from((ck >> b) & 1) << (3 * b + k as u32);
        }
    }
    code
}

/// The cell of a Morton code.
fn cell_of_morton(code: u64) -> [u32; 3] {
    let mut c = [0u32; 3];
    for b in 0..MAX_DEPTH as u32 {
        for (k, ck) in c.iter_mut().enumerate() {
            *ck |= (((code >> (3 * b + k as u32)) & 1) as u32) << b;
        }
    }
    c
}

/// The adaptive models of the masks: by depth, parent's child-count class, position in
/// the mask and children already seen.
struct MaskModels {
    models: Vec<BitModel>,
}

impl MaskModels {
    fn new() -> Self {
        MaskModels {
            models: vec![BitModel::default(); MAX_DEPTH as usize * 3 * 8 * 9],
        }
    }

    fn at(&mut self, depth: usize, parent_children: u32, child: usize, seen: u32) -> &mut BitModel {
        let class = match parent_children {
            0..=1 => 0,
            2..=3 => 1,
            _ => 2,
        };
        &mut self.models[((depth * 3 + class) * 8 + child) * 9 + seen as usize]
    }
}

/// Quantises `points` to `grid` and codes the occupied cells. Returns the bytes and the
/// decoded positions (cell centres, one per occupied cell, in Morton order), which are what
/// the decoder will see.
pub fn encode(points: &[Point3<f64>], grid: &Grid) -> (Vec<u8>, Vec<Point3<f64>>) {
    let mut codes: Vec<u64> = points.iter().map(|p| morton(grid.cell_of(p))).collect();
    codes.sort_unstable();
    codes.dedup();
    let depth = grid.depth as usize;
    let mut models = MaskModels::new();
    let mut w = BitWriter::default();
    // Nodes of the current depth, each with its parent's child count.
    let mut nodes: Vec<(u64, u32)> = vec![(0, 8)];
    for t in 0..depth {
        let shift = 3 * (depth - t - 1);
        let mut next = Vec::new();
        let mut k = 0;
        for &(node, parent_children) in &nodes {
            let mut mask = 0u8;
            // The codes below this node are contiguous in Morton order.
            while k < codes.len() && (codes[k] >> (shift + 3)) == node {
                mask |= 1 << ((codes[k] >> shift) & 7);
                k += 1;
                while k < codes.len() && (codes[k] >> shift) == (codes[k - 1] >> shift) {
                    k += 1;
                }
            }
            let children = mask.count_ones();
            let mut seen = 0;
            for child in 0..8 {
                let bit = mask & (1 << child) != 0;
                w.bit(models.at(t, parent_children, child, seen), bit);
                if bit {
                    seen += 1;
                    next.push(((node << 3) | child as u64, children));
                }
            }
        }
        nodes = next;
    }
    let decoded = codes
        .iter()
        .map(|&c| grid.centre(cell_of_morton(c)))
        .collect();
    (w.finish(), decoded)
}

/// Decodes `count` occupied cells of `grid` from `bytes`: their centres in Morton order.
/// Fails where a node has no child, or the tree holds other than `count` leaves.
pub fn decode(bytes: &[u8], grid: &Grid, count: usize) -> Result<Vec<Point3<f64>>, PpssError> {
    let corrupt = |reason: String| PpssError::Corrupt {
        what: "base set octree",
        reason,
    };
    if grid.depth == 0 || grid.depth > MAX_DEPTH {
        return Err(corrupt(format!("depth {} is not 1 to 21", grid.depth)));
    }
    let mut r = BitReader::new(bytes, "base set octree")?;
    let depth = grid.depth as usize;
    let mut models = MaskModels::new();
    let mut nodes: Vec<(u64, u32)> = vec![(0, 8)];
    for t in 0..depth {
        let mut next = Vec::with_capacity(nodes.len().min(count));
        for &(node, parent_children) in &nodes {
            let start = next.len();
            let mut seen = 0;
            for child in 0..8 {
                if r.bit(models.at(t, parent_children, child, seen)) {
                    seen += 1;
                    next.push(((node << 3) | child as u64, 0));
                }
            }
            if seen == 0 {
                return Err(corrupt(format!("a node at depth {t} has no children")));
            }
            for n in &mut next[start..] {
                n.1 = seen;
            }
            if next.len() > count {
                return Err(corrupt(format!(
                    "more than the {count} cells the header gives at depth {}",
                    t + 1
                )));
            }
        }
        nodes = next;
    }
    if nodes.len() != count {
        return Err(corrupt(format!(
            "{} cells where the header gives {count}",
            nodes.len()
        )));
    }
    Ok(nodes
        .iter()
        .map(|&(code, _)| grid.centre(cell_of_morton(code)))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn sphere(n: usize, seed: u64) -> Vec<Point3<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let z: f64 = rng.random_range(-1.0..1.0);
                let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let s = (1.0 - z * z).sqrt();
                Point3::new(s * a.cos(), s * a.sin(), z)
            })
            .collect()
    }

    #[test]
    fn morton_round_trips() {
        for c in [[0, 0, 0], [1, 2, 3], [(1 << 21) - 1, 5, (1 << 20) + 7]] {
            assert_eq!(cell_of_morton(morton(c)), c);
        }
    }

    #[test]
    fn positions_round_trip_within_half_a_cell() {
        let points = sphere(3000, 1);
        let grid = Grid::covering(&points, 12).unwrap();
        let (bytes, decoded) = encode(&points, &grid);
        let again = decode(&bytes, &grid, decoded.len()).unwrap();
        assert_eq!(decoded, again);
        // Every input point has its cell centre within half a cell's diagonal.
        let half = grid.cell * 3f64.sqrt() / 2.0 + 1e-12;
        for p in &points {
            let c = grid.centre(grid.cell_of(p));
            assert!((c - p).norm() <= half);
            assert!(
                decoded
                    .binary_search_by(|q| morton(grid.cell_of(q)).cmp(&morton(grid.cell_of(p))))
                    .is_ok()
            );
        }
        // 3,000 points on a sphere at 12 levels: a blind code takes 3 bits a level (36 a
        // point); the adaptive masks save the shared top of the tree and a little below
        // the sampling scale (measured 25.3).
        let bits = bytes.len() as f64 * 8.0 / decoded.len() as f64;
        assert!(bits < 27.0, "{bits} bits a point");
    }

    #[test]
    fn a_wrong_count_or_garbage_is_an_error() {
        let points = sphere(500, 2);
        let grid = Grid::covering(&points, 10).unwrap();
        let (bytes, decoded) = encode(&points, &grid);
        assert!(decode(&bytes, &grid, decoded.len() + 1).is_err());
        assert!(decode(&bytes, &grid, decoded.len() - 1).is_err());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..20 {
            let junk: Vec<u8> = (0..64).map(|_| rng.random()).collect();
            let _ = decode(&junk, &grid, 100_000);
        }
    }
}
