//! Cameras and views: look-at and orbit cameras with a perspective projection, the default
//! camera as a function of the bounding box, and the screen-space sizes that the traversal
//! of section 2.5.1 needs.

use glam::{Mat3, Vec3};

use crate::RenderError;

/// The default vertical field of view, in degrees.
pub const DEFAULT_FOV_DEGREES: f32 = 30.0;
/// The default camera's azimuth, in degrees: 0 looks from +z towards −z.
pub const DEFAULT_AZIMUTH_DEGREES: f32 = 0.0;
/// The default camera's elevation, in degrees above the x–z plane.
pub const DEFAULT_ELEVATION_DEGREES: f32 = 15.0;

/// A perspective camera: an eye looking at a target, with an up direction and a field of
/// view. World y is up for the orbit cameras.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The eye point.
    pub eye: Vec3,
    /// The point looked at; the view direction is `target − eye`.
    pub target: Vec3,
    /// The approximate up direction (made orthogonal to the view direction).
    pub up: Vec3,
    /// The field of view, in radians, across the image's smaller side.
    pub fov: f32,
}

impl Camera {
    /// A camera at `eye` looking at `target`, `up` roughly up, with `fov_degrees` of field
    /// across the image's smaller side. Fails when the points coincide, `up` is parallel to
    /// the view direction, a value is not finite, or the field is not in (0°, 180°).
    pub fn look_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        fov_degrees: f32,
    ) -> Result<Self, RenderError> {
        if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
            return Err(RenderError::NonFinite {
                what: "camera vector",
                index: 0,
            });
        }
        if !(fov_degrees > 0.0 && fov_degrees < 180.0) {
            return Err(RenderError::InvalidParameter {
                name: "field of view",
                value: fov_degrees.to_string(),
                reason: "must be between 0 and 180 degrees",
            });
        }
        let forward = target - eye;
        if forward.length_squared() <= f32::MIN_POSITIVE
            || forward.cross(up).length_squared()
                <= 1e-12 * forward.length_squared() * up.length_squared()
        {
            return Err(RenderError::InvalidParameter {
                name: "camera",
                value: format!("eye {eye}, target {target}, up {up}"),
                reason: "the eye must differ from the target and up must not be along the view",
            });
        }
        Ok(Camera {
            eye,
            target,
            up,
            fov: fov_degrees.to_radians(),
        })
    }

    /// An orbit camera around `target` at `distance`, at `azimuth_degrees` about the y axis
    /// (0 on the +z side, 90 on the +x side) and `elevation_degrees` above the x–z plane
    /// (strictly between −90 and 90), up along +y.
    pub fn orbit(
        target: Vec3,
        distance: f32,
        azimuth_degrees: f32,
        elevation_degrees: f32,
        fov_degrees: f32,
    ) -> Result<Self, RenderError> {
        if !(distance > 0.0 && distance.is_finite()) {
            return Err(RenderError::InvalidParameter {
                name: "camera distance",
                value: distance.to_string(),
                reason: "must be positive and finite",
            });
        }
        if elevation_degrees.is_nan()
            || elevation_degrees.abs() >= 90.0
            || !azimuth_degrees.is_finite()
        {
            return Err(RenderError::InvalidParameter {
                name: "camera angles",
                value: format!("{azimuth_degrees},{elevation_degrees}"),
                reason: "the elevation must be strictly between -90 and 90 degrees",
            });
        }
        let (az, el) = (azimuth_degrees.to_radians(), elevation_degrees.to_radians());
        let direction = Vec3::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos());
        Camera::look_at(target + direction * distance, target, Vec3::Y, fov_degrees)
    }

    /// The default camera of a bounding box `[min, max]`: an orbit camera
    /// ([`Camera::orbit`]) around the box's centre at `azimuth_degrees` and
    /// `elevation_degrees`, with [`DEFAULT_FOV_DEGREES`] of field, at `distance_factor`
    /// times the distance at which the box's bounding sphere (centre, half the diagonal)
    /// just fits the field: R / sin(fov/2). A function of the box alone, so two samplings of
    /// one object render from (nearly) the same view.
    pub fn fit_box(
        min: Vec3,
        max: Vec3,
        azimuth_degrees: f32,
        elevation_degrees: f32,
        distance_factor: f32,
    ) -> Result<Self, RenderError> {
        if !(min.is_finite() && max.is_finite()) {
            return Err(RenderError::NonFinite {
                what: "bounding box corner",
                index: 0,
            });
        }
        if !(distance_factor > 0.0 && distance_factor.is_finite()) {
            return Err(RenderError::InvalidParameter {
                name: "camera distance factor",
                value: distance_factor.to_string(),
                reason: "must be positive and finite",
            });
        }
        let radius = ((max - min).length() * 0.5).max(f32::MIN_POSITIVE.sqrt());
        let half = DEFAULT_FOV_DEGREES.to_radians() * 0.5;
        Camera::orbit(
            (min + max) * 0.5,
            radius / half.sin() * distance_factor,
            azimuth_degrees,
            elevation_degrees,
            DEFAULT_FOV_DEGREES,
        )
    }
}

