//! Tests of the multirate strategy on small linear problems (child module
//! `tests` of `multirate`).

use super::*;
use crate::solvers::JacobianKind;

/// A first-order Jacobian of `m` unknowns from its (row, column, value)
/// entries, with the identity as mass matrix.
fn first_order_jacobian(
    jac: &mut Jacobian,
    m: usize,
    entries: impl IntoIterator<Item = (usize, usize, f64)>,
) {
    jac.second_order = false;
    jac.m = m;
    jac.pattern = 1;
    jac.idx.clear();
    jac.kx.clear();
    for (r, c, v) in entries {
        jac.idx.push((r as u32, c as u32));
        jac.kx.push(v);
    }
    jac.mass = (jac.idx.iter())
        .map(|&(r, c)| if r == c { 1.0 } else { 0.0 })
        .collect();
    jac.kv = vec![0.0; jac.idx.len()];
}

/// K slow linear decays driven weakly by one fast forced component:
/// y_k' = −y_k + 0.1 y_f (k < K), y_f' = −50 (y_f − sin(40 τ)), τ' = 1.
/// The fast component needs steps ~40× shorter than the slow ones.
struct SlowFast {
    k: usize,
}

impl OdeSystem for SlowFast {
    fn dim(&self) -> usize {
        self.k + 2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (f, tau) = (self.k, self.k + 1);
        for q in 0..self.k {
            dy[q] = -y[q] + 0.1 * y[f];
        }
        dy[f] = -50.0 * (y[f] - (40.0 * y[tau]).sin());
        dy[tau] = 1.0;
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], _k: JacobianKind, jac: &mut Jacobian) -> bool {
        let (f, tau) = (self.k, self.k + 1);
        let slow = (0..self.k).flat_map(|q| [(q, q, -1.0), (q, f, 0.1)]);
        let fast = [
            (f, f, -50.0),
            (f, tau, 50.0 * 40.0 * (40.0 * y[tau]).cos()),
            (tau, tau, 0.0),
        ];
        first_order_jacobian(jac, self.k + 2, slow.chain(fast));
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale.iter_mut().for_each(|s| *s = 1.0);
        relative.iter_mut().for_each(|r| *r = 0.0);
    }
}

fn solve(s: &mut dyn Solver, k: usize, t1: f64) -> (Vec<f64>, u64) {
    let mut y = vec![1.0; k + 2];
    y[k] = 0.0;
    y[k + 1] = 0.0;
    let mut t = 0.0;
    while t < t1 {
        s.step(&mut SlowFast { k }, &mut t, &mut y, t1).unwrap();
    }
    (y, s.stats().accepted)
}

#[test]
fn refines_the_fast_unknown_and_follows_the_order() {
    let k = 40;
    let mut exact =
        Rosenbrock::new(Scheme::Ros34pw2, 1e-12, f64::INFINITY, 0.0, None).with_exact_jacobian();
    let (y_ref, _) = solve(&mut exact, k, 1.0);
    let (mut errs, mut steps) = (Vec::new(), Vec::new());
    for rtol in [1e-4, 1e-5, 1e-6, 1e-7] {
        let mut mr = Multirate::new(rtol, f64::INFINITY, 0.0, None, f64::INFINITY)
            .with_macro_options(true, false);
        let (y, macro_steps) = solve(&mut mr, k, 1.0);
        let err = y
            .iter()
            .zip(&y_ref)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // the macro steps refine a small part: the fast unknown and its
        // Jacobian neighbours (τ and, through the coupling, nothing else)
        assert!(
            mr.inner_steps > macro_steps,
            "rtol {rtol:e}: {} inner / {macro_steps} macro",
            mr.inner_steps
        );
        assert!(
            (mr.refined_total as f64) < 0.25 * (k as f64 + 2.0) * macro_steps as f64,
            "rtol {rtol:e}: {} refined over {macro_steps} steps",
            mr.refined_total
        );
        assert!(err < 50.0 * rtol, "rtol {rtol:e}: error {err:e}");
        errs.push(err);
        steps.push(macro_steps as f64 + mr.inner_steps as f64);
    }
    // error against total steps: order 3 (±0.6 as for ROS34PW2 itself)
    let (x, yv): (Vec<f64>, Vec<f64>) = steps
        .iter()
        .zip(&errs)
        .map(|(s, e)| ((1.0 / s).ln(), e.ln()))
        .unzip();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, yv.iter().sum::<f64>() / n);
    let q = x
        .iter()
        .zip(&yv)
        .map(|(a, b)| (a - mx) * (b - my))
        .sum::<f64>()
        / x.iter().map(|a| (a - mx) * (a - mx)).sum::<f64>();
    assert!(
        (q - 3.0).abs() < 0.6,
        "error ∝ steps^-{q}: {errs:?} {steps:?}"
    );
}

