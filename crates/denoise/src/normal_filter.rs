//! Normal filtering: the descendants of the thesis's filter (section 4.2), which filter the
//! *face normals* first and then move the vertices to fit them.
//!
//! The thesis's filter has three parts: a normal field (the vertex normals of section 4.2.2),
//! a filter over it (the bilateral weights of Eq. 4.2 over the offsets to the tangent plane)
//! and a vertex update (Eq. 4.1, a move along the normal). The two filters here keep that
//! shape, with the field over the faces:
//!
//! - the normal field: the unit face normals `n_f`, the face areas `A_f` and the face
//!   centroids `c_f` of the current positions ([`FaceField`]);
//! - a filter over it ([`NormalFilter`]): [`BilateralNormals`], the bilateral normal filter
//!   of Zheng, Fu, Au and Tai 2011 (*Bilateral normal filtering for mesh denoising*, IEEE
//!   TVCG 17(10), its local iterative scheme), and [`GuidedNormals`], the guided
//!   normal filter of Zhang, Deng, Zhang, Bouaziz and Liu 2015 (*Guided mesh normal
//!   filtering*, Pacific Graphics: the patch consistency, the guidance and the joint
//!   bilateral filter);
//! - a vertex update ([`NormalFilteringDenoiser`]): the iterative least-squares fit of the
//!   vertices to the filtered normals of Sun, Rosin, Martin and Langbein 2007 (*Fast and
//!   effective feature-preserving mesh denoising*, its vertex update, which Zheng et al. also
//!   use),
//!   followed, on a closed mesh, by the thesis's volume restoration (section 4.2.3,
//!   [`crate::volume`]).
//!
//! A face's neighbourhood is the faces that share a vertex with it, the face itself among
//! them ([`FaceGraph`]); Zheng et al. use the same, Zhang et al. a geometric radius of about
//! two centroid spacings, which on a regular mesh is the same set.
//!
//! The paper's formulas are written out where they are implemented (equation numbers are not
//! cited: they were not checked against the published versions here).
//!
//! Every per-face and per-vertex step is a Jacobi map over the previous step's values, and
//! every sum runs in a fixed order (a ring's faces in ascending index of the graph's
//! renumbering, which depends on the connectivity only), so the result is the same bits at
//! any thread count.

use pss_core::batch_exp::exp_neg_in_place;

use crate::kernel::BATCH;
use pss_core::mesh::{FaceId, HalfEdgeMesh};
use pss_core::{Point3, Real, Vector3};
use rayon::prelude::*;

use crate::error::{DenoiseError, positive};
use crate::params::greater;
use crate::smoother::{Smoother, check_finite};
use crate::volume::restore_volume;

/// The face connectivity the normal filters need, built once per mesh: each face's corners,
/// the faces that share a vertex with it (itself included, ascending), the faces across its
/// three edges, and the faces around each vertex.
#[derive(Clone, Debug)]
pub struct FaceGraph {
    /// `order[k]` is the mesh face stored at index `k`.
    order: Vec<u32>,
    triangles: Vec<[u32; 3]>,
    ring_start: Vec<u32>,
    ring: Vec<u32>,
    /// The face across each edge `(c_k, c_{k+1})`, or [`NO_FACE`] on a border.
    across: Vec<[u32; 3]>,
    vertex_start: Vec<u32>,
    vertex_faces: Vec<u32>,
    /// The inner edges of every ring, as pairs of positions within the ring (the faces on
    /// either side, lower face first), for the guided filter's `R(P)`; rows by `inner_start`.
    inner_start: Vec<u32>,
    inner: Vec<[u16; 2]>,
}

/// The rings of a chunk of faces, as [`FaceGraph::new`] builds them: the ring entries, the
/// end of each face's row, the inner-edge pairs and the end of each face's pairs.
type RingRows = (Vec<u32>, Vec<u32>, Vec<[u16; 2]>, Vec<u32>);

/// [`FaceGraph`]'s marker for "no face across this edge".
const NO_FACE: u32 = u32::MAX;

