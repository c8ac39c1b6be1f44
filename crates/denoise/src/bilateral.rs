//! Bilateral mesh denoising (thesis section 4.2): each vertex moves along its normal by the
//! bilateral mean of its neighbours' offsets over its tangent plane.

use pss_core::mesh::{HalfEdgeMesh, Neighbourhood, VertexId};
use pss_core::{Point3, Real, Vector3};
use rayon::prelude::*;

use crate::error::{DenoiseError, positive};
use crate::kernel::{Accumulator, BilateralKernel, offset_statistics};
use crate::layout::{Layout, Visits, k_ring_face_sum};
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
    /// - [`DEFAULT_ITERATIONS`] passes, 1-ring normals, volume preservation on.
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
///    [`normal_rings`](BilateralParams::normal_rings)-ring, normalised;
/// 2. the neighbours `q_i` = the vertices within ρ = 2σ_c of `v`, connected to it through the
///    mesh ([`HalfEdgeMesh::radius_neighbourhood`]), `v` left out;
/// 3. `v ← v + d·n`, with `d` the bilateral mean of the offsets `⟨n, q_i − v⟩`
///    ([`BilateralKernel::offset`], Eqs. 4.1–4.2; the sign is discussed there);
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
        Ok(BilateralDenoiser {
            kernel: BilateralKernel::new(params.sigma_c, params.sigma_s)?,
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &BilateralParams<S> {
        &self.params
    }

    /// True when smoothing `mesh` will restore its volume after each pass: preservation is
    /// on and the mesh is closed.
    pub fn preserves_volume_of(&self, mesh: &HalfEdgeMesh<S>) -> bool {
        self.params.preserve_volume && mesh.is_closed()
    }

    /// One pass: the new position of every vertex from `positions` (Jacobi), written to
    /// `next`; both in `layout`'s numbering.
    fn pass(
        &self,
        layout: &Layout,
        positions: &[Point3<S>],
        scratch: &Scratch<Visits>,
        next: &mut [Point3<S>],
    ) {
        let area_vectors: Vec<Vector3<S>> = layout
            .triangles()
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                (b - a).cross(&(c - a))
            })
            .collect();
        let rings = self.params.normal_rings;
        let rho = self.kernel.radius();
        let limit = rho * rho;
        scratch.fill(next, |i, visits| {
            let p = positions[i];
            let sum = if rings == 1 {
                layout
                    .faces(i)
                    .iter()
                    .fold(Vector3::zeros(), |s, &f| s + area_vectors[f as usize])
            } else {
                k_ring_face_sum(layout, i, rings, &area_vectors, visits)
            };
            let len = sum.norm();
            if !greater(len, S::zero()) {
                return p;
            }
            let n = sum / len;
            // The radius neighbourhood (HalfEdgeMesh::radius_neighbourhood: breadth-first
            // through vertices within ρ), each neighbour filtered as the search accepts it.
            visits.begin(layout);
            visits.visit_vertex(i as u32);
            visits.queue.push(i as u32);
            let mut acc = Accumulator::new();
            let mut head = 0;
            while head < visits.queue.len() {
                let u = visits.queue[head] as usize;
                for &w in layout.ring(u) {
                    if visits.visit_vertex(w) {
                        let d = positions[w as usize] - p;
                        let d2 = d.norm_squared();
                        if d2 <= limit {
                            visits.queue.push(w);
                            acc.add(&self.kernel, &n, &d, d2);
                        }
                    }
                }
                head += 1;
            }
            p + n * acc.offset()
        });
    }
}

impl<S: Real> Smoother<S> for BilateralDenoiser<S> {
    fn name(&self) -> String {
        format!(
            "bilateral(σc={:.4}, σs={:.4}, {} it, {}-ring normals{})",
            self.params.sigma_c.as_f64(),
            self.params.sigma_s.as_f64(),
            self.params.iterations,
            self.params.normal_rings,
            if self.params.preserve_volume {
                ", volume kept"
            } else {
                ""
            }
        )
    }

    fn smooth(&self, mesh: &HalfEdgeMesh<S>) -> Result<Vec<Point3<S>>, DenoiseError> {
        let layout = Layout::new(mesh);
        let mut work = layout.gather(mesh.positions());
        let triangles = if self.preserves_volume_of(mesh) {
            layout.mesh_triangles()
        } else {
            &[]
        };
        let target = crate::surface::volume_and_centroid(&work, triangles).0;
        let scratch = Scratch::new(Visits::default);
        let mut next = work.clone();
        for iteration in 1..=self.params.iterations {
            self.pass(&layout, &work, &scratch, &mut next);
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
        Ok(layout.scatter(&work))
    }
}
