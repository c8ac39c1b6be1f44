//! The software rasteriser: the default [`Backend`], multi-threaded with rayon over bands
//! of rows, z-buffered, deterministic and headless.
//!
//! A frame is drawn in three steps. (1) Each primitive's screen box is found (from a
//! bounding sphere, or its vertices for a mesh) and it is binned into the bands of rows the
//! box meets. (2) The bands are drawn in parallel, each by one thread going through its
//! primitives in frame order: it projects their vertices and rasterises them, keeping at
//! each pixel the nearest sample, and of equal depths the first, so each pixel's value
//! depends on the frame alone, not on the thread count or schedule. (3) Each band's pixels
//! are shaded (Blinn–Phong, [`Shader`]) from the normal and albedo the nearest sample left
//! there: deferred shading, so the cost of lighting is paid once a pixel, not once a patch
//! vertex, and patches are shaded per pixel with their interpolated normals. Gouraud-shaded
//! meshes are the exception: their colours are shaded at the vertices and interpolated.
//!
//! Depth is stored as 1/w (w the camera depth), which is affine in screen space, so it is
//! interpolated linearly. Normals and colours are interpolated linearly in screen space
//! too, as in classic Gouraud shading: exact enough for patch cells, which are smaller than
//! a pixel, and a slight (and classic) distortion across large mesh triangles.
//! Triangles are drawn from both sides (the lighting is two-sided) and dropped when a
//! vertex is behind the near plane, as are discs and patches that reach it.

use glam::Vec3;
use image::RgbImage;
use rayon::prelude::*;

use crate::RenderError;
use crate::backend::{Backend, RenderFrame};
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
        SoftwareRasteriser { band_rows: 32 }
    }
}

/// A vertex on screen: pixel position, 1/w (not positive: behind the near plane), and an
/// attribute (the normal, or the shaded colour of a Gouraud mesh).
#[derive(Clone, Copy, Debug, Default)]
struct ScreenVertex {
    x: f32,
    y: f32,
    iw: f32,
    a: Vec3,
    /// The last pixel column and row whose centres are at or before (x, y), as floats
    /// ([`floor_fast`]). A quad whose corners all share one of these holds no pixel centre.
    ix: f32,
    iy: f32,
}

/// What a pixel holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Nothing was drawn: the background.
    Empty,
    /// A normal and an albedo, shaded at the end.
    Deferred,
    /// A colour shaded already (Gouraud meshes).
    Shaded,
}

/// One band of the frame buffer.
struct Band<'b> {
    depth: &'b mut [f32],
    value: &'b mut [Vec3],
    albedo: &'b mut [[f32; 3]],
    kind: &'b mut [Kind],
    width: i32,
    first_row: i32,
    rows: i32,
}

impl Band<'_> {
    #[inline]
    fn write(&mut self, x: i32, y: i32, iw: f32, value: Vec3, albedo: [f32; 3], kind: Kind) {
        let at = ((y - self.first_row) * self.width + x) as usize;
        if iw > self.depth[at] {
            self.depth[at] = iw;
            self.value[at] = value;
            self.albedo[at] = albedo;
            self.kind[at] = kind;
        }
    }
}

/// A screen box in pixel positions (x0, y0, x1, y1).
type ScreenBox = (f32, f32, f32, f32);

