//! The bounding-sphere hierarchy of QSplat, as in section 2.5.1, over the points' MLS
//! patches: [`SurfaceTree::build`] projects every point with pss-mls's batch path, keeps
//! each point's local model as a leaf [`Patch`], and arranges the leaves in a binary tree
//! of bounding spheres with normal cones, colours and the analysis scalars.

use glam::Vec3;
use pss_core::prelude::KdTreeIndex;
use pss_core::{Point3, PointCloud, SpatialIndex, Vector3};
use pss_mls::normals::{DEFAULT_ORIENTATION_NEIGHBOURS, orient_normals};
use pss_mls::{
    Degree, FixedPlane, Gaussian, MlsError, MlsSurface, Projection, ThesisSolver, default_radius,
};
use rayon::prelude::*;

use crate::RenderError;
use crate::patch::{GridLevel, Patch, Pyramid};

/// How the local plane of each point is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solver {
    /// The thesis's non-linear minimisation ([`ThesisSolver`]).
    Thesis,
    /// The plane through the point itself ([`FixedPlane`]), the fast trade-off.
    Fixed,
}

/// Options of [`SurfaceTree::build`].
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    /// The Gaussian weight's h; `None` for pss-mls's default from the data
    /// ([`pss_mls::default_radius`]: a neglect radius of 3.6 mean spacings).
    pub h: Option<f64>,
    /// The polynomial degree, 0 to 4.
    pub degree: usize,
    /// How the support plane is found.
    pub solver: Solver,
    /// The radius of the ball around q whose points define the patch extent (Figure
    /// 2.10), in units of h. The thesis uses h itself (1.0).
    pub extent_factor: f64,
    /// A per-point scalar for [`crate::Mode::Error`], one per input point.
    pub scalar: Option<Vec<f64>>,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            h: None,
            degree: 2,
            solver: Solver::Thesis,
            extent_factor: 1.0,
            scalar: None,
        }
    }
}

/// A leaf of the hierarchy: one representation point's patch and what it is drawn with.
#[derive(Debug)]
pub struct Leaf {
    /// The index of the point in the input cloud.
    pub source: u32,
    /// The projected point P(r).
    pub point: Vec3,
    /// The unit MLS surface normal at P(r), oriented.
    pub normal: Vec3,
    /// The local model.
    pub patch: Patch,
    /// The point's colour (linear RGB); black where the cloud has none
    /// ([`SurfaceTree::has_colors`]), and the lighting's base colour is drawn instead.
    pub color: [f32; 3],
    /// The MLS mean curvature at P(r), oriented with the normal.
    pub curvature: f32,
    /// The per-point scalar of [`BuildOptions::scalar`], 0 without one.
    pub scalar: f32,
    /// Whether the leaf sits on a feature thinner than h, such as the bunny's ear in a
    /// sparse sampling: the input points within the extent's ball lie on both sides of the
    /// patch by more than h/20 (the MLS surface has merged the feature's two sides
    /// into one sheet, which is then seen from both sides), or one of their normals is
    /// opposite to this one's (more than 107° away: orientation by propagation was
    /// ambiguous there). Such a leaf is never back-face culled, so that it cannot leave a
    /// hole.
    pub two_sided: bool,
    /// The cached grids of the patch.
    pub pyramid: Pyramid,
}

impl Leaf {
    /// Level `k` of the patch's pyramid, evaluated now if it is not yet.
    pub fn grid(&self, k: usize) -> &GridLevel {
        self.pyramid.level(&self.patch, k)
    }
}

/// What a node is: an inner node with two children, or a leaf.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeKind {
    /// Children, as indices into [`SurfaceTree::nodes`].
    Inner(u32, u32),
    /// A leaf, as an index into [`SurfaceTree::leaves`].
    Leaf(u32),
}

