//! A frame's primitives as GPU vertex and index arrays: the CPU half of the wgpu back-end,
//! free of any device so that it is tested on its own.
//!
//! Every primitive becomes indexed triangles of [`Vertex`]es, in frame order, so that the
//! GPU's depth test (greater-or-equal fails at equal depth) keeps the earlier of two
//! primitives at one depth, as the software rasteriser does:
//!
//! - a [`Primitive::Grid`] is its grid's vertices and two triangles a drawn cell, (c, c+1,
//!   c+n+2) and (c, c+n+2, c+n+1), the software rasteriser's split;
//! - a [`Primitive::Disc`] is a square of side 2r in the disc's plane whose fragments outside
//!   the unit circle of its (u, v) coordinates are discarded: the disc exactly, as the
//!   software rasteriser's ray–disc test draws it;
//! - a [`Primitive::Point`] is a screen-aligned square of whole pixels at the point's depth,
//!   the pixels the software rasteriser fills;
//! - [`Primitive::Triangles`] are the mesh's triangles, flat shaded from the face normal or,
//!   Gouraud, with colours shaded at the vertices on the CPU.

use glam::Vec3;

use crate::backend::RenderFrame;
use crate::draw::Primitive;
use crate::shading::Shader;

/// How the fragment shader treats a vertex's attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Shading {
    /// The attribute is a normal, shaded per fragment (Blinn–Phong).
    Normal = 0,
    /// The attribute is a colour shaded already (Gouraud meshes).
    Colour = 1,
    /// A normal, as [`Shading::Normal`], and fragments with |(u, v)| > 1 are discarded.
    Disc = 2,
}

/// One GPU vertex, 48 bytes: world position, attribute (normal or shaded colour, by
/// [`Shading`]), albedo, the disc coordinates (u, v) and the shading as a float.
pub type Vertex = [f32; 12];

/// The vertex's byte size.
pub const VERTEX_BYTES: u64 = std::mem::size_of::<Vertex>() as u64;

/// Vertices per [`Chunk`] at most: 48 MiB of vertices a buffer, under every adapter's
/// buffer size limit (256 MiB by default).
pub const CHUNK_VERTICES: usize = 1 << 20;

/// A run of primitives drawn with one vertex and one index buffer.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Chunk {
    /// The vertices.
    pub vertices: Vec<Vertex>,
    /// Triangles, three indices each, into `vertices`.
    pub indices: Vec<u32>,
}

fn vertex(p: Vec3, attribute: Vec3, albedo: [f32; 3], uv: [f32; 2], shading: Shading) -> Vertex {
    [
        p.x,
        p.y,
        p.z,
        attribute.x,
        attribute.y,
        attribute.z,
        albedo[0],
        albedo[1],
        albedo[2],
        uv[0],
        uv[1],
        shading as u32 as f32,
    ]
}

/// Two unit vectors that with `n` make an orthonormal basis.
fn tangents(n: Vec3) -> (Vec3, Vec3) {
    let n = n.normalize_or_zero();
    let helper = if n.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    let t = n.cross(helper).normalize_or_zero();
    (t, n.cross(t))
}

