//! The software rasteriser: the default [`Backend`], multi-threaded with rayon over bands
//! of rows, z-buffered, deterministic and headless.
//!
//! A frame is drawn in three steps. (1) Each primitive is transformed and shaded at its
//! vertices (Blinn–Phong, [`Shader`]) in parallel, in order. (2) Each is binned into the
//! bands of rows its screen box meets. (3) The bands are rasterised in parallel, each by one
//! thread going through its primitives in frame order: a pixel keeps the nearest sample,
//! and of equal depths the first, so each pixel's value depends on the frame alone, not on
//! the thread count or schedule.
//!
//! Depth is stored as 1/w (w the camera depth), which is affine in screen space, so it is
//! interpolated linearly; colours are interpolated perspective-correctly. Triangles are
//! drawn from both sides (the lighting is two-sided) and dropped when a vertex is behind the
//! near plane, as are discs that cross it.

use glam::Vec3;
use image::RgbImage;
use rayon::prelude::*;

use crate::RenderError;
use crate::backend::{Backend, Frame};
use crate::camera::View;
use crate::draw::Primitive;
use crate::shading::Shader;

/// The software rasteriser.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SoftwareRasteriser {
    /// Rows per band, the unit of parallel work.
    pub band_rows: u32,
}

impl Default for SoftwareRasteriser {
    fn default() -> Self {
        SoftwareRasteriser { band_rows: 8 }
    }
}

/// A vertex on screen: pixel position, 1/w (not positive: behind the near plane), and the
/// shaded colour times 1/w.
#[derive(Clone, Copy, Debug)]
struct ScreenVertex {
    x: f32,
    y: f32,
    iw: f32,
    c: [f32; 3],
}

/// A primitive's shape on screen.
enum Shape<'a> {
    /// Quads of an (n + 1)² vertex grid, by lower-left vertex.
    Grid { n: u32, cells: &'a [u32] },
    /// Independent triangles, three vertices each.
    Triangles,
    /// A disc in camera coordinates, flat shaded.
    Disc {
        center: Vec3,
        normal: Vec3,
        radius2: f32,
        color: [f32; 3],
    },
    /// A square of `half` × 2 pixels about the single vertex.
    Point { half: f32 },
}

/// A primitive ready to rasterise, with its screen box (pixel rows and columns, inclusive).
struct Prepared<'a> {
    vertices: Vec<ScreenVertex>,
    shape: Shape<'a>,
    rows: (i32, i32),
    columns: (i32, i32),
}

/// One band of the frame buffer.
struct Band<'b> {
    color: &'b mut [[f32; 3]],
    depth: &'b mut [f32],
    width: i32,
    first_row: i32,
    rows: i32,
}

impl Band<'_> {
    #[inline]
    fn write(&mut self, x: i32, y: i32, iw: f32, c: [f32; 3]) {
        let at = ((y - self.first_row) * self.width + x) as usize;
        if iw > self.depth[at] {
            self.depth[at] = iw;
            self.color[at] = c;
        }
    }
}

impl Backend for SoftwareRasteriser {
    fn draw(&mut self, frame: &Frame<'_, '_>) -> Result<RgbImage, RenderError> {
        if self.band_rows == 0 {
            return Err(RenderError::InvalidParameter {
                name: "band rows",
                value: "0".into(),
                reason: "must be at least 1",
            });
        }
        let view = frame.view;
        let shader = Shader::new(frame.lighting, view);
        let prepared: Vec<Option<Prepared<'_>>> = frame
            .primitives
            .par_iter()
            .map(|p| prepare(p, view, &shader))
            .collect();
        let (w, h) = (view.width as i32, view.height as i32);
        let rows = self.band_rows as i32;
        let band_count = (h + rows - 1) / rows;
        let mut bins: Vec<Vec<u32>> = vec![Vec::new(); band_count as usize];
        for (k, p) in prepared.iter().enumerate() {
            let Some(p) = p else { continue };
            let (r0, r1) = (p.rows.0.max(0), p.rows.1.min(h - 1));
            if r0 > r1 || p.columns.0 > w - 1 || p.columns.1 < 0 {
                continue;
            }
            for b in r0 / rows..=r1 / rows {
                bins[b as usize].push(k as u32);
            }
        }
        let pixels = (w * h) as usize;
        let band_pixels = (w * rows) as usize;
        let mut color = vec![frame.lighting.background; pixels];
        let mut depth = vec![0f32; pixels];
        let mut out = vec![0u8; pixels * 3];
        color
            .par_chunks_mut(band_pixels)
            .zip(depth.par_chunks_mut(band_pixels))
            .zip(out.par_chunks_mut(band_pixels * 3))
            .zip(bins.par_iter())
            .enumerate()
            .for_each(|(b, (((color, depth), out), bin))| {
                let first_row = b as i32 * rows;
                let mut band = Band {
                    rows: (color.len() / w as usize) as i32,
                    color,
                    depth,
                    width: w,
                    first_row,
                };
                for &k in bin {
                    if let Some(p) = &prepared[k as usize] {
                        rasterise(p, view, &mut band);
                    }
                }
                for (o, c) in out.chunks_exact_mut(3).zip(band.color.iter()) {
                    for i in 0..3 {
                        o[i] = to_srgb8(c[i]);
                    }
                }
            });
        RgbImage::from_raw(view.width, view.height, out).ok_or(RenderError::InvalidParameter {
            name: "image size",
            value: format!("{w}x{h}"),
            reason: "too large",
        })
    }
}