impl FaceGraph {
    /// The graph of `mesh`'s faces.
    ///
    /// The faces are renumbered in breadth-first order over their edges (per connected
    /// component, each started at its lowest-numbered face), so that the faces of a ring lie
    /// close together in memory: where a file lists its faces far from that order, a filter
    /// step over the mesh's own numbering spends most of its time waiting on memory. The
    /// renumbering
    /// depends on the connectivity only, so the sums, which run over each ring in ascending
    /// (new) face order, are the same at any thread count.
    pub fn new<S: Real>(mesh: &HalfEdgeMesh<S>) -> Self {
        let n = mesh.face_count();
        let mesh_triangles: Vec<[u32; 3]> = mesh
            .faces()
            .map(|f| mesh.face_vertices(f).map(|v| v.0))
            .collect();
        let mesh_across: Vec<[u32; 3]> = (0..n)
            .map(|f| {
                mesh.face_half_edges(FaceId(f as u32))
                    .map(|h| mesh.face(mesh.twin(h)).map_or(NO_FACE, |g| g.0))
            })
            .collect();
        // Breadth-first order over the edges, component by component.
        let mut order: Vec<u32> = Vec::with_capacity(n);
        let mut internal = vec![NO_FACE; n];
        for root in 0..n {
            if internal[root] != NO_FACE {
                continue;
            }
            internal[root] = order.len() as u32;
            order.push(root as u32);
            let mut head = order.len() - 1;
            while head < order.len() {
                for &g in &mesh_across[order[head] as usize] {
                    if g != NO_FACE && internal[g as usize] == NO_FACE {
                        internal[g as usize] = order.len() as u32;
                        order.push(g);
                    }
                }
                head += 1;
            }
        }
        let triangles: Vec<[u32; 3]> = order.iter().map(|&f| mesh_triangles[f as usize]).collect();
        let across: Vec<[u32; 3]> = order
            .iter()
            .map(|&f| {
                mesh_across[f as usize].map(|g| {
                    if g == NO_FACE {
                        NO_FACE
                    } else {
                        internal[g as usize]
                    }
                })
            })
            .collect();
        // The faces around each vertex, ascending, by counting.
        let mut vertex_start = vec![0u32; mesh.vertex_count() + 1];
        for t in &triangles {
            for &c in t {
                vertex_start[c as usize + 1] += 1;
            }
        }
        for v in 0..mesh.vertex_count() {
            vertex_start[v + 1] += vertex_start[v];
        }
        let mut fill = vertex_start.clone();
        let mut vertex_faces = vec![0u32; 3 * triangles.len()];
        for (f, t) in triangles.iter().enumerate() {
            for &c in t {
                vertex_faces[fill[c as usize] as usize] = f as u32;
                fill[c as usize] += 1;
            }
        }
        // The rings (the faces around the three corners, each once, ascending) and their
        // inner edges, in parallel chunks joined in order.
        let chunks: Vec<RingRows> = (0..triangles.len())
            .into_par_iter()
            .chunks(1024)
            .map(|faces| {
                let (mut ring, mut ring_len) = (Vec::new(), Vec::with_capacity(faces.len()));
                let (mut inner, mut inner_len) = (Vec::new(), Vec::with_capacity(faces.len()));
                for f in faces {
                    let start = ring.len();
                    for &c in &triangles[f] {
                        let c = c as usize;
                        ring.extend_from_slice(
                            &vertex_faces[vertex_start[c] as usize..vertex_start[c + 1] as usize],
                        );
                    }
                    ring[start..].sort_unstable();
                    let mut kept = start;
                    for k in start..ring.len() {
                        if kept == start || ring[k] != ring[kept - 1] {
                            ring[kept] = ring[k];
                            kept += 1;
                        }
                    }
                    ring.truncate(kept);
                    let row = &ring[start..];
                    // A ring of more than 65,536 faces (around a vertex of that valence)
                    // would not fit the pairs' 16 bits: it counts no inner edge.
                    if row.len() <= usize::from(u16::MAX) + 1 {
                        for (a, &g) in row.iter().enumerate() {
                            for &h in &across[g as usize] {
                                if h != NO_FACE
                                    && h > g
                                    && let Ok(b) = row.binary_search(&h)
                                {
                                    inner.push([a as u16, b as u16]);
                                }
                            }
                        }
                    }
                    ring_len.push(ring.len() as u32);
                    inner_len.push(inner.len() as u32);
                }
                (ring, ring_len, inner, inner_len)
            })
            .collect();
        let mut ring_start = Vec::with_capacity(triangles.len() + 1);
        let mut inner_start = Vec::with_capacity(triangles.len() + 1);
        let mut ring = Vec::with_capacity(chunks.iter().map(|c| c.0.len()).sum());
        let mut inner = Vec::with_capacity(chunks.iter().map(|c| c.2.len()).sum());
        ring_start.push(0);
        inner_start.push(0);
        for (r, r_len, i, i_len) in &chunks {
            let (r0, i0) = (ring.len() as u32, inner.len() as u32);
            ring.extend_from_slice(r);
            inner.extend_from_slice(i);
            ring_start.extend(r_len.iter().map(|l| r0 + l));
            inner_start.extend(i_len.iter().map(|l| i0 + l));
        }
        FaceGraph {
            order,
            triangles,
            ring_start,
            ring,
            across,
            vertex_start,
            vertex_faces,
            inner_start,
            inner,
        }
    }

    /// The inner edges of ring `f` (see [`FaceGraph::inner`]).
    fn inner(&self, f: usize) -> &[[u16; 2]] {
        &self.inner[self.inner_start[f] as usize..self.inner_start[f + 1] as usize]
    }

    /// The mesh's index of the face at index `k` of the graph (the graph renumbers them).
    pub fn mesh_face(&self, k: usize) -> usize {
        self.order[k] as usize
    }

    /// The number of faces.
    pub fn face_count(&self) -> usize {
        self.triangles.len()
    }

    /// The faces that share a vertex with face `f`, `f` included, in ascending order.
    pub fn ring(&self, f: usize) -> &[u32] {
        &self.ring[self.ring_start[f] as usize..self.ring_start[f + 1] as usize]
    }

    /// The faces around vertex `v`.
    fn faces_of(&self, v: usize) -> &[u32] {
        &self.vertex_faces[self.vertex_start[v] as usize..self.vertex_start[v + 1] as usize]
    }
}

/// The normal field of a mesh's positions (the first part of a normal-filtering pass): per
/// face its unit normal `n_f`, area `A_f` and centroid `c_f`, and the mean distance between
/// the centroids of faces that share an edge (the spatial scale of both filters).
#[derive(Clone, Debug)]
pub struct FaceField<S: Real> {
    /// Unit face normals (zero for a degenerate face).
    pub normals: Vec<Vector3<S>>,
    /// Face areas.
    pub areas: Vec<S>,
    /// Face centroids.
    pub centroids: Vec<Point3<S>>,
    /// The mean centroid distance over the pairs of faces across an edge (zero when no face
    /// has a neighbour).
    pub spacing: S,
    /// `‖c_i − c_j‖²` for every entry `j` of every ring `i`, in the order of
    /// [`FaceGraph::ring`]: the spatial kernel's argument, fixed over a round's steps, read
    /// in sequence instead of from two scattered centroids at every step.
    distance2: Vec<S>,
}

