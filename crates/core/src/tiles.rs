//! Tiles: a point set too large for memory split into boxes that each fit a budget, with
//! halos wide enough that a computation over a tile's points sees, around every point of
//! its core, everything it would see in the whole set.
//!
//! A [`TilePlan`] is a k-d partition of the bounding box, built from a sample of the
//! points: each split halves the sample of its box along the box's longest axis, until
//! the points estimated within a tile and its halo fit `max_points`. Every point of the
//! box belongs to the core of exactly one tile ([`TilePlan::tile_of`]), and to the data of
//! each tile whose core, grown by the halo on every side, holds it
//! ([`TilePlan::tiles_near`]).
//!
//! **The halo's promise.** If a point q is in the core of tile t and x is any point with
//! |x − q| ≤ halo, then x is in the data of t: along each split above t, q lies on t's side
//! and x within the halo of it. So an operator whose result at q depends only on the points
//! within a radius R ≤ halo of q (an MLS projection with a compact or truncated weight, a
//! k-nearest query whose k-th distance is at most the halo) gives at q over t's data what
//! it gives over the whole set.
//!
//! The plan is data, not a scheduler: [`TilePlan::order`] is one order in which each tile
//! after the first touches one before it (for work that carries state across seams, such
//! as the orientation of normals), and another scheduler may run the tiles in any order.

use crate::{BoundingBox, CoreError, Point3};

/// One tile: its core box and the points estimated in it from the sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Tile {
    /// The tile's position in [`TilePlan::tiles`].
    pub id: usize,
    /// The core: the points of the set inside it (lower bounds inclusive, upper bounds
    /// exclusive on inner splits) are the tile's own.
    pub core: BoundingBox<f64>,
    /// Points estimated in the core, from the sample.
    pub estimated_core: u64,
    /// Points estimated in the core grown by the halo: the tile's data.
    pub estimated_data: u64,
}

