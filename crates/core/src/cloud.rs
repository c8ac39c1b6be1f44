//! Point clouds: positions and their optional per-point attributes.

use rayon::prelude::*;

use crate::spatial::{KdTreeIndex, Neighbour, SpatialIndex};
use crate::{BoundingBox, CoreError, Point3, Real, Vector3};

/// An RGB colour, 8 bits a channel.
pub type Rgb = [u8; 3];

/// A named per-point scalar attribute (curvature, say), one value per point.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarAttribute<S: Real> {
    /// The attribute's name, as it appears in files (`curvature`, `intensity`).
    pub name: String,
    /// One value per point.
    pub values: Vec<S>,
}

/// A set of points with optional normals, colours, confidence and named scalars.
///
/// Every attribute present has exactly one value per point; the setters check this, so the
/// invariant holds for every cloud a user can build. Positions are always finite.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PointCloud<S: Real> {
    positions: Vec<Point3<S>>,
    normals: Option<Vec<Vector3<S>>>,
    colors: Option<Vec<Rgb>>,
    confidence: Option<Vec<S>>,
    scalars: Vec<ScalarAttribute<S>>,
}

/// Neighbours used by [`PointCloud::mean_spacing`], as in CGAL's `compute_average_spacing`.
pub const DEFAULT_SPACING_NEIGHBOURS: usize = 6;

