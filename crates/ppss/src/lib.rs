//! pss-ppss: progressive point set surfaces (thesis chapter 3).
//!
//! A reference point set R is reduced to a base set P₀ ([`base`], section 3.3.2), which is
//! refined level by level ([`refine`], section 3.3.1): each level samples the planes of its
//! points on a grid of spacing ρ, keeps the samples that are neither too close to a point
//! nor outside the local hull, and moves each kept sample onto the reference surface by one
//! scalar displacement along its normal, Δ = g_R(0, 0) − g_P(0, 0) (Eq. 3.4). The
//! displacements are quantised to a bound relative to the diagonal and range-coded with
//! adaptive contexts ([`entropy`]); the base positions go through an octree coder
//! ([`octree`]). The file format is in [`format`]; encoder and decoder in [`codec`].
//!
//! ```
//! use pss_core::Point3;
//! use pss_ppss::{EncodeOptions, decode, encode};
//!
//! // A bumpy patch of 60 × 60 points.
//! let points: Vec<Point3<f64>> = (0..3600)
//!     .map(|i| {
//!         let (x, y) = ((i % 60) as f64 * 0.02, (i / 60) as f64 * 0.02);
//!         Point3::new(x, y, 0.05 * (4.0 * x).sin() * (3.0 * y).cos())
//!     })
//!     .collect();
//! let encoded = encode(&points, &EncodeOptions::new(1e-4), &mut |_| {})?;
//! let decoded = decode(&encoded.bytes, None, &mut |_, _| {})?;
//! assert_eq!(decoded.points, encoded.points); // bit for bit
//! # Ok::<(), pss_ppss::PpssError>(())
//! ```
//!
//! # Determinism: what a decoder needs
//!
//! The decoder regenerates the encoder's points by running the same computation on the
//! same data, so every step must give the same bits on the decoding machine:
//!
//! - **Thread count:** the MLS batch projection sums each neighbourhood in a fixed order
//!   whatever the threads (pss-mls), the refinement's visit is sequential, and the
//!   spacing and hull tests are plain comparisons. Tested: decoding in a separate process
//!   at 1 and 2 threads gives the encoder's bits.
//! - **SIMD:** the AVX2 paths of pss-core and pss-mls compute the same bits as the
//!   portable ones (no fused multiply–add; tested there for every domain). A decoder
//!   without AVX2 takes the portable path (`PSS_NO_AVX2=1` forces it; tested here).
//! - **exp:** the Gaussian weights' exponential in `f64` is pss-core's own polynomial
//!   (`exp_neg_estrin`), not libm's, so it is the same on every IEEE-754 machine.
//! - **sqrt, +, −, ×, ÷:** IEEE-754 correctly rounded everywhere. Rust never contracts
//!   `a·b + c` into an FMA unless asked, and pss never asks in these paths.
//! - **The solver's iteration order:** the thesis solver's iterations, its stopping
//!   tolerance and its eigen-solver are pss-mls's own code, with fixed iteration counts.
//! - **The one libm call:** a Gaussian's neglect radius from its h (or h from the radius)
//!   uses √ln(10³) once per surface. glibc and musl round it the same; a decoder on a libm
//!   that rounds ln(1000) differently could move a neighbour that lies exactly on the
//!   radius across it. That is the named limit.
//!
//! A decoder that meets these gives the encoder's bits; the level blocks carry the count of
//! points the encoder inserted, and a decoder that regenerates another count stops with
//! [`PpssError::OutOfStep`] rather than returning a wrong model.

#![deny(missing_docs)]

pub mod base;
pub mod codec;
pub mod entropy;
pub mod error;
pub mod format;
pub mod octree;
pub mod refine;
pub mod surface;

pub use codec::{
    Decoded, EncodeOptions, Encoded, Header, LevelInfo, LevelReport, PpssInfo, decode, encode,
    read_info,
};
pub use error::PpssError;
