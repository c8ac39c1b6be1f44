//! A small Delaunay triangulation for the local Voronoi diagrams of up-sampling (section
//! 2.4.2): a few dozen points, triangulated again and again with buffers kept between calls.
//!
//! Bowyer–Watson insertion: each point removes the triangles whose circumcircle strictly
//! contains it and joins the boundary of that cavity to itself. The hull is closed by ghost
//! triangles, one per hull edge with a vertex at infinity, which a point conflicts with when
//! it lies strictly outside their edge (or on the edge itself, strictly between its ends).
//! Orientation and in-circle tests are Shewchuk's exact predicates (the `robust` crate, which
//! spade uses too), so every decision is exact and each cavity is star-shaped about its
//! point: the triangles are those of spade's triangulation of the same points, up to the
//! choice of diagonals among co-circular points (which share one circle).
//!
//! Up-sampling inserts a point's neighbours nearest first, so nearly every point lands
//! outside the hull of those before it: a table of the hull's ghosts by angle about a point
//! inside the hull finds one that the point conflicts with in one to three tests, without
//! a walk through the triangulation (the walk remains for the others). The cavity, and so
//! the triangulation, is the same whichever conflicting triangle the search starts from.

use robust::{Coord, incircle, orient2d};

/// No triangle.
const NONE: u32 = u32::MAX;

/// The vertex at infinity of the ghost triangles.
const INFINITE: u32 = 0;

/// A ghost triangle's circle (none).
const GHOST: ([f64; 2], f64, bool) = ([f64::NAN; 2], f64::NAN, false);

/// A triangle: its vertices counter-clockwise (a ghost triangle has [`INFINITE`] last,
/// after its hull edge, with the points to the edge's right) and, for each, the triangle
/// across the edge opposite it.
#[derive(Clone, Copy, Debug)]
struct Triangle {
    v: [u32; 3],
    n: [u32; 3],
    /// The circumcentre and squared circumradius of a real triangle (spade's formula),
    /// and whether the triangle is well enough conditioned for the in-circle filter
    /// ([`WELL_CONDITIONED`]).
    circle: ([f64; 2], f64, bool),
    /// Whether it has [`INFINITE`] as a vertex.
    ghost: bool,
    /// Whether it is part of the triangulation (false once a cavity took it and no new
    /// triangle reused its slot).
    alive: bool,
    /// Whether it lies in the cavity of the insertion in progress.
    in_cavity: bool,
}

/// A triangle (v0, v0 + b, v0 + c) is well conditioned when 2|b × c| ≥ this times
/// |b|² + |c|²: its computed circumcentre is then off by less than about 10⁻¹¹ of its
/// circumradius (an error of a few ε·(|b|² + |c|²)/(2|b × c|) relative to it), so that an
/// in-circle test by the squared distance to the centre, with a margin of [`FILTER`], has
/// the exact predicate's sign. Others go to the exact predicate every time.
const WELL_CONDITIONED: f64 = 1e-4;

/// The relative margin of the in-circle filter: a point whose squared distance d² from the
/// centre differs from r² by more than this times d² + r² is inside or outside as the
/// filter says; otherwise the exact predicate decides.
const FILTER: f64 = 1e-6;

/// The circumcircle of the triangle `t` (counter-clockwise), as stored in [`Triangle`].
fn circumcircle(t: [[f64; 2]; 3]) -> ([f64; 2], f64, bool) {
    let b = [t[1][0] - t[0][0], t[1][1] - t[0][1]];
    let c = [t[2][0] - t[0][0], t[2][1] - t[0][1]];
    let d = 2.0 * (b[0] * c[1] - c[0] * b[1]);
    let (lb, lc) = (b[0] * b[0] + b[1] * b[1], c[0] * c[0] + c[1] * c[1]);
    let x = (lb * c[1] - lc * b[1]) / d;
    let y = (-lb * c[0] + lc * b[0]) / d;
    let ok = d.abs() >= WELL_CONDITIONED * (lb + lc) && d.is_finite();
    ([x + t[0][0], y + t[0][1]], x * x + y * y, ok)
}