impl<S: Real> FaceField<S> {
    /// The field of `positions` over `graph`'s faces.
    pub fn new(graph: &FaceGraph, positions: &[Point3<S>]) -> Self {
        let per_face: Vec<(Vector3<S>, S, Point3<S>)> = graph
            .triangles
            .par_iter()
            .map(|t| {
                let [p, q, r] = t.map(|i| positions[i as usize]);
                let a = (q - p).cross(&(r - p));
                let len = a.norm();
                let n = if greater(len, S::zero()) {
                    a / len
                } else {
                    Vector3::zeros()
                };
                let c = Point3::from((p.coords + q.coords + r.coords) / S::of_f64(3.0));
                (n, len * S::of_f64(0.5), c)
            })
            .collect();
        let (mut sum, mut count) = (0.0f64, 0usize);
        for (f, across) in graph.across.iter().enumerate() {
            for &g in across {
                if g != NO_FACE && (g as usize) > f {
                    sum += (per_face[f].2 - per_face[g as usize].2).norm().as_f64();
                    count += 1;
                }
            }
        }
        // Sequential: one pass over the rings, in memory order.
        let mut distance2 = Vec::with_capacity(graph.ring.len());
        for i in 0..graph.face_count() {
            let c = per_face[i].2;
            distance2.extend(
                graph
                    .ring(i)
                    .iter()
                    .map(|&j| (per_face[j as usize].2 - c).norm_squared()),
            );
        }
        let mut field = FaceField {
            normals: Vec::with_capacity(per_face.len()),
            areas: Vec::with_capacity(per_face.len()),
            centroids: Vec::with_capacity(per_face.len()),
            spacing: S::of_f64(if count > 0 { sum / count as f64 } else { 0.0 }),
            distance2,
        };
        for (n, a, c) in per_face {
            field.normals.push(n);
            field.areas.push(a);
            field.centroids.push(c);
        }
        field
    }
}

/// A filter over the face normals (the second part of a normal-filtering pass).
pub trait NormalFilter<S: Real>: Send + Sync {
    /// A short name with the parameters, for reports.
    fn name(&self) -> String;

    /// Checks the parameters (finite, in range).
    fn validate(&self) -> Result<(), DenoiseError>;

    /// One filtering step: the new unit normal of every face from `normals` (the current
    /// ones, one per face), with the areas, centroids and spacing of `field` (the geometry
    /// the step works on, fixed over the steps of a round) and `noise`, the
    /// [`median_normal_difference`] of `normals`. A face whose weights all vanish keeps its
    /// normal.
    fn step(
        &self,
        graph: &FaceGraph,
        field: &FaceField<S>,
        normals: &[Vector3<S>],
        noise: S,
    ) -> Vec<Vector3<S>>;
}

/// `v / ‖v‖`, or `fallback` where `v` has no length.
fn unit_or<S: Real>(v: Vector3<S>, fallback: Vector3<S>) -> Vector3<S> {
    let len = v.norm();
    if greater(len, S::zero()) {
        v / len
    } else {
        fallback
    }
}

/// The bilateral-weighted mean of the normals `n_j` of the ring of face `i`, with range
/// differences measured between `range[i]` and `range[j]` (Zheng et al.'s filter when
/// `range` is `normals`, Zhang et al.'s when it is the guidance):
/// `Σ_j A_j exp(−‖c_i − c_j‖²/2σ_s²) exp(−‖r_i − r_j‖²/2σ_r²) n_j`, normalised.
#[allow(clippy::too_many_arguments)]
fn bilateral_mean<S: Real>(
    graph: &FaceGraph,
    field: &FaceField<S>,
    normals: &[Vector3<S>],
    range: &[Vector3<S>],
    i: usize,
    spatial: S,
    similarity: S,
) -> Vector3<S> {
    let r = range[i];
    let start = graph.ring_start[i] as usize;
    let ring = graph.ring(i);
    let distance2 = &field.distance2[start..start + ring.len()];
    // The exponents of a chunk first, then their exponentials in one branch-free loop
    // (vectorised, as in the thesis's kernel), then the sums in ring order.
    let mut weights = [0.0f64; BATCH];
    let mut sum = Vector3::zeros();
    for (faces, d2) in ring.chunks(BATCH).zip(distance2.chunks(BATCH)) {
        let weights = &mut weights[..faces.len()];
        for ((w, &j), &d2) in weights.iter_mut().zip(faces).zip(d2) {
            let r2 = (range[j as usize] - r).norm_squared();
            *w = (d2 * spatial + r2 * similarity).as_f64();
        }
        exp_neg_in_place(weights);
        for (&w, &j) in weights.iter().zip(faces) {
            let j = j as usize;
            sum += normals[j] * (field.areas[j] * S::of_f64(w));
        }
    }
    unit_or(sum, normals[i])
}

