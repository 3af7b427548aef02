//! `capfilm study work-precision`: error against cost, one line per method
//! over tolerances (adaptive methods) or steps (fixed-step methods), in the
//! DiffEqDevTools convention (x = error, y = wall time, log–log; a second
//! chart with f-evaluations on y). Problems: `problems`; running and
//! timing a point: `runner` (`ode` for the ode_solvers rows, `point` the
//! types both share); the cheapest point per target and local slopes:
//! `summary`; the typed result (`result`) is assembled and rendered into
//! REPORT.md (template `REPORT.md.j2`) by `report`; the thresholds are in
//! `limits` (docs/DESIGN.md §13).

pub mod limits;
pub mod ode;
pub mod point;
pub mod problems;
pub mod report;
pub mod result;
pub mod runner;
pub mod sampling;
pub mod summary;

pub use result::WorkPrecisionResult;
pub use runner::algorithms;

use crate::work_precision::limits::{FULL_REPS, QUICK_REPS, ROUND_OFF};
use crate::work_precision::problems::Problem;
use crate::work_precision::runner::{measure, Algo, Point, Timing};
use crate::work_precision::summary::ok;
use crate::StudyOptions;
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use capfilm::output::plots::{panels, Axis, Panel, Series};
use std::path::Path;
use std::time::Instant;

/// Every point of one algorithm on one problem: over the tolerances, or over
/// the steps from coarse to fine until the run exceeds the problem's time
/// budget or the error reaches round-off (`ROUND_OFF`).
pub fn sweep_algo(p: &Problem, algo: Algo, timing: Timing) -> Vec<Point> {
    let params = if algo.is_adaptive() { &p.rtols } else { &p.dts };
    let mut out = Vec::new();
    for &x in params {
        let pt = measure(p, algo, x, timing);
        let stop = pt.time_s > p.budget_s || (!algo.is_adaptive() && pt.error < ROUND_OFF);
        out.push(pt);
        if stop {
            break;
        }
    }
    out
}

/// The problems of the full (or quick) study.
pub fn build_problems(opts: &StudyOptions) -> Result<Vec<Problem>> {
    let (n, t_end) = if opts.quick { (40, 1e-7) } else { (200, 3e-7) };
    Ok(vec![
        problems::case_a(opts)?,
        problems::case_c(opts)?,
        problems::case_e(opts)?,
        problems::case_e_stiff(opts)?,
        problems::many(n, t_end, opts)?,
        problems::many_overdamped(n, t_end, opts)?,
    ])
}

fn write_csv(path: &Path, pts: &[Point]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for p in pts {
        w.serialize(p)
            .map_err(|e| Error::Input(format!("cannot format the work-precision CSV: {e}")))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Input(format!("cannot format the work-precision CSV: {e}")))?;
    write_atomic(path, &bytes)
}

fn chart(out: &Path, probs: &[Problem], pts: &[Point], fevals: bool) -> Result<()> {
    let mut figs: Vec<Panel> = Vec::new();
    for p in probs {
        let mut series = Vec::new();
        for a in algorithms(p) {
            let name = a.name();
            let xy: Vec<(f64, f64)> = pts
                .iter()
                .filter(|q| q.problem == p.key && q.method == name && ok(q))
                .map(|q| (q.error, if fevals { q.f_evals as f64 } else { q.time_s }))
                .collect();
            if xy.is_empty() {
                continue;
            }
            let mut s = Series::new(name, xy).with_markers();
            if !a.is_adaptive() || matches!(a, Algo::OdeDopri5 | Algo::OdeDop853) {
                s = s.dashed();
            }
            series.push(s);
        }
        let ys: Vec<f64> = series
            .iter()
            .flat_map(|s| s.points.iter().map(|q| q.1))
            .filter(|v| *v > 0.0)
            .collect();
        let ymin = ys.iter().cloned().fold(f64::INFINITY, f64::min);
        let ymax = ys.iter().cloned().fold(0.0, f64::max);
        let mut yaxis = Axis::log(if fevals {
            "f-evaluations"
        } else {
            "wall time (s)"
        });
        if ymin.is_finite() && ymax > 0.0 {
            // headroom above the lines for the legend
            yaxis = yaxis.with_range(0.5 * ymin, 300.0 * ymax);
        }
        figs.push((p.key.to_string(), Axis::log("error"), yaxis, series));
    }
    let (file, title) = if fevals {
        (
            "work_precision_fevals.svg",
            "Work–precision: f-evaluations against error",
        )
    } else {
        (
            "work_precision_time.svg",
            "Work–precision: wall time against error",
        )
    };
    panels(&out.join(file), title, &figs, 2)
}

/// Run the study into `out`.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<WorkPrecisionResult> {
    let start = Instant::now();
    let probs = build_problems(opts)?;
    let setup_s = start.elapsed().as_secs_f64();
    let max_reps = if opts.quick { QUICK_REPS } else { FULL_REPS };
    let timing = Timing { max_reps };
    let mut pts = Vec::new();
    for p in &probs {
        for a in algorithms(p) {
            pts.extend(sweep_algo(p, a, timing));
        }
    }
    write_csv(&out.join("work_precision.csv"), &pts)?;
    chart(out, &probs, &pts, false)?;
    chart(out, &probs, &pts, true)?;
    let total_s = start.elapsed().as_secs_f64();
    let res = report::result(opts, &probs, &pts, max_reps, setup_s, total_s)?;
    report::write(out, &res)?;
    Ok(res)
}
