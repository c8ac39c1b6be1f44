//! The [`Backend`] trait: one draw of a frame's primitives into an image.

use image::RgbImage;

use crate::RenderError;
use crate::camera::View;
use crate::draw::Primitive;
use crate::shading::Lighting;

/// One frame to draw: the view, the lighting and the primitives, in drawing order.
#[derive(Clone, Copy, Debug)]
pub struct RenderFrame<'f, 'a> {
    /// The camera and image size.
    pub view: &'f View,
    /// The light, material and background.
    pub lighting: &'f Lighting,
    /// What to draw. Where two primitives cover a pixel at the same depth, the earlier one
    /// wins, so the image is a function of this order alone.
    pub primitives: &'f [Primitive<'a>],
}

/// A renderer back-end: draws one [`RenderFrame`], z-buffered, into an RGB image (8-bit sRGB).
/// [`crate::SoftwareRasteriser`] is the default implementation; with the cargo feature
/// `gpu`, `gpu::GpuRasteriser` (wgpu) draws the same frames.
pub trait Backend {
    /// Draws `frame`.
    fn draw(&mut self, frame: &RenderFrame<'_, '_>) -> Result<RgbImage, RenderError>;
}
