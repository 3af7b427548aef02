//! Time integration of the first-order ODE y' = f(t, y) (docs/DESIGN.md §4).
//!
//! As in diffsol, a solver does not own the loop or the state: `step`
//! advances one accepted step of the caller's `(t, y)`, and the caller may
//! change `y` between steps (noise increment, neighbour rebuild) and then
//! calls `invalidate`. Problem ([`OdeSystem`]), state and method are separate
//! types. Explicit Runge–Kutta methods are one engine driven by Butcher
//! tableaux held as data (`tableau.rs`, `erk.rs`); the Rosenbrock schemes are
//! one engine driven by coefficient sets (`rosenbrock/`). Both adaptive
//! engines run the one step driver of `adaptive.rs` (starting step, clipping
//! to the stop time, attempt / reject / accept loop).

pub mod adaptive;
pub mod controller;
pub mod erk;
pub mod events;
pub mod multirate;
pub mod noise;
pub mod rosenbrock;
pub mod tableau;
pub mod verlet;

use crate::error::Result;
use serde::{Deserialize, Serialize};

/// How a Jacobian is wanted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianKind {
    /// ∂f/∂y as accurately as the problem can give it.
    Exact,
    /// A symmetric positive semi-definite approximation of the stiff part
    /// (for W-methods with a Cholesky factorisation): each pair block is
    /// replaced by its PSD part.
    SpdApprox,
}

/// Sparse Jacobian information in a form that lets the linear systems of
/// implicit methods be reduced.
///
/// First-order problems (`second_order == false`): J = M⁻¹ Kx, where M is the
/// diagonal `mass` (M = I for a plain ODE). Second-order problems
/// (`y = (x, v)`, x' = v, v' = M⁻¹ F(x, v)): J = [[0, I], [M⁻¹Kx, M⁻¹Kv]] with
/// Kx = ∂F/∂x, Kv = ∂F/∂v. Entries are triplets at fixed positions `idx`
/// (duplicates are summed); `mass`, `kx`, `kv` hold one value per triplet
/// (`mass` is non-zero only on the diagonal). `pattern` changes whenever
/// `idx` changes, so a symbolic factorisation can be reused while it stays.
#[derive(Clone, Debug, Default)]
pub struct Jacobian {
    pub second_order: bool,
    /// Size m of the (reduced) matrix: dim for first-order, dim/2 for
    /// second-order problems.
    pub m: usize,
    pub idx: Vec<(u32, u32)>,
    pub mass: Vec<f64>,
    pub kx: Vec<f64>,
    pub kv: Vec<f64>,
    pub pattern: u64,
}

/// A problem y' = f(t, y).
pub trait OdeSystem {
    /// Number of unknowns.
    fn dim(&self) -> usize;

    /// f(t, y) into `dy`.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]);

    /// `Some(p)` when y = (x, v) with x = y[..p], v = y[p..] and x' = v, so
    /// that second-order integrators (Verlet) apply.
    fn second_order(&self) -> Option<usize> {
        None
    }

    /// Acceleration of the forces that do not depend on velocity (second-
    /// order problems with a damping split). Returns false when unsupported.
    fn conservative_accel(&mut self, _x: &[f64], _a: &mut [f64]) -> bool {
        false
    }

    /// Apply the exact flow of the velocity-damping terms (drag, dashpot,
    /// lubrication; linear in v for frozen x) over `tau` to `v`, pair by
    /// pair (Shardlow splitting), forward or in reverse order. Returns false
    /// when unsupported.
    fn damp(&mut self, _x: &[f64], _v: &mut [f64], _tau: f64, _reverse: bool) -> bool {
        false
    }

    /// A hint: the next [`OdeSystem::damp`] will see positions `x` and
    /// `tau`, and the caller evaluates the forces first. A system may start
    /// the damping's preparation now, on another thread; it must give the
    /// same result as without the hint.
    fn prepare_damp(&mut self, _x: &[f64], _tau: f64) {}

    /// Fill `jac` at (t, y). Returns false when the problem has no Jacobian.
    fn jacobian(&mut self, _t: f64, _y: &[f64], _kind: JacobianKind, _jac: &mut Jacobian) -> bool {
        false
    }

    /// Per-unknown absolute error scale: the error norm divides each local
    /// error by `rtol · (scale_i + |y_i|·relative_i)`; see `controller`.
    /// Prepare partial evaluations of f for the unknowns `comps`
    /// (ascending): afterwards [`OdeSystem::rhs_subset`] gives those
    /// components of f. Returns false when the problem has no cheaper
    /// partial evaluation (then `rhs_subset` is the full `rhs`).
    fn prepare_subset(&mut self, _comps: &[usize]) -> bool {
        false
    }

    /// f(t, y) at the components prepared by [`OdeSystem::prepare_subset`]
    /// (the others of `dy` are unspecified).
    fn rhs_subset(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.rhs(t, y, dy)
    }

