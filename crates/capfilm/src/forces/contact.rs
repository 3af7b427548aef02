//! Spring–dashpot normal contact (linear DEM contact):
//!
//! F = k_p δ − 2β sqrt(m_ij k_p) v_n   for δ = R_i + R_j − L > 0, repulsive,
//!
//! β = −ln e / sqrt(π² + ln² e) from the restitution coefficient e, m_ij the
//! reduced mass, v_n = (v_j − v_i)·n the relative normal velocity (negative on
//! approach). The dashpot acts in overlap only (docs/DESIGN.md §2). Potential ½ k_p δ².
//!
//! With a switch width w > 0 (`contact.switch_width_m`, a model option) the
//! spring's onset is bridged C¹ over −w < gap < w (`bridge.rs`): there
//! s = −k_p (w − gap)² / (4w), equal to −k_p δ with its slope at gap = −w and
//! to 0 with slope 0 at gap = w; potential k_p (w − gap)³ / (12 w) there and
//! ½ k_p δ² + k_p w² / 6 beyond. The dashpot stays in overlap.

use super::bridge::Bridge;
use super::law::{At, Pair, PairLaw};
use super::PairTerm;

/// Linear spring–dashpot contact.
#[derive(Clone, Copy, Debug)]
pub struct Contact {
    /// k_p in N/m.
    pub spring: f64,
    /// β from the restitution coefficient (0 when the dashpot is off).
    pub beta: f64,
    /// The C¹ bridge of the onset (None: the paper's sharp onset at gap 0);
    /// private with `on` and `lo`, which follow it: built by [`Contact::new`].
    switch: Option<Bridge>,
    /// The gap below which the law acts (w; 0 when sharp) and above which,
    /// below `on`, the bridge holds (−w; 0 when sharp, so never): the hot
    /// path's sharp law pays one comparison in overlap only.
    on: f64,
    lo: f64,
}

/// β = −ln e / sqrt(π² + ln² e).
pub fn beta_from_restitution(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
}

impl Contact {
    /// The contact with spring `spring` (N/m), dashpot `beta` and the onset
    /// bridged over gaps ±`width` (m; 0: sharp).
    pub fn new(spring: f64, beta: f64, width: f64) -> Self {
        let switch = (width > 0.0)
            .then(|| Bridge::new(-width, (-spring * width, spring), width, (0.0, 0.0)));
        Contact {
            spring,
            beta,
            switch,
            on: switch.map_or(0.0, |b| b.g2),
            lo: switch.map_or(0.0, |b| b.g1),
        }
    }

    /// The bridged term at a gap inside the bridge (−w < gap < w).
    #[inline(never)]
    fn bridged(&self, c: f64, at: &At) -> PairTerm {
        let Some(b) = &self.switch else {
            return PairTerm::default();
        };
        let (s, ds) = b.eval(at.gap);
        let dash = Self::overlap(at.gap);
        PairTerm {
            s: s + if dash { c * at.vn } else { 0.0 },
            ds_dl: ds,
            ds_dvn: if dash { c } else { 0.0 },
        }
    }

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

    /// ½ k_p δ² in overlap (with the bridge's integral where it is on).
    pub fn potential(&self, gap: f64) -> f64 {
        if let Some(b) = &self.switch {
            return if gap >= b.g2 {
                0.0
            } else if gap > b.g1 {
                b.integral(gap) - b.integral(b.g2)
            } else {
                // continuous at g1 = −w: the bridge's (2/3) k w² there
                0.5 * self.spring * gap * gap + self.spring * b.g1 * b.g1 / 6.0
            };
        }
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
        gap < self.on
    }

    #[inline]
    fn reach(&self, _c: &f64) -> f64 {
        self.on
    }

    /// s = k_p (L − R_i − R_j) + c v_n = −k_p δ + c v_n in overlap (the
    /// bridge's value in place of the spring's where it is on).
    #[inline]
    fn force(&self, c: &f64, at: &At) -> f64 {
        if at.gap < self.on {
            if at.gap > self.lo {
                return self.bridged(*c, at).s;
            }
            self.spring * at.gap + c * at.vn
        } else {
            0.0
        }
    }

    #[inline]
    fn term(&self, c: &f64, at: &At) -> PairTerm {
        if at.gap > self.lo && at.gap < self.on {
            return self.bridged(*c, at);
        }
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
        let c = Contact::new(1.0, beta_from_restitution(0.5), 0.0);
        let m = 2.6179938779914946e-18;
        let d = c.dashpot(m);
        let term = |gap: f64, vn: f64| c.term(&d, &At::new(1.0, gap, vn));
        let t = term(-5e-9, 0.0);
        assert!(c.switch.is_none());
        assert!((t.s + 5e-9).abs() < 1e-24, "k δ = 5e-9 N repulsive");
        let moving = term(-5e-9, -0.1);
        // c = 2β sqrt(m k) = 6.972176786521206e-10 (reference case E)
        assert!((c.dashpot(m) - 6.972176786521206e-10).abs() < 1e-24);
        assert!((moving.s - (-5e-9 - 0.1 * 6.972176786521206e-10)).abs() < 1e-22);
        assert_eq!(c.force(&d, &At::new(1.0, 1e-9, -0.1)), 0.0);
    }

    #[test]
    fn the_bridged_onset_is_c1_and_equals_the_spring_beyond_it() {
        let (k, w) = (1.0, 1e-9);
        let sharp = Contact::new(k, 0.0, 0.0);
        let c = Contact::new(k, 0.0, w);
        // as the force loop calls it: the term where the law acts
        let s = |c: &Contact, g: f64| {
            if c.acts(&0.0, g) {
                c.term(&0.0, &At::new(1.0, g, 0.0))
            } else {
                PairTerm::default()
            }
        };
        // beyond the bridge: the paper's law, bit for bit
        for g in [-5e-9, -1.5e-9, -w] {
            assert_eq!(
                c.force(&0.0, &At::new(1.0, g, 0.0)),
                sharp.force(&0.0, &At::new(1.0, g, 0.0))
            );
        }
        assert_eq!(c.force(&0.0, &At::new(1.0, w, 0.0)), 0.0);
        assert!(c.acts(&0.0, 0.5 * w) && !c.acts(&0.0, w) && c.reach(&0.0) == w);
        // C¹ at both ends: one-sided values and slopes agree to O(δ)
        let d = 1e-6 * w;
        for g in [-w, w] {
            let (lo, hi) = (s(&c, g - d), s(&c, g + d));
            assert!((hi.s - lo.s).abs() < 2.0 * k * d, "value at {g}");
            assert!((hi.ds_dl - lo.ds_dl).abs() < 1e-5 * k, "slope at {g}");
        }
        // F = dU/dgap everywhere (central differences), U(w) = 0
        for g in [-3e-9, -0.99e-9, -0.5e-9, 0.0, 0.3e-9, 0.99e-9] {
            let h = 1e-13;
            let du = (c.potential(g + h) - c.potential(g - h)) / (2.0 * h);
            assert!((du - s(&c, g).s).abs() < 1e-6 * k * w, "dU/dgap at {g}");
        }
        assert!(c.potential(w).abs() < 1e-30);
    }
}
