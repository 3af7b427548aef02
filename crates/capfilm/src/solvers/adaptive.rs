//! The step driver shared by the explicit Runge–Kutta engine (`erk.rs`) and
//! the Rosenbrock engine (`rosenbrock/`): the starting step, clipping to the
//! stop time, the attempt / reject / accept loop and its counters, written
//! once. An engine supplies only what differs (the [`Engine`] trait): its
//! per-step preparation (f(y0); the Rosenbrock Jacobian), one attempt of size
//! h (an ERK stage pass with its embedded error; a Rosenbrock factorisation
//! and stage solves) and its bookkeeping on acceptance (FSAL, dense-output
//! data).
//!
//! Fixed-step mode (`StepControl::fixed`) runs the same loop without error
//! control: no rejection, no controller update, the attempt is accepted
//! unless it is non-finite (an error) or its stage matrix is singular (an
//! error).

use super::controller::{initial_step_finish, initial_step_h0, Controller, StepMemory};
use super::{Attempt, OdeSystem, SolverState, StepInfo, StepStats};
use crate::error::{Error, Result};

/// A fixed step that would leave less than this fraction of itself before
/// t_stop is stretched to t_stop (see [`clip_to_stop`]).
pub const FIXED_STRETCH: f64 = 1e-6;

/// An adaptive step that would leave less than this fraction of itself
/// before t_stop is stretched to t_stop.
pub const ADAPTIVE_STRETCH: f64 = 1e-2;

/// The step to take from the proposal `h` with `remaining` before t_stop,
/// and whether it was clipped to land on t_stop exactly. One rule for both
/// engines: a step that would leave less than ε·h before t_stop is
/// stretched to t_stop (remaining ≤ (1 + ε)·h), with ε = [`FIXED_STRETCH`]
/// for fixed steps and [`ADAPTIVE_STRETCH`] for adaptive ones; a longer
/// proposal is shortened to `remaining`.
///
/// Why relative to h and not to the remaining time: the leftover after the
/// step, remaining − h, is what becomes the next step, so it is the
/// leftover measured in units of h that must be bounded below. The former
/// ERK rule (stretch when h ≥ (1 − 10⁻¹²)·remaining) tolerated only a
/// leftover of 10⁻¹² of the remaining time, i.e. ≈ 10⁻¹² h at the last step,
/// while the round-off of t accumulated over n fixed steps is up to
/// ≈ n·ε_mach·t = n²·ε_mach·h (2·10⁻¹⁰ h after 1000 steps): a run whose
/// stop time is a whole number of steps then could end with a sliver step,
/// a full stage pass for nothing. Measured before the change: the
/// convergence and work-precision studies' fixed-step euler/heun/rk4 runs
/// of T/2^k took 2^k + 1 steps (257 for 256, …, 4097 for 4096). With ε·h the last step is never shorter
/// than ε·h (a sliver would need remaining − h < ε·h, which is stretched
/// away), and no step is ever longer than (1 + ε)·h: 10⁻⁶ for fixed
/// steps keeps Δt of a convergence study exact far below what an order
/// fit resolves; adaptive steps accept 1% (the proposal's safety factor
/// 0.9 is a larger margin). max(10⁻¹²·remaining, 10⁻⁶·h) would be the
/// same rule: when the stretch can apply, remaining ≈ h, so the first term
/// never decides.
pub fn clip_to_stop(h: f64, remaining: f64, adaptive: bool) -> (f64, bool) {
    let eps = if adaptive {
        ADAPTIVE_STRETCH
    } else {
        FIXED_STRETCH
    };
    if remaining <= h * (1.0 + eps) {
        (remaining, true)
    } else {
        (h, false)
    }
}

/// The step-size state of an engine: controller, its memory (saved in
/// checkpoints), the optional user starting step and fixed-step mode.
#[derive(Clone, Debug)]
pub struct StepControl {
    pub ctrl: Controller,
    pub mem: StepMemory,
    pub h_init: Option<f64>,
    /// Constant steps of this size without error control.
    pub fixed: Option<f64>,
    /// Every attempt, when recording (diagnostics).
    pub log: Option<Vec<Attempt>>,
}

impl StepControl {
    pub fn new(ctrl: Controller, h_init: Option<f64>) -> Self {
        StepControl {
            ctrl,
            mem: StepMemory::default(),
            h_init,
            fixed: None,
            log: None,
        }
    }

    /// Switch to constant steps of size `h`.
    pub fn set_fixed(&mut self, h: f64) {
        self.fixed = Some(h);
        self.mem.h = h;
    }

    /// The checkpointed state of an engine: this step memory and `stats`.
    pub fn save(&self, stats: StepStats) -> SolverState {
        SolverState {
            h: self.mem.h,
            err_prev: self.mem.err_prev,
            stats,
            last_rejected: self.mem.last_rejected,
            aux: Vec::new(),
        }
    }

