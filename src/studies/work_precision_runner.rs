//! Running one (problem, method, tolerance or step) point of the
//! work–precision study: the error from one run with dense output sampled
//! on the reference grid, the wall time as the minimum over several timed
//! runs (after that first run, which also serves as the warm-up) that only
//! integrate to t_end (same step sequence, no sampling), and the work
//! counters. `ode_solvers`' Dopri5 / Dop853 are wrapped around the same
//! right-hand side (non-dimensionalised as in `two_particle`).

use super::work_precision_problems::{distance, rms_diff, sample_separation, Measure, Problem};
use crate::error::{Error, Result};
use crate::scene::{Method, Resolved};
use crate::simulation::Simulation;
use crate::solvers::{OdeSystem, StepStats};
use serde::Serialize;
use std::cell::RefCell;
use std::time::Instant;

/// An algorithm row: a capfilm method or an ode_solvers reference code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Algo {
    Native(Method),
    OdeDopri5,
    OdeDop853,
}

impl Algo {
    pub fn name(self) -> String {
        match self {
            Algo::Native(m) => m.name().to_string(),
            Algo::OdeDopri5 => "ode_solvers-dopri5".into(),
            Algo::OdeDop853 => "ode_solvers-dop853".into(),
        }
    }

    /// Adaptive (varied over tolerances) or fixed step (varied over Δt).
    pub fn is_adaptive(self) -> bool {
        match self {
            Algo::Native(m) => m.is_adaptive(),
            _ => true,
        }
    }
}

/// One measured point.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    pub problem: String,
    pub method: String,
    /// "rtol" or "dt_s".
    pub param_kind: &'static str,
    pub param: f64,
    /// Error of the solution at the grid times as stops (NaN when the run
    /// failed); see `Sampled`.
    pub error: f64,
    /// Error of the dense output on the grid.
    pub error_dense: f64,
    /// Minimum wall time of the timed runs, s (NaN when failed).
    pub time_s: f64,
    pub timed_runs: usize,
    pub f_evals: u64,
    pub jac_evals: u64,
    pub factorizations: u64,
    pub accepted: u64,
    pub rejected: u64,
    /// "ok" or the failure in one sentence.
    pub status: String,
}

/// How many timed repetitions follow the first run.
#[derive(Clone, Copy, Debug)]
pub struct Timing {
    pub max_reps: usize,
}

impl Timing {
    fn reps(&self, first_s: f64) -> usize {
        let by_cost = if first_s < 0.05 {
            5
        } else if first_s < 0.5 {
            3
        } else if first_s < 3.0 {
            2
        } else {
            1
        };
        by_cost.min(self.max_reps).max(1)
    }
}

fn configured(p: &Problem, m: Method, param: f64) -> Resolved {
    let mut r = p.resolved.clone();
    r.scene.solver.method = m;
    r.scene.solver.h_init_s = None;
    if m.is_adaptive() {
        r.scene.solver.rtol = param;
    } else {
        r.scene.solver.dt_s = param;
    }
    r
}

/// Integrate to t_end without observation; returns wall time and stats.
fn timed_native(p: &Problem, r: &Resolved) -> Result<(f64, StepStats, Vec<[f64; 2]>)> {
    let mut sim = Simulation::with_state(r, 0.0, p.y0.clone())?;
    sim.noise = None;
    sim.rebuilder.threshold = p.rebuild_threshold;
    if let Some(s) = p.skin {
        sim.rebuilder.skin = s;
    }
    sim.rebuild()?;
    let start = Instant::now();
    sim.advance_to(p.t_end)?;
    let dt = start.elapsed().as_secs_f64();
    Ok((dt, sim.stats(), sim.positions().to_vec()))
}

/// (error at stops, error of the dense output) of a two-particle problem.
fn error_of(p: &Problem, r: &Resolved) -> Result<(f64, f64)> {
    let Measure::Separation {
        grid, l_ref, l0, ..
    } = &p.measure
    else {
        return Err(Error::Input("error_of: not a two-particle problem".into()));
    };
    let l = sample_separation(r, &p.y0, p.rebuild_threshold, p.t_end, grid)?;
    Ok((max_rel(&l.tstop, l_ref, *l0), max_rel(&l.dense, l_ref, *l0)))
}

