//! Polynomial patches (section 2.5.2) and their grid pyramids (section 2.5.3).
//!
//! A [`Patch`] is a point's local MLS model: the support plane's frame and the polynomial
//! over it, with the extent of Figure 2.10. Its [`Pyramid`] holds grids of n × n cells
//! ([`CELLS_PER_SIDE`]: n grows by about √2 a level) over the square around the extent's
//! circle, each evaluated on first use and kept: the
//! polynomial is evaluated at every grid vertex with the frame folded in (world position
//! q + x·u + y·v + g(x, y)·n and the normal from g's gradient). The thesis scans the grid
//! by forward differences; here each level is evaluated once, directly, by
//! [`pss_mls::Polynomial`], and then reused from the cache for every later frame, so the
//! evaluation cost is paid once per level per patch rather than per frame.

use std::sync::OnceLock;

use glam::Vec3;
use pss_mls::Polynomial;

/// The cells a side of each grid level: 1 to 64, in steps of about √2 (round(2^(k/2)),
/// from 2 on), not the powers of two of a mip-map. A patch's grid is the coarsest whose
/// samples are dense enough (section 2.5.3's level choice), so a power-of-two pyramid can
/// draw up to twice the samples a side (four times the triangles) the patch needs; with √2
/// steps the excess is at most √2 a side, and on average about half the triangles.
pub const CELLS_PER_SIDE: [u32; LEVELS] = [1, 2, 3, 4, 6, 8, 11, 16, 23, 32, 45, 64];

/// The number of grid levels ([`CELLS_PER_SIDE`]).
pub const LEVELS: usize = 12;

/// Sampling density asked of a level, in grid samples per projected pixel of the patch:
/// the level chosen is the coarsest whose spacing is at most 1/`OVERSAMPLING` pixels
/// (for a grid facing the eye, section 2.5.2's heuristic), so neighbouring samples are under
/// a pixel apart and small camera moves keep the same level (section 2.5.3).
pub const OVERSAMPLING: f32 = 1.1;

/// A point's local model: the support plane H (origin q, axes u, v, normal n), the
/// polynomial g over it (Eq. 2.3) and the patch's extent, the radius in (u, v) of the
/// circle that holds the projections of the points within h of q (Figure 2.10).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patch {
    /// The origin q of the support plane.
    pub origin: Vec3,
    /// The first tangent axis u.
    pub u: Vec3,
    /// The second tangent axis v.
    pub v: Vec3,
    /// The plane's unit normal n, oriented outwards.
    pub normal: Vec3,
    /// The polynomial g over (u, v), in the orientation of `normal`.
    pub polynomial: Polynomial<f32>,
    /// The extent radius in the plane.
    pub extent: f32,
}

impl Patch {
    /// The surface point and its unit normal at plane coordinates (x, y).
    #[inline]
    pub fn evaluate(&self, x: f32, y: f32) -> (Vec3, Vec3) {
        let g = self.polynomial.value(x, y);
        let [gx, gy] = self.polynomial.gradient(x, y);
        let p = self.origin + self.u * x + self.v * y + self.normal * g;
        let n = (self.normal - self.u * gx - self.v * gy).normalize_or_zero();
        (p, n)
    }
}

/// One evaluated level of a pyramid: (n + 1)² vertices of an n × n grid over
/// [−e, e]² in the patch's plane, and the cells that meet the extent's circle, each named
/// by its lower-left vertex; a cell is the quad of vertices c, c + 1, c + n + 1, c + n + 2,
/// drawn as two triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct GridLevel {
    /// Cells a side, n.
    pub cells_per_side: u32,
    /// World positions, row by row (y major).
    pub positions: Vec<Vec3>,
    /// Unit normals, as the positions.
    pub normals: Vec<Vec3>,
    /// The lower-left vertex of each drawn cell.
    pub cells: Vec<u32>,
    /// For each row of vertices, the first and last column that a drawn cell uses (first >
    /// last where none does): the vertices a renderer needs to project, a fifth fewer than
    /// the whole grid's, since the corners outside the extent's circle are left out.
    pub spans: Vec<(u32, u32)>,
    /// The centre of a sphere holding every vertex: the middle vertex (where n is odd, the
    /// vertex beside the middle).
    pub center: Vec3,
    /// That sphere's radius.
    pub radius: f32,
}

