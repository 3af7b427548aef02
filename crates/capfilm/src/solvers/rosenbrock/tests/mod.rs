//! Tests of the Rosenbrock engine on small hand-written problems.

// The small dense formulas below index several arrays at once.
#![allow(clippy::needless_range_loop)]

use super::*;

/// Fill a first-order Jacobian with every entry of an m×m matrix (fixed
/// pattern), mass `mass[i]` on the diagonal: J = M⁻¹K with K from `k`.
fn dense_first_order(jac: &mut Jacobian, mass: &[f64], k: impl Fn(usize, usize) -> f64) {
    let m = mass.len();
    if jac.idx.len() != m * m {
        jac.idx = (0..m * m)
            .map(|t| ((t / m) as u32, (t % m) as u32))
            .collect();
    }
    jac.second_order = false;
    jac.m = m;
    jac.mass = (0..m * m)
        .map(|t| if t / m == t % m { mass[t / m] } else { 0.0 })
        .collect();
    jac.kx = (0..m * m).map(|t| k(t / m, t % m)).collect();
    jac.kv = vec![0.0; m * m];
}

fn run(s: &mut Rosenbrock, sys: &mut dyn OdeSystem, y: &mut [f64], t0: f64, t1: f64) -> usize {
    let mut t = t0;
    let mut n = 0;
    while t < t1 {
        s.step(sys, &mut t, y, t1).expect("step");
        n += 1;
    }
    assert_eq!(t, t1);
    n
}

fn sci(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.3e}")).collect();
    format!("[{}]", parts.join(", "))
}

/// Least-squares slope of log(err) against log(h).
fn slope(h: &[f64], e: &[f64]) -> f64 {
    let x: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = e.iter().map(|v| v.ln()).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Kaps' problem: y1' = −(1/ε + 2) y1 + y2²/ε, y2' = y1 − y2 − y2², exact
/// solution y1 = e^{−2t}, y2 = e^{−t}. Jacobians are multiplied by `jscale`
/// (1 = exact); `SpdApprox` is the (negative) diagonal of J.
struct Kaps {
    eps: f64,
    jscale: f64,
}

impl OdeSystem for Kaps {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let e = self.eps;
        dy[0] = -(1.0 / e + 2.0) * y[0] + y[1] * y[1] / e;
        dy[1] = y[0] - y[1] - y[1] * y[1];
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], kind: JacobianKind, jac: &mut Jacobian) -> bool {
        let e = self.eps;
        let j = [[-(1.0 / e + 2.0), 2.0 * y[1] / e], [1.0, -1.0 - 2.0 * y[1]]];
        let s = self.jscale;
        dense_first_order(jac, &[1.0, 1.0], |r, c| match kind {
            JacobianKind::Exact => s * j[r][c],
            JacobianKind::SpdApprox if r == c => s * j[r][c].min(0.0),
            JacobianKind::SpdApprox => 0.0,
        });
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale.iter_mut().for_each(|s| *s = 1.0);
        relative.iter_mut().for_each(|r| *r = 1.0);
    }
}

fn kaps_error(y: &[f64], t: f64) -> f64 {
    (y[0] - (-2.0 * t).exp())
        .abs()
        .max((y[1] - (-t).exp()).abs())
}

/// Global errors at t = 1 of fixed steps h = 1/n.
fn fixed_errors(
    make: &dyn Fn() -> Rosenbrock,
    sys: &mut Kaps,
    ns: &[usize],
) -> (Vec<f64>, Vec<f64>) {
    let mut hs = Vec::new();
    let mut es = Vec::new();
    for &n in ns {
        let h = 1.0 / n as f64;
        let mut s = make().with_fixed_step(h);
        let mut y = [1.0, 1.0];
        run(&mut s, sys, &mut y, 0.0, 1.0);
        hs.push(h);
        es.push(kaps_error(&y, 1.0));
    }
    (hs, es)
}

#[test]
fn fixed_step_orders_on_kaps() {
    let ns = [16, 32, 64, 128];
    for (scheme, p) in [
        (Scheme::Ros34pw2, 3.0),
        (Scheme::Ros3p, 3.0),
        (Scheme::Rodas4, 4.0),
    ] {
        for exact in [false, true] {
            let mut sys = Kaps {
                eps: 1.0,
                jscale: 1.0,
            };
            let make = || {
                let s = Rosenbrock::new(scheme, 1.0, f64::INFINITY, 0.0, None);
                if exact {
                    s.with_exact_jacobian()
                } else {
                    s
                }
            };
            let (hs, es) = fixed_errors(&make, &mut sys, &ns);
            let q = slope(&hs, &es);
            eprintln!(
                "{scheme:?} exact={exact}: errors {}, order {q:.3}",
                sci(&es)
            );
            // ROS3P/Rodas4 use the exact J either way; ROS34PW2 uses the
            // diagonal approximation unless `exact`
            assert!((q - p).abs() < 0.15, "{scheme:?}: order {q}");
        }
    }
}

