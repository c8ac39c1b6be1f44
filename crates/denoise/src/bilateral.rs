//! Bilateral mesh denoising (thesis section 4.2): each vertex moves along its normal by the
//! bilateral mean of its neighbours' offsets over its tangent plane.

use pss_core::mesh::{HalfEdgeMesh, Neighbourhood, VertexId};
use pss_core::{Point3, Real, Vector3};
use rayon::prelude::*;

use crate::error::{DenoiseError, positive};
use crate::kernel::{Accumulator, BATCH, Batch, BilateralKernel, offset_statistics};
use crate::layout::{BLOCK, Layout, Neighbours, Rows32, Visits, k_ring_faces};
use crate::normal_filter::{
    BilateralNormals, FaceField, FaceGraph, NormalFilter, median_normal_difference,
};
use crate::parallel::Scratch;
use crate::params::{greater, median};
use crate::smoother::{Smoother, check_finite};
use crate::volume::restore_volume;

/// Parameters of [`BilateralDenoiser`] (section 4.2.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BilateralParams<S: Real> {
    /// The closeness scale σ_c of `W_c` (a distance); neighbours are gathered within
    /// ρ = 2σ_c, connected through the mesh.
    pub sigma_c: S,
    /// The similarity scale σ_s of `W_s` (an offset): neighbours whose offset is large
    /// against it (across a feature) barely count.
    pub sigma_s: S,
    /// Filtering passes (the thesis used up to five). Each reads only the previous pass's
    /// positions (Jacobi).
    pub iterations: usize,
    /// The vertex normal is the area-weighted mean of the normals of the faces within this
    /// many rings of the vertex: 1 for the 1-ring (the thesis's choice for every scan), 2 or
    /// more for extremely noisy data (section 4.2.5).
    pub normal_rings: usize,
    /// How the vertex normal is taken from the faces of its ring: the thesis's
    /// area-weighted mean, or their mode found by mean shift (see [`VertexNormals`]).
    pub normals: VertexNormals<S>,
    /// After each vertex's move along its normal, also move it within its tangent plane
    /// towards the tangential projection of its 1-ring's centroid, by a step that follows
    /// the noise (see [`BilateralDenoiser`]); border vertices get no tangential move.
    pub tangential_relaxation: bool,
    /// Adapt σ_s and the number of passes to the noise that is left (section 4.2.5's
    /// statistic, applied again before every pass): before pass `t ≥ 2` the spread `m_t` —
    /// the median over the vertices of the deviation of their neighbours' offsets, the
    /// statistic of [`BilateralParams::from_mesh`] — is measured on the current positions;
    /// the pass runs with `σ_s · m_t / m_1` (so the first pass's σ_s, picked or default,
    /// shrinks as the noise does), and the filter stops instead when `m_t` is above
    /// [`ADAPTIVE_STOP`] `· m_{t−1}` (the last pass lowered the noise by less than 15%).
    /// `iterations` is then the most passes run.
    pub adaptive: bool,
    /// Restore the enclosed volume after each pass of a closed mesh (section 4.2.3; see
    /// [`crate::volume`]). Ignored for a mesh with boundary, which encloses no volume.
    pub preserve_volume: bool,
}

/// Iterations of the defaults: the middle of the thesis's "up to five".
pub const DEFAULT_ITERATIONS: usize = 3;

impl<S: Real> BilateralParams<S> {
    /// Parameters for σ_c and σ_s, with [`DEFAULT_ITERATIONS`], 1-ring normals and volume
    /// preservation on.
    pub fn new(sigma_c: S, sigma_s: S) -> Self {
        BilateralParams {
            sigma_c,
            sigma_s,
            iterations: DEFAULT_ITERATIONS,
            normal_rings: 1,
            normals: VertexNormals::AreaWeighted,
            tangential_relaxation: false,
            adaptive: false,
            preserve_volume: true,
        }
    }

