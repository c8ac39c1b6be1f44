//! pss-denoise: Bilateral mesh and point-cloud denoising, baselines and quality metrics (thesis chapter 4).
//!
//! This crate is empty: its issue has not landed yet. It exists so that the workspace has
//! its final shape and the dependency direction is fixed.
