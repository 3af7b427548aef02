//! CSV tables and SVG figures of `capfilm study convergence` (the report
//! is `report.rs` and `REPORT.md.j2`).

use crate::convergence::deterministic::{Fit, Sweep};
use crate::convergence::limits::STAT_SE_BOUND;
use crate::convergence::measure::Results;
use capfilm::error::Result;
use capfilm::output::plots::{line_chart, panels, Axis, Panel, Series};
use capfilm::scene::Method;
use capfilm::verify::cases::{cell, write_text_table};
use std::path::Path;

fn sweep_series(sweeps: &[Sweep], problem: &str, work: bool) -> Vec<Series> {
    let mut v = Vec::new();
    for s in sweeps
        .iter()
        .filter(|s| s.problem == problem && !s.points.is_empty())
    {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .map(|p| (if work { p.f_evals as f64 } else { p.x }, p.err))
            .collect();
        let f = if work { &s.fit_work } else { &s.fit };
        fitted_series(s.method, pts, f, &mut v);
    }
    v
}

/// One sweep's points (with markers) and its fitted line over the fitted
/// range (dashed), appended to `v` as chart series.
fn fitted_series(method: Method, pts: Vec<(f64, f64)>, f: &Fit, v: &mut Vec<Series>) {
    v.push(
        Series::new(
            format!("{} (slope {:.2})", method.name(), f.slope),
            pts.clone(),
        )
        .with_markers(),
    );
    if !f.slope.is_nan() {
        let line: Vec<(f64, f64)> = [pts[f.first].0, pts[f.last].0]
            .iter()
            .map(|&x| (x, 10f64.powf(f.intercept + f.slope * x.log10())))
            .collect();
        v.push(Series::new("", line).dashed());
    }
}

/// `multirate.svg`: error against rtol and against f-evaluations on the
/// multirate problem (dashed: fitted range).
fn multirate_figure(out: &Path, res: &Results) -> Result<()> {
    let mr = &res.multirate;
    let mut ps: Vec<Panel> = Vec::new();
    for work in [false, true] {
        let mut v = Vec::new();
        for s in &mr.sweeps {
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .map(|p| (if work { p.run.f_evals as f64 } else { p.rtol }, p.err))
                .collect();
            if pts.is_empty() {
                continue;
            }
            let f = if work { &s.fit_work } else { &s.fit };
            fitted_series(s.method, pts, f, &mut v);
        }
        ps.push((
            format!(
                "{}: against {}",
                mr.problem.name,
                if work { "work" } else { "rtol" }
            ),
            Axis::log(if work { "f-evaluations" } else { "rtol" }),
            Axis::log("RMS position error / mean radius"),
            v,
        ));
    }
    panels(
        &out.join("multirate.svg"),
        "Multirate ROS34PW2 and ROS34PW2 on an overdamped many-particle problem (dashed: fitted range)",
        &ps,
        2,
    )
}

