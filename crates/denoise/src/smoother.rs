//! The one trait behind every mesh smoother of the crate, so that the bilateral filter and
//! its baselines are run, timed and measured the same way.

use pss_core::mesh::HalfEdgeMesh;
use pss_core::{Point3, Real};

use crate::error::DenoiseError;

/// A mesh smoother: a mesh in, its new vertex positions out (one per vertex, in vertex
/// order), after the smoother's own number of iterations. The connectivity never changes.
///
/// Implementations: [`crate::BilateralDenoiser`] (the thesis's filter, chapter 4),
/// [`crate::UniformLaplacian`], [`crate::Taubin`] and [`crate::MlsProjection`] (the
/// baselines). They take the mesh by
/// reference and are `Send + Sync`, so one value can smooth many meshes, from any thread.
/// Every implementation here gives the same bits at any thread count.
pub trait Smoother<S: Real>: Send + Sync {
    /// A short name with the parameters, for reports: `bilateral(σc=…, σs=…, 3 it)`.
    fn name(&self) -> String;

    /// The smoothed positions of `mesh`'s vertices.
    fn smooth(&self, mesh: &HalfEdgeMesh<S>) -> Result<Vec<Point3<S>>, DenoiseError>;
}

/// Fails with [`DenoiseError::NonFinite`] naming the first vertex that is not finite.
pub(crate) fn check_finite<S: Real>(
    positions: &[Point3<S>],
    iteration: usize,
) -> Result<(), DenoiseError> {
    match positions
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite_value()))
    {
        Some(vertex) => Err(DenoiseError::NonFinite { vertex, iteration }),
        None => Ok(()),
    }
}