impl Tile {
    /// The core grown by `halo` on every side: where the tile's data lie.
    pub fn data_box(&self, halo: f64) -> BoundingBox<f64> {
        let grow = |p: Point3<f64>, d: f64| Point3::new(p.x + d, p.y + d, p.z + d);
        BoundingBox {
            min: grow(self.core.min, -halo),
            max: grow(self.core.max, halo),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Node {
    /// Points with `p[axis] < at` go to `low`, the others to `high`.
    Split {
        axis: usize,
        at: f64,
        low: usize,
        high: usize,
    },
    Leaf(usize),
}

/// A partition of a point set's bounding box into tiles with halos; see the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct TilePlan {
    nodes: Vec<Node>,
    tiles: Vec<Tile>,
    halo: f64,
}

impl TilePlan {
    /// Plans tiles over `bounds` (the box of all `total` points) from `sample` (points of
    /// the set drawn evenly, say every n-th), so that each tile's data is estimated at no
    /// more than `max_points`, with halos of `halo`.
    ///
    /// A box is not split below four halos on its longest side: there the halo would hold
    /// more than the core, and the plan keeps the tile over budget (see
    /// [`Self::largest_estimate`]). Fails on a non-finite or negative halo, an empty or
    /// non-finite box, or `max_points = 0`.
    pub fn new(
        bounds: &BoundingBox<f64>,
        sample: &[Point3<f64>],
        total: u64,
        max_points: u64,
        halo: f64,
    ) -> Result<Self, CoreError> {
        let bad =
            |name: &'static str, value: String, reason: &'static str| CoreError::InvalidParameter {
                name,
                value,
                reason,
            };
        if !(halo.is_finite() && halo >= 0.0) {
            return Err(bad(
                "halo",
                halo.to_string(),
                "must be finite and non-negative",
            ));
        }
        if max_points == 0 {
            return Err(bad("max_points", "0".into(), "must be at least 1"));
        }
        let finite = |p: &Point3<f64>| p.iter().all(|c| c.is_finite());
        if !(finite(&bounds.min) && finite(&bounds.max))
            || (0..3).any(|a| bounds.min[a] > bounds.max[a])
        {
            return Err(bad(
                "bounds",
                format!("{bounds:?}"),
                "must be a finite, non-empty box",
            ));
        }
        // Each sample point stands for this many points of the set.
        let scale = if sample.is_empty() {
            0.0
        } else {
            total as f64 / sample.len() as f64
        };
        let mut plan = TilePlan {
            nodes: Vec::new(),
            tiles: Vec::new(),
            halo,
        };
        let mut members: Vec<usize> = (0..sample.len()).collect();
        plan.split(*bounds, &mut members, sample, scale, max_points);
        Ok(plan)
    }

    /// Builds the subtree of `region`, whose sample points are `members`; returns its node.
    fn split(
        &mut self,
        region: BoundingBox<f64>,
        members: &mut [usize],
        sample: &[Point3<f64>],
        scale: f64,
        max_points: u64,
    ) -> usize {
        let estimate = |n: usize| (n as f64 * scale).ceil() as u64;
        let data_box = Tile {
            id: 0,
            core: region,
            estimated_core: 0,
            estimated_data: 0,
        }
        .data_box(self.halo);
        let in_data = sample.iter().filter(|p| data_box.contains(p)).count();
        let extent = region.extent();
        let axis = (0..3)
            .max_by(|&a, &b| extent[a].total_cmp(&extent[b]).then(b.cmp(&a)))
            .unwrap_or(0);
        let fits = estimate(in_data) <= max_points;
        let too_small = extent[axis] < 4.0 * self.halo || members.len() < 2;
        if fits || too_small {
            let id = self.tiles.len();
            self.tiles.push(Tile {
                id,
                core: region,
                estimated_core: estimate(members.len()),
                estimated_data: estimate(in_data),
            });
            self.nodes.push(Node::Leaf(id));
            return self.nodes.len() - 1;
        }
        // The sample's median along the axis, kept inside the region so that both halves
        // are boxes; the midpoint where the median sits on a bound.
        let mid = members.len() / 2;
        members.select_nth_unstable_by(mid, |&i, &j| sample[i][axis].total_cmp(&sample[j][axis]));
        let mut at = sample[members[mid]][axis];
        if !(at > region.min[axis] && at < region.max[axis]) {
            at = 0.5 * (region.min[axis] + region.max[axis]);
        }
        let (mut low_box, mut high_box) = (region, region);
        low_box.max[axis] = at;
        high_box.min[axis] = at;
        let node = self.nodes.len();
        self.nodes.push(Node::Leaf(usize::MAX));
        let cut = partition(members, |&i| sample[i][axis] < at);
        let (low_members, high_members) = members.split_at_mut(cut);
        let low = self.split(low_box, low_members, sample, scale, max_points);
        let high = self.split(high_box, high_members, sample, scale, max_points);
        self.nodes[node] = Node::Split {
            axis,
            at,
            low,
            high,
        };
        node
    }

    /// The tiles, by id.
    pub fn tiles(&self) -> &[Tile] {
        &self.tiles
    }

    /// The halo.
    pub fn halo(&self) -> f64 {
        self.halo
    }

    /// The most points estimated in one tile's data: above the budget only where a tile
    /// could not be split further.
    pub fn largest_estimate(&self) -> u64 {
        self.tiles
            .iter()
            .map(|t| t.estimated_data)
            .max()
            .unwrap_or(0)
    }

    /// The tile whose core holds `p` (a point outside the bounds goes to the nearest side).
    pub fn tile_of(&self, p: &Point3<f64>) -> usize {
        let mut node = 0;
        loop {
            match self.nodes[node] {
                Node::Leaf(id) => return id,
                Node::Split {
                    axis,
                    at,
                    low,
                    high,
                } => node = if p[axis] < at { low } else { high },
            }
        }
    }

    /// Writes into `out` the tiles whose data hold `p`: its own tile and every tile whose
    /// core is within the halo of it (on each split axis), in increasing id order.
    pub fn tiles_near(&self, p: &Point3<f64>, out: &mut Vec<usize>) {
        out.clear();
        let mut stack = vec![0usize];
        while let Some(node) = stack.pop() {
            match self.nodes[node] {
                Node::Leaf(id) => out.push(id),
                Node::Split {
                    axis,
                    at,
                    low,
                    high,
                } => {
                    if p[axis] >= at - self.halo {
                        stack.push(high);
                    }
                    if p[axis] < at + self.halo {
                        stack.push(low);
                    }
                }
            }
        }
        out.sort_unstable();
    }

    /// The tiles in an order where each, after the first of its group, has a data box that
    /// meets that of a tile before it: breadth-first over that adjacency from `first`,
    /// then from the smallest id not yet reached, neighbours in id order.
    pub fn order(&self, first: usize) -> Vec<usize> {
        let n = self.tiles.len();
        let boxes: Vec<BoundingBox<f64>> =
            self.tiles.iter().map(|t| t.data_box(self.halo)).collect();
        let meets = |a: usize, b: usize| {
            (0..3).all(|k| boxes[a].min[k] <= boxes[b].max[k] && boxes[b].min[k] <= boxes[a].max[k])
        };
        let mut seen = vec![false; n];
        let mut order = Vec::with_capacity(n);
        let starts = std::iter::once(first.min(n.saturating_sub(1))).chain(0..n);
        for start in starts {
            if n == 0 || seen[start] {
                continue;
            }
            seen[start] = true;
            let mut head = order.len();
            order.push(start);
            while head < order.len() {
                let t = order[head];
                head += 1;
                for (u, seen_u) in seen.iter_mut().enumerate() {
                    if !*seen_u && meets(t, u) {
                        *seen_u = true;
                        order.push(u);
                    }
                }
            }
        }
        order
    }
}

/// Moves the items satisfying `low` to the front; returns how many there are.
fn partition<T>(items: &mut [T], low: impl Fn(&T) -> bool) -> usize {
    let mut cut = 0;
    for k in 0..items.len() {
        if low(&items[k]) {
            items.swap(cut, k);
            cut += 1;
        }
    }
    cut
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Vec<Point3<f64>> {
        let mut v = Vec::new();
        for i in 0..n {
            for j in 0..n {
                v.push(Point3::new(i as f64, j as f64, ((i * j) % 7) as f64 * 0.1));
            }
        }
        v
    }

    #[test]
    fn tiles_partition_the_points_and_fit_the_budget() {
        let points = grid(100);
        let bounds = BoundingBox::of_points(&points).unwrap();
        let plan = TilePlan::new(&bounds, &points, points.len() as u64, 1500, 2.0).unwrap();
        assert!(plan.tiles().len() >= 7, "{}", plan.tiles().len());
        assert!(plan.largest_estimate() <= 1500);
        let mut counts = vec![0u64; plan.tiles().len()];
        let mut near = Vec::new();
        for p in &points {
            let t = plan.tile_of(p);
            counts[t] += 1;
            assert!(plan.tiles()[t].core.contains(p));
            plan.tiles_near(p, &mut near);
            assert!(near.contains(&t));
            for &u in &near {
                assert!(plan.tiles()[u].data_box(2.0).contains(p));
            }
        }
        for (t, &c) in plan.tiles().iter().zip(&counts) {
            assert_eq!(c, t.estimated_core, "the sample is the set here");
        }
    }

    #[test]
    fn every_point_within_the_halo_of_a_core_point_is_in_its_tiles_data() {
        let points = grid(60);
        let bounds = BoundingBox::of_points(&points).unwrap();
        let halo = 3.0;
        let plan = TilePlan::new(&bounds, &points, points.len() as u64, 700, halo).unwrap();
        let mut near = Vec::new();
        for q in points.iter().step_by(7) {
            let t = plan.tile_of(q);
            for x in &points {
                if (x - q).norm() <= halo {
                    plan.tiles_near(x, &mut near);
                    assert!(near.contains(&t), "{x:?} near {q:?} is not in tile {t}");
                }
            }
        }
    }

    #[test]
    fn the_order_reaches_every_tile_each_next_to_an_earlier_one() {
        let points = grid(80);
        let bounds = BoundingBox::of_points(&points).unwrap();
        let plan = TilePlan::new(&bounds, &points, points.len() as u64, 600, 1.5).unwrap();
        let first = plan.tile_of(&Point3::new(79.0, 79.0, 0.0));
        let order = plan.order(first);
        assert_eq!(order[0], first);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..plan.tiles().len()).collect::<Vec<_>>());
        for (k, &t) in order.iter().enumerate().skip(1) {
            let b = plan.tiles()[t].data_box(1.5);
            let touches = order[..k].iter().any(|&u| {
                let c = plan.tiles()[u].data_box(1.5);
                (0..3).all(|a| b.min[a] <= c.max[a] && c.min[a] <= b.max[a])
            });
            assert!(touches, "tile {t} touches none before it");
        }
    }

    #[test]
    fn bad_parameters_are_errors() {
        let points = grid(5);
        let b = BoundingBox::of_points(&points).unwrap();
        assert!(TilePlan::new(&b, &points, 25, 0, 1.0).is_err());
        assert!(TilePlan::new(&b, &points, 25, 10, f64::NAN).is_err());
        assert!(TilePlan::new(&b, &points, 25, 10, -1.0).is_err());
        let one = TilePlan::new(&b, &[], 25, 10, 1.0).unwrap();
        assert_eq!(one.tiles().len(), 1);
    }
}
