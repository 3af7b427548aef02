//! `capfilm study work-precision`: error against cost, one line per method
//! over tolerances (adaptive methods) or steps (fixed-step methods), in the
//! DiffEqDevTools convention (x = error, y = wall time, log–log; a second
//! chart with f-evaluations on y). Problems: `problems`;
//! running and timing a point: `runner`.

pub mod ode;
pub mod problems;
pub mod runner;
pub mod sampling;
pub mod summary;

use crate::report::{sci, Report};
use crate::work_precision::problems::Problem;
use crate::work_precision::runner::{measure, Algo, Point, Timing};
use crate::StudyOptions;
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use capfilm::output::plots::{panels, Axis, Panel, Series};
use std::path::Path;
use std::time::Instant;

/// Error targets at which the report names the cheapest method.
pub const TARGETS: [f64; 3] = [1e-4, 1e-7, 1e-10];

/// The algorithms run on a problem, in table order.
pub fn algorithms(p: &Problem) -> Vec<Algo> {
    let mut v: Vec<Algo> = p.fixed.iter().map(|&m| Algo::Native(m)).collect();
    v.extend(p.adaptive.iter().map(|&m| Algo::Native(m)));
    if p.ode_solvers {
        v.extend([Algo::OdeDopri5, Algo::OdeDop853]);
    }
    v
}

/// Every point of one algorithm on one problem: over the tolerances, or over
/// the steps from coarse to fine until the run exceeds the problem's time
/// budget or the error reaches round-off (1e-13).
pub fn sweep_algo(p: &Problem, algo: Algo, timing: Timing) -> Vec<Point> {
    let params = if algo.is_adaptive() { &p.rtols } else { &p.dts };
    let mut out = Vec::new();
    for &x in params {
        let pt = measure(p, algo, x, timing);
        let stop = pt.time_s > p.budget_s || (!algo.is_adaptive() && pt.error < 1e-13);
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
    ])
}

fn ok(p: &Point) -> bool {
    p.status == "ok" && p.error.is_finite() && p.time_s.is_finite()
}

/// The cheapest point (by wall time) of `method` on `problem` with error ≤ target.
pub fn cheapest<'a>(
    pts: &'a [Point],
    problem: &str,
    method: &str,
    target: f64,
) -> Option<&'a Point> {
    pts.iter()
        .filter(|p| p.problem == problem && p.method == method && ok(p) && p.error <= target)
        .min_by(|a, b| a.time_s.total_cmp(&b.time_s))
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

/// A wall time in µs, ms or s.
pub(super) fn fmt_time(t: f64) -> String {
    if t < 1e-3 {
        format!("{:.0} µs", t * 1e6)
    } else if t < 1.0 {
        format!("{:.1} ms", t * 1e3)
    } else {
        format!("{t:.2} s")
    }
}

/// Plain-words ranking at each target for one problem.
fn ranking(p: &Problem, pts: &[Point]) -> (Vec<String>, Vec<serde_json::Value>) {
    let mut lines = Vec::new();
    let mut json = Vec::new();
    for &target in &TARGETS {
        let mut best: Vec<(&Point, String)> = algorithms(p)
            .into_iter()
            .filter_map(|a| cheapest(pts, p.key, &a.name(), target).map(|q| (q, a.name())))
            .collect();
        best.sort_by(|a, b| a.0.time_s.total_cmp(&b.0.time_s));
        if best.is_empty() {
            lines.push(format!(
                "- error ≤ {}: no method reached it.",
                sci(target, 1)
            ));
            continue;
        }
        let (w, wn) = (&best[0].0, &best[0].1);
        let others: Vec<String> = best[1..]
            .iter()
            .take(3)
            .map(|(q, n)| format!("{n} {} (×{:.1})", fmt_time(q.time_s), q.time_s / w.time_s))
            .collect();
        let missing: Vec<String> = algorithms(p)
            .into_iter()
            .map(|a| a.name())
            .filter(|n| !best.iter().any(|(_, m)| m == n))
            .collect();
        let tie = match best.get(1) {
            Some((q, n)) if q.time_s < 1.3 * w.time_s => {
                format!(
                    " — a tie with {n} within timing noise (×{:.2})",
                    q.time_s / w.time_s
                )
            }
            _ => String::new(),
        };
        lines.push(format!(
            "- error ≤ {}: **{wn}** is cheapest, {} ({} = {}, {} f-evals){tie}{}{}.",
            sci(target, 1),
            fmt_time(w.time_s),
            w.param_kind,
            sci(w.param, 2),
            w.f_evals,
            if others.is_empty() {
                String::new()
            } else {
                format!("; next {}", others.join(", "))
            },
            if missing.is_empty() {
                String::new()
            } else {
                format!("; not reached by {}", missing.join(", "))
            }
        ));
        json.push(serde_json::json!({
            "target": target, "winner": wn, "time_s": w.time_s, "f_evals": w.f_evals,
        }));
    }
    (lines, json)
}

fn method_table(p: &Problem, pts: &[Point]) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for a in algorithms(p) {
        let name = a.name();
        let mine: Vec<&Point> = pts
            .iter()
            .filter(|q| q.problem == p.key && q.method == name)
            .collect();
        if mine.is_empty() {
            continue;
        }
        let good: Vec<&&Point> = mine.iter().filter(|q| ok(q)).collect();
        let best_err = good.iter().map(|q| q.error).fold(f64::INFINITY, f64::min);
        let mut row = vec![
            format!("`{name}`"),
            format!("{}/{}", good.len(), mine.len()),
            if best_err.is_finite() {
                sci(best_err, 2)
            } else {
                "—".into()
            },
        ];
        for &t in &TARGETS {
            row.push(match cheapest(pts, p.key, &name, t) {
                Some(q) => format!("{} ({} f)", fmt_time(q.time_s), q.f_evals),
                None => "—".into(),
            });
        }
        row.push(
            match crate::work_precision::summary::local_slope(pts, p.key, &name) {
                Some(s) if a.is_adaptive() => format!("{s:.2}"),
                Some(s) => format!("order {s:.2}"),
                None => "—".into(),
            },
        );
        let fails: Vec<String> = mine
            .iter()
            .filter(|q| !ok(q))
            .map(|q| format!("{} = {}: {}", q.param_kind, sci(q.param, 2), q.status))
            .take(2)
            .collect();
        row.push(if fails.is_empty() {
            String::new()
        } else {
            fails.join("; ")
        });
        rows.push(row);
    }
    rows
}

