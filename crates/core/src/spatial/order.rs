//! [`locality_order`]: the points in an order in which neighbours come close together,
//! for batches of queries whose results do not depend on the order they are asked in.

use rayon::prelude::*;

use crate::{Point3, Real};

/// Bits of a coordinate in the Morton code: three of them fill 63 bits of a `u64`.
const BITS: u32 = 21;

/// The indices of `points` sorted by the Morton code of their cell in a 2²¹-cell grid over
/// their bounding box (ties by index; non-finite points last): consecutive queries then
/// touch nearby memory in an index, which makes a batch of nearest-neighbour queries over
/// a file in scan order or in an arbitrary order two to three times as fast.
pub fn locality_order<S: Real>(points: &[Point3<S>]) -> Vec<usize> {
    let finite = |p: &Point3<S>| p.iter().all(|c| c.as_f64().is_finite());
    let (mut min, mut max) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in points.iter().filter(|p| finite(p)) {
        for a in 0..3 {
            min[a] = min[a].min(p[a].as_f64());
            max[a] = max[a].max(p[a].as_f64());
        }
    }
    let cells = f64::from((1u32 << BITS) - 1);
    let scale: Vec<f64> = (0..3)
        .map(|a| {
            let extent = max[a] - min[a];
            if extent > 0.0 { cells / extent } else { 0.0 }
        })
        .collect();
    let mut keyed: Vec<(u64, usize)> = points
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let key = if finite(p) {
                let cell = |a: usize| ((p[a].as_f64() - min[a]) * scale[a]) as u32;
                spread(cell(0)) | (spread(cell(1)) << 1) | (spread(cell(2)) << 2)
            } else {
                u64::MAX
            };
            (key, i)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// The low 21 bits of `v` spread to every third bit.
fn spread(v: u32) -> u64 {
    let mut x = u64::from(v) & 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f00000000ffff;
    x = (x | (x << 16)) & 0x1f0000ff0000ff;
    x = (x | (x << 8)) & 0x100f00f00f00f00f;
    x = (x | (x << 4)) & 0x10c30c30c30c30c3;
    x = (x | (x << 2)) & 0x1249249249249249;
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_interleaves() {
        for v in [0u32, 1, 2, 3, 0x1f_ffff, 0x15_5555, 12345] {
            let slow = (0..21).fold(0u64, |acc, b| acc | (u64::from((v >> b) & 1) << (3 * b)));
            assert_eq!(spread(v), slow, "{v:#x}");
        }
    }

    #[test]
    fn the_order_is_a_permutation_with_non_finite_points_last() {
        let mut points: Vec<Point3<f64>> = (0..1000)
            .map(|i| Point3::new((i * 37 % 101) as f64, (i * 11 % 53) as f64, 0.5))
            .collect();
        points[7] = Point3::new(f64::NAN, 0.0, 0.0);
        let order = locality_order(&points);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..1000).collect::<Vec<usize>>());
        assert_eq!(*order.last().unwrap(), 7);
        // Neighbours in the order are near in space: the mean step is a few cells.
        let step: f64 = order[..999]
            .windows(2)
            .map(|w| (points[w[0]] - points[w[1]]).norm())
            .sum::<f64>()
            / 998.0;
        assert!(step < 5.0, "mean step {step}");
    }
}
