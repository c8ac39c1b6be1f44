//! The seeded random subset that `resample_peer subset` writes and the resampling bench
//! up-samples, so that both start from the same points.

use pss_core::Point3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` of `points` (`n ≤ points.len()`) chosen by `seed`, in their order: a partial
/// Fisher–Yates shuffle by ChaCha8.
pub fn subset(points: &[Point3<f64>], n: usize, seed: u64) -> Vec<Point3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut order: Vec<usize> = (0..points.len()).collect();
    for i in 0..n {
        let j = rng.random_range(i..order.len());
        order.swap(i, j);
    }
    let mut chosen = order[..n].to_vec();
    chosen.sort_unstable();
    chosen.iter().map(|&i| points[i]).collect()
}
