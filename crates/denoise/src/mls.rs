//! The MLS-projection smoothing baseline: every vertex projected onto the moving least
//! squares surface of the mesh's own vertices (the point set surface of thesis chapter 2,
//! section 2.2.1), through [`pss_mls`], behind the same [`Smoother`] trait as the bilateral
//! filter.
//!
//! The PSS is a smooth surface, so the projection removes noise but also rounds sharp
//! features: the thesis's motivation for the feature-preserving filter of chapter 4 (see
//! its introduction). This smoother is the yardstick for that claim.

use pss_core::mesh::HalfEdgeMesh;
use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, Real, Vector3};
use pss_mls::{
    BuiltinDomain, Degree, FixedPlane, Gaussian, MlsSurface, PcaPlane, ReferenceDomain,
    ThesisSolver,
};

use crate::error::{DenoiseError, positive};
use crate::smoother::{Smoother, check_finite};

/// The MLS-projection smoother: `iterations` times, the MLS surface of the current vertex
/// positions is built (a kd-tree over them, a Gaussian weight, a polynomial of `degree`
/// over `domain`'s plane) and every vertex is replaced by its projection P(v), the
/// vertex normal of the mesh passed as the orientation hint.
///
/// A vertex whose projection fails (too few neighbours, an ill-conditioned fit: an
/// [`pss_mls::MlsError`]) keeps its position; [`MlsProjection::smooth_counting`] says how
/// many did. The projection is parallel in pss-mls and gives the same bits at any thread
/// count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MlsProjection<S: Real> {
    /// The neglect radius of the Gaussian weight (`h = radius / 2.63`,
    /// [`Gaussian::from_radius`]); `None` takes [`pss_mls::default_radius`] of the vertices
    /// (3.6 mean spacings), larger smooths more.
    pub radius: Option<S>,
    /// The degree of the local polynomial (Eq. 2.3), 0 to 4.
    pub degree: usize,
    /// Projection passes.
    pub iterations: usize,
    /// The reference domain.
    pub domain: BuiltinDomain,
}

impl<S: Real> Default for MlsProjection<S> {
    /// The default radius, degree 2, one pass, the thesis's solver.
    fn default() -> Self {
        MlsProjection {
            radius: None,
            degree: 2,
            iterations: 1,
            domain: BuiltinDomain::Thesis,
        }
    }
}

impl<S: Real> MlsProjection<S> {
    /// [`Smoother::smooth`], with the number of projections that failed (summed over the
    /// passes): those vertices kept their positions.
    pub fn smooth_counting(
        &self,
        mesh: &HalfEdgeMesh<S>,
    ) -> Result<(Vec<Point3<S>>, usize), DenoiseError> {
        let degree = Degree::new(self.degree).map_err(|_| DenoiseError::InvalidParameter {
            name: "degree",
            value: self.degree.to_string(),
            reason: "the MLS polynomial has degree 0 to 4",
        })?;
        if let Some(r) = self.radius {
            positive("radius", r)?;
        }
        let mut work = mesh.clone();
        let mut failed = 0;
        for iteration in 1..=self.iterations {
            let (next, f) = match self.domain {
                BuiltinDomain::Thesis => self.pass(&work, degree, ThesisSolver::default())?,
                BuiltinDomain::Fixed => self.pass(&work, degree, FixedPlane)?,
                BuiltinDomain::Pca => self.pass(&work, degree, PcaPlane)?,
            };
            failed += f;
            check_finite(&next, iteration)?;
            work.set_positions(next)?;
        }
        Ok((work.into_positions(), failed))
    }

    /// One projection of every vertex onto the MLS surface of `mesh`'s positions.
    fn pass<D: ReferenceDomain<S>>(
        &self,
        mesh: &HalfEdgeMesh<S>,
        degree: Degree,
        domain: D,
    ) -> Result<(Vec<Point3<S>>, usize), DenoiseError> {
        let points = mesh.positions();
        let index = KdTreeIndex::new(points);
        let radius = match self.radius {
            Some(r) => r,
            None => pss_mls::default_radius(points, &index)?,
        };
        let surface = MlsSurface::new(
            points,
            &index,
            Gaussian::from_radius(radius)?,
            domain,
            degree,
        )?;
        let normals: Vec<Vector3<S>> = mesh.vertex_normals();
        let projected = surface.project_all(points, Some(&normals))?;
        let mut failed = 0;
        let out = projected
            .into_iter()
            .zip(points)
            .map(|(r, p)| match r {
                Ok(projection) => projection.point,
                Err(_) => {
                    failed += 1;
                    *p
                }
            })
            .collect();
        Ok((out, failed))
    }
}

impl<S: Real> Smoother<S> for MlsProjection<S> {
    fn name(&self) -> String {
        let radius = match self.radius {
            Some(r) => format!("r={:.4}", r.as_f64()),
            None => "default r".into(),
        };
        format!(
            "mls({radius}, degree {}, {} it, {})",
            self.degree,
            self.iterations,
            match self.domain {
                BuiltinDomain::Thesis => "thesis solver",
                BuiltinDomain::Fixed => "fixed plane",
                BuiltinDomain::Pca => "pca plane",
            }
        )
    }

    fn smooth(&self, mesh: &HalfEdgeMesh<S>) -> Result<Vec<Point3<S>>, DenoiseError> {
        self.smooth_counting(mesh).map(|(p, _)| p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A noisy `n × n` grid on z = 0 (deterministic bumps).
    fn bumpy_grid(n: usize) -> HalfEdgeMesh<f64> {
        let mut p = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let z = 0.1 * (((i * 7 + j * 13) % 5) as f64 - 2.0);
                p.push(Point3::new(i as f64, j as f64, z));
            }
        }
        let mut t = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = (j * n + i) as u32;
                t.push([a, a + 1, a + n as u32 + 1]);
                t.push([a, a + n as u32 + 1, a + n as u32]);
            }
        }
        HalfEdgeMesh::from_triangles(p, &t).unwrap()
    }

    fn rms_z(p: &[Point3<f64>]) -> f64 {
        (p.iter().map(|q| q.z * q.z).sum::<f64>() / p.len() as f64).sqrt()
    }

    #[test]
    fn flattens_a_noisy_plane_with_either_domain() {
        let mesh = bumpy_grid(16);
        for domain in [BuiltinDomain::Thesis, BuiltinDomain::Pca] {
            let s = MlsProjection {
                domain,
                ..MlsProjection::default()
            };
            let (out, failed) = s.smooth_counting(&mesh).unwrap();
            assert!(
                failed < mesh.vertex_count() / 10,
                "{domain:?}: {failed} failed"
            );
            let (before, after) = (rms_z(mesh.positions()), rms_z(&out));
            assert!(after < 0.5 * before, "{domain:?}: rms {before} -> {after}");
        }
    }

    #[test]
    fn rejects_bad_parameters_and_counts_failures() {
        let mesh = bumpy_grid(6);
        let bad = MlsProjection {
            degree: 7,
            ..MlsProjection::default()
        };
        assert!(bad.smooth(&mesh).is_err());
        let bad = MlsProjection {
            radius: Some(-1.0),
            ..MlsProjection::default()
        };
        assert!(bad.smooth(&mesh).is_err());
        // A radius below the spacing leaves every vertex without neighbours: all fail and
        // keep their positions.
        let tiny = MlsProjection {
            radius: Some(1e-3),
            ..MlsProjection::default()
        };
        let (out, failed) = tiny.smooth_counting(&mesh).unwrap();
        assert_eq!(failed, mesh.vertex_count());
        assert_eq!(out, mesh.positions());
    }
}
