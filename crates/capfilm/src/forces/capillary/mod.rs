//! Lateral (immersion) capillary force between partially immersed particles
//! (Kralchevsky & Nagayama, linear superposition, r_k ≪ L, small meniscus
//! slope):
//!
//! F = 2π γ Q_i Q_j q K1(q L)            (paper Eq. 3), attractive,
//!
//! with capillary charge Q_k = R_k sin φ_k (φ the filling angle, as the paper
//! writes it) and q = sqrt(ρ_l g / γ). For qL ≪ 1, K1(x) → 1/x and
//!
//! F = 2π γ Q_i Q_j / L                  (paper Eq. 4, corrected: the paper's
//! extra factor q is stray and its "qL ≫ 1" should read qL ≪ 1; docs/DESIGN.md §9).
//!
//! The potential is U = −2πγ Q_i Q_j K0(qL) (Bessel) or 2πγ Q_i Q_j ln L
//! (asymptote), so that F = −dU/dL along the line of centres.
//!
//! Screening `"line-of-sight"` (docs/DESIGN.md §14, `neighbors/line_of_sight.rs`)
//! scales the force of each Delaunay pair by the unobstructed fraction of the
//! band (half-width h = min(Q_i, Q_j)) between the two contact lines:
//!
//! F_ij = w_ij · F(L),  w_ij = Π_k (1 − f_k g_k),
//! f_k = |[−h, h] ∩ [c_k − Q_k, c_k + Q_k]| / (2h),
//! g_k = clamp01((a_k − Q_i + Q_k)/(2Q_k)) · clamp01((L − Q_j + Q_k − a_k)/(2Q_k)),
//!
//! with a_k, c_k the along and perpendicular coordinates of occluder k from
//! x_i on the line i–j. Applied as ±w·s n to i and j (Newton's third law);
//! no force on the occluders, so the weighted law is not conservative.
//!
//! K0 and K1 come from `puruspe` (`Kn(0, x)`, `Kn(1, x)`), measured against
//! mpmath at 40 digits (`data/reference/k1_mpmath.csv`) to ≤ 3.0e-15
//! relative on [1e-8, 60] (test `k1_matches_mpmath`).

use super::law::{At, Pair, PairLaw};
use super::PairTerm;

pub mod ewald;
pub mod far_field;
pub mod taper;

pub use far_field::FarField;
pub use taper::Taper;

/// Which form of the force is evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CapillaryForm {
    Bessel,
    Asymptotic,
}

/// Lateral capillary pair force.
#[derive(Clone, Debug)]
pub struct Capillary {
    /// 2π γ in N/m.
    pub two_pi_gamma: f64,
    /// q = sqrt(ρ_l g / γ) in 1/m (or the scene's override).
    pub q: f64,
    /// Capillary charge Q_k = R_k sin φ of each particle, m.
    pub charge: Vec<f64>,
    pub form: CapillaryForm,
    /// `neighbors = "cutoff" | "all"`: the C¹ taper of every pair-list pair's
    /// force (`None` for Delaunay candidates).
    pub taper: Option<Taper>,
    /// `neighbors = "all"`: the Barnes–Hut far field beyond the pair list.
    pub far: Option<FarField>,
}

/// K1(x) (puruspe).
#[inline]
pub fn k1(x: f64) -> f64 {
    puruspe::Kn(1, x)
}

/// K0(x) (puruspe).
#[inline]
pub fn k0(x: f64) -> f64 {
    puruspe::Kn(0, x)
}

/// Relative error of the 1/L asymptote against the Bessel form at x = qL:
/// |x K1(x) − 1| (increases monotonically with x).
pub fn asymptote_error(x: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else {
        (x * k1(x) - 1.0).abs()
    }
}

/// The capillary law of one form (`BES`: Eq. 3, Bessel; else Eq. 4, 1/L),
/// borrowing the charges: what the force loop and the pair terms evaluate.
#[derive(Clone, Copy, Debug)]
pub struct CapillaryLaw<'a, const BES: bool> {
    pub two_pi_gamma: f64,
    pub q: f64,
    pub charge: &'a [f64],
    pub taper: Option<Taper>,
}

