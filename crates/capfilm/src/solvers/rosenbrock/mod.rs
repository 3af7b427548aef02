//! One Rosenbrock engine for every coefficient set (`rosenbrock/coeffs.rs`),
//! in the transformed form of Hairer & Wanner (II, §IV.7):
//! (I/(hγ) − J) U_i = f(t + α_i h, y + Σ a_ij U_j) + Σ (c_ij/h) U_j,
//! y1 = y + Σ m_i U_i, error estimate Σ (m_i − m̂_i) U_i, with the PI
//! controller, error norm and starting step of `controller.rs` (as `erk.rs`).
//! `linsolve.rs` solves the stage systems, reducing the 2m×2m matrix of the
//! inertial model to m×m.
//!
//! - **ROS34PW2** (the default `rosenbrock`), 3(2), stiffly accurate,
//!   L-stable, and a W-method: its order conditions hold for *any* matrix in
//!   place of J (checked in `rosenbrock/coeffs.rs`; the perturbed-Jacobian
//!   test measures order 3 with 0.8 J). So it keeps its order with
//!   `JacobianKind::SpdApprox`, the PSD part of each pair block, for which
//!   A = M − hγKv − (hγ)²Kx is symmetric positive definite and sparse
//!   Cholesky applies (4× cheaper than LU on the N = 2000 particle system:
//!   2.7 ms against 11 ms per numeric factorisation, m = 4000). The
//!   approximation costs only stability margin on the non-symmetric remainder.
//!   If the Cholesky meets a non-positive pivot, the step is redone with
//!   `Exact` and LU (a second Jacobian evaluation, counted).
//!   [`Rosenbrock::with_exact_jacobian`] selects `Exact` + LU from the start.
//! - **ROS3P**, 3(2), A-stable but not L-stable (R(∞) = −0.73); classical
//!   (needs the exact J: with 0.8 J it drops to order 1); `Exact` + LU; its
//!   stages 2 and 3 share one f. Caution: its embedded formula equals the
//!   main one on every linear constant-coefficient problem
//!   ((b − b̂)ᵀB^k𝟙 = 0 for all k), so the estimate sees only nonlinear terms
//!   and accepts far too large steps on near-linear stiff dynamics (a spring
//!   with a dashpot: 2e-2 scaled error at rtol 1e-6, see the tests). Use it
//!   with fixed steps or a tight `h_max`, not as an adaptive default.
//! - **Rodas4**, 4(3), stiffly accurate, L-stable; `Exact` + LU.
//!
//! Cost per step of an s-stage scheme: 1 Jacobian evaluation (rejected
//! attempts reuse it); per attempt 1 numeric factorisation, s solves (a
//! second-order solve adds one sparse Kx mat-vec) and s − 1 stage f's
//! (ROS3P: 1); plus f(y0) once. f(y1) is evaluated only by `dense` (cubic
//! Hermite from y0, f0, y1, f1) and then serves as the next step's f(y0).
//! Measured on the default scene (N = 2000 inertial, 3.2 pairs/particle): J
//! 0.6 ms, LLT 2.7 ms, 4 LLT solves 1.0 ms, 4 f 1.0 ms per ROS34PW2 attempt.
//!
//! Jacobian reuse: J is re-evaluated at every step, never carried over. It
//! is ~11% of an attempt (above), and a reused J still needs a new
//! factorisation whenever h changes, which the controller does every step;
//! carrying J would also make the result depend on when it was last
//! evaluated, which a restart cannot reproduce. With J evaluated at each
//! step's own (t, y), `restore` gives bit-identical runs (tested). Symbolic
//! analyses are kept while `Jacobian::pattern` is unchanged.
//!
//! Allocation: buffers are sized on the first step (and when the dimension
//! changes). Measured with a counting allocator on a 2D spring grid: no
//! allocation per step, faer included, with LLT up to m = 16000 and LU at
//! m = 2000; faer's supernodal LU allocates internally at m = 16000.
//!
//! Non-autonomous terms hγ_i ∂f/∂t are not included (f has no explicit t);
//! stage times t + α_i h are still passed to `rhs`.
//!
//! The attempt of one step (Jacobian, factorisation, stages) is in
//! `stages.rs`.

pub mod coeffs;
pub mod linsolve;
mod stages;

use self::coeffs::Coeffs;
use self::linsolve::StageSolver;
use super::adaptive::{self, Engine, StartBuffers, StepControl, Trial};
use super::controller::{error_argmax, error_norm, ControlOptions, Controller};
use super::{
    hermite, Attempt, Jacobian, JacobianKind, OdeSystem, Solver, SolverState, StepInfo, StepStats,
};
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

/// Work vectors of the state's dimension.
#[derive(Default)]
struct Work {
    /// Stage values U_i.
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
}

