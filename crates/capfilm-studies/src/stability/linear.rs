//! Linear stability of the fixed-step methods on a pair in contact.
//!
//! Linearised about a resting contact, the relative normal coordinate
//! u = L − L_eq of two equal particles obeys
//!
//!   u'' = −a u − b u',   a = (∂s/∂L)/m_ij,   b = (∂s/∂v_n)/m_ij + ζ/m,
//!
//! with s the pair's scalar force (> 0 attracts), m_ij the reduced mass and ζ/m
//! the Stokes drag rate of one particle: ∂s/∂L is k_p minus the capillary
//! softening 2πγQ²/L², ∂s/∂v_n the dashpot 2β sqrt(m_ij k_p) plus lubrication
//! 6πμR_ij²/d_min (through contact, gap floored). The centre-of-mass and
//! tangential modes only feel drag: (a, b) = (0, ζ/m).
//!
//! A method is linearly stable at step h when the spectral radius of its
//! one-step amplification matrix on this 2×2 system is ≤ 1:
//!
//! - explicit Runge–Kutta (Euler, Heun, RK4, DOPRI5): M = R(hJ) with R the
//!   stability polynomial, J = [[0, 1], [−a, −b]]; equivalently
//!   |R(hλ)| ≤ 1 for both eigenvalues λ of J;
//! - `verlet-explicit` (velocity Verlet, a(x_{n+1}, v_{n+1/2})): on
//!   (u_n, v_{n−1/2}), M = [[1 − h²a, h(1 − hb)], [−ha, 1 − hb]]
//!   (det = 1 − hb, so hb ≤ 2 and h²a + 2hb ≤ 4 by the Jury conditions;
//!   2/sqrt(a) when undamped);
//! - `verlet` (Shardlow split): M = D V D, D = diag(1, e^{−bh/2}) the exact
//!   damping half-flow, V the undamped velocity-Verlet matrix; stable iff
//!   h sqrt(a) ≤ 2 whatever b.

use capfilm::scene::Method;
use capfilm::solvers::tableau::{Tableau, DOP853, DOPRI5, EULER, HEUN, RK4};

/// A complex number (just what the stability functions need).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct C {
    pub re: f64,
    pub im: f64,
}

impl C {
    pub fn new(re: f64, im: f64) -> Self {
        C { re, im }
    }
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn scale(self, s: f64) -> C {
        C::new(self.re * s, self.im * s)
    }
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
}

/// Eigenvalues of J = [[0, 1], [−a, −b]]: roots of λ² + bλ + a = 0.
pub fn eigenvalues(a: f64, b: f64) -> [C; 2] {
    let disc = 0.25 * b * b - a;
    if disc >= 0.0 {
        // stable evaluation of the real roots
        let s = disc.sqrt();
        let q = -0.5 * b - s.copysign(b);
        let l1 = q;
        let l2 = if q != 0.0 { a / q } else { 0.0 };
        [C::new(l1, 0.0), C::new(l2, 0.0)]
    } else {
        let s = (-disc).sqrt();
        [C::new(-0.5 * b, s), C::new(-0.5 * b, -s)]
    }
}

/// Stability function R(z) of an explicit Runge–Kutta tableau: the
/// amplification of one step on y' = λy, z = hλ.
pub fn erk_r(tab: &Tableau, z: C) -> C {
    let s = tab.stages();
    let mut y = vec![C::new(1.0, 0.0); s];
    for i in 1..s {
        let mut acc = C::new(1.0, 0.0);
        for (j, &a) in tab.a[i].iter().enumerate() {
            if a != 0.0 {
                acc = acc.add(z.mul(y[j]).scale(a));
            }
        }
        y[i] = acc;
    }
    let mut r = C::new(1.0, 0.0);
    for (i, &b) in tab.b.iter().enumerate() {
        if b != 0.0 {
            r = r.add(z.mul(y[i]).scale(b));
        }
    }
    r
}

