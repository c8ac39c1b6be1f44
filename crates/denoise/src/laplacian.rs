//! The smoothing baselines: the uniform ("umbrella") Laplacian and Taubin's λ|μ filter
//! (Taubin 1995, the reference of section 4.2.3), behind [`Smoother`] like the bilateral
//! filter, so that users can compare and the tests have something to beat.

use pss_core::mesh::{HalfEdgeMesh, VertexId};
use pss_core::{Point3, Real, Vector3};
use rayon::prelude::*;

use crate::error::DenoiseError;
use crate::smoother::{Smoother, check_finite};

/// One Jacobi step of the uniform Laplacian with factor `factor`: every vertex moves by
/// `factor · (mean of its 1-ring − itself)`, from the positions of `mesh`. Boundary vertices
/// stay when `fix_boundary`; isolated vertices always stay. Neighbours are summed in the
/// mesh's counter-clockwise order, so the bits do not depend on the thread count.
fn umbrella_step<S: Real>(mesh: &HalfEdgeMesh<S>, factor: S, fix_boundary: bool) -> Vec<Point3<S>> {
    (0..mesh.vertex_count())
        .into_par_iter()
        .map(|i| {
            let v = VertexId(i as u32);
            let p = mesh.position(v);
            if fix_boundary && mesh.is_boundary_vertex(v) {
                return p;
            }
            let (sum, count) = mesh
                .neighbours(v)
                .fold((Vector3::zeros(), 0usize), |(s, c), u| {
                    (s + mesh.position(u).coords, c + 1)
                });
            if count == 0 {
                return p;
            }
            let mean = sum / S::of_usize(count);
            p + (mean - p.coords) * factor
        })
        .collect()
}

fn check_factor<S: Real>(name: &'static str, value: S) -> Result<(), DenoiseError> {
    if value.is_finite_value() {
        Ok(())
    } else {
        Err(DenoiseError::InvalidParameter {
            name,
            value: value.to_string(),
            reason: "it must be finite",
        })
    }
}

/// The uniform Laplacian smoother: `p ← p + λ (mean(1-ring) − p)`, `iterations` times
/// (Jacobi).
///
/// With the defaults (`λ = 1/2`, boundary fixed) one iteration is exactly OpenMesh's
/// `JacobiLaplaceSmootherT` with uniform weights, `Tangential_and_Normal`, `C0` (which moves
/// each active vertex by half its umbrella vector and leaves boundary vertices inactive); the
/// `openmesh` reference tests check it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UniformLaplacian<S: Real> {
    /// The step factor λ; 0 < λ ≤ 1 shrinks noise (and the mesh).
    pub lambda: S,
    /// Number of steps.
    pub iterations: usize,
    /// Keep boundary vertices in place (otherwise an open border shrinks inwards).
    pub fix_boundary: bool,
}

impl<S: Real> UniformLaplacian<S> {
    /// λ = 1/2, boundary fixed, `iterations` steps.
    pub fn new(iterations: usize) -> Self {
        UniformLaplacian {
            lambda: S::of_f64(0.5),
            iterations,
            fix_boundary: true,
        }
    }
}

impl<S: Real> Smoother<S> for UniformLaplacian<S> {
    fn name(&self) -> String {
        format!("laplacian(λ={}, {} it)", self.lambda, self.iterations)
    }

    fn smooth(&self, mesh: &HalfEdgeMesh<S>) -> Result<Vec<Point3<S>>, DenoiseError> {
        check_factor("lambda", self.lambda)?;
        let mut work = mesh.clone();
        for iteration in 1..=self.iterations {
            let next = umbrella_step(&work, self.lambda, self.fix_boundary);
            check_finite(&next, iteration)?;
            work.set_positions(next)?;
        }
        Ok(work.into_positions())
    }
}

/// Taubin's λ|μ smoother (Taubin 1995, *A signal processing approach to fair surface
/// design*): each iteration is a uniform Laplacian step with `λ > 0` (shrink) followed by one
/// with `μ < −λ` (inflate), a low-pass filter that does not shrink the mesh as a whole.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Taubin<S: Real> {
    /// The shrinking factor, `0 < λ < 1`.
    pub lambda: S,
    /// The inflating factor, `μ < −λ`.
    pub mu: S,
    /// Number of λ|μ pairs.
    pub iterations: usize,
    /// Keep boundary vertices in place.
    pub fix_boundary: bool,
}

impl<S: Real> Taubin<S> {
    /// Taubin's usual choice λ = 0.33, μ = −0.34 (pass-band k_PB = 1/λ + 1/μ ≈ 0.09),
    /// boundary fixed, `iterations` pairs.
    pub fn new(iterations: usize) -> Self {
        Taubin {
            lambda: S::of_f64(0.33),
            mu: S::of_f64(-0.34),
            iterations,
            fix_boundary: true,
        }
    }
}

impl<S: Real> Smoother<S> for Taubin<S> {
    fn name(&self) -> String {
        format!(
            "taubin(λ={}, μ={}, {} it)",
            self.lambda, self.mu, self.iterations
        )
    }

    fn smooth(&self, mesh: &HalfEdgeMesh<S>) -> Result<Vec<Point3<S>>, DenoiseError> {
        check_factor("lambda", self.lambda)?;
        check_factor("mu", self.mu)?;
        if !(self.lambda > S::zero() && self.mu < -self.lambda) {
            return Err(DenoiseError::InvalidParameter {
                name: "mu",
                value: format!("{} with lambda = {}", self.mu, self.lambda),
                reason: "Taubin smoothing needs lambda > 0 and mu < -lambda",
            });
        }
        let mut work = mesh.clone();
        for iteration in 1..=self.iterations {
            for factor in [self.lambda, self.mu] {
                let next = umbrella_step(&work, factor, self.fix_boundary);
                check_finite(&next, iteration)?;
                work.set_positions(next)?;
            }
        }
        Ok(work.into_positions())
    }
}
