//! [`MlsSurface::project_many`]: the one batch path of the operator. Every query is
//! projected in parallel, in the batch's cell order (see `batch_in_cell_order`), and the
//! caller says what to keep of each local model through a [`LocalView`], so that a command
//! holds what it writes (a point and a normal, 48 bytes in `f64`) rather than a whole
//! [`Projection`] (over 400). An optional progress callback is told how many queries are
//! done; when absent it costs one branch per query.

use std::sync::atomic::{AtomicUsize, Ordering};

use pss_core::spatial::UniformGrid;
use pss_core::spatial::batch::GridCursor;
use pss_core::{Point3, Real, SpatialIndex, Vector3};
use rayon::prelude::*;

use super::{
    Curvature, Diagnostics, LocalModel, MlsSurface, Projection, Scratch, check_normals, curvature,
    of_f64, point_and_normal,
};
use crate::domain::ReferenceDomain;
use crate::error::MlsError;
use crate::weight::Weight;

/// Queries a worker thread finishes between two calls of the progress callback.
pub const PROGRESS_STEP: usize = 4096;

thread_local! {
    /// Queries this thread has finished since it last reported progress. A thread's
    /// remainder at the end of one batch counts towards the next, so the counts heard are
    /// approximate (by less than a step a thread) until the final one, the total.
    static PENDING: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// A progress callback: called, from any worker thread, with about the number of queries
/// done so far (see [`PROGRESS_STEP`]), and last with the total. Calls from two threads may
/// arrive out of order, so a display keeps the largest.
pub type Progress<'p> = &'p (dyn Fn(usize) + Sync);

/// One query's local model, as [`MlsSurface::project_many`] shows it to the caller's
/// `keep`: each method computes only what it returns, rounded once to `S`.
pub struct LocalView<'m, S: Real> {
    model: &'m LocalModel,
    _scalar: std::marker::PhantomData<S>,
}

impl<'m, S: Real> LocalView<'m, S> {
    pub(super) fn new(model: &'m LocalModel) -> Self {
        LocalView {
            model,
            _scalar: std::marker::PhantomData,
        }
    }

    /// P(r) = q + g(0, 0)·n (section 2.2.1).
    pub fn point(&self) -> Point3<S> {
        let (p, _) = point_and_normal(self.model);
        Point3::from(of_f64(&p.coords))
    }

    /// The unit surface normal at P(r), (n − g_x u − g_y v)/‖·‖.
    pub fn normal(&self) -> Vector3<S> {
        let (_, n) = point_and_normal(self.model);
        of_f64(&n)
    }

    /// The point and the normal together, for one evaluation of the frame.
    pub fn point_and_normal(&self) -> (Point3<S>, Vector3<S>) {
        let (p, n) = point_and_normal(self.model);
        (Point3::from(of_f64(&p.coords)), of_f64(&n))
    }

    /// The curvature at P(r), as [`Projection::curvature`].
    pub fn curvature(&self) -> Curvature<S> {
        let c = curvature(&self.model.frame, &self.model.fit.polynomial);
        Curvature {
            k1: S::of_f64(c.k1),
            k2: S::of_f64(c.k2),
            d1: of_f64(&c.d1),
            d2: of_f64(&c.d2),
            mean: S::of_f64(c.mean),
            gaussian: S::of_f64(c.gaussian),
        }
    }

    /// How the projection went, as [`Projection::diagnostics`].
    pub fn diagnostics(&self) -> Diagnostics {
        let m = self.model;
        Diagnostics {
            neighbours: m.neighbours,
            iterations: m.plane.iterations,
            converged: m.plane.converged,
            condition: m.fit.condition,
            degree: m.fit.polynomial.degree,
        }
    }

    /// The whole [`Projection`]: the local model and all that follows from it.
    pub fn projection(&self) -> Projection<S> {
        let m = self.model;
        let (point, normal) = self.point_and_normal();
        Projection {
            point,
            normal,
            frame: m.frame.cast(),
            polynomial: m.fit.polynomial.cast(),
            curvature: self.curvature(),
            diagnostics: self.diagnostics(),
        }
    }
}

