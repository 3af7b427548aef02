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

/// R(∞) = 1 − bᵀ B⁻¹ 𝟙 with B = α + Γ.
fn r_infinity(co: &Coeffs) -> f64 {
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
    1.0 - (0..s).map(|i| p.b[i] * x[i]).sum::<f64>()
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

/// Independent damped springs m x'' = −k x − c x' (second-order form,
/// y = (x, v)), optionally coupled by springs κ between neighbours (then
/// Kx is a symmetric negative definite tridiagonal matrix).
struct Springs {
    m: Vec<f64>,
    k: Vec<f64>,
    c: Vec<f64>,
    kappa: f64,
}

impl Springs {
    fn force_x(&self, x: &[f64], i: usize) -> f64 {
        let n = self.m.len();
        let mut f = -self.k[i] * x[i];
        if i > 0 {
            f += self.kappa * (x[i - 1] - x[i]);
        }
        if i + 1 < n {
            f += self.kappa * (x[i + 1] - x[i]);
        }
        f
    }

    /// Slow and fast rates r1 > r2 of an uncoupled, overdamped spring.
    fn rates(&self, i: usize) -> (f64, f64) {
        let (a, b) = (self.c[i] / self.m[i], self.k[i] / self.m[i]);
        let d = (a * a - 4.0 * b).sqrt();
        ((-a + d) / 2.0, (-a - d) / 2.0)
    }

    /// Analytic x(t), v(t) of an uncoupled spring from (x0, v0).
    fn exact(&self, i: usize, x0: f64, v0: f64, t: f64) -> (f64, f64) {
        let (r1, r2) = self.rates(i);
        let (ca, cb) = ((v0 - r2 * x0) / (r1 - r2), (r1 * x0 - v0) / (r1 - r2));
        let (e1, e2) = ((r1 * t).exp(), (r2 * t).exp());
        (ca * e1 + cb * e2, r1 * ca * e1 + r2 * cb * e2)
    }
}

impl OdeSystem for Springs {
    fn dim(&self) -> usize {
        2 * self.m.len()
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.m.len();
        let (x, v) = y.split_at(n);
        for i in 0..n {
            dy[i] = v[i];
            dy[n + i] = (self.force_x(x, i) - self.c[i] * v[i]) / self.m[i];
        }
    }
    fn second_order(&self) -> Option<usize> {
        Some(self.m.len())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], _kind: JacobianKind, jac: &mut Jacobian) -> bool {
        // symmetric J: the PSD approximation is exact
        let n = self.m.len();
        jac.second_order = true;
        jac.m = n;
        jac.idx.clear();
        jac.mass.clear();
        jac.kx.clear();
        jac.kv.clear();
        for i in 0..n {
            let nb = (i > 0) as usize + (i + 1 < n) as usize;
            jac.idx.push((i as u32, i as u32));
            jac.mass.push(self.m[i]);
            jac.kx.push(-self.k[i] - self.kappa * nb as f64);
            jac.kv.push(-self.c[i]);
            if i + 1 < n {
                for (r, c) in [(i, i + 1), (i + 1, i)] {
                    jac.idx.push((r as u32, c as u32));
                    jac.mass.push(0.0);
                    jac.kx.push(self.kappa);
                    jac.kv.push(0.0);
                }
            }
        }
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        let n = self.m.len();
        for i in 0..n {
            scale[i] = 1e-8; // a length: positions get rtol·1e-8 m
            relative[i] = 0.0;
            scale[n + i] = 1e-2; // a speed: x0 times the slow rate
            relative[n + i] = 1.0;
        }
    }
}

fn stiff_springs(kappa: f64) -> Springs {
    // c/m = 4e10 and 1e10 /s, k/m = 4e16 and 1e16 /s²: slow rates ≈ 1e6 /s
    Springs {
        m: vec![1e-15, 2e-15],
        k: vec![40.0, 20.0],
        c: vec![4e-5, 2e-5],
        kappa,
    }
}

