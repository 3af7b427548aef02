//! One Rosenbrock engine for every coefficient set (`rosenbrock_coeffs.rs`),
//! in the transformed form of Hairer & Wanner (II, §IV.7):
//! (I/(hγ) − J) U_i = f(t + α_i h, y + Σ a_ij U_j) + Σ (c_ij/h) U_j,
//! y1 = y + Σ m_i U_i, error estimate Σ (m_i − m̂_i) U_i, under the PI
//! controller and error norm of `controller.rs` (as in `erk.rs`).
//!
//! Schemes and their linear algebra (`linsolve.rs` reduces the 2m×2m stage
//! matrix of the inertial model to m×m):
//! - **ROS34PW2** (default `rosenbrock`), 3(2), stiffly accurate, L-stable.
//!   It is a W-method: its order conditions hold for *any* matrix in place of
//!   J (checked in `rosenbrock_coeffs.rs` and by the perturbed-Jacobian
//!   test), so it keeps order 3 with `JacobianKind::SpdApprox`, the
//!   symmetric PSD part of each pair block. With it A = M − hγKv − (hγ)²Kx is
//!   symmetric positive definite and is factorised by sparse Cholesky (≈2.5×
//!   cheaper than LU, CRATES.md). An approximate J costs only stability
//!   margin, which L-stability on the stiff (dissipative, symmetric) part
//!   covers. If the Cholesky meets a non-positive pivot, the step is redone
//!   with `JacobianKind::Exact` and LU (counted as a second Jacobian).
//! - **ROS3P**, 3(2): a classical Rosenbrock method (order needs the exact J),
//!   `Exact` + LU; its stages 2 and 3 share one f-evaluation.
//! - **Rodas4**, 4(3), stiffly accurate, L-stable: `Exact` + LU.
//!
//! Cost model per accepted step of an s-stage scheme: 1 Jacobian evaluation
//! (at the step's start; rejected attempts reuse it), per attempt 1 numeric
//! factorisation and s solves (each solve of a second-order problem adds one
//! sparse Kx mat-vec), and s f-evaluations per step (f(y0) plus s − 1 stage
//! values; ROS3P: s − 1 in total). f(y1) is evaluated only when `dense` is
//! called, and then it serves as the next step's f(y0). Dense output is the
//! cubic Hermite interpolant from (y0, f0, y1, f1).
//!
//! Jacobian reuse: J is re-evaluated at every step (never carried across
//! steps). A reused J would save the evaluation but not the factorisation,
//! which depends on h and dominates; and it makes the solution depend on when
//! J was last evaluated, which a checkpoint restart cannot reproduce. With J
//! recomputed at each step's own (t, y), a restored run is bit-identical.
//! The symbolic analysis is reused while `Jacobian::pattern` is unchanged.
//!
//! Allocation: buffers are sized on the first step (and when the dimension
//! changes); no allocation on our side afterwards. faer may grow its LU
//! factor storage internally.
//!
//! Non-autonomous terms hγ_i ∂f/∂t are not included (f has no explicit t);
//! stage times t + α_i h are still passed to `rhs`.

#[path = "rosenbrock_coeffs.rs"]
pub mod coeffs;
#[path = "linsolve.rs"]
pub mod linsolve;

use self::coeffs::Coeffs;
use self::linsolve::{Factorization, LinError, StageSolver};
use super::controller::{error_norm, initial_step_finish, initial_step_h0, Controller};
use super::{hermite, Jacobian, JacobianKind, OdeSystem, Solver, SolverState, StepInfo, StepStats};
use crate::error::{Error, Result};

/// The coefficient set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    Ros34pw2,
    Ros3p,
    Rodas4,
}

impl Scheme {
    pub fn coeffs(self) -> Coeffs {
        match self {
            Scheme::Ros34pw2 => coeffs::ros34pw2(),
            Scheme::Ros3p => coeffs::ros3p(),
            Scheme::Rodas4 => coeffs::rodas4(),
        }
    }

    /// Jacobian kind the scheme asks for first (`SpdApprox` is factorised by
    /// Cholesky, `Exact` by LU).
    fn jacobian_kind(self) -> JacobianKind {
        match self {
            Scheme::Ros34pw2 => JacobianKind::SpdApprox,
            Scheme::Ros3p | Scheme::Rodas4 => JacobianKind::Exact,
        }
    }
}