impl GridLevel {
    /// Level `k` of `patch`: [`CELLS_PER_SIDE`]`[k]` cells a side.
    pub fn evaluate(patch: &Patch, k: usize) -> Self {
        let n = CELLS_PER_SIDE[k.min(LEVELS - 1)];
        let e = patch.extent;
        let d = 2.0 * e / n as f32;
        let side = n as usize + 1;
        let mut positions = Vec::with_capacity(side * side);
        let mut normals = Vec::with_capacity(side * side);
        for j in 0..side {
            let y = -e + d * j as f32;
            for i in 0..side {
                let (p, nrm) = patch.evaluate(-e + d * i as f32, y);
                positions.push(p);
                normals.push(nrm);
            }
        }
        let mut cells = Vec::new();
        for j in 0..n {
            for i in 0..n {
                // The cell's nearest point to the origin, clamped into the cell.
                let (x0, y0) = (-e + d * i as f32, -e + d * j as f32);
                let cx = 0f32.clamp(x0, x0 + d);
                let cy = 0f32.clamp(y0, y0 + d);
                if cx * cx + cy * cy <= e * e {
                    cells.push(j * (n + 1) + i);
                }
            }
        }
        let mut spans = vec![(u32::MAX, 0); side];
        for &c in &cells {
            let (i, j) = (c % (n + 1), c / (n + 1));
            for row in [j, j + 1] {
                let span = &mut spans[row as usize];
                *span = (span.0.min(i), span.1.max(i + 1));
            }
        }
        let center = positions[side * side / 2];
        let radius = positions
            .iter()
            .map(|p| (*p - center).length())
            .fold(0.0, f32::max);
        GridLevel {
            cells_per_side: n,
            positions,
            normals,
            cells,
            spans,
            center,
            radius,
        }
    }

    /// Bytes held on the heap.
    pub fn heap_bytes(&self) -> usize {
        (self.positions.capacity() + self.normals.capacity()) * std::mem::size_of::<Vec3>()
            + self.cells.capacity() * 4
            + self.spans.capacity() * 8
    }
}

/// The grid pyramid of one patch (section 2.5.3): [`LEVELS`] levels, none evaluated until
/// asked for, each evaluated once (thread-safely) and then kept.
#[derive(Debug, Default)]
pub struct Pyramid {
    levels: [OnceLock<Box<GridLevel>>; LEVELS],
}

impl Pyramid {
    /// Level `k` (clamped to the finest) of `patch`, evaluated now if it is not yet.
    pub fn level(&self, patch: &Patch, k: usize) -> &GridLevel {
        let k = k.min(LEVELS - 1);
        self.levels[k].get_or_init(|| Box::new(GridLevel::evaluate(patch, k)))
    }

    /// Bytes held on the heap by the evaluated levels.
    pub fn heap_bytes(&self) -> usize {
        self.levels
            .iter()
            .filter_map(OnceLock::get)
            .map(|l| std::mem::size_of::<GridLevel>() + l.heap_bytes())
            .sum()
    }

    /// The number of levels evaluated so far.
    pub fn evaluated(&self) -> usize {
        self.levels.iter().filter(|l| l.get().is_some()).count()
    }
}