/// A node of the bounding-sphere hierarchy (section 2.5.1): a sphere bounding everything
/// below, a cone holding every normal below, and averages of the colour and scalars below.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node {
    /// The sphere's centre.
    pub center: Vec3,
    /// The sphere's radius.
    pub radius: f32,
    /// The normal cone's axis, unit length.
    pub cone_axis: Vec3,
    /// The cone's half angle in radians; π or more when it holds every direction.
    pub cone_angle: f32,
    /// The mean colour below.
    pub color: [f32; 3],
    /// The mean curvature below.
    pub curvature: f32,
    /// The mean scalar below.
    pub scalar: f32,
    /// Children or leaf.
    pub kind: NodeKind,
}

impl Node {
    /// Whether every point of the node faces away from an eye at `eye` (hierarchical
    /// back-face culling, Kumar et al.): the angle between the cone's axis and the direction
    /// from the centre to the eye exceeds 90° plus the cone's half angle plus the angle the
    /// sphere subtends from the eye.
    pub fn faces_away(&self, eye: Vec3) -> bool {
        if self.cone_angle >= std::f32::consts::FRAC_PI_2 {
            return false;
        }
        let to_eye = eye - self.center;
        let d = to_eye.length();
        if d <= self.radius {
            return false;
        }
        let spread = (self.radius / d).asin();
        let angle = (self.cone_axis.dot(to_eye) / d).clamp(-1.0, 1.0).acos();
        angle > std::f32::consts::FRAC_PI_2 + self.cone_angle + spread
    }
}

/// The renderable model of a point set: the leaves (one per point the MLS operator could
/// project) and the bounding-sphere hierarchy above them, root first.
#[derive(Debug)]
pub struct SurfaceTree {
    /// The nodes, the root at index 0, each parent before its children.
    pub nodes: Vec<Node>,
    /// The leaves.
    pub leaves: Vec<Leaf>,
    /// The weight's h.
    pub h: f64,
    /// Points whose projection failed (left out of the tree).
    pub failed: usize,
    /// The range of leaf mean curvatures that [`crate::Mode::Curvature`] maps to colours.
    pub curvature_range: (f32, f32),
    /// The range of scalars that [`crate::Mode::Error`] maps to colours.
    pub scalar_range: (f32, f32),
    /// Whether the cloud had per-point colours.
    pub has_colors: bool,
    /// The input's bounding box (min, max).
    pub bounds: (Vec3, Vec3),
}

/// Neighbours whose normals' cosine with a leaf's is below this (107°) make the leaf
/// [`Leaf::two_sided`].
const THIN_FEATURE_COSINE: f32 = -0.3;

/// Input points this far (in units of h) on both sides of a patch make its leaf
/// [`Leaf::two_sided`].
const THIN_FEATURE_HEIGHT: f64 = 0.05;

/// Whether the points `found` lie farther than `height` on both sides of the patch of `p`.
fn straddles(
    p: &Projection<f64>,
    points: &[Point3<f64>],
    found: &[pss_core::Neighbour<f64>],
    height: f64,
) -> bool {
    let (mut above, mut below) = (false, false);
    for n in found {
        let l = p.frame.to_local(&points[n.index]);
        let offset = l.z - p.polynomial.value(l.x, l.y);
        above |= offset > height;
        below |= offset < -height;
    }
    above && below
}

/// Converts an `f64` point to `f32`.
fn v3(p: &Vector3<f64>) -> Vec3 {
    Vec3::new(p.x as f32, p.y as f32, p.z as f32)
}

