//! pss: geometry processing on point set surfaces.
//!
//! This facade re-exports the crates of the workspace under short names:
//!
//! - [`core`]: the `Real` scalar, point clouds, spatial indexes, the half-edge mesh;
//! - [`io`]: reading and writing PLY, OFF, OBJ, XYZ, PCD and LAS/LAZ;
//! - [`mls`]: the MLS projection operator (thesis chapter 2);
//! - [`ppss`]: progressive point set surfaces (chapter 3);
//! - [`denoise`]: bilateral mesh denoising (chapter 4);
//! - [`render`]: rendering of point set surfaces (section 2.5).

pub use pss_core as core;
pub use pss_denoise as denoise;
pub use pss_io as io;
pub use pss_mls as mls;
pub use pss_ppss as ppss;
pub use pss_render as render;
