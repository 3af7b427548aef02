//! Multirate Rosenbrock (`solver.method = "multirate"`): a macro step of
//! ROS34PW2 for every unknown, then the unknowns whose error it cannot meet
//! are integrated again over the same interval with their own adaptive
//! ROS34PW2 steps, the others held to the macro step's cubic Hermite
//! interpolant. The strategy of Savcenco, Hundsdorfer & Verwer, "A multirate
//! time stepping strategy for stiff ordinary differential equations", BIT 47
//! (2007) 137–155, with this project's W-method and error norm
//! (docs/DESIGN.md §17).
//!
//! One macro step of size H from (t, y):
//! 1. a ROS34PW2 attempt of size H (`Rosenbrock::single_attempt`), with the
//!    per-unknown weighted errors r_q = |e_q| / w_q of `controller.rs`;
//! 2. the refined set F: every unknown with r_q > 1, plus every unknown
//!    coupled to one of them in the Jacobian's pattern (a buffer: for
//!    particles, the other coordinate and the pair partners);
//! 3. if F holds more than [`REFINE_MAX`] of the unknowns, or the step moves
//!    an unknown by more than the displacement bound, the macro step is
//!    rejected; if F is empty it is accepted as it is;
//! 4. otherwise the unknowns in F are integrated from t to t + H by an
//!    adaptive ROS34PW2 on the sub-problem (`subsystem.rs`) whose slow
//!    unknowns follow the Hermite interpolant of (y0, f0, y1, f1) of the
//!    macro step and whose stage matrix is the Jacobian of F at each inner
//!    step's state (`OdeSystem::jacobian_subset`; `solver.inner_jacobian =
//!    "macro"`: the macro Jacobian restricted to F; a W-method keeps its
//!    order with any matrix); the result replaces the macro values of F. An
//!    inner step that moves an unknown of F past the displacement bound
//!    rejects the macro step at once, and the retry is sized from the time
//!    of that crossing.
//!
//! The macro step is controlled so that about [`REFINE_TARGET`] of the
//! unknowns need refinement: the controller sees the (1 − REFINE_TARGET)
//! quantile of r_q in place of the error norm.
//!
//! Order: 3 in every unknown when F is empty; the refined unknowns carry the
//! inner method's error (order 3) plus the interpolation error of the slow
//! unknowns they are coupled to (cubic Hermite: O(H⁴) locally, order 3);
//! the slow unknowns carry the macro step's error, ≤ their tolerance, plus
//! the coupling error from the fast unknowns' macro values, which the buffer
//! keeps one coupling away. Stability: the macro step is ROS34PW2 (L-stable
//! with the exact Jacobian); the inner steps are ROS34PW2 on a principal
//! submatrix. First-order problems only (the overdamped model).
//!
//! Noise: with `brownian.coupling = "split"` the Brownian increments are
//! added by `Simulation::step` after each macro step, for the macro H
//! (Euler–Maruyama splitting at the macro step; the sub-steps add none);
//! with `"drift"` (the default's `auto`) each macro attempt first sets the
//! system's constant forcing amplitude · ΔW/H for its interval
//! (`OdeSystem::begin_interval`), which the inner steps keep
//! (docs/DESIGN.md §4). A macro step whose inner steps reach
//! [`INNER_MAX_STEPS`] is rejected. Counters: `accepted` and `rejected` count macro
//! steps; the inner steps' f evaluations, factorisations, solves and
//! rejections are added to the totals (each inner f is a full evaluation in
//! this prototype).

mod subsystem;

use self::subsystem::{Macro, SubSystem};
use super::adaptive::{clip_to_stop, start_step, Engine};
use super::controller::{weighted_error, ControlOptions, Controller, StepMemory};
use super::rosenbrock::{Rosenbrock, Scheme};
use super::{hermite, Attempt, Jacobian, OdeSystem, Solver, SolverState, StepInfo, StepStats};
use crate::error::{Error, Result};

/// The fraction of unknowns the macro step controller aims to refine (the
/// default of `solver.refine_fraction`; docs/DESIGN.md §17).
pub const REFINE_TARGET: f64 = 0.1;
/// Above this fraction of refined unknowns the macro step is rejected.
pub const REFINE_MAX: f64 = 0.25;

