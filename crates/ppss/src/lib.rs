//! pss-ppss: Progressive point set surfaces: base set, refinement, displacement coding, the .ppss format (thesis chapter 3).
//!
//! This crate is empty: its issue has not landed yet. It exists so that the workspace has
//! its final shape and the dependency direction is fixed.
