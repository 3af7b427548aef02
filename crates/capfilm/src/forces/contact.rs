//! Spring–dashpot normal contact (linear DEM contact):
//!
//! F = k_p δ − 2β sqrt(m_ij k_p) v_n   for δ = R_i + R_j − L > 0, repulsive,
//!
//! β = −ln e / sqrt(π² + ln² e) from the restitution coefficient e, m_ij the
//! reduced mass, v_n = (v_j − v_i)·n the relative normal velocity (negative on
//! approach). The dashpot acts in overlap only (docs/DESIGN.md §2). Potential ½ k_p δ².

use super::law::{At, Pair, PairLaw};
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
    /// Whether the surfaces overlap at gap `gap` (where the contact acts).
    #[inline(always)]
    pub fn overlap(gap: f64) -> bool {
        gap < 0.0
    }

    /// Dashpot coefficient c = 2β sqrt(m_ij k_p) in kg/s.
    #[inline]
    pub fn dashpot(&self, m_red: f64) -> f64 {
        2.0 * self.beta * (m_red * self.spring).sqrt()
    }

    /// ½ k_p δ² in overlap.
    pub fn potential(&self, gap: f64) -> f64 {
        if Self::overlap(gap) {
            0.5 * self.spring * gap * gap
        } else {
            0.0
        }
    }
}

/// Constant: the pair's dashpot coefficient c (0 without damping).
impl PairLaw for Contact {
    type Const = f64;

    #[inline]
    fn consts(&self, pair: &Pair) -> f64 {
        self.dashpot(pair.m_red())
    }

    #[inline]
    fn per_mass(&self, c: f64, m_red: f64) -> f64 {
        c / m_red
    }

    #[inline(always)]
    fn acts(&self, _c: &f64, gap: f64) -> bool {
        Self::overlap(gap)
    }

    #[inline]
    fn reach(&self, _c: &f64) -> f64 {
        0.0
    }

    /// s = k_p (L − R_i − R_j) + c v_n = −k_p δ + c v_n in overlap.
    #[inline]
    fn force(&self, c: &f64, at: &At) -> f64 {
        if Self::overlap(at.gap) {
            self.spring * at.gap + c * at.vn
        } else {
            0.0
        }
    }

    #[inline]
    fn term(&self, c: &f64, at: &At) -> PairTerm {
        PairTerm {
            s: self.force(c, at),
            ds_dl: self.spring,
            ds_dvn: *c,
        }
    }

    #[inline]
    fn damping(&self, c: &f64, gap: f64) -> f64 {
        if Self::overlap(gap) {
            *c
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
        let d = c.dashpot(m);
        let term = |gap: f64, vn: f64| c.term(&d, &At::new(1.0, gap, vn));
        let t = term(-5e-9, 0.0);
        assert!((t.s + 5e-9).abs() < 1e-24, "k δ = 5e-9 N repulsive");
        let moving = term(-5e-9, -0.1);
        // c = 2β sqrt(m k) = 6.972176786521206e-10 (reference case E)
        assert!((c.dashpot(m) - 6.972176786521206e-10).abs() < 1e-24);
        assert!((moving.s - (-5e-9 - 0.1 * 6.972176786521206e-10)).abs() < 1e-22);
        assert_eq!(c.force(&d, &At::new(1.0, 1e-9, -0.1)), 0.0);
    }
}