/// The tableau of a fixed-step or adaptive explicit RK method.
pub fn tableau_of(m: Method) -> Option<&'static Tableau> {
    match m {
        Method::Euler => Some(&EULER),
        Method::Heun => Some(&HEUN),
        Method::Rk4 => Some(&RK4),
        Method::Dopri5 => Some(&DOPRI5),
        Method::Dop853 => Some(&DOP853),
        _ => None,
    }
}

/// Smallest x > 0 with |R(x·e)| > 1 along the ray of the unit complex
/// direction `e` (Re e < 0): a geometric scan then bisection.
pub fn ray_limit(tab: &Tableau, e: C) -> f64 {
    let bad = |x: f64| erk_r(tab, e.scale(x)).abs() > 1.0 + 1e-12;
    let mut lo = 1e-3;
    if bad(lo) {
        return 0.0;
    }
    let mut hi = lo;
    while !bad(hi) {
        lo = hi;
        hi *= 1.01;
        if hi > 1e3 {
            return f64::INFINITY;
        }
    }
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if bad(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// Real stability interval [−x, 0] of a tableau (e.g. 2 for Euler, 2.785 for
/// RK4, 3.307 for DOPRI5).
pub fn real_limit(tab: &Tableau) -> f64 {
    ray_limit(tab, C::new(-1.0, 0.0))
}

/// Largest stable h of an explicit RK method for the eigenvalues `eigs`
/// (eigenvalues with Re λ ≥ 0, e.g. the drag modes' 0 or a physically
/// growing mode, impose no limit). `x_real` caches `real_limit(tab)`.
pub fn erk_limit(tab: &Tableau, x_real: f64, eigs: &[C]) -> f64 {
    let mut h = f64::INFINITY;
    for &l in eigs {
        if l.re >= 0.0 {
            continue;
        }
        let r = l.abs();
        let x = if l.im.abs() <= 1e-12 * r {
            x_real
        } else {
            ray_limit(tab, l.scale(1.0 / r))
        };
        h = h.min(x / r);
    }
    h
}

type M2 = [[f64; 2]; 2];

fn mat_mul(p: &M2, q: &M2) -> M2 {
    let mut r = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            r[i][j] = p[i][0] * q[0][j] + p[i][1] * q[1][j];
        }
    }
    r
}

/// One-step amplification matrix of `m` with step h on u'' = −a u − b u'.
pub fn amplification(m: Method, a: f64, b: f64, h: f64) -> Option<M2> {
    match m {
        Method::VerletExplicit => {
            Some([[1.0 - h * h * a, h * (1.0 - h * b)], [-h * a, 1.0 - h * b]])
        }
        Method::Verlet => {
            let e = (-0.5 * b * h).exp();
            let d = [[1.0, 0.0], [0.0, e]];
            let w = h * h * a;
            let v = [
                [1.0 - 0.5 * w, h],
                [-h * a * (1.0 - 0.25 * w), 1.0 - 0.5 * w],
            ];
            Some(mat_mul(&mat_mul(&d, &v), &d))
        }
        _ => {
            let tab = tableau_of(m)?;
            // K_i = J (I + h Σ_j a_ij K_j), M = I + h Σ b_i K_i
            let j: M2 = [[0.0, 1.0], [-a, -b]];
            let s = tab.stages();
            let mut k = vec![[[0.0; 2]; 2]; s];
            for i in 0..s {
                let mut arg = [[1.0, 0.0], [0.0, 1.0]];
                for (jj, &aij) in tab.a[i].iter().enumerate() {
                    for r in 0..2 {
                        for c in 0..2 {
                            arg[r][c] += h * aij * k[jj][r][c];
                        }
                    }
                }
                k[i] = mat_mul(&j, &arg);
            }
            let mut out = [[1.0, 0.0], [0.0, 1.0]];
            for (i, &bi) in tab.b.iter().enumerate() {
                for r in 0..2 {
                    for c in 0..2 {
                        out[r][c] += h * bi * k[i][r][c];
                    }
                }
            }
            Some(out)
        }
    }
}

