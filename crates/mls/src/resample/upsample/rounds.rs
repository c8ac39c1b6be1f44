//! The rounds of an up-sampling: batches of picks drawn, judged, kept where their
//! neighbourhoods are disjoint, refined and settled in parallel and applied in draw order,
//! and the sweep that reopens the points whose circles a round changed (see
//! [`upsample`](super::upsample)).

use pss_core::spatial::{DynamicIndex, KdTreeIndex};
use pss_core::{Neighbour, Point3, Real, SpatialIndex, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::set::{Judged, Kept, MAX_REFINED, Refinement, Set, Work};
use super::settle::Settled;
use super::{BATCH, Context, UnfilledCircle, Upsampled};
use crate::domain::ReferenceDomain;
use crate::resample::circle::EmptyCircle;
use crate::resample::{ResampleError, of_f64, to_f64};
use crate::surface::{MlsSurface, Scratch};
use crate::weight::Weight;

/// What a pick shows when its batch is drawn: its circle and the distance of its k-th
/// nearest (as [`Set::circle`] finds them), and whether the hole the input leaves about it
/// is still open (the first round's rule, see [`upsample`](super::upsample)).
struct Candidate {
    circle: Option<EmptyCircle>,
    reach: f64,
    hole_open: bool,
}

/// What changes through one up-sampling: the set, its index, the open points and the
/// counts of the report.
pub(super) struct State<S: Real> {
    set: Set,
    /// The set's points, as the index that the circles and the separation test query.
    dynamic: DynamicIndex<S>,
    /// The set's points: the input's, then the inserted ones in insertion order.
    out: Vec<Point3<S>>,
    /// The surface normal at each inserted point.
    inserted_normals: Vec<Vector3<S>>,
    /// The open points of the round; each batch retires at least its first pick.
    active: Vec<usize>,
    /// The largest empty circle of each input point in the input alone.
    input_circle: Vec<Option<EmptyCircle>>,
    /// Input points whose input hole lies inside the trust disc of a refinement that
    /// inserted all its centres, or was found closed: the first round's rule need not
    /// refine it again.
    filled: Vec<bool>,
    first_round: bool,
    /// The generator that draws the picks.
    rng: ChaCha8Rng,
    /// A buffer for the radius queries of the checks.
    found: Vec<Neighbour<S>>,
    steps: usize,
    failed: usize,
    capped: bool,
    unprojected: usize,
}

impl<S: Real> State<S> {
    /// The state before the first pick: the set of the input, projected onto `surface`
    /// ([`Set::seed`]), its dynamic index, and each input point's largest empty circle in
    /// the input alone.
    pub(super) fn seed<I, W, D>(
        points: &[Point3<S>],
        surface: &MlsSurface<'_, S, I, W, D>,
        ctx: &Context<'_, S, W, D>,
        seed: u64,
    ) -> Result<Self, ResampleError>
    where
        I: SpatialIndex<S> + ?Sized,
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let n = points.len();
        let (set, active) = Set::seed(points, surface)?;
        let unprojected = n - active.len();
        // Cells of about the final k-neighbourhood's radius: √(k/π) spacings of ~√3·bound.
        let cell = S::of_f64(ctx.bound * (3.0 * ctx.k as f64 / std::f64::consts::PI).sqrt());
        let dynamic = DynamicIndex::from_points(points, cell)?;
        let input_circle: Vec<Option<EmptyCircle>> = (0..n)
            .into_par_iter()
            .map_init(Work::default, |w, c| {
                set.models[c]
                    .is_some()
                    .then(|| set.circle(&dynamic, c, ctx.k, w).0)
                    .flatten()
            })
            .collect();
        Ok(State {
            set,
            dynamic,
            out: points.to_vec(),
            inserted_normals: Vec::new(),
            active,
            input_circle,
            filled: vec![false; n],
            first_round: true,
            rng: ChaCha8Rng::seed_from_u64(seed),
            found: Vec::new(),
            steps: 0,
            failed: 0,
            capped: false,
            unprojected,
        })
    }

    /// Runs rounds until no point is open, a round inserts nothing, or the insertions reach
    /// the cap (see [`upsample`](super::upsample)'s rounds and bounds). A round draws
    /// batches until no point is open, then sweeps.
    pub(super) fn rounds<W, D>(&mut self, ctx: &Context<'_, S, W, D>) -> Result<(), ResampleError>
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        loop {
            let round_start = self.out.len();
            // Each batch retires at least its first pick; no point joins `active` in a round.
            while !self.active.is_empty() {
                if self.at_cap(ctx) {
                    return Ok(());
                }
                self.batch(ctx)?;
                if self.capped {
                    return Ok(());
                }
            }
            self.first_round = false;
            if self.out.len() == round_start {
                return Ok(());
            }
            self.sweep(ctx, round_start);
            if self.active.is_empty() {
                return Ok(());
            }
        }
    }

    /// Whether the insertions have reached the cap, which sets `capped`: the up-sampling
    /// stops there.
    fn at_cap<W, D>(&mut self, ctx: &Context<'_, S, W, D>) -> bool
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        self.capped = self.out.len() - ctx.n >= ctx.cap;
        self.capped
    }

    /// One batch: draw the picks, judge them against the set as it is, keep those with
    /// disjoint neighbourhoods, refine and settle them in parallel, then insert in draw
    /// order. Stops early, with `capped`, at the cap.
    fn batch<W, D>(&mut self, ctx: &Context<'_, S, W, D>) -> Result<(), ResampleError>
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let b = self.draw();
        let candidates = self.judge_picks(ctx, b);
        let (kept, retire) = self.keep_disjoint(ctx, candidates);
        let refined = self.refine_kept(ctx, &kept);
        // Apply in draw order.
        for (pick, refinement) in kept.iter().zip(refined) {
            self.apply(ctx, pick, refinement)?;
            if self.capped {
                return Ok(());
            }
        }
        // Descending, so that each swap_remove moves in a slot not yet handled.
        for &t in retire.iter().rev() {
            self.active.swap_remove(t);
        }
        Ok(())
    }

    /// Draws the next batch into `active[..b]`, returning b: a partial Fisher–Yates shuffle
    /// of `active` by the seeded generator, so that the picks depend on the seed only.
    fn draw(&mut self) -> usize {
        let b = self.active.len().min(BATCH);
        for t in 0..b {
            let j = self.rng.random_range(t..self.active.len());
            self.active.swap(t, j);
        }
        self.steps += b;
        b
    }

    /// What each of the `b` picks shows, in parallel against the set as it was before the
    /// batch: its circle, and whether the hole the input leaves about it (the first round's
    /// rule) is still open: whether the largest empty circle about the hole's centre, among
    /// its k nearest on the pick's plane, is above the bound.
    fn judge_picks<W, D>(&self, ctx: &Context<'_, S, W, D>, b: usize) -> Vec<Candidate>
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let (k, bound) = (ctx.k, ctx.bound);
        self.active[..b]
            .par_iter()
            .map_init(Work::default, |w, &c| {
                let (circle, reach) = self.set.circle(&self.dynamic, c, k, w);
                let hole_open = match self.input_circle.get(c) {
                    Some(Some(e)) if self.first_round && !self.filled[c] && e.radius > bound => {
                        self.set
                            .circle_at(&self.dynamic, &e.centre, &self.set.normals[c], k, w)
                            .0
                            .is_some_and(|h| h.radius > bound)
                    }
                    _ => false,
                };
                Candidate {
                    circle,
                    reach,
                    hole_open,
                }
            })
            .collect()
    }

    /// Keeps, in draw order, the picks above the bound whose gathered neighbourhoods are
    /// disjoint from those kept before, with their refinement's discs ([`Set::plan`]); marks
    /// the others that are done as judged. Returns the kept picks and the slots of `active`
    /// to retire: the kept ones and the done ones.
    fn keep_disjoint<W, D>(
        &mut self,
        ctx: &Context<'_, S, W, D>,
        candidates: Vec<Candidate>,
    ) -> (Vec<Kept>, Vec<usize>)
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let mut kept: Vec<Kept> = Vec::new();
        let mut retire = Vec::new();
        for (t, candidate) in candidates.into_iter().enumerate() {
            let c = self.active[t];
            let circle = candidate.circle.filter(|e| e.radius > ctx.bound);
            // In the first round an input point refines the hole the input leaves about it
            // even when its own circle is within the bound (its k nearest may all lie on one
            // side), while that hole is open.
            let hole = match self.input_circle.get(c) {
                Some(Some(e)) if candidate.hole_open => e.radius,
                _ => 0.0,
            };
            if c < ctx.n && !candidate.hole_open {
                // Points are only added: a closed hole stays closed.
                self.filled[c] = true;
            }
            let reach = candidate.reach;
            if circle.is_none() {
                self.set.judged[c] = Judged::Within { reach };
                if hole <= ctx.bound {
                    retire.push(t);
                    continue;
                }
            }
            let pick = self.set.plan(c, circle, hole, reach);
            let pc = self.set.positions[c];
            let apart =
                |o: &Kept| (self.set.positions[o.point] - pc).norm() > o.gather + pick.gather;
            if kept.iter().all(apart) {
                kept.push(pick);
                retire.push(t);
            }
        }
        (kept, retire)
    }

    /// The refinement of each kept pick and its centres settled onto the surface, one task
    /// a pick, in parallel.
    fn refine_kept<W, D>(&self, ctx: &Context<'_, S, W, D>, kept: &[Kept]) -> Vec<Refinement<S>>
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        kept.par_iter()
            .map_init(
                || (Work::default(), Scratch::default()),
                |(w, scratch), pick| {
                    let centres = self.set.refine(&self.dynamic, pick, ctx.bound, w);
                    let patch = self.set.settle_centres(ctx, pick, &centres, scratch);
                    (centres, patch)
                },
            )
            .collect()
    }

    /// Inserts, in order, the settled centres of `pick` that pass the checks
    /// ([`State::accepts`]), until the cap. A refused centre counts as failed; when it is the
    /// pick's own, the pick is retired for good and the rest dropped. In the first round, a
    /// refinement whose centres all went in marks the input holes in its trust disc filled.
    fn apply<W, D>(
        &mut self,
        ctx: &Context<'_, S, W, D>,
        pick: &Kept,
        (centres, patch): Refinement<S>,
    ) -> Result<(), ResampleError>
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let c = pick.point;
        let whole = centres.len() < MAX_REFINED && patch.iter().all(Option::is_some);
        let before = self.failed;
        for (i, projection) in patch.into_iter().enumerate() {
            let own = pick.circle.filter(|_| i == 0);
            let Some(p) = projection.filter(|p| self.accepts(ctx, pick, own, p)) else {
                self.failed += 1;
                if let Some(e) = own {
                    self.set.refused[c] = true;
                    self.set.judged[c] = Judged::Above {
                        reach: pick.reach,
                        radius: e.radius,
                    };
                    break;
                }
                continue;
            };
            self.insert(&p)?;
            self.set.judged[c] = Judged::Open;
            if self.at_cap(ctx) {
                return Ok(());
            }
        }
        if self.first_round && whole && self.failed == before {
            self.mark_filled(ctx, pick);
        }
        Ok(())
    }

    /// The acceptance of a settled centre `p` of `pick` (`own` where it is the centre of the
    /// pick's own circle): within that circle, so that it breaks it (a later centre need not
    /// break the circle it came from: it adds a point wherever it lands), inside the region,
    /// within the gathered ball of the pick, and at least the separation from every point.
    fn accepts<W, D>(
        &mut self,
        ctx: &Context<'_, S, W, D>,
        pick: &Kept,
        own: Option<EmptyCircle>,
        p: &Settled<S>,
    ) -> bool
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let q = to_f64(&p.point);
        let pc = self.set.positions[pick.point];
        let landed = own.is_none_or(|e| (q - e.centre).norm() < e.radius);
        landed && ctx.inside(&q) && (q - pc).norm() <= pick.gather && {
            // No point nearer than the separation (the nearest's test, by a radius query a
            // little wider, so that rounding in S cannot hide a point just inside).
            let wide = S::of_f64(ctx.separation * (1.0 + 1e-6));
            self.dynamic.radius(&p.point, wide, &mut self.found);
            self.found
                .iter()
                .all(|nb| nb.dist2.as_f64().sqrt() >= ctx.separation)
        }
    }

    /// Adds an accepted point to the set, its index and the output.
    fn insert(&mut self, p: &Settled<S>) -> Result<(), ResampleError> {
        let id = self.dynamic.insert(p.point)?;
        debug_assert_eq!(id, self.out.len());
        self.out.push(p.point);
        self.set.push(p);
        self.inserted_normals.push(p.projection.normal);
        Ok(())
    }

    /// Marks filled every input point whose input hole lies inside the trust disc of `pick`.
    fn mark_filled<W, D>(&mut self, ctx: &Context<'_, S, W, D>, pick: &Kept)
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        let pc = self.set.positions[pick.point];
        ctx.index
            .radius(&of_f64(&pc), S::of_f64(pick.trust), &mut self.found);
        for nb in &self.found {
            if let Some(e) = self.input_circle[nb.index]
                && (e.centre - pc).norm() + e.radius <= pick.trust
            {
                self.filled[nb.index] = true;
            }
        }
    }

    /// The sweep that ends a round: judges again every point whose k nearest may have
    /// changed (a point of the round lies within the reach of its last judgement) and
    /// reopens those above the bound that were not refused: the next round's open points.
    fn sweep<W, D>(&mut self, ctx: &Context<'_, S, W, D>, round_start: usize)
    where
        W: Weight<S>,
        D: ReferenceDomain<S>,
    {
        for (c, j) in self.judge_again(ctx.k, round_start).into_iter().enumerate() {
            let Some((circle, reach)) = j else {
                continue;
            };
            self.set.judged[c] = match circle.filter(|e| e.radius > ctx.bound) {
                Some(e) => {
                    if !self.set.refused[c] {
                        self.active.push(c);
                    }
                    Judged::Above {
                        reach,
                        radius: e.radius,
                    }
                }
                None => Judged::Within { reach },
            };
        }
    }

    /// The circle and reach of every stale point ([`stale_points`]), `None` for the others.
    /// The dynamic index holds the same points and answers as a tree built over them would
    /// (the shared order); a tree's queries are faster, which pays for building one only
    /// where many points are judged again.
    fn judge_again(&self, k: usize, round_start: usize) -> Vec<Option<(Option<EmptyCircle>, f64)>> {
        let stale = stale_points(&self.set, &self.out, round_start, &self.dynamic);
        let judge = |index: &dyn SpatialIndex<S>| -> Vec<Option<(Option<EmptyCircle>, f64)>> {
            (0..self.out.len())
                .into_par_iter()
                .map_init(Work::default, |w, c| {
                    stale[c].then(|| self.set.circle(index, c, k, w))
                })
                .collect()
        };
        if 8 * stale.iter().filter(|s| **s).count() > self.out.len() {
            judge(&KdTreeIndex::new(&self.out))
        } else {
            judge(&self.dynamic)
        }
    }

    /// The result: the set's points and counts, and, unless capped, the refused points whose
    /// circle is still above the bound, largest first.
    pub(super) fn report(self, n: usize) -> Upsampled<S> {
        let mut unfilled: Vec<UnfilledCircle> = if self.capped {
            Vec::new()
        } else {
            (0..self.out.len())
                .filter_map(|c| match self.set.judged[c] {
                    Judged::Above { radius, .. } if self.set.refused[c] => {
                        Some(UnfilledCircle { point: c, radius })
                    }
                    _ => None,
                })
                .collect()
        };
        unfilled.sort_by(|a, b| b.radius.total_cmp(&a.radius).then(a.point.cmp(&b.point)));
        Upsampled {
            inserted: self.out.len() - n,
            points: self.out,
            normals: self.inserted_normals,
            steps: self.steps,
            failed: self.failed,
            unfilled,
            unprojected: self.unprojected,
            capped: self.capped,
        }
    }
}