impl Backend for SoftwareRasteriser {
    fn draw(&mut self, frame: &RenderFrame<'_, '_>) -> Result<RgbImage, RenderError> {
        if self.band_rows == 0 {
            return Err(RenderError::InvalidParameter {
                name: "band rows",
                value: "0".into(),
                reason: "must be at least 1",
            });
        }
        let view = frame.view;
        let shader = Shader::new(frame.lighting, view);
        let (w, h) = (view.width as i32, view.height as i32);
        let rows = self.band_rows as i32;
        let band_count = (h + rows - 1) / rows;
        let boxes: Vec<Option<ScreenBox>> = frame
            .primitives
            .par_iter()
            .map(|p| screen_box(p, view))
            .collect();
        let mut bins: Vec<Vec<u32>> = vec![Vec::new(); band_count as usize];
        for (k, b) in boxes.iter().enumerate() {
            let Some((x0, y0, x1, y1)) = *b else { continue };
            if x1 < 0.0 || y1 < 0.0 || x0 > w as f32 || y0 > h as f32 {
                continue;
            }
            let r0 = (y0.max(0.0) as i32 / rows).min(band_count - 1);
            let r1 = (y1.min(h as f32 - 1.0).max(0.0) as i32 / rows).min(band_count - 1);
            for bin in &mut bins[r0 as usize..=r1 as usize] {
                bin.push(k as u32);
            }
        }
        let pixels = (w * h) as usize;
        let band_pixels = (w * rows) as usize;
        let mut out = vec![0u8; pixels * 3];
        out.par_chunks_mut(band_pixels * 3)
            .zip(bins.par_iter())
            .enumerate()
            .for_each(|(b, (out, bin))| {
                let len = out.len() / 3;
                let (mut depth, mut value) = (vec![0f32; len], vec![Vec3::ZERO; len]);
                let (mut albedo, mut kind) = (vec![[0f32; 3]; len], vec![Kind::Empty; len]);
                let mut band = Band {
                    depth: &mut depth,
                    value: &mut value,
                    albedo: &mut albedo,
                    kind: &mut kind,
                    width: w,
                    first_row: b as i32 * rows,
                    rows: len as i32 / w,
                };
                let mut scratch = Vec::new();
                for &k in bin {
                    draw_primitive(
                        &frame.primitives[k as usize],
                        view,
                        &shader,
                        &mut band,
                        &mut scratch,
                    );
                }
                resolve(&band, view, &shader, out);
            });
        RgbImage::from_raw(view.width, view.height, out).ok_or(RenderError::InvalidParameter {
            name: "image size",
            value: format!("{w}x{h}"),
            reason: "too large",
        })
    }
}

/// Step 3: the band's pixels in 8-bit sRGB.
fn resolve(band: &Band<'_>, view: &View, shader: &Shader, out: &mut [u8]) {
    let background = shader.lighting().background;
    let table = srgb_table();
    for (i, o) in out.chunks_exact_mut(3).enumerate() {
        let c = match band.kind[i] {
            Kind::Empty => background,
            Kind::Shaded => band.value[i].to_array(),
            Kind::Deferred => {
                let (x, y) = (
                    i as i32 % band.width,
                    band.first_row + i as i32 / band.width,
                );
                let p = view.unproject(x as f32 + 0.5, y as f32 + 0.5, 1.0 / band.depth[i]);
                shader.shade(p, band.value[i], band.albedo[i])
            }
        };
        for k in 0..3 {
            o[k] = to_srgb8(table, c[k]);
        }
    }
}

/// Entries of the linear-to-sRGB table: linear values are quantised to 1/4095, finer than
/// the 8-bit output's steps everywhere (its smallest step, near black, is 1/3295).
const SRGB_STEPS: usize = 4096;

/// The 8-bit sRGB values of linear 0, 1/4095, …, 1: a table built once, since the
/// conversion's `powf` had been a tenth of a frame.
fn srgb_table() -> &'static [u8; SRGB_STEPS] {
    static TABLE: std::sync::OnceLock<[u8; SRGB_STEPS]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|i| {
            let c = i as f32 / (SRGB_STEPS - 1) as f32;
            let s = if c <= 0.003_130_8 {
                12.92 * c
            } else {
                1.055 * c.powf(1.0 / 2.4) - 0.055
            };
            (s * 255.0 + 0.5) as u8
        })
    })
}

/// The 8-bit sRGB value of a linear component (clamped to [0, 1]; NaN as 0).
#[inline]
fn to_srgb8(table: &[u8; SRGB_STEPS], c: f32) -> u8 {
    let i = (c.clamp(0.0, 1.0) * (SRGB_STEPS - 1) as f32 + 0.5) as usize;
    table[i.min(SRGB_STEPS - 1)]
}