impl<'a, S, I, W, D> MlsSurface<'a, S, I, W, D>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    /// Projects every query, in parallel (rayon), with an optional normal per query, and
    /// returns, in query order, what `keep` takes of each local model (a failure is the
    /// operator's error, naming the query's index). `progress`, if given, hears how many
    /// queries are done, every [`PROGRESS_STEP`] a worker thread, and the total at the end. The outer error is a length
    /// mismatch. The bits are the same at any thread count, and those of
    /// [`MlsSurface::project_all`] for what `keep` takes.
    ///
    /// Memory beyond the output: for kept values up to [`GATHER_MAX_BYTES`], the results in
    /// the batch's order with their errors boxed and the order, while they are gathered
    /// into query order in parallel (a clone of each); for larger ones, only the order.
    pub fn project_many<T: Send + Sync + Clone>(
        &self,
        queries: &[Point3<S>],
        normals: Option<&[Vector3<S>]>,
        progress: Option<Progress<'_>>,
        keep: impl Fn(&LocalView<'_, S>) -> T + Sync,
    ) -> Result<Vec<Result<T, MlsError>>, MlsError> {
        check_normals(queries, normals)?;
        let done = AtomicUsize::new(0);
        let run = |scratch: &mut Scratch<S>, cursor: Option<&mut GridCursor<'_, S>>, i: usize| {
            let out = self
                .local_model(
                    &queries[i],
                    normals.map(|n| &n[i]),
                    Some(i),
                    scratch,
                    cursor,
                )
                .map(|model| keep(&LocalView::new(&model)));
            if let Some(report) = progress {
                let step = PENDING.with(|pending| {
                    let n = pending.get() + 1;
                    pending.set(n % PROGRESS_STEP);
                    n == PROGRESS_STEP
                });
                if step {
                    let total = done.fetch_add(PROGRESS_STEP, Ordering::Relaxed) + PROGRESS_STEP;
                    report(total.min(queries.len()));
                }
            }
            out
        };
        let results = if std::mem::size_of::<T>() <= GATHER_MAX_BYTES {
            let (results, order) = self.batch_in_cell_order(queries, |scratch, cursor, i| {
                run(scratch, cursor, i).map_err(Box::new)
            });
            gather_in_query_order(results, order)
        } else {
            match self.batch_in_cell_order(queries, run) {
                (results, Some(order)) => unpermute(results, order),
                (results, None) => results,
            }
        };
        if let Some(report) = progress {
            report(queries.len());
        }
        Ok(results)
    }
}

/// The largest kept value that [`MlsSurface::project_many`] gathers into query order in
/// parallel, from results with their errors boxed (a second copy of the results, briefly);
/// larger ones, such as a whole [`Projection`], are moved into place one cycle of the
/// permutation at a time, in the memory they already hold ([`unpermute`]).
const GATHER_MAX_BYTES: usize = 128;

/// `results` (in the batch's order, `results[k]` being query `order[k]`'s, or in the
/// queries' own order where `order` is `None`) in query order, with their errors unboxed,
/// gathered in parallel, where the serial cycle-following of [`unpermute`] would hold up
/// the other threads.
fn gather_in_query_order<T: Send + Sync + Clone>(
    results: Vec<Result<T, Box<MlsError>>>,
    order: Option<Vec<usize>>,
) -> Vec<Result<T, MlsError>> {
    let unbox = |r: &Result<T, Box<MlsError>>| match r {
        Ok(found) => Ok(found.clone()),
        Err(e) => Err(MlsError::clone(e)),
    };
    let Some(order) = order else {
        return results.par_iter().map(unbox).collect();
    };
    // Where each query's result is: the inverse of the order.
    let mut at = vec![0; order.len()];
    for (k, &i) in order.iter().enumerate() {
        at[i] = k;
    }
    drop(order);
    at.par_iter().map(|&k| unbox(&results[k])).collect()
}

