//! Two f64 lanes with lane-wise arithmetic: what one SSE2 register of the x86-64 baseline
//! holds, for the sums over neighbours that run two neighbours at once.

use std::ops::{Add, Mul, Sub};

/// Two f64 values, one a neighbour, with lane-wise arithmetic (each lane rounded as the
/// scalar operation rounds it): the compiler keeps one in an SSE2 register.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Lanes(pub(crate) [f64; 2]);

impl Lanes {
    /// Both lanes `v`.
    #[inline(always)]
    pub(crate) fn splat(v: f64) -> Self {
        Lanes([v, v])
    }

    /// The lanes where `keep` is true, zero elsewhere.
    #[inline(always)]
    pub(crate) fn keep(self, keep: [bool; 2]) -> Self {
        Lanes([
            if keep[0] { self.0[0] } else { 0.0 },
            if keep[1] { self.0[1] } else { 0.0 },
        ])
    }

    /// Which lanes are above zero (false for NaN).
    #[inline(always)]
    pub(crate) fn positive(self) -> [bool; 2] {
        [self.0[0] > 0.0, self.0[1] > 0.0]
    }

    /// The sum of the two lanes: the even neighbours' sum plus the odd neighbours'.
    #[inline(always)]
    pub(crate) fn total(self) -> f64 {
        self.0[0] + self.0[1]
    }
}

impl Add for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn add(self, o: Lanes) -> Lanes {
        Lanes([self.0[0] + o.0[0], self.0[1] + o.0[1]])
    }
}

impl Sub for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn sub(self, o: Lanes) -> Lanes {
        Lanes([self.0[0] - o.0[0], self.0[1] - o.0[1]])
    }
}

impl Mul for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn mul(self, o: Lanes) -> Lanes {
        Lanes([self.0[0] * o.0[0], self.0[1] * o.0[1]])
    }
}