    /// Restore the step memory from `s`; returns the stats to restore.
    pub fn restore(&mut self, s: &SolverState) -> StepStats {
        self.mem.h = s.h;
        self.mem.err_prev = s.err_prev;
        self.mem.last_rejected = s.last_rejected;
        s.stats
    }
}

/// Outcome of one attempt.
pub enum Trial {
    /// The stage matrix could not be factorised at this h.
    Singular,
    /// A new solution with error norm `err` (any value in fixed-step mode);
    /// `nonfinite` is the first non-finite component of it, if any.
    Done { err: f64, nonfinite: Option<usize> },
}

/// Buffers for Hairer's starting step: f(t, y), a scratch state and a
/// scratch derivative, and the error weights.
pub struct StartBuffers<'a> {
    pub f0: &'a [f64],
    pub ytmp: &'a mut [f64],
    pub f1: &'a mut [f64],
    pub rtol: f64,
    pub scale: &'a [f64],
    pub relative: &'a [f64],
}

/// What an engine provides to [`step`].
pub trait Engine {
    /// Method name (error messages).
    fn method(&self) -> &'static str;
    fn control(&mut self) -> &mut StepControl;
    fn counters(&mut self) -> &mut StepStats;
    /// Size the buffers and make f(t, y) available (before the start step).
    fn begin(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64]);
    fn start_buffers(&mut self) -> StartBuffers<'_>;
    /// Work shared by all attempts of this step (the Rosenbrock Jacobian).
    fn prepare(&mut self, _sys: &mut dyn OdeSystem, _t: f64, _y: &[f64]) -> Result<()> {
        Ok(())
    }
    /// One attempt of size `h` from (t, y).
    fn attempt_step(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64], h: f64)
        -> Result<Trial>;
    /// The attempt of size `h` from `t0` was accepted: move its solution
    /// into `y` (now at `t1`) and keep what dense output and the next step
    /// need.
    fn accept_step(&mut self, sys: &mut dyn OdeSystem, t0: f64, t1: f64, h: f64, y: &mut [f64]);
    /// The unknown that decided the last attempt's error norm (`y` is the
    /// state the attempt started from), if the engine can tell.
    fn worst_component(&self, _y: &[f64]) -> Option<usize> {
        None
    }
    /// Appended to the step-collapse error.
    fn collapse_hint(&self) -> &'static str {
        ""
    }
}

/// Hairer's starting step (Solving ODEs I, §II.4) for an estimator of the
/// controller's order, from the buffers of the engine (one f evaluation).
pub(crate) fn start_step<E: Engine + ?Sized>(
    e: &mut E,
    sys: &mut dyn OdeSystem,
    t: f64,
    y: &[f64],
) -> f64 {
    let order = e.control().ctrl.k as u32 - 1;
    let b = e.start_buffers();
    let h0 = initial_step_h0(y, b.f0, b.rtol, b.scale, b.relative);
    for ((yt, yq), fq) in b.ytmp.iter_mut().zip(y).zip(b.f0) {
        *yt = yq + h0 * fq;
    }
    sys.rhs(t + h0, b.ytmp, b.f1);
    let h = initial_step_finish(h0, y, b.f0, b.f1, order, b.rtol, b.scale, b.relative);
    e.counters().f_evals += 1;
    h
}

