//! The local reference frame on the plane H (section 2.2.1): origin q, normal n and two
//! tangent axes derived from n by one fixed rule.

use pss_core::{Point3, Real, Vector3};

/// Tangent axes (u, v) of a unit normal `n`, by the one rule used everywhere in pss: the
/// branchless orthonormal basis of Duff et al., "Building an Orthonormal Basis, Revisited"
/// (JCGT 6(1), 2017), which refines Frisvad's (2012).
///
/// With s = sign(n_z) (+1 for n_z = ±0), a = −1/(s + n_z), b = n_x n_y a:
/// u = (1 + s n_x² a, s b, −s n_x), v = (b, s + n_y² a, −n_y).
///
/// (u, v, n) is right-handed and orthonormal to rounding for every unit n, with no loss of
/// precision anywhere. The rule is a pure function of n, so PPSS reproduces frames exactly
/// from a normal; it is smooth on each open hemisphere n_z > 0 and n_z < 0, and jumps (by a
/// reflection of the tangent axes) across n_z = 0, where s changes. Frisvad's original is
/// continuous except at the pole n = −z but loses precision near it; Duff et al. trade that
/// pole for the equator. Nothing in the MLS projection depends on this choice: a complete
/// total-degree polynomial basis (Eq. 2.3) spans the same space in any rotated tangent frame.
#[inline]
pub fn tangents<T: Real>(n: &Vector3<T>) -> (Vector3<T>, Vector3<T>) {
    let one = T::one();
    let s = if n.z >= T::zero() { one } else { -one };
    let a = -one / (s + n.z);
    let b = n.x * n.y * a;
    let u = Vector3::new(one + s * n.x * n.x * a, s * b, -s * n.x);
    let v = Vector3::new(b, s + n.y * n.y * a, -n.y);
    (u, v)
}

/// An orthonormal frame: origin q on the reference plane H, unit normal n, and tangent axes
/// u, v from n by [`tangents`]. Local coordinates (x, y, height) of a point p are
/// (⟨u, p − q⟩, ⟨v, p − q⟩, ⟨n, p − q⟩), as in Eq. 2.3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame<S: Real> {
    /// The origin q.
    pub origin: Point3<S>,
    /// The unit normal n of the plane.
    pub normal: Vector3<S>,
    /// The first tangent axis u.
    pub u: Vector3<S>,
    /// The second tangent axis v = n × u.
    pub v: Vector3<S>,
}

impl<S: Real> Frame<S> {
    /// The frame at `origin` with unit normal `normal` and tangents by [`tangents`].
    pub fn new(origin: Point3<S>, normal: Vector3<S>) -> Self {
        let (u, v) = tangents(&normal);
        Frame {
            origin,
            normal,
            u,
            v,
        }
    }

    /// Local coordinates (x, y, height) of `p`.
    pub fn to_local(&self, p: &Point3<S>) -> Vector3<S> {
        let d = p - self.origin;
        Vector3::new(self.u.dot(&d), self.v.dot(&d), self.normal.dot(&d))
    }

    /// The point with local coordinates (x, y, height).
    pub fn to_world(&self, x: S, y: S, height: S) -> Point3<S> {
        self.origin + self.u * x + self.v * y + self.normal * height
    }

    /// The same frame in another precision (axes converted, not recomputed).
    pub fn cast<T: Real>(&self) -> Frame<T> {
        let v = |w: &Vector3<S>| {
            Vector3::new(
                T::of_f64(w.x.as_f64()),
                T::of_f64(w.y.as_f64()),
                T::of_f64(w.z.as_f64()),
            )
        };
        Frame {
            origin: Point3::from(v(&self.origin.coords)),
            normal: v(&self.normal),
            u: v(&self.u),
            v: v(&self.v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangents_are_orthonormal_and_right_handed() {
        let normals = [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, -1.0, 0.0),
            Vector3::new(0.3, -0.4, 1e-9),
            Vector3::new(0.3, 0.4, -1e-9),
            Vector3::new(1e-8, 2e-8, -1.0),
            Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(-2.0, 1.0, -0.5),
        ];
        for n in normals {
            let n: Vector3<f64> = n.normalize();
            let (u, v) = tangents(&n);
            // Duff et al. show errors of a few ulps for unit input; 1e-14 is a wide margin.
            assert!((u.norm() - 1.0).abs() < 1e-14, "{n:?}");
            assert!((v.norm() - 1.0).abs() < 1e-14, "{n:?}");
            assert!(u.dot(&v).abs() < 1e-14 && u.dot(&n).abs() < 1e-14 && v.dot(&n).abs() < 1e-14);
            assert!((u.cross(&v) - n).norm() < 1e-14, "{n:?}");
        }
    }

    #[test]
    fn local_coordinates_round_trip() {
        let f = Frame::new(
            Point3::new(1.0, 2.0, 3.0),
            Vector3::new(1.0f64, -1.0, 0.5).normalize(),
        );
        let p = Point3::new(-0.5, 4.0, 2.0);
        let l = f.to_local(&p);
        assert!((f.to_world(l.x, l.y, l.z) - p).norm() < 1e-14);
        let g: Frame<f32> = f.cast();
        assert!((g.normal.cast::<f64>() - f.normal).norm() < 1e-7);
    }
}
