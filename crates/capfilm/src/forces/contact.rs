//! Spring–dashpot normal contact (linear DEM contact):
//!
//! F = k_p δ − 2β sqrt(m_ij k_p) v_n   for δ = R_i + R_j − L > 0, repulsive,
//!
//! β = −ln e / sqrt(π² + ln² e) from the restitution coefficient e, m_ij the
//! reduced mass, v_n = (v_j − v_i)·n the relative normal velocity (negative on
//! approach). The dashpot acts in overlap only (docs/DESIGN.md §2). Potential ½ k_p δ².

use super::PairTerm;

/// Linear spring–dashpot contact.
#[derive(Clone, Copy, Debug)]
pub struct Contact {
    /// k_p in N/m.
    pub spring: f64,
    /// β from the restitution coefficient (0 when the dashpot is off).
    pub beta: f64,
}

/// β = −ln e / sqrt(π² + ln² e).
pub fn beta_from_restitution(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
}

impl Contact {
    /// Whether the contact acts at surface gap `gap` (overlap only).
    #[inline(always)]
    pub fn acts(gap: f64) -> bool {
        gap < 0.0
    }

    /// Dashpot coefficient c = 2β sqrt(m_ij k_p) in kg/s.
    #[inline]
    pub fn damping(&self, m_red: f64) -> f64 {
        2.0 * self.beta * (m_red * self.spring).sqrt()
    }

    /// Pair term (s > 0 attracts) at surface gap `gap` = L − R_i − R_j.
    #[inline]
    pub fn term(&self, gap: f64, vn: f64, m_red: f64) -> PairTerm {
        if !Self::acts(gap) {
            return PairTerm::default();
        }
        let delta = -gap;
        let c = self.damping(m_red);
        PairTerm {
            s: -(self.spring * delta) + c * vn,
            ds_dl: self.spring,
            ds_dvn: c,
        }
    }

    /// The force alone (s > 0 attracts) given the pair's dashpot
    /// coefficient `c` (0 without damping): the hot path of the force loop.
    #[inline]
    pub fn force(&self, gap: f64, vn: f64, c: f64) -> f64 {
        if Self::acts(gap) {
            self.spring * gap + c * vn
        } else {
            0.0
        }
    }

    /// ½ k_p δ² in overlap.
    pub fn potential(&self, gap: f64) -> f64 {
        if Self::acts(gap) {
            0.5 * self.spring * gap * gap
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_of_half_restitution() {
        // e = 0.5: ln e = −0.693147…, β = 0.6931/sqrt(9.8696+0.4805) = 0.215454
        assert!((beta_from_restitution(0.5) - 0.21545376196624677).abs() < 1e-15);
        assert_eq!(beta_from_restitution(1.0), 0.0);
    }

    #[test]
    fn repulsive_in_overlap_only() {
        let c = Contact {
            spring: 1.0,
            beta: beta_from_restitution(0.5),
        };
        let m = 2.6179938779914946e-18;
        let t = c.term(-5e-9, 0.0, m);
        assert!((t.s + 5e-9).abs() < 1e-24, "k δ = 5e-9 N repulsive");
        let moving = c.term(-5e-9, -0.1, m);
        // c = 2β sqrt(m k) = 6.972176786521206e-10 (reference case E)
        assert!((c.damping(m) - 6.972176786521206e-10).abs() < 1e-24);
        assert!((moving.s - (-5e-9 - 0.1 * 6.972176786521206e-10)).abs() < 1e-22);
        assert_eq!(c.term(1e-9, -0.1, m).s, 0.0);
    }
}