impl<S: Real> PointCloud<S> {
    /// A cloud of the given positions, with no attributes.
    ///
    /// Fails with [`CoreError::NonFinite`] naming the first point with a NaN or infinite
    /// coordinate.
    pub fn new(positions: Vec<Point3<S>>) -> Result<Self, CoreError> {
        if let Some(index) = positions
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite_value()))
        {
            return Err(CoreError::NonFinite {
                what: "position".into(),
                index,
            });
        }
        Ok(PointCloud {
            positions,
            ..Default::default()
        })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The positions.
    pub fn positions(&self) -> &[Point3<S>] {
        &self.positions
    }

    /// Replaces the positions, keeping every attribute (smoothing moves points, say).
    pub fn set_positions(&mut self, positions: Vec<Point3<S>>) -> Result<(), CoreError> {
        check_len("position", self.len(), positions.len())?;
        let attrs = std::mem::take(self);
        let mut moved = Self::new(positions)?;
        moved.normals = attrs.normals;
        moved.colors = attrs.colors;
        moved.confidence = attrs.confidence;
        moved.scalars = attrs.scalars;
        *self = moved;
        Ok(())
    }

    /// The normals, if the cloud has them.
    pub fn normals(&self) -> Option<&[Vector3<S>]> {
        self.normals.as_deref()
    }

    /// Sets (or with `None`, removes) the normals: one finite vector per point.
    pub fn set_normals(&mut self, normals: Option<Vec<Vector3<S>>>) -> Result<(), CoreError> {
        if let Some(n) = &normals {
            check_len("normal", self.len(), n.len())?;
            if let Some(index) = n
                .iter()
                .position(|v| !v.iter().all(|c| c.is_finite_value()))
            {
                return Err(CoreError::NonFinite {
                    what: "normal".into(),
                    index,
                });
            }
        }
        self.normals = normals;
        Ok(())
    }

    /// The colours, if the cloud has them.
    pub fn colors(&self) -> Option<&[Rgb]> {
        self.colors.as_deref()
    }

    /// Sets (or removes) the colours: one per point.
    pub fn set_colors(&mut self, colors: Option<Vec<Rgb>>) -> Result<(), CoreError> {
        if let Some(c) = &colors {
            check_len("color", self.len(), c.len())?;
        }
        self.colors = colors;
        Ok(())
    }

    /// Per-point confidence (the scanner's, or the ε of the interpolating weight, Eq. 2.9).
    pub fn confidence(&self) -> Option<&[S]> {
        self.confidence.as_deref()
    }

    /// Sets (or removes) the confidence: one finite value per point.
    pub fn set_confidence(&mut self, confidence: Option<Vec<S>>) -> Result<(), CoreError> {
        if let Some(c) = &confidence {
            check_values("confidence", self.len(), c)?;
        }
        self.confidence = confidence;
        Ok(())
    }

    /// The named scalar attributes, in the order they were added.
    pub fn scalars(&self) -> &[ScalarAttribute<S>] {
        &self.scalars
    }

    /// The values of the scalar named `name`.
    pub fn scalar(&self, name: &str) -> Option<&[S]> {
        self.scalars
            .iter()
            .find(|a| a.name == name)
            .map(|a| a.values.as_slice())
    }

    /// Adds a scalar attribute, replacing one of the same name. Values must be finite.
    pub fn set_scalar(&mut self, name: &str, values: Vec<S>) -> Result<(), CoreError> {
        check_values(name, self.len(), &values)?;
        match self.scalars.iter_mut().find(|a| a.name == name) {
            Some(a) => a.values = values,
            None => self.scalars.push(ScalarAttribute {
                name: name.to_string(),
                values,
            }),
        }
        Ok(())
    }

    /// Removes the scalar named `name`, returning its values.
    pub fn remove_scalar(&mut self, name: &str) -> Option<Vec<S>> {
        let i = self.scalars.iter().position(|a| a.name == name)?;
        Some(self.scalars.remove(i).values)
    }

    /// The names of the attributes present, for reports: `normal`, `color`, `confidence`,
    /// then the scalars.
    pub fn attribute_names(&self) -> Vec<String> {
        let mut names = Vec::new();
        if self.normals.is_some() {
            names.push("normal".to_string());
        }
        if self.colors.is_some() {
            names.push("color".to_string());
        }
        if self.confidence.is_some() {
            names.push("confidence".to_string());
        }
        names.extend(self.scalars.iter().map(|a| a.name.clone()));
        names
    }

    /// A new cloud of the points at `indices`, in that order, with all their attributes.
    /// Fails when an index is out of range.
    pub fn select(&self, indices: &[usize]) -> Result<Self, CoreError> {
        if let Some(&bad) = indices.iter().find(|&&i| i >= self.len()) {
            return Err(CoreError::InvalidParameter {
                name: "index",
                value: bad.to_string(),
                reason: "past the last point",
            });
        }
        fn pick<T: Copy>(v: &[T], idx: &[usize]) -> Vec<T> {
            idx.iter().map(|&i| v[i]).collect()
        }
        Ok(PointCloud {
            positions: pick(&self.positions, indices),
            normals: self.normals.as_deref().map(|v| pick(v, indices)),
            colors: self.colors.as_deref().map(|v| pick(v, indices)),
            confidence: self.confidence.as_deref().map(|v| pick(v, indices)),
            scalars: self
                .scalars
                .iter()
                .map(|a| ScalarAttribute {
                    name: a.name.clone(),
                    values: pick(&a.values, indices),
                })
                .collect(),
        })
    }

    /// Appends the points of `other`. Attributes present in only one of the two are dropped,
    /// since they would not cover every point.
    pub fn append(&mut self, other: &PointCloud<S>) {
        fn join<T: Clone>(a: &mut Option<Vec<T>>, b: &Option<Vec<T>>) {
            match (a.as_mut(), b) {
                (Some(a), Some(b)) => a.extend_from_slice(b),
                _ => *a = None,
            }
        }
        if self.is_empty() {
            *self = other.clone();
            return;
        }
        join(&mut self.normals, &other.normals);
        join(&mut self.colors, &other.colors);
        join(&mut self.confidence, &other.confidence);
        self.scalars.retain_mut(|a| match other.scalar(&a.name) {
            Some(b) => {
                a.values.extend_from_slice(b);
                true
            }
            None => false,
        });
        self.positions.extend_from_slice(&other.positions);
    }

    /// The same cloud in another precision: every value converted through `f64` (exact from
    /// `f32` to `f64`; rounded to nearest the other way).
    pub fn cast<T: Real>(&self) -> PointCloud<T> {
        fn real<S: Real, T: Real>(v: S) -> T {
            T::of_f64(v.as_f64())
        }
        let point = |p: &Point3<S>| Point3::new(real(p.x), real(p.y), real(p.z));
        let vector = |v: &Vector3<S>| Vector3::new(real(v.x), real(v.y), real(v.z));
        PointCloud {
            positions: self.positions.iter().map(point).collect(),
            normals: self
                .normals
                .as_ref()
                .map(|n| n.iter().map(vector).collect()),
            colors: self.colors.clone(),
            confidence: self
                .confidence
                .as_ref()
                .map(|c| c.iter().map(|&v| real(v)).collect()),
            scalars: self
                .scalars
                .iter()
                .map(|a| ScalarAttribute {
                    name: a.name.clone(),
                    values: a.values.iter().map(|&v| real(v)).collect(),
                })
                .collect(),
        }
    }

    /// True when every position, normal and attribute value is exactly an `f32`, or is
    /// the decimal number an `f32` prints as (text files of single-precision data), so that
    /// writing the cloud in single precision loses nothing that the source held.
    pub fn fits_f32(&self) -> bool {
        fn fits(v: f64) -> bool {
            let single = v as f32;
            single as f64 == v || format!("{single}").parse::<f64>() == Ok(v)
        }
        let coords = self.positions.iter().flat_map(|p| p.iter().copied());
        let normals = self
            .normals
            .iter()
            .flatten()
            .flat_map(|n| n.iter().copied());
        let confidence = self.confidence.iter().flatten().copied();
        let scalars = self.scalars.iter().flat_map(|a| a.values.iter().copied());
        coords
            .chain(normals)
            .chain(confidence)
            .chain(scalars)
            .all(|v| fits(v.as_f64()))
    }

    /// Applies a rigid motion (or any isometry) to positions and normals.
    pub fn transform(&mut self, iso: &nalgebra::Isometry3<S>) {
        for p in &mut self.positions {
            *p = iso * *p;
        }
        if let Some(n) = &mut self.normals {
            for v in n {
                *v = iso * *v;
            }
        }
    }

    /// The bounding box, or `None` for an empty cloud.
    pub fn bounding_box(&self) -> Option<BoundingBox<S>> {
        BoundingBox::of_points(&self.positions)
    }

    /// The mean point spacing: over all points, the mean distance to the
    /// [`DEFAULT_SPACING_NEIGHBOURS`] nearest other points (CGAL's `compute_average_spacing`).
    /// `None` when the cloud has fewer than two points.
    pub fn mean_spacing(&self) -> Option<S> {
        self.mean_spacing_k(DEFAULT_SPACING_NEIGHBOURS)
    }

    /// [`Self::mean_spacing`] with `k` neighbours (`k >= 1`; `k = 1` is the mean
    /// nearest-neighbour distance). It builds a kd-tree; use [`mean_spacing_with`] to reuse
    /// an index.
    pub fn mean_spacing_k(&self, k: usize) -> Option<S> {
        if self.len() < 2 {
            return None;
        }
        let index = KdTreeIndex::new(&self.positions);
        mean_spacing_with(&self.positions, &index, k)
    }
}