#[test]
fn the_displacement_bound_holds_for_every_accepted_step() {
    let k = 4;
    let bound = 0.02;
    let mut mr =
        Multirate::new(1e-4, f64::INFINITY, 0.0, None, bound).with_macro_options(true, false);
    let mut y = vec![1.0; k + 2];
    y[k] = 0.0;
    y[k + 1] = 0.0;
    let mut t = 0.0;
    while t < 1.0 {
        let y0 = y.clone();
        mr.step(&mut SlowFast { k }, &mut t, &mut y, 1.0).unwrap();
        // τ moves by h: it is bounded too
        assert!(
            y0_change(&y0, &y) <= bound,
            "t = {t}: change {}",
            y0_change(&y0, &y)
        );
    }
}

/// Uniform drift, y_q' = 1: every step is exact (error 0), so the
/// controller grows the step by its largest factor while the linear
/// displacement prediction caps it at `DISPLACEMENT_SAFETY` × the bound.
struct Drift;

impl OdeSystem for Drift {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, _y: &[f64], dy: &mut [f64]) {
        dy.iter_mut().for_each(|d| *d = 1.0);
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], _k: JacobianKind, jac: &mut Jacobian) -> bool {
        first_order_jacobian(jac, 2, [(0, 0, 0.0), (1, 1, 0.0)]);
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale.iter_mut().for_each(|s| *s = 1.0);
        relative.iter_mut().for_each(|r| *r = 0.0);
    }
}

/// The counter of steps capped by the displacement bound (a diagnostic of
/// what limits the macro step): on the uniform drift from h_init = 1e-3
/// with a bound of 0.02, the first step's proposal (10 × 1e-3) is below the
/// cap 0.018 and every later one is above it, so all accepted steps but the
/// first (and the last, clipped to t1) are capped; without a bound none is.
#[test]
fn steps_capped_by_the_displacement_bound_are_counted() {
    let run = |bound: f64| {
        let mut mr = Multirate::new(1e-4, f64::INFINITY, 0.0, Some(1e-3), bound)
            .with_macro_options(true, false);
        let mut y = vec![0.0; 2];
        let mut t = 0.0;
        while t < 1.0 {
            mr.step(&mut Drift, &mut t, &mut y, 1.0).unwrap();
        }
        (mr.displacement_capped, mr.stats().accepted)
    };
    let (capped, accepted) = run(0.02);
    let cap = DISPLACEMENT_SAFETY * 0.02;
    // 1e-3, 1e-2, then steps of the cap to t1 = 1
    let expected = 2 + ((1.0 - 1.1e-2) / cap).ceil() as u64;
    assert_eq!(accepted, expected);
    assert!(
        capped + 2 >= accepted && capped < accepted,
        "{capped} of {accepted} accepted steps capped by the bound"
    );
    assert_eq!(run(f64::INFINITY).0, 0);
}