/// The pyramid level for a patch whose extent projects to `diameter_px` pixels: the
/// coarsest with n ≥ [`OVERSAMPLING`] × diameter cells a side ([`CELLS_PER_SIDE`]), clamped
/// to the finest level.
pub fn level_for(diameter_px: f32) -> usize {
    let needed = (OVERSAMPLING * diameter_px).max(1.0);
    CELLS_PER_SIDE
        .iter()
        .position(|&n| n as f32 >= needed)
        .unwrap_or(LEVELS - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use pss_mls::{Degree, basis::MAX_COEFFICIENTS};

    fn paraboloid() -> Patch {
        // g = 0.5 (x² + y²): a sphere of radius 1 to second order, over the plane z = 0.
        let mut c = [0.0f32; MAX_COEFFICIENTS];
        c[3] = 0.5;
        c[5] = 0.5;
        Patch {
            origin: Vec3::ZERO,
            u: Vec3::X,
            v: Vec3::Y,
            normal: Vec3::Z,
            polynomial: Polynomial {
                degree: Degree::new(2).unwrap(),
                coefficients: c,
            },
            extent: 0.2,
        }
    }

    #[test]
    fn a_level_evaluates_the_polynomial_with_the_frame_folded_in() {
        let patch = paraboloid();
        let level = GridLevel::evaluate(&patch, 3);
        assert_eq!(level.cells_per_side, 4);
        assert_eq!(level.positions.len(), 25);
        // The corner (−e, −e) lifted by g = e².
        assert!((level.positions[0] - Vec3::new(-0.2, -0.2, 0.04)).length() < 1e-6);
        // The centre vertex is the origin with normal n.
        assert!((level.positions[12]).length() < 1e-7);
        assert!((level.normals[12] - Vec3::Z).length() < 1e-7);
        // The normal at (x, y) is (−x, −y, 1)/‖·‖.
        let expected = Vec3::new(0.2, 0.2, 1.0).normalize();
        assert!((level.normals[0] - expected).length() < 1e-6);
        // All 16 cells of a 4 × 4 grid meet the inscribed circle except none: each cell's
        // nearest point to the centre is within e. At 16 × 16 the corners drop out.
        assert_eq!(level.cells.len(), 16);
        assert!(level.spans.iter().all(|&s| s == (0, 4)));
        let fine = GridLevel::evaluate(&patch, 7);
        assert_eq!(fine.cells_per_side, 16);
        assert!(fine.cells.len() < 256 && fine.cells.len() as f32 > 256.0 * 0.78);
        // Every vertex of a drawn cell lies in its row's span.
        for &c in &fine.cells {
            let (i, j) = (c % 17, c / 17);
            for (row, col) in [(j, i), (j, i + 1), (j + 1, i), (j + 1, i + 1)] {
                let (a, b) = fine.spans[row as usize];
                assert!(a <= col && col <= b);
            }
        }
        let used: u32 = fine
            .spans
            .iter()
            .map(|&(a, b)| if a <= b { b - a + 1 } else { 0 })
            .sum();
        assert!(used < 289);
    }

    #[test]
    fn levels_are_cached_and_chosen_with_oversampling() {
        let patch = paraboloid();
        let pyramid = Pyramid::default();
        assert_eq!(pyramid.evaluated(), 0);
        // Level 5: 8 × 8 cells, 81 vertices.
        let a = pyramid.level(&patch, 5) as *const GridLevel;
        let b = pyramid.level(&patch, 5) as *const GridLevel;
        assert_eq!(a, b);
        assert_eq!(pyramid.evaluated(), 1);
        assert!(pyramid.heap_bytes() > 81 * 24);
        assert_eq!(level_for(0.1), 0);
        assert_eq!(level_for(7.0), 5); // 7.7 samples wanted: 8.
        assert_eq!(level_for(7.5), 6); // 8.25 wanted: 11.
        assert_eq!(level_for(1e6), LEVELS - 1);
        for d in [1.0f32, 3.0, 10.0, 40.0] {
            let n = CELLS_PER_SIDE[level_for(d)] as f32;
            assert!(d / n <= 1.0 / OVERSAMPLING + 1e-6, "{d}");
            // The coarsest that is dense enough: at most √2 (and a rounding) too fine.
            assert!(n <= (OVERSAMPLING * d).max(1.0) * 1.5 + 1.0, "{d}");
        }
        assert!(CELLS_PER_SIDE.windows(2).all(|w| w[0] < w[1]));
    }
}