/// Step 1: the screen box of a primitive; `None` where nothing of it can show.
fn screen_box(p: &Primitive<'_>, view: &View) -> Option<ScreenBox> {
    match p {
        Primitive::Grid { grid, .. } => view.sphere_box(grid.center, grid.radius),
        Primitive::Disc { center, radius, .. } => view.sphere_box(*center, *radius),
        Primitive::Point { position, size, .. } => {
            let (x, y, w) = view.project(*position);
            let half = 0.5 * size.max(1.0);
            (w > view.near).then_some((x - half, y - half, x + half, y + half))
        }
        Primitive::Triangles { mesh, range, .. } => {
            let (mut x0, mut y0, mut x1, mut y1) = (
                f32::INFINITY,
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::NEG_INFINITY,
            );
            for t in range.clone() {
                for i in mesh.triangles[t as usize] {
                    let (x, y, w) = view.project(mesh.positions[i as usize]);
                    if w > view.near {
                        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                    }
                }
            }
            (x0 <= x1 && y0 <= y1 && x0.is_finite() && y1.is_finite()).then_some((x0, y0, x1, y1))
        }
    }
}

/// A world point projected, with its attribute.
#[inline(always)]
fn vertex(view: &View, p: Vec3, a: Vec3) -> ScreenVertex {
    let c = view.to_camera(p);
    if c.z <= view.near {
        return ScreenVertex {
            x: 0.0,
            y: 0.0,
            iw: -1.0,
            a: Vec3::ZERO,
            ix: 0.0,
            iy: 0.0,
        };
    }
    let (x, y, w) = view.project_camera(c);
    let iw = 1.0 / w;
    ScreenVertex {
        x,
        y,
        iw,
        a,
        ix: floor_fast(x - 0.5),
        iy: floor_fast(y - 0.5),
    }
}

/// Step 2: projects one primitive and draws it into the rows of `band`, using `scratch`
/// for its vertices.
fn draw_primitive(
    p: &Primitive<'_>,
    view: &View,
    shader: &Shader,
    band: &mut Band<'_>,
    scratch: &mut Vec<ScreenVertex>,
) {
    let rows = (band.first_row, band.first_row + band.rows - 1);
    let columns = (0, band.width - 1);
    match p {
        Primitive::Grid { grid, color } => {
            scratch.resize(grid.positions.len(), ScreenVertex::default());
            let stride = grid.cells_per_side as usize + 1;
            // Only the vertices that drawn cells use; the others are never read.
            for (row, &(first, last)) in grid.spans.iter().enumerate() {
                if first > last {
                    continue;
                }
                let range = row * stride + first as usize..=row * stride + last as usize;
                for ((s, &p), &n) in scratch[range.clone()]
                    .iter_mut()
                    .zip(&grid.positions[range.clone()])
                    .zip(&grid.normals[range])
                {
                    *s = vertex(view, p, n);
                }
            }
            for &c in &grid.cells {
                let c = c as usize;
                let (a, b, d, e) = (
                    scratch[c],
                    scratch[c + 1],
                    scratch[c + stride],
                    scratch[c + stride + 1],
                );
                // Most cells are smaller than a pixel and hold no pixel centre: those whose
                // corners all lie after the same last centre, in x or in y, are skipped
                // before either triangle is set up. (A centre exactly on the cell's edge is
                // on the neighbouring cell's too.)
                let (x_lo, x_hi) = (
                    a.ix.min(b.ix).min(d.ix.min(e.ix)),
                    a.ix.max(b.ix).max(d.ix.max(e.ix)),
                );
                let (y_lo, y_hi) = (
                    a.iy.min(b.iy).min(d.iy.min(e.iy)),
                    a.iy.max(b.iy).max(d.iy.max(e.iy)),
                );
                if x_lo == x_hi || y_lo == y_hi || y_hi < rows.0 as f32 || y_lo >= rows.1 as f32 {
                    continue;
                }
                if x_hi - x_lo == 1.0 && y_hi - y_lo == 1.0 {
                    // The usual case: one candidate pixel centre, tested directly.
                    let (x, y) = (x_hi as i32, y_hi as i32);
                    if x >= columns.0 && x <= columns.1 && y >= rows.0 && y <= rows.1 {
                        let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                        for (p, q, r) in [(a, b, e), (a, e, d)] {
                            if let Some((iw, value)) = sample(p, q, r, px, py) {
                                band.write(x, y, iw, value, *color, Kind::Deferred);
                            }
                        }
                    }
                    continue;
                }
                triangle(a, b, e, rows, columns, band, *color, Kind::Deferred);
                triangle(a, e, d, rows, columns, band, *color, Kind::Deferred);
            }
        }
        Primitive::Triangles { mesh, range, flat } => {
            let albedo = shader.lighting().base_color;
            for t in range.clone() {
                let tri = mesh.triangles[t as usize];
                let [a, b, c] = tri.map(|i| {
                    let p = mesh.positions[i as usize];
                    if *flat {
                        vertex(view, p, mesh.face_normals[t as usize])
                    } else {
                        let n = mesh.normals[i as usize];
                        vertex(view, p, Vec3::from_array(shader.shade(p, n, albedo)))
                    }
                });
                let kind = if *flat { Kind::Deferred } else { Kind::Shaded };
                triangle(a, b, c, rows, columns, band, albedo, kind);
            }
        }
        Primitive::Point {
            position,
            normal,
            color,
            size,
        } => {
            let s = vertex(view, *position, *normal);
            if s.iw <= 0.0 {
                return;
            }
            let half = 0.5 * size.max(1.0);
            let (y0, y1) = ((s.y - half).round() as i32, (s.y + half).round() as i32 - 1);
            let (x0, x1) = ((s.x - half).round() as i32, (s.x + half).round() as i32 - 1);
            for y in y0.max(rows.0)..=y1.min(rows.1) {
                for x in x0.max(columns.0)..=x1.min(columns.1) {
                    band.write(x, y, s.iw, *normal, *color, Kind::Deferred);
                }
            }
        }
        Primitive::Disc {
            center,
            normal,
            radius,
            color,
        } => {
            let Some((bx0, by0, bx1, by1)) = view.sphere_box(*center, *radius) else {
                return;
            };
            let c = view.to_camera(*center);
            let n = view.direction_to_camera(*normal);
            let (cx, cy) = (0.5 * view.width as f32, 0.5 * view.height as f32);
            let nc = n.dot(c);
            let r2 = radius * radius;
            let (y0, y1) = (first_centre(by0).max(rows.0), last_centre(by1).min(rows.1));
            let (x0, x1) = (
                first_centre(bx0).max(columns.0),
                last_centre(bx1).min(columns.1),
            );
            for y in y0..=y1 {
                let dy = -(y as f32 + 0.5 - cy) / view.focal;
                for x in x0..=x1 {
                    let d = Vec3::new((x as f32 + 0.5 - cx) / view.focal, dy, 1.0);
                    let nd = n.dot(d);
                    if nd.abs() < 1e-6 {
                        continue;
                    }
                    let t = nc / nd;
                    if t <= view.near || (d * t - c).length_squared() > r2 {
                        continue;
                    }
                    band.write(x, y, 1.0 / t, *normal, *color, Kind::Deferred);
                }
            }
        }
    }
}

