//! pss-mls: Moving least squares: weights, reference domains, polynomial fits, the MLS projection operator (thesis chapter 2).
//!
//! This crate is empty: its issue has not landed yet. It exists so that the workspace has
//! its final shape and the dependency direction is fixed.