#[test]
fn second_order_block_reduction_matches_the_analytic_spring() {
    let x0 = 1e-8;
    let t_end = 3e-6;
    let rtol = 1e-6;
    // from rest: v jumps to the slow-mode speed within 1/(4e10 /s), a stiff
    // transient of the size of the velocity scale; on the slow manifold: none
    for from_rest in [true, false] {
        for scheme in [Scheme::Ros34pw2, Scheme::Rodas4] {
            let mut sys = stiff_springs(0.0);
            let v0: Vec<f64> = (0..2)
                .map(|i| if from_rest { 0.0 } else { sys.rates(i).0 * x0 })
                .collect();
            let mut s = Rosenbrock::new(scheme, rtol, f64::INFINITY, 0.0, None);
            let mut y = [x0, x0, v0[0], v0[1]];
            let n = run(&mut s, &mut sys, &mut y, 0.0, t_end);
            let mut worst = 0.0f64;
            for i in 0..2 {
                let (x, v) = sys.exact(i, x0, v0[i], t_end);
                worst = worst
                    .max((y[i] - x).abs() / 1e-8)
                    .max((y[2 + i] - v).abs() / 1e-2);
            }
            eprintln!(
                "{scheme:?} from rest {from_rest}: {n} steps, scaled error {worst:.2e}, {:?}",
                s.stats()
            );
            assert!(worst < 20.0 * rtol, "{scheme:?}: scaled error {worst:e}");
            assert!(n < 250, "{scheme:?}: {n} steps for a 4e4 stiffness ratio");
        }
    }
    // ROS3P: its embedded solution equals the main one on every linear
    // constant-coefficient problem (see `rosenbrock_coeffs.rs`), so the
    // estimate is ~0 and a too large step is accepted with a wrong result
    let mut sys = stiff_springs(0.0);
    let v0 = sys.rates(0).0 * x0;
    let mut s = Rosenbrock::new(Scheme::Ros3p, rtol, f64::INFINITY, 0.0, None);
    let mut y = [x0, x0, v0, v0];
    let mut t = 0.0;
    let info = s.step(&mut sys, &mut t, &mut y, t_end).expect("step");
    let (x, _) = sys.exact(0, x0, v0, t);
    eprintln!(
        "ROS3P: first step {:.2e} s, estimate {:.1e}, error {:.1e} (scaled)",
        info.h,
        info.err,
        (y[0] - x).abs() / 1e-8
    );
    assert!(info.err < 1e-6 && (y[0] - x).abs() / 1e-8 > 1e-3);
}

#[test]
fn cholesky_with_spd_approx_equals_lu_with_exact_on_a_symmetric_problem() {
    let x0 = 1e-8;
    let t_end = 3e-6;
    let mut ys = Vec::new();
    for exact in [false, true] {
        let mut sys = stiff_springs(10.0);
        let s = Rosenbrock::new(Scheme::Ros34pw2, 1e-7, f64::INFINITY, 0.0, None);
        let mut s = if exact { s.with_exact_jacobian() } else { s };
        let mut y = [x0, -x0, 0.0, 0.0];
        run(&mut s, &mut sys, &mut y, 0.0, t_end);
        ys.push(y);
    }
    // reference: Rodas4 at a tight tolerance
    let mut sys = stiff_springs(10.0);
    let mut r = Rosenbrock::new(Scheme::Rodas4, 1e-11, f64::INFINITY, 0.0, None);
    let mut yr = [x0, -x0, 0.0, 0.0];
    run(&mut r, &mut sys, &mut yr, 0.0, t_end);
    let scales = [1e-8, 1e-8, 1e-2, 1e-2];
    for q in 0..4 {
        let d = (ys[0][q] - ys[1][q]).abs() / scales[q];
        assert!(
            d < 1e-9,
            "component {q}: LLT and LU differ by {d:e} (scaled)"
        );
        let e = (ys[0][q] - yr[q]).abs() / scales[q];
        assert!(e < 2e-6, "component {q}: error {e:e} against Rodas4");
    }
}

/// y' = −y with a deliberately indefinite `SpdApprox` (+1e12): the Cholesky
/// must fail and the step fall back to the exact J with LU.
struct BadSpd;

impl OdeSystem for BadSpd {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0];
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], kind: JacobianKind, jac: &mut Jacobian) -> bool {
        let k = match kind {
            JacobianKind::Exact => -1.0,
            JacobianKind::SpdApprox => 1e12,
        };
        dense_first_order(jac, &[1.0], |_, _| k);
        true
    }
}