/// The mean distance from each point to its `k` nearest other points, averaged over the
/// points, through any index built over `points`. `None` when `k == 0` or there are fewer
/// than two points. Deterministic: the sum is exact ([`crate::ExactSum`]), rounded once.
pub fn mean_spacing_with<S: Real, I: SpatialIndex<S> + ?Sized>(
    points: &[Point3<S>],
    index: &I,
    k: usize,
) -> Option<S> {
    if k == 0 || points.len() < 2 {
        return None;
    }
    // Each point's mean distance in parallel, summed exactly (ExactSum) and rounded once:
    // the same bits at any thread count, in any order and over any split of the points
    // into tiles. A complete index answers as any index over the points would, so a grid
    // of its own, asked cell by cell, serves instead (a point it leaves out, not finite,
    // has no neighbours and adds 0 either way); another index is asked in locality order,
    // which keeps its memory warm between consecutive queries.
    let mean_of = |i: usize, found: &[Neighbour<S>]| {
        let (mut sum, mut n) = (0.0f64, 0usize);
        for nb in found.iter().filter(|nb| nb.index != i).take(k) {
            sum += nb.dist2.as_f64().sqrt();
            n += 1;
        }
        if n > 0 { sum / n as f64 } else { 0.0 }
    };
    let grid = index
        .is_complete()
        .then(|| crate::spatial::UniformGrid::for_knn(points, k + 1).ok())
        .flatten();
    let means: Vec<f64> = match grid {
        Some(grid) => grid.knn_of_own_points(k + 1, 1, |i, found, out: &mut [f64]| {
            out[0] = mean_of(i, found);
        }),
        None => crate::spatial::locality_order(points)
            .par_iter()
            .map_init(
                || Vec::with_capacity(k + 1),
                |buf: &mut Vec<Neighbour<S>>, &i| {
                    index.knn(&points[i], k + 1, buf);
                    mean_of(i, buf)
                },
            )
            .collect(),
    };
    let mut total = crate::ExactSum::new();
    for m in means {
        total.add(m);
    }
    Some(S::of_f64(total.value() / points.len() as f64))
}

fn check_len(attribute: &str, expected: usize, found: usize) -> Result<(), CoreError> {
    if expected == found {
        Ok(())
    } else {
        Err(CoreError::LengthMismatch {
            attribute: attribute.to_string(),
            expected,
            found,
        })
    }
}