#[test]
fn w_property_survives_a_perturbed_jacobian() {
    let ns = [16, 32, 64, 128];
    let mut sys = Kaps {
        eps: 1.0,
        jscale: 0.8,
    };
    for exact in [false, true] {
        let make = || {
            let s = Rosenbrock::new(Scheme::Ros34pw2, 1.0, f64::INFINITY, 0.0, None);
            if exact {
                s.with_exact_jacobian()
            } else {
                s
            }
        };
        let (hs, es) = fixed_errors(&make, &mut sys, &ns);
        let q = slope(&hs, &es);
        eprintln!(
            "ROS34PW2 with 0.8 J (exact={exact}): {}, order {q:.3}",
            sci(&es)
        );
        assert!((q - 3.0).abs() < 0.15, "order {q}");
    }
    // the classical Rosenbrock method ROS3P drops to order 1 with the same J
    // (it does not even satisfy the order-2 W condition Σ b_i Σ_j γ_ij = 0)
    let make = || Rosenbrock::new(Scheme::Ros3p, 1.0, f64::INFINITY, 0.0, None);
    let (hs, es) = fixed_errors(&make, &mut sys, &ns);
    let q = slope(&hs, &es);
    eprintln!("ROS3P with 0.8 J: {}, order {q:.3}", sci(&es));
    assert!((q - 1.0).abs() < 0.2, "ROS3P order {q}");
}

#[test]
fn adaptive_error_follows_the_order_in_the_step_count() {
    for (scheme, p) in [
        (Scheme::Ros34pw2, 3.0),
        (Scheme::Ros3p, 3.0),
        (Scheme::Rodas4, 4.0),
    ] {
        let (mut ns, mut es) = (Vec::new(), Vec::new());
        for k in 0..5 {
            let rtol = 1e-5 * 0.1f64.powi(k);
            let mut sys = Kaps {
                eps: 1.0,
                jscale: 1.0,
            };
            let mut s = Rosenbrock::new(scheme, rtol, f64::INFINITY, 0.0, None);
            let mut y = [1.0, 1.0];
            let n = run(&mut s, &mut sys, &mut y, 0.0, 1.0);
            let e = kaps_error(&y, 1.0);
            assert!(e < 50.0 * rtol, "{scheme:?}: rtol {rtol:e} error {e:e}");
            ns.push(1.0 / n as f64);
            es.push(e);
        }
        let q = slope(&ns, &es);
        eprintln!(
            "{scheme:?} adaptive: errors {}, 1/steps {}, order {q:.2}",
            sci(&es),
            sci(&ns)
        );
        assert!((q - p).abs() < 0.6, "{scheme:?}: error ∝ N^-{q}");
    }
}

/// Robertson's chemical kinetics (HW II §IV.1); `SpdApprox` is the clipped
/// diagonal of J.
struct Robertson;

impl OdeSystem for Robertson {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let r1 = 0.04 * y[0];
        let r2 = 1e4 * y[1] * y[2];
        let r3 = 3e7 * y[1] * y[1];
        dy[0] = -r1 + r2;
        dy[1] = r1 - r2 - r3;
        dy[2] = r3;
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], kind: JacobianKind, jac: &mut Jacobian) -> bool {
        let j = [
            [-0.04, 1e4 * y[2], 1e4 * y[1]],
            [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]],
            [0.0, 6e7 * y[1], 0.0],
        ];
        dense_first_order(jac, &[1.0; 3], |r, c| match kind {
            JacobianKind::Exact => j[r][c],
            JacobianKind::SpdApprox if r == c => j[r][c].min(0.0),
            JacobianKind::SpdApprox => 0.0,
        });
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale.iter_mut().for_each(|s| *s = 1e-6);
        relative.iter_mut().for_each(|r| *r = 1.0);
    }
}