/// Rosenbrock solver (adaptive, or fixed step with [`Rosenbrock::with_fixed_step`]).
pub struct Rosenbrock {
    co: Coeffs,
    /// Jacobian kind tried first in each step.
    first_kind: JacobianKind,
    rtol: f64,
    ctrl: Controller,
    h_init: Option<f64>,
    fixed: Option<f64>,
    jac: Jacobian,
    jac_kind: JacobianKind,
    have_jac: bool,
    lin: StageSolver,
    u: Vec<Vec<f64>>,
    g: Vec<f64>,
    fs: Vec<f64>,
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    errv: Vec<f64>,
    /// f(t, y) of the current state (valid if `have_f`).
    fy: Vec<f64>,
    y0: Vec<f64>,
    f0: Vec<f64>,
    f1: Vec<f64>,
    scale: Vec<f64>,
    relative: Vec<f64>,
    have_f: bool,
    f1_valid: bool,
    h: f64,
    err_prev: f64,
    last_rejected: bool,
    last: (f64, f64),
    t1: f64,
    stats: StepStats,
}

impl Rosenbrock {
    /// An adaptive solver with relative tolerance `rtol` (absolute scales
    /// from `OdeSystem::error_scale`), step bounds and optional first step.
    pub fn new(scheme: Scheme, rtol: f64, h_max: f64, h_min: f64, h_init: Option<f64>) -> Self {
        let co = scheme.coeffs();
        Rosenbrock {
            co,
            first_kind: scheme.jacobian_kind(),
            rtol,
            ctrl: Controller::new(co.embedded_order + 1, h_max, h_min),
            h_init,
            fixed: None,
            jac: Jacobian::default(),
            jac_kind: JacobianKind::Exact,
            have_jac: false,
            lin: StageSolver::default(),
            u: Vec::new(),
            g: Vec::new(),
            fs: Vec::new(),
            ytmp: Vec::new(),
            ynew: Vec::new(),
            errv: Vec::new(),
            fy: Vec::new(),
            y0: Vec::new(),
            f0: Vec::new(),
            f1: Vec::new(),
            scale: Vec::new(),
            relative: Vec::new(),
            have_f: false,
            f1_valid: false,
            h: 0.0,
            err_prev: 1e-4,
            last_rejected: false,
            last: (0.0, 0.0),
            t1: 0.0,
            stats: StepStats::default(),
        }
    }

    /// Constant steps of size `h` without error control (convergence
    /// studies); the last step is clipped to `t_stop`.
    pub fn with_fixed_step(mut self, h: f64) -> Self {
        self.fixed = Some(h);
        self.h = h;
        self
    }

    /// Use the exact Jacobian with LU also for ROS34PW2 (whose default is
    /// `SpdApprox` with Cholesky); for problems whose PSD approximation is
    /// poor, and to compare the two paths.
    pub fn with_exact_jacobian(mut self) -> Self {
        self.first_kind = JacobianKind::Exact;
        self
    }

    /// The coefficient set in use.
    pub fn coefficients(&self) -> &Coeffs {
        &self.co
    }

    fn ensure(&mut self, sys: &dyn OdeSystem) {
        let n = sys.dim();
        if self.ytmp.len() != n {
            self.u = vec![vec![0.0; n]; self.co.stages];
            for v in [
                &mut self.g,
                &mut self.fs,
                &mut self.ytmp,
                &mut self.ynew,
                &mut self.errv,
                &mut self.fy,
                &mut self.y0,
                &mut self.f0,
                &mut self.f1,
                &mut self.scale,
                &mut self.relative,
            ] {
                *v = vec![0.0; n];
            }
            sys.error_scale(&mut self.scale, &mut self.relative);
            self.have_f = false;
            self.f1_valid = false;
            self.have_jac = false;
        }
    }

    fn eval_jacobian(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        kind: JacobianKind,
    ) -> Result<()> {
        let name = self.co.name;
        if !sys.jacobian(t, y, kind, &mut self.jac) {
            return Err(Error::Solver(format!(
                "{name}: the problem provides no Jacobian, which Rosenbrock methods need"
            )));
        }
        self.stats.jac_evals += 1;
        self.lin.invalidate();
        let n = y.len();
        let want = if self.jac.second_order {
            2 * self.jac.m
        } else {
            self.jac.m
        };
        if want != n {
            return Err(Error::Solver(format!(
                "{name}: the Jacobian is for {want} unknowns but the state has {n}"
            )));
        }
        let bad = |v: &[f64]| v.iter().any(|x| !x.is_finite());
        if bad(&self.jac.kx) || (self.jac.second_order && bad(&self.jac.kv)) {
            return Err(Error::Solver(format!(
                "{name}: the Jacobian has a non-finite entry at t = {t:e} s"
            )));
        }
        self.jac_kind = kind;
        self.have_jac = true;
        Ok(())
    }

