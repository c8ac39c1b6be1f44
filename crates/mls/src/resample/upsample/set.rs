//! The set as the up-sampling sees it: each point's normal, local model and last judgement;
//! the largest empty circle about a point; the plan, refinement and settling of one pick.

use pss_core::spatial::DynamicIndex;
use pss_core::{Point3, Real, SpatialIndex, Vector3};

use super::Context;
use super::settle::{Settled, settle};
use crate::basis::Polynomial;
use crate::domain::ReferenceDomain;
use crate::frame::Frame;
use crate::resample::circle::{EmptyCircle, Planar, RefineLimits};
use crate::resample::{ResampleError, of_f64, to_f64};
use crate::surface::{MlsSurface, Projection, Scratch};
use crate::weight::Weight;

/// The disc about a picked point where its plane is trusted for refinement: this fraction
/// of the radius of curvature (1/max |κ|) at the point. There the surface's normal turns by
/// at most about this many radians from the plane's.
const TRUST_CURVATURE: f64 = 0.35;

/// The disc about a picked point where its plane is trusted for refinement is also at most
/// this many times the radius of its largest empty circle: a refinement fills about that
/// hole, not the whole neighbourhood.
const TRUST_CIRCLES: f64 = 4.0;

/// Most centres one refinement inserts.
pub(super) const MAX_REFINED: usize = 4096;

/// Circles of a refinement must lie within this fraction of the gathered radius: a point
/// outside the gathered ball can project onto the plane only beyond it where the surface
/// rises from the plane by less than about 0.3 of that radius.
const COMPLETE: f64 = 0.95;

/// The focus of a refinement's settling projections (see [`Set::settle_centres`]) reaches
/// this fraction of the gather radius beyond the farthest start: the iterates typically move
/// far less than that from their starts, and a query beyond the focus is answered by the
/// index, only slower.
const FOCUS_SLACK: f64 = 0.05;

/// What is known about one point of the set.
pub(super) struct Set {
    pub(super) positions: Vec<nalgebra::Point3<f64>>,
    /// The surface normal at each point (zero for an input point whose projection failed).
    pub(super) normals: Vec<nalgebra::Vector3<f64>>,
    /// The local model of each point's projection; `None` where it failed.
    pub(super) models: Vec<Option<Model>>,
    pub(super) judged: Vec<Judged>,
    /// Points whose own circle's centre was refused; they stay retired.
    pub(super) refused: Vec<bool>,
}

/// A point's last judgement, with the distance of its k-th nearest then: its circle stays
/// the same until a point is inserted within that distance.
#[derive(Clone, Copy, Debug)]
pub(super) enum Judged {
    /// Not judged since its neighbourhood last changed.
    Open,
    /// Its largest empty circle is at most the bound.
    Within { reach: f64 },
    /// Its largest empty circle has this radius, above the bound.
    Above { reach: f64, radius: f64 },
}

/// The local model of a projection: the frame and polynomial of Eq. 2.3, and the largest
/// principal curvature's magnitude.
#[derive(Clone, Copy, Debug)]
pub(super) struct Model {
    frame: Frame<f64>,
    polynomial: Polynomial<f64>,
    curvature: f64,
}

impl Model {
    fn of<S: Real>(p: &Projection<S>) -> Self {
        Model {
            frame: p.frame.cast(),
            polynomial: p.polynomial.cast(),
            curvature: p
                .curvature
                .k1
                .as_f64()
                .abs()
                .max(p.curvature.k2.as_f64().abs()),
        }
    }

    /// `w` moved along the frame's normal onto the polynomial's graph, and the surface's
    /// unit normal there.
    fn lift(&self, w: &nalgebra::Point3<f64>) -> (nalgebra::Point3<f64>, nalgebra::Vector3<f64>) {
        let l = self.frame.to_local(w);
        let g = self.polynomial.value(l.x, l.y);
        let [gx, gy] = self.polynomial.gradient(l.x, l.y);
        let n = (self.frame.normal - self.frame.u * gx - self.frame.v * gy).normalize();
        (self.frame.to_world(l.x, l.y, g), n)
    }
}

/// The centres of one pick's refinement, lifted onto its polynomial, and what each settled
/// to (`None` where it did not).
pub(super) type Refinement<S> = (Vec<nalgebra::Point3<f64>>, Vec<Option<Settled<S>>>);

