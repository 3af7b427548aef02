//! `capfilm study stability`: where each method fails.
//!
//! 1. A map over (k_p, d_min) of the largest stable fixed Δt of euler,
//!    verlet-explicit, verlet (split), heun and rk4 for two particles resting
//!    in contact with lubrication through contact, measured by bisection
//!    (`measure`) against the linear-stability prediction
//!    (`linear`), with the paper's Δt = 1e-10 s on the map.
//! 2. The adaptive explicit method pinned at its stability limit: DOPRI5's
//!    accepted steps on the stiffer case E variant against the local limit
//!    x_R/|λ_max| (x_R ≈ 3.31), next to the Rosenbrock method's.
//! 3. The same on the overdamped model, where the multirate method runs
//!    too: DOPRI5, ROS34PW2 and multirate on case E with ζ r' = ΣF, against
//!    DOPRI5's limit from the overdamped pair mode.

pub mod limits;
pub mod linear;
pub mod map;
pub mod measure;
pub mod paper;
pub mod report;
pub mod result;

pub use map::METHODS;
pub use paper::{PAPER_DMIN, PAPER_DT, PAPER_KP};
pub use result::StabilityResult;

use crate::stability::limits::{
    OVERDAMPED_END_FULL, OVERDAMPED_END_QUICK, OVERDAMPED_REST_START, THIN_CHANGE, THIN_EVERY,
    TRACE_END_FULL, TRACE_END_QUICK, TRACE_RTOL,
};
use crate::stability::map::{axes, map, run_length, Cell};
use crate::stability::measure::{resting_pair, resting_pair_with, step_trace, StepTrace};
use crate::work_precision::problems::{case_e_overdamped_scene, case_e_scene};
use crate::StudyOptions;
use capfilm::error::Result;
use capfilm::output::csv_out::write_table;
use capfilm::output::plots::{line_chart, panels, Axis, Panel, Series};
use capfilm::scene::Method;
use std::path::Path;
use std::time::Instant;

/// Resting phase of the stiff case E (settled after contact at ≈ 0.5 µs).
pub const REST: (f64, f64) = (1e-6, 2e-6);

/// The methods of part 3 (overdamped case E), in `method_index` order of
/// `overdamped_steps.csv`: DOPRI5 first (its limit is the reference).
pub const OVERDAMPED_METHODS: [Method; 3] = [Method::Dopri5, Method::Rosenbrock, Method::Multirate];

fn map_chart(out: &Path, cells: &[Cell], kps: &[f64]) -> Result<()> {
    let mut figs: Vec<Panel> = Vec::new();
    let dmins: Vec<f64> = cells.iter().map(|c| c.d_min * 1e9).collect();
    let lo = dmins.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = dmins.iter().cloned().fold(0.0, f64::max);
    for m in METHODS {
        let mut series = Vec::new();
        let mut ymin = PAPER_DT;
        let mut ymax = PAPER_DT;
        for &k in kps {
            let pts: Vec<(f64, f64)> = cells
                .iter()
                .filter(|c| c.method == m && c.k_p == k)
                .map(|c| (c.d_min * 1e9, c.measured))
                .collect();
            for p in &pts {
                ymin = ymin.min(p.1);
                ymax = ymax.max(p.1);
            }
            series.push(Series::new(format!("k_p = {k} N/m"), pts).with_markers());
        }
        series
            .push(Series::new("paper Δt = 1e-10 s", vec![(lo, PAPER_DT), (hi, PAPER_DT)]).dashed());
        figs.push((
            m.name().to_string(),
            Axis::log("d_min (nm)"),
            // headroom above the data for the legend
            Axis::log("largest stable Δt (s)").with_range(0.5 * ymin, 30.0 * ymax),
            series,
        ));
    }
    let dev: Vec<Series> = METHODS
        .iter()
        .map(|&m| {
            Series::new(
                m.name(),
                cells
                    .iter()
                    .filter(|c| c.method == m)
                    .map(|c| (c.d_min * 1e9, 100.0 * (c.measured / c.predicted - 1.0)))
                    .collect(),
            )
            .scatter()
        })
        .collect();
    figs.push((
        "measured / predicted − 1, every k_p".into(),
        Axis::log("d_min (nm)"),
        Axis::linear("deviation (%)").with_range(-0.1, 0.1),
        dev,
    ));
    panels(
        &out.join("stability_map.svg"),
        "Largest stable fixed step (measured) of a pair resting in contact, lubrication through contact",
        &figs,
        2,
    )
}

fn trace_chart(out: &Path, traces: &[StepTrace]) -> Result<()> {
    let mut series = Vec::new();
    for tr in traces {
        series.push(Series::new(
            format!("{} accepted h", tr.method),
            tr.steps.iter().map(|s| (s.0, s.1)).collect(),
        ));
    }
    if let Some(tr) = traces.first() {
        series.push(
            Series::new(
                "DOPRI5 linear limit x_R/|λ_max| along the dopri5 run",
                tr.steps.iter().map(|s| (s.0, s.2)).collect(),
            )
            .dashed(),
        );
    }
    line_chart(
        &out.join("dopri5_steps.svg"),
        "Accepted step sizes, stiff case E (through-contact lubrication, d_min = 0.4 nm), rtol = 1e-6",
        &Axis::linear("t (s)"),
        &Axis::log("h (s)").with_range(5e-12, 3e-6),
        &series,
    )
}