    /// Defaults taken from the mesh, for when the user picks no vertex (section 4.2.5
    /// applied everywhere instead of at one chosen vertex):
    ///
    /// - σ_c = the mean edge length ℓ, so ρ = 2ℓ reaches about two rings;
    /// - σ_s = the median, over the vertices, of the standard deviation of the offsets of
    ///   the neighbours within ρ = 2σ_c over the vertex's tangent plane —
    ///   [`pick_parameters`]'s σ_s at every vertex, over the neighbourhood the filter will
    ///   use. The median is the value of a typical neighbourhood: features and outliers,
    ///   where the spread is large, are a minority. (Within σ_c alone a vertex has only
    ///   two or three neighbours, and the deviation measured there came out near half the
    ///   noise level, too small to smooth it; over ρ it is close to the noise level.)
    /// - [`DEFAULT_ITERATIONS`] passes, 1-ring area-weighted normals, no relaxation, volume
    ///   preservation on.
    ///
    /// Fails when the mesh has no edge, or no vertex has two neighbours within 2ℓ.
    pub fn from_mesh(mesh: &HalfEdgeMesh<S>) -> Result<Self, DenoiseError> {
        let edge = mesh.mean_edge_length();
        if mesh.edge_count() == 0 || !greater(edge, S::zero()) {
            return Err(DenoiseError::Empty(
                "the mesh has no edge of positive length to take defaults from",
            ));
        }
        let normals = mesh.vertex_normals();
        let sds: Vec<Option<f64>> =
            Scratch::new(Neighbourhood::new).map(mesh.vertex_count(), |i, buf| {
                neighbourhood_spread(mesh, VertexId(i as u32), &normals[i], edge + edge, buf)
                    .ok()
                    .map(|(_, sd, _)| sd.as_f64())
            });
        let sd = median(sds.into_iter().flatten().filter(|s| *s > 0.0).collect()).ok_or(
            DenoiseError::Empty(
                "no vertex has two neighbours within twice the mean edge length to set sigma-s",
            ),
        )?;
        Ok(Self::new(edge, S::of_f64(sd)))
    }

    /// The parameter rule for noisy data and sharp features: [`from_mesh`](Self::from_mesh)'s
    /// σ_c and σ_s, with three additions to the thesis's filter that keep it stable where
    /// the noise is of the order of the edges:
    ///
    /// - [`VertexNormals::MeanShift`] with σ_n = [`MEAN_SHIFT_SIGMA`] over the 1-ring: at a
    ///   vertex beside a crease the area-weighted normal leans towards the other side, so
    ///   the vertex slides off its own plane and the crease erodes; the mode of the face
    ///   normals stays with the side the vertex is on;
    /// - [`tangential_relaxation`](Self::tangential_relaxation): a move along a normal that
    ///   noise has tilted is partly sideways, and thin faces fold; relaxing each vertex
    ///   within its tangent plane towards its 1-ring's centroid undoes that drift without
    ///   moving it off the plane;
    /// - [`adaptive`](Self::adaptive) on: σ_s re-measured before every pass, the passes
    ///   stopping once one lowers the measured noise by less than 15%, at most
    ///   [`ADAPTIVE_MAX_ITERATIONS`].
    ///
    /// Nothing here looks at a ground truth: the inputs are the mesh's mean edge and the
    /// spread of its offsets, which a user has. The constants (σ_n, the 15% and
    /// [`RELAXATION_NOISE`]) were chosen by looking at the normal error of
    /// fandisk and the closed bunny at noise 0.2–0.7 × the mean edge (σ_n among 0.3, 0.5,
    /// 0.8; fixed relaxation steps 0.3, 0.6 and 1, and steps scaled to the noise) and at the
    /// features of the scan `bun000`, so those meshes are not blind tests of the rule.
    pub fn adaptive_from_mesh(mesh: &HalfEdgeMesh<S>) -> Result<Self, DenoiseError> {
        Ok(Self::from_mesh(mesh)?.with_noise_rule())
    }

    /// These parameters (σ_c and σ_s kept, picked or defaults) with the noise rule of
    /// [`adaptive_from_mesh`](Self::adaptive_from_mesh): mean-shift normals at
    /// [`MEAN_SHIFT_SIGMA`], tangential relaxation, adaptive passes, at most
    /// [`ADAPTIVE_MAX_ITERATIONS`].
    pub fn with_noise_rule(self) -> Self {
        BilateralParams {
            normals: VertexNormals::MeanShift {
                sigma: S::of_f64(MEAN_SHIFT_SIGMA),
            },
            tangential_relaxation: true,
            adaptive: true,
            iterations: ADAPTIVE_MAX_ITERATIONS,
            ..self
        }
    }
}

/// The most passes of [`BilateralParams::adaptive_from_mesh`].
pub const ADAPTIVE_MAX_ITERATIONS: usize = 10;