/// Spectral radius of a real 2×2 matrix.
pub fn spectral_radius(m: &M2) -> f64 {
    let tr = m[0][0] + m[1][1];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let disc = 0.25 * tr * tr - det;
    if disc >= 0.0 {
        let s = disc.sqrt();
        (0.5 * tr + s).abs().max((0.5 * tr - s).abs())
    } else {
        det.abs().sqrt()
    }
}

/// Largest h with spectral radius ≤ 1 (+1e-9) for the mode (a, b), by a
/// geometric scan from well below the fastest rate and bisection to 1e-12.
pub fn matrix_limit(m: Method, a: f64, b: f64) -> f64 {
    let rate = a.abs().sqrt().max(b.abs()).max(1e-300);
    let bad = |h: f64| match amplification(m, a, b, h) {
        Some(mm) => spectral_radius(&mm) > 1.0 + 1e-9,
        None => true,
    };
    let mut lo = 1e-3 / rate;
    if bad(lo) {
        return 0.0;
    }
    let mut hi = lo;
    while !bad(hi) {
        lo = hi;
        hi *= 1.01;
        if hi > 1e4 / rate {
            return f64::INFINITY;
        }
    }
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if bad(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// Linear-stability prediction of the largest stable fixed step of `m` for
/// a resting pair: the minimum over the pair mode (a, b) and the drag mode
/// (0, ζ/m).
pub fn predicted_dt_max(m: Method, a: f64, b: f64, drag_rate: f64) -> f64 {
    matrix_limit(m, a, b).min(matrix_limit(m, 0.0, drag_rate))
}

/// The DOPRI5 real stability interval x_R.
pub fn dopri5_x_real() -> f64 {
    tableau_of(Method::Dopri5)
        .map(real_limit)
        .unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_intervals_of_the_classical_methods() {
        assert!((real_limit(&EULER) - 2.0).abs() < 1e-9);
        assert!((real_limit(&HEUN) - 2.0).abs() < 1e-9);
        // RK4: 2.785293563405282 (root of 1 + x + x²/2 + x³/6 + x⁴/24 = 1, x < 0)
        assert!((real_limit(&RK4) - 2.785293563405282).abs() < 1e-9);
        let d = real_limit(&DOPRI5);
        assert!((3.30..3.31).contains(&d), "DOPRI5 real interval {d}");
    }

    #[test]
    fn matrix_and_eigenvalue_predictions_agree() {
        for &(a, b) in &[(3.8e17, 4.5e10), (3.8e19, 4.5e9), (1e18, 1e9), (1e16, 2e8)] {
            let eig = eigenvalues(a, b);
            for m in [Method::Euler, Method::Heun, Method::Rk4, Method::Dopri5] {
                let tab = tableau_of(m).unwrap();
                let by_eig = erk_limit(tab, real_limit(tab), &eig);
                let by_mat = matrix_limit(m, a, b);
                assert!(
                    (by_eig / by_mat - 1.0).abs() < 1e-6,
                    "{m:?} a={a:e} b={b:e}: {by_eig:e} vs {by_mat:e}"
                );
            }
        }
    }

    #[test]
    fn verlet_limits_in_closed_form() {
        let (a, b) = (3.8e17, 4.5e10);
        // split: 2/sqrt(a) whatever the damping
        assert!((matrix_limit(Method::Verlet, a, b) * a.sqrt() / 2.0 - 1.0).abs() < 1e-9);
        assert!((matrix_limit(Method::Verlet, a, 0.0) * a.sqrt() / 2.0 - 1.0).abs() < 1e-9);
        // explicit, undamped: 2/sqrt(a); damped: root of h²a + 2hb = 4 (or hb = 2)
        assert!((matrix_limit(Method::VerletExplicit, a, 0.0) * a.sqrt() / 2.0 - 1.0).abs() < 1e-9);
        let h = (-b + (b * b + 4.0 * a).sqrt()) / a;
        let want = h.min(2.0 / b);
        assert!((matrix_limit(Method::VerletExplicit, a, b) / want - 1.0).abs() < 1e-9);
    }
}