fn max_rel(l: &[f64], l_ref: &[f64], l0: f64) -> f64 {
    if l.len() != l_ref.len() {
        return f64::NAN;
    }
    l.iter()
        .zip(l_ref)
        .map(|(a, b)| (a - b).abs() / l0)
        .fold(0.0, |m, e| {
            if e.is_nan() || m.is_nan() {
                f64::NAN
            } else {
                m.max(e)
            }
        })
}

fn failed(p: &Problem, algo: Algo, param: f64, e: &Error) -> Point {
    Point {
        problem: p.key.into(),
        method: algo.name(),
        param_kind: if algo.is_adaptive() { "rtol" } else { "dt_s" },
        param,
        error: f64::NAN,
        error_dense: f64::NAN,
        time_s: f64::NAN,
        timed_runs: 0,
        f_evals: 0,
        jac_evals: 0,
        factorizations: 0,
        accepted: 0,
        rejected: 0,
        status: one_line(&e.to_string()),
    }
}

fn one_line(s: &str) -> String {
    let s: String = s.split_whitespace().collect::<Vec<_>>().join(" ");
    s.chars().take(160).collect()
}

/// Measure one point.
pub fn measure(p: &Problem, algo: Algo, param: f64, timing: Timing) -> Point {
    let res = match algo {
        Algo::Native(m) => measure_native(p, m, param, timing),
        _ => measure_ode_solvers(p, algo, param, timing),
    };
    res.unwrap_or_else(|e| failed(p, algo, param, &e))
}

fn measure_native(p: &Problem, m: Method, param: f64, timing: Timing) -> Result<Point> {
    let r = configured(p, m, param);
    let (error, error_dense, stats, reps, best);
    match &p.measure {
        Measure::Separation { .. } => {
            // the sampled error run is the warm-up; then timed runs
            (error, error_dense) = error_of(p, &r)?;
            let (first, st, _) = timed_native(p, &r)?;
            stats = st;
            reps = timing.reps(first);
            let mut b = first;
            for _ in 1..reps {
                b = b.min(timed_native(p, &r)?.0);
            }
            best = b;
        }
        Measure::FinalPositions { x_ref, mean_radius } => {
            // the error comes from the first (warm-up) run; when it took over
            // a second it is also the time, else the minimum of the reps
            let (first, st, x) = timed_native(p, &r)?;
            let bbox = crate::system::SimBox::new(r.side, r.scene.bbox.boundary);
            error = rms_diff(&x, x_ref, &bbox) / mean_radius;
            error_dense = error;
            stats = st;
            if first > 1.0 {
                reps = 1;
                best = first;
            } else {
                reps = timing.reps(first);
                let mut b = f64::INFINITY;
                for _ in 0..reps {
                    b = b.min(timed_native(p, &r)?.0);
                }
                best = b;
            }
        }
    }
    Ok(Point {
        problem: p.key.into(),
        method: m.name().into(),
        param_kind: if m.is_adaptive() { "rtol" } else { "dt_s" },
        param,
        error,
        error_dense,
        time_s: best,
        timed_runs: reps,
        f_evals: stats.f_evals,
        jac_evals: stats.jac_evals,
        factorizations: stats.factorizations,
        accepted: stats.accepted,
        rejected: stats.rejected,
        status: if error.is_finite() {
            "ok".into()
        } else {
            "non-finite error".into()
        },
    })
}

/// The particle ODE for ode_solvers: y holds positions / len and
/// velocities · time / len; time is in units of `time`.
struct OdeWrap {
    sys: RefCell<crate::dynamics::ParticleSystem>,
    len: f64,
    time: f64,
    half: usize,
    second_order: bool,
    buf: RefCell<(Vec<f64>, Vec<f64>)>,
}

impl OdeWrap {
    fn to_si(&self, y: &[f64], out: &mut [f64]) {
        for q in 0..y.len() {
            out[q] = if q < self.half || !self.second_order {
                y[q] * self.len
            } else {
                y[q] * self.len / self.time
            };
        }
    }
}

impl ode_solvers::System<f64, ode_solvers::DVector<f64>> for OdeWrap {
    fn system(&self, _x: f64, y: &ode_solvers::DVector<f64>, dy: &mut ode_solvers::DVector<f64>) {
        let mut b = self.buf.borrow_mut();
        let (ys, dys) = &mut *b;
        self.to_si(y.as_slice(), ys);
        self.sys.borrow_mut().rhs(0.0, ys, dys);
        for q in 0..y.len() {
            dy[q] = if q < self.half || !self.second_order {
                dys[q] * self.time / self.len
            } else {
                dys[q] * self.time * self.time / self.len
            };
        }
    }
}

