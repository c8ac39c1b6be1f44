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
/// Fails when no sample projects onto both surfaces. [`sample_errors`] gives the same
/// measure sample by sample.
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
    sample_errors(a_points, a, b, options)?.summary(None)
}

/// The errors ‖P_A(x) − P_B(x)‖ of [`distance`], one per sample x, in the order of the
/// samples, which depend on A, its surface and the options only: two calls with the same A
/// and options and different B's measure at the same points, so their figures can be
/// taken over the samples that every B projects ([`SampleErrors::summary`]'s mask). A
/// comparison of outputs that fail in different places is otherwise skewed: the failures
/// drop out of the figures, and they sit where a surface is worst (holes).
#[allow(clippy::type_complexity)]
pub fn sample_errors<S, IA, WA, DA, IB, WB, DB>(
    a_points: &[Point3<S>],
    a: &MlsSurface<'_, S, IA, WA, DA>,
    b: &MlsSurface<'_, S, IB, WB, DB>,
    options: &DistanceOptions,
) -> Result<SampleErrors, ResampleError>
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
    // The samples brought onto S_A, each with its index among the samples.
    let mut on_surface = Vec::with_capacity(samples.len());
    let mut at = Vec::with_capacity(samples.len());
    for (i, r) in a.project_all(&samples, None)?.into_iter().enumerate() {
        match r {
            Ok(p) => {
                on_surface.push(p.point);
                at.push(i);
            }
            Err(e) => {
                first.get_or_insert(e);
            }
        }
    }
    let on_a = a.project_all(&on_surface, None)?;
    let on_b = b.project_all(&on_surface, None)?;
    let mut errors = vec![None; count];
    for ((pa, pb), i) in on_a.into_iter().zip(on_b).zip(at) {
        match (pa, pb) {
            (Ok(pa), Ok(pb)) => errors[i] = Some((to_f64(&pa.point) - to_f64(&pb.point)).norm()),
            (Err(e), _) | (_, Err(e)) => {
                first.get_or_insert(e);
            }
        }
    }
    Ok(SampleErrors {
        diagonal,
        errors,
        first_failure: first,
    })
}

/// The per-sample errors of [`sample_errors`].
#[derive(Clone, Debug)]
pub struct SampleErrors {
    /// The bounding-box diagonal of A's points.
    pub diagonal: f64,
    /// ‖P_A(x) − P_B(x)‖ for each sample x; `None` where x could not be projected onto S_A
    /// or S_B.
    pub errors: Vec<Option<f64>>,
    /// The first failed projection, for the error when every sample failed.
    pub first_failure: Option<MlsError>,
}

impl SampleErrors {
    /// Whether each sample was projected onto both surfaces.
    pub fn projected(&self) -> Vec<bool> {
        self.errors.iter().map(Option::is_some).collect()
    }

    /// The figures of [`distance`] over the samples that were projected and, with a mask
    /// (one flag per sample), are flagged in it; the others count as failed. Fails when no
    /// sample is left, or when the mask's length is not the number of samples.
    pub fn summary(self, mask: Option<&[bool]>) -> Result<SurfaceDistance, ResampleError> {
        if let Some(mask) = mask
            && mask.len() != self.errors.len()
        {
            return Err(ResampleError::InvalidParameter {
                name: "mask",
                value: mask.len().to_string(),
                reason: "must hold one flag per sample",
            });
        }
        let count = self.errors.len();
        let kept = self
            .errors
            .iter()
            .enumerate()
            .filter(|(i, _)| mask.is_none_or(|m| m[*i]))
            .filter_map(|(_, e)| *e);
        let (mut sum, mut sum2, mut max, mut projected) = (0.0, 0.0, 0.0f64, 0usize);
        for e in kept {
            sum += e;
            sum2 += e * e;
            max = max.max(e);
            projected += 1;
        }
        if projected == 0 {
            return Err(match self.first_failure {
                Some(first) => ResampleError::NoSamples {
                    samples: count,
                    first,
                },
                None => ResampleError::TooFewPoints {
                    what: "distance samples left by the mask",
                    found: 0,
                    needed: 1,
                },
            });
        }
        let k = projected as f64;
        Ok(SurfaceDistance {
            samples: projected,
            failed: count - projected,
            diagonal: self.diagonal,
            mean: sum / k,
            rms: (sum2 / k).sqrt(),
            max,
        })
    }
}
