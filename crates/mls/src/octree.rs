//! The thesis's second device for the MLS sums (section 2.2.4), inspired by Barnes and Hut's
//! N-body method: an [`Octree`] over the data, whose clusters far from r, relative to their
//! size, stand in for all their points, as one point at the centroid with multiplicity its
//! point count, so that its weight is count·θ(‖centroid − q‖). An approximation, opt-in
//! ([`crate::MlsSurface::with_source`]), controlled by the opening parameter; at 0 it is
//! exact.

use nalgebra::Vector3 as V3;
use pss_core::{Point3, Real};

use crate::error::MlsError;
#[cfg(doc)]
use crate::source::Exact;
use crate::source::{Gathered, Item, NeighbourSource, to_f64};

/// Most points in a leaf of the [`Octree`].
pub const LEAF_POINTS: usize = 8;

/// Deepest level of the [`Octree`]: a cell of a 2⁻²⁴ part of the bounding cube; deeper
/// points (duplicates, say) share a leaf whatever their number.
const MAX_DEPTH: u32 = 24;

/// A node of the [`Octree`].
#[derive(Clone, Copy, Debug)]
struct Node {
    /// The centroid of the node's points.
    centroid: [f64; 3],
    /// The largest distance from the centroid to one of its points: the node's size is
    /// twice this.
    spread: f64,
    /// The node's points are `order[start..start + count]`.
    start: u32,
    count: u32,
    /// Its children are `nodes[first_child..first_child + children]`; none for a leaf.
    first_child: u32,
    children: u8,
}

/// The thesis's hierarchical neighbourhood (section 2.2.4, after Barnes and Hut 1986): an
/// octree over the points whose nodes store their point count and centroid.
///
/// For a query r and radius R, the tree is walked from the root: a node whose points all
/// lie farther than R from r is skipped; a node whose size is small against its distance to
/// r, 2ρ/‖c − r‖ < o (c the centroid, ρ the largest distance from c to one of its points, o
/// the opening parameter), contributes one term, c with multiplicity its point count, so its
/// weight in every sum is count·θ(‖c − q‖); any other node is opened, and a leaf gives its
/// points within R exactly. The per-point index given to the weight for a cluster is its
/// first point's (in tree order).
///
/// The error is that of replacing Σ θ(‖p_i − q‖)·f(p_i) over a cluster by
/// count·θ(‖c − q‖)·f(c): second order in ρ/d, so it falls roughly as o². With o = 0
/// nothing is clustered and the terms are exactly those of [`Exact`], in the same order, so
/// the projection is the same to the bit. One tree serves the
/// whole set, rather than one per grid cell as in the thesis: the walk prunes as well, and
/// is simpler.
#[derive(Clone, Debug)]
pub struct Octree<S: Real> {
    nodes: Vec<Node>,
    order: Vec<u32>,
    opening: f64,
    _scalar: std::marker::PhantomData<S>,
}

impl<S: Real> Octree<S> {
    /// The octree of `points` with opening parameter `opening` (≥ 0; 0 is exact, 0.3 to 1 the
    /// useful approximations). Fails on a non-finite point or parameter, or more than
    /// 2³² − 1 points.
    pub fn new(points: &[Point3<S>], opening: f64) -> Result<Self, MlsError> {
        if !(opening >= 0.0 && opening.is_finite()) {
            return Err(MlsError::InvalidParameter {
                name: "opening parameter",
                value: opening.to_string(),
                reason: "must be finite and non-negative",
            });
        }
        if points.len() >= u32::MAX as usize {
            return Err(MlsError::InvalidParameter {
                name: "point count",
                value: points.len().to_string(),
                reason: "an octree holds fewer than 2^32 - 1 points",
            });
        }
        let p64: Vec<[f64; 3]> = points.iter().map(|p| to_f64(p).into()).collect();
        if let Some(i) = p64.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(MlsError::NonFinite {
                what: "data point",
                at: crate::error::QueryPoint {
                    index: Some(i),
                    position: p64[i],
                },
            });
        }
        let mut tree = Octree {
            nodes: Vec::new(),
            order: (0..points.len() as u32).collect(),
            opening,
            _scalar: std::marker::PhantomData,
        };
        if points.is_empty() {
            return Ok(tree);
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in &p64 {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let centre = [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a]));
        let half = (0..3).map(|a| 0.5 * (hi[a] - lo[a])).fold(0.0, f64::max);
        tree.nodes.push(summary(&p64, &tree.order, 0, points.len()));
        let mut scratch = Vec::new();
        // Breadth-first, so that every node's children are contiguous.
        let mut queue = std::collections::VecDeque::from([(0usize, centre, half, 0u32)]);
        while let Some((id, centre, half, depth)) = queue.pop_front() {
            let Node { start, count, .. } = tree.nodes[id];
            let (start, count) = (start as usize, count as usize);
            if count <= LEAF_POINTS || depth >= MAX_DEPTH || half <= 0.0 {
                continue;
            }
            // A stable partition of the node's points by octant.
            let octant = |p: &[f64; 3]| {
                (0..3).fold(0usize, |o, a| o | (usize::from(p[a] >= centre[a]) << a))
            };
            let slice = &mut tree.order[start..start + count];
            let mut sizes = [0usize; 8];
            for &i in slice.iter() {
                sizes[octant(&p64[i as usize])] += 1;
            }
            scratch.clear();
            for o in 0..8 {
                scratch.extend(slice.iter().filter(|&&i| octant(&p64[i as usize]) == o));
            }
            slice.copy_from_slice(&scratch);
            let first_child = tree.nodes.len();
            let mut at = start;
            for (o, &size) in sizes.iter().enumerate() {
                if size == 0 {
                    continue;
                }
                let child = [0, 1, 2].map(|a| {
                    let sign = if o >> a & 1 == 1 { 1.0 } else { -1.0 };
                    centre[a] + sign * 0.5 * half
                });
                queue.push_back((tree.nodes.len(), child, 0.5 * half, depth + 1));
                tree.nodes.push(summary(&p64, &tree.order, at, size));
                at += size;
            }
            let children = (tree.nodes.len() - first_child) as u8;
            let node = &mut tree.nodes[id];
            node.first_child = first_child as u32;
            node.children = children;
        }
        Ok(tree)
    }

    /// The opening parameter: a cluster of size s at distance d from q stands in for its
    /// points where s < opening·d.
    pub fn opening(&self) -> f64 {
        self.opening
    }

    /// The number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Heap bytes held by the tree: its nodes and its point order.
    pub fn heap_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node>()
            + self.order.capacity() * std::mem::size_of::<u32>()
    }
}

