//! What a frame draws: the [`Mode`]s, the back-end-neutral [`Primitive`]s, and the
//! view-dependent traversal of the sphere hierarchy (section 2.5.1) that turns a
//! [`SurfaceTree`] into them.

use std::ops::Range;

use glam::Vec3;

use crate::camera::View;
use crate::colormap;
use crate::hierarchy::{Node, NodeKind, SurfaceTree};
use crate::mesh::TriangleMesh;
use crate::patch::{GridLevel, level_for};

/// The rendering modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mode {
    /// The thesis's renderer: each leaf larger than a pixel as its polynomial patch over a
    /// grid of its pyramid (sections 2.5.2, 2.5.3), Figure 2.11 (d).
    Patches,
    /// Each leaf as a disc of the patch's extent in its support plane, oriented by the MLS
    /// normal (a normal-oriented ellipse on screen), Figure 2.11 (b).
    Splats,
    /// The representation points, one small square each, Figure 2.11 (a).
    Points,
    /// A triangle mesh, flat or Gouraud shaded, Figure 2.11 (c).
    Mesh,
    /// Patches, each in a colour of its own, Figure 2.11 (e, f).
    PatchIds,
    /// Patches coloured by MLS mean curvature (diverging map, symmetric about zero).
    Curvature,
    /// Patches coloured by a per-point scalar (sequential map over its central 98%).
    Error,
}

impl Mode {
    /// Every mode, in the order above.
    pub const ALL: [Mode; 7] = [
        Mode::Patches,
        Mode::Splats,
        Mode::Points,
        Mode::Mesh,
        Mode::PatchIds,
        Mode::Curvature,
        Mode::Error,
    ];

    /// The mode's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Patches => "patches",
            Mode::Splats => "splats",
            Mode::Points => "points",
            Mode::Mesh => "mesh",
            Mode::PatchIds => "patch-ids",
            Mode::Curvature => "curvature",
            Mode::Error => "error",
        }
    }
}

/// One thing to draw, in world coordinates; colours are linear RGB albedos that the
/// back-end shades with the frame's lighting.
#[derive(Clone, Debug, PartialEq)]
pub enum Primitive<'a> {
    /// A patch's grid level as a quad mesh (two triangles a cell), Gouraud shaded from the
    /// grid's normals.
    Grid {
        /// The evaluated level.
        grid: &'a GridLevel,
        /// The albedo.
        color: [f32; 3],
    },
    /// A disc of `radius` around `center` in the plane of `normal`, flat shaded.
    Disc {
        /// The centre.
        center: Vec3,
        /// The unit normal.
        normal: Vec3,
        /// The radius.
        radius: f32,
        /// The albedo.
        color: [f32; 3],
    },
    /// A screen-aligned square of `size` pixels at `position`, shaded with `normal`.
    Point {
        /// The position.
        position: Vec3,
        /// The normal.
        normal: Vec3,
        /// The albedo.
        color: [f32; 3],
        /// The side in pixels.
        size: f32,
    },
    /// A range of a mesh's triangles.
    Triangles {
        /// The mesh.
        mesh: &'a TriangleMesh,
        /// Which triangles.
        range: Range<u32>,
        /// Flat (face normals) rather than Gouraud (vertex normals) shading.
        flat: bool,
    },
}

/// Counts of one traversal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Nodes visited.
    pub visited: usize,
    /// Subtrees culled by the view frustum.
    pub frustum_culled: usize,
    /// Subtrees culled as back-facing.
    pub backface_culled: usize,
    /// Nodes (inner or leaf) smaller than a pixel, drawn as one point.
    pub subpixel: usize,
    /// Leaves drawn as patches, discs or points of their own.
    pub leaves_drawn: usize,
    /// Triangles in the patches drawn (two per grid cell).
    pub patch_triangles: usize,
}

impl std::ops::Add for Stats {
    type Output = Stats;
    fn add(self, o: Stats) -> Stats {
        Stats {
            visited: self.visited + o.visited,
            frustum_culled: self.frustum_culled + o.frustum_culled,
            backface_culled: self.backface_culled + o.backface_culled,
            subpixel: self.subpixel + o.subpixel,
            leaves_drawn: self.leaves_drawn + o.leaves_drawn,
            patch_triangles: self.patch_triangles + o.patch_triangles,
        }
    }
}

/// How the traversal draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraversalOptions {
    /// The mode: any but [`Mode::Mesh`], which has no tree.
    pub mode: Mode,
    /// The albedo where the cloud has no colours.
    pub base_color: [f32; 3],
    /// The side of a [`Mode::Points`] point, in pixels.
    pub point_size: f32,
    /// Hierarchical back-face culling (needs consistently oriented normals).
    pub backface_culling: bool,
}

/// Subtrees at most this deep below the root are traversed in parallel.
const PARALLEL_DEPTH: u32 = 10;

