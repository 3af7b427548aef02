//! One explicit Runge–Kutta engine for every tableau (`tableau.rs`): fixed
//! step (Euler, Heun, RK4) or adaptive with a PI controller (DOPRI5 with
//! FSAL and native dense output; DOP853 with its 5/3 error estimate).

use super::adaptive::{self, Engine, StartBuffers, StepControl, Trial};
use super::controller::{error_norm, ControlOptions, Controller};
use super::tableau::{ErrorEstimate, Tableau, DOP853_BHH, DOP853_E, DOPRI5_D};
use super::{hermite, Attempt, OdeSystem, Solver, SolverState, StepInfo, StepStats};
use crate::error::Result;

/// Explicit Runge–Kutta solver.
pub struct Erk {
    tab: Tableau,
    rtol: f64,
    /// Controller, its memory, fixed-step mode (`adaptive.rs`).
    sc: StepControl,
    k: Vec<Vec<f64>>,
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    err5: Vec<f64>,
    err3: Vec<f64>,
    y0: Vec<f64>,
    f0: Vec<f64>,
    f1: Vec<f64>,
    f1_valid: bool,
    scale: Vec<f64>,
    relative: Vec<f64>,
    /// `k[0]` holds f(t, y) for the current state.
    have_f: bool,
    last: (f64, f64),
    stats: StepStats,
}

impl Erk {
    /// A fixed-step solver with step `dt`.
    pub fn fixed(tab: Tableau, dt: f64) -> Self {
        let mut s = Self::new(tab, 1.0, f64::INFINITY, 0.0, None);
        s.sc.set_fixed(dt);
        s
    }

    /// An adaptive solver (the tableau must carry an error estimate).
    pub fn adaptive(tab: Tableau, rtol: f64, h_max: f64, h_min: f64, h_init: Option<f64>) -> Self {
        Self::new(tab, rtol, h_max, h_min, h_init)
    }

    /// The scene's step-size controller settings (`solver.controller`,
    /// `fac_max`, `safety`).
    pub fn with_control(mut self, o: &ControlOptions) -> Self {
        self.sc.ctrl = self.sc.ctrl.clone().configured(o);
        self
    }

    fn new(tab: Tableau, rtol: f64, h_max: f64, h_min: f64, h_init: Option<f64>) -> Self {
        Erk {
            tab,
            rtol,
            sc: StepControl::new(Controller::new(tab.controller_order, h_max, h_min), h_init),
            k: Vec::new(),
            ytmp: Vec::new(),
            ynew: Vec::new(),
            err5: Vec::new(),
            err3: Vec::new(),
            y0: Vec::new(),
            f0: Vec::new(),
            f1: Vec::new(),
            f1_valid: false,
            scale: Vec::new(),
            relative: Vec::new(),
            have_f: false,
            last: (0.0, 0.0),
            stats: StepStats::default(),
        }
    }

    fn ensure(&mut self, sys: &dyn OdeSystem) {
        let n = sys.dim();
        if self.ytmp.len() != n {
            self.k = vec![vec![0.0; n]; self.tab.stages()];
            for v in [
                &mut self.ytmp,
                &mut self.ynew,
                &mut self.err5,
                &mut self.err3,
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
        }
    }

    /// Stages 1.. and the new solution for step h from (t, y); k[0] = f(t, y).
    fn attempt(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64], h: f64) {
        let tab = self.tab;
        let s = tab.stages();
        let n = y.len();
        for i in 1..s {
            let row = tab.a[i];
            self.ytmp.copy_from_slice(y);
            for (j, &a) in row.iter().enumerate() {
                if a != 0.0 {
                    let ha = h * a;
                    let kj = &self.k[j];
                    for q in 0..n {
                        self.ytmp[q] += ha * kj[q];
                    }
                }
            }
            let (head, tail) = self.k.split_at_mut(i);
            let _ = head;
            sys.rhs(t + tab.c[i] * h, &self.ytmp, &mut tail[0]);
            self.stats.f_evals += 1;
        }
        if tab.fsal {
            // the last stage was evaluated at the new solution
            self.ynew.copy_from_slice(&self.ytmp);
        } else {
            self.ynew.copy_from_slice(y);
            for (j, &b) in tab.b.iter().enumerate() {
                if b != 0.0 {
                    let hb = h * b;
                    let kj = &self.k[j];
                    for q in 0..n {
                        self.ynew[q] += hb * kj[q];
                    }
                }
            }
        }
    }

