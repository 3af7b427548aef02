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
    /// Overlap over which the overdamped resistance ramps to 0 without
    /// `through_contact` ([`Lubrication::resistance`]), m.
    pub overlap_ramp: f64,
}

impl Lubrication {
    /// The gap the force sees: max(d, d_min).
    #[inline(always)]
    pub fn floored(&self, gap: f64) -> f64 {
        gap.max(self.min_gap)
    }

    /// The coefficient of the overdamped model's pair resistance
    /// (`dynamics/resistance.rs`, docs/DESIGN.md §2): [`PairLaw::damping`]
    /// where the law acts; in overlap without `through_contact`, where the
    /// paper's law hands over to the contact dashpot, ramped from the
    /// floor's value at gap 0 to 0 at gap −w (`overlap_ramp`) by the
    /// smoothstep 3t² − 2t³ (t = 1 + gap/w; zero slope at both ends, where
    /// the floored law is flat too), so that x' = Z⁻¹ΣF stays C¹ there (the overdamped model has no dashpot to hand
    /// over to, and a jump of the friction by c(d_min)/ζ ≈ 60 is a jump of
    /// the velocity).
    #[inline]
    pub fn resistance(&self, c: &LubConst, gap: f64) -> f64 {
        if gap > 0.0 || self.through_contact {
            return self.damping(c, gap);
        }
        if gap <= -self.overlap_ramp {
            return 0.0;
        }
        let t = 1.0 + gap / self.overlap_ramp;
        c.prefactor / self.min_gap * t * t * (3.0 - 2.0 * t)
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

/// Tests: water (6πμ with μ = 1 mPa s), a floor and a ramp of 1 nm, the
/// range one reduced radius.
#[cfg(test)]
pub(crate) fn water_law() -> Lubrication {
    Lubrication {
        six_pi_mu: 6.0 * std::f64::consts::PI * 1e-3,
        min_gap: 1e-9,
        range_factor: 1.0,
        through_contact: false,
        overlap_ramp: 1e-9,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficient_at_floor_and_range() {
        let l = water_law();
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

    #[test]
    fn the_resistance_ramps_through_the_first_floor_of_overlap() {
        let l = water_law();
        let lc = LubConst {
            prefactor: l.six_pi_mu * 2.5e-15,
            range: 5e-8,
        };
        let top = l.damping(&lc, 1e-9);
        // the law itself above contact, continuous at gap 0, half at −d_min/2
        assert_eq!(l.resistance(&lc, 2e-9), l.damping(&lc, 2e-9));
        assert_eq!(l.resistance(&lc, 1e-12), top);
        assert_eq!(l.resistance(&lc, 0.0), top);
        assert!((l.resistance(&lc, -5e-10) - 0.5 * top).abs() <= 1e-15 * top);
        assert_eq!(l.resistance(&lc, -1e-9), 0.0);
        assert_eq!(l.resistance(&lc, -3e-9), 0.0);
        let through = Lubrication {
            through_contact: true,
            ..l
        };
        assert_eq!(through.resistance(&lc, -3e-9), top);
    }
}
