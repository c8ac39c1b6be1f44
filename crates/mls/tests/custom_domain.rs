//! A reference domain written outside the crate, through the machinery the commands use: the
//! batch path ([`MlsSurface::project_points`], cell by cell of its grid), the per-query path,
//! and the tiles of [`pss_core::tiles`] with the halo of [`support_radius`] (how `pss
//! project` runs an input larger than a tile).
//!
//! The domain, [`HintedCentroidPlane`], is the weighted-PCA plane through the centroid whose
//! normal is the given one where the input has normals (a scanner's normals trusted), and the
//! PCA normal otherwise. It is written once as a [`DirectPlane`]; one copy opts into the
//! direct path ([`SpeedPaths::direct`]) and another does not, so the test also holds the
//! hook's promise: opting in changes the speed, not the result, beyond rounding.

use nalgebra::SymmetricEigen;
use pss_core::prelude::KdTreeIndex;
use pss_core::tiles::TilePlan;
use pss_core::{BoundingBox, Point3, Real, Vector3};
use pss_mls::surface::support_radius;
use pss_mls::{
    Degree, DirectPlane, Gaussian, MlsError, MlsSurface, QueryNeighbourhood, QueryPoint,
    ReferenceDomain, ReferencePlane, Scratch, SpeedPaths, Weight, WeightedSums, default_radius,
    find_direct,
};

/// The weighted-PCA plane through the centroid, with the hint as its normal where there is
/// one. `direct` says whether it opts into the surface's direct path.
#[derive(Clone, Copy, Debug)]
struct HintedCentroidPlane {
    direct: bool,
}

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
        Ok(ReferencePlane {
            offset: normal * normal.dot(&centroid),
            normal,
            iterations: 1,
            converged: true,
        })
    }
}

impl<S: Real> ReferenceDomain<S> for HintedCentroidPlane {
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
        if self.direct {
            SpeedPaths {
                first_reach: None,
                direct: Some(self),
            }
        } else {
            SpeedPaths::default()
        }
    }
}

/// A bumpy sphere (radius 1 ± 0.05 sin 5x sin 5y sin 5z) of `n` points, and its outward
/// radial directions as the input's normals.
fn bumpy_sphere(n: usize) -> (Vec<Point3<f64>>, Vec<Vector3<f64>>) {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let dirs: Vec<Vector3<f64>> = (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let rho = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            Vector3::new(rho * phi.cos(), rho * phi.sin(), z)
        })
        .collect();
    let points = dirs
        .iter()
        .map(|d| {
            let bump = 0.05 * (5.0 * d.x).sin() * (5.0 * d.y).sin() * (5.0 * d.z).sin();
            Point3::from(d * (1.0 + bump))
        })
        .collect();
    (points, dirs)
}

type Projected = Vec<Result<(Point3<f64>, Vector3<f64>), MlsError>>;

/// Every point projected in one batch, with or without the input's normals.
fn batch(
    points: &[Point3<f64>],
    normals: Option<&[Vector3<f64>]>,
    domain: HintedCentroidPlane,
) -> Projected {
    let index = KdTreeIndex::new(points);
    let weight = Gaussian::from_radius(default_radius(points, &index).unwrap()).unwrap();
    MlsSurface::new(points, &index, weight, domain, Degree::new(2).unwrap())
        .unwrap()
        .project_points(points, normals)
        .unwrap()
}

/// The largest distance between two runs' points, in units of `h`, and whether every
/// failure matches.
fn largest_gap(a: &Projected, b: &Projected, h: f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| match (x, y) {
            (Ok((p, _)), Ok((q, _))) => (p - q).norm() / h,
            (Err(_), Err(_)) => 0.0,
            _ => f64::INFINITY,
        })
        .fold(0.0, f64::max)
}

fn h_of(points: &[Point3<f64>]) -> f64 {
    let index = KdTreeIndex::new(points);
    Gaussian::from_radius(default_radius(points, &index).unwrap())
        .unwrap()
        .h()
}