impl SurfaceTree {
    /// Builds the tree of `cloud`'s points: projects each with the MLS operator
    /// (`project_all`, in parallel), orients the normals (along the cloud's normals where it
    /// has them, else by pss-mls's MST propagation), computes each patch's extent (Figure
    /// 2.10), bounds each leaf's patch by a sphere and a normal cone sampled on a 9 × 9
    /// grid, and splits the leaves at the median of their bounding box's longest axis down
    /// to single leaves.
    ///
    /// Fails on an empty cloud, one the MLS surface cannot be defined on (too few distinct
    /// points) or where no point projects, and on a scalar of the wrong length or with a
    /// non-finite value.
    pub fn build(cloud: &PointCloud<f64>, options: &BuildOptions) -> Result<Self, RenderError> {
        let points = cloud.positions();
        if points.is_empty() {
            return Err(RenderError::Empty("the point cloud has no points"));
        }
        if let Some(s) = &options.scalar {
            if s.len() != points.len() {
                return Err(RenderError::LengthMismatch {
                    what: "the scalar",
                    got: s.len(),
                    expected: points.len(),
                });
            }
            if let Some(i) = s.iter().position(|x| !x.is_finite()) {
                return Err(RenderError::NonFinite {
                    what: "scalar",
                    index: i,
                });
            }
        }
        if !(options.extent_factor > 0.0 && options.extent_factor.is_finite()) {
            return Err(RenderError::InvalidParameter {
                name: "extent factor",
                value: options.extent_factor.to_string(),
                reason: "must be positive and finite",
            });
        }
        let index = KdTreeIndex::new(points);
        let weight = match options.h {
            Some(h) => Gaussian::new(h)?,
            None => Gaussian::from_radius(default_radius(points, &index)?)?,
        };
        let h = pss_mls::Weight::h(&weight);
        let degree = Degree::new(options.degree)?;
        let normals = cloud.normals();
        let mut projections = match options.solver {
            Solver::Thesis => {
                MlsSurface::new(points, &index, weight, ThesisSolver::default(), degree)?
                    .project_all(points, normals)?
            }
            Solver::Fixed => MlsSurface::new(points, &index, weight, FixedPlane, degree)?
                .project_all(points, normals)?,
        };
        orient(points, normals, &mut projections)?;
        let failed = projections.iter().filter(|p| p.is_err()).count();
        let extent_radius = h * options.extent_factor;
        let colors = cloud.colors();
        let normals_of: Vec<Option<Vec3>> = projections
            .iter()
            .map(|p| p.as_ref().ok().map(|p| v3(&p.normal)))
            .collect();
        let leaves: Vec<Leaf> = projections
            .par_iter()
            .enumerate()
            .filter_map(|(i, p)| p.as_ref().ok().map(|p| (i, p)))
            .map_init(Vec::new, |found, (i, p)| {
                let patch = patch_of(p, points, &index, extent_radius, found);
                let normal = v3(&p.normal);
                let two_sided = straddles(p, points, found, THIN_FEATURE_HEIGHT * h)
                    || found.iter().any(|n| {
                        normals_of[n.index].is_some_and(|m| m.dot(normal) < THIN_FEATURE_COSINE)
                    });
                let color = colors.map_or([0.0; 3], |c| {
                    c[i].map(|x| srgb_to_linear(f32::from(x) / 255.0))
                });
                Leaf {
                    source: i as u32,
                    point: v3(&p.point.coords),
                    normal,
                    patch,
                    color,
                    curvature: p.curvature.mean as f32,
                    scalar: options.scalar.as_ref().map_or(0.0, |s| s[i] as f32),
                    two_sided,
                    pyramid: Pyramid::default(),
                }
            })
            .collect();
        if leaves.is_empty() {
            return Err(RenderError::Empty("no point projects onto the MLS surface"));
        }
        let bounds = leaves.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), l| (lo.min(l.point), hi.max(l.point)),
        );
        let curvature_range =
            crate::colormap::robust_range(leaves.iter().map(|l| l.curvature), 0.9)
                .unwrap_or((0.0, 0.0));
        let scalar_range = crate::colormap::robust_range(leaves.iter().map(|l| l.scalar), 0.98)
            .unwrap_or((0.0, 0.0));
        let bounds_of_leaves: Vec<LeafBound> = leaves.par_iter().map(leaf_bound).collect();
        let mut nodes = Vec::with_capacity(2 * leaves.len());
        let mut order: Vec<u32> = (0..leaves.len() as u32).collect();
        build_nodes(&mut nodes, &mut order, &leaves, &bounds_of_leaves);
        Ok(SurfaceTree {
            nodes,
            leaves,
            h,
            failed,
            curvature_range,
            scalar_range,
            has_colors: colors.is_some(),
            bounds,
        })
    }

    /// Bytes held by the tree (nodes, leaves and evaluated grid levels).
    pub fn heap_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node>()
            + self.leaves.capacity() * std::mem::size_of::<Leaf>()
            + self
                .leaves
                .iter()
                .map(|l| l.pyramid.heap_bytes())
                .sum::<usize>()
    }

    /// The depth of the tree (a single leaf has depth 1).
    pub fn depth(&self) -> usize {
        fn depth(nodes: &[Node], i: usize) -> usize {
            match nodes[i].kind {
                NodeKind::Leaf(_) => 1,
                NodeKind::Inner(a, b) => 1 + depth(nodes, a as usize).max(depth(nodes, b as usize)),
            }
        }
        depth(&self.nodes, 0)
    }
}

