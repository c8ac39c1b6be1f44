//! Heap used by the lean batch projection beyond its input, counted by a global allocator:
//! under 200 bytes a point (the result vector's element is 80 bytes in `f64`, plus a few
//! per-thread buffers).

mod common;

use common::sphere;
use pss_core::prelude::KdTreeIndex;
use pss_mls::{Degree, Gaussian, MlsSurface, ThesisSolver, default_radius};

#[path = "../examples/support/counting_alloc.rs"]
mod counting_alloc;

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
    let before = counting_alloc::start();
    let out = surface.project_points(&pts, None).unwrap();
    let peak = counting_alloc::peak_since(before);
    let per_point = peak as f64 / pts.len() as f64;
    println!(
        "lean batch: {per_point:.1} B/point beyond the input ({} B a result)",
        std::mem::size_of_val(&out[0])
    );
    assert!(out.iter().all(|r| r.is_ok()));
    assert!(per_point < 200.0, "{per_point}");
}