/// Run the study into `out`.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<serde_json::Value> {
    let start = Instant::now();
    let probs = build_problems(opts)?;
    let setup_s = start.elapsed().as_secs_f64();
    let timing = Timing {
        max_reps: if opts.quick { 1 } else { 5 },
    };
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
    write_report(out, opts, &probs, &pts, setup_s, total_s)
}

fn write_report(
    out: &Path,
    opts: &StudyOptions,
    probs: &[Problem],
    pts: &[Point],
    setup_s: f64,
    total_s: f64,
) -> Result<serde_json::Value> {
    let mut rep = Report::new("Work–precision study");
    rep.command(&format!(
        "cargo run --release -- study work-precision{}",
        if opts.quick { " --quick" } else { "" }
    ));
    rep.para(&format!(
        "Error against cost for every method, in the DiffEqDevTools convention: x = error, y = wall time \
         (log–log), one line per method over tolerances rtol = {} … {} (adaptive methods, solid) or over \
         steps Δt halving from coarse to fine (fixed-step methods, dashed; the ode_solvers rows, over \
         tolerances, are dashed too). Wall time is the minimum over up to {} timed runs after a first (warm-up) \
         run that measured the error; the timed runs integrate to t_end without sampling (on `many` the first \
         run gives the error, and when it took over 1 s also the time). Times are noisy on this shared 2-core \
         machine: compare methods within this report, not across machines. A row stops (finer Δt, tighter rtol) \
         once a run takes more than the problem's budget (2 s, 4 s for `many`), and a fixed-step row once its \
         error reaches 1e-13. Study time {:.0} s (references {:.0} s).",
        sci(probs[0].rtols[0], 0),
        sci(*probs[0].rtols.last().unwrap_or(&0.0), 0),
        if opts.quick { 1 } else { 5 },
        total_s,
        setup_s
    ));
    rep.para(
        "Tolerances: capfilm's adaptive methods use rtol with absolute weights rtol·R_min on positions and \
         rtol·(V0 + |v|) on velocities (docs/DESIGN.md §4); ode_solvers' rows use rtol = atol = tol on the \
         non-dimensionalised problem (lengths / L0, time / ≈ t_end), so their tolerance means something else: \
         compare them along the error axis, not at equal tol.",
    );
    rep.section("Conclusions");
    rep.para(&crate::work_precision::summary::conclusions(probs, pts));
    rep.para("All numbers: `work_precision.csv` (one row per run: problem, method, rtol or Δt, error, \
              minimum wall time, f-evaluations, Jacobians, factorisations, accepted and rejected steps, status).");
    let mut problems_rows = Vec::new();
    for p in probs {
        problems_rows.push(vec![
            format!("`{}`", p.key),
            p.title.clone(),
            p.reference.clone(),
        ]);
    }
    rep.section("Problems");
    rep.table(&["key", "problem", "reference"], &problems_rows);
    rep.para(
        "Error: for the two-particle problems, the maximum over the reference grid (500 times for 1/L and K1, \
         2978 for the contact cases) of |L − L_ref| / L0, with L(t_k) the method's own solution at t_k as a stop: \
         a fresh solver of the same method takes the partial step from the start of the accepted step containing \
         t_k to t_k (adaptive: first trial step t_k − t_n), without changing the run's step sequence — what a run \
         that stops at output times reports, free of interpolation error. The CSV also has `error_dense`, the \
         same maximum from the dense output (dopri5: native 4th-order interpolant; every other method: cubic \
         Hermite). For \
         `many`, the RMS over particles of the position difference at t_end against the reference run, divided \
         by the mean radius. `many` freezes the pair graph of t = 0 (rebuild threshold 1 µm, no rebuild \
         happens before t_end — checked): with rebuilds, the pair set would change at step-dependent times and \
         every method would meet an error floor set by the rebuild policy, not by the integrator (that is the \
         subject of `capfilm study timestep`).",
    );
    rep.figure(
        "work_precision_time.svg",
        "Wall time against error, one panel per problem",
    );
    rep.figure(
        "work_precision_fevals.svg",
        "f-evaluations against error, one panel per problem",
    );
    let mut json_probs = Vec::new();
    for p in probs {
        rep.section(&format!("`{}`: {}", p.key, p.title));
        let (lines, js) = ranking(p, pts);
        rep.para(&lines.join("\n"));
        rep.table(
            &[
                "method",
                "runs ok",
                "smallest error",
                "time to ≤ 1e-4",
                "time to ≤ 1e-7",
                "time to ≤ 1e-10",
                "median local slope: error vs rtol / order in Δt",
                "failures",
            ],
            &method_table(p, pts),
        );
        json_probs.push(serde_json::json!({ "problem": p.key, "winners": js }));
    }
    rep.write(&out.join("REPORT.md"))?;
    let headline = crate::work_precision::summary::headline(probs, pts);
    Ok(serde_json::json!({
        "headline": headline,
        "problems": json_probs,
        "points": pts.len(),
        "seconds": total_s,
    }))
}