impl Work {
    fn new(n: usize, stages: usize) -> Self {
        let z = || vec![0.0; n];
        Work {
            u: vec![z(); stages],
            g: z(),
            fs: z(),
            ytmp: z(),
            ynew: z(),
            errv: z(),
            fy: z(),
            y0: z(),
            f0: z(),
            f1: z(),
            scale: z(),
            relative: z(),
        }
    }
}

/// Rosenbrock solver (adaptive, or fixed step with [`Rosenbrock::with_fixed_step`]).
pub struct Rosenbrock {
    co: Coeffs,
    /// Jacobian kind tried first in each step.
    first_kind: JacobianKind,
    rtol: f64,
    /// Filter the error estimate with (I − hγJ)⁻¹ (`with_error_filter`).
    filter: bool,
    /// Controller, its memory, fixed-step mode (`adaptive.rs`).
    sc: StepControl,
    jac: Jacobian,
    jac_kind: JacobianKind,
    have_jac: bool,
    lin: StageSolver,
    w: Work,
    have_f: bool,
    f1_valid: bool,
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
            filter: false,
            sc: StepControl::new(Controller::new(co.embedded_order + 1, h_max, h_min), h_init),
            jac: Jacobian::default(),
            jac_kind: JacobianKind::Exact,
            have_jac: false,
            lin: StageSolver::default(),
            w: Work::default(),
            have_f: false,
            f1_valid: false,
            last: (0.0, 0.0),
            t1: 0.0,
            stats: StepStats::default(),
        }
    }

    /// Constant steps of size `h` without error control (convergence
    /// studies); the last step is clipped to `t_stop`.
    pub fn with_fixed_step(mut self, h: f64) -> Self {
        self.sc.set_fixed(h);
        self
    }

    /// Use the exact Jacobian with LU also for ROS34PW2 (whose default is
    /// `SpdApprox` with Cholesky); for problems whose PSD approximation is
    /// poor, and to compare the two paths.
    pub fn with_exact_jacobian(mut self) -> Self {
        self.first_kind = JacobianKind::Exact;
        self
    }

    /// Filter the error estimate: e ← (I − hγJ)⁻¹ e, one more solve with
    /// the stage matrix already factorised (Hairer & Wanner II §IV.8, the
    /// estimate of RADAU5; Shampine's filter). On non-stiff components the
    /// factor is I + O(h), so the estimate keeps its order; on a stiff
    /// component with eigenvalue λ it is divided by |1 − hγλ|, which removes
    /// what an embedded formula that is not L-stable leaves of a stiff
    /// transient (ROS34PW2's embedded method has R̂(∞) ≠ 0).
    pub fn with_error_filter(mut self, on: bool) -> Self {
        self.filter = on;
        self
    }

    /// The scene's step-size controller settings (`solver.controller`,
    /// `fac_max`, `safety`).
    pub fn with_control(mut self, o: &ControlOptions) -> Self {
        self.sc.ctrl = self.sc.ctrl.clone().configured(o);
        self
    }

    /// The coefficient set in use.
    pub fn coefficients(&self) -> &Coeffs {
        &self.co
    }

    fn ensure(&mut self, sys: &dyn OdeSystem) {
        let n = sys.dim();
        if self.w.ytmp.len() != n {
            self.w = Work::new(n, self.co.stages);
            sys.error_scale(&mut self.w.scale, &mut self.w.relative);
            self.have_f = false;
            self.f1_valid = false;
            self.have_jac = false;
        }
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
        adaptive::step(self, sys, t, y, t_stop)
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
        if self.w.y0.len() != out.len() || self.stats.accepted == 0 {
            out.iter_mut().for_each(|v| *v = f64::NAN);
            return;
        }
        if !self.f1_valid {
            sys.rhs(self.t1, &self.w.ynew, &mut self.w.f1);
            self.stats.f_evals += 1;
            self.f1_valid = true;
        }
        hermite(
            theta,
            h,
            &self.w.y0,
            &self.w.f0,
            &self.w.ynew,
            &self.w.f1,
            out,
        );
    }

    fn last_step(&self) -> (f64, f64) {
        self.last
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    fn save(&self) -> SolverState {
        self.sc.save(self.stats)
    }

    fn restore(&mut self, s: &SolverState) {
        self.stats = self.sc.restore(s);
        self.invalidate();
    }

    fn record_attempts(&mut self, on: bool) {
        self.sc.log = on.then(Vec::new);
    }

    fn take_attempts(&mut self) -> Vec<Attempt> {
        self.sc.log.as_mut().map(std::mem::take).unwrap_or_default()
    }
}