/// A camera over an image of `width` × `height` pixels: the world-to-camera rotation, the
/// focal length in pixels and the frustum, with the projections the traversal and the
/// rasteriser share.
///
/// Camera coordinates are x right, y up and depth w along the view direction; a point
/// projects to pixel (cx + f·x/w, cy − f·y/w), with pixel centres at half-integers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// The camera.
    pub camera: Camera,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Rows: the camera's right, up and forward axes in world coordinates.
    rotation: Mat3,
    /// The focal length in pixels: (smaller side / 2) / tan(fov / 2).
    pub focal: f32,
    /// The nearest depth drawn (a thousandth of the eye's distance to the target).
    pub near: f32,
}

impl View {
    /// The view of `camera` over a `width` × `height` image. Fails for a zero size or one
    /// over 16384 pixels a side.
    pub fn new(camera: Camera, width: u32, height: u32) -> Result<Self, RenderError> {
        if width == 0 || height == 0 || width > 16384 || height > 16384 {
            return Err(RenderError::InvalidParameter {
                name: "image size",
                value: format!("{width}x{height}"),
                reason: "each side must be 1 to 16384 pixels",
            });
        }
        let forward = (camera.target - camera.eye).normalize();
        let right = forward.cross(camera.up).normalize();
        let up = right.cross(forward);
        let focal = 0.5 * width.min(height) as f32 / (0.5 * camera.fov).tan();
        Ok(View {
            camera,
            width,
            height,
            rotation: Mat3::from_cols(right, up, forward).transpose(),
            focal,
            near: (camera.target - camera.eye).length() * 1e-3,
        })
    }

    /// The world-to-camera rotation: its rows are the camera's right, up and forward axes.
    #[inline]
    pub fn rotation(&self) -> Mat3 {
        self.rotation
    }

    /// `p` in camera coordinates (x right, y up, depth forward).
    #[inline]
    pub fn to_camera(&self, p: Vec3) -> Vec3 {
        self.rotation * (p - self.camera.eye)
    }

    /// The world point at camera depth `depth` on the ray through pixel position (x, y).
    #[inline]
    pub fn unproject(&self, x: f32, y: f32, depth: f32) -> Vec3 {
        let c = Vec3::new(
            (x - 0.5 * self.width as f32) / self.focal * depth,
            -(y - 0.5 * self.height as f32) / self.focal * depth,
            depth,
        );
        self.camera.eye + self.rotation.transpose() * c
    }

    /// The screen box of a world sphere, as (x0, y0, x1, y1) in pixel positions, or `None`
    /// where the sphere reaches the near plane.
    #[inline]
    pub fn sphere_box(&self, center: Vec3, radius: f32) -> Option<(f32, f32, f32, f32)> {
        let c = self.to_camera(center);
        if c.z - radius <= self.near {
            return None;
        }
        let (x, y, _) = self.project_camera(c);
        // The projected sphere lies within f·r/(w − r) of the projected centre.
        let r = self.focal * radius / (c.z - radius) * (1.0 + 1e-4) + 1e-3;
        Some((x - r, y - r, x + r, y + r))
    }

    /// A world direction in camera coordinates.
    #[inline]
    pub fn direction_to_camera(&self, d: Vec3) -> Vec3 {
        self.rotation * d
    }

    /// The pixel position (x, y) and depth of a point in camera coordinates; the depth is
    /// not positive behind the eye.
    #[inline]
    pub fn project_camera(&self, c: Vec3) -> (f32, f32, f32) {
        let inv = 1.0 / c.z;
        (
            0.5 * self.width as f32 + self.focal * c.x * inv,
            0.5 * self.height as f32 - self.focal * c.y * inv,
            c.z,
        )
    }

    /// The pixel position and depth of a world point.
    #[inline]
    pub fn project(&self, p: Vec3) -> (f32, f32, f32) {
        self.project_camera(self.to_camera(p))
    }

    /// The projected radius in pixels of a sphere of `radius` at camera depth `depth`
    /// (section 2.5.1: the radius scaled and divided by the distance in z).
    #[inline]
    pub fn pixel_radius(&self, radius: f32, depth: f32) -> f32 {
        radius * self.focal / depth.max(self.near)
    }

