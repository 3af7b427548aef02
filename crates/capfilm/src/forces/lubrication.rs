//! Normal lubrication force between two spheres (Reynolds, leading term):
//!
//! F = −6π μ R_ij² v_n / d,   for 0 < d < d_lub (default d_lub = R_ij),
//!
//! with v_n = (v_j − v_i)·n (negative on approach, so F is repulsive then),
//! the gap d floored at d_min; in overlap the contact dashpot takes over,
//! unless `through_contact` keeps it acting with d = d_min (docs/DESIGN.md §2).

use super::law::{At, Pair, PairLaw};
use super::PairTerm;

/// Normal lubrication with a gap floor and a range.
#[derive(Clone, Copy, Debug)]
pub struct Lubrication {
    /// 6π μ in Pa s.
    pub six_pi_mu: f64,
    /// Gap floor d_min in m.
    pub min_gap: f64,
    /// Range in units of the reduced radius: active for d < range · R_ij.
    pub range_factor: f64,
    /// Keep acting in overlap (gap floored at d_min).
    pub through_contact: bool,
}

impl Lubrication {
    /// The gap the force sees: max(d, d_min).
    #[inline(always)]
    pub fn floored(&self, gap: f64) -> f64 {
        gap.max(self.min_gap)
    }
}

/// Constants of one pair: 6πμ R_ij² and the range d_lub.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LubConst {
    /// 6πμ R_ij² (over m_ij in the damping split), kg m/s (m/s).
    pub prefactor: f64,
    /// d_lub = range_factor R_ij, m.
    pub range: f64,
}

impl PairLaw for Lubrication {
    type Const = LubConst;

    const VISCOUS: bool = true;

    #[inline]
    fn consts(&self, pair: &Pair) -> LubConst {
        let r_red = pair.r_red();
        LubConst {
            prefactor: self.six_pi_mu * r_red * r_red,
            range: self.range_factor * r_red,
        }
    }

    #[inline]
    fn per_mass(&self, c: LubConst, m_red: f64) -> LubConst {
        LubConst {
            prefactor: c.prefactor / m_red,
            range: c.range,
        }
    }

    /// Inside the range, and in overlap only with `through_contact`.
    #[inline(always)]
    fn acts(&self, c: &LubConst, gap: f64) -> bool {
        !(gap >= c.range || (gap <= 0.0 && !self.through_contact))
    }

    #[inline]
    fn reach(&self, c: &LubConst) -> f64 {
        c.range
    }

    /// s = 6πμ R_ij² v_n / max(d, d_min) where it acts.
    #[inline]
    fn force(&self, c: &LubConst, at: &At) -> f64 {
        if !self.acts(c, at.gap) {
            return 0.0;
        }
        c.prefactor * at.vn / self.floored(at.gap)
    }

    /// s = [`PairLaw::force`], ds/dL = −s/d above the floor, ds/dv_n the
    /// damping coefficient.
    #[inline]
    fn term(&self, c: &LubConst, at: &At) -> PairTerm {
        let k = self.damping(c, at.gap);
        if k == 0.0 {
            return PairTerm::default();
        }
        let s = self.force(c, at);
        PairTerm {
            s,
            ds_dl: if at.gap > self.min_gap {
                -s / at.gap
            } else {
                0.0
            },
            ds_dvn: k,
        }
    }

    /// c = 6πμ R_ij² / max(d, d_min) (kg/s) where it acts, else 0.
    #[inline]
    fn damping(&self, c: &LubConst, gap: f64) -> f64 {
        if !self.acts(c, gap) {
            return 0.0;
        }
        c.prefactor / self.floored(gap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficient_at_floor_and_range() {
        let l = Lubrication {
            six_pi_mu: 6.0 * std::f64::consts::PI * 1e-3,
            min_gap: 1e-9,
            range_factor: 1.0,
            through_contact: false,
        };
        let r = 5e-8;
        let lc = LubConst {
            prefactor: l.six_pi_mu * r * r,
            range: l.range_factor * r,
        };
        // 6π·1e-3·(5e-8)²/1e-9 = 4.712388980384688e-8 (reference case E)
        assert!((l.damping(&lc, 5e-10) - 4.712388980384688e-8).abs() < 1e-22);
        assert!((l.damping(&lc, 2e-9) - 4.712388980384688e-8 / 2.0).abs() < 1e-22);
        assert_eq!(l.damping(&lc, 5e-8), 0.0, "out of range at d = R_ij");
        assert_eq!(l.damping(&lc, -1e-9), 0.0, "off in overlap");
        assert!(
            l.force(&lc, &At::new(1.0, 2e-9, -1.0)) < 0.0,
            "repulsive on approach"
        );
        let through = Lubrication {
            through_contact: true,
            ..l
        };
        assert_eq!(through.damping(&lc, -1e-9), l.damping(&lc, 1e-9));
    }
}