/// The median, over the inner edges, of the difference `‖n_f − n_g‖` of the normals of the
/// edge's two faces (zero without an inner edge): the size of the normal noise that is left,
/// on a noisy mesh, where most edges are not features. Deterministic (a selection over the
/// edges in face order).
pub fn median_normal_difference<S: Real>(graph: &FaceGraph, normals: &[Vector3<S>]) -> S {
    let mut d: Vec<f64> = Vec::with_capacity(3 * graph.face_count() / 2);
    for (f, across) in graph.across.iter().enumerate() {
        for &g in across {
            if g != NO_FACE && g as usize > f {
                d.push((normals[g as usize] - normals[f]).norm().as_f64());
            }
        }
    }
    if d.is_empty() {
        return S::zero();
    }
    let m = d.len() / 2;
    let (_, median, _) = d.select_nth_unstable_by(m, f64::total_cmp);
    S::of_f64(*median)
}

/// The σ_r of a step: `sigma_r`, or with `follow = Some(k)` the larger of it and `k` ×
/// `noise`, the [`median_normal_difference`] of the step's normals — the range scale follows the noise that is
/// left, as the thesis's σ_s follows the offsets' spread (section 4.2.5): wide while the
/// normals are noisy, so that they are averaged, and down to `sigma_r` once they are clean,
/// so that creases stay.
fn range_sigma<S: Real>(sigma_r: S, follow: Option<S>, noise: S) -> S {
    match follow {
        Some(k) if k * noise > sigma_r => k * noise,
        _ => sigma_r,
    }
}

/// `1/2σ²` for `σ = scale · base`, or an error naming `name` when it is not positive.
fn inverse_two_sigma2<S: Real>(name: &'static str, scale: S, base: S) -> Result<S, DenoiseError> {
    let sigma = positive(name, scale * base)?;
    Ok(S::one() / (S::of_f64(2.0) * sigma * sigma))
}

/// The bilateral normal filter of Zheng et al. 2011 (the local scheme):
/// `n_i ← normalise(Σ_{j ∈ N(i)} A_j W_s(‖c_i − c_j‖) W_r(‖n_i − n_j‖) n_j)`, Gaussian
/// `W_s` of σ_s = `spatial` × the mean centroid spacing and `W_r` of σ_r = `sigma_r`, over
/// the faces `N(i)` that share a vertex with face `i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BilateralNormals<S: Real> {
    /// σ_r, the scale of the normal differences (Zheng et al. use 0.2–0.6; a pair at 45°
    /// differs by 0.77): the smallest σ_r with [`follow`](Self::follow).
    pub sigma_r: S,
    /// σ_s as a multiple of the mean centroid spacing (Zheng et al.: 1; default
    /// [`SPATIAL`]).
    pub spatial: S,
    /// With `Some(k)`, each step's σ_r is the larger of `sigma_r` and `k` × the median
    /// normal difference across the edges ([`median_normal_difference`]); `None` keeps
    /// `sigma_r` (Zheng et al.'s fixed scale).
    pub follow: Option<S>,
}

impl<S: Real> Default for BilateralNormals<S> {
    /// σ_r = [`BNF_SIGMA_R`], σ_s = the centroid spacing.
    fn default() -> Self {
        BilateralNormals {
            sigma_r: S::of_f64(BNF_SIGMA_R),
            spatial: S::of_f64(SPATIAL),
            follow: Some(S::of_f64(BNF_FOLLOW)),
        }
    }
}

/// The σ_r of [`BilateralNormals::default`]: Zheng et al.'s typical value, 0.35, the floor
/// under the noise-following scale (0.25 was worse on the tuning set).
pub const BNF_SIGMA_R: f64 = 0.35;

impl<S: Real> NormalFilter<S> for BilateralNormals<S> {
    fn name(&self) -> String {
        format!(
            "bilateral normals (σr={:.2}{}, σs={:.2}×spacing)",
            self.sigma_r.as_f64(),
            self.follow.map_or(String::new(), |k| format!(
                " or {:.2}× the noise",
                k.as_f64()
            )),
            self.spatial.as_f64()
        )
    }

    fn validate(&self) -> Result<(), DenoiseError> {
        positive("sigma-r", self.sigma_r)?;
        positive("spatial", self.spatial)?;
        if let Some(k) = self.follow {
            positive("follow", k)?;
        }
        Ok(())
    }

    fn step(
        &self,
        graph: &FaceGraph,
        field: &FaceField<S>,
        normals: &[Vector3<S>],
        noise: S,
    ) -> Vec<Vector3<S>> {
        let spatial = inverse_two_sigma2("spatial", self.spatial, field.spacing);
        let sigma_r = range_sigma(self.sigma_r, self.follow, noise);
        let similarity = inverse_two_sigma2("sigma-r", sigma_r, S::one());
        let (Ok(spatial), Ok(similarity)) = (spatial, similarity) else {
            // No spacing (no two faces share an edge): nothing to average over.
            return normals.to_vec();
        };
        (0..graph.face_count())
            .into_par_iter()
            .map(|i| bilateral_mean(graph, field, normals, normals, i, spatial, similarity))
            .collect()
    }
}