#[test]
fn robertson_matches_the_reference_at_t40() {
    // Hairer & Wanner II, reference solution at t = 40
    let want = [0.715_827_068_7, 9.185_534_765e-6, 0.284_163_745_7];
    for (scheme, exact) in [
        (Scheme::Ros34pw2, false),
        (Scheme::Ros34pw2, true),
        (Scheme::Ros3p, true),
        (Scheme::Rodas4, true),
    ] {
        let s = Rosenbrock::new(scheme, 1e-6, f64::INFINITY, 0.0, None);
        let mut s = if exact { s.with_exact_jacobian() } else { s };
        let mut y = [1.0, 0.0, 0.0];
        let n = run(&mut s, &mut Robertson, &mut y, 0.0, 40.0);
        let rel: Vec<f64> = (0..3).map(|i| (y[i] - want[i]).abs() / want[i]).collect();
        eprintln!(
            "{scheme:?} exact J {exact}: {n} steps, relative errors {}, {:?}",
            sci(&rel),
            s.stats()
        );
        for (i, r) in rel.iter().enumerate() {
            assert!(*r < 2e-5, "{scheme:?}: y{} relative error {r:e}", i + 1);
        }
        // the diagonal "SPD approximation" ignores the fast coupling between
        // the species, so the W-method stays accurate but needs small steps;
        // ROS3P's embedded estimate runs ~1000× above its true error here
        // (1e-9 relative at rtol 1e-6), so it takes ~3× more steps
        let bound = match (scheme, exact) {
            (Scheme::Ros34pw2, false) => 2000,
            (Scheme::Ros3p, _) => 1000,
            _ => 400,
        };
        assert!(n < bound, "{scheme:?}: {n} steps");
    }
}

/// y' = −λ (y − cos τ), τ' = 1 (t carried as a state). `SpdApprox` keeps
/// only −λ on the diagonal.
struct Prothero {
    lam: f64,
}

impl OdeSystem for Prothero {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -self.lam * (y[0] - y[1].cos());
        dy[1] = 1.0;
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], kind: JacobianKind, jac: &mut Jacobian) -> bool {
        let l = self.lam;
        let j = [[-l, -l * y[1].sin()], [0.0, 0.0]];
        dense_first_order(jac, &[1.0; 2], |r, c| match kind {
            JacobianKind::Exact => j[r][c],
            JacobianKind::SpdApprox if r == c => j[r][c],
            JacobianKind::SpdApprox => 0.0,
        });
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale.iter_mut().for_each(|s| *s = 1.0);
        relative.iter_mut().for_each(|r| *r = 0.0);
    }
}

/// The smooth solution of the Prothero problem.
fn smooth(lam: f64, t: f64) -> f64 {
    (lam * lam * t.cos() + lam * t.sin()) / (lam * lam + 1.0)
}

/// R(∞) = 1 − bᵀ B⁻¹ 𝟙 with B = α + Γ (the propagated solution).
fn r_infinity(co: &Coeffs) -> f64 {
    stability_at_infinity(co, &co.published().b)
}

/// 1 − wᵀ B⁻¹ 𝟙 with B = α + Γ: the stability function at ∞ of the formula
/// with weights `w` (b: the solution; b̂: the embedded one).
fn stability_at_infinity(co: &Coeffs, w: &[f64; 6]) -> f64 {
    let p = co.published();
    let s = co.stages;
    // solve B x = 1 by forward substitution
    let mut x = [0.0; 6];
    for i in 0..s {
        let mut acc = 1.0;
        for j in 0..i {
            acc -= (p.alpha[i][j] + p.gam[i][j]) * x[j];
        }
        x[i] = acc / p.gam[i][i];
    }
    1.0 - (0..s).map(|i| w[i] * x[i]).sum::<f64>()
}

#[test]
fn stiff_transient_is_damped_as_r_infinity_says() {
    let lam = 1e10;
    for scheme in [Scheme::Ros34pw2, Scheme::Ros3p, Scheme::Rodas4] {
        let rinf = r_infinity(&scheme.coeffs());
        let h = 1e-3; // hλ = 1e7
        let mut s = Rosenbrock::new(scheme, 1.0, f64::INFINITY, 0.0, None).with_fixed_step(h);
        let mut sys = Prothero { lam };
        let mut y = [2.0, 0.0];
        let mut t = 0.0;
        let mut e_prev = y[0] - smooth(lam, 0.0);
        let mut ratios = Vec::new();
        for _ in 0..5 {
            s.step(&mut sys, &mut t, &mut y, 1.0).expect("step");
            let e = y[0] - smooth(lam, t);
            ratios.push(e / e_prev);
            e_prev = e;
        }
        eprintln!(
            "{scheme:?}: R(∞) = {rinf:.3e}, transient ratios {}",
            sci(&ratios)
        );
        if scheme == Scheme::Ros3p {
            assert!(rinf.abs() > 0.5);
            assert!((ratios[0] - rinf).abs() < 1e-3, "{ratios:?}");
        } else {
            // L-stable: the unit transient is gone after one step
            assert!(rinf.abs() < 1e-12, "{scheme:?}: R(∞) = {rinf}");
            assert!(ratios[0].abs() < 1e-5, "{scheme:?}: {ratios:?}");
        }
    }
}

