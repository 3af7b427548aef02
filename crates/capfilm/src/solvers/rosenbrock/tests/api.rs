//! Tests of the Rosenbrock solver's contract: fallbacks, work counters,
//! clipping, save/restore, pattern changes, dense output, failures.

// The small dense formulas below index several arrays at once.
#![allow(clippy::needless_range_loop)]

use super::*;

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

/// M y' = K y with a full symmetric mass matrix, M = [[2, 1], [1, 2]],
/// K = [[−3, 1], [1, −3]]: y' = M⁻¹K y = [[−7, 5], [5, −7]]/3 y, modes
/// (1, 1) e^{−2t/3} and (1, −1) e^{−4t}. The Jacobian comes in the mass
/// form (mass M, kx K), as the overdamped model's lubrication resistance
/// gives it (docs/DESIGN.md §2).
struct FullMass;

impl OdeSystem for FullMass {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = (-7.0 * y[0] + 5.0 * y[1]) / 3.0;
        dy[1] = (5.0 * y[0] - 7.0 * y[1]) / 3.0;
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], _kind: JacobianKind, jac: &mut Jacobian) -> bool {
        jac.idx = vec![(0, 0), (0, 1), (1, 0), (1, 1)];
        jac.second_order = false;
        jac.m = 2;
        jac.mass = vec![2.0, 1.0, 1.0, 2.0];
        jac.kx = vec![-3.0, 1.0, 1.0, -3.0];
        jac.kv = vec![0.0; 4];
        jac.pattern = 7;
        true
    }
    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale.iter_mut().for_each(|s| *s = 1e-12);
        relative.iter_mut().for_each(|r| *r = 1.0);
    }
}

#[test]
fn a_full_mass_matrix_is_multiplied_whole() {
    // y0 = (1, 0) = ((1, 1) + (1, −1))/2; at t = 1
    let exact = |t: f64| {
        let (a, b) = (0.5 * (-2.0 * t / 3.0).exp(), 0.5 * (-4.0 * t).exp());
        [a + b, a - b]
    };
    for scheme in [Scheme::Ros34pw2, Scheme::Rodas4] {
        let mut s = Rosenbrock::new(scheme, 1e-9, f64::INFINITY, 0.0, None);
        let mut y = [1.0, 0.0];
        // bounded: a solve that multiplied by M's diagonal alone is
        // inconsistent, and its step size collapses without end
        let (mut t, mut steps) = (0.0, 0);
        while t < 1.0 && steps < 10_000 {
            s.step(&mut FullMass, &mut t, &mut y, 1.0).expect("step");
            steps += 1;
        }
        assert_eq!(t, 1.0, "{scheme:?}: {steps} steps reached t = {t}");
        let e = exact(1.0);
        for q in 0..2 {
            // the global error within 10 tolerances (measured at this
            // commit: ROS34PW2 1.3e-10 in 1202 steps, RODAS4 2.1e-11 in 188;
            // with the diagonal alone 10 000 steps reach t = 5e-18)
            assert!(
                (y[q] - e[q]).abs() < 1e-8,
                "{scheme:?} y{q}: {} against {}",
                y[q],
                e[q]
            );
        }
    }
}