/// An 8-bit sRGB value of a linear component (clamped to [0, 1]).
fn to_srgb8(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// A world point with its normal and albedo, projected and shaded.
#[inline]
fn vertex(view: &View, shader: &Shader, p: Vec3, n: Vec3, albedo: [f32; 3]) -> ScreenVertex {
    let c = view.to_camera(p);
    if c.z <= view.near {
        return ScreenVertex {
            x: 0.0,
            y: 0.0,
            iw: -1.0,
            c: [0.0; 3],
        };
    }
    let (x, y, w) = view.project_camera(c);
    let iw = 1.0 / w;
    let s = shader.shade(p, n, albedo);
    ScreenVertex {
        x,
        y,
        iw,
        c: [s[0] * iw, s[1] * iw, s[2] * iw],
    }
}

/// The screen box of the vertices in front of the eye, as inclusive pixel ranges (pixel i
/// has its centre at i + 0.5).
fn screen_box(vertices: &[ScreenVertex]) -> Option<((i32, i32), (i32, i32))> {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
    );
    for v in vertices.iter().filter(|v| v.iw > 0.0) {
        x0 = x0.min(v.x);
        x1 = x1.max(v.x);
        y0 = y0.min(v.y);
        y1 = y1.max(v.y);
    }
    if !(x0 <= x1 && y0 <= y1)
        || !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite())
    {
        return None;
    }
    let lo = |a: f32| (a - 0.5).ceil().clamp(-1.0, 16385.0) as i32;
    let hi = |a: f32| (a - 0.5).floor().clamp(-1.0, 16385.0) as i32;
    Some(((lo(y0), hi(y1)), (lo(x0), hi(x1))))
}

/// Step 1: transforms and shades one primitive; `None` where nothing of it can show.
fn prepare<'a>(p: &Primitive<'a>, view: &View, shader: &Shader) -> Option<Prepared<'a>> {
    let (vertices, shape) = match p {
        Primitive::Grid { grid, color } => {
            let vertices: Vec<ScreenVertex> = grid
                .positions
                .iter()
                .zip(&grid.normals)
                .map(|(&p, &n)| vertex(view, shader, p, n, *color))
                .collect();
            (
                vertices,
                Shape::Grid {
                    n: grid.cells_per_side,
                    cells: &grid.cells,
                },
            )
        }
        Primitive::Triangles { mesh, range, flat } => {
            let mut vertices = Vec::with_capacity(3 * range.len());
            let albedo = shader.lighting().base_color;
            for t in range.clone() {
                let tri = mesh.triangles[t as usize];
                for i in tri {
                    let n = if *flat {
                        mesh.face_normals[t as usize]
                    } else {
                        mesh.normals[i as usize]
                    };
                    vertices.push(vertex(view, shader, mesh.positions[i as usize], n, albedo));
                }
            }
            (vertices, Shape::Triangles)
        }
        Primitive::Point {
            position,
            normal,
            color,
            size,
        } => (
            vec![vertex(view, shader, *position, *normal, *color)],
            Shape::Point {
                half: 0.5 * size.max(1.0),
            },
        ),
        Primitive::Disc {
            center,
            normal,
            radius,
            color,
        } => {
            let c = view.to_camera(*center);
            if c.z - radius <= view.near {
                return None;
            }
            let (x, y, _) = view.project_camera(c);
            let r = view.focal * radius / (c.z - radius);
            let shaded = shader.shade(*center, *normal, *color);
            return Some(Prepared {
                vertices: Vec::new(),
                shape: Shape::Disc {
                    center: c,
                    normal: view.direction_to_camera(*normal),
                    radius2: radius * radius,
                    color: shaded,
                },
                rows: ((y - r - 0.5).ceil() as i32, (y + r - 0.5).floor() as i32),
                columns: ((x - r - 0.5).ceil() as i32, (x + r - 0.5).floor() as i32),
            });
        }
    };
    let (mut rows, mut columns) = screen_box(&vertices)?;
    if let Shape::Point { half } = shape {
        let v = vertices[0];
        rows = ((v.y - half).round() as i32, (v.y + half).round() as i32 - 1);
        columns = ((v.x - half).round() as i32, (v.x + half).round() as i32 - 1);
    }
    Some(Prepared {
        vertices,
        shape,
        rows,
        columns,
    })
}