/// Which points of `out` the sweep judges again: those not judged since their neighbourhood
/// changed, and those with a point inserted in this round (from `round_start` on, `all`
/// indexing every point) within the reach of their last judgement. Where the round
/// inserted many points, each point asks for its nearest new one; where it inserted few,
/// each new point marks the points whose reach it lies in, by a radius query of the
/// largest reach. Both compare the same squared distances (a difference and its negative
/// square alike), so they mark the same points.
fn stale_points<S: Real>(
    set: &Set,
    out: &[Point3<S>],
    round_start: usize,
    all: &DynamicIndex<S>,
) -> Vec<bool> {
    // The reach of a point's last judgement, where a new point within it makes it stale.
    let reach = |c: usize| match set.judged[c] {
        Judged::Open => None,
        Judged::Within { reach } | Judged::Above { reach, .. } => {
            set.models[c].is_some().then_some(reach)
        }
    };
    let open = |c: usize| matches!(set.judged[c], Judged::Open);
    let fresh = out.len() - round_start;
    if 4 * fresh >= out.len() {
        let index = KdTreeIndex::new(&out[round_start..]);
        return (0..out.len())
            .into_par_iter()
            .map_init(Vec::new, |nearest, c| {
                open(c)
                    || reach(c).is_some_and(|reach| {
                        index.knn(&out[c], 1, nearest);
                        nearest
                            .first()
                            .is_some_and(|nb| nb.dist2.as_f64().sqrt() <= reach)
                    })
            })
            .collect();
    }
    let mut stale: Vec<bool> = (0..out.len()).map(open).collect();
    let widest = (0..out.len()).filter_map(reach).fold(0.0, f64::max);
    // A little wider, so that rounding in S cannot drop a point just within a reach.
    let wide = S::of_f64(widest * (1.0 + 1e-6));
    let mut found = Vec::new();
    for q in &out[round_start..] {
        all.radius(q, wide, &mut found);
        for nb in &found {
            if reach(nb.index).is_some_and(|reach| nb.dist2.as_f64().sqrt() <= reach) {
                stale[nb.index] = true;
            }
        }
    }
    stale
}
