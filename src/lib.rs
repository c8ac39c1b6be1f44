//! pss: geometry processing on point set surfaces.
//!
//! This facade re-exports the crates of the workspace, each whole, under a short name:
//!
//! - [`core`] (pss-core): what the other crates share: the `Real` scalar (`f32` or `f64`),
//!   point clouds, bounding boxes, spatial indexes (kd-tree, uniform grid, brute force, a
//!   dynamic grid), the half-edge mesh, spatial tiles and exact sums;
//! - [`io`] (pss-io): getting models in and out: PLY, OFF, OBJ, XYZ and PCD read and
//!   written, LAS/LAZ and Stanford scan sets read, atomic writes, and chunked reads and
//!   writes for sets larger than memory;
//! - [`mls`] (pss-mls): the MLS surface of a point set (thesis chapter 2): weights,
//!   reference domains, polynomial fits, projection with normals and curvature, normal
//!   estimation and orientation, and [`mls::resample`]: down- and up-sampling, the distance
//!   between two MLS surfaces, uniformity;
//! - [`ppss`] (pss-ppss): progressive point set surfaces (chapter 3): a point set coded as a
//!   base set and levels of refinement with scalar displacements, in a `.ppss` file that
//!   decodes up to any level;
//! - [`denoise`] (pss-denoise): smoothing meshes and point clouds (chapter 4): the bilateral
//!   filter and normal filtering, baselines, the noise protocol of the benchmarks and
//!   quality metrics against a ground truth;
//! - [`render`] (pss-render): drawing point set surfaces and meshes (section 2.5): cameras,
//!   a sphere hierarchy over the MLS patches, a software rasteriser (and a wgpu back-end
//!   with the feature `gpu`), PNG and GIF output.
//!
//! There are no glob re-exports: every item keeps its crate's path, and no two crates export
//! public types of the same name (`pss::mls::Frame` is a local reference frame,
//! `pss::render::RenderFrame` one frame to draw; `pss::io::FileInfo` what a reader learnt of
//! a file, `pss::ppss::PpssInfo` a `.ppss` file's header and levels).

pub use pss_core as core;
pub use pss_denoise as denoise;
pub use pss_io as io;
pub use pss_mls as mls;
pub use pss_ppss as ppss;
pub use pss_render as render;
