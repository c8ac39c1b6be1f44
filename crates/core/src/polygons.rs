//! Indexed polygons: the faces of a mesh as read from a file, before any topology is built.

/// A list of polygons, each a list of vertex indices, stored flat (one `Vec` of indices and
/// one of offsets) so that a 100K-face mesh costs two allocations, not 100K.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Polygons {
    /// `offsets[i]..offsets[i + 1]` is the range of polygon `i` in `indices`.
    offsets: Vec<usize>,
    indices: Vec<u32>,
}

impl Polygons {
    /// No polygons.
    pub fn new() -> Self {
        Polygons {
            offsets: vec![0],
            indices: Vec::new(),
        }
    }

    /// Room for `polygons` polygons of `corners` corners in all.
    pub fn with_capacity(polygons: usize, corners: usize) -> Self {
        let mut offsets = Vec::with_capacity(polygons + 1);
        offsets.push(0);
        Polygons {
            offsets,
            indices: Vec::with_capacity(corners),
        }
    }

    /// Polygons from triangles.
    pub fn from_triangles(triangles: &[[u32; 3]]) -> Self {
        let mut p = Self::with_capacity(triangles.len(), triangles.len() * 3);
        for t in triangles {
            p.push(t);
        }
        p
    }

    /// Appends one polygon.
    pub fn push(&mut self, polygon: &[u32]) {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        self.indices.extend_from_slice(polygon);
        self.offsets.push(self.indices.len());
    }

    /// Number of polygons.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when there are no polygons.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Polygon `i`, or `None` past the end.
    pub fn get(&self, i: usize) -> Option<&[u32]> {
        let (a, b) = (*self.offsets.get(i)?, *self.offsets.get(i + 1)?);
        Some(&self.indices[a..b])
    }

    /// The polygons in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &[u32]> + '_ {
        self.offsets
            .windows(2)
            .map(move |w| &self.indices[w[0]..w[1]])
    }

    /// Total number of corners over all polygons.
    pub fn corner_count(&self) -> usize {
        self.indices.len()
    }

    /// True when every polygon is a triangle.
    pub fn all_triangles(&self) -> bool {
        self.iter().all(|p| p.len() == 3)
    }

    /// The largest vertex index used, or `None` when there are no corners.
    pub fn max_index(&self) -> Option<u32> {
        self.indices.iter().copied().max()
    }
}

#[cfg(test)]
mod tests {
    use super::Polygons;

    #[test]
    fn push_and_iterate() {
        let mut p = Polygons::default();
        assert!(p.is_empty());
        p.push(&[0, 1, 2]);
        p.push(&[2, 3, 4, 5]);
        assert_eq!(p.len(), 2);
        assert_eq!(p.get(1), Some(&[2, 3, 4, 5][..]));
        assert_eq!(p.get(2), None);
        assert_eq!(p.iter().map(|f| f.len()).collect::<Vec<_>>(), vec![3, 4]);
        assert!(!p.all_triangles());
        assert_eq!(p.corner_count(), 7);
        assert_eq!(p.max_index(), Some(5));
        assert_eq!(Polygons::from_triangles(&[[0, 1, 2]]).len(), 1);
    }
}