#[test]
fn failed_cholesky_falls_back_to_exact_lu() {
    let mut s = Rosenbrock::new(Scheme::Ros34pw2, 1e-6, f64::INFINITY, 0.0, Some(1e-3));
    let mut y = [1.0];
    let n = run(&mut s, &mut BadSpd, &mut y, 0.0, 1.0) as u64;
    let st = s.stats();
    assert!((y[0] - (-1.0f64).exp()).abs() < 1e-5, "y = {}", y[0]);
    // every step: J(SpdApprox) + J(Exact), a failed LLT + an LU
    assert_eq!(st.jac_evals, 2 * n);
    assert_eq!(st.factorizations, 2 * n + st.rejected);
}

#[test]
fn work_counters_follow_the_cost_model() {
    let n = 10u64;
    for (scheme, f_per_step, s) in [
        (Scheme::Ros34pw2, 4, 4),
        (Scheme::Ros3p, 2, 3),
        (Scheme::Rodas4, 6, 6),
    ] {
        let mut sol = Rosenbrock::new(scheme, 1.0, f64::INFINITY, 0.0, None).with_fixed_step(0.1);
        let mut y = [1.0, 1.0];
        let mut sys = Kaps {
            eps: 1.0,
            jscale: 1.0,
        };
        assert_eq!(run(&mut sol, &mut sys, &mut y, 0.0, 1.0) as u64, n);
        let st = sol.stats();
        let want = StepStats {
            f_evals: f_per_step * n,
            jac_evals: n,
            factorizations: n,
            solves: s * n,
            accepted: n,
            rejected: 0,
        };
        assert_eq!(st, want, "{scheme:?}");
        // dense output evaluates f(y1) once and the next step reuses it
        let mut out = [0.0; 2];
        sol.dense(&mut sys, 0.5, &mut out);
        sol.dense(&mut sys, 0.25, &mut out);
        assert_eq!(sol.stats().f_evals, want.f_evals + 1);
    }
}

#[test]
fn adaptive_counters_add_up_and_steps_end_exactly_at_t_stop() {
    let mut s = Rosenbrock::new(Scheme::Rodas4, 1e-8, f64::INFINITY, 0.0, None);
    let mut sys = Robertson;
    let mut y = [1.0, 0.0, 0.0];
    let mut t = 0.0;
    for stop in [1e-3, 0.1, 1.0] {
        while t < stop {
            s.step(&mut sys, &mut t, &mut y, stop).expect("step");
        }
        assert_eq!(t, stop);
    }
    let st = s.stats();
    assert_eq!(st.jac_evals, st.accepted);
    assert_eq!(st.factorizations, st.accepted + st.rejected);
    assert_eq!(st.solves, 6 * (st.accepted + st.rejected));
    // 1 f(y0) per step, 5 stages per attempt, and Hairer's initial-step probe
    assert_eq!(
        st.f_evals,
        st.accepted + 5 * (st.accepted + st.rejected) + 1
    );
}

#[test]
fn clipping_to_t_stop_keeps_the_step_proposal() {
    let mut s = Rosenbrock::new(Scheme::Ros34pw2, 1e-6, f64::INFINITY, 0.0, Some(1e-2));
    let mut sys = Kaps {
        eps: 1.0,
        jscale: 1.0,
    };
    let mut y = [1.0, 1.0];
    let mut t = 0.0;
    s.step(&mut sys, &mut t, &mut y, 1.0).expect("step");
    let h = s.save().h;
    let stop = t + 0.1 * h;
    let info = s.step(&mut sys, &mut t, &mut y, stop).expect("step");
    assert_eq!(t, stop);
    assert!(info.h < h);
    assert!(s.save().h >= h, "proposal {} shrank below {h}", s.save().h);
}

#[test]
fn save_restore_resumes_bit_identically() {
    for scheme in [Scheme::Ros34pw2, Scheme::Rodas4] {
        let (n, k) = (80, 30);
        let mut a = Rosenbrock::new(scheme, 1e-6, f64::INFINITY, 0.0, None);
        let mut ya = [1.0, 0.0, 0.0];
        let mut ta = 0.0;
        for _ in 0..n {
            a.step(&mut Robertson, &mut ta, &mut ya, 40.0)
                .expect("step");
        }
        let mut b = Rosenbrock::new(scheme, 1e-6, f64::INFINITY, 0.0, None);
        let mut yb = [1.0, 0.0, 0.0];
        let mut tb = 0.0;
        for _ in 0..k {
            b.step(&mut Robertson, &mut tb, &mut yb, 40.0)
                .expect("step");
        }
        let saved = b.save();
        let mut c = Rosenbrock::new(scheme, 1e-6, f64::INFINITY, 0.0, None);
        c.restore(&saved);
        for _ in k..n {
            c.step(&mut Robertson, &mut tb, &mut yb, 40.0)
                .expect("step");
        }
        assert_eq!(ta.to_bits(), tb.to_bits(), "{scheme:?}");
        for q in 0..3 {
            assert_eq!(ya[q].to_bits(), yb[q].to_bits(), "{scheme:?} y{q}");
        }
        assert_eq!(a.stats(), c.stats(), "{scheme:?}");
        assert_eq!(a.save(), c.save(), "{scheme:?}");
    }
}

