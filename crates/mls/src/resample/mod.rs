//! Resampling the MLS surface (thesis section 2.4): down-sampling by least contribution
//! (2.4.1), up-sampling at the largest empty circle of a local Voronoi diagram (2.4.2), the
//! error between two MLS surfaces (sections 2.3 and 3.5), and the uniformity of a sampling.
//!
//! - [`downsample`]: removes the point whose removal changes the surface least, by an indexed
//!   priority queue, until a target count or an error bound; to a count, a coverage guard
//!   keeps every input point within one target spacing of a kept point;
//! - [`upsample`]: inserts projected Voronoi vertices until no empty circle is larger than a
//!   bound;
//! - [`distance`]: the mean, RMS and maximum distance between two MLS surfaces, by sampling
//!   near the first and projecting onto both (the measure of the thesis's Tables 3.1–3.2);
//! - [`uniformity`]: nearest-neighbour distances and the largest empty circle of a sampling.
//!
//! Each one takes the MLS surface it works on as an [`Mls`]: a weight, a reference domain and
//! a polynomial degree, from which it builds the [`MlsSurface`]s it needs (a down-sampling
//! needs the surface of a changing set). Results are deterministic: the same input and seed
//! give the same bits at any thread count.
//!
//! ```
//! use pss_core::Point3;
//! use pss_mls::resample::{DownsampleOptions, Mls, downsample};
//! use pss_mls::{Degree, Gaussian, PcaPlane};
//!
//! // A gently curved 30 × 30 patch, spacing 0.1, reduced to 300 points.
//! let points: Vec<Point3<f64>> = (0..900)
//!     .map(|i| {
//!         let (x, y) = ((i % 30) as f64 * 0.1, (i / 30) as f64 * 0.1);
//!         Point3::new(x, y, 0.1 * (x * x - y * y))
//!     })
//!     .collect();
//! let mls = Mls::new(Gaussian::from_radius(0.5)?, PcaPlane, Degree::new(2)?);
//! let reduced = downsample(&points, &mls, &DownsampleOptions::count(300))?;
//! assert_eq!(reduced.kept.len(), 300);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod circle;
mod cover;
mod delaunay;
mod distance;
mod downsample;
mod error_bound;
mod live;
mod queue;
mod uniformity;
mod upsample;

pub use circle::{EmptyCircle, largest_empty_circle};
pub use cover::DEFAULT_COVER;
pub use distance::{DistanceOptions, SampleErrors, SurfaceDistance, distance, sample_errors};
pub use downsample::{DownsampleOptions, Downsampled, StopReason, contribution_colors, downsample};
pub use error_bound::bounded_error;
pub use live::LiveIndex;
pub use live::NeighbourCache;
pub use queue::IndexedHeap;
pub use uniformity::{DEFAULT_UNIFORMITY_NEIGHBOURS, Uniformity, uniformity};
pub use upsample::{
    DEFAULT_SETTLE_TOLERANCE, DEFAULT_UPSAMPLE_NEIGHBOURS, MAX_UPSAMPLE_NEIGHBOURS,
    UpsampleOptions, Upsampled, upsample,
};

use pss_core::{BoundingBox, CoreError, Point3, Real, SpatialIndex};
use thiserror::Error;

use crate::basis::Degree;
use crate::domain::ReferenceDomain;
use crate::error::MlsError;
use crate::surface::MlsSurface;
use crate::weight::Weight;

/// What can go wrong in resampling or measuring a point set.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ResampleError {
    /// Building an MLS surface failed (a non-finite point, a weight that rejects the set).
    #[error(transparent)]
    Mls(#[from] MlsError),
    /// A spatial index could not be built.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// The input holds too few points for the operation.
    #[error("{what}: {found} points, at least {needed} needed")]
    TooFewPoints {
        /// The input, as the operation calls it.
        what: &'static str,
        /// Points given.
        found: usize,
        /// Points needed.
        needed: usize,
    },
    /// A parameter is out of its valid range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value, as given.
        value: String,
        /// What it must be instead.
        reason: &'static str,
    },
    /// No sample of a surface distance could be projected onto both surfaces.
    #[error("none of the {samples} samples projects onto both surfaces: {first}")]
    NoSamples {
        /// Samples tried.
        samples: usize,
        /// The first projection error met.
        first: MlsError,
    },
}

/// The recipe of an MLS surface (section 2.2): a weight θ, a reference domain and the degree
/// of the local polynomial. The resampling operations build the surfaces they need from it,
/// over the point sets they need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mls<W, D> {
    /// The weight θ (its radius is the neglect radius d_n of section 2.2.4).
    pub weight: W,
    /// The reference domain: the thesis's solver, or a fast plane.
    pub domain: D,
    /// The degree of the local polynomial (Eq. 2.3).
    pub degree: Degree,
}

impl<W, D> Mls<W, D> {
    /// The recipe with this weight, domain and degree.
    pub fn new(weight: W, domain: D, degree: Degree) -> Self {
        Mls {
            weight,
            domain,
            degree,
        }
    }

    /// The surface of `points`, with `index` built over exactly those points.
    pub fn surface<'a, S, I>(
        &self,
        points: &'a [Point3<S>],
        index: &'a I,
    ) -> Result<MlsSurface<'a, S, I, W, D>, MlsError>
    where
        S: Real,
        I: SpatialIndex<S> + ?Sized,
        W: Weight<S> + Clone,
        D: ReferenceDomain<S> + Clone,
    {
        MlsSurface::new(
            points,
            index,
            self.weight.clone(),
            self.domain.clone(),
            self.degree,
        )
    }

    /// How far from r the surface gathers neighbours, in `f64`: the weight's radius plus the
    /// domain's reach (see [`ReferenceDomain::reach`]), widened a little so that every point
    /// the operator may use is included. A projection at r changes when, and only when, a
    /// point within this distance of r is added or removed.
    pub fn gather_radius<S: Real>(&self) -> f64
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let h = self.weight.h().as_f64();
        (self.weight.radius().as_f64() + self.domain.reach() * h) * (1.0 + 1e-4)
    }
}

/// The diagonal of the bounding box of `points`, in `f64`; the unit in which the thesis
/// reports errors (section 3.5). Fails for an empty set.
pub fn diagonal<S: Real>(points: &[Point3<S>]) -> Result<f64, ResampleError> {
    BoundingBox::of_points(points.iter())
        .map(|b| b.diagonal().as_f64())
        .ok_or(ResampleError::TooFewPoints {
            what: "bounding box",
            found: 0,
            needed: 1,
        })
}

/// Fails unless every point is finite, naming the first that is not.
fn check_finite<S: Real>(points: &[Point3<S>]) -> Result<(), ResampleError> {
    match points
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite_value()))
    {
        Some(i) => Err(ResampleError::InvalidParameter {
            name: "point",
            value: format!("{i}"),
            reason: "every coordinate must be finite",
        }),
        None => Ok(()),
    }
}

pub(crate) fn to_f64<S: Real>(p: &Point3<S>) -> nalgebra::Point3<f64> {
    nalgebra::Point3::new(p.x.as_f64(), p.y.as_f64(), p.z.as_f64())
}

pub(crate) fn of_f64<S: Real>(p: &nalgebra::Point3<f64>) -> Point3<S> {
    Point3::new(S::of_f64(p.x), S::of_f64(p.y), S::of_f64(p.z))
}