    /// Whether a sphere (centre in camera coordinates, radius) lies wholly outside the view
    /// frustum: behind the near plane or beyond one of the four side planes.
    pub fn sphere_outside(&self, c: Vec3, radius: f32) -> bool {
        if c.z + radius <= self.near {
            return true;
        }
        let tx = 0.5 * self.width as f32 / self.focal;
        let ty = 0.5 * self.height as f32 / self.focal;
        let (nx, ny) = ((1.0 + tx * tx).sqrt(), (1.0 + ty * ty).sqrt());
        (c.x.abs() - tx * c.z) / nx > radius || (c.y.abs() - ty * c.z) / ny > radius
    }

    /// The direction from a world point towards the eye, unit length.
    #[inline]
    pub fn towards_eye(&self, p: Vec3) -> Vec3 {
        (self.camera.eye - p).normalize_or_zero()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_projects_to_the_image_centre_and_depth_is_the_distance() {
        let cam = Camera::orbit(Vec3::new(1.0, 2.0, 3.0), 5.0, 40.0, 20.0, 45.0).unwrap();
        let view = View::new(cam, 200, 100).unwrap();
        let (x, y, w) = view.project(cam.target);
        assert!(
            (x - 100.0).abs() < 1e-4 && (y - 50.0).abs() < 1e-4,
            "{x} {y}"
        );
        assert!((w - 5.0).abs() < 1e-5);
        // A point above the target projects above the centre (smaller y).
        let (_, y_up, _) = view.project(cam.target + Vec3::Y * 0.1);
        assert!(y_up < 50.0);
        // And one to the camera's right projects to the right.
        let right = (cam.target - cam.eye).cross(Vec3::Y).normalize();
        assert!(view.project(cam.target + right * 0.1).0 > 100.0);
    }

    #[test]
    fn the_fitted_camera_keeps_the_bounding_sphere_in_the_field() {
        let (min, max) = (Vec3::new(-1.0, -2.0, 0.0), Vec3::new(3.0, 1.0, 2.0));
        let cam = Camera::fit_box(min, max, 30.0, 10.0, 1.0).unwrap();
        let view = View::new(cam, 256, 256).unwrap();
        let centre = (min + max) * 0.5;
        let radius = (max - min).length() * 0.5;
        let d = (cam.eye - centre).length();
        // sin(fov/2) = R/d exactly: the sphere is tangent to the cone of the field.
        assert!(((radius / d) - (DEFAULT_FOV_DEGREES.to_radians() / 2.0).sin()).abs() < 1e-5);
        // Every corner of the box projects inside the image.
        for i in 0..8 {
            let c = Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            );
            let (x, y, w) = view.project(c);
            assert!(w > 0.0 && (0.0..=256.0).contains(&x) && (0.0..=256.0).contains(&y));
        }
        // Unprojecting a projected point gives it back.
        let p = Vec3::new(0.3, -0.2, 0.5);
        let (x, y, w) = view.project(p);
        assert!((view.unproject(x, y, w) - p).length() < 1e-5);
        let (x0, y0, x1, y1) = view.sphere_box(p, 0.1).unwrap();
        assert!(x0 < x && x < x1 && y0 < y && y < y1);
        // A sphere's projected radius is its radius times f over depth.
        assert!((view.pixel_radius(1.0, 2.0) - view.focal / 2.0).abs() < 1e-4);
    }

    #[test]
    fn frustum_test_keeps_inside_and_rejects_outside_spheres() {
        let cam = Camera::look_at(Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y, 60.0).unwrap();
        let view = View::new(cam, 100, 100).unwrap();
        assert!(!view.sphere_outside(view.to_camera(Vec3::ZERO), 0.1));
        assert!(view.sphere_outside(view.to_camera(Vec3::new(0.0, 0.0, 11.0)), 0.5));
        assert!(view.sphere_outside(view.to_camera(Vec3::new(100.0, 0.0, 0.0)), 1.0));
        // Straddling the side plane: kept.
        let edge = 10.0 * (30f32).to_radians().tan();
        assert!(!view.sphere_outside(view.to_camera(Vec3::new(edge + 0.2, 0.0, 0.0)), 0.5));
    }

    #[test]
    fn degenerate_cameras_are_errors() {
        assert!(Camera::look_at(Vec3::ONE, Vec3::ONE, Vec3::Y, 30.0).is_err());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::Y, Vec3::Y, 30.0).is_err());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::X, Vec3::Y, 0.0).is_err());
        assert!(Camera::orbit(Vec3::ZERO, 1.0, 0.0, 90.0, 30.0).is_err());
        assert!(Camera::orbit(Vec3::ZERO, f32::NAN, 0.0, 0.0, 30.0).is_err());
        let cam = Camera::orbit(Vec3::ZERO, 1.0, 0.0, 0.0, 30.0).unwrap();
        assert!(View::new(cam, 0, 10).is_err());
    }
}
