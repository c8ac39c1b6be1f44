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
    fn is_ghost(&self) -> bool {
        self.v.contains(&INFINITE)
    }
}

/// A Delaunay triangulation, built by [`SmallDelaunay::build`].
#[derive(Clone, Debug, Default)]
pub(crate) struct SmallDelaunay {
    /// An unused slot for the vertex at infinity, then the points inserted.
    points: Vec<[f64; 2]>,
    triangles: Vec<Triangle>,
    /// Whether each triangle is part of the triangulation (false once a cavity took it).
    alive: Vec<bool>,
    /// Slots of dead triangles, for reuse.
    free: Vec<u32>,
    /// The cavity of the insertion in progress, and its marks (by triangle).
    cavity: Vec<u32>,
    in_cavity: Vec<bool>,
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
}

fn coord(p: [f64; 2]) -> Coord<f64> {
    Coord { x: p[0], y: p[1] }
}

/// Positive where `a, b, c` turn counter-clockwise (exact sign).
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    orient2d(coord(a), coord(b), coord(c))
}

impl SmallDelaunay {
    /// Triangulates `points`, inserted in the given order (each next to the one before is
    /// fastest); a point equal to one before it is skipped. False when a point is not finite.
    pub(crate) fn build(&mut self, points: impl IntoIterator<Item = [f64; 2]>) -> bool {
        self.points.clear();
        self.points.push([f64::NAN; 2]);
        self.triangles.clear();
        self.alive.clear();
        self.free.clear();
        self.in_cavity.clear();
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
            Triangle {
                v: [1, 2, 3],
                n: [1, 2, 3],
                circle: circumcircle([a, b, c]),
            },
            Triangle {
                v: [3, 2, INFINITE],
                n: [3, 2, 0],
                circle: GHOST,
            },
            Triangle {
                v: [1, 3, INFINITE],
                n: [1, 3, 0],
                circle: GHOST,
            },
            Triangle {
                v: [2, 1, INFINITE],
                n: [2, 1, 0],
                circle: GHOST,
            },
        ]);
        self.alive.extend([true; 4]);
        self.in_cavity.resize(4, false);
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

    /// The vertices of triangle `t`'s edge opposite its vertex `i`, in its order.
    fn edge(&self, t: u32, i: usize) -> (u32, u32) {
        let v = self.triangles[t as usize].v;
        (v[(i + 1) % 3], v[(i + 2) % 3])
    }

    /// A triangle whose closure contains `p`, or a ghost triangle whose edge `p` lies
    /// strictly outside, walking from the real triangle `start`.
    fn locate(&self, p: [f64; 2], start: u32) -> u32 {
        let usable = |t: u32| self.alive[t as usize] && !self.triangles[t as usize].is_ghost();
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
            if tri.is_ghost() {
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
            .find(|&t| self.alive[t as usize] && self.conflicts(t, p))
            .unwrap_or(start)
    }

    /// Whether `p` conflicts with triangle `t`: lies strictly inside its circumcircle, or,
    /// for a ghost, strictly outside its edge or on the edge strictly between its ends.
    fn conflicts(&self, t: u32, p: [f64; 2]) -> bool {
        let tri = &self.triangles[t as usize];
        if tri.is_ghost() {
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

    /// Inserts `p`, walking from the real triangle `start`; returns a real triangle of the
    /// new vertex, or `None` for a duplicate.
    fn insert(&mut self, p: [f64; 2], start: u32) -> Option<u32> {
        let t = self.locate(p, start);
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
        self.in_cavity[t as usize] = true;
        // The cavity, by a search from t; its boundary edges (a, b, the triangle beyond, and
        // the slot of that triangle's edge (b, a)) as they are met.
        let mut k = 0;
        while k < self.cavity.len() {
            let c = self.cavity[k];
            k += 1;
            for i in 0..3 {
                let o = self.triangles[c as usize].n[i];
                if self.in_cavity[o as usize] {
                    continue;
                }
                if self.conflicts(o, p) {
                    self.in_cavity[o as usize] = true;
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
        for &c in &self.cavity {
            self.in_cavity[c as usize] = false;
            self.alive[c as usize] = false;
            self.free.push(c);
        }
        let q = self.points.len() as u32;
        self.points.push(p);
        if self.starts.len() < self.points.len() {
            self.starts.resize(self.points.len(), NONE);
            self.ends.resize(self.points.len(), NONE);
        }
        self.slots.clear();
        for j in 0..self.boundary.len() {
            let slot = self.free.pop().unwrap_or_else(|| {
                self.triangles.push(Triangle {
                    v: [NONE; 3],
                    n: [NONE; 3],
                    circle: GHOST,
                });
                self.alive.push(false);
                self.in_cavity.push(false);
                (self.triangles.len() - 1) as u32
            });
            self.slots.push(slot);
            let (a, b, _, _) = self.boundary[j];
            self.starts[a as usize] = slot;
            self.ends[b as usize] = slot;
        }
        let mut real = None;
        for (j, &(a, b, o, back)) in self.boundary.iter().enumerate() {
            let s = self.slots[j];
            // (a, b, q), rotated to (b, q, a) or (q, a, b) where a or b is the vertex at
            // infinity, so that a ghost lists its hull edge first. Across (b, q) lies the new
            // triangle whose boundary edge starts at b, across (q, a) the one whose boundary
            // edge ends at a (the boundary is one cycle).
            let (after, before) = (self.starts[b as usize], self.ends[a as usize]);
            let (v, n, circle) = if a == INFINITE {
                ([b, q, a], [before, o, after], GHOST)
            } else if b == INFINITE {
                ([q, a, b], [o, after, before], GHOST)
            } else {
                real = Some(s);
                let t = [self.points[a as usize], self.points[b as usize], p];
                ([a, b, q], [after, before, o], circumcircle(t))
            };
            self.triangles[s as usize] = Triangle { v, n, circle };
            self.alive[s as usize] = true;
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
        self.triangles
            .iter()
            .zip(&self.alive)
            .filter(|(t, alive)| **alive && !t.is_ghost())
            .map(|(t, _)| t)
    }

    /// Whether `c` lies in the convex hull of the points (inside or on its boundary): on no
    /// ghost triangle's outer side. False where there is no triangle (collinear points).
    pub(crate) fn in_hull(&self, c: [f64; 2]) -> bool {
        !self.triangles.is_empty()
            && self.triangles.iter().zip(&self.alive).all(|(t, alive)| {
                !(*alive && t.is_ghost())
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
            .zip(&d.alive)
            .filter(|(t, alive)| **alive && t.is_ghost())
            .map(|(t, _)| (d.points[t.v[0] as usize], d.points[t.v[1] as usize]))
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
