//! The half-edge mesh. TO BE WRITTEN by the mesh helper.