    /// Factorise for step h, falling back from Cholesky to exact J + LU.
    /// Ok(false): the matrix is singular at this h (reject and shrink).
    fn factorize(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64], h: f64) -> Result<bool> {
        let hg = h * self.co.gamma;
        let kind = match self.jac_kind {
            JacobianKind::SpdApprox => Factorization::Llt,
            JacobianKind::Exact => Factorization::Lu,
        };
        if self.lin.current() == Some((hg, kind)) {
            return Ok(true);
        }
        self.stats.factorizations += 1;
        match self.lin.factor(&self.jac, hg, kind) {
            Ok(()) => Ok(true),
            Err(LinError::NotPositiveDefinite) => {
                self.eval_jacobian(sys, t, y, JacobianKind::Exact)?;
                self.stats.factorizations += 1;
                match self.lin.factor(&self.jac, hg, Factorization::Lu) {
                    Ok(()) => Ok(true),
                    Err(LinError::Singular) => Ok(false),
                    Err(LinError::NotPositiveDefinite) => Ok(false),
                    Err(LinError::Setup(s)) => Err(Error::Solver(s)),
                }
            }
            Err(LinError::Singular) => Ok(false),
            Err(LinError::Setup(s)) => Err(Error::Solver(s)),
        }
    }

    /// Stages and the new solution for step h from (t, y); fills `ynew`, `errv`.
    fn attempt(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64], h: f64) {
        let co = self.co;
        let hg = h * co.gamma;
        for i in 0..co.stages {
            let (done, rest) = self.u.split_at_mut(i);
            if i == 0 {
                self.g.copy_from_slice(&self.fy);
            } else {
                if !co.same_point(i) {
                    self.ytmp.copy_from_slice(y);
                    for (j, uj) in done.iter().enumerate() {
                        let a = co.a[i][j];
                        if a != 0.0 {
                            axpy(&mut self.ytmp, a, uj);
                        }
                    }
                    sys.rhs(t + co.alpha[i] * h, &self.ytmp, &mut self.fs);
                    self.stats.f_evals += 1;
                }
                self.g.copy_from_slice(&self.fs);
                for (j, uj) in done.iter().enumerate() {
                    let c = co.c[i][j] / h;
                    if c != 0.0 {
                        axpy(&mut self.g, c, uj);
                    }
                }
            }
            // (I/(hγ) − J) U = g  ⇔  (I − hγJ) U = hγ g
            self.g.iter_mut().for_each(|v| *v *= hg);
            self.lin.solve(&self.jac, &self.g, &mut rest[0]);
            self.stats.solves += 1;
        }
        self.ynew.copy_from_slice(y);
        self.errv.iter_mut().for_each(|v| *v = 0.0);
        for (j, uj) in self.u.iter().enumerate() {
            axpy(&mut self.ynew, co.m[j], uj);
            axpy(&mut self.errv, co.e[j], uj);
        }
    }

    fn reject(&mut self, h: f64, err: f64, t: f64) -> Result<()> {
        self.stats.rejected += 1;
        self.last_rejected = true;
        self.h = self.ctrl.rejected(h, err);
        if self.h < self.ctrl.h_min {
            return Err(Error::Solver(format!(
                "{}: step size collapsed to {:e} s (below solver.h_min_s = {:e} s) at t = {t:e} s",
                self.co.name, self.h, self.ctrl.h_min
            )));
        }
        Ok(())
    }
}

