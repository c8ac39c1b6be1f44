//! Point Cloud Library PCD v0.7: ascii, binary and binary_compressed (LZF) data.
//!
//! Fields map as: `x y z` → positions; `normal_x normal_y normal_z` → normals; `rgb` or
//! `rgba` (a 4-byte float or uint holding 0x00RRGGBB) → colours; `confidence` →
//! confidence; `_` (padding) is skipped; every other field → a scalar attribute of its name
//! (`intensity`, `curvature`), or of `NAME_i` for the i-th value of a field with COUNT > 1.
//! A point with a NaN or infinite value (depth sensors emit NaN for pixels without depth)
//! is dropped and counted. The `VIEWPOINT` is read and ignored: points stay in the frame
//! they are stored in.
//!
//! [`crate::stream::PointChunks`] reads all three encodings a chunk at a time, with the
//! points and errors of a whole read; `binary_compressed` data, one LZF block, is
//! decompressed whole on the first chunk.

mod header;
mod lzf;
mod read;
mod stream;
mod write;

pub use header::PcdEncoding;
pub(crate) use read::read;
pub(crate) use stream::PcdChunks;
pub(crate) use write::write;