fn ode_wrap(p: &Problem, time: f64) -> Result<(OdeWrap, Vec<f64>)> {
    let r = &p.resolved;
    let (mut sys, _) = crate::setup::build_system(r)?;
    let n = r.n;
    let x = crate::system::as_points(&p.y0[..2 * n]).to_vec();
    let mut rb = crate::neighbors::rebuild::Rebuilder::new(
        crate::scene::RebuildPolicy::Displacement,
        p.rebuild_threshold,
        p.skin.unwrap_or(2.0 * p.rebuild_threshold),
        crate::setup::screening(r),
    );
    let pl = rb.build(&x, &sys.particles, &sys.bbox, &sys.forces)?;
    sys.set_pairs(pl);
    let len = match &p.measure {
        Measure::Separation { l0, .. } => *l0,
        Measure::FinalPositions { .. } => r.side,
    };
    let second_order = sys.second_order().is_some();
    let dim = p.y0.len();
    let half = 2 * n;
    let ys =
        p.y0.iter()
            .enumerate()
            .map(|(q, v)| {
                if q < half || !second_order {
                    v / len
                } else {
                    v * time / len
                }
            })
            .collect();
    Ok((
        OdeWrap {
            sys: RefCell::new(sys),
            len,
            time,
            half,
            second_order,
            buf: RefCell::new((vec![0.0; dim], vec![0.0; dim])),
        },
        ys,
    ))
}

/// The wrapper borrowed (ode_solvers takes its system by value).
struct Borrowed<'a>(&'a OdeWrap);

impl ode_solvers::System<f64, ode_solvers::DVector<f64>> for Borrowed<'_> {
    fn system(&self, x: f64, y: &ode_solvers::DVector<f64>, dy: &mut ode_solvers::DVector<f64>) {
        self.0.system(x, y, dy)
    }
}

type Trajectory = (Vec<f64>, Vec<ode_solvers::DVector<f64>>);

/// One ode_solvers integration from (x0, y0) to x_end (first trial step `h`,
/// 0 = automatic), output at step ends or every `dx` (dense).
#[allow(clippy::too_many_arguments)]
fn integrate(
    wrap: &OdeWrap,
    algo: Algo,
    x0: f64,
    y0: ode_solvers::DVector<f64>,
    x_end: f64,
    dx: f64,
    tol: f64,
    h: f64,
    dense: bool,
) -> Result<(ode_solvers::dop_shared::Stats, Trajectory)> {
    use ode_solvers::dop_shared::OutputType;
    let out = if dense {
        OutputType::Dense
    } else {
        OutputType::Sparse
    };
    let n_max = 50_000_000;
    let h_max = x_end - x0;
    let f = Borrowed(wrap);
    match algo {
        Algo::OdeDopri5 => {
            let mut s = ode_solvers::Dopri5::from_param(
                f,
                x0,
                x_end,
                dx,
                y0,
                tol,
                tol,
                0.9,
                0.04,
                0.2,
                10.0,
                h_max,
                h,
                n_max,
                u32::MAX,
                out,
            );
            let st = s
                .integrate()
                .map_err(|e| Error::Solver(format!("ode_solvers Dopri5 failed: {e:?}")))?;
            Ok((st, (s.x_out().clone(), s.y_out().clone())))
        }
        _ => {
            let mut s = ode_solvers::Dop853::from_param(
                f,
                x0,
                x_end,
                dx,
                y0,
                tol,
                tol,
                0.9,
                0.0,
                0.333,
                6.0,
                h_max,
                h,
                n_max,
                u32::MAX,
                out,
            );
            let st = s
                .integrate()
                .map_err(|e| Error::Solver(format!("ode_solvers Dop853 failed: {e:?}")))?;
            Ok((st, (s.x_out().clone(), s.y_out().clone())))
        }
    }
}

/// The time unit (spacing · 2^m ≈ t_end, so that grid times k · 2^-m are
/// exact) and the dense step.
fn ode_units(p: &Problem, spacing: f64) -> (f64, f64) {
    let m = (p.t_end / spacing).log2().round();
    (spacing * 2f64.powf(m), 2f64.powf(-m))
}