/// Opting into the direct path changes only the order of the sums: the batch with and
/// without it agree to rounding, with the input's normals and without.
#[test]
fn a_domain_from_outside_gives_the_same_projection_on_either_path() {
    let (points, normals) = bumpy_sphere(6000);
    let h = h_of(&points);
    for normals in [Some(&normals[..]), None] {
        let fast = batch(&points, normals, HintedCentroidPlane { direct: true });
        let slow = batch(&points, normals, HintedCentroidPlane { direct: false });
        assert!(fast.iter().all(Result::is_ok), "every point projects");
        let gap = largest_gap(&fast, &slow, h);
        eprintln!(
            "normals {}: direct and generic paths {gap:e} h apart",
            normals.is_some()
        );
        // Measured: 2.4e-15·h with normals, 3.2e-15·h without. The two paths sum the same
        // terms in different orders (a few ulps of each sum), which the plane's eigenvector
        // and the fit's solve amplify by their conditions; 1e-12·h is 300 times the measure.
        assert!(gap <= 1e-12, "direct and generic paths {gap:e} h apart");
        // The projection lands on the bumpy sphere: within 0.2 h of its radius function
        // (the MLS smoothing of a bump of amplitude 0.05 at this h).
        for p in fast.iter().flatten() {
            let d = p.0.coords.normalize();
            let r = 1.0 + 0.05 * (5.0 * d.x).sin() * (5.0 * d.y).sin() * (5.0 * d.z).sin();
            assert!(
                (p.0.coords.norm() - r).abs() < 0.2 * h,
                "{:?} is {:e} h from the surface",
                p.0,
                (p.0.coords.norm() - r).abs() / h
            );
        }
    }
}

/// The batch (cell by cell) and one query at a time agree to rounding for the outside
/// domain, as they do for the built-in direct ones.
#[test]
fn a_domain_from_outside_gives_the_batch_result_one_query_at_a_time() {
    let (points, normals) = bumpy_sphere(3000);
    let index = KdTreeIndex::new(&points);
    let weight = Gaussian::from_radius(default_radius(&points, &index).unwrap()).unwrap();
    let h = weight.h();
    let surface = MlsSurface::new(
        &points,
        &index,
        weight,
        HintedCentroidPlane { direct: true },
        Degree::new(2).unwrap(),
    )
    .unwrap();
    let together = surface.project_points(&points, Some(&normals)).unwrap();
    let mut scratch = Scratch::default();
    let alone: Projected = points
        .iter()
        .zip(&normals)
        .enumerate()
        .map(|(i, (p, n))| {
            surface
                .project_with(p, Some(n), Some(i), &mut scratch)
                .map(|m| (m.point, m.normal))
        })
        .collect();
    let gap = largest_gap(&together, &alone, h);
    eprintln!("batch and single queries {gap:e} h apart");
    // Measured 2.3e-15·h; the bound as above.
    assert!(gap <= 1e-12, "batch and single queries {gap:e} h apart");
}

/// Through tiles with the halo of `support_radius`, each tile's own points projected over
/// its data (core and halo) give, bit for bit, the whole set's batch: what `pss project`
/// relies on to run an input larger than memory, here for a domain it has never seen.
#[test]
fn a_domain_from_outside_runs_through_tiles_bit_for_bit() {
    let (points, normals) = bumpy_sphere(20_000);
    let index = KdTreeIndex::new(&points);
    let weight = Gaussian::from_radius(default_radius(&points, &index).unwrap()).unwrap();
    let domain = HintedCentroidPlane { direct: true };
    let halo = support_radius(&weight, &domain);
    let whole = MlsSurface::new(&points, &index, weight, domain, Degree::new(2).unwrap())
        .unwrap()
        .project_points(&points, Some(&normals))
        .unwrap();
    let bounds = BoundingBox::of_points(&points).unwrap();
    let plan = TilePlan::new(&bounds, &points, points.len() as u64, 4000, halo).unwrap();
    assert!(plan.tiles().len() >= 4, "{} tiles", plan.tiles().len());
    let mut seen = vec![false; points.len()];
    for tile in plan.tiles() {
        let data_box = tile.data_box(halo);
        let data: Vec<usize> = (0..points.len())
            .filter(|&i| data_box.contains(&points[i]))
            .collect();
        let tile_points: Vec<Point3<f64>> = data.iter().map(|&i| points[i]).collect();
        let tile_normals: Vec<Vector3<f64>> = data.iter().map(|&i| normals[i]).collect();
        let tile_index = KdTreeIndex::new(&tile_points);
        let surface = MlsSurface::new(
            &tile_points,
            &tile_index,
            weight,
            domain,
            Degree::new(2).unwrap(),
        )
        .unwrap();
        let own: Vec<usize> = (0..data.len())
            .filter(|&k| plan.tile_of(&tile_points[k]) == tile.id)
            .collect();
        let queries: Vec<Point3<f64>> = own.iter().map(|&k| tile_points[k]).collect();
        let hints: Vec<Vector3<f64>> = own.iter().map(|&k| tile_normals[k]).collect();
        let results = surface.project_points(&queries, Some(&hints)).unwrap();
        for (&k, result) in own.iter().zip(results) {
            let i = data[k];
            assert!(!seen[i], "point {i} in two cores");
            seen[i] = true;
            let (p, n) = result.unwrap();
            let (wp, wn) = whole[i].as_ref().unwrap();
            assert_eq!((p, n), (*wp, *wn), "point {i} in tile {}", tile.id);
        }
    }
    assert!(seen.iter().all(|&s| s), "every point in one core");
}
