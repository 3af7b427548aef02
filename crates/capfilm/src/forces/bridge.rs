//! A C¹ bridge of a pair law across its switch: the cubic Hermite
//! interpolant of the law's value and slope at the two ends of a gap
//! interval [g1, g2], used by the contact (its onset at gap 0) and van der
//! Waals (its floor at d_min) when `contact.switch_width_m` or
//! `vdw.switch_width_m` is set (docs/DESIGN.md §2, "C¹ switch widths"; a
//! model option, off by default: the paper's laws switch sharply).
//!
//! With t = (g − g1)/Δ, Δ = g2 − g1 and the Hermite basis h00, h10, h01, h11:
//!
//! s(g) = h00(t) s1 + h10(t) Δ d1 + h01(t) s2 + h11(t) Δ d2,
//!
//! so s and ds/dg meet the law's (s1, d1) at g1 and (s2, d2) at g2: the law
//! with its bridge is C¹. The integral ∫_{g1}^{g} s (the potential's change)
//! is a quartic in t.

/// The cubic Hermite bridge from (g1, s1, s1') to (g2, s2, s2').
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bridge {
    pub g1: f64,
    pub g2: f64,
    s1: f64,
    d1: f64,
    s2: f64,
    d2: f64,
}

impl Bridge {
    /// The bridge over [g1, g2] (g1 < g2) between value `s1`, slope `d1` at
    /// g1 and value `s2`, slope `d2` at g2.
    pub fn new(g1: f64, (s1, d1): (f64, f64), g2: f64, (s2, d2): (f64, f64)) -> Self {
        debug_assert!(g1 < g2);
        Bridge {
            g1,
            g2,
            s1,
            d1,
            s2,
            d2,
        }
    }

    /// Value and slope ds/dg at gap `g` (g1 ≤ g ≤ g2).
    #[inline]
    pub fn eval(&self, g: f64) -> (f64, f64) {
        let w = self.g2 - self.g1;
        let t = (g - self.g1) / w;
        let t2 = t * t;
        let t3 = t2 * t;
        let (m1, m2) = (w * self.d1, w * self.d2);
        let s = (2.0 * t3 - 3.0 * t2 + 1.0) * self.s1
            + (t3 - 2.0 * t2 + t) * m1
            + (3.0 * t2 - 2.0 * t3) * self.s2
            + (t3 - t2) * m2;
        let ds = ((6.0 * t2 - 6.0 * t) * (self.s1 - self.s2)
            + (3.0 * t2 - 4.0 * t + 1.0) * m1
            + (3.0 * t2 - 2.0 * t) * m2)
            / w;
        (s, ds)
    }

    /// ∫_{g1}^{g} s(g') dg' (g1 ≤ g ≤ g2).
    pub fn integral(&self, g: f64) -> f64 {
        let w = self.g2 - self.g1;
        let t = (g - self.g1) / w;
        let (t2, t3, t4) = (t * t, t * t * t, t * t * t * t);
        let (m1, m2) = (w * self.d1, w * self.d2);
        w * ((0.5 * t4 - t3 + t) * self.s1
            + (0.25 * t4 - 2.0 * t3 / 3.0 + 0.5 * t2) * m1
            + (t3 - 0.5 * t4) * self.s2
            + (0.25 * t4 - t3 / 3.0) * m2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b() -> Bridge {
        Bridge::new(-2e-10, (-2e-10, 1.0), 3e-10, (4e-11, -0.3))
    }

    #[test]
    fn meets_the_end_values_and_slopes() {
        let b = b();
        let (s1, d1) = b.eval(b.g1);
        let (s2, d2) = b.eval(b.g2);
        let eps = 1e-15;
        assert!((s1 + 2e-10).abs() < eps * 2e-10 && (d1 - 1.0).abs() < 1e-14);
        assert!((s2 - 4e-11).abs() < 1e-14 * 4e-11 && (d2 + 0.3).abs() < 1e-14);
    }

    #[test]
    fn slope_and_integral_are_consistent_with_the_value() {
        // central differences: O(δ²) ≈ (δ/Δ)² relative for a cubic
        let b = b();
        let w = b.g2 - b.g1;
        let d = 1e-4 * w;
        for k in 1..10 {
            let g = b.g1 + w * k as f64 / 10.0;
            let fd = (b.eval(g + d).0 - b.eval(g - d).0) / (2.0 * d);
            assert!((fd - b.eval(g).1).abs() < 1e-6, "slope at t = {}", k);
            let fi = (b.integral(g + d) - b.integral(g - d)) / (2.0 * d);
            assert!(
                (fi - b.eval(g).0).abs() < 1e-6 * 2e-10,
                "integral at t = {}",
                k
            );
        }
        assert_eq!(b.integral(b.g1), 0.0);
    }

    #[test]
    fn reproduces_a_quadratic_exactly() {
        // the contact's bridge: s = −k (w − g)² / (4w) on [−w, w]
        let (k, w) = (1.0, 1e-9);
        let b = Bridge::new(-w, (-k * w, k), w, (0.0, 0.0));
        for k10 in 0..=10 {
            let g = -w + 2.0 * w * k10 as f64 / 10.0;
            let exact = -k * (w - g) * (w - g) / (4.0 * w);
            assert!((b.eval(g).0 - exact).abs() < 1e-15 * k * w);
        }
        // ∫_{−w}^{w} s = −(2/3) k w²
        assert!((b.integral(w) + 2.0 / 3.0 * k * w * w).abs() < 1e-15 * k * w * w);
    }
}