/// Linear RGB from an sRGB component in [0, 1].
fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Orients the projections' normals (frame and polynomial with them): along the cloud's
/// own normals where it has them, else by Hoppe's MST propagation (pss-mls).
fn orient(
    points: &[Point3<f64>],
    given: Option<&[Vector3<f64>]>,
    projections: &mut [Result<Projection<f64>, MlsError>],
) -> Result<(), RenderError> {
    let wanted: Vec<Vector3<f64>> = match given {
        Some(g) => g.to_vec(),
        None => {
            let positions: Vec<Point3<f64>> = projections
                .iter()
                .zip(points)
                .map(|(p, r)| p.as_ref().map_or(*r, |p| p.point))
                .collect();
            if projections.iter().all(Result::is_err) {
                return Err(RenderError::Empty("no point projects onto the MLS surface"));
            }
            let index = KdTreeIndex::new(&positions);
            let unoriented: Vec<Option<Vector3<f64>>> = projections
                .iter()
                .map(|p| p.as_ref().ok().map(|p| p.normal))
                .collect();
            orient_normals(
                &positions,
                &index,
                &unoriented,
                DEFAULT_ORIENTATION_NEIGHBOURS,
            )?
            .normals
        }
    };
    for (p, w) in projections.iter_mut().zip(&wanted) {
        if let Ok(p) = p
            && p.normal.dot(w) < 0.0
        {
            p.normal = -p.normal;
            p.frame.normal = -p.frame.normal;
            for c in p.polynomial.coefficients.iter_mut() {
                *c = -*c;
            }
            p.curvature.mean = -p.curvature.mean;
        }
    }
    Ok(())
}

/// The patch of a projection: its frame and polynomial in `f32`, and the extent of Figure
/// 2.10, the largest (u, v) norm of the points within `radius` of q projected onto the
/// plane (at least a tenth of `radius`, so that an isolated point still shows).
fn patch_of(
    p: &Projection<f64>,
    points: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    radius: f64,
    found: &mut Vec<pss_core::Neighbour<f64>>,
) -> Patch {
    let f = &p.frame;
    index.radius(&f.origin, radius, found);
    let extent = found
        .iter()
        .map(|n| {
            let d = points[n.index] - f.origin;
            (f.u.dot(&d).powi(2) + f.v.dot(&d).powi(2)).sqrt()
        })
        .fold(0.1 * radius, f64::max);
    Patch {
        origin: v3(&f.origin.coords),
        u: v3(&f.u),
        v: v3(&f.v),
        normal: v3(&f.normal),
        polynomial: p.polynomial.cast(),
        extent: extent as f32,
    }
}

/// A leaf's bounding sphere and normal cone.
struct LeafBound {
    center: Vec3,
    radius: f32,
    axis: Vec3,
    angle: f32,
}

/// Samples of the patch on a 9 × 9 grid over its extent's square: the sphere around P(r)
/// holding them (5% wider, for the surface between samples), and the cone around the
/// normal at P(r) holding their normals (2° wider).
fn leaf_bound(leaf: &Leaf) -> LeafBound {
    let patch = &leaf.patch;
    let (mut radius, mut cos_min) = (0f32, 1f32);
    let e = patch.extent;
    for j in 0..9 {
        for i in 0..9 {
            let (x, y) = (-e + e * 0.25 * i as f32, -e + e * 0.25 * j as f32);
            let (p, n) = patch.evaluate(x, y);
            radius = radius.max((p - leaf.point).length());
            cos_min = cos_min.min(n.dot(leaf.normal));
        }
    }
    let angle = if leaf.two_sided {
        std::f32::consts::PI
    } else {
        cos_min.clamp(-1.0, 1.0).acos() + 2f32.to_radians()
    };
    LeafBound {
        center: leaf.point,
        radius: radius * 1.05,
        axis: leaf.normal,
        angle,
    }
}