/// The guided normal filter of Zhang et al. 2015: the range kernel compares *guidance*
/// normals `g_i`, not the noisy normals themselves,
/// `n_i ← normalise(Σ_{j ∈ N(i)} A_j K_s(‖c_i − c_j‖) K_r(‖g_i − g_j‖) n_j)`.
///
/// The guidance of face `i` is the area-weighted mean normal of the most consistent patch
/// that contains it: among the patches `P_j` (the faces sharing a vertex with
/// `j`) for the faces `j` of `N(i)`, the one of least `H(P) = Φ(P) · R(P)`, with
/// `Φ(P) = max_{f,g ∈ P} ‖n_f − n_g‖` the largest normal difference in the patch and
/// `R(P) = max_e φ(e) / (ε + Σ_e φ(e))` over the patch's inner edges `e` between faces `f`,
/// `g`, `φ(e) = ‖n_f − n_g‖`: a patch on one side of a crease has a small Φ, a
/// patch of noise a small R, and a patch that straddles a crease both large. Ties go to the
/// lowest index of the graph's numbering.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidedNormals<S: Real> {
    /// σ_r, the scale of the guidance differences (Zhang et al.: 0.2–0.6): the smallest
    /// σ_r with [`follow`](Self::follow).
    pub sigma_r: S,
    /// σ_s as a multiple of the mean centroid spacing (default [`SPATIAL`]).
    pub spatial: S,
    /// As [`BilateralNormals::follow`], with the median taken over the noisy normals (the
    /// guidance is smoother than they are, so its differences would understate the noise).
    pub follow: Option<S>,
}

/// The `k` of the default [`GuidedNormals::follow`], chosen on the tuning set of
/// `BENCHMARKS.md` among 0.7, 1 and 1.5, and against no following.
pub const GUIDED_FOLLOW: f64 = 1.5;

/// The `k` of the default [`BilateralNormals::follow`], chosen on the tuning set: 1.5 (at 1
/// the bilateral filter, whose range kernel sees the noisy normals themselves, still
/// barely smooths at noise 0.6; without following it does not smooth at all there).
pub const BNF_FOLLOW: f64 = 1.5;

/// The default σ_s of both filters as a multiple of the mean centroid spacing, chosen on the
/// tuning set of `BENCHMARKS.md` among 0.7, 1, 1.5, 2 and 2.5: 2 (2.5 was within the seeds'
/// spread of it; 0.7 and 1 left noise).
pub const SPATIAL: f64 = 2.0;

/// The ε of `R(P)`: it only keeps a flat patch (Σφ = 0) from dividing
/// by zero, and is far below the normal differences of any noisy patch.
pub const GUIDED_EPSILON: f64 = 1e-3;

/// The σ_r of [`GuidedNormals::default`]: Zhang et al.'s typical value 0.35, the floor
/// under the noise-following scale (on the tuning set 0.25 was worse on the mean, 0.5 about
/// the same: better on the smooth meshes, worse on the CAD meshes).
pub const GUIDED_SIGMA_R: f64 = 0.35;

impl<S: Real> Default for GuidedNormals<S> {
    /// σ_r = [`GUIDED_SIGMA_R`], σ_s = the centroid spacing.
    fn default() -> Self {
        GuidedNormals {
            sigma_r: S::of_f64(GUIDED_SIGMA_R),
            spatial: S::of_f64(SPATIAL),
            follow: Some(S::of_f64(GUIDED_FOLLOW)),
        }
    }
}

impl<S: Real> GuidedNormals<S> {
    /// `H(P_j)` and the patch's area-weighted mean normal, for the patch of face `j`.
    fn patch(
        graph: &FaceGraph,
        field: &FaceField<S>,
        normals: &[Vector3<S>],
        j: usize,
    ) -> (S, Vector3<S>) {
        /// Rings up to this size are copied to the stack first (a typical ring has 13).
        const LOCAL: usize = 48;
        let patch = graph.ring(j);
        let mut local = [Vector3::zeros(); LOCAL];
        let mut mean = Vector3::zeros();
        for (k, &f) in patch.iter().enumerate() {
            let nf = normals[f as usize];
            mean += nf * field.areas[f as usize];
            if k < LOCAL {
                local[k] = nf;
            }
        }
        let n = |k: usize| {
            if patch.len() <= LOCAL {
                local[k]
            } else {
                normals[patch[k] as usize]
            }
        };
        // Φ² first: the largest squared difference, one square root at the end.
        let mut widest2 = S::zero();
        for a in 0..patch.len() {
            let na = n(a);
            for b in a + 1..patch.len() {
                let d2 = (n(b) - na).norm_squared();
                if d2 > widest2 {
                    widest2 = d2;
                }
            }
        }
        let (mut largest, mut total) = (S::zero(), S::zero());
        for &[a, b] in graph.inner(j) {
            let d = (n(usize::from(b)) - n(usize::from(a))).norm();
            total += d;
            if d > largest {
                largest = d;
            }
        }
        let relative = largest / (S::of_f64(GUIDED_EPSILON) + total);
        (widest2.sqrt() * relative, unit_or(mean, normals[j]))
    }
}

impl<S: Real> NormalFilter<S> for GuidedNormals<S> {
    fn name(&self) -> String {
        format!(
            "guided normals (σr={:.2}{}, σs={:.2}×spacing)",
            self.sigma_r.as_f64(),
            self.follow.map_or(String::new(), |k| format!(
                " or {:.2}× the noise",
                k.as_f64()
            )),
            self.spatial.as_f64()
        )
    }

    fn validate(&self) -> Result<(), DenoiseError> {
        positive("sigma-r", self.sigma_r)?;
        positive("spatial", self.spatial)?;
        if let Some(k) = self.follow {
            positive("follow", k)?;
        }
        Ok(())
    }

