//! Van der Waals attraction between two spheres at small separation
//! (Hamaker, Derjaguin approximation):
//!
//! F = A R_ij / (6 d²),   R_ij = R_i R_j / (R_i + R_j),   attractive,
//!
//! with the surface gap d floored at d_min (so the force is constant in
//! overlap) and cut off for d ≥ d_cut (docs/DESIGN.md §2). Potential
//! U = −A R_ij/6 (1/d − 1/d_cut) for d_min ≤ d < d_cut, continued linearly
//! below d_min.

use super::law::{At, Pair, PairLaw};
use super::PairTerm;

/// Van der Waals attraction with a gap floor and a cut-off.
#[derive(Clone, Copy, Debug)]
pub struct Vdw {
    /// Hamaker constant A in J.
    pub hamaker: f64,
    /// Gap floor d_min in m.
    pub min_gap: f64,
    /// Cut-off gap d_cut in m.
    pub cutoff_gap: f64,
}

impl Vdw {
    /// Whether the gap is below the cut-off (where the attraction acts).
    #[inline(always)]
    pub fn within(&self, gap: f64) -> bool {
        gap < self.cutoff_gap
    }

    /// Potential (J), zero at the cut-off.
    pub fn potential(&self, gap: f64, r_red: f64) -> f64 {
        if !self.within(gap) {
            return 0.0;
        }
        let a = self.hamaker * r_red / 6.0;
        if gap > self.min_gap {
            -a * (1.0 / gap - 1.0 / self.cutoff_gap)
        } else {
            let at_floor = -a * (1.0 / self.min_gap - 1.0 / self.cutoff_gap);
            at_floor + a / (self.min_gap * self.min_gap) * (gap - self.min_gap)
        }
    }
}

/// Constant: the pair's prefactor A R_ij / 6.
impl PairLaw for Vdw {
    type Const = f64;

    #[inline]
    fn consts(&self, pair: &Pair) -> f64 {
        self.hamaker * pair.r_red() / 6.0
    }

    #[inline(always)]
    fn acts(&self, _c: &f64, gap: f64) -> bool {
        self.within(gap)
    }

    #[inline]
    fn reach(&self, _c: &f64) -> f64 {
        self.cutoff_gap
    }

    /// s = (A R_ij / 6) / max(d, d_min)².
    #[inline]
    fn force(&self, c: &f64, at: &At) -> f64 {
        if !self.within(at.gap) {
            return 0.0;
        }
        let d = at.gap.max(self.min_gap);
        c / (d * d)
    }

    /// s = [`PairLaw::force`], ds/dL = −2s/d above the floor, 0 on it.
    #[inline]
    fn term(&self, c: &f64, at: &At) -> PairTerm {
        let s = self.force(c, at);
        PairTerm {
            s,
            ds_dl: if at.gap > self.min_gap {
                -2.0 * s / at.gap
            } else {
                0.0
            },
            ds_dvn: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forces::law::term_of;

    #[test]
    fn value_floor_and_cutoff() {
        let v = Vdw {
            hamaker: 1e-20,
            min_gap: 1e-9,
            cutoff_gap: 1e-7,
        };
        let r = 5e-8;
        // a pair of reduced radius r: R_i = R_j = 2r
        let pair = Pair {
            i: 0,
            j: 1,
            ri: 2.0 * r,
            rj: 2.0 * r,
            mi: 1.0,
            mj: 1.0,
        };
        let s = |gap: f64| term_of(&Some(v), &pair, &At::new(1.0, gap, 0.0), false).s;
        // A R/(6 d²) at d = 1e-9: 1e-20·5e-8/6e-18 = 8.333e-11 N (reference case E)
        assert!((s(1e-9) - 8.333333333333333e-11).abs() < 1e-24);
        assert_eq!(s(-3e-9), s(1e-9));
        assert!((s(2e-9) - 8.333333333333333e-11 / 4.0).abs() < 1e-24);
        assert_eq!(s(1e-7), 0.0);
        assert!(s(5e-9) > 0.0, "attractive");
        // F = −dU/dL (dL = dd)
        let h = 1e-14;
        let du = (v.potential(5e-9 + h, r) - v.potential(5e-9 - h, r)) / (2.0 * h);
        assert!((du - s(5e-9)).abs() < 1e-6 * du);
    }
}