/// The primitives of `tree` seen through `view`, in the tree's order (so the same at any
/// thread count), and the traversal's counts. From the root down (section 2.5.1): a node
/// outside the frustum or facing away is skipped; a node whose sphere projects to less
/// than a pixel is drawn as a point without visiting its subtree; a leaf larger than a
/// pixel is drawn as the mode asks, its pyramid level chosen by [`level_for`] from the
/// projected diameter of its extent.
pub fn traverse<'a>(
    tree: &'a SurfaceTree,
    view: &View,
    options: &TraversalOptions,
) -> (Vec<Primitive<'a>>, Stats) {
    let mut out = Vec::new();
    let stats = visit(tree, view, options, 0, 0, &mut out);
    (out, stats)
}

/// The albedo of a node under the options' mode.
fn albedo(
    tree: &SurfaceTree,
    node: &Node,
    leaf: Option<u32>,
    options: &TraversalOptions,
) -> [f32; 3] {
    match options.mode {
        Mode::PatchIds => colormap::patch_color(leaf.unwrap_or(0)),
        Mode::Curvature => {
            let (lo, hi) = tree.curvature_range;
            let scale = lo.abs().max(hi.abs());
            colormap::diverging(if scale > 0.0 {
                node.curvature / scale
            } else {
                0.0
            })
        }
        Mode::Error => {
            let (lo, hi) = tree.scalar_range;
            colormap::sequential(if hi > lo {
                (node.scalar - lo) / (hi - lo)
            } else {
                0.0
            })
        }
        _ if tree.has_colors => node.color,
        _ => options.base_color,
    }
}

fn visit<'a>(
    tree: &'a SurfaceTree,
    view: &View,
    options: &TraversalOptions,
    at: u32,
    depth: u32,
    out: &mut Vec<Primitive<'a>>,
) -> Stats {
    let node = &tree.nodes[at as usize];
    let mut stats = Stats {
        visited: 1,
        ..Stats::default()
    };
    let c = view.to_camera(node.center);
    if view.sphere_outside(c, node.radius) {
        stats.frustum_culled = 1;
        return stats;
    }
    if options.backface_culling && node.faces_away(view.camera.eye) {
        stats.backface_culled = 1;
        return stats;
    }
    let leaf = match node.kind {
        NodeKind::Leaf(l) => Some(l),
        NodeKind::Inner(..) => None,
    };
    let subpixel = c.z > view.near && 2.0 * view.pixel_radius(node.radius, c.z) < 1.0;
    if subpixel {
        stats.subpixel = 1;
        let normal = leaf.map_or(node.cone_axis, |l| tree.leaves[l as usize].normal);
        out.push(Primitive::Point {
            position: node.center,
            normal,
            color: albedo(tree, node, leaf, options),
            size: if options.mode == Mode::Points {
                options.point_size
            } else {
                1.0
            },
        });
        return stats;
    }
    match node.kind {
        NodeKind::Inner(a, b) => {
            if depth < PARALLEL_DEPTH {
                let (mut left, mut right) = (Vec::new(), Vec::new());
                let (sa, sb) = rayon::join(
                    || visit(tree, view, options, a, depth + 1, &mut left),
                    || visit(tree, view, options, b, depth + 1, &mut right),
                );
                out.append(&mut left);
                out.append(&mut right);
                stats + sa + sb
            } else {
                let sa = visit(tree, view, options, a, depth + 1, out);
                let sb = visit(tree, view, options, b, depth + 1, out);
                stats + sa + sb
            }
        }
        NodeKind::Leaf(l) => {
            let leaf = &tree.leaves[l as usize];
            let color = albedo(tree, node, Some(l), options);
            stats.leaves_drawn = 1;
            match options.mode {
                Mode::Splats => out.push(Primitive::Disc {
                    center: leaf.point,
                    normal: leaf.normal,
                    radius: leaf.patch.extent,
                    color,
                }),
                Mode::Points => out.push(Primitive::Point {
                    position: leaf.point,
                    normal: leaf.normal,
                    color,
                    size: options.point_size,
                }),
                _ => {
                    let depth = view.to_camera(leaf.patch.origin).z;
                    let diameter = 2.0 * view.pixel_radius(leaf.patch.extent, depth);
                    let grid = leaf.grid(level_for(diameter));
                    stats.patch_triangles = 2 * grid.cells.len();
                    out.push(Primitive::Grid { grid, color });
                }
            }
            stats
        }
    }
}

/// Triangles of a mesh per [`Primitive::Triangles`]: small enough that the bands of the
/// rasteriser share the work, large enough that their count stays small.
pub const MESH_CHUNK: u32 = 256;

/// The primitives of a whole mesh, in chunks of [`MESH_CHUNK`] triangles.
pub fn mesh_primitives(mesh: &TriangleMesh, flat: bool) -> Vec<Primitive<'_>> {
    let n = mesh.triangles.len() as u32;
    (0..n.div_ceil(MESH_CHUNK))
        .map(|k| Primitive::Triangles {
            mesh,
            range: k * MESH_CHUNK..((k + 1) * MESH_CHUNK).min(n),
            flat,
        })
        .collect()
}