/// ζ_i x_i' = −k_i x_i + κ (x_j − x_i): first-order form with a mass
/// (friction) matrix and a symmetric Kx.
struct Overdamped {
    zeta: [f64; 2],
    k: [f64; 2],
    kappa: f64,
}

impl OdeSystem for Overdamped {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        for i in 0..2 {
            let j = 1 - i;
            dy[i] = (-self.k[i] * y[i] + self.kappa * (y[j] - y[i])) / self.zeta[i];
        }
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], _kind: JacobianKind, jac: &mut Jacobian) -> bool {
        let (k, kap) = (self.k, self.kappa);
        dense_first_order(
            jac,
            &self.zeta,
            |r, c| {
                if r == c {
                    -k[r] - kap
                } else {
                    kap
                }
            },
        );
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale.iter_mut().for_each(|s| *s = 1e-8);
        relative.iter_mut().for_each(|r| *r = 0.0);
    }
}

#[test]
fn first_order_mass_matrix_is_honoured() {
    // uncoupled: x_i = x0 exp(−k_i t/ζ_i), rates 1e3 and 1e9 /s
    let mut sys = Overdamped {
        zeta: [1e-9, 2e-12],
        k: [1e-6, 2e-3],
        kappa: 0.0,
    };
    // (not ROS3P: its estimate is blind on linear problems, see above)
    for scheme in [Scheme::Ros34pw2, Scheme::Rodas4] {
        let mut s = Rosenbrock::new(scheme, 1e-6, f64::INFINITY, 0.0, None);
        let mut y = [1e-8, 1e-8];
        run(&mut s, &mut sys, &mut y, 0.0, 2e-3);
        let want = 1e-8 * (-1e3f64 * 2e-3).exp();
        assert!(
            (y[0] - want).abs() < 2e-5 * 1e-8,
            "{scheme:?}: {} vs {want}",
            y[0]
        );
        assert!(
            y[1].abs() < 1e-6 * 1e-8,
            "{scheme:?}: fast mode left {}",
            y[1]
        );
    }
}

#[test]
fn dense_output_is_third_order_hermite() {
    let mut errs = Vec::new();
    let mut hs = Vec::new();
    for h in [0.2, 0.1, 0.05] {
        let mut sys = Kaps {
            eps: 1.0,
            jscale: 1.0,
        };
        let mut s =
            Rosenbrock::new(Scheme::Rodas4, 1.0, f64::INFINITY, 0.0, None).with_fixed_step(h);
        let mut y = [1.0, 1.0];
        let mut t = 0.0;
        s.step(&mut sys, &mut t, &mut y, 1.0).expect("step");
        let mut out = [0.0; 2];
        s.dense(&mut sys, 0.5, &mut out);
        errs.push(kaps_error(&out, 0.5 * h));
        hs.push(h);
        assert_eq!(s.last_step(), (0.0, h));
    }
    // local interpolation error of the cubic Hermite: O(h⁴)
    let q = slope(&hs, &errs);
    assert!((q - 4.0).abs() < 0.3, "dense local order {q}");
}