    fn step(
        &self,
        graph: &FaceGraph,
        field: &FaceField<S>,
        normals: &[Vector3<S>],
        noise: S,
    ) -> Vec<Vector3<S>> {
        let spatial = inverse_two_sigma2("spatial", self.spatial, field.spacing);
        let sigma_r = range_sigma(self.sigma_r, self.follow, noise);
        let similarity = inverse_two_sigma2("sigma-r", sigma_r, S::one());
        let (Ok(spatial), Ok(similarity)) = (spatial, similarity) else {
            return normals.to_vec();
        };
        let patches: Vec<(S, Vector3<S>)> = (0..graph.face_count())
            .into_par_iter()
            .map(|j| Self::patch(graph, field, normals, j))
            .collect();
        let guidance: Vec<Vector3<S>> = (0..graph.face_count())
            .into_par_iter()
            .map(|i| {
                let mut best = (patches[i].0, i);
                for &j in graph.ring(i) {
                    if patches[j as usize].0 < best.0 {
                        best = (patches[j as usize].0, j as usize);
                    }
                }
                patches[best.1].1
            })
            .collect();
        (0..graph.face_count())
            .into_par_iter()
            .map(|i| bilateral_mean(graph, field, normals, &guidance, i, spatial, similarity))
            .collect()
    }
}

/// The counts of a [`NormalFilteringDenoiser`] and its volume restoration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalFilteringParams {
    /// Rounds of (normal filtering, vertex update); each round measures the field again.
    pub rounds: usize,
    /// Filter steps per round (the most, with [`stop`](Self::stop); a round also stops once
    /// the normals are [`CLEAN`]).
    pub normal_iterations: usize,
    /// With `Some(r)`, a round's filtering stops before step `t ≥ 2` when the
    /// [`median_normal_difference`] is above `r` × its value before step `t − 1`: the last
    /// step removed less than `1 − r` of the normal noise that was left, so what the next
    /// steps would remove is mostly detail. `None` (the default) runs every step. On the
    /// tuning set of `BENCHMARKS.md` a stop at 0.9 gained nothing; it is off by default
    /// because a threshold on a ratio makes the result jump where the ratio meets it: a
    /// clean mesh moved far from the origin can stop one step apart from the original.
    pub stop: Option<f64>,
    /// Vertex-update steps per round.
    pub vertex_iterations: usize,
    /// Restore the enclosed volume after each round of a closed mesh (section 4.2.3).
    pub preserve_volume: bool,
}

/// The filter steps of [`NormalFilteringParams::default`], chosen on the tuning set of
/// `BENCHMARKS.md` among 5, 10, 15 and 20 (Zheng et al. and Zhang et al. use a
/// noise-dependent count): more steps helped the CAD meshes and blurred the fine-detail one.
pub const DEFAULT_NORMAL_ITERATIONS: usize = 10;

/// The [`median_normal_difference`] (about radians) below which a round filters no more: the
/// normals are clean. 10⁻⁵ is far below any noise worth filtering (the protocol's lowest
/// noise, 0.1 × the edge, gives about 0.1) and far above the rounding of a normal (at 10⁷
/// from the origin, f64 coordinates are rounded to 1.9·10⁻⁹, which tilts a face of edge
/// 0.02 by 10⁻⁷). Without it a clean mesh far from the origin stopped after a different
/// number of steps than at the origin: the stop's ratio compared rounding errors.
pub const CLEAN: f64 = 1e-5;

/// The vertex-update steps per round of [`NormalFilteringParams::default`] (Sun et al.
/// and Zheng et al. use 10–20; 20 was no better on the tuning set's mean).
pub const DEFAULT_VERTEX_ITERATIONS: usize = 10;

impl Default for NormalFilteringParams {
    /// One round of [`DEFAULT_NORMAL_ITERATIONS`] filter steps (fewer only once the normals
    /// are [`CLEAN`]) and [`DEFAULT_VERTEX_ITERATIONS`] vertex steps, no stop, volume kept.
    fn default() -> Self {
        NormalFilteringParams {
            rounds: 1,
            normal_iterations: DEFAULT_NORMAL_ITERATIONS,
            stop: None,
            vertex_iterations: DEFAULT_VERTEX_ITERATIONS,
            preserve_volume: true,
        }
    }
}

/// A mesh smoother from a [`NormalFilter`]: per round, the face normals are filtered
/// `normal_iterations` times over the current geometry, then the vertices are fitted to them
/// by `vertex_iterations` steps of Sun et al.'s update,
/// `x_i ← x_i + (1/|F_i|) Σ_{f ∈ F_i} n_f ⟨n_f, c_f − x_i⟩`, the centroids `c_f` taken
/// from the previous step: each vertex moves, for each face around it, towards that face's
/// plane through its centroid, with the filtered normal. Then the volume is restored (closed
/// meshes, when asked).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalFilteringDenoiser<F> {
    /// The filter over the face normals.
    pub filter: F,
    /// The counts.
    pub params: NormalFilteringParams,
}

impl<F> NormalFilteringDenoiser<F> {
    /// `filter` with `params`.
    pub fn new(filter: F, params: NormalFilteringParams) -> Self {
        NormalFilteringDenoiser { filter, params }
    }

    /// True when smoothing `mesh` restores its volume: preservation is on and the mesh is
    /// closed.
    pub fn preserves_volume_of<S: Real>(&self, mesh: &HalfEdgeMesh<S>) -> bool {
        self.params.preserve_volume && mesh.is_closed()
    }
}