pub struct Multirate {
    ros: Rosenbrock,
    rtol: f64,
    ctrl: Controller,
    mem: StepMemory,
    h_init: Option<f64>,
    h_min: f64,
    /// Next inner step (saved in checkpoints: `SolverState::aux[0]`).
    h_inner: f64,
    /// The scene's controller settings, for the macro and the inner steps.
    control: ControlOptions,
    /// Largest change of any unknown in one macro step.
    max_change: f64,
    /// The fraction of the unknowns a macro step is aimed to refine.
    refine_target: f64,
    /// The filtered error estimate (`solver.error_estimate`), for the macro
    /// and the inner steps.
    filter: bool,
    /// The inner W-matrix: the Jacobian at each inner step's state (true,
    /// `solver.inner_jacobian = "current"`) or the macro step's restricted.
    inner_current: bool,
    y0: Vec<f64>,
    f0: Vec<f64>,
    y1: Vec<f64>,
    f1: Vec<f64>,
    f1_valid: bool,
    last: (f64, f64),
    t1: f64,
    sub_jac: Jacobian,
    pattern: u64,
    full: Vec<f64>,
    dfull: Vec<f64>,
    /// Scratch of one macro step (sized once): per-unknown weighted errors,
    /// their sorted copy for the quantile, the refined marks before and
    /// after the buffer, the refined unknowns and their values.
    ratio: Vec<f64>,
    sorted: Vec<f64>,
    seed: Vec<bool>,
    mark: Vec<bool>,
    comps: Vec<usize>,
    yf: Vec<f64>,
    log: Option<Vec<Attempt>>,
    /// Unknowns refined and inner steps taken, summed over macro steps.
    pub refined_total: u64,
    pub inner_steps: u64,
    /// Partial evaluations of f (the refined unknowns only), not counted in
    /// `StepStats::f_evals`.
    pub partial_f_evals: u64,
    /// Macro rejections: non-finite or singular, too many refined, slow
    /// unknowns moved too far, fast unknowns moved too far, inner steps
    /// ran out ([`INNER_MAX_STEPS`]).
    pub rejections: [u64; 5],
    /// Accepted macro steps after which the displacement bound, not the
    /// error controller, set the next proposed step (a diagnostic: what
    /// limits the macro step, docs/DESIGN.md §17).
    pub displacement_capped: u64,
    /// Macro attempts rejected because they ended where the frozen
    /// short-range list no longer holds (`OdeSystem::lists_hold`).
    pub rejected_lists: u64,
    /// Symbolic analyses of the macro W's pattern before the last restore
    /// (the macro engine counts those since: [`Self::macro_analyses`]).
    analyses_before: u64,
}

impl Multirate {
    /// A multirate ROS34PW2 with relative tolerance `rtol`, step bounds,
    /// optional first macro step, and the largest change of an unknown per
    /// macro step (`max_change`: for particles, [`BOUND_SKINS`] skins, a
    /// limit on how far one macro step moves them under frozen lists).
    pub fn new(rtol: f64, h_max: f64, h_min: f64, h_init: Option<f64>, max_change: f64) -> Self {
        Multirate {
            ros: Rosenbrock::new(Scheme::Ros34pw2, rtol, h_max, h_min, h_init),
            rtol,
            ctrl: Controller::new(3, h_max, h_min),
            mem: StepMemory::default(),
            h_init,
            h_min,
            h_inner: 0.0,
            control: ControlOptions::default(),
            max_change,
            refine_target: REFINE_TARGET,
            filter: false,
            inner_current: true,
            y0: Vec::new(),
            f0: Vec::new(),
            y1: Vec::new(),
            f1: Vec::new(),
            f1_valid: false,
            last: (0.0, 0.0),
            t1: 0.0,
            sub_jac: Jacobian::default(),
            pattern: 0,
            full: Vec::new(),
            dfull: Vec::new(),
            ratio: Vec::new(),
            sorted: Vec::new(),
            seed: Vec::new(),
            mark: Vec::new(),
            comps: Vec::new(),
            yf: Vec::new(),
            log: None,
            refined_total: 0,
            inner_steps: 0,
            partial_f_evals: 0,
            rejections: [0; 5],
            displacement_capped: 0,
            rejected_lists: 0,
            analyses_before: 0,
        }
    }