/// The smallest sphere holding two spheres.
fn merge_spheres(c1: Vec3, r1: f32, c2: Vec3, r2: f32) -> (Vec3, f32) {
    let d = (c2 - c1).length();
    if d + r2 <= r1 {
        return (c1, r1);
    }
    if d + r1 <= r2 {
        return (c2, r2);
    }
    let r = 0.5 * (d + r1 + r2);
    (c1 + (c2 - c1) * ((r - r1) / d), r)
}

/// A cone holding two cones: around the normalised sum of the axes, wide enough for both.
fn merge_cones(a1: Vec3, h1: f32, a2: Vec3, h2: f32) -> (Vec3, f32) {
    let Some(axis) = (a1 + a2).try_normalize() else {
        return (a1, std::f32::consts::PI);
    };
    let angle = |a: Vec3| axis.dot(a).clamp(-1.0, 1.0).acos();
    (axis, (angle(a1) + h1).max(angle(a2) + h2))
}

/// Builds the subtree of the leaves `order` into `nodes` (the subtree's root first) and
/// returns its root's index.
fn build_nodes(
    nodes: &mut Vec<Node>,
    order: &mut [u32],
    leaves: &[Leaf],
    bounds: &[LeafBound],
) -> u32 {
    let at = nodes.len() as u32;
    if let [only] = order {
        let (l, b) = (&leaves[*only as usize], &bounds[*only as usize]);
        nodes.push(Node {
            center: b.center,
            radius: b.radius,
            cone_axis: b.axis,
            cone_angle: b.angle,
            color: l.color,
            curvature: l.curvature,
            scalar: l.scalar,
            kind: NodeKind::Leaf(*only),
        });
        return at;
    }
    let (lo, hi) = order.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &i| {
            (
                lo.min(bounds[i as usize].center),
                hi.max(bounds[i as usize].center),
            )
        },
    );
    let extent = hi - lo;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| {
        let (pa, pb) = (
            bounds[a as usize].center[axis],
            bounds[b as usize].center[axis],
        );
        pa.total_cmp(&pb).then(a.cmp(&b))
    });
    // A placeholder, filled once the children are built.
    nodes.push(nodes_placeholder());
    let (left, right) = order.split_at_mut(mid);
    let a = build_nodes(nodes, left, leaves, bounds);
    let b = build_nodes(nodes, right, leaves, bounds);
    let (na, nb) = (nodes[a as usize], nodes[b as usize]);
    let (center, radius) = merge_spheres(na.center, na.radius, nb.center, nb.radius);
    let (cone_axis, cone_angle) =
        merge_cones(na.cone_axis, na.cone_angle, nb.cone_axis, nb.cone_angle);
    let (wa, wb) = (left.len() as f32, right.len() as f32);
    let mix = |x: f32, y: f32| (x * wa + y * wb) / (wa + wb);
    nodes[at as usize] = Node {
        center,
        radius,
        cone_axis,
        cone_angle,
        color: [
            mix(na.color[0], nb.color[0]),
            mix(na.color[1], nb.color[1]),
            mix(na.color[2], nb.color[2]),
        ],
        curvature: mix(na.curvature, nb.curvature),
        scalar: mix(na.scalar, nb.scalar),
        kind: NodeKind::Inner(a, b),
    };
    at
}