/// One step of Sun et al.'s vertex update towards the planes of `normals` (see
/// [`NormalFilteringDenoiser`]).
fn vertex_step<S: Real>(
    graph: &FaceGraph,
    positions: &[Point3<S>],
    normals: &[Vector3<S>],
) -> Vec<Point3<S>> {
    let third = S::of_f64(1.0 / 3.0);
    let centroids: Vec<Vector3<S>> = graph
        .triangles
        .par_iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize].coords);
            (a + b + c) * third
        })
        .collect();
    (0..positions.len())
        .into_par_iter()
        .map(|v| {
            let p = positions[v];
            let faces = graph.faces_of(v);
            if faces.is_empty() {
                return p;
            }
            let sum = faces.iter().fold(Vector3::zeros(), |s, &f| {
                let n = normals[f as usize];
                s + n * n.dot(&(centroids[f as usize] - p.coords))
            });
            p + sum / S::of_usize(faces.len())
        })
        .collect()
}

impl<S: Real, F: NormalFilter<S>> Smoother<S> for NormalFilteringDenoiser<F> {
    fn name(&self) -> String {
        format!(
            "{}, {} round{} of {}{} normal{} + {} vertex steps{}",
            self.filter.name(),
            self.params.rounds,
            if self.params.rounds == 1 { "" } else { "s" },
            if self.params.stop.is_some() {
                "at most "
            } else {
                ""
            },
            self.params.normal_iterations,
            self.params
                .stop
                .map_or(String::new(), |r| format!(" (stopping at {r:.2})")),
            self.params.vertex_iterations,
            if self.params.preserve_volume {
                ", volume kept"
            } else {
                ""
            }
        )
    }