/// The σ_n of [`BilateralParams::adaptive_from_mesh`]'s mean-shift normals: 0.5, so a face
/// whose normal is θ from the current estimate weighs `exp(−(1 − cos θ)/0.25)`, about a
/// Gaussian of θ with a deviation of 0.5 rad (29°): 0.58 at 30°, 0.14 at 60° (across a
/// typical crease), 0.02 at 90°.
pub const MEAN_SHIFT_SIGMA: f64 = 0.5;

/// The mean-shift steps of [`VertexNormals::MeanShift`]. Within a 1-ring the estimate
/// settles in two or three steps: the weights of faces on the far side of a crease are
/// already small after the first.
pub const MEAN_SHIFT_STEPS: usize = 3;

/// How [`BilateralDenoiser`] takes a vertex's normal from the faces of its
/// [`normal_rings`](BilateralParams::normal_rings)-ring, with `a_f` twice the area-weighted
/// normal of face `f` and `â_f` its unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VertexNormals<S: Real> {
    /// The thesis's normal (section 4.2.2): `n = Σ a_f / ‖Σ a_f‖`.
    AreaWeighted,
    /// The mode of the face normals: from the area-weighted `n_0`, [`MEAN_SHIFT_STEPS`]
    /// mean-shift steps on the unit sphere,
    /// `n_{t+1} ∝ Σ a_f · exp(−(1 − ⟨n_t, â_f⟩) / σ²)` — faces far from the current estimate
    /// (across a crease, or flipped) count less. `sigma` (σ_n, an angle in radians, about
    /// the Gaussian deviation for small angles) must be finite and positive.
    MeanShift {
        /// σ_n.
        sigma: S,
    },
    /// The thesis's area-weighted mean, over face normals that were first filtered by
    /// `steps` steps of bilateral normal filtering ([`crate::BilateralNormals`] with its
    /// defaults, Zheng et al. 2011) over the pass's positions: the vertex then moves along
    /// a normal that the noise no longer tilts.
    Filtered {
        /// The bilateral normal-filtering steps (0 gives the area-weighted normal).
        steps: usize,
    },
}

impl<S: Real> VertexNormals<S> {
    /// The unit normal from the area vectors `area[f]` of `faces` (zero where they sum to
    /// nothing, or every weight underflows).
    fn of(&self, faces: &[u32], area: &[FaceArea<S>]) -> Vector3<S> {
        let unit = |v: Vector3<S>| {
            let len = v.norm();
            if greater(len, S::zero()) {
                v / len
            } else {
                Vector3::zeros()
            }
        };
        let mut n = unit(
            faces
                .iter()
                .fold(Vector3::zeros(), |s, &f| s + area[f as usize].vector),
        );
        if let VertexNormals::MeanShift { sigma } = *self {
            let scale = S::one() / (sigma * sigma);
            for _ in 0..MEAN_SHIFT_STEPS {
                if n == Vector3::zeros() {
                    break;
                }
                let shifted = faces.iter().fold(Vector3::zeros(), |s, &f| {
                    let FaceArea { vector: a, length } = area[f as usize];
                    if !greater(length, S::zero()) {
                        return s;
                    }
                    let cos = n.dot(&a) / length;
                    s + a * (-(S::one() - cos) * scale).exp()
                });
                n = unit(shifted);
            }
        }
        n
    }
}

/// σ_c and σ_s picked from a vertex and a radius (section 4.2.5), as [`pick_parameters`]
/// returns them, with what they were computed from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PickedParameters<S: Real> {
    /// σ_c: the radius.
    pub sigma_c: S,
    /// σ_s: the standard deviation of the neighbours' offsets over the vertex's tangent
    /// plane.
    pub sigma_s: S,
    /// The mean of those offsets.
    pub mean_offset: S,
    /// The number of neighbours within the radius (the vertex itself not counted).
    pub neighbours: usize,
}

