//! The filtered error estimate (`Rosenbrock::with_error_filter`,
//! docs/DESIGN.md §17): e_f = (I − hγJ)⁻¹ e.

use super::*;

/// y' = λ y with the exact Jacobian.
struct Linear {
    lam: f64,
}

impl OdeSystem for Linear {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = self.lam * y[0];
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], _kind: JacobianKind, jac: &mut Jacobian) -> bool {
        dense_first_order(jac, &[1.0], |_, _| self.lam);
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale[0] = 1.0;
        relative[0] = 0.0;
    }
}

/// The error norm of the first attempt of size h from y = 1 (rtol 1, unit
/// scale: the norm is |e|).
fn first_estimate(lam: f64, h: f64, filter: bool) -> f64 {
    let mut s = Rosenbrock::new(Scheme::Ros34pw2, 1.0, f64::INFINITY, 0.0, Some(h))
        .with_exact_jacobian()
        .with_error_filter(filter);
    s.record_attempts(true);
    let (mut t, mut y) = (0.0, [1.0]);
    let _ = s.step(&mut Linear { lam }, &mut t, &mut y, 10.0 * h);
    s.take_attempts()[0].err
}

#[test]
fn the_filter_divides_the_estimate_by_one_minus_h_gamma_lambda() {
    let co = Scheme::Ros34pw2.coeffs();
    for z in [-1e-3, -1.0, -30.0, -1e4] {
        let plain = first_estimate(z, 1.0, false);
        let filtered = first_estimate(z, 1.0, true);
        let want = plain / (1.0 - co.gamma * z);
        assert!(
            (filtered - want).abs() <= 1e-12 * want.abs().max(1e-300),
            "z = {z}: filtered {filtered:e}, plain / (1 − γz) = {want:e}"
        );
    }
}

#[test]
fn the_plain_estimate_sees_a_stiff_mode_that_the_solution_has_damped() {
    // ROS34PW2 is L-stable (R(∞) = 0) but its embedded formula is not:
    // on a stiff mode the plain estimate tends to |R̂(∞)|·|y0|, the filtered
    // one to 0 like 1/(γ|z|)
    let co = Scheme::Ros34pw2.coeffs();
    let rhat = stability_at_infinity(&co, &co.published().bhat);
    assert!(rhat.abs() > 0.1, "R̂(∞) = {rhat}");
    let z = -1e8;
    let plain = first_estimate(z, 1.0, false);
    let filtered = first_estimate(z, 1.0, true);
    assert!(
        (plain - rhat.abs()).abs() < 1e-6,
        "plain {plain:e} against |R̂(∞)| = {:e}",
        rhat.abs()
    );
    assert!(
        filtered < 2.0 * rhat.abs() / (co.gamma * z.abs()),
        "filtered {filtered:e}"
    );
}

#[test]
fn the_filtered_estimate_keeps_the_adaptive_order() {
    let (mut ns, mut es) = (Vec::new(), Vec::new());
    for k in 0..5 {
        let rtol = 1e-5 * 0.1f64.powi(k);
        let mut sys = Kaps {
            eps: 1.0,
            jscale: 1.0,
        };
        let mut s = Rosenbrock::new(Scheme::Ros34pw2, rtol, f64::INFINITY, 0.0, None)
            .with_error_filter(true);
        let mut y = [1.0, 1.0];
        let n = run(&mut s, &mut sys, &mut y, 0.0, 1.0);
        let e = kaps_error(&y, 1.0);
        assert!(e < 50.0 * rtol, "rtol {rtol:e} error {e:e}");
        ns.push(1.0 / n as f64);
        es.push(e);
    }
    let q = slope(&ns, &es);
    assert!((q - 3.0).abs() < 0.6, "filtered: error ∝ N^-{q}");
}

#[test]
fn the_filter_takes_fewer_steps_through_a_stiff_transient() {
    // Prothero–Robinson off its slow manifold: a unit transient at λ = 1e6
    let lam = 1e6;
    let mut steps = Vec::new();
    for filter in [false, true] {
        let mut s = Rosenbrock::new(Scheme::Ros34pw2, 1e-4, f64::INFINITY, 0.0, None)
            .with_exact_jacobian()
            .with_error_filter(filter);
        let mut sys = Prothero { lam };
        let mut y = [2.0, 0.0];
        let n = run(&mut s, &mut sys, &mut y, 0.0, 1.0);
        let e = (y[0] - smooth(lam, 1.0)).abs();
        assert!(e < 50.0 * 1e-4, "filter {filter}: error {e:e}");
        steps.push(n);
    }
    eprintln!("Prothero λ = 1e6, rtol 1e-4: steps plain / filtered {steps:?}");
    assert!(steps[1] < steps[0], "plain / filtered steps {steps:?}");
}
