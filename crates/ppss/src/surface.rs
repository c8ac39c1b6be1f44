//! The MLS machinery that encoder and decoder share: the surface recipe, the local models
//! H_P(x) and g_P(x) of a level's points (Eqs. 3.1, 3.2), and the encoder's fit g_R over a
//! given plane (section 3.3.1).
//!
//! Everything here goes through `pss_mls`'s batch projection, whose results are the same
//! bits at any thread count; the decoder depends on that.

use pss_core::prelude::KdTreeIndex;
use pss_core::{Neighbour, Point3, SpatialIndex, Vector3};
use pss_mls::fit::{LocalSample, fit_polynomial};
use pss_mls::{
    BuiltinDomain, Degree, FitOptions, Frame, Gaussian, MlsSurface, Polynomial, QueryPoint, Weight,
    with_builtin_domain,
};
use rayon::prelude::*;

use crate::error::PpssError;

/// Queries projected per batch call: bounds the memory of the full projections held at
/// once (about 400 bytes each) without changing any result.
pub const BATCH: usize = 1 << 14;

/// The code of a domain in a `.ppss` header.
pub(crate) fn domain_code(domain: BuiltinDomain) -> u8 {
    match domain {
        BuiltinDomain::Thesis => 0,
        BuiltinDomain::Pca => 1,
        BuiltinDomain::Fixed => 2,
    }
}

/// The domain of a header code.
pub(crate) fn domain_of_code(code: u8) -> Option<BuiltinDomain> {
    match code {
        0 => Some(BuiltinDomain::Thesis),
        1 => Some(BuiltinDomain::Pca),
        2 => Some(BuiltinDomain::Fixed),
        _ => None,
    }
}

/// The MLS surface of a level: a Gaussian weight (Eq. 2.4) of neglect radius `radius`,
/// the reference domain and the polynomial degree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Recipe {
    /// The reference domain.
    pub domain: BuiltinDomain,
    /// The polynomial's total degree (Eq. 3.2).
    pub degree: Degree,
}

/// The local model of a point x with respect to a point set P: the plane H_P(x) as a frame
/// (origin q, normal n, tangents by the one fixed rule) and the polynomial g_P(x) over it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalModel {
    /// H_P(x): origin q, normal n, tangents u, v.
    pub frame: Frame<f64>,
    /// g_P(x) over the frame.
    pub polynomial: Polynomial<f64>,
}

impl LocalModel {
    /// The point at tangent coordinates (x, y) lifted onto the polynomial, plus `delta`
    /// along the normal: q + x·u + y·v + (g(x, y) + Δ)·n (Eqs. 3.3 and 3.6 at the origin).
    pub fn lift(&self, x: f64, y: f64, delta: f64) -> Point3<f64> {
        self.frame
            .to_world(x, y, self.polynomial.value(x, y) + delta)
    }
}

/// The local models of `queries` with respect to the surface of `points` under `recipe`
/// and a Gaussian of neglect radius `radius`: `None` where the surface has no model there
/// (too few neighbours, no plane). `index` is built over `points`. In batches of
/// [`BATCH`], in parallel; the same bits at any thread count.
pub fn local_models(
    points: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    radius: f64,
    recipe: Recipe,
    queries: &[Point3<f64>],
) -> Result<Vec<Option<LocalModel>>, PpssError> {
    let weight = Gaussian::from_radius(radius)?;
    with_builtin_domain!(recipe.domain, |d| models_with(
        points,
        index,
        weight,
        d,
        recipe.degree,
        queries
    ))
}

fn models_with<D: pss_mls::ReferenceDomain<f64>>(
    points: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    weight: Gaussian<f64>,
    domain: D,
    degree: Degree,
    queries: &[Point3<f64>],
) -> Result<Vec<Option<LocalModel>>, PpssError> {
    let surface = MlsSurface::new(points, index, weight, domain, degree)?;
    let mut out = Vec::with_capacity(queries.len());
    for chunk in queries.chunks(BATCH) {
        let projected = surface.project_all(chunk, None)?;
        out.extend(projected.into_iter().map(|r| {
            r.ok().map(|p| LocalModel {
                frame: p.frame,
                polynomial: p.polynomial,
            })
        }));
    }
    Ok(out)
}

/// A projected point and the surface normal there.
pub type OnSurface = (Point3<f64>, Vector3<f64>);

/// The MLS projection of each of `queries` onto the surface of `points` (the reference
/// S_R, in the encoder) and the surface normal there, or `None` where it does not
/// project. In parallel, through the lean batch projection, [`BATCH`] queries at a time
/// (to bound the batch's buffers).
pub fn project_onto(
    points: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    radius: f64,
    recipe: Recipe,
    queries: &[Point3<f64>],
) -> Result<Vec<Option<OnSurface>>, PpssError> {
    let weight = Gaussian::from_radius(radius)?;
    with_builtin_domain!(recipe.domain, |d| {
        let surface = MlsSurface::new(points, index, weight, d, recipe.degree)?;
        let mut out = Vec::with_capacity(queries.len());
        for chunk in queries.chunks(BATCH) {
            out.extend(
                surface
                    .project_points(chunk, None)?
                    .into_iter()
                    .map(Result::ok),
            );
        }
        Ok(out)
    })
}

/// The encoder's side of Eq. 3.4: g_R(0, 0), the height over each frame of the polynomial
/// fitted to the reference points R (weighted by a Gaussian of neglect radius `radius`
/// about the frame's origin, Eq. 3.2), or `None` where R cannot support the fit there.
pub fn reference_heights(
    reference: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    radius: f64,
    degree: Degree,
    frames: &[Frame<f64>],
) -> Result<Vec<Option<f64>>, PpssError> {
    let weight = Gaussian::from_radius(radius)?;
    let h = weight.h();
    let options = FitOptions::default();
    Ok(frames
        .par_iter()
        .map_init(
            || (Vec::<Neighbour<f64>>::new(), Vec::<LocalSample>::new()),
            |(found, samples), frame| {
                index.radius(&frame.origin, radius, found);
                samples.clear();
                samples.extend(found.iter().map(|n| {
                    let local = frame.to_local(&reference[n.index]);
                    LocalSample {
                        x: local.x,
                        y: local.y,
                        f: local.z,
                        w: weight.eval(n.dist2, n.index).0,
                    }
                }));
                let at = QueryPoint {
                    index: None,
                    position: frame.origin.coords.into(),
                };
                fit_polynomial(samples, degree, h, &options, at)
                    .ok()
                    .map(|fit| fit.polynomial.value(0.0, 0.0))
            },
        )
        .collect())
}

/// The mean distance from each point to its six nearest others, in `f64`: the spacing
/// from which the default radii and the refinement's ρ follow.
pub fn mean_spacing(points: &[Point3<f64>], index: &KdTreeIndex<f64>) -> Result<f64, PpssError> {
    let spacing = pss_core::mean_spacing_with(points, index, pss_mls::surface::SPACING_NEIGHBOURS)
        .filter(|s| s.is_finite() && *s > 0.0)
        .ok_or_else(|| {
            PpssError::Input("the points have no spacing (fewer than two distinct points)".into())
        })?;
    Ok(spacing)
}

/// A unit vector's deviation from another, up to orientation: the angle between the lines.
pub fn line_angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.dot(b).abs().min(1.0).acos()
}
