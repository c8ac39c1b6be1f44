//! The base point set P₀ (section 3.3.2): points of R whose local reference plane barely
//! changes when their own neighbourhood is taken away.
//!
//! With Q_i = {r_k : ‖r_k − r_i‖ > h} (Eq. 3.5), r_i is eligible when the normals of
//! H_R(r_i) and H_{Q_i}(r_i) are within a given angle. The points are visited in a seeded
//! random order; an eligible point that is still a candidate joins P₀, and its
//! h-neighbourhood leaves candidacy. Eligibility does not depend on the visiting state, so
//! it is computed in parallel for the next block of candidates, and the visit itself stays
//! sequential: the result is that of a purely sequential pass, at any thread count.

use pss_core::prelude::KdTreeIndex;
use pss_core::{Neighbour, Point3, SpatialIndex, Vector3};
use pss_mls::domain::QueryNeighbourhood;
use pss_mls::{BuiltinDomain, Gaussian, QueryPoint, ReferenceDomain, Weight, with_builtin_domain};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::PpssError;
use crate::surface::line_angle;

/// Candidates whose eligibility is computed per parallel block.
const BLOCK: usize = 2048;

/// How the base set is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseOptions {
    /// The neglect radius of the Gaussian weight of both planes; its h (radius/2.63) is the
    /// radius of the neighbourhood removed for Q_i and the spacing of P₀.
    pub radius: f64,
    /// The largest angle, in radians, between the normals of H_R(r_i) and H_{Q_i}(r_i).
    pub max_deviation: f64,
    /// The seed of the visiting order.
    pub seed: u64,
    /// The reference domain of the planes.
    pub domain: BuiltinDomain,
}

/// The indices into `points` of the base set, in visiting order.
pub fn select(
    points: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    options: &BaseOptions,
) -> Result<Vec<usize>, PpssError> {
    let weight = Gaussian::from_radius(options.radius)?;
    with_builtin_domain!(options.domain, |d| select_with(
        points, index, &weight, &d, options
    ))
}

fn select_with<D: ReferenceDomain<f64>>(
    points: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    weight: &Gaussian<f64>,
    domain: &D,
    options: &BaseOptions,
) -> Result<Vec<usize>, PpssError> {
    let n = points.len();
    let hole = weight.h();
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(options.seed));
    let mut candidate = vec![true; n];
    let mut chosen = Vec::new();
    let mut found = Vec::new();
    let mut next = 0;
    while next < order.len() {
        // The next block of points still in candidacy, their eligibility in parallel.
        let mut block = Vec::with_capacity(BLOCK);
        while next < order.len() && block.len() < BLOCK {
            if candidate[order[next]] {
                block.push(order[next]);
            }
            next += 1;
        }
        let eligible: Vec<bool> = block
            .par_iter()
            .map_init(Buffers::default, |buffers, &i| {
                eligible(
                    points,
                    index,
                    weight,
                    domain,
                    hole,
                    i,
                    options.max_deviation,
                    buffers,
                )
            })
            .collect();
        for (&i, &ok) in block.iter().zip(&eligible) {
            if !(ok && candidate[i]) {
                continue;
            }
            chosen.push(i);
            index.radius(&points[i], hole, &mut found);
            for nb in &found {
                candidate[nb.index] = false;
            }
        }
    }
    Ok(chosen)
}

#[derive(Default)]
struct Buffers {
    found: Vec<Neighbour<f64>>,
    offsets: Vec<Vector3<f64>>,
    indices: Vec<usize>,
}

/// Whether the planes of `points[i]` with and without its h-neighbourhood agree.
#[allow(clippy::too_many_arguments)]
fn eligible<D: ReferenceDomain<f64>>(
    points: &[Point3<f64>],
    index: &KdTreeIndex<f64>,
    weight: &Gaussian<f64>,
    domain: &D,
    hole: f64,
    i: usize,
    max_deviation: f64,
    b: &mut Buffers,
) -> bool {
    let h = weight.h();
    let radius = weight.radius();
    let r = points[i];
    let gather = (radius + domain.reach() * h) * (1.0 + 1e-5);
    index.radius(&r, gather, &mut b.found);
    let plane = |min_dist2: f64, b: &mut Buffers| {
        b.offsets.clear();
        b.indices.clear();
        for nb in b.found.iter().filter(|nb| nb.dist2 > min_dist2) {
            b.offsets.push(points[nb.index] - r);
            b.indices.push(nb.index);
        }
        let hood = QueryNeighbourhood {
            at: QueryPoint {
                index: Some(i),
                position: r.coords.into(),
            },
            offsets: &b.offsets,
            indices: &b.indices,
            hint: None,
            h,
            radius,
            covered: f64::INFINITY,
        };
        domain.find(&hood, weight).ok().map(|p| p.normal)
    };
    let Some(full) = plane(-1.0, b) else {
        return false;
    };
    let Some(holed) = plane(hole * hole, b) else {
        return false;
    };
    line_angle(&full, &holed) <= max_deviation
}