/// A node overwritten before use.
fn nodes_placeholder() -> Node {
    Node {
        center: Vec3::ZERO,
        radius: 0.0,
        cone_axis: Vec3::Z,
        cone_angle: 0.0,
        color: [0.0; 3],
        curvature: 0.0,
        scalar: 0.0,
        kind: NodeKind::Leaf(0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a sphere of radius `r` by a Fibonacci lattice.
    pub(crate) fn sphere(n: usize, r: f64) -> PointCloud<f64> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let points = (0..n)
            .map(|i| {
                let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let s = (1.0 - y * y).sqrt();
                let t = golden * i as f64;
                Point3::new(r * s * t.cos(), r * y, r * s * t.sin())
            })
            .collect();
        PointCloud::new(points).unwrap()
    }

    #[test]
    fn the_tree_bounds_every_leaf_and_orients_normals_outwards() {
        let tree = SurfaceTree::build(&sphere(800, 1.0), &BuildOptions::default()).unwrap();
        assert_eq!(tree.leaves.len(), 800);
        assert_eq!(tree.nodes.len(), 2 * 800 - 1);
        assert!(tree.depth() <= 12);
        for leaf in &tree.leaves {
            assert!(leaf.normal.dot(leaf.point) > 0.99, "{:?}", leaf.normal);
            assert!((leaf.point.length() - 1.0).abs() < 1e-3);
            // Mean curvature of the unit sphere with outward normals: 1.
            assert!((leaf.curvature - 1.0).abs() < 0.05, "{}", leaf.curvature);
            assert!(leaf.patch.extent > 0.0);
            assert!(!leaf.two_sided);
        }
        // Every node's sphere holds its children's.
        for node in &tree.nodes {
            if let NodeKind::Inner(a, b) = node.kind {
                for c in [a, b] {
                    let c = &tree.nodes[c as usize];
                    assert!((c.center - node.center).length() + c.radius <= node.radius * 1.0001);
                }
            }
        }
        // The root's cone holds every direction: no back-face culling of the whole sphere.
        assert!(!tree.nodes[0].faces_away(Vec3::new(0.0, 0.0, 5.0)));
    }

    #[test]
    fn leaves_of_a_sheet_thinner_than_h_are_two_sided() {
        // Two parallel planes 0.02 apart with spacing 0.05 (h about 0.07): each point's
        // ball holds points of the other sheet, whose normals point the other way.
        let mut points = Vec::new();
        for i in 0..30 {
            for j in 0..30 {
                let (x, y) = (i as f64 * 0.05, j as f64 * 0.05);
                points.push(Point3::new(x, y, 0.0));
                points.push(Point3::new(x + 0.025, y + 0.025, 0.02));
            }
        }
        let mut normals = Vec::new();
        for _ in 0..900 {
            normals.push(Vector3::new(0.0, 0.0, -1.0));
            normals.push(Vector3::new(0.0, 0.0, 1.0));
        }
        let mut cloud = PointCloud::new(points).unwrap();
        cloud.set_normals(Some(normals)).unwrap();
        let tree = SurfaceTree::build(&cloud, &BuildOptions::default()).unwrap();
        let two_sided = tree.leaves.iter().filter(|l| l.two_sided).count();
        assert!(
            two_sided > tree.leaves.len() / 2,
            "{two_sided} of {}",
            tree.leaves.len()
        );
    }

    #[test]
    fn back_facing_nodes_are_found() {
        let node = Node {
            center: Vec3::ZERO,
            radius: 0.1,
            cone_axis: Vec3::Z,
            cone_angle: 0.2,
            ..nodes_placeholder()
        };
        assert!(node.faces_away(Vec3::new(0.0, 0.0, -5.0)));
        assert!(!node.faces_away(Vec3::new(0.0, 0.0, 5.0)));
        // Seen edge-on: kept.
        assert!(!node.faces_away(Vec3::new(5.0, 0.0, 0.0)));
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let empty = PointCloud::<f64>::new(vec![]).unwrap();
        assert!(matches!(
            SurfaceTree::build(&empty, &BuildOptions::default()),
            Err(RenderError::Empty(_))
        ));
        let same = PointCloud::new(vec![Point3::new(1.0, 1.0, 1.0); 10]).unwrap();
        assert!(SurfaceTree::build(&same, &BuildOptions::default()).is_err());
        let options = BuildOptions {
            scalar: Some(vec![0.0; 3]),
            ..BuildOptions::default()
        };
        assert!(matches!(
            SurfaceTree::build(&sphere(50, 1.0), &options),
            Err(RenderError::LengthMismatch { .. })
        ));
        let options = BuildOptions {
            degree: 9,
            ..BuildOptions::default()
        };
        assert!(SurfaceTree::build(&sphere(50, 1.0), &options).is_err());
    }
}
