//! pss-core: the types that every part of pss shares.
//!
//! - [`Real`]: the scalar trait over `f32` and `f64`;
//! - [`PointCloud`]: positions with optional normals, colours, confidence and named scalars;
//! - [`BoundingBox`] and [`Polygons`];
//! - [`spatial`]: radius and k-nearest queries behind one trait, [`SpatialIndex`];
//! - [`mesh`]: the half-edge mesh;
//! - [`batch_exp`]: `exp(−x)` over a slice of weight exponents, vectorised;
//! - [`simd`]: hot loops run compiled for AVX2 where the CPU has it.

pub mod batch_exp;
pub mod bbox;
pub mod cloud;
pub mod error;
pub mod exact_sum;
pub mod mesh;
pub mod polygons;
pub mod real;
pub mod simd;
pub mod spatial;
pub mod tiles;

pub use bbox::BoundingBox;
pub use cloud::{PointCloud, Rgb, ScalarAttribute, mean_spacing_with};
pub use error::CoreError;
pub use exact_sum::ExactSum;
pub use mesh::{FaceId, HalfEdgeId, HalfEdgeMesh, MeshError, VertexId};
pub use polygons::Polygons;
pub use real::Real;
pub use spatial::{Neighbour, SpatialIndex};

/// A point in 3-space.
pub type Point3<S> = nalgebra::Point3<S>;
/// A vector in 3-space.
pub type Vector3<S> = nalgebra::Vector3<S>;

/// Everything a user of pss-core usually wants in scope.
pub mod prelude {
    pub use crate::spatial::{BruteForce, DynamicIndex, KdTreeIndex, UniformGrid};
    pub use crate::{BoundingBox, Point3, PointCloud, Polygons, Real, SpatialIndex, Vector3};
}