impl Triangle {
    /// A live triangle, out of any cavity.
    fn new(v: [u32; 3], n: [u32; 3], circle: ([f64; 2], f64, bool)) -> Self {
        Triangle {
            v,
            n,
            circle,
            ghost: v.contains(&INFINITE),
            alive: true,
            in_cavity: false,
        }
    }
}

/// A Delaunay triangulation, built by [`SmallDelaunay::build`].
#[derive(Clone, Debug, Default)]
pub(crate) struct SmallDelaunay {
    /// An unused slot for the vertex at infinity, then the points inserted.
    points: Vec<[f64; 2]>,
    triangles: Vec<Triangle>,
    /// Slots of dead triangles, for reuse.
    free: Vec<u32>,
    /// The cavity of the insertion in progress.
    cavity: Vec<u32>,
    /// The cavity's boundary edges (a, b, the triangle beyond, the slot of its edge).
    boundary: Vec<(u32, u32, u32, u32)>,
    /// For each vertex, the new triangle whose boundary edge starts there, and the one
    /// whose boundary edge ends there (valid for the vertices of the current boundary).
    starts: Vec<u32>,
    ends: Vec<u32>,
    /// The slots of the new triangles.
    slots: Vec<u32>,
    /// The points not yet inserted when the first triangle is made.
    pending: Vec<[f64; 2]>,
    /// The centroid of the first triangle, inside the hull from then on: the pole of the
    /// angles of [`SECTORS`].
    pole: [f64; 2],
    /// For each of [`SECTORS`] equal angles about the pole, the ghost triangle made last
    /// whose hull edge spans angles there (it may have died since): where a point outside
    /// the hull, as most are in nearest-first order, finds a ghost that it conflicts with
    /// without a walk through the triangulation.
    sectors: [u32; SECTORS],
    /// The sector of each point (by index into `points`).
    point_sectors: Vec<u8>,
}

/// The number of angular sectors of [`SmallDelaunay::sectors`]: about the hull edges of a
/// few dozen points (a sector then meets about three edges: the ghost filed there and its
/// two neighbours, which [`SmallDelaunay::locate_outside`] tries).
const SECTORS: usize = 16;

fn coord(p: [f64; 2]) -> Coord<f64> {
    Coord { x: p[0], y: p[1] }
}

/// Positive where `a, b, c` turn counter-clockwise (exact sign).
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    orient2d(coord(a), coord(b), coord(c))
}

/// The sector of `p` about `pole` (see [`SmallDelaunay::sectors`]), by its pseudo-angle:
/// dy / (|dx| + |dy|) unfolded to [0, 4), a monotone function of the angle without a
/// trigonometric call. Any sector serves where that is not finite (at the pole).
fn sector(pole: [f64; 2], p: [f64; 2]) -> usize {
    let (dx, dy) = (p[0] - pole[0], p[1] - pole[1]);
    let r = dy / (dx.abs() + dy.abs());
    let a = if dx < 0.0 {
        2.0 - r
    } else if dy < 0.0 {
        4.0 + r
    } else {
        r
    };
    // A NaN converts to 0.
    ((a * (SECTORS as f64 / 4.0)) as usize).min(SECTORS - 1)
}

/// Files the ghost triangle `g`, whose hull edge runs from a point in sector `a` to one in
/// sector `b` (clockwise about the pole), under every sector from `b` counter-clockwise to
/// `a`: the angles its edge spans.
fn file_ghost(sectors: &mut [u32; SECTORS], a: u8, b: u8, g: u32) {
    let (mut i, end) = (b as usize, a as usize);
    // At most once round, should rounding make the edge look reversed.
    for _ in 0..SECTORS {
        sectors[i] = g;
        if i == end {
            break;
        }
        i = (i + 1) % SECTORS;
    }
}

