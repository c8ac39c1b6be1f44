//! A reference domain defined outside pss-mls: the weighted-PCA plane through the centroid
//! whose normal is the input's normal where it has one (a scanner's normals trusted), the PCA
//! normal otherwise.
//!
//! A domain says how far q may move from r ([`ReferenceDomain::reach`]) and finds its plane
//! ([`ReferenceDomain::find`]); that is all it must write. This one is a *direct* domain (its
//! plane is made of the neighbourhood's sums weighed at r), so it also opts into the
//! surface's direct path through [`ReferenceDomain::speed_paths`]: the surface then weighs
//! each neighbourhood once, in bulk. The example runs it both ways and prints how far apart
//! the results are (rounding only) and how long each took.
//!
//! Run with `cargo run --release -p pss-mls --example custom_domain`.

use std::time::Instant;

use nalgebra::SymmetricEigen;
use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, Real, Vector3};
use pss_mls::{
    Degree, DirectPlane, Gaussian, MlsError, MlsSurface, QueryNeighbourhood, QueryPoint,
    ReferenceDomain, ReferencePlane, SpeedPaths, Weight, WeightedSums, default_radius, find_direct,
};

/// The weighted-PCA plane through the centroid, with the input's normal where there is one.
/// `direct` says whether it opts into the direct path.
#[derive(Clone, Copy)]
struct HintedCentroidPlane {
    direct: bool,
}

/// The plane, once, from the weighted sums at r: both paths call this.
impl DirectPlane for HintedCentroidPlane {
    fn plane(
        &self,
        sums: &dyn WeightedSums,
        hint: Option<&nalgebra::Vector3<f64>>,
        at: QueryPoint,
    ) -> Result<ReferencePlane, MlsError> {
        if sums.live() < 3 {
            return Err(MlsError::TooFewNeighbours {
                at,
                found: sums.live(),
                needed: 3,
                step: "the centroid plane".into(),
            });
        }
        let (sum, first) = sums.first_moments();
        let centroid = first / sum;
        let normal = match hint {
            Some(n) => *n,
            None => {
                let eigen = SymmetricEigen::new(sums.covariance_about(&centroid));
                eigen
                    .eigenvectors
                    .column(eigen.eigenvalues.imin())
                    .into_owned()
            }
        };
        // q is the foot of r on the plane through the centroid.
        Ok(ReferencePlane {
            offset: normal * normal.dot(&centroid),
            normal,
            iterations: 1,
            converged: true,
        })
    }
}

impl<S: Real> ReferenceDomain<S> for HintedCentroidPlane {
    /// The plane is weighed from r alone: no neighbour beyond the weight's radius of r.
    fn reach(&self) -> f64 {
        0.0
    }

    fn find<W: Weight<S> + ?Sized>(
        &self,
        hood: &QueryNeighbourhood<'_>,
        weight: &W,
    ) -> Result<ReferencePlane, MlsError> {
        find_direct(self, hood, weight)
    }

    fn speed_paths(&self) -> SpeedPaths<'_> {
        SpeedPaths {
            first_reach: None,
            direct: self.direct.then_some(self as &dyn DirectPlane),
        }
    }
}

fn main() -> Result<(), MlsError> {
    // 200,000 points on a bumpy sphere, with their radial directions as normals.
    let n = 200_000;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let normals: Vec<Vector3<f64>> = (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let rho = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            Vector3::new(rho * phi.cos(), rho * phi.sin(), z)
        })
        .collect();
    let points: Vec<Point3<f64>> = normals
        .iter()
        .map(|d| Point3::from(d * (1.0 + 0.05 * (5.0 * d.x).sin() * (5.0 * d.y).sin())))
        .collect();
    let index = KdTreeIndex::new(&points);
    let weight = Gaussian::from_radius(default_radius(&points, &index)?)?;
    let h = weight.h();
    println!("{n} points, h = {h:.3e}, degree 2, the centroid plane with the input's normals");
    let mut runs = Vec::new();
    for direct in [false, true] {
        let surface = MlsSurface::new(
            &points,
            &index,
            weight,
            HintedCentroidPlane { direct },
            Degree::new(2)?,
        )?;
        let start = Instant::now();
        let projected = surface.project_points(&points, Some(&normals))?;
        let seconds = start.elapsed().as_secs_f64();
        let failed = projected.iter().filter(|p| p.is_err()).count();
        println!(
            "{}: {seconds:.2} s, {:.0} points/s, {failed} failed",
            if direct {
                "direct path "
            } else {
                "generic path"
            },
            n as f64 / seconds
        );
        runs.push(projected);
    }
    let gap = runs[0]
        .iter()
        .zip(&runs[1])
        .filter_map(|(a, b)| Some((a.as_ref().ok()?.0 - b.as_ref().ok()?.0).norm()))
        .fold(0.0, f64::max);
    println!("largest difference between the paths: {:.1e} h", gap / h);
    Ok(())
}
