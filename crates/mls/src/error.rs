//! Errors of pss-mls.

use std::fmt;

use thiserror::Error;

/// Where a projection was asked for: the query point, and its index when it came from a
/// batch ([`crate::MlsSurface::project_all`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QueryPoint {
    /// The index of the query in the batch, if it came from one.
    pub index: Option<usize>,
    /// The query point's coordinates, as `f64`.
    pub position: [f64; 3],
}

impl QueryPoint {
    /// A query point with no batch index.
    pub fn new(position: [f64; 3]) -> Self {
        QueryPoint {
            index: None,
            position,
        }
    }
}

impl fmt::Display for QueryPoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z] = self.position;
        match self.index {
            Some(i) => write!(f, "point {i} ({x}, {y}, {z})"),
            None => write!(f, "query ({x}, {y}, {z})"),
        }
    }
}

/// What can go wrong in building an MLS surface or projecting a point onto it.
///
/// Every failure of a projection is one of these values; the operator never returns NaN.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MlsError {
    /// The query point (or a given normal) has a NaN or infinite coordinate.
    #[error("{what} at {at} is not finite")]
    NonFinite {
        /// Which input: `"query point"` or `"normal"`.
        what: &'static str,
        /// The query.
        at: QueryPoint,
    },
    /// Fewer neighbours with non-zero weight than the step needs.
    #[error("{found} neighbours with non-zero weight at {at}, {needed} needed for {step}")]
    TooFewNeighbours {
        /// The query.
        at: QueryPoint,
        /// Neighbours found.
        found: usize,
        /// Neighbours needed.
        needed: usize,
        /// The step that needed them: `"the reference plane"` or `"a degree-2 fit"`, say.
        step: String,
    },
    /// The weighted covariance (Eq. 2.5) does not define a normal: its two smallest
    /// eigenvalues are not separated (points on a line, or an isotropic blob).
    #[error(
        "degenerate covariance at {at}: eigenvalues {eigenvalues:?} do not single out a normal"
    )]
    DegenerateCovariance {
        /// The query.
        at: QueryPoint,
        /// The eigenvalues of the weighted covariance, ascending.
        eigenvalues: [f64; 3],
    },
    /// Eq. 2.2 has no local minimum in t within the bracket ±h/2 (section 2.2.3): the query
    /// is farther than h/2 from the surface, or the neighbourhood holds no surface.
    #[error("no minimum of Eq. 2.2 for t in [-{half_bracket}, {half_bracket}] at {at}")]
    NoMinimum {
        /// The query.
        at: QueryPoint,
        /// Half the bracket, h/2.
        half_bracket: f64,
    },
    /// The projection moved r farther than the reference domain's assumptions allow: the
    /// thesis solver assumes r within about h/2 of its projection (section 2.2.3, extended
    /// to h where that bracket holds no minimum); the planes weighed from r, within the
    /// weight's radius, where their fit has data.
    #[error("projection of {at} moved it by {distance}, beyond the solver's reach {limit}")]
    OutOfReach {
        /// The query.
        at: QueryPoint,
        /// ‖P(r) − r‖.
        distance: f64,
        /// The largest move accepted.
        limit: f64,
    },
    /// q would leave the part of the neighbourhood gathered so far
    /// ([`crate::domain::QueryNeighbourhood::covered`]): the signal from a domain with a first
    /// reach ([`crate::domain::SpeedPaths::first_reach`]) that asks [`crate::MlsSurface`]
    /// to gather again at its full reach. The surface never returns it to a caller.
    #[error("at {at}, q would move by {distance}, beyond the {covered} gathered so far")]
    Uncovered {
        /// The query.
        at: QueryPoint,
        /// How far q would move from r.
        distance: f64,
        /// How far the gather covers.
        covered: f64,
    },
    /// The weighted least-squares system of the polynomial fit (Eq. 2.3) is too badly
    /// conditioned to trust its solution.
    #[error(
        "degree-{degree} fit at {at} is ill-conditioned: condition {condition:e} exceeds {limit:e}"
    )]
    IllConditioned {
        /// The query.
        at: QueryPoint,
        /// The polynomial degree tried last.
        degree: usize,
        /// The 1-norm condition number of the scaled normal equations (infinite if singular).
        condition: f64,
        /// The largest condition accepted.
        limit: f64,
    },
    /// A parameter is out of its valid range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value, as given.
        value: String,
        /// What it must be instead.
        reason: &'static str,
    },
}
