//! Shared sample generators for the integration tests.

#![allow(dead_code)]

use pss_core::prelude::{KdTreeIndex, SpatialIndex};
use pss_core::{Point3, Real, Vector3};
use pss_mls::resample::{DEFAULT_UPSAMPLE_NEIGHBOURS, largest_empty_circle};
use pss_mls::{MlsSurface, ReferenceDomain, Weight};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A seeded generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A standard normal sample (Box–Muller).
pub fn normal(rng: &mut impl Rng) -> f64 {
    let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// `n` points on the sphere of radius `radius` about the origin (Fibonacci lattice: nearly
/// uniform, spacing ≈ radius·√(4π/n)).
pub fn sphere(n: usize, radius: f64) -> Vec<Point3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let rho = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            Point3::new(rho * phi.cos(), rho * phi.sin(), z) * radius
        })
        .collect()
}

/// Points on the torus of radii (`big`, `small`) about the z axis, on an `nu` × `nv` grid of
/// its angles with the rings spaced by arc length, so the spacing is nearly uniform.
pub fn torus(nu: usize, big: f64, small: f64) -> Vec<Point3<f64>> {
    let mut pts = Vec::new();
    let nv = (nu as f64 * small / big).round() as usize;
    for j in 0..nv {
        let v = std::f64::consts::TAU * j as f64 / nv as f64;
        let ring = big + small * v.cos();
        let count = (nu as f64 * ring / big).round() as usize;
        for i in 0..count {
            let u = std::f64::consts::TAU * (i as f64 + 0.5 * j as f64) / count as f64;
            pts.push(Point3::new(ring * u.cos(), ring * u.sin(), small * v.sin()));
        }
    }
    pts
}

/// Distance from `p` to the torus of radii (`big`, `small`) about the z axis.
pub fn torus_distance(p: &Point3<f64>, big: f64, small: f64) -> f64 {
    let ring = (p.x * p.x + p.y * p.y).sqrt() - big;
    (ring * ring + p.z * p.z).sqrt() - small
}

/// Adds isotropic Gaussian noise of deviation `sigma` to every coordinate.
pub fn add_noise(points: &[Point3<f64>], sigma: f64, seed: u64) -> Vec<Point3<f64>> {
    let mut g = rng(seed);
    points
        .iter()
        .map(|p| p + Vector3::new(normal(&mut g), normal(&mut g), normal(&mut g)) * sigma)
        .collect()
}

/// The points in another precision.
pub fn cast<S: Real>(points: &[Point3<f64>]) -> Vec<Point3<S>> {
    points
        .iter()
        .map(|p| Point3::new(S::of_f64(p.x), S::of_f64(p.y), S::of_f64(p.z)))
        .collect()
}

/// The point as `f64`.
pub fn f64_of<S: Real>(p: &Point3<S>) -> Point3<f64> {
    Point3::new(p.x.as_f64(), p.y.as_f64(), p.z.as_f64())
}

/// The wavy torus of the thesis's Figure 2.8: radii 1 and 0.4 ± 0.04 (six waves around),
/// on an `nu` × `nv` grid of its angles.
pub fn wavy_torus(nu: usize, nv: usize) -> Vec<Point3<f64>> {
    let mut pts = Vec::with_capacity(nu * nv);
    for j in 0..nv {
        for i in 0..nu {
            let u = std::f64::consts::TAU * (i as f64 + 0.5 * (j % 2) as f64) / nu as f64;
            let v = std::f64::consts::TAU * j as f64 / nv as f64;
            let r = 0.4 + 0.04 * (6.0 * u).sin();
            let ring = 1.0 + r * v.cos();
            pts.push(Point3::new(ring * u.cos(), ring * u.sin(), r * v.sin()));
        }
    }
    pts
}

/// Each point's largest empty circle radius, found as the up-sampling finds it: among its
/// `DEFAULT_UPSAMPLE_NEIGHBOURS` nearest in `points`, on the plane of its normal on
/// `surface`. `None` where the point does not project or has no circle.
pub fn largest_circles<I, W, D>(
    points: &[Point3<f64>],
    surface: &MlsSurface<'_, f64, I, W, D>,
) -> Vec<Option<f64>>
where
    I: SpatialIndex<f64> + ?Sized,
    W: Weight<f64>,
    D: ReferenceDomain<f64>,
{
    let all = KdTreeIndex::new(points);
    let mut found = Vec::new();
    points
        .iter()
        .map(|p| {
            let n = surface.project(p).ok()?.normal;
            all.knn(p, DEFAULT_UPSAMPLE_NEIGHBOURS, &mut found);
            let near: Vec<Point3<f64>> = found.iter().map(|nb| points[nb.index]).collect();
            let reach = found.last()?.dist2.sqrt();
            largest_empty_circle(p, &n, &near, reach).map(|c| c.radius)
        })
        .collect()
}

#[path = "../../../../tests/support/skip.rs"]
mod skip;
/// The loud skip of a test whose shared data is absent (`tests/support/skip.rs`).
#[allow(unused_imports)] // not every test file skips
pub use skip::skip_absent;