impl<S, I, W, D> MlsSurface<'_, S, I, W, D>
where
    S: Real,
    I: SpatialIndex<S> + ?Sized,
    W: Weight<S>,
    D: ReferenceDomain<S>,
{
    /// `f(scratch, cursor, i)` for every query `i`, in parallel (rayon), in the order the
    /// batch takes them, and that order (`results[k]` is query `order[k]`'s), or `None`
    /// where it is the queries' own.
    ///
    /// With the exact gather from a complete index ([`SpatialIndex::is_complete`]: not a
    /// view that hides points), the queries are taken cell by cell of a [`UniformGrid`] over
    /// the points, with cells as large as the gather radius, through a [`GridCursor`] per
    /// worker: the candidates of one block of 3 × 3 × 3 cells serve every query of its
    /// middle cell (the thesis's grid, section 2.2.4), where a tree query per point costs a
    /// descent each. The cursor returns the index's own neighbours, in its order to the bit
    /// or, for a domain that does not need that order, in the grid's [`CellOrder`] (the
    /// order it holds them in, with no sort); so the results are those of the per-query
    /// path (to the bit, or for the direct domains to rounding), whatever the order or
    /// thread count. Another source, or a grid that cannot be built (a radius far too
    /// small for the points' extent), takes the queries one by one through the source, in
    /// their order. The grid is dropped on return.
    #[allow(clippy::type_complexity)]
    pub(super) fn batch_in_cell_order<T: Send>(
        &self,
        queries: &[Point3<S>],
        f: impl Fn(&mut Scratch<S>, Option<&mut GridCursor<'_, S>>, usize) -> T + Sync,
    ) -> (Vec<T>, Option<Vec<usize>>) {
        let grid = match self.source {
            None if self.index.is_complete() => {
                UniformGrid::new(self.points, S::of_f64(self.batch_cell_size())).ok()
            }
            _ => None,
        };
        let Some(grid) = grid else {
            let results = (0..queries.len())
                .into_par_iter()
                .map_init(Scratch::default, |scratch, i| f(scratch, None, i))
                .collect();
            return (results, None);
        };
        // The queries sorted by (cell, index): where they are the surface's own points (the
        // same slice), the grid's order of its points is that order already.
        let order: Vec<usize> = if std::ptr::eq(queries, self.points) {
            grid.ids().to_vec()
        } else {
            let mut keyed: Vec<([i64; 3], usize)> = queries
                .iter()
                .enumerate()
                .map(|(i, q)| (grid.cell_key(q).unwrap_or([i64::MAX; 3]), i))
                .collect();
            keyed.sort_unstable();
            keyed.iter().map(|&(_, i)| i).collect()
        };
        let results = order
            .par_iter()
            .map_init(
                || (Scratch::default(), grid.cursor()),
                |(scratch, cursor), &i| f(scratch, Some(cursor), i),
            )
            .collect();
        (results, Some(order))
    }
}

/// `results[k]` belongs at `order[k]` (a permutation): moves each there, in place, one
/// cycle of the permutation at a time. Each cycle's positions are listed first, walking
/// `order` alone (8 bytes a step, where the results are 80 or more), and the results then move
/// along it by swaps with its first position, whose addresses are all known before any
/// moves, so the random accesses overlap instead of waiting on each other in turn.
pub(super) fn unpermute<T>(mut results: Vec<T>, mut order: Vec<usize>) -> Vec<T> {
    let mut cycle = Vec::new();
    for start in 0..results.len() {
        if order[start] == start {
            continue;
        }
        cycle.clear();
        let mut k = start;
        loop {
            cycle.push(k);
            let next = order[k];
            // Marks k as placed.
            order[k] = k;
            if next == start {
                break;
            }
            k = next;
        }
        // The result at cycle[i] belongs at cycle[i + 1] (cycle[0] after the last): swapping
        // each of them in turn with the first position leaves every one where it belongs.
        for &at in &cycle[1..] {
            results.swap(start, at);
        }
    }
    results
}