/// ⌊t⌋ for |t| < 2²², by rounding with the 1.5·2²³ trick and stepping down where that
/// rounded up, without a branch: no library call (`f32::floor` is one on baseline x86-64)
/// and no misprediction (the vertex and cell loops meet every outcome equally often).
/// Values beyond ±2²² are clamped; they are far off screen.
#[inline(always)]
fn floor_fast(t: f32) -> f32 {
    const MAGIC: f32 = 12_582_912.0;
    let t = t.clamp(-4_194_304.0, 4_194_304.0);
    let r = (t + MAGIC) - MAGIC;
    r - f32::from(u8::from(r > t))
}

/// The first pixel whose centre (i + 0.5) is at or after position `t`: ⌈t − 0.5⌉.
#[inline(always)]
fn first_centre(t: f32) -> i32 {
    -floor_fast(0.5 - t) as i32
}

/// The last pixel whose centre is at or before position `t`: ⌊t − 0.5⌋.
#[inline(always)]
fn last_centre(t: f32) -> i32 {
    floor_fast(t - 0.5) as i32
}

/// The depth (1/w) and attribute of triangle (a, b, c) at the point (px, py) where it
/// covers it (edges included), from either side: [`triangle`]'s test for one pixel.
#[inline(always)]
fn sample(
    a: ScreenVertex,
    b: ScreenVertex,
    c: ScreenVertex,
    px: f32,
    py: f32,
) -> Option<(f32, Vec3)> {
    if a.iw <= 0.0 || b.iw <= 0.0 || c.iw <= 0.0 {
        return None;
    }
    let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    let (b, c, area) = if area < 0.0 {
        (c, b, -area)
    } else {
        (b, c, area)
    };
    if area.is_nan() || area <= 1e-12 {
        return None;
    }
    let tolerance = -1e-5 * area;
    let w0 = (c.x - b.x) * (py - b.y) - (c.y - b.y) * (px - b.x);
    let w1 = (a.x - c.x) * (py - c.y) - (a.y - c.y) * (px - c.x);
    let w2 = (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x);
    if w0 < tolerance || w1 < tolerance || w2 < tolerance {
        return None;
    }
    let inv = 1.0 / area;
    let (l0, l1, l2) = (w0 * inv, w1 * inv, w2 * inv);
    let iw = l0 * a.iw + l1 * b.iw + l2 * c.iw;
    (iw > 0.0).then(|| (iw, a.a * l0 + b.a * l1 + c.a * l2))
}