/// Write the CSVs and SVGs.
pub fn write(out: &Path, res: &Results) -> Result<()> {
    // ---- CSV
    let mut rows = Vec::new();
    for s in &res.fixed {
        for p in &s.points {
            rows.push(vec![
                s.problem.to_string(),
                s.method.name().to_string(),
                cell(p.x),
                cell(p.err),
                p.f_evals.to_string(),
                p.steps.to_string(),
            ]);
        }
    }
    write_text_table(
        &out.join("fixed_step.csv"),
        &[
            "problem",
            "method",
            "dt_s",
            "abs_error_L_m",
            "f_evals",
            "steps",
        ],
        &rows,
    )?;
    let mut rows = Vec::new();
    for s in &res.adaptive {
        for p in &s.points {
            rows.push(vec![
                s.problem.to_string(),
                s.method.name().to_string(),
                cell(p.x),
                cell(p.err),
                p.f_evals.to_string(),
                p.steps.to_string(),
                p.rejected.to_string(),
            ]);
        }
    }
    write_text_table(
        &out.join("adaptive.csv"),
        &[
            "problem",
            "method",
            "rtol",
            "abs_error_L_m",
            "f_evals",
            "accepted",
            "rejected",
        ],
        &rows,
    )?;
    let mut rows = Vec::new();
    for s in &res.strong {
        for k in 0..s.h.len() {
            rows.push(vec![
                s.model.to_string(),
                s.method.name().to_string(),
                cell(s.h[k]),
                cell(s.steps[k]),
                cell(s.mean[k]),
                cell(s.ci[k]),
                cell(s.det[k]),
                s.paths.to_string(),
                cell(s.h_ref),
            ]);
        }
    }
    write_text_table(
        &out.join("strong.csv"),
        &[
            "model",
            "method",
            "h_s",
            "mean_steps",
            "mean_abs_error_m",
            "ci95_m",
            "noise_free_error_m",
            "paths",
            "h_ref_s",
        ],
        &rows,
    )?;
    let rows: Vec<Vec<String>> = res
        .msd
        .iter()
        .map(|m| {
            vec![
                cell(m.temperature),
                cell(m.viscosity),
                cell(m.radius),
                cell(m.d),
                cell(m.dt),
                cell(m.window),
                m.samples.to_string(),
                cell(m.ratio),
                cell(m.se),
            ]
        })
        .collect();
    write_text_table(
        &out.join("msd.csv"),
        &[
            "temperature_K",
            "viscosity_Pa_s",
            "radius_m",
            "D_m2_s",
            "dt_s",
            "window_s",
            "samples",
            "msd_over_4Dt",
            "standard_error",
        ],
        &rows,
    )?;
    let rows: Vec<Vec<String>> = res
        .equipartition
        .iter()
        .map(|e| {
            vec![
                e.method.name().to_string(),
                cell(e.x),
                cell(e.mean_h_over_tau),
                e.samples.to_string(),
                cell(e.ratio),
                cell(e.ci),
                cell(e.predicted),
            ]
        })
        .collect();
    write_text_table(
        &out.join("equipartition.csv"),
        &[
            "method",
            "h_over_tau",
            "mean_step_over_tau",
            "samples",
            "v2_over_kT_m",
            "ci95",
            "predicted",
        ],
        &rows,
    )?;

    let mut rows = Vec::new();
    for s in &res.multirate.sweeps {
        for p in &s.points {
            let r = &p.run;
            rows.push(vec![
                s.method.name().to_string(),
                cell(p.rtol),
                cell(p.err),
                r.f_evals.to_string(),
                r.partial_f_evals.to_string(),
                r.accepted.to_string(),
                r.rejected.to_string(),
                r.macro_rejected.to_string(),
                r.refined_steps.to_string(),
                r.inner_steps.to_string(),
                r.refined_unknowns.to_string(),
            ]);
        }
    }
    write_text_table(
        &out.join("multirate.csv"),
        &[
            "method",
            "rtol",
            "rms_error_over_mean_radius",
            "f_evals",
            "partial_f_evals",
            "accepted",
            "rejected",
            "macro_rejected",
            "refined_steps",
            "inner_steps",
            "refined_unknowns",
        ],
        &rows,
    )?;
    multirate_figure(out, res)?;

    // ---- figures
    let names: Vec<&str> = res.problems.iter().map(|p| p.name).collect();
    for (file, sweeps, work, xlabel) in [
        ("fixed_step.svg", &res.fixed, false, "Δt (s)"),
        ("adaptive_rtol.svg", &res.adaptive, false, "rtol"),
        ("adaptive_work.svg", &res.adaptive, true, "f-evaluations"),
    ] {
        let ps: Vec<Panel> = names
            .iter()
            .map(|n| {
                (
                    n.to_string(),
                    Axis::log(xlabel),
                    Axis::log("|L(T) − L_ref| (m)"),
                    sweep_series(sweeps, n, work),
                )
            })
            .filter(|p| !p.3.is_empty())
            .collect();
        if !ps.is_empty() {
            panels(
                &out.join(file),
                &format!("Observed order: error of L(T) against {xlabel} (dashed: fitted range)"),
                &ps,
                2,
            )?;
        }
    }
    let mut ps: Vec<Panel> = Vec::new();
    for model in ["overdamped", "inertial"] {
        let mut series = Vec::new();
        for s in res.strong.iter().filter(|s| s.model == model) {
            let pts: Vec<(f64, f64)> = s.h.iter().copied().zip(s.mean.iter().copied()).collect();
            let band: Vec<(f64, f64, f64)> = (0..s.h.len())
                .map(|k| {
                    (
                        s.h[k],
                        (s.mean[k] - s.ci[k]).max(s.mean[k] * 0.05),
                        s.mean[k] + s.ci[k],
                    )
                })
                .collect();
            series.push(
                Series::new(format!("{} (slope {:.2})", s.method.name(), s.slope), pts)
                    .with_markers()
                    .with_band(band),
            );
            let det: Vec<(f64, f64)> =
                s.h.iter()
                    .copied()
                    .zip(s.det.iter().copied())
                    .filter(|p| p.1 > 0.0)
                    .collect();
            series.push(Series::new(format!("{} without noise", s.method.name()), det).dashed());
        }
        if !series.is_empty() {
            ps.push((
                format!("{model}: E|X_h − X_ref| at T"),
                Axis::log("h (s)"),
                Axis::log("strong error (m)"),
                series,
            ));
        }
    }
    if !ps.is_empty() {
        panels(
            &out.join("strong.svg"),
            "Strong error on replayable Brownian paths (band: 95% CI)",
            &ps,
            2,
        )?;
    }
    let msd_pts: Vec<(f64, f64)> = res.msd.iter().map(|m| (m.d, m.ratio)).collect();
    let (dlo, dhi) = res
        .msd
        .iter()
        .fold((f64::INFINITY, 0.0f64), |a, m| (a.0.min(m.d), a.1.max(m.d)));
    let mut msd_series = vec![
        Series::new("measured (bars: ±4 standard errors)", msd_pts).scatter(),
        Series::new("exact", vec![(dlo, 1.0), (dhi, 1.0)]).dashed(),
    ];
    for m in &res.msd {
        msd_series.push(Series::new(
            "",
            vec![
                (m.d, m.ratio - STAT_SE_BOUND * m.se),
                (m.d, m.ratio + STAT_SE_BOUND * m.se),
            ],
        ));
    }
    line_chart(
        &out.join("msd.svg"),
        "Free diffusion: MSD / (4 D t) over disjoint windows",
        &Axis::log("D (m²/s)"),
        &Axis::linear("MSD / 4Dt"),
        &msd_series,
    )?;
    let mut ps: Vec<Panel> = Vec::new();
    let mut methods: Vec<capfilm::scene::Method> = Vec::new();
    for e in &res.equipartition {
        if !methods.contains(&e.method) {
            methods.push(e.method);
        }
    }
    for m in methods {
        let es: Vec<_> = res.equipartition.iter().filter(|e| e.method == m).collect();
        if es.is_empty() {
            continue;
        }
        let pts: Vec<(f64, f64)> = es.iter().map(|e| (e.x, e.ratio - 1.0)).collect();
        let band: Vec<(f64, f64, f64)> = es
            .iter()
            .map(|e| {
                (
                    e.x,
                    (e.ratio - 1.0 - e.ci).max(0.2 * (e.ratio - 1.0)),
                    e.ratio - 1.0 + e.ci,
                )
            })
            .collect();
        let (xlo, xhi) = es
            .iter()
            .fold((f64::INFINITY, 0.0f64), |a, e| (a.0.min(e.x), a.1.max(e.x)));
        let xs: Vec<f64> = (0..=40)
            .map(|k| xlo * (xhi / xlo).powf(k as f64 / 40.0))
            .collect();
        let pred: Vec<(f64, f64)> = xs
            .iter()
            .filter_map(|&x| crate::convergence::sde::predicted_ratio(m, x).map(|p| (x, p - 1.0)))
            .collect();
        ps.push((
            m.name().to_string(),
            Axis::log("h / τ"),
            Axis::log("⟨v²⟩/(k_BT/m) − 1"),
            vec![
                Series::new("measured (95% CI)", pts)
                    .scatter()
                    .with_band(band),
                Series::new("predicted 2x/(1 − R²) − 1", pred).dashed(),
            ],
        ));
    }
    if !ps.is_empty() {
        panels(&out.join("equipartition.svg"), "Equipartition bias of free inertial particles: measured against the schemes' stationary variance", &ps, 3)?;
    }

    Ok(())
}
