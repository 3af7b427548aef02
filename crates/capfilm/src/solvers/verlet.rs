//! Velocity Verlet for y = (x, v), x' = v, v' = a(x, v) — the DEM scheme of
//! the paper's kind — in two variants:
//!
//! - `verlet` (default): the velocity-dependent forces (Stokes drag, contact
//!   dashpot, lubrication) are split off and integrated exactly pair by pair
//!   (Shardlow 2003's splitting for DPD): half a damping sweep, a velocity
//!   Verlet step of the conservative forces, half a damping sweep in reverse
//!   order. Each sub-flow is exact and the composition symmetric, so the
//!   scheme is second order and stable whatever the damping rate: the
//!   lubrication rate c/m_ij ≈ 4e10 s⁻¹ near contact (d_min = 0.4 nm) lies
//!   above the explicit bound 2/Δt = 2e10 s⁻¹ at the paper's Δt = 1e-10 s,
//!   and the split removes that limit without changing any parameter.
//! - `verlet-explicit`: textbook velocity Verlet with every force explicit,
//!   the velocity-dependent ones evaluated at the half-step velocity; its
//!   stability is bounded by the damping rate (see `capfilm study stability`).

use super::{hermite, OdeSystem, Solver, SolverState, StepInfo, StepStats};
use crate::error::{Error, Result};

/// Velocity Verlet, fixed step.
pub struct Verlet {
    dt: f64,
    split_damping: bool,
    a: Vec<f64>,
    have_a: bool,
    y0: Vec<f64>,
    y1: Vec<f64>,
    f0: Vec<f64>,
    f1: Vec<f64>,
    tmp: Vec<f64>,
    last: (f64, f64),
    stats: StepStats,
}

impl Verlet {
    /// `split_damping`: the Shardlow variant (`verlet`), else `verlet-explicit`.
    pub fn new(dt: f64, split_damping: bool) -> Self {
        Verlet {
            dt,
            split_damping,
            a: Vec::new(),
            have_a: false,
            y0: Vec::new(),
            y1: Vec::new(),
            f0: Vec::new(),
            f1: Vec::new(),
            tmp: Vec::new(),
            last: (0.0, 0.0),
            stats: StepStats::default(),
        }
    }

    fn accel(&mut self, sys: &mut dyn OdeSystem, t: f64, x: &[f64], v: &[f64]) -> Result<()> {
        let p = x.len();
        self.stats.f_evals += 1;
        if self.split_damping {
            if !sys.conservative_accel(x, &mut self.a) {
                return Err(Error::Solver("verlet: the problem gives no conservative acceleration for the damping split; use verlet-explicit".into()));
            }
        } else {
            self.tmp[..p].copy_from_slice(x);
            self.tmp[p..].copy_from_slice(v);
            let mut dy = std::mem::take(&mut self.f1);
            sys.rhs(t, &self.tmp, &mut dy);
            self.a.copy_from_slice(&dy[p..]);
            self.f1 = dy;
        }
        Ok(())
    }
}

impl Solver for Verlet {
    fn name(&self) -> &'static str {
        if self.split_damping {
            "verlet"
        } else {
            "verlet-explicit"
        }
    }

    fn order(&self) -> u32 {
        2
    }

    fn step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: &mut f64,
        y: &mut [f64],
        t_stop: f64,
    ) -> Result<StepInfo> {
        let p = sys.second_order().ok_or_else(|| {
            Error::Solver("verlet needs a second-order problem y = (x, v)".into())
        })?;
        let n = y.len();
        if self.y0.len() != n {
            if self.a.len() != n - p {
                self.a = vec![0.0; n - p];
                self.have_a = false;
            }
            for v in [
                &mut self.y0,
                &mut self.y1,
                &mut self.f0,
                &mut self.f1,
                &mut self.tmp,
            ] {
                *v = vec![0.0; n];
            }
        }
        let remaining = t_stop - *t;
        if remaining <= 0.0 {
            return Err(Error::Solver(format!(
                "verlet: asked to step to t = {t_stop:e} s from t = {:e} s",
                *t
            )));
        }
        // within 1e-6 dt of the stop: take the exact remainder (absorbs the
        // round-off of t accumulated over many fixed steps)
        let clipped = remaining <= self.dt * (1.0 + 1e-6);
        let h = if clipped { remaining } else { self.dt };
        self.y0.copy_from_slice(y);
        let (x, v) = y.split_at_mut(p);
        if self.split_damping && !sys.damp(x, v, 0.5 * h, false) {
            return Err(Error::Solver(
                "verlet: the problem has no damping split; use verlet-explicit".into(),
            ));
        }
        if !self.have_a {
            self.accel(sys, *t, x, v)?;
        }
        for q in 0..p {
            v[q] += 0.5 * h * self.a[q];
            x[q] += h * v[q];
        }
        if self.split_damping {
            // the closing half sweep's pairs depend on x alone: they may be
            // prepared beside the force pass (dynamics/helper.rs)
            sys.prepare_damp(x, 0.5 * h);
        }
        self.accel(sys, *t + h, x, v)?;
        for q in 0..p {
            v[q] += 0.5 * h * self.a[q];
        }
        if self.split_damping {
            sys.damp(x, v, 0.5 * h, true);
        }
        self.have_a = true;
        if let Some(component) = y.iter().position(|q| !q.is_finite()) {
            y.copy_from_slice(&self.y0);
            self.have_a = false;
            return Err(Error::NonFinite {
                method: self.name(),
                t: *t,
                h,
                component,
            });
        }
        self.y1.copy_from_slice(y);
        self.last = (*t, h);
        *t = if clipped { t_stop } else { *t + h };
        self.stats.accepted += 1;
        Ok(StepInfo { h, err: 0.0 })
    }

    fn invalidate(&mut self) {
        self.have_a = false;
    }

    /// Noise changes velocities only: the split variant's acceleration
    /// depends on positions alone and stays valid; the explicit variant
    /// reuses a(x, v_half) as textbook DEM does.
    fn invalidate_velocities(&mut self) {}

    fn dense(&mut self, sys: &mut dyn OdeSystem, theta: f64, out: &mut [f64]) {
        let (t0, h) = self.last;
        sys.rhs(t0, &self.y0, &mut self.f0);
        sys.rhs(t0 + h, &self.y1, &mut self.f1);
        self.stats.f_evals += 2;
        hermite(theta, h, &self.y0, &self.f0, &self.y1, &self.f1, out);
    }

    fn last_step(&self) -> (f64, f64) {
        self.last
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    fn save(&self) -> SolverState {
        SolverState {
            h: self.dt,
            err_prev: 0.0,
            stats: self.stats,
            last_rejected: false,
            // the explicit variant's a(x, v_half) cannot be recomputed from y
            aux: if self.split_damping || !self.have_a {
                Vec::new()
            } else {
                self.a.clone()
            },
        }
    }

    fn restore(&mut self, s: &SolverState) {
        self.stats = s.stats;
        self.have_a = !s.aux.is_empty();
        if self.have_a {
            self.a = s.aux.clone();
        }
    }
}