/// The frame's primitives as chunks of at most [`CHUNK_VERTICES`] vertices (a single mesh
/// or grid larger than that is a chunk of its own), in frame order.
pub fn build(frame: &RenderFrame<'_, '_>) -> Vec<Chunk> {
    let view = frame.view;
    let shader = Shader::new(frame.lighting, view);
    let mut chunks = vec![Chunk::default()];
    for p in frame.primitives {
        let needed = match p {
            Primitive::Grid { grid, .. } => grid.positions.len(),
            Primitive::Triangles { range, .. } => 3 * range.len(),
            _ => 4,
        };
        let current = chunks.last().expect("there is always a chunk");
        if !current.vertices.is_empty() && current.vertices.len() + needed > CHUNK_VERTICES {
            chunks.push(Chunk::default());
        }
        let chunk = chunks.last_mut().expect("there is always a chunk");
        let base = chunk.vertices.len() as u32;
        match p {
            Primitive::Grid { grid, color } => {
                chunk.vertices.extend(
                    grid.positions
                        .iter()
                        .zip(&grid.normals)
                        .map(|(&p, &n)| vertex(p, n, *color, [0.0; 2], Shading::Normal)),
                );
                let stride = grid.cells_per_side + 1;
                for &c in &grid.cells {
                    let (a, b, d, e) = (c, c + 1, c + stride, c + stride + 1);
                    chunk.indices.extend([a, b, e, a, e, d].map(|i| base + i));
                }
            }
            Primitive::Disc {
                center,
                normal,
                radius,
                color,
            } => {
                let (t, s) = tangents(*normal);
                for (u, v) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let p = *center + (t * u + s * v) * *radius;
                    chunk
                        .vertices
                        .push(vertex(p, *normal, *color, [u, v], Shading::Disc));
                }
                chunk.indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
            }
            Primitive::Point {
                position,
                normal,
                color,
                size,
            } => {
                let (x, y, w) = view.project(*position);
                if w <= view.near || !x.is_finite() || !y.is_finite() {
                    continue;
                }
                // The software rasteriser fills the pixels round(x − s/2) ..
                // round(x + s/2) − 1: the square between those pixel edges.
                let half = 0.5 * size.max(1.0);
                let (x0, x1) = ((x - half).round(), (x + half).round());
                let (y0, y1) = ((y - half).round(), (y + half).round());
                for (px, py) in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)] {
                    let p = view.unproject(px, py, w);
                    chunk
                        .vertices
                        .push(vertex(p, *normal, *color, [0.0; 2], Shading::Normal));
                }
                chunk.indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
            }
            Primitive::Triangles { mesh, range, flat } => {
                let albedo = shader.lighting().base_color;
                for t in range.clone() {
                    for i in mesh.triangles[t as usize] {
                        let p = mesh.positions[i as usize];
                        chunk.vertices.push(if *flat {
                            vertex(
                                p,
                                mesh.face_normals[t as usize],
                                albedo,
                                [0.0; 2],
                                Shading::Normal,
                            )
                        } else {
                            let colour = shader.shade(p, mesh.normals[i as usize], albedo);
                            vertex(
                                p,
                                Vec3::from_array(colour),
                                albedo,
                                [0.0; 2],
                                Shading::Colour,
                            )
                        });
                    }
                }
                let n = 3 * range.len() as u32;
                chunk.indices.extend((0..n).map(|i| base + i));
            }
        }
    }
    chunks.retain(|c| !c.indices.is_empty());
    chunks
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::patch::{GridLevel, Patch};
    use crate::{Camera, Lighting, View};
    use pss_mls::basis::{MAX_COEFFICIENTS, Polynomial};

    fn view() -> View {
        let cam = Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 30.0).unwrap();
        View::new(cam, 64, 48).unwrap()
    }

    fn frame_of<'f, 'a>(
        view: &'f View,
        lighting: &'f Lighting,
        primitives: &'f [Primitive<'a>],
    ) -> RenderFrame<'f, 'a> {
        RenderFrame {
            view,
            lighting,
            primitives,
        }
    }

    #[test]
    fn a_disc_is_a_square_of_its_diameter_in_its_plane() {
        let (view, lighting) = (view(), Lighting::default());
        let n = Vec3::new(1.0, 2.0, 2.0) / 3.0;
        let prims = [Primitive::Disc {
            center: Vec3::new(0.1, 0.2, 0.3),
            normal: n,
            radius: 0.5,
            color: [0.5; 3],
        }];
        let chunks = build(&frame_of(&view, &lighting, &prims));
        assert_eq!(chunks.len(), 1);
        let c = &chunks[0];
        assert_eq!((c.vertices.len(), c.indices.len()), (4, 6));
        for v in &c.vertices {
            let p = Vec3::new(v[0], v[1], v[2]) - Vec3::new(0.1, 0.2, 0.3);
            // In the plane, at a corner of the square: |p| = r·√2, (u, v) = (±1, ±1).
            assert!(p.dot(n).abs() < 1e-6);
            assert!((p.length() - 0.5 * 2f32.sqrt()).abs() < 1e-5);
            assert_eq!(v[9].abs() + v[10].abs(), 2.0);
            assert_eq!(v[11], Shading::Disc as u32 as f32);
        }
    }

    #[test]
    fn a_point_covers_whole_pixels_at_its_own_depth() {
        let (view, lighting) = (view(), Lighting::default());
        let prims = [Primitive::Point {
            position: Vec3::new(0.05, -0.02, 0.5),
            normal: Vec3::Z,
            color: [1.0; 3],
            size: 3.0,
        }];
        let chunks = build(&frame_of(&view, &lighting, &prims));
        let (_, _, w) = view.project(Vec3::new(0.05, -0.02, 0.5));
        for v in &chunks[0].vertices {
            let (x, y, depth) = view.project(Vec3::new(v[0], v[1], v[2]));
            assert!((depth - w).abs() < 1e-4 * w);
            assert!((x - x.round()).abs() < 1e-3 && (y - y.round()).abs() < 1e-3);
        }
    }

    #[test]
    fn grid_cells_split_as_the_software_rasteriser_splits_them() {
        let patch = Patch {
            origin: Vec3::ZERO,
            u: Vec3::X,
            v: Vec3::Y,
            normal: Vec3::Z,
            polynomial: Polynomial {
                coefficients: [0.0; MAX_COEFFICIENTS],
                degree: pss_mls::Degree::new(2).unwrap(),
            },
            extent: 0.3,
        };
        let grid = GridLevel::evaluate(&patch, 1);
        let (view, lighting) = (view(), Lighting::default());
        let prims = [Primitive::Grid {
            grid: &grid,
            color: [0.2; 3],
        }];
        let chunks = build(&frame_of(&view, &lighting, &prims));
        let c = &chunks[0];
        assert_eq!(c.vertices.len(), grid.positions.len());
        assert_eq!(c.indices.len(), 6 * grid.cells.len());
        let n = grid.cells_per_side + 1;
        let first = grid.cells[0];
        assert_eq!(
            &c.indices[..6],
            &[
                first,
                first + 1,
                first + n + 1,
                first,
                first + n + 1,
                first + n
            ]
        );
    }

    #[test]
    fn large_frames_split_into_chunks_in_order() {
        let (view, lighting) = (view(), Lighting::default());
        let count = CHUNK_VERTICES / 4 + 3;
        let prims: Vec<Primitive<'_>> = (0..count)
            .map(|i| Primitive::Disc {
                center: Vec3::new(i as f32 * 1e-6, 0.0, 0.0),
                normal: Vec3::Z,
                radius: 0.01,
                color: [0.5; 3],
            })
            .collect();
        let chunks = build(&frame_of(&view, &lighting, &prims));
        assert_eq!(chunks.len(), 2);
        assert_eq!(chunks[0].vertices.len(), CHUNK_VERTICES);
        assert_eq!(chunks[1].vertices.len(), 12);
        // The second chunk's indices start again from zero, and its first disc is the
        // frame's (count − 3)th.
        assert_eq!(chunks[1].indices[0], 0);
        assert!((chunks[1].vertices[0][0] + 0.01 - (count - 3) as f32 * 1e-6).abs() < 1e-6);
    }
}
