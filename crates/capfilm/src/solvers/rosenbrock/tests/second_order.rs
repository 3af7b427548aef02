//! The second-order (inertial) block reduction on stiff damped springs, and
//! Cholesky with `SpdApprox` against LU with `Exact`.

use super::*;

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
    // constant-coefficient problem (see `rosenbrock/coeffs.rs`), so the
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
