//! pss-render: the point set surface renderer of the thesis's section 2.5.
//!
//! - [`SurfaceTree`] (section 2.5.1): a QSplat-style bounding-sphere hierarchy over the
//!   points, whose leaves keep each point's local MLS model from pss-mls's batch projection
//!   as a [`Patch`]: support plane, polynomial and the extent of Figure 2.10.
//! - [`traverse`]: view-frustum and hierarchical back-face culling, sub-pixel nodes drawn
//!   as points without visiting their subtree, and each larger leaf drawn as its patch over
//!   a grid from its lazily evaluated [`Pyramid`] (sections 2.5.2, 2.5.3), or as a splat or
//!   point by [`Mode`].
//! - [`Camera`] and [`View`]: look-at and orbit cameras, perspective, and the default
//!   camera of a bounding box ([`Camera::fit_box`]).
//! - [`Lighting`]: headlight or directional light, Blinn–Phong, and a procedural
//!   environment map (Figure 2.12).
//! - [`Backend`]: one draw of a [`RenderFrame`]; [`SoftwareRasteriser`] is the multi-threaded,
//!   deterministic, headless implementation. [`write_png`] and [`write_gif`] save images.
//!
//! ```
//! use pss_core::{Point3, PointCloud};
//! use pss_render::{BuildOptions, Camera, Mode, RenderSettings, SoftwareRasteriser, SurfaceTree, View};
//!
//! // 600 points on a unit sphere.
//! let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
//! let points = (0..600).map(|i| {
//!     let y = 1.0 - 2.0 * (i as f64 + 0.5) / 600.0;
//!     let (s, t) = ((1.0 - y * y).sqrt(), golden * i as f64);
//!     Point3::new(s * t.cos(), y, s * t.sin())
//! }).collect();
//! let tree = SurfaceTree::build(&PointCloud::new(points).unwrap(), &BuildOptions::default())?;
//! let (min, max) = tree.bounds;
//! let view = View::new(Camera::fit_box(min, max, 0.0, 15.0, 1.0)?, 64, 64)?;
//! let (image, stats) = pss_render::render_tree(
//!     &tree, &view, Mode::Patches, &RenderSettings::default(), &mut SoftwareRasteriser::default())?;
//! assert_eq!(image.dimensions(), (64, 64));
//! assert!(stats.leaves_drawn > 0);
//! # Ok::<(), pss_render::RenderError>(())
//! ```

#![deny(missing_docs)]

pub mod backend;
pub mod camera;
pub mod colormap;
pub mod draw;
pub mod error;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod hierarchy;
pub mod mesh;
pub mod output;
pub mod patch;
pub mod raster;
pub mod shading;

pub use backend::{Backend, RenderFrame};
pub use camera::{Camera, View};
pub use draw::{Mode, Primitive, Stats, TraversalOptions, mesh_primitives, traverse};
pub use error::RenderError;
/// The graphics maths crate of the public API (vectors of cameras and primitives).
pub use glam;
pub use hierarchy::{BuildOptions, Leaf, Node, NodeKind, Solver, SurfaceTree};
pub use image::RgbImage;
pub use mesh::TriangleMesh;
pub use output::{write_gif, write_png};
pub use patch::{GridLevel, Patch, Pyramid};
pub use raster::SoftwareRasteriser;
pub use shading::{Light, Lighting, Material};

/// What a render takes besides the model, the view and the mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Light, material, environment, base colour and background.
    pub lighting: Lighting,
    /// The side of a point in [`Mode::Points`], in pixels.
    pub point_size: f32,
    /// Hierarchical back-face culling of the tree.
    pub backface_culling: bool,
    /// Flat rather than Gouraud shading in [`Mode::Mesh`].
    pub flat_mesh: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            lighting: Lighting::default(),
            point_size: 2.0,
            backface_culling: true,
            flat_mesh: false,
        }
    }
}

/// Renders `tree` through `view` in `mode` on `backend`: the traversal ([`traverse`]) and
/// one draw. [`Mode::Mesh`] needs a mesh ([`render_mesh`]) and is an error here.
pub fn render_tree(
    tree: &SurfaceTree,
    view: &View,
    mode: Mode,
    settings: &RenderSettings,
    backend: &mut dyn Backend,
) -> Result<(RgbImage, Stats), RenderError> {
    if mode == Mode::Mesh {
        return Err(RenderError::InvalidParameter {
            name: "mode",
            value: mode.name().into(),
            reason: "needs a mesh: the input has no faces",
        });
    }
    let options = TraversalOptions {
        mode,
        base_color: settings.lighting.base_color,
        point_size: settings.point_size,
        backface_culling: settings.backface_culling,
    };
    let (primitives, stats) = traverse(tree, view, &options);
    let image = backend.draw(&RenderFrame {
        view,
        lighting: &settings.lighting,
        primitives: &primitives,
    })?;
    Ok((image, stats))
}

/// Renders `mesh` through `view` ([`Mode::Mesh`]), flat or Gouraud shaded by `settings`.
pub fn render_mesh(
    mesh: &TriangleMesh,
    view: &View,
    settings: &RenderSettings,
    backend: &mut dyn Backend,
) -> Result<RgbImage, RenderError> {
    let primitives = mesh_primitives(mesh, settings.flat_mesh);
    backend.draw(&RenderFrame {
        view,
        lighting: &settings.lighting,
        primitives: &primitives,
    })
}