/// Step 3: draws one prepared primitive into the rows of `band`.
fn rasterise(p: &Prepared<'_>, view: &View, band: &mut Band<'_>) {
    let rows = (
        p.rows.0.max(band.first_row),
        p.rows.1.min(band.first_row + band.rows - 1),
    );
    let columns = (p.columns.0.max(0), p.columns.1.min(band.width - 1));
    if rows.0 > rows.1 || columns.0 > columns.1 {
        return;
    }
    let v = &p.vertices;
    match p.shape {
        Shape::Grid { n, cells } => {
            let stride = n as usize + 1;
            for &c in cells {
                let c = c as usize;
                let (a, b, d, e) = (v[c], v[c + 1], v[c + stride], v[c + stride + 1]);
                triangle(a, b, e, rows, columns, band);
                triangle(a, e, d, rows, columns, band);
            }
        }
        Shape::Triangles => {
            for t in v.chunks_exact(3) {
                triangle(t[0], t[1], t[2], rows, columns, band);
            }
        }
        Shape::Point { .. } => {
            let s = v[0];
            if s.iw <= 0.0 {
                return;
            }
            let c = [s.c[0] / s.iw, s.c[1] / s.iw, s.c[2] / s.iw];
            for y in rows.0..=rows.1 {
                for x in columns.0..=columns.1 {
                    band.write(x, y, s.iw, c);
                }
            }
        }
        Shape::Disc {
            center,
            normal,
            radius2,
            color,
        } => {
            let (cx, cy) = (0.5 * view.width as f32, 0.5 * view.height as f32);
            let nc = normal.dot(center);
            for y in rows.0..=rows.1 {
                let dy = -(y as f32 + 0.5 - cy) / view.focal;
                for x in columns.0..=columns.1 {
                    let d = Vec3::new((x as f32 + 0.5 - cx) / view.focal, dy, 1.0);
                    let nd = normal.dot(d);
                    if nd.abs() < 1e-6 {
                        continue;
                    }
                    let t = nc / nd;
                    if t <= view.near || (d * t - center).length_squared() > radius2 {
                        continue;
                    }
                    band.write(x, y, 1.0 / t, color);
                }
            }
        }
    }
}

/// Draws a triangle clipped to `rows` × `columns`: pixels whose centres lie inside it (or
/// on an edge), from either side; dropped when a vertex is behind the near plane.
#[inline]
fn triangle(
    a: ScreenVertex,
    b: ScreenVertex,
    c: ScreenVertex,
    rows: (i32, i32),
    columns: (i32, i32),
    band: &mut Band<'_>,
) {
    if a.iw <= 0.0 || b.iw <= 0.0 || c.iw <= 0.0 {
        return;
    }
    let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    let (b, c, area) = if area < 0.0 {
        (c, b, -area)
    } else {
        (b, c, area)
    };
    if !(area > 1e-12) {
        return;
    }
    let y0 = ((a.y.min(b.y).min(c.y) - 0.5).ceil() as i32).max(rows.0);
    let y1 = ((a.y.max(b.y).max(c.y) - 0.5).floor() as i32).min(rows.1);
    let x0 = ((a.x.min(b.x).min(c.x) - 0.5).ceil() as i32).max(columns.0);
    let x1 = ((a.x.max(b.x).max(c.x) - 0.5).floor() as i32).min(columns.1);
    if y0 > y1 || x0 > x1 {
        return;
    }
    let inv = 1.0 / area;
    let tolerance = -1e-5 * area;
    // Edge functions: e0 is the weight of a (edge b–c), e1 of b (edge c–a), e2 of c.
    let edge = |p: &ScreenVertex, q: &ScreenVertex, x: f32, y: f32| {
        (q.x - p.x) * (y - p.y) - (q.y - p.y) * (x - p.x)
    };
    for y in y0..=y1 {
        let py = y as f32 + 0.5;
        for x in x0..=x1 {
            let px = x as f32 + 0.5;
            let w0 = edge(&b, &c, px, py);
            let w1 = edge(&c, &a, px, py);
            let w2 = edge(&a, &b, px, py);
            if w0 < tolerance || w1 < tolerance || w2 < tolerance {
                continue;
            }
            let (l0, l1, l2) = (w0 * inv, w1 * inv, w2 * inv);
            let iw = l0 * a.iw + l1 * b.iw + l2 * c.iw;
            if iw <= 0.0 {
                continue;
            }
            let k = 1.0 / iw;
            let col = [
                (l0 * a.c[0] + l1 * b.c[0] + l2 * c.c[0]) * k,
                (l0 * a.c[1] + l1 * b.c[1] + l2 * c.c[1]) * k,
                (l0 * a.c[2] + l1 * b.c[2] + l2 * c.c[2]) * k,
            ];
            band.write(x, y, iw, col);
        }
    }
}