#[test]
fn large_steps_on_a_very_stiff_linear_problem() {
    // starts off the slow manifold: a unit transient decaying at 1e10 /s
    let lam = 1e10;
    for scheme in [Scheme::Ros34pw2, Scheme::Rodas4, Scheme::Ros3p] {
        let mut s = Rosenbrock::new(scheme, 1e-6, f64::INFINITY, 0.0, None);
        let mut sys = Prothero { lam };
        let mut y = [2.0, 0.0];
        let mut t = 0.0;
        let (mut hmax, mut emax, mut n) = (0.0f64, 0.0f64, 0);
        let mut errs = Vec::new();
        while t < 2.0 {
            let info = s.step(&mut sys, &mut t, &mut y, 2.0).expect("step");
            hmax = hmax.max(info.h);
            let e = y[0] - smooth(lam, t);
            if t > 1e-8 {
                emax = emax.max(e.abs());
                errs.push(e);
            }
            n += 1;
        }
        // sign alternations of the error while it is above round-off
        let flips = errs
            .windows(2)
            .filter(|w| w[0] * w[1] < 0.0 && w[0].abs().min(w[1].abs()) > 1e-12)
            .count();
        eprintln!(
            "{scheme:?}: {n} steps, max hλ {:.1e}, max error after the transient {emax:.2e}, \
             alternations {flips}, {:?}",
            hmax * lam,
            s.stats()
        );
        assert!(hmax * lam > 1e8, "{scheme:?}: largest hλ {}", hmax * lam);
        if scheme == Scheme::Ros3p {
            // not L-stable (R(∞) = −0.732), and its estimate is blind to
            // linear dynamics (R ≡ R̂): the part of the transient that the
            // growing steps jump over survives as an alternating error
            assert!(
                flips > 20 && emax > 1e-4,
                "ROS3P: {flips} alternations, {emax:e}"
            );
            continue;
        }
        assert!(emax < 1e-6, "{scheme:?}: error {emax:e}");
        assert!(n < 300, "{scheme:?}: {n} steps");
        assert!(flips <= 2, "{scheme:?}: the error alternates {flips} times");
    }
}

/// One stiff pair, y0' = k (y1 − y0), y1' = k (y0 − y1) (eigenvalues 0 and
/// −2k), integrated by ROS34PW2 with a given stand-in for J in W: the pair
/// lumped onto the diagonal (−2k on each, `dynamics::LUMPED_PAIR_FRACTION`)
/// or left out (0).
struct Pair {
    k: f64,
    lumped: bool,
}

impl OdeSystem for Pair {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = self.k * (y[1] - y[0]);
        dy[1] = self.k * (y[0] - y[1]);
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], _kind: JacobianKind, jac: &mut Jacobian) -> bool {
        let d = if self.lumped { -2.0 * self.k } else { 0.0 };
        dense_first_order(jac, &[1.0, 1.0], |i, j| if i == j { d } else { 0.0 });
        true
    }
}

/// The lumped pair is stable at any step: its relative mode sees its exact
/// eigenvalue in W (|R(z, z)| = |R(z)| < 1 at hλ = −50: the factor per step
/// below 0.05 here), and the common mode (eigenvalue 0) is kept exactly
/// (R(0, w) = 1 whatever W holds). Left out of W, the pair is explicit, and
/// ROS34PW2 as an explicit scheme blows up beyond hλ ≈ −2.
#[test]
fn a_lumped_pair_is_stable_where_a_left_out_one_is_not() {
    let (k, h) = (25.0, 1.0); // hλ = −2kh = −50
    let decay = |lumped: bool| {
        let mut s =
            Rosenbrock::new(Scheme::Ros34pw2, 1.0, f64::INFINITY, 0.0, None).with_fixed_step(h);
        let mut sys = Pair { k, lumped };
        let mut y = [1.0, 0.0];
        run(&mut s, &mut sys, &mut y, 0.0, 10.0);
        (y[0] - y[1], y[0] + y[1])
    };
    let (rel, sum) = decay(true);
    assert!(
        rel.abs() < 0.05f64.powi(10),
        "lumped: relative mode {rel:e}"
    );
    assert!((sum - 1.0).abs() < 1e-12, "lumped: common mode {sum}");
    let (rel, _) = decay(false);
    assert!(rel.abs() > 1e10, "left out: relative mode {rel:e}");
}

mod filter;
mod second_order;

mod api;
