//! Stanford PLY: ascii, binary little- and big-endian, any scalar vertex properties,
//! faces, and unknown elements skipped.
//!
//! Vertex properties map as: `x y z` → positions; `nx ny nz` → normals; `red green blue`
//! (or `diffuse_*`), integers 0..=255 or floats 0..=1 → colours; `confidence` →
//! confidence; every other scalar → a named scalar attribute. Faces come from the `face`
//! element's `vertex_indices` (or `vertex_index`) list.

mod decode;
mod header;
mod read;
mod stream;
mod write;

pub use header::PlyEncoding;
pub(crate) use read::read;
pub(crate) use stream::PlyChunks;
pub(crate) use write::{check_scalar_name, write, write_header, write_vertices};