#[test]
fn failures_are_errors_not_panics() {
    struct NoJac;
    impl OdeSystem for NoJac {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -y[0];
        }
    }
    let mut s = Rosenbrock::new(Scheme::Rodas4, 1e-6, f64::INFINITY, 0.0, None);
    let (mut t, mut y) = (0.0, [1.0]);
    assert!(matches!(
        s.step(&mut NoJac, &mut t, &mut y, 1.0),
        Err(Error::Solver(_))
    ));
    let mut s = Rosenbrock::new(Scheme::Rodas4, 1e-6, f64::INFINITY, 0.0, None);
    assert!(
        s.step(&mut BadSpd, &mut t, &mut y, 0.0).is_err(),
        "t_stop = t"
    );
    // h_min above any usable step
    let mut s = Rosenbrock::new(Scheme::Ros3p, 1e-12, f64::INFINITY, 0.5, Some(1.0));
    let mut sys = Kaps {
        eps: 1.0,
        jscale: 1.0,
    };
    let mut y = [1.0, 1.0];
    let r = s.step(&mut sys, &mut t, &mut y, 10.0);
    assert!(
        matches!(r, Err(Error::Solver(ref m)) if m.contains("h_min")),
        "{r:?}"
    );
    // a step too small to change t
    let mut s = Rosenbrock::new(Scheme::Rodas4, 1e-6, f64::INFINITY, 0.0, Some(1e-30));
    let (mut t, mut y) = (1.0, [1.0, 1.0]);
    let r = s.step(&mut sys, &mut t, &mut y, 10.0);
    assert!(
        matches!(r, Err(Error::Solver(ref m)) if m.contains("no longer changes")),
        "{r:?}"
    );
    // an exactly zero unknown with a zero absolute scale
    struct Zero;
    impl OdeSystem for Zero {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, _y: &[f64], dy: &mut [f64]) {
            dy[0] = 0.0;
        }
        fn jacobian(&mut self, _: f64, _: &[f64], _: JacobianKind, jac: &mut Jacobian) -> bool {
            dense_first_order(jac, &[1.0], |_, _| 0.0);
            true
        }
    }
    let mut s = Rosenbrock::new(Scheme::Rodas4, 1e-6, f64::INFINITY, 0.0, Some(0.1));
    let (mut t, mut y) = (0.0, [0.0]);
    let r = s.step(&mut Zero, &mut t, &mut y, 1.0);
    assert!(
        matches!(r, Err(Error::Solver(ref m)) if m.contains("undefined")),
        "{r:?}"
    );
}

/// Three decaying unknowns, coupled symmetrically when `coupled` (the
/// caller switches it between steps, like a neighbour rebuild). With
/// `sparse_first` the uncoupled Jacobian holds only the diagonal (pattern 0),
/// otherwise every entry (pattern 1, explicit zeros).
struct Switching {
    sparse_first: bool,
    coupled: bool,
}

impl OdeSystem for Switching {
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let c = if self.coupled { 5.0 } else { 0.0 };
        dy[0] = -y[0] + c * (y[1] - y[0]);
        dy[1] = -3.0 * y[1] + c * (y[0] - y[1]) + c * (y[2] - y[1]);
        dy[2] = -50.0 * y[2] + c * (y[1] - y[2]);
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], _kind: JacobianKind, jac: &mut Jacobian) -> bool {
        let c = if self.coupled { 5.0 } else { 0.0 };
        let j = [
            [-1.0 - c, c, 0.0],
            [c, -3.0 - 2.0 * c, c],
            [0.0, c, -50.0 - c],
        ];
        if self.sparse_first && !self.coupled {
            jac.idx = vec![(0, 0), (1, 1), (2, 2)];
            jac.second_order = false;
            jac.m = 3;
            jac.mass = vec![1.0; 3];
            jac.kx = (0..3).map(|i| j[i][i]).collect();
            jac.kv = vec![0.0; 3];
            jac.pattern = 0;
        } else {
            dense_first_order(jac, &[1.0; 3], |r, c| j[r][c]);
            jac.pattern = 1;
        }
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale.iter_mut().for_each(|s| *s = 1e-3);
        relative.iter_mut().for_each(|r| *r = 1.0);
    }
}

#[test]
fn a_changed_pattern_rebuilds_the_symbolic_factorisation() {
    let mut out = Vec::new();
    for sparse_first in [false, true] {
        let mut sys = Switching {
            sparse_first,
            coupled: false,
        };
        let mut s = Rosenbrock::new(Scheme::Rodas4, 1e-8, f64::INFINITY, 0.0, None);
        let mut y = [1.0, 1.0, 1.0];
        run(&mut s, &mut sys, &mut y, 0.0, 0.5);
        sys.coupled = true;
        s.invalidate_pattern();
        run(&mut s, &mut sys, &mut y, 0.5, 1.0);
        out.push(y);
    }
    for q in 0..3 {
        let d = (out[0][q] - out[1][q]).abs();
        assert!(d < 1e-14, "y{q}: {d:e}");
    }
}