    /// The scene's step-size controller settings (`solver.controller`,
    /// `fac_max`, `safety`) for the macro steps, the macro attempt's
    /// Rosenbrock and the inner steps.
    pub fn with_control(mut self, o: &ControlOptions) -> Self {
        self.ctrl = self.ctrl.clone().configured(o);
        self.ros = self.ros.with_control(o);
        self.control = *o;
        self
    }

    /// The fraction of the unknowns each macro step is aimed to leave for
    /// refinement (`solver.refine_fraction`; default [`REFINE_TARGET`]).
    pub fn with_refine_target(mut self, fraction: f64) -> Self {
        self.refine_target = fraction;
        self
    }

    /// The inner steps' W-matrix: the system's Jacobian of the refined
    /// unknowns at each inner step's state (`current`, the default) or the
    /// macro step's Jacobian restricted to them (`solver.inner_jacobian`).
    pub fn with_inner_jacobian(mut self, current: bool) -> Self {
        self.inner_current = current;
        self
    }

    /// The macro engine: with the exact Jacobian and LU (`exact`), and the
    /// filtered error estimate (`filter`, `Rosenbrock::with_error_filter`).
    pub fn with_macro_options(mut self, exact: bool, filter: bool) -> Self {
        let (rtol, h_max, h_min, h_init) = (self.rtol, self.ctrl.h_max, self.h_min, self.h_init);
        let ros =
            Rosenbrock::new(Scheme::Ros34pw2, rtol, h_max, h_min, h_init).with_error_filter(filter);
        self.ros = if exact {
            ros.with_exact_jacobian()
        } else {
            ros
        };
        self.filter = filter;
        self
    }

    fn reject(&mut self, h: f64, err: f64) -> Result<()> {
        self.ros.stats_mut().rejected += 1;
        if self.ctrl.reject(&mut self.mem, h, err) {
            return Err(Error::Solver(format!(
                "multirate: macro step collapsed to {:e} s (below solver.h_min_s = {:e} s)",
                self.mem.h, self.ctrl.h_min
            )));
        }
        Ok(())
    }

    /// A macro step moved an unknown by `change` > the bound: retry with
    /// the step the linear prediction allows.
    fn reject_displacement(&mut self, h: f64, change: f64) -> Result<()> {
        self.ros.stats_mut().rejected += 1;
        self.mem.last_rejected = true;
        self.mem.h = DISPLACEMENT_SAFETY * h * self.max_change / change;
        if self.mem.h < self.ctrl.h_min {
            return Err(Error::Solver(format!(
                "multirate: macro step collapsed to {:e} s (below solver.h_min_s = {:e} s): an unknown moved {change:e} in {h:e} s, the bound is {:e}",
                self.mem.h, self.ctrl.h_min, self.max_change
            )));
        }
        Ok(())
    }

    /// The step ended where the frozen lists no longer hold: retry with
    /// half of it.
    fn reject_halve(&mut self, h: f64) -> Result<()> {
        self.ros.stats_mut().rejected += 1;
        self.mem.last_rejected = true;
        self.mem.h = 0.5 * h;
        if self.mem.h < self.ctrl.h_min {
            return Err(Error::Solver(format!(
                "multirate: macro step collapsed to {:e} s (below solver.h_min_s = {:e} s): the frozen short-range list does not hold at the step's end",
                self.mem.h, self.ctrl.h_min
            )));
        }
        Ok(())
    }

    /// The inner steps took [`INNER_MAX_STEPS`] without reaching the end of
    /// the macro step: retry with [`INNER_SHRINK`] of it.
    fn reject_inner(&mut self, h: f64) -> Result<()> {
        self.ros.stats_mut().rejected += 1;
        self.mem.last_rejected = true;
        self.mem.h = INNER_SHRINK * h;
        if self.mem.h < self.ctrl.h_min {
            return Err(Error::Solver(format!(
                "multirate: macro step collapsed to {:e} s (below solver.h_min_s = {:e} s): {INNER_MAX_STEPS} inner steps did not cross a macro step of {h:e} s",
                self.mem.h, self.ctrl.h_min
            )));
        }
        Ok(())
    }

