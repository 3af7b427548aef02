//! The C¹ taper of the capillary force at a cut-off (docs/DESIGN.md §15).
//!
//! A pair that crosses a cut-off must not switch its force on or off: the
//! adaptive solvers would see a jump in the right-hand side. The force of a
//! candidate pair is multiplied by
//!
//! S(L) = 1                       for L ≤ r_in,
//! S(L) = 1 − 3t² + 2t³,  t = (L − r_in)/(r_out − r_in)   for r_in < L < r_out,
//! S(L) = 0                       for L ≥ r_out,
//!
//! the cubic smoothstep: S and S' are continuous (S'(r_in) = S'(r_out) = 0,
//! S' = −6t(1 − t)/(r_out − r_in) inside), so the tapered force is C¹ in L.
//! The tapered pair force is still central and a function of L alone, so it
//! is conservative (U = −∫ S F dL), but `ForceField::potential` sums the
//! untapered potentials: the energy test applies to Delaunay candidates.

/// The fraction of `capillary.cutoff_m` over which the force is tapered
/// (`neighbors = "cutoff"`): r_in = (1 − 0.2) r_c.
pub const TAPER_FRACTION: f64 = 0.2;

/// `neighbors = "all"` in a periodic box: the fraction of half the box side
/// over which the force is tapered to zero (the minimum image is then the
/// only image): S_half on [1/2, 1] × half the side.
pub const HALF_BOX_TAPER_FRACTION: f64 = 0.5;

/// `neighbors = "all"`: the near pairs, summed directly from the pair list,
/// reach this many largest diameters 2 R_max (beyond, the Barnes–Hut tree).
pub const NEAR_REACH_DIAMETERS: f64 = 3.0;

/// `neighbors = "all"`: the fraction of the near reach over which the direct
/// sum hands over to the tree (the split is exact, its width only sets
/// which pairs the tree sees).
pub const NEAR_TAPER_FRACTION: f64 = 0.5;

/// `neighbors = "cutoff" | "all"`: a capillary pair farther apart than this
/// many largest diameters at the neighbour build (and not a short-range
/// pair) is left out of the Jacobian (docs/DESIGN.md §15).
pub const JACOBIAN_REACH_DIAMETERS: f64 = 2.0;

/// S(L) on [r_in, r_out] (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Taper {
    pub r_in: f64,
    pub r_out: f64,
}

impl Taper {
    /// The taper of a cut-off `r_out` over its last `fraction`.
    pub fn at(r_out: f64, fraction: f64) -> Self {
        Taper {
            r_in: (1.0 - fraction) * r_out,
            r_out,
        }
    }

    /// S(L).
    #[inline(always)]
    pub fn value(&self, l: f64) -> f64 {
        if l <= self.r_in {
            1.0
        } else if l >= self.r_out {
            0.0
        } else {
            let t = (l - self.r_in) / (self.r_out - self.r_in);
            1.0 - t * t * (3.0 - 2.0 * t)
        }
    }

    /// S(L) and dS/dL.
    #[inline]
    pub fn value_and_slope(&self, l: f64) -> (f64, f64) {
        if l <= self.r_in {
            (1.0, 0.0)
        } else if l >= self.r_out {
            (0.0, 0.0)
        } else {
            let w = self.r_out - self.r_in;
            let t = (l - self.r_in) / w;
            (1.0 - t * t * (3.0 - 2.0 * t), -6.0 * t * (1.0 - t) / w)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_values_and_c1_join() {
        let t = Taper::at(2.0e-6, TAPER_FRACTION);
        assert_eq!(t.r_in, 1.6e-6);
        assert_eq!(t.value(1.0e-6), 1.0);
        assert_eq!(t.value(2.5e-6), 0.0);
        // midpoint: t = 1/2 → 1 − 3/4 + 1/4 = 1/2, slope −6·¼/0.4e-6 = −3.75e6 /m
        let (s, ds) = t.value_and_slope(1.8e-6);
        assert!((s - 0.5).abs() < 1e-12);
        assert!((ds + 3.75e6).abs() < 1e-3);
        // C¹: value and slope continuous at both joins (one-sided differences
        // at 1e-6 of the width approach the inner slope 0 linearly)
        let w = t.r_out - t.r_in;
        for edge in [t.r_in, t.r_out] {
            let e = 1e-6 * w;
            let (lo, slo) = t.value_and_slope(edge - e);
            let (hi, shi) = t.value_and_slope(edge + e);
            assert!((lo - hi).abs() < 1e-11, "value jump at {edge}");
            // |S'| ≤ 6 e/w² next to a join
            assert!(slo.abs() <= 6.0 * e / (w * w) * 1.0001 + 1e-300);
            assert!(shi.abs() <= 6.0 * e / (w * w) * 1.0001 + 1e-300);
        }
        // the slope is the derivative of the value (central differences)
        for k in 1..20 {
            let l = t.r_in + w * k as f64 / 20.0;
            let h = 1e-6 * w;
            let fd = (t.value(l + h) - t.value(l - h)) / (2.0 * h);
            let (_, an) = t.value_and_slope(l);
            assert!((fd - an).abs() < 1e-6 * 1.5 / w, "{l}: {fd} vs {an}");
        }
    }
}