/// Constant: the pair's prefactor 2πγ Q_i Q_j. Acts on every pair it is
/// given (the capillary pairs of the list), tapered when there is a taper.
impl<const BES: bool> PairLaw for CapillaryLaw<'_, BES> {
    type Const = f64;

    #[inline]
    fn consts(&self, pair: &Pair) -> f64 {
        self.two_pi_gamma * self.charge[pair.i] * self.charge[pair.j]
    }

    #[inline(always)]
    fn acts(&self, _c: &f64, _gap: f64) -> bool {
        true
    }

    #[inline]
    fn reach(&self, _c: &f64) -> f64 {
        f64::INFINITY
    }

    /// s = 2πγ Q_i Q_j q K1(qL) (Eq. 3) or 2πγ Q_i Q_j / L (Eq. 4,
    /// corrected), times the taper S(L).
    #[inline(always)]
    fn force(&self, c: &f64, at: &At) -> f64 {
        let kk1 = if BES { k1(self.q * at.l) } else { 0.0 };
        let mut f = self.untapered(*c, at, kk1);
        if let Some(t) = &self.taper {
            f *= t.value(at.l);
        }
        f
    }

    /// s = [`PairLaw::force`] and ds/dL, times the taper
    /// (d(sS)/dL = s'S + sS').
    #[inline]
    fn term(&self, c: &f64, at: &At) -> PairTerm {
        let l = at.l;
        let (s, ds_dl) = if BES {
            let x = self.q * l;
            let kk1 = k1(x);
            let kk0 = k0(x);
            // d/dL [q K1(qL)] = q² K1'(qL) = −q² (K0 + K1/x)
            (
                self.untapered(*c, at, kk1),
                -c * self.q * self.q * (kk0 + kk1 / x),
            )
        } else {
            let s = self.untapered(*c, at, 0.0);
            (s, -s / l)
        };
        match &self.taper {
            None => PairTerm {
                s,
                ds_dl,
                ds_dvn: 0.0,
            },
            Some(tp) => {
                let (w, dw) = tp.value_and_slope(l);
                PairTerm {
                    s: s * w,
                    ds_dl: ds_dl * w + s * dw,
                    ds_dvn: 0.0,
                }
            }
        }
    }
}

impl<const BES: bool> CapillaryLaw<'_, BES> {
    /// The untapered s from the prefactor `c`: c q K1(qL) with `kk1` =
    /// K1(qL) (Bessel), c / L (asymptote). The one formula of each form.
    #[inline(always)]
    fn untapered(&self, c: f64, at: &At, kk1: f64) -> f64 {
        if BES {
            c * self.q * kk1
        } else {
            c * at.inv_l
        }
    }
}

/// The pair (i, j) of the capillary law (no radii or masses needed).
fn pair(i: usize, j: usize) -> Pair {
    Pair {
        i,
        j,
        ri: 0.0,
        rj: 0.0,
        mi: 0.0,
        mj: 0.0,
    }
}

