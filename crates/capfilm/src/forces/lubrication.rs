//! Normal lubrication force between two spheres (Reynolds, leading term):
//!
//! F = −6π μ R_ij² v_n / d,   for 0 < d < d_lub (default d_lub = R_ij),
//!
//! with v_n = (v_j − v_i)·n (negative on approach, so F is repulsive then),
//! the gap d floored at d_min; in overlap the contact dashpot takes over,
//! unless `through_contact` keeps it acting with d = d_min (docs/DESIGN.md §2).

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
    /// Whether the force acts at surface gap `gap` for a pair of range
    /// d_lub = `range`: inside the range, and in overlap only with
    /// `through_contact`. The one statement of the cut-off.
    #[inline(always)]
    pub fn acts(&self, gap: f64, range: f64) -> bool {
        !(gap >= range || (gap <= 0.0 && !self.through_contact))
    }

    /// The gap the force sees: max(d, d_min).
    #[inline(always)]
    pub fn floored(&self, gap: f64) -> f64 {
        gap.max(self.min_gap)
    }

    /// Damping coefficient c = 6πμ R_ij² / max(d, d_min) (kg/s) where the
    /// force acts, else 0.
    #[inline]
    pub fn coefficient(&self, gap: f64, r_red: f64) -> f64 {
        if !self.acts(gap, self.range_factor * r_red) {
            return 0.0;
        }
        self.six_pi_mu * r_red * r_red / self.floored(gap)
    }

    /// 6πμ R_ij², the pair's prefactor, and its range d_lub.
    #[inline]
    pub fn prefactor(&self, r_red: f64) -> (f64, f64) {
        (self.six_pi_mu * r_red * r_red, self.range_factor * r_red)
    }

    /// The force alone from the prefactor and range: the hot path.
    #[inline]
    pub fn force(&self, gap: f64, vn: f64, prefactor: f64, range: f64) -> f64 {
        if !self.acts(gap, range) {
            return 0.0;
        }
        prefactor * vn / self.floored(gap)
    }

    /// Pair term (s > 0 attracts) at gap `gap`, normal velocity `vn`.
    #[inline]
    pub fn term(&self, gap: f64, vn: f64, r_red: f64) -> PairTerm {
        let c = self.coefficient(gap, r_red);
        if c == 0.0 {
            return PairTerm::default();
        }
        let s = c * vn;
        PairTerm {
            s,
            ds_dl: if gap > self.min_gap { -s / gap } else { 0.0 },
            ds_dvn: c,
        }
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
        // 6π·1e-3·(5e-8)²/1e-9 = 4.712388980384688e-8 (reference case E)
        assert!((l.coefficient(5e-10, r) - 4.712388980384688e-8).abs() < 1e-22);
        assert!((l.coefficient(2e-9, r) - 4.712388980384688e-8 / 2.0).abs() < 1e-22);
        assert_eq!(l.coefficient(5e-8, r), 0.0, "out of range at d = R_ij");
        assert_eq!(l.coefficient(-1e-9, r), 0.0, "off in overlap");
        let t = l.term(2e-9, -1.0, r);
        assert!(t.s < 0.0, "repulsive on approach");
        let through = Lubrication {
            through_contact: true,
            ..l
        };
        assert_eq!(through.coefficient(-1e-9, r), l.coefficient(1e-9, r));
    }
}