    fn record(&mut self, t: f64, h: f64, err: f64, accepted: bool, worst: Option<usize>) {
        if let Some(log) = &mut self.log {
            log.push(Attempt {
                t,
                h,
                err,
                accepted,
                worst,
            });
        }
    }
}

/// Inner steps one macro step may take: past them the macro step is
/// rejected and retried with [`INNER_SHRINK`] of its size. Over a long macro
/// step (drift-coupled noise, µs in the film) a refined group can change its
/// contacts so often that its inner steps fall to ~1e-12 s (seen at 306 µs
/// of a seed-1 run at stop 25: 718 refined unknowns, a macro step of
/// 1.8 µs). 10 000 until stop 28; with one skin per macro step, three macro
/// steps of the seed-2 run to the 90 % cluster ran into it during cluster
/// merges, 30 000 wasted inner steps of its 98 723. 1000 is 35× the mean
/// inner steps of a macro step there (28, the three excluded)
/// (docs/DESIGN.md §17, "Stop 28").
pub const INNER_MAX_STEPS: u32 = 1_000;
/// The macro step's shrink factor after its inner steps ran out.
pub const INNER_SHRINK: f64 = 0.25;

/// The short-range list is rebuilt before a macro step when the two largest
/// displacements since its build exceed this fraction of the skin
/// (`Rebuilder::short_trigger`), so that each macro step has room for its
/// motion; a step that ends where the list no longer holds is rejected
/// (`OdeSystem::lists_hold`; docs/DESIGN.md §17, "Stop 27").
pub const SHORT_TRIGGER: f64 = 0.0;

/// The displacement bound of a macro step (the largest change of one
/// coordinate), in skins of the short-range list. Until stop 28 it was half
/// the skin, so that the frozen short-range list stayed valid by the skin
/// argument; since then the list guard checks that list pair by pair
/// (`ListGuard::holds`) and the bound only limits how far a macro step moves
/// particles under their frozen capillary pairs and occluder lists
/// (docs/DESIGN.md §17, "Stop 28").
pub const BOUND_SKINS: f64 = 1.0;

impl Multirate {
    /// Symbolic analyses of the macro W's pattern over the whole run (a
    /// new pattern each; docs/DESIGN.md §17, "Stop 33").
    pub fn macro_analyses(&self) -> u64 {
        self.analyses_before + self.ros.pattern_analyses()
    }
}

/// The displacement bound of a macro step for a short-range list of skin
/// `skin` (m): [`BOUND_SKINS`] · skin.
pub fn displacement_bound(skin: f64) -> f64 {
    BOUND_SKINS * skin
}

/// Fraction of the displacement bound a macro step is aimed at.
pub const DISPLACEMENT_SAFETY: f64 = 0.9;

/// The largest change of an unknown between two states.
fn y0_change(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (y - x).abs())
        .fold(0.0, f64::max)
}

