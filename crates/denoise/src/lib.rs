//! pss-denoise: bilateral mesh and point-cloud denoising, baselines and quality metrics
//! (thesis chapter 4).
//!
//! - [`BilateralDenoiser`]: the bilateral filter over offsets to the tangent plane (section
//!   4.2.2), with k-ring normals and parameters picked from a vertex and a radius (4.2.5),
//!   and volume preservation (4.2.3, [`volume`]);
//! - [`CloudDenoiser`]: the same filter on a point cloud, with radius neighbourhoods and PCA
//!   normals ([`cloud`]);
//! - the baselines [`UniformLaplacian`], [`Taubin`] and the MLS projection of chapter 2
//!   ([`MlsProjection`]), behind the same [`Smoother`] trait;
//! - [`noise`]: the seeded noise protocol of the benchmarks;
//! - [`metrics`]: face-normal error, vertex-to-mesh distance ([`MeshDistance`]), Hausdorff
//!   distance, volume change, sharp-edge dihedral error ([`compare`] gathers them).
//!
//! ```no_run
//! use pss_core::mesh::HalfEdgeMesh;
//! use pss_denoise::{BilateralDenoiser, BilateralParams, Smoother};
//! # fn run(mesh: HalfEdgeMesh<f64>) -> Result<(), pss_denoise::DenoiseError> {
//! let params = BilateralParams::from_mesh(&mesh)?; // σ_c = mean edge, σ_s from the data
//! let smoothed = BilateralDenoiser::new(params)?.smooth(&mesh)?;
//! # Ok(()) }
//! ```

pub mod bilateral;
pub mod cloud;
pub mod error;
pub mod kernel;
pub mod laplacian;
mod layout;
pub mod metrics;
pub mod mls;
pub mod noise;
pub mod normal_filter;
mod parallel;
mod params;
pub mod smoother;
pub mod surface;
pub mod volume;

pub use bilateral::{
    BilateralDenoiser, BilateralParams, Passes, PickedParameters, VertexNormals,
    default_parameters, pick_parameters,
};
pub use cloud::{CloudDenoiser, CloudParams};
pub use error::DenoiseError;
pub use kernel::BilateralKernel;
pub use laplacian::{Taubin, UniformLaplacian};
pub use metrics::{DistanceStats, MeshDistance, Metrics, SharpEdgeError, compare};
pub use mls::MlsProjection;
pub use noise::{NoiseDirection, NoiseParams, add_noise};
pub use normal_filter::{
    BilateralNormals, FaceField, FaceGraph, GuidedNormals, NormalFilter, NormalFilteringDenoiser,
    NormalFilteringParams,
};
pub use pss_mls::BuiltinDomain;
pub use smoother::Smoother;