/// Draws a triangle clipped to `rows` × `columns`: pixels whose centres lie inside it (or
/// on an edge), from either side; dropped when a vertex is behind the near plane. The
/// attribute is interpolated linearly on screen and stored with `albedo` as `kind`.
#[inline]
#[allow(clippy::too_many_arguments)]
fn triangle(
    a: ScreenVertex,
    b: ScreenVertex,
    c: ScreenVertex,
    rows: (i32, i32),
    columns: (i32, i32),
    band: &mut Band<'_>,
    albedo: [f32; 3],
    kind: Kind,
) {
    if a.iw <= 0.0 || b.iw <= 0.0 || c.iw <= 0.0 {
        return;
    }
    let y0 = first_centre(a.y.min(b.y).min(c.y)).max(rows.0);
    let y1 = last_centre(a.y.max(b.y).max(c.y)).min(rows.1);
    if y0 > y1 {
        return;
    }
    let x0 = first_centre(a.x.min(b.x).min(c.x)).max(columns.0);
    let x1 = last_centre(a.x.max(b.x).max(c.x)).min(columns.1);
    if x0 > x1 {
        return;
    }
    let area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    let (b, c, area) = if area < 0.0 {
        (c, b, -area)
    } else {
        (b, c, area)
    };
    if area.is_nan() || area <= 1e-12 {
        return;
    }
    let inv = 1.0 / area;
    let tolerance = -1e-5 * area;
    // Edge functions: w0 is the weight of a (edge b–c), w1 of b (edge c–a), w2 of c.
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
            let value = a.a * l0 + b.a * l1 + c.a * l2;
            band.write(x, y, iw, value, albedo, kind);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_srgb_table_matches_the_formula() {
        let table = srgb_table();
        assert_eq!(to_srgb8(table, 0.0), 0);
        assert_eq!(to_srgb8(table, 1.0), 255);
        assert_eq!(to_srgb8(table, 7.0), 255);
        assert_eq!(to_srgb8(table, f32::NAN), 0);
        // Linear 0.5 is sRGB 0.7354: 187.5, so 188 or, quantised, 187.
        assert!((187..=188).contains(&to_srgb8(table, 0.5)));
        assert!((i32::from(to_srgb8(table, 0.214)) - 128).abs() <= 1);
    }

    #[test]
    fn the_fast_floor_is_the_floor() {
        for t in [
            -3.7f32, -3.0, -0.5, -0.0, 0.0, 0.49, 0.5, 1.0, 1.999, 7.25, 511.5, 4e6,
        ] {
            assert_eq!(floor_fast(t), t.floor(), "{t}");
        }
        assert_eq!(floor_fast(1e9), 4_194_304.0);
    }

    #[test]
    fn pixel_centre_rounding_matches_ceil_and_floor() {
        for t in [
            -3.7f32, -0.5, 0.0, 0.49, 0.5, 0.51, 1.0, 7.25, 511.5, 1e6, -1e6,
        ] {
            let c = (t - 0.5).ceil() as i32;
            let f = (t - 0.5).floor() as i32;
            assert_eq!(first_centre(t), c, "{t}");
            assert_eq!(last_centre(t), f, "{t}");
        }
    }
}