/// The node over `order[start..start + count]`: centroid and spread, no children yet.
fn summary(p64: &[[f64; 3]], order: &[u32], start: usize, count: usize) -> Node {
    let ids = &order[start..start + count];
    // The mean of the offsets from the node's first point, then back: a sum of raw
    // coordinates would lose the node's scale to the data's distance from the origin.
    let base = V3::from(p64[ids[0] as usize]);
    let mut c = V3::zeros();
    for &i in ids {
        c += V3::from(p64[i as usize]) - base;
    }
    c = base + c / count as f64;
    let spread = ids
        .iter()
        .map(|&i| (V3::from(p64[i as usize]) - c).norm())
        .fold(0.0, f64::max);
    Node {
        centroid: c.into(),
        spread,
        start: start as u32,
        count: count as u32,
        first_child: 0,
        children: 0,
    }
}

impl<S: Real> NeighbourSource<S> for Octree<S> {
    fn len(&self) -> usize {
        self.order.len()
    }

    /// The walk described at [`Octree`]; the terms are sorted by (squared distance to r,
    /// index), single points' distances computed in `S` as a
    /// [`SpatialIndex`](pss_core::SpatialIndex) does.
    fn gather(&self, points: &[Point3<S>], r: &Point3<S>, radius: f64, out: &mut Gathered<S>) {
        out.clear();
        out.items.clear();
        if self.nodes.is_empty() {
            return;
        }
        let r64 = to_f64(r);
        let radius_s = S::of_f64(radius);
        let r2 = radius_s * radius_s;
        // Prune in f64 with a margin over the rounding of distances in S, so that no point
        // the predicate in S accepts is lost.
        let reach = radius * (1.0 + 64.0 * S::EPSILON.as_f64()) + f64::MIN_POSITIVE;
        out.stack.clear();
        out.stack.push(0);
        while let Some(id) = out.stack.pop() {
            let node = &self.nodes[id as usize];
            let c = V3::from(node.centroid) - r64;
            let d = c.norm();
            if d - node.spread > reach {
                continue;
            }
            if node.children > 0 && 2.0 * node.spread < self.opening * d {
                out.items.push(Item {
                    key: d * d,
                    index: self.order[node.start as usize] as usize,
                    count: f64::from(node.count),
                    offset: c,
                });
            } else if node.children > 0 {
                // Pushed in reverse, so that children are visited in order.
                let first = node.first_child;
                out.stack
                    .extend((first..first + u32::from(node.children)).rev());
            } else {
                let start = node.start as usize;
                for &i in &self.order[start..start + node.count as usize] {
                    let i = i as usize;
                    let d2 = (points[i] - r).norm_squared();
                    if d2 <= r2 {
                        out.items.push(Item {
                            key: d2.as_f64(),
                            index: i,
                            count: 1.0,
                            offset: to_f64(&points[i]) - r64,
                        });
                    }
                }
            }
        }
        out.items
            .sort_unstable_by(|a, b| a.key.total_cmp(&b.key).then(a.index.cmp(&b.index)));
        for k in 0..out.items.len() {
            let item = out.items[k];
            out.push(item.offset, item.index, item.count);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::Exact;
    use pss_core::prelude::KdTreeIndex;

    fn cloud() -> Vec<Point3<f64>> {
        (0..3000)
            .map(|i| {
                let (a, b) = (i as f64 * 0.7531, i as f64 * 0.2113);
                Point3::new(a.sin() * 2.0, b.cos() * 1.5, (a * b).sin() * 0.1)
            })
            .collect()
    }

    #[test]
    fn exact_at_zero_and_conserves_points() {
        let pts = cloud();
        let kd = KdTreeIndex::new(&pts);
        let exact = Octree::new(&pts, 0.0).unwrap();
        let approx = Octree::new(&pts, 0.8).unwrap();
        let (mut a, mut b, mut c) = (
            Gathered::default(),
            Gathered::default(),
            Gathered::default(),
        );
        for (k, q) in pts.iter().step_by(97).enumerate() {
            let radius = 0.2 + 0.1 * k as f64;
            Exact(&kd).gather(&pts, q, radius, &mut a);
            exact.gather(&pts, q, radius, &mut b);
            assert_eq!(a.indices(), b.indices());
            assert_eq!(a.offsets(), b.offsets());
            assert!(b.counts().iter().all(|&c| c == 1.0));
            // Clusters never lose or double a point: their counts add up to at least the
            // points within the radius (a cluster may reach a little beyond it).
            approx.gather(&pts, q, radius, &mut c);
            let total: f64 = c.counts().iter().sum();
            assert!(total >= a.len() as f64, "{total} {}", a.len());
        }
        assert!(approx.heap_bytes() > 0 && approx.node_count() > 1);
        assert!(Octree::new(&pts, -1.0).is_err());
        assert!(Octree::<f64>::new(&[], 0.5).unwrap().node_count() == 0);
    }
}