impl SmallDelaunay {
    /// Triangulates `points`, inserted in the given order (each next to the one before is
    /// fastest); a point equal to one before it is skipped. False when a point is not finite.
    pub(crate) fn build(&mut self, points: impl IntoIterator<Item = [f64; 2]>) -> bool {
        self.points.clear();
        self.points.push([f64::NAN; 2]);
        self.triangles.clear();
        self.free.clear();
        self.pending.clear();
        for p in points {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return false;
            }
            self.pending.push(p);
        }
        // The first triangle: the first two distinct points and the first point off their
        // line; the points skipped meanwhile are inserted after it, in their order.
        let pending = std::mem::take(&mut self.pending);
        let Some(a) = pending.first().copied() else {
            self.pending = pending;
            return true;
        };
        let Some(j) = pending.iter().position(|p| *p != a) else {
            self.pending = pending;
            return true;
        };
        let b = pending[j];
        let Some(k) = pending.iter().position(|&p| orient(a, b, p) != 0.0) else {
            self.pending = pending;
            return true;
        };
        let c = pending[k];
        let (b, c) = if orient(a, b, c) > 0.0 {
            (b, c)
        } else {
            (c, b)
        };
        self.points.extend([a, b, c]);
        // The real triangle 0 = (1, 2, 3); ghosts 1, 2, 3 across its edges (2, 3), (3, 1),
        // (1, 2), each listing its hull edge reversed.
        self.triangles.extend([
            Triangle::new([1, 2, 3], [1, 2, 3], circumcircle([a, b, c])),
            Triangle::new([3, 2, INFINITE], [3, 2, 0], GHOST),
            Triangle::new([1, 3, INFINITE], [1, 3, 0], GHOST),
            Triangle::new([2, 1, INFINITE], [2, 1, 0], GHOST),
        ]);
        self.pole = [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0];
        self.sectors = [NONE; SECTORS];
        self.point_sectors.clear();
        self.point_sectors.push(0);
        for p in [a, b, c] {
            self.point_sectors.push(sector(self.pole, p) as u8);
        }
        for g in 1..4 {
            let v = self.triangles[g].v;
            let (a, b) = (
                self.point_sectors[v[0] as usize],
                self.point_sectors[v[1] as usize],
            );
            file_ghost(&mut self.sectors, a, b, g as u32);
        }
        let mut last = 0;
        for (i, &p) in pending.iter().enumerate() {
            if i != 0
                && i != j
                && i != k
                && let Some(t) = self.insert(p, last)
            {
                last = t;
            }
        }
        self.pending = pending;
        true
    }

    /// A ghost triangle that `p`, in sector `at`, conflicts with: the ghost filed there or
    /// one of its two neighbours on the hull; otherwise (`Err`) a real triangle to walk
    /// from, next to the hull there where the ghost still stands.
    fn locate_outside(&self, p: [f64; 2], at: u8, start: u32) -> Result<u32, u32> {
        let g = self.sectors[at as usize];
        if g == NONE || !self.triangles[g as usize].alive || !self.triangles[g as usize].ghost {
            return Err(start);
        }
        let n = self.triangles[g as usize].n;
        [g, n[0], n[1]]
            .into_iter()
            .find(|&t| self.conflicts(t, p))
            .ok_or(n[2])
    }

    /// The vertices of triangle `t`'s edge opposite its vertex `i`, in its order.
    fn edge(&self, t: u32, i: usize) -> (u32, u32) {
        let v = self.triangles[t as usize].v;
        (v[(i + 1) % 3], v[(i + 2) % 3])
    }

    /// A triangle whose closure contains `p`, or a ghost triangle whose edge `p` lies
    /// strictly outside, walking from the real triangle `start`.
    fn locate(&self, p: [f64; 2], start: u32) -> u32 {
        let usable = |t: u32| self.triangles[t as usize].alive && !self.triangles[t as usize].ghost;
        let mut t = if usable(start) {
            start
        } else {
            (0..self.triangles.len() as u32)
                .find(|&t| usable(t))
                .unwrap_or(start)
        };
        let mut previous = NONE;
        // A walk through a Delaunay triangulation with exact predicates ends; the bound only
        // guards against a bug, with a scan.
        for _ in 0..4 * self.triangles.len() + 8 {
            let tri = self.triangles[t as usize];
            if tri.ghost {
                return t;
            }
            let mut next = None;
            for i in 0..3 {
                if tri.n[i] == previous {
                    continue;
                }
                let (a, b) = self.edge(t, i);
                if orient(self.points[a as usize], self.points[b as usize], p) < 0.0 {
                    next = Some(tri.n[i]);
                    break;
                }
            }
            match next {
                None => return t,
                Some(n) => {
                    previous = t;
                    t = n;
                }
            }
        }
        (0..self.triangles.len() as u32)
            .find(|&t| self.triangles[t as usize].alive && self.conflicts(t, p))
            .unwrap_or(start)
    }

    /// Whether `p` conflicts with triangle `t`: lies strictly inside its circumcircle, or,
    /// for a ghost, strictly outside its edge or on the edge strictly between its ends.
    #[inline]
    fn conflicts(&self, t: u32, p: [f64; 2]) -> bool {
        let tri = &self.triangles[t as usize];
        if tri.ghost {
            // The hull edge, with the points on its right.
            let (a, b) = (
                self.points[tri.v[0] as usize],
                self.points[tri.v[1] as usize],
            );
            let o = orient(a, b, p);
            return o > 0.0
                || (o == 0.0 && {
                    let d = [b[0] - a[0], b[1] - a[1]];
                    let s = (p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1];
                    let e = (p[0] - b[0]) * d[0] + (p[1] - b[1]) * d[1];
                    // Strictly between: p ≠ a, b on the segment (exact for collinear points up
                    // to the rounding of the dot products, which only meet zero at a or b).
                    s > 0.0 && e < 0.0
                });
        }
        let (c, r2, ok) = tri.circle;
        if ok {
            let d2 = (p[0] - c[0]) * (p[0] - c[0]) + (p[1] - c[1]) * (p[1] - c[1]);
            let margin = FILTER * (d2 + r2);
            if d2 < r2 - margin {
                return true;
            }
            if d2 > r2 + margin {
                return false;
            }
        }
        let v = tri.v.map(|i| coord(self.points[i as usize]));
        incircle(v[0], v[1], v[2], coord(p)) > 0.0
    }

    /// Inserts `p`, found through its sector or by a walk from the real triangle `start`;
    /// returns a real triangle of the new vertex, or `None` for a duplicate.
    fn insert(&mut self, p: [f64; 2], start: u32) -> Option<u32> {
        // Where `p` conflicts with a ghost, its cavity is the same whichever of its
        // triangles the search starts from (the conflicting triangles are connected).
        let at = sector(self.pole, p) as u8;
        let t = self
            .locate_outside(p, at, start)
            .unwrap_or_else(|walk_from| self.locate(p, walk_from));
        let tri = &self.triangles[t as usize];
        if tri
            .v
            .iter()
            .any(|&v| v != INFINITE && self.points[v as usize] == p)
        {
            return None;
        }
        self.cavity.clear();
        self.boundary.clear();
        self.cavity.push(t);
        self.triangles[t as usize].in_cavity = true;
        // The cavity, by a search from t; its boundary edges (a, b, the triangle beyond, and
        // the slot of that triangle's edge (b, a)) as they are met.
        let mut k = 0;
        while k < self.cavity.len() {
            let c = self.cavity[k];
            k += 1;
            for i in 0..3 {
                let o = self.triangles[c as usize].n[i];
                if self.triangles[o as usize].in_cavity {
                    continue;
                }
                if self.conflicts(o, p) {
                    self.triangles[o as usize].in_cavity = true;
                    self.cavity.push(o);
                } else {
                    let v = self.triangles[c as usize].v;
                    let back = self.triangles[o as usize]
                        .n
                        .iter()
                        .position(|&x| x == c)
                        .unwrap_or(0) as u32;
                    self.boundary
                        .push((v[(i + 1) % 3], v[(i + 2) % 3], o, back));
                }
            }
        }
        // The new triangles take the cavity's slots (a cavity of m triangles, a disc with
        // every vertex on its boundary, has m + 2 boundary edges), then dead ones, then new
        // ones; a slot left over dies.
        let (b, m) = (self.boundary.len(), self.cavity.len());
        for &c in &self.cavity[b.min(m)..] {
            let t = &mut self.triangles[c as usize];
            (t.alive, t.in_cavity) = (false, false);
            self.free.push(c);
        }
        let q = self.points.len() as u32;
        self.points.push(p);
        self.point_sectors.push(at);
        if self.starts.len() < self.points.len() {
            self.starts.resize(self.points.len(), NONE);
            self.ends.resize(self.points.len(), NONE);
        }
        self.slots.clear();
        self.slots.extend_from_slice(&self.cavity[..b.min(m)]);
        for j in 0..b {
            if j >= m {
                let slot = self.free.pop().unwrap_or_else(|| {
                    self.triangles
                        .push(Triangle::new([NONE; 3], [NONE; 3], GHOST));
                    (self.triangles.len() - 1) as u32
                });
                self.slots.push(slot);
            }
            let slot = self.slots[j];
            let (a, b, _, _) = self.boundary[j];
            self.starts[a as usize] = slot;
            self.ends[b as usize] = slot;
        }
        let mut real = None;
        for (j, &(a, b, o, back)) in self.boundary.iter().enumerate() {
            let s = self.slots[j];
            if a == INFINITE || b == INFINITE {
                // The new ghost's hull edge joins the vertex before or after q to q.
                let (from, to) = if a == INFINITE {
                    (self.point_sectors[b as usize], at)
                } else {
                    (at, self.point_sectors[a as usize])
                };
                file_ghost(&mut self.sectors, from, to, s);
            }
            // (a, b, q), rotated to (b, q, a) or (q, a, b) where a or b is the vertex at
            // infinity, so that a ghost lists its hull edge first. Across (b, q) lies the new
            // triangle whose boundary edge starts at b, across (q, a) the one whose boundary
            // edge ends at a (the boundary is one cycle).
            let (after, before) = (self.starts[b as usize], self.ends[a as usize]);
            let (v, n, circle, ghost) = if a == INFINITE {
                ([b, q, a], [before, o, after], GHOST, true)
            } else if b == INFINITE {
                ([q, a, b], [o, after, before], GHOST, true)
            } else {
                real = Some(s);
                let t = [self.points[a as usize], self.points[b as usize], p];
                ([a, b, q], [after, before, o], circumcircle(t), false)
            };
            self.triangles[s as usize] = Triangle {
                v,
                n,
                circle,
                ghost,
                alive: true,
                in_cavity: false,
            };
            self.triangles[o as usize].n[back as usize] = s;
        }
        real
    }

    /// The real triangles (none touching the vertex at infinity), each as its three points
    /// counter-clockwise.
    #[cfg(test)]
    pub(crate) fn triangles(&self) -> impl Iterator<Item = [[f64; 2]; 3]> + '_ {
        self.real().map(|t| t.v.map(|v| self.points[v as usize]))
    }

    /// The circumcircles of the real triangles, as (centre, squared radius): spade's
    /// formula, from the triangle's first vertex.
    pub(crate) fn circles(&self) -> impl Iterator<Item = ([f64; 2], f64)> + '_ {
        self.real().map(|t| (t.circle.0, t.circle.1))
    }

    fn real(&self) -> impl Iterator<Item = &Triangle> + '_ {
        self.triangles.iter().filter(|t| t.alive && !t.ghost)
    }

    /// Whether `c` lies in the convex hull of the points (inside or on its boundary): on no
    /// ghost triangle's outer side. False where there is no triangle (collinear points).
    pub(crate) fn in_hull(&self, c: [f64; 2]) -> bool {
        !self.triangles.is_empty()
            && self.triangles.iter().all(|t| {
                !(t.alive && t.ghost)
                    || orient(
                        self.points[t.v[0] as usize],
                        self.points[t.v[1] as usize],
                        c,
                    ) <= 0.0
            })
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn circumcircle(t: [[f64; 2]; 3]) -> ([f64; 2], f64) {
        let (b, c) = (
            [t[1][0] - t[0][0], t[1][1] - t[0][1]],
            [t[2][0] - t[0][0], t[2][1] - t[0][1]],
        );
        let d = 2.0 * (b[0] * c[1] - c[0] * b[1]);
        let (lb, lc) = (b[0] * b[0] + b[1] * b[1], c[0] * c[0] + c[1] * c[1]);
        let x = (lb * c[1] - lc * b[1]) / d;
        let y = (lc * b[0] - lb * c[0]) / d;
        ([x + t[0][0], y + t[0][1]], x * x + y * y)
    }

    /// The hull edges of the ghost triangles (clockwise).
    fn ghost_edges(d: &SmallDelaunay) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        d.triangles
            .iter()
            .filter(|t| t.alive && t.ghost)
            .map(|t| (d.points[t.v[0] as usize], d.points[t.v[1] as usize]))
    }

    /// A deterministic generator of uniform values in [0, 1) (xorshift, seeded).
    pub(super) fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A deterministic scatter in the unit disc.
    fn scatter(n: usize, seed: u64) -> Vec<[f64; 2]> {
        let mut next = uniform(seed);
        (0..n)
            .map(|_| {
                let (r, a) = (next().sqrt() * 0.9, next() * std::f64::consts::TAU);
                [r * a.cos(), r * a.sin()]
            })
            .collect()
    }

    #[test]
    fn the_predicates_signs() {
        let (a, b, c) = ([0.0, 0.0], [1.0, 0.0], [0.0, 1.0]);
        assert!(orient(a, b, c) > 0.0);
        assert!(incircle(coord(a), coord(b), coord(c), coord([0.3, 0.3])) > 0.0);
        assert!(incircle(coord(a), coord(b), coord(c), coord([2.0, 2.0])) < 0.0);
    }

    #[test]
    fn triangles_are_empty_and_tile_the_hull() {
        for seed in 0..50 {
            let points = scatter(24, seed);
            let mut d = SmallDelaunay::default();
            assert!(d.build(points.iter().copied()));
            let mut area = 0.0;
            let mut count = 0;
            for t in d.triangles() {
                assert!(orient(t[0], t[1], t[2]) > 0.0);
                area += orient(t[0], t[1], t[2]) / 2.0;
                count += 1;
                // Empty circumcircle (exactly: no point strictly inside).
                for p in &points {
                    let inside = incircle(coord(t[0]), coord(t[1]), coord(t[2]), coord(*p));
                    assert!(inside <= 0.0, "seed {seed}: {t:?} contains {p:?}");
                }
            }
            // Every Delaunay triangle whose circle lies in the unit disc is there: by brute
            // force over all triples.
            let n = points.len();
            let mut expected = 0;
            for i in 0..n {
                for j in i + 1..n {
                    for k in j + 1..n {
                        let mut t = [points[i], points[j], points[k]];
                        if orient(t[0], t[1], t[2]) < 0.0 {
                            t.swap(1, 2);
                        }
                        let (c, r2) = circumcircle(t);
                        let empty = points.iter().all(|p| {
                            incircle(coord(t[0]), coord(t[1]), coord(t[2]), coord(*p)) <= 0.0
                        });
                        if empty && (c[0] * c[0] + c[1] * c[1]).sqrt() + r2.sqrt() <= 1.0 {
                            expected += 1;
                            assert!(
                                d.triangles().any(|u| {
                                    let mut u = u.to_vec();
                                    let mut v = t.to_vec();
                                    u.sort_by(|a, b| a.partial_cmp(b).unwrap());
                                    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
                                    u == v
                                }),
                                "seed {seed}: missing {t:?}"
                            );
                        }
                    }
                }
            }
            assert!(expected > 0 && count >= expected);
            // The hull's area is at least the triangles' (equal where no hull triangle is
            // missing).
            // The ghost edges close the hull, which the triangles tile.
            let hull_area = -ghost_edges(&d)
                .map(|(a, b)| (a[0] * b[1] - a[1] * b[0]) / 2.0)
                .sum::<f64>();
            assert!(
                (hull_area - area).abs() <= 1e-12 * area,
                "{hull_area} vs {area}"
            );
            for p in &points {
                assert!(d.in_hull(*p));
            }
            assert!(!d.in_hull([0.99, 0.0]) || points.iter().any(|p| p[0] > 0.98));
        }
    }

    /// Checks `d` against brute force over `points`: every triangle counter-clockwise and
    /// empty (exactly), and the triangles tiling the hull that the ghost edges close.
    fn check_empty_and_tiling(d: &SmallDelaunay, points: &[[f64; 2]], what: &str) {
        let mut area = 0.0;
        for t in d.triangles() {
            assert!(orient(t[0], t[1], t[2]) > 0.0, "{what}: {t:?}");
            area += orient(t[0], t[1], t[2]) / 2.0;
            for p in points {
                let inside = incircle(coord(t[0]), coord(t[1]), coord(t[2]), coord(*p));
                assert!(inside <= 0.0, "{what}: {t:?} contains {p:?}");
            }
        }
        let hull_area = -ghost_edges(d)
            .map(|(a, b)| (a[0] * b[1] - a[1] * b[0]) / 2.0)
            .sum::<f64>();
        assert!(
            (hull_area - area).abs() <= 1e-9 * area.abs(),
            "{what}: {hull_area} vs {area}"
        );
        for p in points {
            assert!(d.in_hull(*p), "{what}: {p:?}");
        }
    }

    #[test]
    fn nearest_first_with_points_on_the_hull_and_inside() {
        // Nearest first from the origin, as up-sampling inserts (most points land outside
        // the hull, found through the angular sectors), with points exactly on the hull's
        // edges (a square's sides, inserted after its corners) and points inside it (the
        // walk), and collinear runs through the pole's sectors.
        for seed in 0..40u64 {
            let mut next = uniform(seed);
            let mut pts: Vec<[f64; 2]> = (0..20)
                .map(|_| [next() * 2.0 - 1.0, next() * 2.0 - 1.0])
                .collect();
            // A square, then points on its sides and on a line through it.
            pts.extend([[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]]);
            for i in 0..5 {
                let t = -2.0 + i as f64;
                pts.extend([[t, -2.0], [2.0, t], [t, 0.0]]);
            }
            let by_distance = |a: &[f64; 2], b: &[f64; 2]| {
                (a[0] * a[0] + a[1] * a[1]).total_cmp(&(b[0] * b[0] + b[1] * b[1]))
            };
            let mut sorted = pts.clone();
            sorted.sort_by(by_distance);
            // Nearest first, then (odd seeds) farthest first.
            if seed % 2 == 1 {
                sorted.reverse();
            }
            let mut d = SmallDelaunay::default();
            assert!(d.build(sorted.iter().copied()));
            check_empty_and_tiling(&d, &pts, &format!("seed {seed}"));
            // Every hull point is a vertex: the square's sides are split at their points.
            assert!(d.in_hull([2.0, 2.0]) && !d.in_hull([2.0 + 1e-15, 0.5]));
        }
    }

    #[test]
    fn huge_tiny_and_clustered_coordinates() {
        for scale in [1e-150, 1e-30, 1.0, 1e30, 1e150] {
            for seed in 0..10u64 {
                let mut next = uniform(seed);
                let mut pts: Vec<[f64; 2]> = (0..24)
                    .map(|_| [(next() - 0.5) * scale, (next() - 0.5) * scale])
                    .collect();
                // A cluster of near-duplicates about one point, and an exact duplicate.
                let c = pts[3];
                for i in 0..4 {
                    pts.push([c[0] * (1.0 + f64::EPSILON * i as f64), c[1]]);
                }
                pts.push(c);
                pts.sort_by(|a, b| (a[0].abs() + a[1].abs()).total_cmp(&(b[0].abs() + b[1].abs())));
                let mut d = SmallDelaunay::default();
                assert!(d.build(pts.iter().copied()));
                if scale < 1e100 {
                    // Within range of the squares that the emptiness check computes.
                    check_empty_and_tiling(&d, &pts, &format!("scale {scale}, seed {seed}"));
                } else {
                    assert!(d.triangles().count() > 0);
                }
            }
        }
    }

    #[test]
    fn grids_duplicates_and_lines() {
        // A square grid: every cell's four corners are co-circular.
        let grid: Vec<[f64; 2]> = (0..25)
            .map(|i| [(i % 5) as f64 * 0.2 - 0.4, (i / 5) as f64 * 0.2 - 0.4])
            .collect();
        let mut d = SmallDelaunay::default();
        assert!(d.build(grid.iter().chain(&grid).copied()));
        assert_eq!(d.triangles().count(), 32);
        assert_eq!(d.points.len(), 1 + 25, "duplicates are skipped");
        assert_eq!(ghost_edges(&d).count(), 16);
        assert!(d.in_hull([0.4, 0.0]) && !d.in_hull([0.41, 0.0]));
        // Collinear points: no triangle, no hull.
        assert!(d.build((0..5).map(|i| [i as f64 * 0.1, 0.0])));
        assert_eq!(d.triangles().count(), 0);
        assert!(!d.in_hull([0.1, 0.0]));
        assert!(!d.build([[f64::NAN, 0.0]]));
    }
}
#[cfg(test)]
mod against_spade {
    use super::*;
    use spade::{DelaunayTriangulation, Point2, Triangulation};