/// Timed ode_solvers run to t_end with output at step ends only: wall time
/// and (f-evals, accepted, rejected).
fn timed_ode_solvers(p: &Problem, algo: Algo, tol: f64) -> Result<(f64, [u64; 3])> {
    let Measure::Separation { index, spacing, .. } = &p.measure else {
        return Err(Error::Input(
            "ode_solvers rows are run on the two-particle problems only".into(),
        ));
    };
    let (unit, dx) = ode_units(p, *spacing);
    let x_end = *index.last().unwrap_or(&0) as f64 * dx;
    let (wrap, ys) = ode_wrap(p, unit)?;
    let y0 = ode_solvers::DVector::from_vec(ys);
    let start = Instant::now();
    let (st, _) = integrate(&wrap, algo, 0.0, y0, x_end, dx, tol, 0.0, false)?;
    let elapsed = start.elapsed().as_secs_f64();
    Ok((
        elapsed,
        [
            st.num_eval as u64,
            st.accepted_steps as u64,
            st.rejected_steps as u64,
        ],
    ))
}

/// L on the grid from ode_solvers, as stops (a restart from the step start
/// with first trial step t_k − t_n, as for the native methods) and from the
/// dense output.
fn sampled_ode_solvers(p: &Problem, algo: Algo, tol: f64) -> Result<(Vec<f64>, Vec<f64>)> {
    let Measure::Separation { index, spacing, .. } = &p.measure else {
        return Err(Error::Input(
            "ode_solvers rows are run on the two-particle problems only".into(),
        ));
    };
    let (unit, dx) = ode_units(p, *spacing);
    let x_end = *index.last().unwrap_or(&0) as f64 * dx;
    let (wrap, ys) = ode_wrap(p, unit)?;
    let y0 = ode_solvers::DVector::from_vec(ys);
    let mut si = vec![0.0; p.y0.len()];
    let mut l_of = |y: &ode_solvers::DVector<f64>| {
        wrap.to_si(y.as_slice(), &mut si);
        distance(&si)
    };
    // dense output
    let (_, (xd, yd)) = integrate(&wrap, algo, 0.0, y0.clone(), x_end, dx, tol, 0.0, true)?;
    let mut by_index = std::collections::HashMap::with_capacity(xd.len());
    for (x, y) in xd.iter().zip(&yd) {
        by_index.insert((x / dx).round() as u64, l_of(y));
    }
    let dense: Vec<f64> = index
        .iter()
        .map(|k| by_index.get(k).copied().unwrap_or(f64::NAN))
        .collect();
    // stops
    let (_, (xs, ys)) = integrate(&wrap, algo, 0.0, y0, x_end, dx, tol, 0.0, false)?;
    let mut tstop = Vec::with_capacity(index.len());
    let mut n = 0;
    for &k in index {
        let xk = k as f64 * dx;
        while n + 1 < xs.len() && xs[n + 1] < xk {
            n += 1;
        }
        if xk <= xs[n] {
            tstop.push(l_of(&ys[n]));
        } else if n + 1 < xs.len() && xs[n + 1] == xk {
            tstop.push(l_of(&ys[n + 1]));
        } else {
            let (_, (_, yk)) = integrate(
                &wrap,
                algo,
                xs[n],
                ys[n].clone(),
                xk,
                dx,
                tol,
                xk - xs[n],
                false,
            )?;
            tstop.push(yk.last().map(&mut l_of).unwrap_or(f64::NAN));
        }
    }
    Ok((tstop, dense))
}

fn measure_ode_solvers(p: &Problem, algo: Algo, tol: f64, timing: Timing) -> Result<Point> {
    let Measure::Separation { l_ref, l0, .. } = &p.measure else {
        return Err(Error::Input(
            "ode_solvers rows are run on the two-particle problems only".into(),
        ));
    };
    let (tstop, dense) = sampled_ode_solvers(p, algo, tol)?;
    let error = max_rel(&tstop, l_ref, *l0);
    let error_dense = max_rel(&dense, l_ref, *l0);
    let (first, st) = timed_ode_solvers(p, algo, tol)?;
    let reps = timing.reps(first);
    let mut best = first;
    for _ in 1..reps {
        best = best.min(timed_ode_solvers(p, algo, tol)?.0);
    }
    Ok(Point {
        problem: p.key.into(),
        method: algo.name(),
        param_kind: "rtol",
        param: tol,
        error,
        error_dense,
        time_s: best,
        timed_runs: reps,
        f_evals: st[0],
        jac_evals: 0,
        factorizations: 0,
        accepted: st[1],
        rejected: st[2],
        status: if error.is_finite() {
            "ok".into()
        } else {
            "no solution at some grid time".into()
        },
    })
}