/// A pick kept for refinement.
pub(super) struct Kept {
    pub(super) point: usize,
    /// The point's own circle, when above the bound: its centre is inserted first.
    pub(super) circle: Option<EmptyCircle>,
    /// The distance of the point's k-th nearest when its circle was found.
    pub(super) reach: f64,
    /// The radius of the ball gathered about the point.
    pub(super) gather: f64,
    /// The radius of the disc where centres are inserted.
    pub(super) trust: f64,
}

/// Per-thread buffers.
#[derive(Default)]
pub(super) struct Work<S: Real> {
    found: Vec<pss_core::Neighbour<S>>,
    near: Vec<nalgebra::Point3<f64>>,
    planar: Planar,
}

impl Set {
    /// The set of the input `points`, each projected onto `surface` (S_P) for its normal and
    /// local model, and the input points whose projection succeeded: the open points of the
    /// first round. A point whose projection failed has no plane and is never judged.
    pub(super) fn seed<S, I, W, D>(
        points: &[Point3<S>],
        surface: &MlsSurface<'_, S, I, W, D>,
    ) -> Result<(Set, Vec<usize>), ResampleError>
    where
        S: Real,
        I: SpatialIndex<S> + ?Sized,
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let n = points.len();
        let mut set = Set {
            positions: points.iter().map(to_f64).collect(),
            normals: Vec::with_capacity(n),
            models: Vec::with_capacity(n),
            judged: vec![Judged::Open; n],
            refused: vec![false; n],
        };
        let mut active = Vec::with_capacity(n);
        for (i, r) in surface.project_all(points, None)?.into_iter().enumerate() {
            match r {
                Ok(p) => {
                    set.normals.push(vec_f64(&p.normal));
                    set.models.push(Some(Model::of(&p)));
                    active.push(i);
                }
                Err(_) => {
                    set.normals.push(nalgebra::Vector3::zeros());
                    set.models.push(None);
                    // Never judged: it has no plane.
                    set.judged[i] = Judged::Within { reach: 0.0 };
                }
            }
        }
        Ok((set, active))
    }

    /// Appends an inserted point.
    pub(super) fn push<S: Real>(&mut self, p: &Settled<S>) {
        self.positions.push(to_f64(&p.point));
        self.normals.push(vec_f64(&p.projection.normal));
        self.models.push(Some(Model::of(&p.projection)));
        self.judged.push(Judged::Open);
        self.refused.push(false);
    }

    /// The largest empty circle about point `c`: its k nearest points on the plane of its
    /// normal, within the disc that they cover (see
    /// [`largest_empty_circle`](crate::resample::largest_empty_circle)), and the distance
    /// of the k-th nearest.
    pub(super) fn circle<S: Real, I: SpatialIndex<S> + ?Sized>(
        &self,
        index: &I,
        c: usize,
        k: usize,
        w: &mut Work<S>,
    ) -> (Option<EmptyCircle>, f64) {
        self.circle_at(index, &self.positions[c], &self.normals[c], k, w)
    }

    /// The largest empty circle about `origin` on the plane of `normal` among its k
    /// nearest points, as [`Set::circle`] finds it about a point of the set.
    pub(super) fn circle_at<S: Real, I: SpatialIndex<S> + ?Sized>(
        &self,
        index: &I,
        origin: &nalgebra::Point3<f64>,
        normal: &nalgebra::Vector3<f64>,
        k: usize,
        w: &mut Work<S>,
    ) -> (Option<EmptyCircle>, f64) {
        index.knn(&of_f64(origin), k, &mut w.found);
        w.near.clear();
        w.near
            .extend(w.found.iter().map(|nb| self.positions[nb.index]));
        let farthest = w.found.last().map_or(0.0, |nb| nb.dist2.as_f64().sqrt());
        // With fewer points than asked for, every point is a neighbour: nothing lies beyond.
        let reach = if w.found.len() < k {
            2.0 * farthest
        } else {
            farthest
        };
        let circle = w
            .planar
            .largest_empty_circle(origin, normal, &w.near, reach);
        (circle, reach)
    }

    /// The discs of a refinement about point `c`, whose circle is `circle` (when above the
    /// bound) and about which the input leaves a hole of radius `hole`.
    pub(super) fn plan(
        &self,
        c: usize,
        circle: Option<EmptyCircle>,
        hole: f64,
        reach: f64,
    ) -> Kept {
        let curvature = self.models[c].map_or(0.0, |m| m.curvature);
        let radius = circle.map_or(0.0, |e| e.radius).max(hole);
        let trust =
            (TRUST_CIRCLES * radius).min(TRUST_CURVATURE / curvature.max(f64::MIN_POSITIVE));
        // c's circle lies within its k nearest's reach, which the gathered ball covers.
        let gather = ((trust + radius) / COMPLETE).max(reach / COMPLETE);
        Kept {
            point: c,
            circle,
            reach,
            gather,
            trust,
        }
    }

    /// The centres of the refinement of pick `pick` (see [`Planar::refine`]), its own
    /// circle's first, each lifted onto the pick's local polynomial.
    pub(super) fn refine<S: Real>(
        &self,
        dynamic: &DynamicIndex<S>,
        pick: &Kept,
        bound: f64,
        w: &mut Work<S>,
    ) -> Vec<nalgebra::Point3<f64>> {
        let c = pick.point;
        let Some(model) = self.models[c] else {
            return pick.circle.map(|e| e.centre).into_iter().collect();
        };
        let origin = self.positions[c];
        let normal = self.normals[c];
        dynamic.radius(&of_f64(&origin), S::of_f64(pick.gather), &mut w.found);
        w.near.clear();
        w.near
            .extend(w.found.iter().map(|nb| self.positions[nb.index]));
        let limits = RefineLimits {
            trust: pick.trust,
            complete: COMPLETE * pick.gather,
            max: MAX_REFINED,
        };
        let mut centres = Vec::new();
        w.planar.refine(
            &origin,
            &normal,
            &w.near,
            pick.circle.as_ref().map(|e| &e.centre),
            bound,
            &limits,
            |x| 1.0 / model.lift(x).1.dot(&normal).abs().max(0.5),
            &mut centres,
        );
        centres.into_iter().map(|t| model.lift(&t).0).collect()
    }

    /// Settles the centres of the refinement of `pick` (`centres`, lifted, its own circle's
    /// first) onto the surface ([`settle`]), from the lifted points, and a pick's own centre,
    /// where it does not settle within its circle from there, again from the plane. The
    /// calling thread's focus of the context's focused view is set first to the ball about
    /// the pick that holds every start and every point within the gather radius of one, with
    /// a margin of [`FOCUS_SLACK`] of that radius for the iterates' moves.
    pub(super) fn settle_centres<S, W, D>(
        &self,
        ctx: &Context<'_, S, W, D>,
        pick: &Kept,
        centres: &[nalgebra::Point3<f64>],
        scratch: &mut Scratch<S>,
    ) -> Vec<Option<Settled<S>>>
    where
        S: Real,
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let (surface, gather, tolerance) = (&ctx.settling, ctx.gather, ctx.tolerance);
        let pc = self.positions[pick.point];
        let farthest = centres
            .iter()
            .chain(pick.circle.as_ref().map(|e| &e.centre))
            .map(|x| (x - pc).norm())
            .fold(0.0, f64::max);
        ctx.focused
            .focus(&pc, farthest + gather * (1.0 + FOCUS_SLACK));
        // The centres settled so far, with their local models.
        let mut done: Vec<(nalgebra::Point3<f64>, Model)> = Vec::new();
        let mut out = Vec::with_capacity(centres.len());
        for (i, l) in centres.iter().enumerate() {
            // The start: the lifted centre, moved onto the local polynomial of the nearest
            // centre settled before it where that is nearer than the pick (the surface's
            // fixed points follow a nearer fit more closely: fewer projections to settle).
            let start = done
                .iter()
                .map(|(p, m)| ((p - l).norm_squared(), m))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .filter(|(d2, _)| *d2 < (l - pc).norm_squared())
                .map_or(*l, |(_, m)| m.lift(l).0);
            // A pick's own centre is given every step, and a second start, on the plane,
            // where the lifted one does not settle within its circle; a later centre, which
            // only adds to the refinement, is dropped once its iterates stop shrinking.
            let own = pick.circle.filter(|_| i == 0);
            let lifted = settle(surface, of_f64(&start), tolerance, own.is_some(), scratch);
            let settled = match own {
                Some(e)
                    if lifted
                        .as_ref()
                        .is_none_or(|p| (to_f64(&p.point) - e.centre).norm() >= e.radius) =>
                {
                    settle(surface, of_f64(&e.centre), tolerance, true, scratch).or(lifted)
                }
                _ => lifted,
            };
            if let Some(p) = &settled {
                done.push((to_f64(&p.point), Model::of(&p.projection)));
            }
            out.push(settled);
        }
        out
    }
}

pub(super) fn vec_f64<S: Real>(v: &Vector3<S>) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(v.x.as_f64(), v.y.as_f64(), v.z.as_f64())
}