/// Section 4.2.5's parameter picking: "the user selects a point of the mesh where the
/// surface is expected to be smooth, and then a radius of the neighborhood of the point …
/// The radius is assigned to σ_c … σ_s is set to the standard deviation of the offsets in
/// the selected neighborhood."
///
/// The neighbourhood is the vertices within `radius` of `vertex`, connected to it through
/// the mesh ([`HalfEdgeMesh::radius_neighbourhood`]), the vertex itself left out; offsets are
/// over the tangent plane (vertex, its area-weighted 1-ring normal), and the deviation is the
/// population one (divided by the count). Fails when the vertex does not exist, the radius
/// is not positive, the vertex has no normal, or fewer than two neighbours are in reach.
pub fn pick_parameters<S: Real>(
    mesh: &HalfEdgeMesh<S>,
    vertex: usize,
    radius: S,
) -> Result<PickedParameters<S>, DenoiseError> {
    let radius = positive("radius", radius)?;
    if vertex >= mesh.vertex_count() {
        return Err(DenoiseError::VertexOutOfRange {
            vertex,
            count: mesh.vertex_count(),
        });
    }
    let v = VertexId(vertex as u32);
    let n = mesh.vertex_normal(v);
    let (mean_offset, sigma_s, neighbours) =
        neighbourhood_spread(mesh, v, &n, radius, &mut Neighbourhood::new())?;
    if !greater(sigma_s, S::zero()) {
        return Err(DenoiseError::InvalidParameter {
            name: "sigma-s",
            value: sigma_s.to_string(),
            reason: "the neighbourhood is exactly planar: pick a noisier place or a larger radius",
        });
    }
    Ok(PickedParameters {
        sigma_c: radius,
        sigma_s,
        mean_offset,
        neighbours,
    })
}

/// [`default_parameters`] is [`BilateralParams::from_mesh`].
pub fn default_parameters<S: Real>(
    mesh: &HalfEdgeMesh<S>,
) -> Result<BilateralParams<S>, DenoiseError> {
    BilateralParams::from_mesh(mesh)
}

/// Mean and standard deviation of the offsets of `v`'s neighbours within `radius` over the
/// plane (v, n), and their count.
fn neighbourhood_spread<S: Real>(
    mesh: &HalfEdgeMesh<S>,
    v: VertexId,
    n: &Vector3<S>,
    radius: S,
    buf: &mut Neighbourhood<S>,
) -> Result<(S, S, usize), DenoiseError> {
    mesh.radius_neighbourhood(v, radius, buf);
    let found = buf.len().saturating_sub(1);
    let too_few = DenoiseError::TooFewNeighbours {
        vertex: v.index(),
        radius: radius.as_f64(),
        found,
        needed: 2,
    };
    if found < 2 || n.norm_squared() == S::zero() {
        return Err(too_few);
    }
    let p = mesh.position(v);
    let others = buf.vertices()[1..].iter().map(|&u| mesh.position(u));
    let (mean, sd) = offset_statistics(&p, n, others).ok_or(too_few)?;
    Ok((mean, sd, found))
}

/// The bilateral mesh denoiser of section 4.2.2, with the normals of section 4.2.5 and the
/// volume preservation of section 4.2.3.
///
/// One pass, for every vertex `v` at once (Jacobi: all from the previous pass's positions):
///
/// 1. `n` = the area-weighted mean of the face normals of `v`'s
///    [`normal_rings`](BilateralParams::normal_rings)-ring, normalised (or their mode, with
///    [`VertexNormals::MeanShift`]);
/// 2. the neighbours `q_i` = the vertices within ρ = 2σ_c of `v`, connected to it through the
///    mesh ([`HalfEdgeMesh::radius_neighbourhood`]), `v` left out;
/// 3. `v ← v + d·n`, with `d` the bilateral mean of the offsets `⟨n, q_i − v⟩`
///    ([`BilateralKernel::offset`], Eqs. 4.1–4.2; the sign is discussed there);
/// 4. with [`tangential_relaxation`](BilateralParams::tangential_relaxation), an interior
///    vertex also moves by the part of its umbrella vector (1-ring centroid − `v`) that is
///    tangent to `n`, times `min(1, (σ_s/σ_c) / `[`RELAXATION_NOISE`]`)` — a move within the
///    tangent plane that evens the vertices out and removes the sideways drift of moves
///    along tilted normals, as strong as the noise that causes the drift;
///
/// then, on a closed mesh with [`preserve_volume`](BilateralParams::preserve_volume), the
/// enclosed volume is restored ([`crate::volume`]). Boundaries need no special case (section
/// 4.2.4): a border vertex has neighbours on one side only, and still moves only along its
/// normal, so the border neither shrinks inwards nor drifts.
///
/// Vertices are processed in parallel (rayon); each reads only the previous positions and
/// sums its neighbours in the mesh's breadth-first order, so the result has the same bits
/// at any thread count. A vertex without a normal (isolated, or all faces degenerate) stays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BilateralDenoiser<S: Real> {
    params: BilateralParams<S>,
    kernel: BilateralKernel<S>,
}

