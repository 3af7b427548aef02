//! Van der Waals attraction between two spheres at small separation
//! (Hamaker, Derjaguin approximation):
//!
//! F = A R_ij / (6 d²),   R_ij = R_i R_j / (R_i + R_j),   attractive,
//!
//! with the surface gap d floored at d_min (so the force is constant in
//! overlap) and cut off for d ≥ d_cut (docs/DESIGN.md §2). Potential
//! U = −A R_ij/6 (1/d − 1/d_cut) for d_min ≤ d < d_cut, continued linearly
//! below d_min.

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
    /// Whether the attraction acts at surface gap `gap` (below the cut-off).
    #[inline(always)]
    pub fn acts(&self, gap: f64) -> bool {
        gap < self.cutoff_gap
    }

    /// Pair term at surface gap `gap` for reduced radius `r_red`.
    #[inline]
    pub fn term(&self, gap: f64, r_red: f64) -> PairTerm {
        if !self.acts(gap) {
            return PairTerm::default();
        }
        if gap > self.min_gap {
            let s = self.hamaker * r_red / (6.0 * gap * gap);
            PairTerm {
                s,
                ds_dl: -2.0 * s / gap,
                ds_dvn: 0.0,
            }
        } else {
            PairTerm {
                s: self.hamaker * r_red / (6.0 * self.min_gap * self.min_gap),
                ds_dl: 0.0,
                ds_dvn: 0.0,
            }
        }
    }

    /// A R_ij / 6, the pair's prefactor.
    #[inline]
    pub fn prefactor(&self, r_red: f64) -> f64 {
        self.hamaker * r_red / 6.0
    }

    /// The force alone from the prefactor: the hot path of the force loop.
    #[inline]
    pub fn force(&self, gap: f64, prefactor: f64) -> f64 {
        if !self.acts(gap) {
            return 0.0;
        }
        let d = gap.max(self.min_gap);
        prefactor / (d * d)
    }

    /// Potential (J), zero at the cut-off.
    pub fn potential(&self, gap: f64, r_red: f64) -> f64 {
        if !self.acts(gap) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_floor_and_cutoff() {
        let v = Vdw {
            hamaker: 1e-20,
            min_gap: 1e-9,
            cutoff_gap: 1e-7,
        };
        let r = 5e-8;
        // A R/(6 d²) at d = 1e-9: 1e-20·5e-8/6e-18 = 8.333e-11 N (reference case E)
        assert!((v.term(1e-9, r).s - 8.333333333333333e-11).abs() < 1e-24);
        assert_eq!(v.term(-3e-9, r).s, v.term(1e-9, r).s);
        assert!((v.term(2e-9, r).s - 8.333333333333333e-11 / 4.0).abs() < 1e-24);
        assert_eq!(v.term(1e-7, r).s, 0.0);
        assert!(v.term(5e-9, r).s > 0.0, "attractive");
        // F = −dU/dL (dL = dd)
        let h = 1e-14;
        let du = (v.potential(5e-9 + h, r) - v.potential(5e-9 - h, r)) / (2.0 * h);
        assert!((du - v.term(5e-9, r).s).abs() < 1e-6 * du);
    }
}