    #[test]
    fn same_qualifying_circles_as_spade() {
        for seed in 0..200u64 {
            let mut next = tests::uniform(seed);
            // Scattered points, and (odd seeds) a grid jittered by 10⁻¹³, nearly co-circular
            // by fours, where the exact predicates decide every diagonal.
            let mut pts: Vec<[f64; 2]> = if seed % 2 == 0 {
                (0..24)
                    .map(|_| [next() * 1.4 - 0.7, next() * 1.4 - 0.7])
                    .collect()
            } else {
                (0..25)
                    .map(|i| {
                        let (x, y) = ((i % 5) as f64 * 0.3 - 0.6, (i / 5) as f64 * 0.3 - 0.6);
                        [x + 1e-13 * (next() - 0.5), y + 1e-13 * (next() - 0.5)]
                    })
                    .collect()
            };
            pts.sort_by(|a, b| (a[0] * a[0] + a[1] * a[1]).total_cmp(&(b[0] * b[0] + b[1] * b[1])));
            let mut tri: DelaunayTriangulation<Point2<f64>> = DelaunayTriangulation::new();
            for p in &pts {
                tri.insert(Point2::new(p[0], p[1])).unwrap();
            }
            let key = |mut t: Vec<[f64; 2]>| {
                t.sort_by(|a, b| a.partial_cmp(b).unwrap());
                t
            };
            let mut theirs: Vec<Vec<[f64; 2]>> = tri
                .inner_faces()
                .map(|f| key(f.positions().iter().map(|p| [p.x, p.y]).collect()))
                .collect();
            let mut d = SmallDelaunay::default();
            assert!(d.build(pts.iter().copied()));
            let mut ours: Vec<Vec<[f64; 2]>> = d.triangles().map(|t| key(t.to_vec())).collect();
            // And the same hull.
            for f in tri.inner_faces() {
                let (c, _) = f.circumcircle();
                let outside = matches!(
                    tri.locate(c),
                    spade::PositionInTriangulation::OutsideOfConvexHull(_)
                );
                assert_eq!(d.in_hull([c.x, c.y]), !outside, "seed {seed}");
            }
            theirs.sort_by(|a, b| a.partial_cmp(b).unwrap());
            ours.sort_by(|a, b| a.partial_cmp(b).unwrap());
            assert_eq!(theirs, ours, "seed {seed}");
        }
    }
}