    /// The Jacobian at (t, y) of the unknowns prepared by
    /// [`OdeSystem::prepare_subset`] alone, at the cost of those unknowns: the
    /// principal submatrix of [`OdeSystem::jacobian`]'s at the same state,
    /// the unknowns renumbered in the order of `comps`, the triplets in an
    /// order of the system's own (the same at every call while the prepared
    /// subset is unchanged); `jac.pattern` is left to the caller. Returns
    /// false when the problem has none for the prepared subset.
    fn jacobian_subset(
        &mut self,
        _t: f64,
        _y: &[f64],
        _kind: JacobianKind,
        _jac: &mut Jacobian,
    ) -> bool {
        false
    }

    /// Whether the frozen neighbour lists the system evaluates with still
    /// hold at state `y` and on the straight path to it (a particle system:
    /// no pair outside the short-range list within the forces' reach,
    /// `neighbors::rebuild::ListGuard`). A solver whose one step can move
    /// particles far (multirate) rejects a step that ends where they do not
    /// (docs/DESIGN.md §17, "Stop 27", "Stop 28"). Default: always.
    fn lists_hold(&self, _y: &[f64]) -> bool {
        true
    }

    /// The solver is about to attempt a step over [t0, t1]: a system
    /// with drift-coupled noise sets its forcing for that interval
    /// (`solvers::noise::DriftForcing`). Returns true when f changed, so
    /// that a cached f(t0, y0) is stale.
    fn begin_interval(&mut self, _t0: f64, _t1: f64) -> bool {
        false
    }

    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        scale.iter_mut().for_each(|s| *s = 0.0);
        relative.iter_mut().for_each(|r| *r = 1.0);
    }
}

/// Work counters of a solver.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepStats {
    pub f_evals: u64,
    pub jac_evals: u64,
    pub factorizations: u64,
    pub solves: u64,
    pub accepted: u64,
    pub rejected: u64,
}

/// What a step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    /// Size of the accepted step.
    pub h: f64,
    /// Error norm of the accepted step (0 for fixed-step methods).
    pub err: f64,
}

/// One attempted step of an adaptive method, recorded for diagnostics
/// ([`Solver::record_attempts`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Attempt {
    pub t: f64,
    pub h: f64,
    /// Error norm (∞ for a non-finite or singular attempt).
    pub err: f64,
    pub accepted: bool,
    /// The unknown whose weighted error decided `err`, if the method knows.
    pub worst: Option<usize>,
}

/// Everything a solver needs to resume bit-identically (checkpoints).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverState {
    /// Next step size to try.
    pub h: f64,
    /// Previous accepted error norm (PI controller memory).
    pub err_prev: f64,
    pub stats: StepStats,
    /// Rejections just before the last acceptance (limits growth).
    pub last_rejected: bool,
    /// Method-specific cached vectors that cannot be recomputed from y.
    pub aux: Vec<f64>,
}

/// A time-stepping method.
pub trait Solver: Send {
    /// Method name as in scene files.
    fn name(&self) -> &'static str;

    /// Classical order of the method (of the propagated solution).
    fn order(&self) -> u32;

    /// Advance `(t, y)` by one accepted step, never past `t_stop`.
    fn step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: &mut f64,
        y: &mut [f64],
        t_stop: f64,
    ) -> Result<StepInfo>;

    /// `y` was changed between steps: drop cached f(y), Jacobians.
    fn invalidate(&mut self);

    /// Only the velocity part of a second-order state changed (noise in the
    /// inertial model).
    fn invalidate_velocities(&mut self) {
        self.invalidate();
    }

    /// The neighbour pattern changed: drop symbolic factorisations too.
    fn invalidate_pattern(&mut self) {
        self.invalidate();
    }

    /// Interpolated state on the last accepted step at t_prev + θ h,
    /// θ ∈ [0, 1], valid until the caller changes `y`. Methods without
    /// native dense output use cubic Hermite interpolation (order 3), which
    /// may evaluate f at the step's end once.
    fn dense(&mut self, sys: &mut dyn OdeSystem, theta: f64, out: &mut [f64]);

    /// Start and size of the last accepted step.
    fn last_step(&self) -> (f64, f64);

    fn stats(&self) -> StepStats;

    fn save(&self) -> SolverState;

    fn restore(&mut self, s: &SolverState);

    /// Start (`true`) or stop recording every attempt (diagnostics; the
    /// adaptive methods only, which share `adaptive.rs`).
    fn record_attempts(&mut self, _on: bool) {}

    /// Method-specific counters for `summary.json` (`solver.details`);
    /// none for most methods.
    fn details(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }

    /// The attempts recorded since the last call.
    fn take_attempts(&mut self) -> Vec<Attempt> {
        Vec::new()
    }
}

/// Cubic Hermite interpolation on [t0, t0 + h] from y0, f0, y1, f1.
pub fn hermite(
    theta: f64,
    h: f64,
    y0: &[f64],
    f0: &[f64],
    y1: &[f64],
    f1: &[f64],
    out: &mut [f64],
) {
    let t = theta;
    let h00 = (1.0 + 2.0 * t) * (1.0 - t) * (1.0 - t);
    let h10 = t * (1.0 - t) * (1.0 - t);
    let h01 = t * t * (3.0 - 2.0 * t);
    let h11 = t * t * (t - 1.0);
    for k in 0..out.len() {
        out[k] = h00 * y0[k] + h10 * h * f0[k] + h01 * y1[k] + h11 * h * f1[k];
    }
}