impl Capillary {
    /// The law of form `BES` (see [`Capillary::bessel`]).
    #[inline]
    pub fn law<const BES: bool>(&self) -> CapillaryLaw<'_, BES> {
        CapillaryLaw {
            two_pi_gamma: self.two_pi_gamma,
            q: self.q,
            charge: &self.charge,
            taper: self.taper,
        }
    }

    /// Whether the form is the Bessel one.
    #[inline]
    pub fn bessel(&self) -> bool {
        self.form == CapillaryForm::Bessel
    }

    /// 2πγ Q_i Q_j, the pair's prefactor (per pair constant).
    #[inline]
    pub fn prefactor(&self, i: usize, j: usize) -> f64 {
        self.law::<false>().consts(&pair(i, j))
    }

    /// The force alone from the prefactor at distance `l`, as the force
    /// loop computes it.
    pub fn force(&self, prefactor: f64, l: f64) -> f64 {
        let at = At::new(l, f64::NAN, 0.0);
        if self.bessel() {
            self.law::<true>().force(&prefactor, &at)
        } else {
            self.law::<false>().force(&prefactor, &at)
        }
    }

    /// Pair term between particles `i` and `j` at distance `l`, times the
    /// taper S(L) when there is one.
    #[inline]
    pub fn term(&self, i: usize, j: usize, l: f64) -> PairTerm {
        let (p, at) = (pair(i, j), At::new(l, f64::NAN, 0.0));
        if self.bessel() {
            let law = self.law::<true>();
            law.term(&law.consts(&p), &at)
        } else {
            let law = self.law::<false>();
            law.term(&law.consts(&p), &at)
        }
    }

    /// Pair potential U(L) (J), with F = −dU/dL.
    pub fn potential(&self, i: usize, j: usize, l: f64) -> f64 {
        let p = self.two_pi_gamma * self.charge[i] * self.charge[j];
        match self.form {
            CapillaryForm::Asymptotic => p * l.ln(),
            CapillaryForm::Bessel => -p * k0(self.q * l),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cap(form: CapillaryForm, q: f64) -> Capillary {
        Capillary {
            two_pi_gamma: 2.0 * std::f64::consts::PI * 0.072,
            q,
            charge: vec![5e-8, 5e-8],
            form,
            taper: None,
            far: None,
        }
    }

    #[test]
    fn k1_matches_mpmath() {
        let text = include_str!("../../../data/reference/k1_mpmath.csv");
        let mut worst = 0.0f64;
        let mut worst0 = 0.0f64;
        for line in text.lines().skip(1) {
            let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
            worst = worst.max((k1(v[0]) - v[2]).abs() / v[2]);
            worst0 = worst0.max((k0(v[0]) - v[1]).abs() / v[1]);
        }
        // puruspe's K1 is accurate to a few ulp over [1e-8, 60]; printed
        // with `cargo test k1_matches_mpmath -- --nocapture` (the README's
        // measured figure), asserted at the 1e-12 the issue asks for
        eprintln!("worst relative error against mpmath: K1 {worst:e}, K0 {worst0:e}");
        assert!(worst <= 1e-12, "worst relative K1 error {worst:e}");
        assert!(worst0 <= 1e-12, "worst relative K0 error {worst0:e}");
    }

    #[test]
    fn value_at_hand_computed_points() {
        // 2π·0.072·(5e-8)²/1e-6 = 1.1309733552923256e-9 N
        let c = cap(CapillaryForm::Asymptotic, 369.0);
        let t = c.term(0, 1, 1e-6);
        assert!((t.s - 1.1309733552923256e-9).abs() < 1e-24);
        assert!((t.ds_dl + 1.1309733552923256e-3).abs() < 1e-18);
        // Bessel at qL = 1: K1(1) = 0.6019072301972346 (A&S table 9.8)
        let b = cap(CapillaryForm::Bessel, 1e6);
        let t = b.term(0, 1, 1e-6);
        let expect = 2.0 * std::f64::consts::PI * 0.072 * 2.5e-15 * 1e6 * 0.6019072301972346;
        assert!((t.s - expect).abs() < 1e-14 * expect);
        assert!(t.s > 0.0, "attractive");
    }

    #[test]
    fn derivative_matches_finite_difference() {
        for form in [CapillaryForm::Asymptotic, CapillaryForm::Bessel] {
            let c = cap(form, 1.5e6);
            let l = 7e-7;
            let h = 1e-13;
            let fd = (c.term(0, 1, l + h).s - c.term(0, 1, l - h).s) / (2.0 * h);
            let an = c.term(0, 1, l).ds_dl;
            assert!((fd - an).abs() < 1e-6 * an.abs(), "{form:?}: {fd} vs {an}");
            // F = −dU/dL
            let du = (c.potential(0, 1, l + h) - c.potential(0, 1, l - h)) / (2.0 * h);
            assert!((du - c.term(0, 1, l).s).abs() < 1e-6 * du.abs());
        }
    }

    #[test]
    fn asymptote_error_matches_design_table() {
        // docs/DESIGN.md §9: qL K1(qL) = 0.99999 at 1e-3, 0.985 at 0.1, 0.60 at 1.
        assert!((asymptote_error(1e-3) - 3.8e-6).abs() < 1e-6);
        assert!((asymptote_error(0.1) - 0.0151).abs() < 5e-4);
        assert!((asymptote_error(1.0) - 0.398).abs() < 1e-3);
    }
}
