//! The noise protocol of the benchmarks (issue 5): seeded Gaussian noise, along the vertex
//! normals or in random directions, with σ a fraction of the mean edge length.

use pss_core::{Point3, Real, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::DenoiseError;

/// Which way each vertex is displaced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NoiseDirection {
    /// Along the vertex's unit normal, by a signed Gaussian amount. A vertex without a normal
    /// (zero vector: isolated, or all its faces degenerate) falls back to a random direction.
    #[default]
    Normal,
    /// Along a direction drawn uniformly on the unit sphere, by a signed Gaussian amount.
    Random,
}

/// Gaussian noise with standard deviation `sigma × mean edge length`, from a seed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseParams {
    /// σ as a fraction of the mean edge length; the protocol uses 0.1 to 0.7. Zero adds
    /// nothing.
    pub sigma: f64,
    /// Along the normals, or in random directions.
    pub direction: NoiseDirection,
    /// The seed of the generator (ChaCha8): the same seed gives the same noise, bit for bit.
    pub seed: u64,
}

impl Default for NoiseParams {
    /// σ = 0.2 of the mean edge, along the normals, seed 0.
    fn default() -> Self {
        NoiseParams {
            sigma: 0.2,
            direction: NoiseDirection::Normal,
            seed: 0,
        }
    }
}

/// Returns `positions` with noise added (see [`NoiseParams`]). `normals` are the unit vertex
/// normals of the clean mesh (one per position), `mean_edge` its mean edge length.
///
/// Every vertex draws the same four standard normal values in index order, one amount and
/// three for a direction, whatever the direction mode, so the two modes with one seed share
/// their amounts and the result is reproducible from the seed alone.
pub fn add_noise<S: Real>(
    positions: &[Point3<S>],
    normals: &[Vector3<S>],
    mean_edge: S,
    params: &NoiseParams,
) -> Result<Vec<Point3<S>>, DenoiseError> {
    if !(params.sigma.is_finite() && params.sigma >= 0.0) {
        return Err(DenoiseError::InvalidParameter {
            name: "sigma",
            value: params.sigma.to_string(),
            reason: "it must be a finite, non-negative fraction of the mean edge length",
        });
    }
    if !(mean_edge.is_finite_value() && mean_edge >= S::zero()) {
        return Err(DenoiseError::InvalidParameter {
            name: "mean edge length",
            value: mean_edge.to_string(),
            reason: "it must be finite and non-negative",
        });
    }
    if normals.len() != positions.len() {
        return Err(DenoiseError::ConnectivityMismatch {
            what: "normals".into(),
            expected: positions.len(),
            found: normals.len(),
        });
    }
    let sigma = params.sigma * mean_edge.as_f64();
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut out = Vec::with_capacity(positions.len());
    for (p, n) in positions.iter().zip(normals) {
        let amount: f64 = StandardNormal.sample(&mut rng);
        let random = random_unit(&mut rng);
        let normal = n.map(|c| c.as_f64());
        let dir = match params.direction {
            NoiseDirection::Normal if normal.norm() > 0.0 => normal.normalize(),
            _ => random,
        };
        let d = dir * (amount * sigma);
        out.push(p + d.map(S::of_f64));
    }
    Ok(out)
}

/// A direction uniform on the unit sphere: three standard normals, normalised. The
/// (probability zero) all-zero draw gives +z, so nothing divides by zero.
fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let mut draw = || -> f64 { StandardNormal.sample(rng) };
    let v = Vector3::new(draw(), draw(), draw());
    let len = v.norm();
    if len > 0.0 { v / len } else { Vector3::z() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(n: usize) -> (Vec<Point3<f64>>, Vec<Vector3<f64>>) {
        let p = (0..n)
            .map(|i| Point3::new(i as f64, (i * 7 % 13) as f64, 0.0))
            .collect::<Vec<_>>();
        (p, vec![Vector3::z(); n])
    }

    #[test]
    fn normal_noise_has_the_asked_spread_and_stays_on_the_normal() {
        let (p, n) = plane(20_000);
        let params = NoiseParams {
            sigma: 0.5,
            ..Default::default()
        };
        let q = add_noise(&p, &n, 2.0, &params).unwrap();
        // σ = 0.5 × 2 = 1. The sample SD of 20,000 draws is within 3% of σ with
        // overwhelming probability (its relative SD is 1/√(2·20000) ≈ 0.5%).
        let sd = (q.iter().map(|x| x.z * x.z).sum::<f64>() / q.len() as f64).sqrt();
        assert!((sd - 1.0).abs() < 0.03, "sd {sd}");
        assert!(q.iter().zip(&p).all(|(a, b)| a.x == b.x && a.y == b.y));
        assert_eq!(q, add_noise(&p, &n, 2.0, &params).unwrap(), "seeded");
        let other = NoiseParams { seed: 1, ..params };
        assert_ne!(q, add_noise(&p, &n, 2.0, &other).unwrap());
    }

    #[test]
    fn random_noise_leaves_the_normal() {
        let (p, n) = plane(2000);
        let params = NoiseParams {
            sigma: 0.3,
            direction: NoiseDirection::Random,
            seed: 7,
        };
        let q = add_noise(&p, &n, 1.0f64, &params).unwrap();
        let tangential = q.iter().zip(&p).filter(|(a, b)| a.x != b.x).count();
        assert!(tangential > 1900, "{tangential}");
        // Amounts are shared between modes: the displacement lengths agree.
        let along = add_noise(
            &p,
            &n,
            1.0,
            &NoiseParams {
                direction: NoiseDirection::Normal,
                ..params
            },
        )
        .unwrap();
        for i in 0..p.len() {
            assert!(((q[i] - p[i]).norm() - (along[i] - p[i]).norm()).abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_bad_input() {
        let (p, n) = plane(3);
        let bad = NoiseParams {
            sigma: -1.0,
            ..Default::default()
        };
        assert!(add_noise(&p, &n, 1.0, &bad).is_err());
        assert!(add_noise(&p, &n[..2], 1.0, &NoiseParams::default()).is_err());
        assert!(add_noise(&p, &n, f64::NAN, &NoiseParams::default()).is_err());
        let f32_points: Vec<Point3<f32>> = p.iter().map(|x| x.cast()).collect();
        let f32_normals: Vec<Vector3<f32>> = n.iter().map(|x| x.cast()).collect();
        assert!(add_noise(&f32_points, &f32_normals, 1.0, &NoiseParams::default()).is_ok());
    }
}
