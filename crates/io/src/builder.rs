//! Collects vertices as readers decode them, drops non-finite ones, and builds the model.

use pss_core::{Point3, PointCloud, Polygons, Real, Rgb, Vector3};

use crate::error::{IoError, Location};
use crate::model::Model;

/// The most points a chunked read reserves room for before it has read them: a chunk of
/// more grows as it fills, so that a chunk asked for with a count a lying header allows
/// takes no more than its points.
pub(crate) const MAX_RESERVED: usize = 1 << 20;

/// Which attributes the vertices of a file carry.
#[derive(Clone, Debug, Default)]
pub(crate) struct Layout {
    pub normals: bool,
    pub colors: bool,
    pub confidence: bool,
    /// Names of the scalar attributes, in file order, all different.
    pub scalars: Vec<String>,
}

/// One vertex as a reader decodes it; the fields that the layout lacks are ignored.
#[derive(Clone, Debug)]
pub(crate) struct Vertex {
    pub position: [f64; 3],
    pub normal: [f64; 3],
    pub color: Rgb,
    pub confidence: f64,
    pub scalars: Vec<f64>,
}

/// Accumulates the vertices of one file.
pub(crate) struct CloudBuilder<S: Real> {
    layout: Layout,
    positions: Vec<Point3<S>>,
    normals: Vec<Vector3<S>>,
    colors: Vec<Rgb>,
    confidence: Vec<S>,
    scalars: Vec<Vec<S>>,
    /// Vertices seen, kept or not: the file's numbering.
    seen: usize,
    dropped: usize,
    first_dropped: Option<(usize, Location)>,
}

impl<S: Real> CloudBuilder<S> {
    /// A builder for vertices of `layout`, with room for `capacity` of them (bound it by
    /// the data actually present, never by a header's claim alone).
    pub(crate) fn new(layout: Layout, capacity: usize) -> Self {
        let with = |on: bool| if on { capacity } else { 0 };
        CloudBuilder {
            positions: Vec::with_capacity(capacity),
            normals: Vec::with_capacity(with(layout.normals)),
            colors: Vec::with_capacity(with(layout.colors)),
            confidence: Vec::with_capacity(with(layout.confidence)),
            scalars: layout
                .scalars
                .iter()
                .map(|_| Vec::with_capacity(capacity))
                .collect(),
            layout,
            seen: 0,
            dropped: 0,
            first_dropped: None,
        }
    }

    /// A blank vertex to decode into.
    pub(crate) fn blank(&self) -> Vertex {
        Vertex {
            position: [0.0; 3],
            normal: [0.0; 3],
            color: [0; 3],
            confidence: 0.0,
            scalars: vec![0.0; self.layout.scalars.len()],
        }
    }

    /// Adds a vertex, or drops it when a value is NaN or infinite in `S` (a finite `f64`
    /// can overflow `f32`). `at` is where it was read, for the error that [`Self::finish`]
    /// gives if the file also has faces.
    #[inline]
    pub(crate) fn push(&mut self, v: &Vertex, at: Location) {
        let index = self.seen;
        self.seen += 1;
        let p = v.position.map(S::of_f64);
        let n = v.normal.map(S::of_f64);
        let c = S::of_f64(v.confidence);
        let finite = p.iter().all(|x| x.is_finite_value())
            && (!self.layout.normals || n.iter().all(|x| x.is_finite_value()))
            && (!self.layout.confidence || c.is_finite_value())
            && v.scalars.iter().all(|&x| S::of_f64(x).is_finite_value());
        if !finite {
            self.dropped += 1;
            self.first_dropped.get_or_insert((index, at));
            return;
        }
        self.positions.push(Point3::from(p));
        if self.layout.normals {
            self.normals.push(Vector3::from(n));
        }
        if self.layout.colors {
            self.colors.push(v.color);
        }
        if self.layout.confidence {
            self.confidence.push(c);
        }
        for (column, &x) in self.scalars.iter_mut().zip(&v.scalars) {
            column.push(S::of_f64(x));
        }
    }

    /// Vertices dropped so far.
    pub(crate) fn dropped(&self) -> usize {
        self.dropped
    }

    /// The model of the vertices kept and `faces`. Fails when a vertex was dropped and
    /// there are faces, since dropping would renumber the vertices the faces refer to.
    pub(crate) fn finish(self, faces: Polygons) -> Result<Model<S>, IoError> {
        if let (Some((index, at)), false) = (self.first_dropped, faces.is_empty()) {
            return Err(IoError::parse(
                at,
                format!(
                    "vertex {index} has a NaN or infinite value, and cannot be dropped \
                     because the file has faces"
                ),
            ));
        }
        let invalid = |e: pss_core::CoreError| IoError::invalid(e.to_string());
        let mut points = PointCloud::new(self.positions).map_err(invalid)?;
        if self.layout.normals {
            points.set_normals(Some(self.normals)).map_err(invalid)?;
        }
        if self.layout.colors {
            points.set_colors(Some(self.colors)).map_err(invalid)?;
        }
        if self.layout.confidence {
            points
                .set_confidence(Some(self.confidence))
                .map_err(invalid)?;
        }
        for (name, values) in self.layout.scalars.iter().zip(self.scalars) {
            points.set_scalar(name, values).map_err(invalid)?;
        }
        Ok(Model { points, faces })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_non_finite_vertices_unless_there_are_faces() {
        let layout = Layout {
            normals: true,
            scalars: vec!["k".into()],
            ..Default::default()
        };
        let mut b = CloudBuilder::<f32>::new(layout.clone(), 4);
        let mut v = b.blank();
        b.push(&v, Location::Line(1));
        v.scalars[0] = f64::NAN;
        b.push(&v, Location::Line(2));
        v.scalars[0] = 0.0;
        v.position[0] = 1e300; // finite in f64, infinite in f32
        b.push(&v, Location::Line(3));
        assert_eq!((b.seen, b.dropped()), (3, 2));
        let m = b.finish(Polygons::new()).unwrap();
        assert_eq!(m.points.len(), 1);
        assert_eq!(m.points.scalar("k"), Some(&[0.0f32][..]));

        let mut b = CloudBuilder::<f64>::new(layout, 4);
        let mut v = b.blank();
        b.push(&v, Location::Line(1));
        v.normal[2] = f64::INFINITY;
        b.push(&v, Location::Line(7));
        let e = b
            .finish(Polygons::from_triangles(&[[0, 0, 0]]))
            .unwrap_err();
        assert!(
            e.to_string().starts_with("line 7: vertex 1 has a NaN"),
            "{e}"
        );
    }
}