    fn smooth(&self, mesh: &HalfEdgeMesh<S>) -> Result<Vec<Point3<S>>, DenoiseError> {
        self.filter.validate()?;
        let graph = FaceGraph::new(mesh);
        let mut positions = mesh.positions().to_vec();
        let restore = self.preserves_volume_of(mesh);
        let target =
            restore.then(|| crate::surface::volume_and_centroid(&positions, &graph.triangles).0);
        for round in 1..=self.params.rounds {
            let field = FaceField::new(&graph, &positions);
            let mut normals = field.normals.clone();
            let mut last: Option<S> = None;
            for _ in 0..self.params.normal_iterations {
                let noise = median_normal_difference(&graph, &normals);
                // Normals that agree to CLEAN (most edges): nothing is left to filter, and
                // the ratios of the stop would compare rounding errors.
                if noise.as_f64() < CLEAN {
                    break;
                }
                if let (Some(r), Some(before)) = (self.params.stop, last)
                    && noise.as_f64() > r * before.as_f64()
                {
                    break;
                }
                last = Some(noise);
                normals = self.filter.step(&graph, &field, &normals, noise);
            }
            for _ in 0..self.params.vertex_iterations {
                positions = vertex_step(&graph, &positions, &normals);
            }
            check_finite(&positions, round)?;
            if let Some(target) = target {
                restore_volume(&mut positions, &graph.triangles, target)?;
            }
        }
        Ok(positions)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::metrics::normal_error;
    use crate::noise::{NoiseParams, add_noise};
    use pss_core::Polygons;

    /// A closed cube of side 2 with `n × n` quads (two triangles each) per side: six flat
    /// faces meeting at 90° creases.
    pub(crate) fn cube<S: Real>(n: usize) -> HalfEdgeMesh<S> {
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        let mut index = std::collections::HashMap::new();
        let mut vertex = |p: [i64; 3], positions: &mut Vec<Point3<S>>| -> u32 {
            *index.entry(p).or_insert_with(|| {
                let s = |c: i64| S::of_f64(2.0 * c as f64 / n as f64 - 1.0);
                positions.push(Point3::new(s(p[0]), s(p[1]), s(p[2])));
                (positions.len() - 1) as u32
            })
        };
        let n = n as i64;
        for axis in 0..3 {
            for side in [0, n] {
                for i in 0..n {
                    for j in 0..n {
                        let corner = |di: i64, dj: i64| {
                            let mut p = [0; 3];
                            p[axis] = side;
                            p[(axis + 1) % 3] = i + di;
                            p[(axis + 2) % 3] = j + dj;
                            p
                        };
                        let mut q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                            .map(|c| vertex(c, &mut positions));
                        if side == 0 {
                            q.reverse();
                        }
                        triangles.push([q[0], q[1], q[2]]);
                        triangles.push([q[0], q[2], q[3]]);
                    }
                }
            }
        }
        HalfEdgeMesh::from_triangles(positions, &triangles).unwrap()
    }

    pub(crate) fn faces_of<S: Real>(mesh: &HalfEdgeMesh<S>) -> Polygons {
        let t: Vec<[u32; 3]> = mesh
            .faces()
            .map(|f| mesh.face_vertices(f).map(|v| v.0))
            .collect();
        Polygons::from_triangles(&t)
    }

    pub(crate) fn noisy<S: Real>(clean: &HalfEdgeMesh<S>, sigma: f64) -> HalfEdgeMesh<S> {
        let p = add_noise(
            clean.positions(),
            &clean.vertex_normals(),
            clean.mean_edge_length(),
            &NoiseParams {
                sigma,
                seed: 3,
                ..NoiseParams::default()
            },
        )
        .unwrap();
        let mut m = clean.clone();
        m.set_positions(p).unwrap();
        m
    }

    /// Normal error before and after `smoother` on the noisy cube.
    fn errors<S: Real>(smoother: &dyn Smoother<S>, sigma: f64) -> (f64, f64, f64) {
        let clean = cube::<S>(12);
        assert!(clean.is_closed());
        let faces = faces_of(&clean);
        let noisy = noisy(&clean, sigma);
        let out = smoother.smooth(&noisy).unwrap();
        let v0 = clean.signed_volume().as_f64();
        let mut after = clean.clone();
        after.set_positions(out.clone()).unwrap();
        let v1 = after.signed_volume().as_f64();
        (
            normal_error(noisy.positions(), clean.positions(), &faces).unwrap(),
            normal_error(&out, clean.positions(), &faces).unwrap(),
            100.0 * (v1 - v0) / v0,
        )
    }

    #[test]
    fn both_filters_recover_the_cube_faces() {
        // Noise 0.3 × the edge along the normals tilts the cube's faces by 27.6° on average.
        // A filter that keeps the creases and flattens the sides leaves a few degrees; one
        // that blurs the creases, as Taubin's does, leaves several times more on the faces
        // beside them. Measured with seed 3: 3.03° (bilateral normals), 3.14° (guided), the
        // same to 0.01° in f32, against Taubin's (60 pairs) 11.08°. The bounds: under 4°, a
        // sixth of the input at most, and under half of Taubin's.
        let params = NormalFilteringParams::default();
        let taubin = errors::<f64>(&crate::Taubin::new(60), 0.3).1;
        let runs = [
            (
                "bnf f64",
                errors::<f64>(
                    &NormalFilteringDenoiser::new(BilateralNormals::default(), params),
                    0.3,
                ),
            ),
            (
                "gnf f64",
                errors::<f64>(
                    &NormalFilteringDenoiser::new(GuidedNormals::default(), params),
                    0.3,
                ),
            ),
            (
                "bnf f32",
                errors::<f32>(
                    &NormalFilteringDenoiser::new(BilateralNormals::default(), params),
                    0.3,
                ),
            ),
            (
                "gnf f32",
                errors::<f32>(
                    &NormalFilteringDenoiser::new(GuidedNormals::default(), params),
                    0.3,
                ),
            ),
        ];
        println!("taubin: {taubin:.3}");
        for (name, (input, output, volume)) in runs {
            println!("{name}: {input:.3} -> {output:.3}, volume {volume:+.5}%");
            assert!(input > 15.0, "{name}: noisy input {input}");
            assert!(
                output < input / 6.0 && output < 4.0 && output < 0.5 * taubin,
                "{name}: {input} -> {output} (Taubin {taubin})"
            );
            // The volume is restored to the noisy input's, which is within 0.01% of the
            // clean cube's here (the noise has mean zero over 1,500 vertices).
            assert!(volume.abs() < 1e-2, "{name}: volume {volume}%");
        }
    }

    #[test]
    fn a_clean_cube_stays_and_bad_parameters_fail() {
        // A clean cube has normals that agree across all but its crease edges, so the
        // median normal difference is zero: both filters stop at once, and the vertex update
        // towards the faces' own planes moves nothing (measured 5.6e-17; bounded at 1e-12).
        // (Were they run, the guided filter would round the corners: at a corner every patch
        // straddles a crease, so the guidance blends the sides, a limit of Zhang et al.'s
        // patch choice; ten forced steps moved a corner of this cube by half an edge.)
        let clean = cube::<f64>(12);
        let faces = faces_of(&clean);
        for denoiser in [
            &NormalFilteringDenoiser::new(
                BilateralNormals::default(),
                NormalFilteringParams::default(),
            ) as &dyn Smoother<f64>,
            &NormalFilteringDenoiser::new(
                GuidedNormals::default(),
                NormalFilteringParams::default(),
            ),
        ] {
            let out = denoiser.smooth(&clean).unwrap();
            let e = normal_error(&out, clean.positions(), &faces).unwrap();
            let moved = out
                .iter()
                .zip(clean.positions())
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            println!("{}: {e:.4}°, moved {moved:.2e}", denoiser.name());
            assert!(e < 1e-9 && moved < 1e-12, "{e}, {moved}");
        }
        let bad = NormalFilteringDenoiser::new(
            GuidedNormals {
                sigma_r: -1.0,
                spatial: 1.0,
                follow: None,
            },
            NormalFilteringParams::default(),
        );
        assert!(bad.smooth(&clean).is_err());
    }

    #[test]
    fn the_same_bits_at_any_thread_count() {
        let noisy = noisy(&cube::<f64>(10), 0.4);
        let denoiser = NormalFilteringDenoiser::new(
            GuidedNormals::default(),
            NormalFilteringParams::default(),
        );
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| denoiser.smooth(&noisy).unwrap())
        };
        assert_eq!(run(1), run(3));
    }

    #[test]
    fn graph_rings_and_across() {
        let mesh = cube::<f64>(2);
        let graph = FaceGraph::new(&mesh);
        for f in 0..graph.face_count() {
            let ring = graph.ring(f);
            assert!(ring.binary_search(&(f as u32)).is_ok());
            assert!(ring.windows(2).all(|w| w[0] < w[1]));
            for &g in &graph.across[f] {
                // Closed: every edge has a face across it, sharing two corners.
                assert_ne!(g, NO_FACE);
                let shared = graph.triangles[f]
                    .iter()
                    .filter(|c| graph.triangles[g as usize].contains(c))
                    .count();
                assert_eq!(shared, 2);
            }
        }
    }
}