/// Advance `(t, y)` by one accepted step of engine `e`, never past `t_stop`.
pub fn step<E: Engine + ?Sized>(
    e: &mut E,
    sys: &mut dyn OdeSystem,
    t: &mut f64,
    y: &mut [f64],
    t_stop: f64,
) -> Result<StepInfo> {
    let name = e.method();
    let remaining = t_stop - *t;
    if remaining <= 0.0 || remaining.is_nan() {
        return Err(Error::Solver(format!(
            "{name}: asked to step to t = {t_stop:e} s from t = {:e} s",
            *t
        )));
    }
    e.begin(sys, *t, y);
    if e.control().mem.h <= 0.0 {
        let h = match e.control().h_init {
            Some(h) => h,
            None => start_step(e, sys, *t, y),
        };
        let sc = e.control();
        sc.mem.h = h.min(sc.ctrl.h_max);
    }
    e.prepare(sys, *t, y)?;
    let fixed = e.control().fixed.is_some();
    loop {
        let sc = e.control();
        let (h, clipped) = clip_to_stop(sc.mem.h, remaining, !fixed);
        if !clipped && *t + h == *t {
            return Err(Error::Solver(format!(
                "{name}: the step size {h:e} s no longer changes t = {:e} s (set solver.h_min_s, or loosen the tolerance or the absolute error scales)",
                *t
            )));
        }
        let (err, nonfinite) = match e.attempt_step(sys, *t, y, h)? {
            Trial::Singular if fixed => {
                return Err(Error::Solver(format!(
                    "{name}: the stage matrix is singular for the fixed step {h:e} s at t = {:e} s",
                    *t
                )));
            }
            Trial::Singular => (f64::INFINITY, None),
            Trial::Done { err, nonfinite } => (err, nonfinite),
        };
        if e.control().log.is_some() {
            let accepted = fixed || !(nonfinite.is_some() || err > 1.0 || err.is_nan());
            let worst = if fixed { None } else { e.worst_component(y) };
            if let Some(log) = &mut e.control().log {
                log.push(Attempt {
                    t: *t,
                    h,
                    err,
                    accepted,
                    worst,
                });
            }
        }
        // a NaN error rejects the step
        if !fixed && (nonfinite.is_some() || err > 1.0 || err.is_nan()) {
            let err = if nonfinite.is_some() {
                f64::INFINITY
            } else {
                err
            };
            e.counters().rejected += 1;
            let sc = e.control();
            if sc.ctrl.reject(&mut sc.mem, h, err) {
                let (h_new, h_min) = (sc.mem.h, sc.ctrl.h_min);
                return Err(Error::Solver(format!(
                    "{name}: step size collapsed to {h_new:e} s (below solver.h_min_s = {h_min:e} s) at t = {:e} s{}",
                    *t,
                    e.collapse_hint()
                )));
            }
            continue;
        }
        if let Some(component) = nonfinite {
            return Err(Error::NonFinite {
                method: name,
                t: *t,
                h,
                component,
            });
        }
        e.counters().accepted += 1;
        let t0 = *t;
        let t1 = if clipped { t_stop } else { t0 + h };
        e.accept_step(sys, t0, t1, h, y);
        *t = t1;
        let sc = e.control();
        if !fixed {
            sc.ctrl.accept(&mut sc.mem, h, err, clipped);
        }
        sc.mem.last_rejected = false;
        return Ok(StepInfo { h, err });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solvers::erk::Erk;
    use crate::solvers::rosenbrock::{Rosenbrock, Scheme};
    use crate::solvers::tableau::RK4;
    use crate::solvers::{Jacobian, JacobianKind, Solver};

    /// y' = −y.
    struct Decay;
    impl OdeSystem for Decay {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -y[0];
        }
        fn jacobian(&mut self, _t: f64, _y: &[f64], _k: JacobianKind, jac: &mut Jacobian) -> bool {
            *jac = Jacobian {
                second_order: false,
                m: 1,
                idx: vec![(0, 0)],
                mass: vec![1.0],
                kx: vec![-1.0],
                kv: vec![0.0],
                pattern: 1,
            };
            true
        }
        fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
            scale[0] = 1.0;
            relative[0] = 1.0;
        }
    }

    #[test]
    fn the_rule() {
        // within ε·h of t_stop: stretched; beyond: the proposal
        assert_eq!(clip_to_stop(1.0, 1.0 + 0.9e-6, false), (1.0 + 0.9e-6, true));
        assert_eq!(clip_to_stop(1.0, 1.0 + 1.1e-6, false), (1.0, false));
        assert_eq!(clip_to_stop(1.0, 1.009, true), (1.009, true));
        assert_eq!(clip_to_stop(1.0, 1.011, true), (1.0, false));
        // a proposal past t_stop is shortened
        assert_eq!(clip_to_stop(1.0, 0.3, false), (0.3, true));
    }

    /// Fixed steps of T/n reach T in exactly n steps, for both engines,
    /// whatever the round-off of t (the former ERK rule took n + 1 steps,
    /// the last a sliver, for e.g. T = 0.32e-6, n = 256).
    #[test]
    fn fixed_steps_leave_no_sliver() {
        for (t_end, n) in [(0.32e-6, 256u64), (3.3e-7, 4096), (1.0, 1000), (0.1, 3)] {
            let engines: Vec<Box<dyn Solver>> = vec![
                Box::new(Erk::fixed(RK4, t_end / n as f64)),
                Box::new(
                    Rosenbrock::new(Scheme::Ros34pw2, 1.0, f64::INFINITY, 0.0, None)
                        .with_fixed_step(t_end / n as f64),
                ),
            ];
            for mut s in engines {
                let (mut t, mut y) = (0.0, vec![1.0]);
                while t < t_end {
                    s.step(&mut Decay, &mut t, &mut y, t_end).unwrap();
                }
                let name = s.name();
                assert_eq!((t, s.stats().accepted), (t_end, n), "{name}, T = {t_end:e}");
            }
        }
    }
}
