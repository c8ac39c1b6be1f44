//! Volume preservation (section 4.2.3).
//!
//! The bilateral filter, like any local averaging, shrinks a closed surface. The thesis
//! follows Desbrun et al. 1999 (*Implicit fairing of irregular meshes*, section 5.3): after
//! each iteration, scale the whole mesh uniformly so that its enclosed volume is the
//! original one. [`restore_volume`] does exactly that:
//!
//! 1. measure the enclosed volume `V` and the centroid `c` of the enclosed solid (by the
//!    divergence theorem, summed in `f64` in face order: [`crate::surface::volume_and_centroid`]);
//! 2. scale every vertex about `c` by `β = (V₀ / V)^(1/3)`: `p ← c + β (p − c)`.
//!
//! A uniform scaling multiplies the volume by β³, so afterwards the volume is `V₀` up to
//! rounding. It leaves every face normal unchanged (so the normal error is unaffected) and
//! keeps the solid's centroid in place, so the surface does not drift. The correction is
//! global, while the shrinkage is local (mostly where curvature is high): Figure 4.2 of
//! the thesis shows that the shape stays close all the same.

use pss_core::{Point3, Real};
use rayon::prelude::*;

use crate::error::DenoiseError;
use crate::surface::volume_and_centroid;

/// Scales `positions` about the centroid of the solid they enclose so that its volume is
/// `target` (see the [module documentation](self)). `triangles` must describe a closed,
/// consistently oriented surface. Fails with [`DenoiseError::DegenerateVolume`] when the
/// current volume is zero, has the opposite sign to `target`, or is not finite.
pub fn restore_volume<S: Real>(
    positions: &mut [Point3<S>],
    triangles: &[[u32; 3]],
    target: f64,
) -> Result<(), DenoiseError> {
    let (volume, centroid) = volume_and_centroid(positions, triangles);
    let ratio = target / volume;
    let (Some(c), true) = (centroid, ratio.is_finite() && ratio > 0.0) else {
        return Err(DenoiseError::DegenerateVolume {
            volume,
            action: "restore",
        });
    };
    let beta = ratio.cbrt();
    positions.par_iter_mut().with_min_len(1024).for_each(|p| {
        let q = p.coords.map(|x| x.as_f64());
        *p = Point3::from((c.coords + (q - c.coords) * beta).map(S::of_f64));
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::volume_and_centroid;

    /// The regular octahedron with outward faces.
    fn octahedron<S: Real>() -> (Vec<Point3<S>>, Vec<[u32; 3]>) {
        let p = [
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ]
        .map(|[x, y, z]| Point3::new(S::of_f64(x + 2.0), S::of_f64(y), S::of_f64(z)))
        .to_vec();
        let t = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        (p, t)
    }

    fn restores<S: Real>(tolerance: f64) {
        let (mut p, t) = octahedron::<S>();
        let (v0, c0) = volume_and_centroid(&p, &t);
        assert!((v0 - 4.0 / 3.0).abs() < 1e-6, "octahedron volume {v0}");
        // Shrink it towards a point off-centre, then restore.
        for q in p.iter_mut() {
            *q = Point3::from(q.coords * S::of_f64(0.9));
        }
        restore_volume(&mut p, &t, v0).unwrap();
        let (v1, c1) = volume_and_centroid(&p, &t);
        // Relative volume error within a few ulps of S at these magnitudes.
        assert!(((v1 - v0) / v0).abs() < tolerance, "{v0} -> {v1}");
        assert!((c1.unwrap() - c0.unwrap() * 0.9).norm() < tolerance * 10.0);
    }

    #[test]
    fn restores_the_volume_in_both_precisions() {
        restores::<f32>(1e-6);
        restores::<f64>(1e-13);
    }

    #[test]
    fn flat_surface_cannot_be_restored() {
        let (mut p, t) = octahedron::<f64>();
        for q in p.iter_mut() {
            q.z = 0.0;
        }
        assert!(restore_volume(&mut p, &t, 1.0).is_err());
    }
}
