//! Running one (problem, method, tolerance or step) point of the
//! work–precision study: the error from one run sampled on the reference
//! grid (as stops and from the dense output, `sampling`), the
//! wall time as the minimum over several timed runs (after that first run,
//! which also serves as the warm-up) that only integrate to t_end (same step
//! sequence, no sampling), and the work counters. The `ode_solvers` rows
//! are in `ode`; the point and algorithm types in `point`.

pub use crate::work_precision::point::{Algo, Point, Timing};

use crate::work_precision::point::max_rel;
use crate::work_precision::problems::{rms_diff, sample_separation, Measure, Problem};
use capfilm::error::{Error, Result};
use capfilm::scene::{Method, Resolved};
use capfilm::simulation::Simulation;
use capfilm::solvers::StepStats;
use std::time::Instant;

/// The algorithms run on a problem, in table order.
pub fn algorithms(p: &Problem) -> Vec<Algo> {
    let mut v: Vec<Algo> = p.fixed.iter().map(|&m| Algo::Native(m)).collect();
    v.extend(p.adaptive.iter().map(|&m| Algo::Native(m)));
    if p.ode_solvers {
        v.extend([Algo::OdeDopri5, Algo::OdeDop853]);
    }
    v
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
    sim.disable_noise();
    sim.rebuilder_mut().threshold = p.rebuild_threshold;
    if let Some(s) = p.skin {
        sim.rebuilder_mut().skin = s;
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
        _ => crate::work_precision::ode::measure_ode_solvers(p, algo, param, timing),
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
            let bbox = capfilm::system::SimBox::new(r.side, r.scene.bbox.boundary);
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