/// Resonance between levels: K slow decays driven by a weakly damped fast
/// rotation, y_q' = −y_q + c u (q < K), u' = −a u − ω v, v' = ω u − a v,
/// from y_q = 1, u = 1, v = 0. Exact: u = e^{−at} cos ωt and
/// y_q = e^{−t} + c e^{−t} Re[(e^{(1−a+iω)t} − 1)/(1 − a + iω)].
struct Rotor {
    k: usize,
    omega: f64,
    c: f64,
}

const ROTOR_A: f64 = 0.5;

impl Rotor {
    fn exact(&self, t: f64) -> Vec<f64> {
        let (a, c, w) = (ROTOR_A, self.c, self.omega);
        let b = 1.0 - a;
        let (x, yv) = (
            (b * t).exp() * (w * t).cos() - 1.0,
            (b * t).exp() * (w * t).sin(),
        );
        let slow = (-t).exp() * (1.0 + c * (x * b + yv * w) / (b * b + w * w));
        let mut y = vec![slow; self.k + 2];
        y[self.k] = (-a * t).exp() * (w * t).cos();
        y[self.k + 1] = (-a * t).exp() * (w * t).sin();
        y
    }
}

impl OdeSystem for Rotor {
    fn dim(&self) -> usize {
        self.k + 2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (u, v) = (y[self.k], y[self.k + 1]);
        for q in 0..self.k {
            dy[q] = -y[q] + self.c * u;
        }
        dy[self.k] = -ROTOR_A * u - self.omega * v;
        dy[self.k + 1] = self.omega * u - ROTOR_A * v;
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], _k: JacobianKind, jac: &mut Jacobian) -> bool {
        let (u, v) = (self.k, self.k + 1);
        let slow = (0..self.k).flat_map(|q| [(q, q, -1.0), (q, u, self.c)]);
        let fast = [
            (u, u, -ROTOR_A),
            (u, v, -self.omega),
            (v, u, self.omega),
            (v, v, -ROTOR_A),
        ];
        first_order_jacobian(jac, self.k + 2, slow.chain(fast));
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale.iter_mut().for_each(|s| *s = 1.0);
        relative.iter_mut().for_each(|r| *r = 0.0);
    }
}

/// A run on [`Rotor`] to t1: the max-norm errors of the slow and of the
/// fast unknowns, the accepted (macro) steps and the inner steps, of the
/// multirate method (`multi`) or plain ROS34PW2, both with the exact
/// Jacobian and LU.
fn rotor_run(omega: f64, c: f64, rtol: f64, h_max: f64, t1: f64, multi: bool) -> [f64; 4] {
    let k = ROTOR_SLOW;
    let mut sys = Rotor { k, omega, c };
    let mut mr =
        Multirate::new(rtol, h_max, 0.0, None, f64::INFINITY).with_macro_options(true, false);
    let mut ros = Rosenbrock::new(Scheme::Ros34pw2, rtol, h_max, 0.0, None).with_exact_jacobian();
    let s: &mut dyn Solver = if multi { &mut mr } else { &mut ros };
    let mut y = sys.exact(0.0);
    let mut t = 0.0;
    while t < t1 {
        s.step(&mut sys, &mut t, &mut y, t1).unwrap();
    }
    let steps = s.stats().accepted as f64;
    let ex = sys.exact(t1);
    let err = |r: std::ops::Range<usize>| r.map(|q| (y[q] - ex[q]).abs()).fold(0.0, f64::max);
    let inner = if multi { mr.inner_steps as f64 } else { 0.0 };
    [err(0..k), err(k..k + 2), steps, inner]
}

/// Slow unknowns of [`Rotor`]: 400 against the 2 fast ones, so that the
/// fast pair is 0.5 % of the unknowns, below the 2 % the macro controller
/// leaves for refinement.
const ROTOR_SLOW: usize = 400;

