//! pss-render: Rendering of point set surfaces: camera, sphere hierarchy, patch sampling, software rasteriser (thesis 2.5).
//!
//! This crate is empty: its issue has not landed yet. It exists so that the workspace has
//! its final shape and the dependency direction is fixed.