/// What the multirate scheme (`solvers/multirate/`) uses of one engine
/// attempt: the attempt itself and read access to its vectors.
impl Rosenbrock {
    /// One attempt of size `h` from (t, y) with f(y) and the Jacobian
    /// evaluated if not cached; Ok(false) when the stage matrix is singular.
    pub(crate) fn single_attempt(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<bool> {
        self.begin(sys, t, y);
        self.prepare(sys, t, y)?;
        if !self.factorize(sys, t, y, h)? {
            return Ok(false);
        }
        self.attempt(sys, t, y, h);
        Ok(true)
    }

    /// The last attempt's error vector, solution, f at its start, the
    /// Jacobian it used and the error weights.
    pub(crate) fn attempt_vectors(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.w.errv, &self.w.ynew, &self.w.fy)
    }

    /// Symbolic analyses of the stage matrix's pattern since this solver
    /// was made (fresh AMD orderings and reused ones).
    pub(crate) fn pattern_analyses(&self) -> u64 {
        self.lin.amd_analyses + self.lin.reordered_analyses
    }

    pub(crate) fn current_jacobian(&self) -> &Jacobian {
        &self.jac
    }

    pub(crate) fn weights(&self) -> (f64, &[f64], &[f64]) {
        (self.rtol, &self.w.scale, &self.w.relative)
    }

    pub(crate) fn add_stats(&mut self, s: StepStats) {
        self.stats.f_evals += s.f_evals;
        self.stats.jac_evals += s.jac_evals;
        self.stats.factorizations += s.factorizations;
        self.stats.solves += s.solves;
        self.stats.rejected += s.rejected;
    }

    /// Drop the cached f(y0) (and f(y1)): the system's f changed without a
    /// change of y (drift-coupled noise, `OdeSystem::begin_interval`).
    pub(crate) fn forget_f(&mut self) {
        self.have_f = false;
        self.f1_valid = false;
    }

    pub(crate) fn stats_mut(&mut self) -> &mut StepStats {
        &mut self.stats
    }
}

impl Engine for Rosenbrock {
    fn method(&self) -> &'static str {
        self.co.name
    }

    fn control(&mut self) -> &mut StepControl {
        &mut self.sc
    }

    fn counters(&mut self) -> &mut StepStats {
        &mut self.stats
    }

    fn begin(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]) {
        self.ensure(sys);
        if !self.have_f {
            if self.f1_valid {
                self.w.fy.copy_from_slice(&self.w.f1);
            } else {
                sys.rhs(t, y, &mut self.w.fy);
                self.stats.f_evals += 1;
            }
            self.have_f = true;
        }
    }

    fn start_buffers(&mut self) -> StartBuffers<'_> {
        StartBuffers {
            f0: &self.w.fy,
            ytmp: &mut self.w.ytmp,
            f1: &mut self.w.fs,
            rtol: self.rtol,
            scale: &self.w.scale,
            relative: &self.w.relative,
        }
    }

    fn prepare(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]) -> Result<()> {
        if !self.have_jac {
            self.eval_jacobian(sys, t, y, self.first_kind)?;
        }
        Ok(())
    }

    fn attempt_step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<Trial> {
        if !self.factorize(sys, t, y, h)? {
            return Ok(Trial::Singular);
        }
        self.attempt(sys, t, y, h);
        let nonfinite = self.w.ynew.iter().position(|v| !v.is_finite());
        if self.sc.fixed.is_some() {
            return Ok(Trial::Done {
                err: 0.0,
                nonfinite,
            });
        }
        let err = if nonfinite.is_none() {
            error_norm(
                &self.w.errv,
                y,
                &self.w.ynew,
                self.rtol,
                &self.w.scale,
                &self.w.relative,
            )
        } else {
            f64::INFINITY
        };
        if err.is_nan() {
            return Err(Error::Solver(format!(
                "{}: the error norm is undefined at t = {t:e} s: an unknown that is exactly zero has a zero absolute error scale",
                self.co.name
            )));
        }
        Ok(Trial::Done { err, nonfinite })
    }

    fn worst_component(&self, y: &[f64]) -> Option<usize> {
        error_argmax(
            &self.w.errv,
            y,
            &self.w.ynew,
            self.rtol,
            &self.w.scale,
            &self.w.relative,
        )
    }

    fn accept_step(&mut self, _sys: &mut dyn OdeSystem, t0: f64, t1: f64, h: f64, y: &mut [f64]) {
        self.w.y0.copy_from_slice(y);
        std::mem::swap(&mut self.w.f0, &mut self.w.fy);
        y.copy_from_slice(&self.w.ynew);
        self.last = (t0, h);
        self.t1 = t1;
        self.have_f = false;
        self.f1_valid = false;
        self.have_jac = false;
    }
}

#[cfg(test)]
mod tests;
