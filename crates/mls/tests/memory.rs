//! Heap used by the lean batch projection beyond its input, counted by a global allocator:
//! under 200 bytes a point (the result vector's element is 88 bytes in `f64`, plus a few
//! per-thread buffers).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use common::sphere;
use pss_core::prelude::KdTreeIndex;
use pss_mls::{Degree, Gaussian, MlsSurface, ThesisSolver, default_radius};

struct Counting;

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator and only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = IN_USE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn lean_batch_needs_under_200_bytes_a_point() {
    let pts = sphere(20_000, 1.0);
    let index = KdTreeIndex::new(&pts);
    let weight = Gaussian::from_radius(default_radius(&pts, &index).unwrap()).unwrap();
    let surface = MlsSurface::new(
        &pts,
        &index,
        weight,
        ThesisSolver::default(),
        Degree::new(2).unwrap(),
    )
    .unwrap();
    let before = IN_USE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let out = surface.project_points(&pts, None).unwrap();
    let peak = PEAK.load(Ordering::Relaxed) - before;
    let per_point = peak as f64 / pts.len() as f64;
    println!(
        "lean batch: {per_point:.1} B/point beyond the input ({} B a result)",
        std::mem::size_of_val(&out[0])
    );
    assert!(out.iter().all(|r| r.is_ok()));
    assert!(per_point < 200.0, "{per_point}");
}