impl<S: Real> BilateralDenoiser<S> {
    /// A denoiser with `params`: σ_c and σ_s finite and positive, `normal_rings ≥ 1`.
    pub fn new(params: BilateralParams<S>) -> Result<Self, DenoiseError> {
        if params.normal_rings == 0 {
            return Err(DenoiseError::InvalidParameter {
                name: "normals-ring",
                value: "0".into(),
                reason: "normals need at least the 1-ring",
            });
        }
        if let VertexNormals::MeanShift { sigma } = params.normals {
            positive("normal-sigma", sigma)?;
        }
        Ok(BilateralDenoiser {
            kernel: BilateralKernel::new(params.sigma_c, params.sigma_s)?,
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &BilateralParams<S> {
        &self.params
    }

    /// [`Smoother::smooth`], with the passes that were run and the σ_s of each.
    pub fn smooth_reporting(
        &self,
        mesh: &HalfEdgeMesh<S>,
    ) -> Result<(Vec<Point3<S>>, Passes<S>), DenoiseError> {
        let layout = Layout::new(mesh);
        let mut work = layout.gather(mesh.positions());
        let triangles = if self.preserves_volume_of(mesh) {
            layout.triangles()
        } else {
            &[]
        };
        let target = crate::surface::volume_and_centroid(&work, triangles).0;
        let mut buffers = PassBuffers {
            graph: matches!(self.params.normals, VertexNormals::Filtered { .. })
                .then(|| FaceGraph::new(mesh)),
            area: vec![FaceArea::new(Vector3::zeros()); layout.triangles().len()],
            normals: vec![Vector3::zeros(); layout.vertex_count()],
            visits: Scratch::new(Visits::default),
            neighbours: None,
            radius2: self.kernel.radius() * self.kernel.radius(),
        };
        let mut next = work.clone();
        let mut kernel = self.kernel;
        let mut passes = Passes {
            sigma_s: Vec::new(),
            spread: Vec::new(),
        };
        for iteration in 1..=self.params.iterations {
            self.normals(&layout, &work, &mut buffers);
            if self.params.adaptive && iteration > 1 {
                // Section 4.2.5's statistic again, over the current positions: σ_s follows
                // the noise that is left, and the passes stop once it no longer falls.
                let (Some(first), Some(last)) = (
                    passes.spread.first().copied(),
                    passes.spread.last().copied(),
                ) else {
                    break;
                };
                let Some(now) = spread(&layout, &work, &buffers) else {
                    break;
                };
                if now > ADAPTIVE_STOP * last {
                    break;
                }
                passes.spread.push(now);
                kernel = BilateralKernel::new(
                    self.params.sigma_c,
                    S::of_f64(self.params.sigma_s.as_f64() * now / first),
                )?;
            }
            self.filter(&kernel, &layout, &work, &mut buffers, &mut next);
            passes.sigma_s.push(kernel.sigma_s());
            if self.params.adaptive && iteration == 1 {
                match spread(&layout, &work, &buffers) {
                    Some(m) => passes.spread.push(m),
                    None => passes.spread.clear(),
                }
            }
            check_finite(&next, iteration).map_err(|e| match e {
                DenoiseError::NonFinite { vertex, iteration } => DenoiseError::NonFinite {
                    vertex: layout.mesh_vertex(vertex),
                    iteration,
                },
                other => other,
            })?;
            if !triangles.is_empty() {
                restore_volume(&mut next, triangles, target)?;
            }
            std::mem::swap(&mut work, &mut next);
        }
        Ok((layout.scatter(&work), passes))
    }

    /// True when smoothing `mesh` will restore its volume after each pass: preservation is
    /// on and the mesh is closed.
    pub fn preserves_volume_of(&self, mesh: &HalfEdgeMesh<S>) -> bool {
        self.params.preserve_volume && mesh.is_closed()
    }

    /// The first half of a pass: the face area vectors and the unit vertex normals of
    /// `positions` into `work` (internal numbering).
    fn normals(&self, layout: &Layout, positions: &[Point3<S>], work: &mut PassBuffers<S>) {
        // Twice the area-weighted normal of every face, and its length, once per pass.
        work.area
            .par_iter_mut()
            .zip(layout.triangles().par_iter())
            .for_each(|(a, t)| {
                let [p, q, r] = t.map(|i| positions[i as usize]);
                *a = FaceArea::new((q - p).cross(&(r - p)));
            });
        if let (VertexNormals::Filtered { steps }, Some(graph)) = (self.params.normals, &work.graph)
            && steps > 0
        {
            // The face normals filtered over the graph's own face numbering (the layout keeps
            // the mesh's), each then weighted by its face's current area.
            let field = FaceField::new(graph, &layout.scatter(positions));
            let filter = BilateralNormals::<S>::default();
            let mut normals = field.normals.clone();
            for _ in 0..steps {
                let noise = median_normal_difference(graph, &normals);
                normals = filter.step(graph, &field, &normals, noise);
            }
            for (k, n) in normals.iter().enumerate() {
                let a = &mut work.area[graph.mesh_face(k)];
                *a = FaceArea::new(n * a.length);
            }
        }
        // The vertex normals from the faces of their k-rings (zero where there is none).
        let (rings, how, area) = (self.params.normal_rings, self.params.normals, &work.area);
        work.visits.fill(&mut work.normals, |i, visits| {
            if rings == 1 {
                how.of(layout.faces(i), area)
            } else {
                how.of(k_ring_faces(layout, i, rings, visits), area)
            }
        });
    }

    /// The second half of a pass: the new position of every vertex from `positions` and the
    /// normals in `work` (Jacobi), written to `next`, with `kernel`. The first pass gathers
    /// the neighbourhoods as it goes (from the input positions); later passes reuse them,
    /// each neighbour counted while it is still within ρ.
    fn filter(
        &self,
        kernel: &BilateralKernel<S>,
        layout: &Layout,
        positions: &[Point3<S>],
        work: &mut PassBuffers<S>,
        next: &mut [Point3<S>],
    ) {
        let limit = self.kernel.radius() * self.kernel.radius();
        let normals = &work.normals;
        let relax = self.params.tangential_relaxation;
        let step = relaxation_step(kernel);
        let update = |i: usize, near: &[u32], batch: &mut Batch<S>| {
            let (p, n) = (positions[i], normals[i]);
            let mut acc = Accumulator::new();
            for chunk in near.chunks(BATCH) {
                // Every neighbour is written to the next slot, and counted while within ρ.
                let mut within = 0;
                for &w in chunk {
                    let d = positions[w as usize] - p;
                    let d2 = d.norm_squared();
                    batch.put(within, kernel, &n, &d, d2);
                    within += usize::from(d2 <= limit);
                }
                acc.add_batch(batch, within);
            }
            // A vertex without a normal has offsets of zero and stays.
            let moved = p + n * acc.offset();
            if relax && !layout.is_border(i) {
                moved + tangential_relaxation(layout.ring(i), positions, &p, &n) * step
            } else {
                moved
            }
        };
        if work.neighbours.is_none() {
            let blocks = next
                .par_chunks_mut(BLOCK)
                .enumerate()
                .map(|(c, out)| {
                    let (mut visits, mut batch) = (work.visits.slot(), Batch::new());
                    let mut rows = Rows32::for_block();
                    for (k, q) in out.iter_mut().enumerate() {
                        let i = c * BLOCK + k;
                        let near = visits.radius_search(layout, positions, i, limit);
                        rows.push(near);
                        *q = update(i, near, &mut batch);
                    }
                    rows
                })
                .collect();
            work.neighbours = Some(Neighbours::from_blocks(blocks));
        } else if let Some(neighbours) = &work.neighbours {
            next.par_chunks_mut(BLOCK).enumerate().for_each(|(c, out)| {
                let mut batch = Batch::new();
                for (k, q) in out.iter_mut().enumerate() {
                    let i = c * BLOCK + k;
                    *q = update(i, neighbours.of(i), &mut batch);
                }
            });
        }
    }
}

/// The noise, as σ_s / σ_c, from which [`relaxation_step`] relaxes fully: at 0.3 the noise
/// tilts area-weighted 1-ring normals by about 17° (a tilt of about 0.94 σ_s/σ_c radians:
/// the area vectors of the ring's faces turn by the noise's height differences across
/// them), and a move along them drifts sideways by a tenth of an edge or more.
pub const RELAXATION_NOISE: f64 = 0.3;

/// The fraction of the tangential umbrella vector that a pass with `kernel` adds:
/// `min(1, (σ_s/σ_c) / RELAXATION_NOISE)`. The sideways drift that relaxation undoes grows
/// with the noise (the move along the normal times the normal's tilt), while on a mesh
/// that is nearly clean relaxing only slides the vertices along the surface, so the step
/// follows the noise that the pass's σ_s measures.
fn relaxation_step<S: Real>(kernel: &BilateralKernel<S>) -> S {
    let r = (kernel.sigma_s() / kernel.sigma_c()).as_f64() / RELAXATION_NOISE;
    S::of_f64(r.min(1.0))
}

/// The tangential part of the umbrella vector of a vertex at `p` with unit normal `n` and
/// 1-ring `ring`: `u − ⟨n, u⟩ n` with `u` = the ring's centroid − `p` (zero without a
/// normal or a ring). Adding it moves the vertex within its tangent plane only, so to first
/// order the surface keeps its shape while the vertices even out.
fn tangential_relaxation<S: Real>(
    ring: &[u32],
    positions: &[Point3<S>],
    p: &Point3<S>,
    n: &Vector3<S>,
) -> Vector3<S> {
    if ring.is_empty() {
        return Vector3::zeros();
    }
    let sum = ring
        .iter()
        .fold(Vector3::zeros(), |s, &w| s + (positions[w as usize] - p));
    let u = sum / S::of_usize(ring.len());
    u - n * n.dot(&u)
}

/// What [`BilateralDenoiser::smooth_reporting`] ran.
#[derive(Clone, Debug, PartialEq)]
pub struct Passes<S: Real> {
    /// The σ_s of each pass run (all equal unless [`BilateralParams::adaptive`]).
    pub sigma_s: Vec<S>,
    /// With [`BilateralParams::adaptive`]: the measured spread (the median offset deviation
    /// of [`BilateralParams::from_mesh`]) before each pass run, in order; empty otherwise.
    pub spread: Vec<f64>,
}

impl<S: Real> Passes<S> {
    /// The number of passes run.
    pub fn count(&self) -> usize {
        self.sigma_s.len()
    }
}

/// [`BilateralParams::adaptive`] stops before a pass when the measured spread is above this
/// fraction of the previous pass's: a pass that would lower it by less than 15% is not run.
pub const ADAPTIVE_STOP: f64 = 0.85;

/// The median over the vertices of the standard deviation of the offsets of their
/// neighbours within ρ over their tangent planes, at `positions` with the normals in `work`:
/// [`BilateralParams::from_mesh`]'s statistic over the filter's own neighbourhoods (which
/// the first pass gathered). `None` when no vertex has two neighbours with a spread.
fn spread<S: Real>(layout: &Layout, positions: &[Point3<S>], work: &PassBuffers<S>) -> Option<f64> {
    let neighbours = work.neighbours.as_ref()?;
    let limit = work.radius2;
    let sds: Vec<f64> = (0..layout.vertex_count())
        .into_par_iter()
        .filter_map(|i| {
            let (p, n) = (positions[i], work.normals[i]);
            if n == Vector3::zeros() {
                return None;
            }
            let near = neighbours
                .of(i)
                .iter()
                .map(|&w| positions[w as usize])
                .filter(|q| (q - p).norm_squared() <= limit);
            let (_, sd) = offset_statistics(&p, &n, near.clone())?;
            (near.count() >= 2 && sd > S::zero()).then(|| sd.as_f64())
        })
        .collect();
    median(sds)
}

/// Twice the area-weighted normal of a face, and its length (twice the face's area), taken
/// once per pass for the vertices around it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FaceArea<S: Real> {
    vector: Vector3<S>,
    length: S,
}

impl<S: Real> FaceArea<S> {
    fn new(vector: Vector3<S>) -> Self {
        FaceArea {
            vector,
            length: vector.norm(),
        }
    }
}

/// The flat arrays of a pass, made once per [`Smoother::smooth`] call.
struct PassBuffers<S: Real> {
    /// The face graph, for [`VertexNormals::Filtered`].
    graph: Option<FaceGraph>,
    /// Twice the area-weighted normal of every face, with its length.
    area: Vec<FaceArea<S>>,
    /// The unit normal of every internal vertex (zero where it has none).
    normals: Vec<Vector3<S>>,
    /// Visit marks for the searches (the neighbourhoods, the k-ring normals).
    visits: Scratch<Visits>,
    /// The radius neighbourhoods, gathered by the first pass from the input positions.
    neighbours: Option<Neighbours>,
    /// ρ².
    radius2: S,
}

impl<S: Real> Smoother<S> for BilateralDenoiser<S> {
    fn name(&self) -> String {
        format!(
            "bilateral(σc={:.4}, σs={:.4}, {}{} it, {}-ring {} normals{}{})",
            self.params.sigma_c.as_f64(),
            self.params.sigma_s.as_f64(),
            if self.params.adaptive {
                "adaptive, at most "
            } else {
                ""
            },
            self.params.iterations,
            self.params.normal_rings,
            match self.params.normals {
                VertexNormals::AreaWeighted => "area-weighted".to_string(),
                VertexNormals::MeanShift { sigma } =>
                    format!("mean-shift σn={:.2}", sigma.as_f64()),
                VertexNormals::Filtered { steps } =>
                    format!("bilateral-filtered ({steps} steps) area-weighted"),
            },
            if self.params.tangential_relaxation {
                ", tangential relaxation"
            } else {
                ""
            },
            if self.params.preserve_volume {
                ", volume kept"
            } else {
                ""
            }
        )
    }

    fn smooth(&self, mesh: &HalfEdgeMesh<S>) -> Result<Vec<Point3<S>>, DenoiseError> {
        self.smooth_reporting(mesh).map(|(p, _)| p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tilt(n: Vector3<f64>) -> f64 {
        n.z.clamp(-1.0, 1.0).acos().to_degrees()
    }

    #[test]
    fn filtered_normals_help_the_thesis_filter_at_high_noise() {
        // At noise 0.6 × the edge the 1-ring normals are tilted by about 40°, and each
        // pass moves the vertices along them; normals from bilaterally filtered faces are
        // tilted far less. Measured with seed 3 on the 12 × 12 cube: the thesis defaults
        // 23.86°, with 10 filtered steps 19.28° (the tuning set of BENCHMARKS.md: fandisk at
        // 0.6 19.7° → 15.5°, the closed bunny 20.1° → 11.0°); the bound asks 0.9 of the
        // defaults' error.
        use crate::normal_filter::tests::{cube, faces_of, noisy};
        let clean = cube::<f64>(12);
        let faces = faces_of(&clean);
        let noisy = noisy(&clean, 0.6);
        let defaults = BilateralParams::from_mesh(&noisy).unwrap();
        let run = |params: BilateralParams<f64>| {
            let out = BilateralDenoiser::new(params)
                .unwrap()
                .smooth(&noisy)
                .unwrap();
            crate::metrics::normal_error(&out, clean.positions(), &faces).unwrap()
        };
        let plain = run(defaults);
        let filtered = run(BilateralParams {
            normals: VertexNormals::Filtered { steps: 10 },
            ..defaults
        });
        println!("area-weighted {plain:.3}°, filtered {filtered:.3}°");
        assert!(filtered < 0.9 * plain, "{plain} -> {filtered}");
        // No steps is the area-weighted normal, to the bit.
        assert_eq!(
            run(BilateralParams {
                normals: VertexNormals::Filtered { steps: 0 },
                ..defaults
            }),
            plain
        );
    }

    #[test]
    fn mean_shift_normals_stay_with_the_majority_side() {
        // Four unit faces of one plane (normal z) and two of a plane at 90° (normal x), as
        // around a vertex beside a crease.
        let area = [
            Vector3::z(),
            Vector3::z(),
            Vector3::x(),
            Vector3::z(),
            Vector3::x(),
            Vector3::z(),
        ]
        .map(FaceArea::new);
        let faces: Vec<u32> = (0..6).collect();
        let weighted = VertexNormals::AreaWeighted.of(&faces, &area);
        // The area-weighted normal leans atan(2/4) = 26.57° towards the other side.
        assert!((tilt(weighted) - 26.565).abs() < 1e-3, "{}", tilt(weighted));
        // Three mean-shift steps at σ_n = 0.5 bring it within 1° of the side's own
        // normal (by hand: 4.8°, 0.74°, then about 0.1°).
        let shifted = VertexNormals::MeanShift { sigma: 0.5 }.of(&faces, &area);
        assert!(tilt(shifted) < 1.0, "{}", tilt(shifted));
        assert!((shifted.norm() - 1.0).abs() < 1e-12);
        // Faces that agree give their common normal either way; no faces give no normal.
        let flat = [FaceArea::new(Vector3::new(0.0, 0.0, 2.0)); 3];
        for how in [
            VertexNormals::AreaWeighted,
            VertexNormals::MeanShift { sigma: 0.5 },
        ] {
            assert_eq!(how.of(&[0, 1, 2], &flat), Vector3::z());
            assert_eq!(how.of(&[], &flat), Vector3::zeros());
        }
    }
}
