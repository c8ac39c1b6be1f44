//! The check discs of a down-sampling with an error bound (section 2.4.1): samples of S_P
//! about each input point, and the first-order bound of the error ‖P_R(x) − P_P(x)‖ over
//! each disc from its samples. [`downsample`](fn@super::downsample) checks each removal over
//! them; [`bounded_error`] measures a reduced set from scratch.

use pss_core::spatial::KdTreeIndex;
use pss_core::{Point3, Real, SpatialIndex};

use super::{DistanceOptions, Mls, ResampleError, check_finite, of_f64, to_f64};
use crate::domain::ReferenceDomain;
use crate::surface::MlsSurface;
use crate::weight::Weight;

type V3 = nalgebra::Vector3<f64>;

/// Samples per check disc: the centre and [`RING`] points around it.
pub(super) const DISC: usize = 1 + RING;

/// Points on the rim of a check disc, evenly spaced.
const RING: usize = 6;

/// The check discs of a down-sampling with an error bound, and their targets P_P(x).
///
/// The independent measure of d(S_P, S_R) ([`distance`](fn@super::distance)) samples S_P
/// within `jitter`·h (¼h by default) of each input point; so does the check. Around each
/// input point p the disc has its centre y = P_P(p) and [`RING`] points P_P(y + ρ t_j) with
/// ρ = ¼h and t_j unit tangents at angles 2πj/[`RING`] about the normal of S_P at y: the
/// samples are on S_P (projected), their targets are P_P(x) again (the fast domains are not
/// idempotent projections, and the independent measure takes the same second step). A disc
/// any of whose samples fails to project is left out. Positions come in groups of [`DISC`],
/// centre first.
#[allow(clippy::type_complexity)]
pub(super) fn check_discs<S, I, W, D>(
    points: &[Point3<S>],
    reference: &MlsSurface<'_, S, I, W, D>,
    h: f64,
) -> Result<(Vec<Point3<S>>, Vec<Point3<S>>), ResampleError>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    let rho = DistanceOptions::default().jitter * h;
    let centres = reference.project_points(points, None)?;
    let mut rims = Vec::with_capacity(points.len() * DISC);
    for (y, n) in centres.iter().flatten() {
        let (y, n) = (to_f64(y), to_f64(&Point3::from(*n)).coords);
        // A tangent frame from the axis least aligned with n.
        let axis = if n.x.abs() <= n.y.abs() && n.x.abs() <= n.z.abs() {
            V3::x()
        } else if n.y.abs() <= n.z.abs() {
            V3::y()
        } else {
            V3::z()
        };
        let t1 = n.cross(&axis).normalize();
        let t2 = n.cross(&t1);
        rims.push(of_f64(&y));
        for j in 0..RING {
            let a = std::f64::consts::TAU * j as f64 / RING as f64;
            rims.push(of_f64(&(y + (t1 * a.cos() + t2 * a.sin()) * rho)));
        }
    }
    // Centres are projected already; the rim points once more, then every target.
    let on: Vec<Option<Point3<S>>> = reference
        .project_points(&rims, None)?
        .into_iter()
        .enumerate()
        .map(|(k, r)| {
            if k % DISC == 0 {
                Some(rims[k])
            } else {
                r.ok().map(|(x, _)| x)
            }
        })
        .collect();
    let samples: Vec<Point3<S>> = on
        .chunks(DISC)
        .filter(|d| d.iter().all(Option::is_some))
        .flatten()
        .flatten()
        .copied()
        .collect();
    let targets = reference.project_points(&samples, None)?;
    let mut positions = Vec::with_capacity(samples.len());
    let mut goals = Vec::with_capacity(samples.len());
    for (disc, goal) in samples.chunks(DISC).zip(targets.chunks(DISC)) {
        if goal.iter().all(Result::is_ok) {
            positions.extend_from_slice(disc);
            goals.extend(goal.iter().flatten().map(|(t, _)| *t));
        }
    }
    Ok((positions, goals))
}

/// The error that [`downsample`](fn@super::downsample)'s bound holds, computed from scratch:
/// the largest, over the check discs of `points` (the input, on S_P), of the first-order
/// bound of ‖P_R(x) − P_P(x)‖ over the disc, where R is `reduced` (the kept positions, with
/// their own index) and both surfaces are built by `mls`. Infinite where S_R is undefined
/// at a sample.
///
/// A check disc is centred at the projection y = P_P(p) of an input point and has six rim
/// points P_P(y + ¼h·t_j) about it (unit tangents 60° apart); its bound is the largest error
/// at its samples plus ⅔ of the largest change from the centre to the rim, a Lipschitz
/// estimate of the error between samples (exact in its assumptions for an error linear over
/// the disc). Discs with a sample that does not project onto S_P are left out.
pub fn bounded_error<S, W, D>(
    points: &[Point3<S>],
    reduced: &[Point3<S>],
    mls: &Mls<W, D>,
) -> Result<f64, ResampleError>
where
    S: Real,
    W: Weight<S> + Clone,
    D: ReferenceDomain<S> + Clone,
{
    check_finite(points)?;
    check_finite(reduced)?;
    let index = KdTreeIndex::new(points);
    let reference = mls.surface(points, &index)?;
    let (positions, targets) = check_discs(points, &reference, mls.weight.h().as_f64())?;
    let reduced_index = KdTreeIndex::new(reduced);
    let surface = mls.surface(reduced, &reduced_index)?;
    let errors: Vec<Option<V3>> = surface
        .project_points(&positions, None)?
        .into_iter()
        .zip(&targets)
        .map(|(r, t)| r.ok().map(|(p, _)| to_f64(&p) - to_f64(t)))
        .collect();
    Ok(errors.chunks(DISC).map(disc_bound).fold(0.0, f64::max))
}

/// A first-order bound on ‖E‖ over a check disc, from E = P_R − P_P at its centre and
/// rim ([`check_discs`]): max_j ‖E_j‖ + ⅔·max_j ‖E_j − E_0‖, infinite where S_R is undefined
/// at a sample.
///
/// Every point of a disc of radius ρ lies within ρ/√3 of its centre or of one of the six
/// rim points (the covering radius of the pattern, reached at ρ/√3 from the centre midway
/// between two rim directions). If E is Lipschitz over the disc with constant L, ‖E‖ is at
/// most the sampled maximum plus L·ρ/√3; L is estimated by the differences from the centre
/// along the six directions, max_j ‖E_j − E_0‖/ρ, divided by cos 30° because the direction
/// of steepest change is within 30° of a sampled one (exact for a linear E). Together:
/// ρ/√3 · 1/(ρ cos 30°) = ⅔.
pub(super) fn disc_bound(disc: &[Option<V3>]) -> f64 {
    let Some(Some(centre)) = disc.first() else {
        return f64::INFINITY;
    };
    let mut largest = centre.norm();
    let mut change: f64 = 0.0;
    for e in &disc[1..] {
        match e {
            Some(e) => {
                largest = largest.max(e.norm());
                change = change.max((e - centre).norm());
            }
            None => return f64::INFINITY,
        }
    }
    largest + change * (2.0 / 3.0)
}