/// The q-quantile (0 ≤ q ≤ 1) of `v` (reordered).
fn quantile(v: &mut [f64], q: f64) -> f64 {
    let k = ((v.len() as f64 - 1.0) * q).round() as usize;
    let (_, x, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    *x
}

impl Solver for Multirate {
    fn name(&self) -> &'static str {
        "multirate"
    }

    fn order(&self) -> u32 {
        3
    }

    fn step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: &mut f64,
        y: &mut [f64],
        t_stop: f64,
    ) -> Result<StepInfo> {
        let remaining = t_stop - *t;
        if remaining <= 0.0 || remaining.is_nan() {
            return Err(Error::Solver(format!(
                "multirate: asked to step to t = {t_stop:e} s from t = {:e} s",
                *t
            )));
        }
        if sys.second_order().is_some() {
            return Err(Error::Solver(
                "multirate: first-order problems only (dynamics.model = \"overdamped\")".into(),
            ));
        }
        let n = y.len();
        if self.full.len() != n {
            self.full = vec![0.0; n];
            self.dfull = vec![0.0; n];
            self.ratio = vec![0.0; n];
            self.sorted = vec![0.0; n];
            self.seed = vec![false; n];
            self.mark = vec![false; n];
            self.y0 = vec![0.0; n];
            self.f0 = vec![0.0; n];
            self.y1 = vec![0.0; n];
            self.f1 = vec![0.0; n];
        }
        if self.mem.h <= 0.0 {
            let h = match self.h_init {
                Some(h) => h,
                None => {
                    // Hairer's starting step from the macro engine's buffers
                    self.ros.begin(sys, *t, y);
                    start_step(&mut self.ros, sys, *t, y)
                }
            };
            self.mem.h = h.min(self.ctrl.h_max);
        }
        loop {
            let (h, clipped) = clip_to_stop(self.mem.h, remaining, true);
            if !clipped && *t + h == *t {
                return Err(Error::Solver(format!(
                    "multirate: the step size {h:e} s no longer changes t = {:e} s",
                    *t
                )));
            }
            // drift-coupled noise: the forcing of this attempt's interval
            // (the inner steps keep it: constant over the macro step)
            let (t0, t1) = (*t, if clipped { t_stop } else { *t + h });
            if sys.begin_interval(t0, t1) {
                self.ros.forget_f();
            }
            if !self.ros.single_attempt(sys, *t, y, h)? {
                self.record(*t, h, f64::INFINITY, false, None);
                self.rejections[0] += 1;
                self.reject(h, f64::INFINITY)?;
                continue;
            }
            let (rtol, scale, relative) = self.ros.weights();
            let (errv, ynew, _) = self.ros.attempt_vectors();
            let mut worst = (0.0f64, 0usize);
            let mut finite = true;
            for q in 0..n {
                let r = weighted_error(errv, y, ynew, rtol, scale, relative, q);
                finite &= r.is_finite() && ynew[q].is_finite();
                self.ratio[q] = r;
                if r > worst.0 {
                    worst = (r, q);
                }
            }
            if !finite {
                self.rejections[0] += 1;
                self.record(*t, h, f64::INFINITY, false, None);
                self.reject(h, f64::INFINITY)?;
                continue;
            }
            // the refined set: r > 1 and its neighbours in the pattern
            let mut refined0 = 0;
            for (s, &r) in self.seed.iter_mut().zip(&self.ratio) {
                *s = r > 1.0;
                refined0 += usize::from(*s);
            }
            self.mark.copy_from_slice(&self.seed);
            self.sorted.copy_from_slice(&self.ratio);
            let err_ctrl = quantile(&mut self.sorted, 1.0 - self.refine_target);
            if refined0 > 0 {
                for &(r, c) in &self.ros.current_jacobian().idx {
                    if self.seed[r as usize] {
                        self.mark[c as usize] = true;
                    }
                }
            }
            let mark = &self.mark;
            self.comps.clear();
            self.comps.extend((0..n).filter(|&q| mark[q]));
            let too_many = self.comps.len() as f64 > REFINE_MAX * n as f64;
            // the slow unknowns' change (the fast ones are checked after their integration)
            let slow_change = (0..n)
                .filter(|&q| !mark[q])
                .map(|q| (ynew[q] - y[q]).abs())
                .fold(0.0, f64::max);
            if too_many {
                self.rejections[1] += 1;
                let err = err_ctrl.max(1.0 + 1e-9);
                self.record(*t, h, err, false, Some(worst.1));
                self.reject(h, err)?;
                continue;
            }
            if slow_change > self.max_change {
                self.rejections[2] += 1;
                self.record(*t, h, f64::INFINITY, false, Some(worst.1));
                self.reject_displacement(h, slow_change)?;
                continue;
            }
            self.y1.copy_from_slice(ynew);
            if !self.comps.is_empty() {
                // the macro step's end derivative for the interpolant
                sys.rhs(t1, &self.y1, &mut self.f1);
                self.ros.stats_mut().f_evals += 1;
                let (_, _, fy) = self.ros.attempt_vectors();
                self.f0.copy_from_slice(fy);
                self.y0.copy_from_slice(y);
                // two pattern ids per macro step: the restricted macro
                // Jacobian's and the inner steps' own (`inner_current`)
                self.pattern += 2;
                let h_in = if self.h_inner > 0.0 {
                    self.h_inner.min(h)
                } else {
                    h / 4.0
                };
                let mut inner =
                    Rosenbrock::new(Scheme::Ros34pw2, self.rtol, h, self.h_min, Some(h_in))
                        .with_control(&self.control)
                        .with_error_filter(self.filter);
                let partial = sys.prepare_subset(&self.comps);
                self.yf.clear();
                self.yf.extend(self.comps.iter().map(|&q| y[q]));
                let (_, scale, relative) = self.ros.weights();
                let mut tau = t0;
                let mut crossed: Option<(f64, f64)> = None;
                {
                    let mut sub = SubSystem {
                        sys: &mut *sys,
                        comps: &self.comps,
                        mac: Macro {
                            t0,
                            h: t1 - t0,
                            y0: &self.y0,
                            f0: &self.f0,
                            y1: &self.y1,
                            f1: &self.f1,
                        },
                        full: &mut self.full,
                        dfull: &mut self.dfull,
                        macro_jac: self.ros.current_jacobian(),
                        restricted: &mut self.sub_jac,
                        restricted_pattern: self.pattern,
                        restricted_ready: false,
                        current: self.inner_current.then_some(self.pattern + 1),
                        scale,
                        relative,
                    };
                    let mut taken = 0;
                    while tau < t1 && taken < INNER_MAX_STEPS {
                        inner.step(&mut sub, &mut tau, &mut self.yf, t1)?;
                        taken += 1;
                        // a fast unknown past the displacement bound: the
                        // macro step is rejected now, and retried with the
                        // step that the crossing time predicts
                        let change = (self.comps.iter().zip(&self.yf))
                            .map(|(&q, v)| (v - y[q]).abs())
                            .fold(0.0, f64::max);
                        if change > self.max_change {
                            crossed = Some((tau, change));
                            break;
                        }
                    }
                }
                let mut st = inner.stats();
                if partial {
                    self.partial_f_evals += st.f_evals;
                    st.f_evals = 0;
                }
                self.inner_steps += st.accepted;
                self.refined_total += self.comps.len() as u64;
                self.ros.add_stats(st);
                self.h_inner = inner.save().h;
                if let Some((tau, change)) = crossed {
                    self.rejections[3] += 1;
                    self.record(*t, h, f64::INFINITY, false, Some(worst.1));
                    self.reject_displacement(tau - t0, change)?;
                    continue;
                }
                if tau < t1 {
                    // the inner steps did not get through the macro step
                    self.rejections[4] += 1;
                    self.record(*t, h, f64::INFINITY, false, Some(worst.1));
                    self.reject_inner(h)?;
                    continue;
                }
                for (&q, v) in self.comps.iter().zip(&self.yf) {
                    self.y1[q] = *v;
                }
            } else {
                let (_, _, fy) = self.ros.attempt_vectors();
                self.f0.copy_from_slice(fy);
                self.y0.copy_from_slice(y);
            }
            if !sys.lists_hold(&self.y1) {
                // two particles may have approached by more than the list's
                // skin since its build: a pair in range could be missing
                self.rejected_lists += 1;
                self.record(*t, h, f64::INFINITY, false, Some(worst.1));
                self.reject_halve(h)?;
                continue;
            }
            self.record(*t, h, err_ctrl, true, Some(worst.1));
            y.copy_from_slice(&self.y1);
            *t = t1;
            self.last = (t0, h);
            self.t1 = t1;
            self.f1_valid = false;
            self.ros.stats_mut().accepted += 1;
            self.ros.invalidate();
            self.ctrl
                .accept(&mut self.mem, h, err_ctrl.min(1.0), clipped);
            // the displacement bound, predicted linearly
            let change = y0_change(&self.y0, &self.y1);
            if change > 0.0 {
                let bound = DISPLACEMENT_SAFETY * h * self.max_change / change;
                let capped = bound.max(self.ctrl.h_min);
                if capped < self.mem.h {
                    self.displacement_capped += 1;
                }
                self.mem.h = self.mem.h.min(capped);
            }
            return Ok(StepInfo { h, err: err_ctrl });
        }
    }

    fn invalidate(&mut self) {
        self.ros.invalidate();
        self.f1_valid = false;
    }

    fn invalidate_pattern(&mut self) {
        self.ros.invalidate_pattern();
        self.f1_valid = false;
    }

    fn dense(&mut self, sys: &mut dyn OdeSystem, theta: f64, out: &mut [f64]) {
        let (_, h) = self.last;
        if self.y0.len() != out.len() || self.ros.stats().accepted == 0 {
            out.iter_mut().for_each(|v| *v = f64::NAN);
            return;
        }
        if !self.f1_valid {
            sys.rhs(self.t1, &self.y1, &mut self.f1);
            self.ros.stats_mut().f_evals += 1;
            self.f1_valid = true;
        }
        hermite(theta, h, &self.y0, &self.f0, &self.y1, &self.f1, out);
    }

    fn last_step(&self) -> (f64, f64) {
        self.last
    }

    fn stats(&self) -> StepStats {
        self.ros.stats()
    }

    fn save(&self) -> SolverState {
        SolverState {
            h: self.mem.h,
            err_prev: self.mem.err_prev,
            stats: self.ros.stats(),
            last_rejected: self.mem.last_rejected,
            aux: [
                self.h_inner,
                self.inner_steps as f64,
                self.refined_total as f64,
                self.partial_f_evals as f64,
            ]
            .into_iter()
            .chain(self.rejections.iter().map(|&r| r as f64))
            .chain([
                self.displacement_capped as f64,
                self.rejected_lists as f64,
                self.macro_analyses() as f64,
            ])
            .collect(),
        }
    }

    fn restore(&mut self, s: &SolverState) {
        self.mem.h = s.h;
        self.mem.err_prev = s.err_prev;
        self.mem.last_rejected = s.last_rejected;
        *self.ros.stats_mut() = s.stats;
        let aux = |k: usize| s.aux.get(k).copied().unwrap_or(0.0);
        self.h_inner = aux(0);
        self.inner_steps = aux(1) as u64;
        self.refined_total = aux(2) as u64;
        self.partial_f_evals = aux(3) as u64;
        for (k, r) in self.rejections.iter_mut().enumerate() {
            *r = aux(4 + k) as u64;
        }
        // 0 from a checkpoint written before the counter existed
        self.displacement_capped = aux(4 + self.rejections.len()) as u64;
        self.rejected_lists = aux(5 + self.rejections.len()) as u64;
        self.analyses_before =
            (aux(6 + self.rejections.len()) as u64).saturating_sub(self.ros.pattern_analyses());
        self.invalidate();
    }

    fn record_attempts(&mut self, on: bool) {
        self.log = on.then(Vec::new);
    }

    fn details(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("inner_steps", self.inner_steps as f64),
            ("refined_unknowns", self.refined_total as f64),
            ("partial_f_evals", self.partial_f_evals as f64),
            ("rejected_nonfinite", self.rejections[0] as f64),
            ("rejected_too_many_refined", self.rejections[1] as f64),
            ("rejected_slow_displacement", self.rejections[2] as f64),
            ("rejected_fast_displacement", self.rejections[3] as f64),
            ("rejected_inner_steps", self.rejections[4] as f64),
            ("rejected_lists", self.rejected_lists as f64),
            // the six above: the macro rejections (the solver's `rejected`
            // counter adds the inner ones)
            (
                "rejected_macro",
                (self.rejections.iter().sum::<u64>() + self.rejected_lists) as f64,
            ),
            (
                "steps_capped_by_displacement",
                self.displacement_capped as f64,
            ),
            ("macro_pattern_analyses", self.macro_analyses() as f64),
        ]
    }

    fn take_attempts(&mut self) -> Vec<Attempt> {
        self.log.as_mut().map(std::mem::take).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests;