/// Run the study into `out`.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<StabilityResult> {
    let start = Instant::now();
    let (kps, _) = axes(opts.quick);
    let (steps, rel) = run_length(opts.quick);
    let (pairs, cells) = map(opts)?;
    let map_s = start.elapsed().as_secs_f64();
    let rows: Vec<Vec<f64>> = cells
        .iter()
        .map(|c| {
            let rp = pairs
                .iter()
                .find(|p| p.k_p == c.k_p && p.d_min == c.d_min)
                .map(|p| (p.a, p.b, p.overlap))
                .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
            vec![
                c.k_p,
                c.d_min,
                METHODS.iter().position(|m| *m == c.method).unwrap_or(0) as f64,
                rp.0,
                rp.1,
                rp.2,
                c.predicted,
                c.bracket.stable,
                c.bracket.unstable,
                c.measured / c.predicted - 1.0,
                c.bracket.runs as f64,
            ]
        })
        .collect();
    write_table(
        &out.join("stability_map.csv"),
        &[
            "k_p_N_m",
            "d_min_m",
            "method_index",
            "a_per_s2",
            "b_per_s",
            "overlap_m",
            "predicted_dt_s",
            "largest_stable_dt_s",
            "smallest_unstable_dt_s",
            "rel_diff_midpoint",
            "runs",
        ],
        &rows,
    )?;
    map_chart(out, &cells, &kps)?;

    // the paper's point
    let paper = resting_pair(PAPER_KP, PAPER_DMIN, opts)?;
    let mut verdicts = Vec::new();
    for m in METHODS {
        let stable = paper.is_stable(m, PAPER_DT, steps)?;
        verdicts.push((m, paper.predicted(m), stable));
    }
    // the scene default: lubrication off in overlap
    let paper_default = resting_pair_with(PAPER_KP, PAPER_DMIN, false, opts)?;
    let mut default_verdicts = Vec::new();
    for m in METHODS {
        let stable = paper_default.is_stable(m, PAPER_DT, steps)?;
        default_verdicts.push((m, paper_default.predicted(m), stable));
    }

    // dopri5 pinned vs rosenbrock
    let stiff = case_e_scene(true, opts)?;
    let t_end = if opts.quick {
        TRACE_END_QUICK
    } else {
        TRACE_END_FULL
    };
    let rest = (REST.0, t_end);
    let dop = step_trace(&stiff, Method::Dopri5, TRACE_RTOL, t_end)?;
    let ros = step_trace(&stiff, Method::Rosenbrock, TRACE_RTOL, t_end);
    let mut traces = vec![dop.clone()];
    if let Ok(r) = &ros {
        traces.push(r.clone());
    }
    let traces = write_thinned(&out.join("dopri5_steps.csv"), &traces)?;
    trace_chart(out, &traces)?;

    // the overdamped model: DOPRI5 against the L-stable methods, multirate among them
    let od_scene = case_e_overdamped_scene(opts)?;
    let od_end = if opts.quick {
        OVERDAMPED_END_QUICK
    } else {
        OVERDAMPED_END_FULL
    };
    let od_rest = (OVERDAMPED_REST_START, od_end);
    let mut od = Vec::new();
    for m in OVERDAMPED_METHODS {
        od.push(step_trace(&od_scene, m, TRACE_RTOL, od_end)?);
    }
    write_thinned(&out.join("overdamped_steps.csv"), &od)?;
    let total = start.elapsed().as_secs_f64();
    let res = crate::stability::report::result(
        opts,
        &crate::stability::report::Inputs {
            pairs: &pairs,
            cells: &cells,
            paper: &paper,
            verdicts: &verdicts,
            paper_default: &paper_default,
            default_verdicts: &default_verdicts,
            dop: &dop,
            ros: ros.as_ref().map_err(|e| e.to_string()),
            rest,
            od: &od,
            od_rest,
            steps,
            rel,
            map_s,
            total_s: total,
        },
    )?;
    crate::stability::report::write(out, &res)?;
    Ok(res)
}

/// Write the steps of `traces` (thinned, [`thin`]: the CSV and the charts
/// keep every step whose h or limit moved by more than 2 % since the last
/// kept one, every 100th, and the last) into `path`, `method_index` the
/// trace's position; returns the thinned traces.
fn write_thinned(path: &Path, traces: &[StepTrace]) -> Result<Vec<StepTrace>> {
    let thinned: Vec<StepTrace> = traces
        .iter()
        .map(|tr| StepTrace {
            steps: thin(&tr.steps),
            ..tr.clone()
        })
        .collect();
    let mut rows = Vec::new();
    for (k, tr) in thinned.iter().enumerate() {
        for s in &tr.steps {
            rows.push(vec![k as f64, s.0, s.1, s.2]);
        }
    }
    write_table(
        path,
        &["method_index", "t_s", "h_s", "dopri5_limit_s"],
        &rows,
    )?;
    Ok(thinned)
}

/// Steps thinned for output: those where h or the limit changed by more than
/// 2 % since the last kept step, every 100th, and the last.
fn thin(steps: &[(f64, f64, f64)]) -> Vec<(f64, f64, f64)> {
    let mut out: Vec<(f64, f64, f64)> = Vec::new();
    for (k, s) in steps.iter().enumerate() {
        let keep = match out.last() {
            None => true,
            Some(l) => {
                k % THIN_EVERY == 0
                    || k + 1 == steps.len()
                    || (s.1 / l.1 - 1.0).abs() > THIN_CHANGE
                    || (s.2 / l.2 - 1.0).abs() > THIN_CHANGE
            }
        };
        if keep {
            out.push(*s);
        }
    }
    out
}
