//! pss-mls: moving least squares, the point set surface of the thesis's chapter 2.
//!
//! The MLS projection P(r) (section 2.2.1) is built from parts that compose:
//!
//! - a [`Weight`] θ: [`Gaussian`] (Eq. 2.4), [`CompactCubic`] (Eq. 2.8),
//!   [`Interpolating`] (Eq. 2.9), or one of your own;
//! - a [`ReferenceDomain`] finding the local plane H = (q, n): the thesis's
//!   [`ThesisSolver`] (Eqs. 2.2, 2.5–2.7), the fast [`FixedPlane`] through r, or PCL's
//!   single weighted-PCA [`PcaPlane`];
//! - a [`Frame`] on H whose tangents follow from n by one fixed rule ([`frame::tangents`]);
//! - a bivariate polynomial of total degree 0 to 4 ([`Degree`], [`Polynomial`]) fitted by
//!   weighted least squares (Eq. 2.3, [`fit`]);
//! - [`MlsSurface`], which composes them over any [`pss_core::SpatialIndex`] and returns a
//!   [`Projection`]: the point, the surface normal, the local model, curvature and
//!   diagnostics, or an [`MlsError`], never NaN.
//!
//! ```
//! use pss_core::{Point3, prelude::KdTreeIndex};
//! use pss_mls::{Degree, Gaussian, MlsSurface, ThesisSolver, default_radius};
//!
//! // A patch of the plane z = 0.
//! let points: Vec<Point3<f64>> = (0..400)
//!     .map(|i| Point3::new((i % 20) as f64 * 0.1, (i / 20) as f64 * 0.1, 0.0))
//!     .collect();
//! let index = KdTreeIndex::new(&points);
//! let weight = Gaussian::from_radius(default_radius(&points, &index)?)?;
//! let surface = MlsSurface::new(&points, &index, weight, ThesisSolver::default(), Degree::new(2)?)?;
//! let p = surface.project(&Point3::new(1.0, 1.0, 0.05))?;
//! assert!(p.point.z.abs() < 1e-9);
//! # Ok::<(), pss_mls::MlsError>(())
//! ```
//!
//! All numerical work is in `f64`, whatever the cloud's scalar type `S` (`f32` input is
//! converted exactly); results are rounded once to `S`.

#![deny(missing_docs)]

pub mod basis;
pub mod domain;
pub mod error;
pub mod fit;
pub mod frame;
pub mod normals;
pub mod octree;
pub mod resample;
pub mod source;
pub mod surface;
pub mod weight;

pub use basis::{Degree, Polynomial};
pub use domain::{
    BuiltinDomain, DirectPlane, FixedPlane, NormalStep, PcaPlane, QueryNeighbourhood,
    ReferenceDomain, ReferencePlane, SpeedPaths, ThesisSolver, WeightedSums, find_direct,
};
pub use error::{MlsError, QueryPoint};
pub use fit::FitOptions;
pub use frame::Frame;
pub use surface::{
    Curvature, DEFAULT_RADIUS_FACTOR, Diagnostics, MlsSurface, Projection, Scratch, default_radius,
};
pub use weight::{CompactCubic, Epsilon, Gaussian, Interpolating, Weight, WeightInBulk};
