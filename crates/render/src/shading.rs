//! Lights and Blinn–Phong shading, with an optional procedural environment map (thesis
//! Figure 2.12) that makes the continuity of the normals visible.

use glam::Vec3;

use crate::camera::View;

/// Where the light comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// A light at the eye: the direction to the light is the direction to the eye.
    Headlight,
    /// A light at infinity; the vector points from the surface towards the light, in
    /// world coordinates (need not be unit length).
    Directional(Vec3),
}

/// Blinn–Phong reflectance: colour = albedo·(ambient + diffuse·max(n·l, 0)) +
/// specular·max(n·h, 0)^shininess, with h the half vector of l and the eye direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// The ambient term.
    pub ambient: f32,
    /// The diffuse term.
    pub diffuse: f32,
    /// The specular term (white highlights).
    pub specular: f32,
    /// The specular exponent.
    pub shininess: f32,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            ambient: 0.12,
            diffuse: 0.8,
            specular: 0.35,
            shininess: 40.0,
        }
    }
}

/// Lighting of a frame: a light, a material, an optional environment map, the colour of
/// surfaces without a colour of their own and the background.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighting {
    /// The light.
    pub light: Light,
    /// The reflectance.
    pub material: Material,
    /// Reflect a procedural environment (Figure 2.12) instead of the specular highlight.
    pub environment: bool,
    /// The albedo of surfaces without per-point colour, linear RGB in [0, 1].
    pub base_color: [f32; 3],
    /// The background, linear RGB in [0, 1].
    pub background: [f32; 3],
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            light: Light::Headlight,
            material: Material::default(),
            environment: false,
            base_color: [0.75, 0.72, 0.68],
            background: [1.0, 1.0, 1.0],
        }
    }
}

/// The light and eye of one frame, with what the shading of each vertex needs ready.
#[derive(Clone, Copy, Debug)]
pub struct Shader {
    lighting: Lighting,
    eye: Vec3,
    /// The unit direction to a directional light.
    light_dir: Option<Vec3>,
    view: View,
}

impl Shader {
    /// The shader of `lighting` seen through `view`.
    pub fn new(lighting: &Lighting, view: &View) -> Self {
        let light_dir = match lighting.light {
            Light::Headlight => None,
            Light::Directional(d) => Some(d.try_normalize().unwrap_or(Vec3::Y)),
        };
        Shader {
            lighting: *lighting,
            eye: view.camera.eye,
            light_dir,
            view: *view,
        }
    }

    /// The lighting.
    pub fn lighting(&self) -> &Lighting {
        &self.lighting
    }

    /// The linear RGB colour of a surface point at `p` with normal `n` and `albedo`. The
    /// lighting is two-sided: a normal facing away from the eye is turned towards it, so a
    /// surface whose orientation is unknown still shades correctly.
    #[inline]
    pub fn shade(&self, p: Vec3, n: Vec3, albedo: [f32; 3]) -> [f32; 3] {
        let v = (self.eye - p).normalize_or_zero();
        let mut n = n.normalize_or_zero();
        if n.dot(v) < 0.0 {
            n = -n;
        }
        let l = self.light_dir.unwrap_or(v);
        let m = &self.lighting.material;
        let ndl = n.dot(l).max(0.0);
        let lit = m.ambient + m.diffuse * ndl;
        if self.lighting.environment {
            let env = environment(self.view.direction_to_camera(2.0 * n.dot(v) * n - v));
            return [
                albedo[0] * lit * 0.45 + 0.6 * env[0],
                albedo[1] * lit * 0.45 + 0.6 * env[1],
                albedo[2] * lit * 0.45 + 0.6 * env[2],
            ];
        }
        let spec = if ndl > 0.0 {
            m.specular
                * n.dot((l + v).normalize_or_zero())
                    .max(0.0)
                    .powf(m.shininess)
        } else {
            0.0
        };
        [
            albedo[0] * lit + spec,
            albedo[1] * lit + spec,
            albedo[2] * lit + spec,
        ]
    }
}

/// The procedural environment seen along the reflected direction `r` (camera
/// coordinates, unit length): a sky fading to a dark floor at the horizon, crossed by
/// horizontal bands at every 15° of elevation and vertical ones every 20° of azimuth, so
/// that the reflection's curves follow the normal field, and kinks in it show.
pub fn environment(r: Vec3) -> [f32; 3] {
    let elevation = r.y.clamp(-1.0, 1.0).asin();
    let azimuth = r.x.atan2(r.z);
    let sky = [0.35 + 0.4 * r.y.max(0.0), 0.5 + 0.35 * r.y.max(0.0), 0.85];
    let floor = [0.3, 0.22, 0.15];
    let base = if r.y >= 0.0 { sky } else { floor };
    let band = |angle: f32, period: f32| {
        let t = (angle / period.to_radians()).rem_euclid(1.0);
        if t < 0.12 { 0.25 } else { 1.0 }
    };
    let k = band(elevation, 15.0) * band(azimuth, 20.0);
    [base[0] * k, base[1] * k, base[2] * k]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Camera;

    fn shader(lighting: Lighting) -> Shader {
        let cam = Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 30.0).unwrap();
        Shader::new(&lighting, &View::new(cam, 64, 64).unwrap())
    }

    #[test]
    fn a_headlit_surface_facing_the_eye_is_brightest_and_two_sided() {
        let s = shader(Lighting::default());
        let m = Material::default();
        let facing = s.shade(Vec3::ZERO, Vec3::Z, [1.0; 3]);
        assert!((facing[0] - (m.ambient + m.diffuse + m.specular)).abs() < 1e-5);
        let back = s.shade(Vec3::ZERO, -Vec3::Z, [1.0; 3]);
        assert_eq!(facing, back);
        let tilted = s.shade(Vec3::ZERO, Vec3::new(1.0, 0.0, 1.0), [1.0; 3]);
        assert!(tilted[0] < facing[0]);
    }

    #[test]
    fn a_directional_light_from_behind_leaves_only_ambient() {
        let lighting = Lighting {
            light: Light::Directional(-Vec3::Z),
            ..Lighting::default()
        };
        let c = shader(lighting).shade(Vec3::ZERO, Vec3::Z, [0.5; 3]);
        // The normal is turned to face the eye, so the light is behind it.
        assert!((c[1] - 0.5 * Material::default().ambient).abs() < 1e-6);
    }

    #[test]
    fn the_environment_has_bands_and_a_horizon() {
        let up = environment(Vec3::new(0.0, 0.9, 0.43).normalize());
        let down = environment(Vec3::new(0.0, -0.9, 0.43).normalize());
        assert!(up[2] > down[2]);
        let on_band = environment(Vec3::new(0.0, 0.0, 1.0));
        let off_band = environment(Vec3::new(0.0, 0.2, 1.0).normalize());
        assert!(on_band[2] < off_band[2]);
    }
}