    fn error(&mut self, y: &[f64], h: f64) -> f64 {
        let n = y.len();
        match self.tab.error {
            ErrorEstimate::None => 0.0,
            ErrorEstimate::Embedded(e) => {
                self.err5.iter_mut().for_each(|v| *v = 0.0);
                for (j, &ej) in e.iter().enumerate() {
                    if ej != 0.0 {
                        let kj = &self.k[j];
                        for q in 0..n {
                            self.err5[q] += h * ej * kj[q];
                        }
                    }
                }
                error_norm(
                    &self.err5,
                    y,
                    &self.ynew,
                    self.rtol,
                    &self.scale,
                    &self.relative,
                )
            }
            ErrorEstimate::Dop853 => {
                // Hairer's combination err = h e5² / sqrt(e5² + 0.01 e3²),
                // taken per component with the maximum norm
                let b = self.tab.b;
                let mut worst: f64 = 0.0;
                for q in 0..n {
                    let mut s5 = 0.0;
                    let mut bk = 0.0;
                    for j in 0..12 {
                        s5 += DOP853_E[j] * self.k[j][q];
                        bk += b[j] * self.k[j][q];
                    }
                    let s3 = bk
                        - DOP853_BHH[0] * self.k[0][q]
                        - DOP853_BHH[1] * self.k[8][q]
                        - DOP853_BHH[2] * self.k[11][q];
                    let w = self.rtol
                        * (self.scale[q] + self.relative[q] * y[q].abs().max(self.ynew[q].abs()));
                    let (e5, e3) = (s5 / w, s3 / w);
                    let deno = (e5 * e5 + 0.01 * e3 * e3).sqrt();
                    let e = if deno > 0.0 {
                        h.abs() * e5 * e5 / deno
                    } else {
                        0.0
                    };
                    if e > worst || e.is_nan() {
                        worst = e;
                    }
                }
                worst
            }
        }
    }
}

impl Solver for Erk {
    fn name(&self) -> &'static str {
        self.tab.name
    }

    fn order(&self) -> u32 {
        self.tab.order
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
    }

    fn dense(&mut self, sys: &mut dyn OdeSystem, theta: f64, out: &mut [f64]) {
        let (t0, h) = self.last;
        let n = out.len();
        if self.tab.dense_dopri5 && self.f1_valid {
            // after the FSAL swap: k[6] = f(y0), k[0] = f(y1)
            let th = theta;
            let th1 = 1.0 - th;
            for q in 0..n {
                let dy = self.ynew[q] - self.y0[q];
                let r3 = h * self.k[6][q] - dy;
                let r4 = dy - h * self.k[0][q] - r3;
                let mut r5 = 0.0;
                for (j, &d) in DOPRI5_D.iter().enumerate() {
                    let kj = match j {
                        0 => self.k[6][q],
                        6 => self.k[0][q],
                        _ => self.k[j][q],
                    };
                    r5 += d * kj;
                }
                r5 *= h;
                out[q] = self.y0[q] + th * (dy + th1 * (r3 + th * (r4 + th1 * r5)));
            }
            return;
        }
        if !self.f1_valid {
            sys.rhs(t0 + h, &self.ynew, &mut self.f1);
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

impl Engine for Erk {
    fn method(&self) -> &'static str {
        self.tab.name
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
            sys.rhs(t, y, &mut self.k[0]);
            self.stats.f_evals += 1;
            self.have_f = true;
        }
    }

    fn start_buffers(&mut self) -> StartBuffers<'_> {
        StartBuffers {
            f0: &self.k[0],
            ytmp: &mut self.ytmp,
            f1: &mut self.f1,
            rtol: self.rtol,
            scale: &self.scale,
            relative: &self.relative,
        }
    }

    fn attempt_step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<Trial> {
        self.attempt(sys, t, y, h);
        let err = self.error(y, h);
        Ok(Trial::Done {
            err,
            nonfinite: self.ynew.iter().position(|v| !v.is_finite()),
        })
    }

    fn accept_step(&mut self, sys: &mut dyn OdeSystem, t0: f64, t1: f64, h: f64, y: &mut [f64]) {
        self.y0.copy_from_slice(y);
        self.f0.copy_from_slice(&self.k[0]);
        y.copy_from_slice(&self.ynew);
        self.last = (t0, h);
        let s = self.tab.stages();
        if self.tab.fsal {
            self.k.swap(0, s - 1);
            self.f1.copy_from_slice(&self.k[0]);
            self.f1_valid = true;
            self.have_f = true;
        } else if matches!(self.tab.error, ErrorEstimate::Dop853) {
            // Hairer's dop853 evaluates f at the new point for the next step
            sys.rhs(t1, y, &mut self.k[0]);
            self.stats.f_evals += 1;
            self.f1.copy_from_slice(&self.k[0]);
            self.f1_valid = true;
            self.have_f = true;
        } else {
            self.have_f = false;
            self.f1_valid = false;
        }
    }

    fn collapse_hint(&self) -> &'static str {
        "; the problem is too stiff for an explicit method at this tolerance"
    }
}
