//! Van der Waals attraction between two spheres at small separation
//! (Hamaker, Derjaguin approximation):
//!
//! F = A R_ij / (6 d²),   R_ij = R_i R_j / (R_i + R_j),   attractive,
//!
//! with the surface gap d floored at d_min (so the force is constant in
//! overlap) and cut off for d ≥ d_cut (docs/DESIGN.md §2). Potential
//! U = −A R_ij/6 (1/d − 1/d_cut) for d_min ≤ d < d_cut, continued linearly
//! below d_min.
//!
//! With a switch width w > 0 (`vdw.switch_width_m`, a model option) the floor
//! is bridged C¹ over d_min − w < d < d_min + w (`bridge.rs`): the cubic
//! Hermite interpolant between the constant A R_ij / (6 d_min²) (slope 0) and
//! A R_ij / (6 (d_min + w)²) (slope −2s/d), the potential its integral.

use super::bridge::Bridge;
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
    /// The C¹ bridge of the floor for A R_ij / 6 = 1 (None: the paper's sharp
    /// floor); private with `lo` and `hi`, which follow it and `min_gap`:
    /// built by [`Vdw::new`].
    switch: Option<Bridge>,
    /// The bridge's ends d_min ∓ w (both d_min when sharp, so the bridge
    /// never holds and the floor costs one comparison, as the sharp `max`).
    lo: f64,
    hi: f64,
}

impl Vdw {
    /// The attraction with Hamaker constant `hamaker` (J), gap floor
    /// `min_gap`, cut-off `cutoff_gap` and the floor bridged over ±`width`
    /// (m; 0: sharp).
    pub fn new(hamaker: f64, min_gap: f64, cutoff_gap: f64, width: f64) -> Self {
        let switch = (width > 0.0).then(|| {
            let g2 = min_gap + width;
            Bridge::new(
                min_gap - width,
                (1.0 / (min_gap * min_gap), 0.0),
                g2,
                (1.0 / (g2 * g2), -2.0 / (g2 * g2 * g2)),
            )
        });
        Vdw {
            hamaker,
            min_gap,
            cutoff_gap,
            switch,
            lo: switch.map_or(min_gap, |b| b.g1),
            hi: switch.map_or(min_gap, |b| b.g2),
        }
    }

    /// The bridge's (s, ds/dgap) for A R_ij / 6 = 1 inside it.
    #[inline(never)]
    fn bridged(&self, gap: f64) -> (f64, f64) {
        self.switch.map_or((0.0, 0.0), |b| b.eval(gap))
    }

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
        if let Some(b) = &self.switch {
            let above = |g: f64| -a * (1.0 / g - 1.0 / self.cutoff_gap);
            let top = above(b.g2);
            return if gap >= b.g2 {
                above(gap)
            } else if gap > b.g1 {
                top - a * (b.integral(b.g2) - b.integral(gap))
            } else {
                let at_g1 = top - a * b.integral(b.g2);
                at_g1 + a / (self.min_gap * self.min_gap) * (gap - b.g1)
            };
        }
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
        if at.gap < self.hi {
            if at.gap > self.lo {
                return c * self.bridged(at.gap).0;
            }
            // on the floor: the sharp law's c / max(d, d_min)², bit for bit
            return c / (self.min_gap * self.min_gap);
        }
        c / (at.gap * at.gap)
    }

    /// s = [`PairLaw::force`], ds/dL = −2s/d above the floor, 0 on it.
    #[inline]
    fn term(&self, c: &f64, at: &At) -> PairTerm {
        if at.gap > self.lo && at.gap < self.hi {
            let (s, ds) = self.bridged(at.gap);
            return PairTerm {
                s: c * s,
                ds_dl: c * ds,
                ds_dvn: 0.0,
            };
        }
        if at.gap <= self.lo {
            // on the floor (the sharp law: gap ≤ d_min)
            return PairTerm {
                s: self.force(c, at),
                ds_dl: 0.0,
                ds_dvn: 0.0,
            };
        }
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

    /// A pair of reduced radius r: R_i = R_j = 2r.
    fn equal_pair(r: f64) -> Pair {
        Pair {
            i: 0,
            j: 1,
            ri: 2.0 * r,
            rj: 2.0 * r,
            mi: 1.0,
            mj: 1.0,
        }
    }

    #[test]
    fn value_floor_and_cutoff() {
        let v = Vdw::new(1e-20, 1e-9, 1e-7, 0.0);
        let r = 5e-8;
        let pair = equal_pair(r);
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

    #[test]
    fn the_bridged_floor_is_c1_and_equals_the_law_beyond_it() {
        let (dmin, w, r) = (0.4e-9, 0.2e-9, 5e-8);
        let sharp = Vdw::new(1e-20, dmin, 1e-7, 0.0);
        let v = Vdw::new(1e-20, dmin, 1e-7, w);
        let pair = equal_pair(r);
        let t = |v: &Vdw, g: f64| term_of(&Some(*v), &pair, &At::new(1.0, g, 0.0), false);
        for g in [-2e-9, dmin - w, dmin + w, 1e-9, 5e-8] {
            assert_eq!(t(&v, g).s, t(&sharp, g).s, "outside the bridge at {g}");
        }
        let s0 = t(&v, dmin - w).s;
        let d = 1e-6 * w;
        for g in [dmin - w, dmin + w] {
            let (lo, hi) = (t(&v, g - d), t(&v, g + d));
            assert!((hi.s - lo.s).abs() < 1e-5 * s0, "value at {g}");
            assert!((hi.ds_dl - lo.ds_dl).abs() < 1e-4 * s0 / w, "slope at {g}");
        }
        // monotone across the bridge, and F = dU/dgap
        let mut last = f64::INFINITY;
        for k in 0..=20 {
            let g = dmin - w + 2.0 * w * k as f64 / 20.0;
            let s = t(&v, g).s;
            assert!(s <= last);
            last = s;
            let h = 1e-14;
            let du = (v.potential(g + h, r) - v.potential(g - h, r)) / (2.0 * h);
            assert!((du - s).abs() < 1e-6 * s0, "dU/dgap at {g}");
        }
        assert!((v.potential(1e-9, r) - sharp.potential(1e-9, r)).abs() < 1e-30);
    }
}