/// Resonance between levels: the macro step is held at h_max = 0.05 while
/// the fast rotation turns m = ωh_max/2π times per macro step, m from 0.5 to
/// 4 through the whole periods. At whole periods every macro step starts the
/// rotation at the same phase, so the slow unknowns' coupling errors add up
/// in phase instead of cancelling (docs/DESIGN.md §17 gives the sweep). The
/// bounds, at every m: the macro step stays on the slow scale (at most
/// 2 t1/h_max macro steps, where plain ROS34PW2 takes 839–31 226 steps);
/// the slow unknowns' global error stays within the 50·rtol of the order
/// test above; the fast unknowns' error within 10× plain ROS34PW2's at the
/// same rtol (the inner steps are ROS34PW2 at that rtol).
#[test]
fn no_resonance_when_the_macro_step_spans_whole_fast_periods() {
    let (h_max, t1) = (0.05, 2.0);
    // (rtol, coupling c): the slow ripple c/ω is about rtol, then far below
    for (rtol, c) in [(1e-4, 1e-2), (1e-6, 1e-4)] {
        for m in [0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0] {
            let omega = 2.0 * std::f64::consts::PI * m / h_max;
            let [slow, fast, steps, inner] = rotor_run(omega, c, rtol, h_max, t1, true);
            let [_, fast1, steps1, _] = rotor_run(omega, c, rtol, h_max, t1, false);
            eprintln!(
                "rtol {rtol:e}, c {c:e}, m {m}: slow error {slow:.2e}, fast {fast:.2e} \
                 ({:.2}x ROS34PW2's), {steps} macro + {inner} inner steps (ROS34PW2 {steps1})",
                fast / fast1
            );
            let what = format!("rtol {rtol:e}, c {c:e}, m {m}");
            assert!(steps <= 2.0 * t1 / h_max, "{what}: {steps} macro steps");
            assert!(slow <= 50.0 * rtol, "{what}: slow error {slow:e}");
            assert!(
                fast <= 10.0 * fast1,
                "{what}: fast error {fast:e} against {fast1:e}"
            );
        }
    }
}

/// The displacement bound holds inside a macro step, not only at its end:
/// on [`Rotor`] with the first macro step one whole period of the fast
/// rotation (amplitude ≈ 1; later ones follow the linear prediction of the
/// bound), the fast pair is back near its start at the end of that step, but
/// half a period in it has moved by ≈ 2. The
/// bound is checked after every inner step, so every accepted macro step's
/// exact excursion max_τ |y(τ) − y(t0)| over the fast pair stays within the
/// bound plus one inner step's motion (ω h_inner, below the bound at this
/// rtol); with the check at the end only it would reach ≈ 2 (6.7× the bound).
#[test]
fn the_displacement_bound_holds_inside_each_macro_step() {
    let (h_max, t1, bound) = (0.05, 0.5, 0.3);
    let omega = 2.0 * std::f64::consts::PI / h_max;
    let k = ROTOR_SLOW;
    let mut sys = Rotor { k, omega, c: 1e-2 };
    let mut mr =
        Multirate::new(1e-4, h_max, 0.0, Some(h_max), bound).with_macro_options(true, false);
    let mut y = sys.exact(0.0);
    let mut t = 0.0;
    let mut worst = 0.0f64;
    while t < t1 {
        let t0 = t;
        mr.step(&mut sys, &mut t, &mut y, t1).unwrap();
        let y0 = sys.exact(t0);
        for s in 1..=200 {
            let ys = sys.exact(t0 + (t - t0) * s as f64 / 200.0);
            for q in k..k + 2 {
                worst = worst.max((ys[q] - y0[q]).abs());
            }
        }
    }
    assert!(
        worst <= 2.0 * bound,
        "a fast unknown moved {worst} inside an accepted macro step (bound {bound})"
    );
    // the first, period-long attempt was rejected inside its inner steps
    assert!(mr.rejections[3] > 0, "no macro step met the bound");
}