fn check_values<S: Real>(name: &str, expected: usize, values: &[S]) -> Result<(), CoreError> {
    check_len(name, expected, values.len())?;
    match values.iter().position(|v| !v.is_finite_value()) {
        Some(index) => Err(CoreError::NonFinite {
            what: name.to_string(),
            index,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_cloud<S: Real>(n: usize, step: f64) -> PointCloud<S> {
        let mut pts = Vec::new();
        for i in 0..n {
            for j in 0..n {
                pts.push(Point3::new(
                    S::of_f64(i as f64 * step),
                    S::of_f64(j as f64 * step),
                    S::of_f64(0.0),
                ));
            }
        }
        PointCloud::new(pts).unwrap()
    }

    #[test]
    fn rejects_non_finite_positions_with_their_index() {
        let e = PointCloud::<f64>::new(vec![Point3::origin(), Point3::new(0.0, f64::NAN, 0.0)])
            .unwrap_err();
        assert_eq!(
            e,
            CoreError::NonFinite {
                what: "position".into(),
                index: 1
            }
        );
    }

    #[test]
    fn attributes_must_cover_every_point() {
        let mut c = grid_cloud::<f32>(3, 1.0);
        assert!(matches!(
            c.set_normals(Some(vec![Vector3::z(); 2])),
            Err(CoreError::LengthMismatch {
                found: 2,
                expected: 9,
                ..
            })
        ));
        c.set_normals(Some(vec![Vector3::z(); 9])).unwrap();
        c.set_scalar("curvature", vec![0.5; 9]).unwrap();
        assert!(c.set_scalar("bad", vec![f32::NAN; 9]).is_err());
        assert_eq!(c.attribute_names(), vec!["normal", "curvature"]);
        let s = c.select(&[8, 0]).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s.positions()[0], Point3::new(2.0, 2.0, 0.0));
        assert_eq!(s.scalar("curvature"), Some(&[0.5, 0.5][..]));
        assert!(c.select(&[9]).is_err());
    }

    #[test]
    fn append_keeps_only_shared_attributes() {
        let mut a = grid_cloud::<f64>(2, 1.0);
        a.set_confidence(Some(vec![1.0; 4])).unwrap();
        a.set_scalar("k", vec![2.0; 4]).unwrap();
        let mut b = grid_cloud::<f64>(2, 1.0);
        b.set_scalar("k", vec![3.0; 4]).unwrap();
        a.append(&b);
        assert_eq!(a.len(), 8);
        assert!(a.confidence().is_none());
        assert_eq!(a.scalar("k").unwrap()[7], 3.0);
    }

    #[test]
    fn cast_and_single_precision_check() {
        let mut c = grid_cloud::<f64>(2, 0.1);
        c.set_scalar("k", vec![0.25; 4]).unwrap();
        // 0.1 is not an f32, but it is the decimal an f32 prints as: a text file of floats.
        assert!(c.fits_f32());
        let single: PointCloud<f32> = c.cast();
        assert_eq!(single.positions()[3], Point3::new(0.1f32, 0.1, 0.0));
        assert_eq!(single.scalar("k"), Some(&[0.25f32; 4][..]));
        // A value with more digits than an f32 holds does not fit.
        let mut d = c.clone();
        d.set_scalar("k", vec![0.123456789012; 4]).unwrap();
        assert!(!d.fits_f32());
        // f32 -> f64 -> f32 is exact.
        let back: PointCloud<f32> = single.cast::<f64>().cast();
        assert_eq!(back, single);
        assert!(single.cast::<f64>().fits_f32());
    }

    #[test]
    fn spacing_of_a_regular_grid() {
        // On a unit grid, the nearest neighbour of every point is at distance 1.
        let c = grid_cloud::<f64>(10, 1.0);
        assert!((c.mean_spacing_k(1).unwrap() - 1.0).abs() < 1e-12);
        // Six neighbours of an interior point: four at 1 and two at sqrt(2); the border
        // points pull the mean up a little, so it lies between 1 and (4 + 2 sqrt 2) / 6 + 0.2.
        let s = c.mean_spacing().unwrap();
        assert!(s > 1.0 && s < 1.35, "spacing {s}");
        let c32 = grid_cloud::<f32>(10, 0.5);
        assert!((c32.mean_spacing_k(1).unwrap() - 0.5).abs() < 1e-6);
        assert!(grid_cloud::<f64>(1, 1.0).mean_spacing().is_none());
    }
}