impl Solver for Rosenbrock {
    fn name(&self) -> &'static str {
        self.co.name
    }

    fn order(&self) -> u32 {
        self.co.order
    }

    fn step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: &mut f64,
        y: &mut [f64],
        t_stop: f64,
    ) -> Result<StepInfo> {
        let name = self.co.name;
        self.ensure(sys);
        let remaining = t_stop - *t;
        if remaining <= 0.0 || remaining.is_nan() {
            return Err(Error::Solver(format!(
                "{name}: asked to step to t = {t_stop:e} s from t = {:e} s",
                *t
            )));
        }
        if !self.have_f {
            if self.f1_valid {
                self.fy.copy_from_slice(&self.f1);
            } else {
                sys.rhs(*t, y, &mut self.fy);
                self.stats.f_evals += 1;
            }
            self.have_f = true;
        }
        if self.h <= 0.0 {
            self.h = match self.h_init {
                Some(h) => h,
                None => {
                    let h0 = initial_step_h0(y, &self.fy, self.rtol, &self.scale, &self.relative);
                    for ((yt, yq), fq) in self.ytmp.iter_mut().zip(y.iter()).zip(&self.fy) {
                        *yt = yq + h0 * fq;
                    }
                    sys.rhs(*t + h0, &self.ytmp, &mut self.fs);
                    self.stats.f_evals += 1;
                    initial_step_finish(
                        h0,
                        y,
                        &self.fy,
                        &self.fs,
                        self.co.embedded_order,
                        self.rtol,
                        &self.scale,
                        &self.relative,
                    )
                }
            }
            .min(self.ctrl.h_max);
        }
        if !self.have_jac {
            self.eval_jacobian(sys, *t, y, self.first_kind)?;
        }
        loop {
            let (h, clipped) = if self.h >= remaining * (1.0 - 1e-12)
                || (self.fixed.is_none() && self.h * 1.01 >= remaining)
            {
                (remaining, true)
            } else {
                (self.h, false)
            };
            if !clipped && *t + h == *t {
                return Err(Error::Solver(format!(
                    "{name}: the step size {h:e} s no longer changes t = {:e} s (set solver.h_min_s, or loosen the tolerance or the absolute error scales)",
                    *t
                )));
            }
            if !self.factorize(sys, *t, y, h)? {
                if self.fixed.is_some() {
                    return Err(Error::Solver(format!(
                        "{name}: the stage matrix is singular for the fixed step {h:e} s at t = {:e} s",
                        *t
                    )));
                }
                self.reject(h, f64::INFINITY, *t)?;
                continue;
            }
            self.attempt(sys, *t, y, h);
            let finite = self.ynew.iter().all(|v| v.is_finite());
            let err = if finite {
                error_norm(
                    &self.errv,
                    y,
                    &self.ynew,
                    self.rtol,
                    &self.scale,
                    &self.relative,
                )
            } else {
                f64::INFINITY
            };
            if err.is_nan() && self.fixed.is_none() {
                return Err(Error::Solver(format!(
                    "{name}: the error norm is undefined at t = {:e} s: an unknown that is exactly zero has a zero absolute error scale",
                    *t
                )));
            }
            if self.fixed.is_none() && err > 1.0 {
                self.reject(h, err, *t)?;
                continue;
            }
            if !finite {
                return Err(Error::NonFinite {
                    method: name,
                    t: *t,
                    h,
                    component: self.ynew.iter().position(|v| !v.is_finite()).unwrap_or(0),
                });
            }
            // accept
            self.stats.accepted += 1;
            self.y0.copy_from_slice(y);
            std::mem::swap(&mut self.f0, &mut self.fy);
            y.copy_from_slice(&self.ynew);
            self.last = (*t, h);
            *t = if clipped { t_stop } else { *t + h };
            self.t1 = *t;
            self.have_f = false;
            self.f1_valid = false;
            self.have_jac = false;
            let err = if self.fixed.is_some() { 0.0 } else { err };
            if self.fixed.is_none() {
                let proposal = self
                    .ctrl
                    .accepted(h, err, self.err_prev, self.last_rejected);
                self.h = if clipped {
                    proposal.max(self.h).min(self.ctrl.h_max)
                } else {
                    proposal
                };
                self.err_prev = err.max(1e-4);
            }
            self.last_rejected = false;
            return Ok(StepInfo { h, err });
        }
    }

    fn invalidate(&mut self) {
        self.have_f = false;
        self.f1_valid = false;
        self.have_jac = false;
        self.lin.invalidate();
    }

    fn invalidate_pattern(&mut self) {
        self.invalidate();
        self.lin.invalidate_pattern();
    }

    fn dense(&mut self, sys: &mut dyn OdeSystem, theta: f64, out: &mut [f64]) {
        let (_, h) = self.last;
        if self.y0.len() != out.len() || self.stats.accepted == 0 {
            out.iter_mut().for_each(|v| *v = f64::NAN);
            return;
        }
        if !self.f1_valid {
            sys.rhs(self.t1, &self.ynew, &mut self.f1);
            self.stats.f_evals += 1;
            self.f1_valid = true;
        }
        hermite(theta, h, &self.y0, &self.f0, &self.ynew, &self.f1, out);
    }

    fn last_step(&self) -> (f64, f64) {
        self.last
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    fn save(&self) -> SolverState {
        SolverState {
            h: self.h,
            err_prev: self.err_prev,
            stats: self.stats,
            last_rejected: self.last_rejected,
            aux: Vec::new(),
        }
    }

    fn restore(&mut self, s: &SolverState) {
        self.h = s.h;
        self.err_prev = s.err_prev;
        self.stats = s.stats;
        self.last_rejected = s.last_rejected;
        self.invalidate();
    }
}

/// y += a x.
#[inline]
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (yq, xq) in y.iter_mut().zip(x) {
        *yq += a * xq;
    }
}

#[cfg(test)]
#[path = "rosenbrock_tests.rs"]
mod tests;
