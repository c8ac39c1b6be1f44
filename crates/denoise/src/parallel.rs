//! Per-vertex work in parallel with scratch buffers that are reused, not re-made.
//!
//! The mesh's neighbourhood queries keep a visit mark per vertex of the mesh in their
//! buffer; rayon's `map_init` makes a fresh buffer each time it splits a job, which on a
//! mesh of tens of thousands of vertices costs more than the filter itself. Here each
//! worker thread takes its own slot, so a buffer is made once per thread and call.

use std::sync::Mutex;

use rayon::prelude::*;

/// Vertices handed to a worker at a time.
const CHUNK: usize = 256;

/// One scratch value per worker thread of the current rayon pool.
pub(crate) struct Scratch<T> {
    slots: Vec<Mutex<T>>,
}

impl<T: Send> Scratch<T> {
    /// A slot for every thread of the current pool, each made by `make`.
    pub(crate) fn new(make: impl Fn() -> T) -> Self {
        Scratch {
            slots: (0..rayon::current_num_threads().max(1))
                .map(|_| Mutex::new(make()))
                .collect(),
        }
    }

    /// `f(i, scratch)` for every `i` in `0..n`, in parallel, collected in index order. Each
    /// result depends only on `i` and what `f` reads, never on which thread ran it.
    pub(crate) fn map<R, F>(&self, n: usize, f: F) -> Vec<R>
    where
        R: Send,
        F: Fn(usize, &mut T) -> R + Sync,
    {
        (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .flat_map_iter(|c| {
                let slot = rayon::current_thread_index().unwrap_or(0) % self.slots.len();
                // A panic in another chunk cannot leave a buffer half-valid: every query
                // clears it first, so a poisoned lock is safe to take over.
                let mut guard = self.slots[slot].lock().unwrap_or_else(|e| e.into_inner());
                (c * CHUNK..((c + 1) * CHUNK).min(n))
                    .map(|i| f(i, &mut guard))
                    .collect::<Vec<R>>()
            })
            .collect()
    }

    /// The slot of the calling worker thread, locked.
    pub(crate) fn slot(&self) -> std::sync::MutexGuard<'_, T> {
        let slot = rayon::current_thread_index().unwrap_or(0) % self.slots.len();
        // As in `map`: every use clears the buffer first, so a poisoned lock is safe.
        self.slots[slot].lock().unwrap_or_else(|e| e.into_inner())
    }

    /// `out[i] = f(i, scratch)` for every `i`, in parallel, writing in place. Like
    /// [`map`](Self::map), each result depends only on `i` and what `f` reads.
    pub(crate) fn fill<R, F>(&self, out: &mut [R], f: F)
    where
        R: Send,
        F: Fn(usize, &mut T) -> R + Sync,
    {
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                let slot = rayon::current_thread_index().unwrap_or(0) % self.slots.len();
                let mut guard = self.slots[slot].lock().unwrap_or_else(|e| e.into_inner());
                for (k, r) in chunk.iter_mut().enumerate() {
                    *r = f(c * CHUNK + k, &mut guard);
                }
            });
    }
}
