//! The error between two MLS surfaces, sampled (sections 2.3 and 3.5).

use pss_core::{Point3, Real, SpatialIndex};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{ResampleError, diagonal, of_f64, to_f64};
use crate::domain::ReferenceDomain;
use crate::error::MlsError;
use crate::surface::MlsSurface;
use crate::weight::Weight;

/// How [`distance`] samples the neighbourhood of the first surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistanceOptions {
    /// Samples to draw: `None` (the default) takes every point of the first set once; a
    /// smaller number takes that many distinct points, chosen by the seed.
    pub samples: Option<usize>,
    /// Each sample starts as its point moved by a random offset, uniform in a ball of this
    /// radius in units of the first surface's h (default 0.25, inside the thesis solver's
    /// reach of h/2), so that the samples are not the data points.
    pub jitter: f64,
    /// The seed of the sampling (ChaCha8).
    pub seed: u64,
}

impl Default for DistanceOptions {
    fn default() -> Self {
        DistanceOptions {
            samples: None,
            jitter: 0.25,
            seed: 0,
        }
    }
}

/// The sampled distance between two MLS surfaces S_A and S_B.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceDistance {
    /// Samples projected onto both surfaces.
    pub samples: usize,
    /// Samples that could not be projected onto one of them (left out of the figures).
    pub failed: usize,
    /// The bounding-box diagonal of A's points, the unit of the relative figures.
    pub diagonal: f64,
    /// Mean of ‖P_A(x) − P_B(x)‖ over the samples x.
    pub mean: f64,
    /// Root mean square of the same.
    pub rms: f64,
    /// Largest of the same: a sampled (one-sided) Hausdorff distance.
    pub max: f64,
}

impl SurfaceDistance {
    /// Mean, RMS and maximum relative to the diagonal, as the thesis reports errors.
    pub fn relative(&self) -> [f64; 3] {
        [self.mean, self.rms, self.max].map(|v| v / self.diagonal)
    }
}

/// The distance between the MLS surfaces `a` (over `a_points`) and `b`, measured as the
/// thesis measures its tables (section 3.5, "in the spirit of Metro"): sample points x near
/// S_A, project each onto S_A and onto S_B, and take the mean, RMS and maximum of
/// ‖P_A(x) − P_B(x)‖. The samples are A's points, each moved by a seeded random offset (see
/// [`DistanceOptions`]) and brought to S_A by one projection, so that x lies on S_A: the
/// figures then measure the surfaces, not how a fast domain (which is not an exact
/// projection) treats points off them. Projections run in parallel; the figures are the
/// same at any thread count.
///
/// For the bound of section 2.3, build both surfaces with the same weight (the same h).
/// Fails when no sample projects onto both surfaces.
#[allow(clippy::type_complexity)]
pub fn distance<S, IA, WA, DA, IB, WB, DB>(
    a_points: &[Point3<S>],
    a: &MlsSurface<'_, S, IA, WA, DA>,
    b: &MlsSurface<'_, S, IB, WB, DB>,
    options: &DistanceOptions,
) -> Result<SurfaceDistance, ResampleError>
where
    S: Real,
    IA: SpatialIndex<S> + ?Sized,
    WA: Weight<S>,
    DA: ReferenceDomain<S>,
    IB: SpatialIndex<S> + ?Sized,
    WB: Weight<S>,
    DB: ReferenceDomain<S>,
{
    if !(options.jitter.is_finite() && options.jitter >= 0.0) {
        return Err(ResampleError::InvalidParameter {
            name: "jitter",
            value: options.jitter.to_string(),
            reason: "must be non-negative and finite",
        });
    }
    let diagonal = diagonal(a_points)?;
    let n = a_points.len();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut chosen: Vec<usize> = (0..n).collect();
    let count = options.samples.unwrap_or(n).min(n);
    if count < n {
        // A partial Fisher–Yates shuffle: `count` distinct points.
        for i in 0..count {
            let j = rng.random_range(i..n);
            chosen.swap(i, j);
        }
        chosen.truncate(count);
        chosen.sort_unstable();
    }
    if count == 0 {
        return Err(ResampleError::TooFewPoints {
            what: "distance samples",
            found: 0,
            needed: 1,
        });
    }
    let radius = options.jitter * a.weight().h().as_f64();
    let samples: Vec<Point3<S>> = chosen
        .iter()
        .map(|&i| {
            let offset = loop {
                let o = nalgebra::Vector3::new(
                    rng.random_range(-1.0..=1.0),
                    rng.random_range(-1.0..=1.0),
                    rng.random_range(-1.0..=1.0),
                );
                if o.norm_squared() <= 1.0 {
                    break o;
                }
            };
            of_f64(&(to_f64(&a_points[i]) + offset * radius))
        })
        .collect();
    let mut first: Option<MlsError> = None;
    let mut failed = 0;
    let mut on_surface = Vec::with_capacity(samples.len());
    for r in a.project_all(&samples, None)? {
        match r {
            Ok(p) => on_surface.push(p.point),
            Err(e) => {
                failed += 1;
                first.get_or_insert(e);
            }
        }
    }
    let on_a = a.project_all(&on_surface, None)?;
    let on_b = b.project_all(&on_surface, None)?;
    let (mut sum, mut sum2, mut max, mut projected) = (0.0, 0.0, 0.0f64, 0usize);
    for (pa, pb) in on_a.into_iter().zip(on_b) {
        match (pa, pb) {
            (Ok(pa), Ok(pb)) => {
                let e = (to_f64(&pa.point) - to_f64(&pb.point)).norm();
                sum += e;
                sum2 += e * e;
                max = max.max(e);
                projected += 1;
            }
            (Err(e), _) | (_, Err(e)) => {
                failed += 1;
                first.get_or_insert(e);
            }
        }
    }
    // Every sample failed exactly when none was projected, and then `first` holds one.
    if projected == 0
        && let Some(first) = first
    {
        return Err(ResampleError::NoSamples {
            samples: count,
            first,
        });
    }
    let k = projected as f64;
    Ok(SurfaceDistance {
        samples: projected,
        failed,
        diagonal,
        mean: sum / k,
        rms: (sum2 / k).sqrt(),
        max,
    })
}
