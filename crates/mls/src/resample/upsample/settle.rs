//! Settling an inserted point onto the surface: projecting it again until a projection moves
//! it by at most the tolerance, with Aitken's extrapolation where the iterates converge
//! slowly along one line.

use pss_core::{Point3, Real, SpatialIndex};

use crate::domain::ReferenceDomain;
use crate::resample::{of_f64, to_f64};
use crate::surface::{MlsSurface, Projection, Scratch};
use crate::weight::Weight;

/// Where two plain moves of a settling point in a row, from its second projection on, lie
/// along nearly one line (|cosine| above [`MIN_ALIGNMENT`]) and the second is ρ times the
/// first with |ρ| between this and [`MAX_EXTRAPOLATED_RATIO`] (ρ < 0 where the iterates
/// overshoot and alternate about the fixed point), the next projection starts from the fixed
/// point that a linear convergence at that ρ predicts (Aitken's extrapolation) rather than
/// from the last point (see [`settle`]). Below this |ρ| plain steps converge fast enough.
const MIN_EXTRAPOLATED_RATIO: f64 = 0.03;

/// See [`MIN_EXTRAPOLATED_RATIO`].
const MAX_EXTRAPOLATED_RATIO: f64 = 0.95;

/// See [`MIN_EXTRAPOLATED_RATIO`].
const MIN_ALIGNMENT: f64 = 0.99;

/// Most projections of one inserted point while it settles (see [`settle`]).
const MAX_SETTLE_STEPS: usize = 12;

/// A point that [`settle`] accepted, with its projection onto the surface, which moves it by
/// at most the settle tolerance; the normal and local model are the projection's.
pub(super) struct Settled<S: Real> {
    pub(super) point: Point3<S>,
    pub(super) projection: Projection<S>,
}

/// Projects `x` until a projection moves it by at most `tolerance`, and returns the point
/// it started from: a point whose own projection is verified to move it by at most
/// `tolerance` (not that projection's unverified result). No normal hint is given, so that
/// the point settles under the operator exactly as a later plain projection applies it.
/// `None` when a projection fails, or it does not settle in [`MAX_SETTLE_STEPS`], or,
/// unless `patient`, from the third projection on a move is over half the one before
/// (where the operator jumps, its iterates can cycle).
///
/// The iterates converge linearly: each move is about ρ times the one before (|ρ| small
/// typically, larger where the weights change fast; ρ < 0 on many centres: the iterates
/// alternate about the fixed point along the normal). The first move, from the lifted
/// start, follows no such rate. Where two later plain moves in a row show a slow ρ along
/// one line, the next projection starts from the fixed point that ρ predicts (see
/// [`MIN_EXTRAPOLATED_RATIO`]).
/// Whichever way a point was reached, it is accepted only once its own projection has been
/// computed and moves it by at most `tolerance`: where the operator jumps (at the weight's
/// neglect radius, say) neither a prediction nor a projection's result can be trusted
/// unseen, but a projected-again point moves by exactly what was checked.
pub(super) fn settle<S, I, W, D>(
    surface: &MlsSurface<'_, S, I, W, D>,
    mut x: Point3<S>,
    tolerance: f64,
    patient: bool,
    scratch: &mut Scratch<S>,
) -> Option<Settled<S>>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    let mut previous = f64::INFINITY;
    // The move of the last projection that started where the one before it ended.
    let mut plain: Option<nalgebra::Vector3<f64>> = None;
    for step in 0..MAX_SETTLE_STEPS {
        let p = surface.project_with(&x, None, None, scratch).ok()?;
        let d = to_f64(&p.point) - to_f64(&x);
        let m = d.norm();
        if m <= tolerance {
            return Some(Settled {
                point: x,
                projection: p,
            });
        }
        // Near a fixed point the moves shrink by a factor of about 0.02 a projection; moves
        // that stop halving from the third on are a cycle, not a slow approach.
        if !patient && step >= 2 && m > 0.5 * previous {
            return None;
        }
        previous = m;
        // The signed ratio of this move to the one before, when both were plain steps after
        // the first, and the cosine between them.
        let ratio = plain.filter(|_| step >= 2).map(|q| {
            let cos = d.dot(&q) / (m * q.norm());
            ((m / q.norm()).copysign(cos), cos.abs())
        });
        match ratio {
            Some((rho, cos))
                if rho.abs() > MIN_EXTRAPOLATED_RATIO
                    && rho.abs() < MAX_EXTRAPOLATED_RATIO
                    && cos > MIN_ALIGNMENT =>
            {
                x = of_f64(&(to_f64(&p.point) + d * (rho / (1.0 - rho))));
                plain = None;
            }
            _ => {
                x = p.point;
                plain = Some(d);
            }
        }
    }
    None
}
