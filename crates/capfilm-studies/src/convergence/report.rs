//! The report of `capfilm study convergence`: the typed result assembled
//! from the measurements, written as `convergence.json` and rendered into
//! REPORT.md from the template `REPORT.md.j2` (the prose lives there).

use crate::convergence::deterministic::Sweep;
use crate::convergence::limits::{
    MULTIRATE_ORDER, N_FIT_ADAPTIVE, N_FIT_FIXED, ORDER_BAND, STRONG_ORDER, WORK_MARGIN, Z95,
};
use crate::convergence::measure::Results;
use crate::convergence::multirate::MrResults;
use crate::convergence::result::{
    AdaptiveRow, ConvergenceResult, Departure, EquipartitionRow, FixedRow, Limits, MsdRow,
    Multirate, MultirateRow, MultirateSweep, Notes, ProblemRow, StrongProblem, StrongRow, Summary,
    Timing, Verdict, WeakBias,
};
use crate::report::loglog_fit;
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use capfilm::scene::Method;
use std::path::Path;

/// The report's template (Markdown with MiniJinja tags).
pub const TEMPLATE: &str = include_str!("REPORT.md.j2");

/// Observed weak order of the equipartition bias: slope of log(ratio − 1)
/// against log(h/τ), measured and predicted, for one method.
pub fn bias_slopes(res: &Results, m: Method) -> (f64, f64) {
    let es: Vec<_> = res.equipartition.iter().filter(|e| e.method == m).collect();
    let meas: Vec<(f64, f64)> = es.iter().map(|e| (e.x, e.ratio - 1.0)).collect();
    let pred: Vec<(f64, f64)> = es.iter().map(|e| (e.x, e.predicted - 1.0)).collect();
    (loglog_fit(&meas).0, loglog_fit(&pred).0)
}

/// `observed` against `theory` within `band`: pass, above, below; n/a for NaN.
fn verdict(observed: f64, theory: f64, band: f64) -> Verdict {
    if observed.is_nan() {
        Verdict::NotAvailable
    } else if (observed - theory).abs() <= band {
        Verdict::Pass
    } else if observed > theory {
        Verdict::Above
    } else {
        Verdict::Below
    }
}

/// The fixed-step sweep of `m` on problem `k` (0: case A, 1: case C, 2: case D).
fn fixed_of(res: &Results, m: Method, k: usize) -> Option<&Sweep> {
    let name = res.problems.get(k)?.name;
    res.fixed
        .iter()
        .find(|s| s.method == m && s.problem == name)
}

/// The finest local slope inside the fitted range of a sweep.
fn finest(s: Option<&Sweep>) -> Option<f64> {
    match s {
        Some(s) if s.fit.last >= 1 && s.fit.last - 1 < s.fit.local.len() => {
            Some(s.fit.local[s.fit.last - 1])
        }
        _ => None,
    }
}

/// (lowest, highest) finite adaptive slope of `m` (rtol slope, or the work
/// exponent when `work`) over the problems.
fn range(res: &Results, m: Method, work: bool) -> (f64, f64) {
    res.adaptive
        .iter()
        .filter(|s| s.method == m)
        .map(|s| if work { -s.fit_work.slope } else { s.fit.slope })
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, x| {
            (a.0.min(x), a.1.max(x))
        })
}

fn notes(res: &Results) -> Notes {
    let rodas4_d = fixed_of(res, Method::Rodas4, 2);
    let ros3p_d = res.adaptive.iter().find(|s| {
        s.method == Method::Ros3p && Some(s.problem) == res.problems.get(2).map(|p| p.name)
    });
    Notes {
        ros34pw2_slopes: (0..3)
            .map(|k| fixed_of(res, Method::Ros34pw2, k).map(|s| s.fit.slope))
            .collect(),
        ros3p_c_finest: finest(fixed_of(res, Method::Ros3p, 1)),
        rodas4_a_finest: finest(fixed_of(res, Method::Rodas4, 0)),
        rodas4_c_finest: finest(fixed_of(res, Method::Rodas4, 1)),
        rodas4_d_slope: rodas4_d.map(|s| s.fit.slope),
        rodas4_d_local_fitted: rodas4_d
            .map(|s| s.fit.local[s.fit.first..s.fit.last].to_vec())
            .unwrap_or_default(),
        ros3p_d_slope: fixed_of(res, Method::Ros3p, 2)
            .map(|s| s.fit.slope)
            .unwrap_or(f64::NAN),
        ros3p_d_slope_rtol: ros3p_d.map(|s| s.fit.slope).unwrap_or(f64::NAN),
        ros3p_d_work: ros3p_d.map(|s| -s.fit_work.slope).unwrap_or(f64::NAN),
        ros34pw2_rtol_range: range(res, Method::Ros34pw2, false),
        rodas4_rtol_range: range(res, Method::Rodas4, false),
        ros34pw2_work_range: range(res, Method::Ros34pw2, true),
        rodas4_work_range: range(res, Method::Rodas4, true),
        multirate_rtol_range: range(res, Method::Multirate, false),
        multirate_work_range: range(res, Method::Multirate, true),
        multirate_displacement_bound_m: res.problems.first().map_or(f64::NAN, |p| {
            let r_min = p.r.radii.iter().cloned().fold(f64::INFINITY, f64::min);
            capfilm::solvers::multirate::displacement_bound(
                p.r.scene.neighbors.skin_fraction * r_min,
            )
        }),
        multirate_a_steps: res
            .adaptive
            .iter()
            .find(|s| {
                s.method == Method::Multirate
                    && Some(s.problem) == res.problems.first().map(|p| p.name)
            })
            .map(|s| s.points.iter().map(|p| (p.x, p.steps)).collect())
            .unwrap_or_default(),
    }
}

/// The adaptive criterion: a work exponent of at least p − `WORK_MARGIN`.
fn verdict_work(work: f64, order: f64) -> Verdict {
    if work.is_nan() {
        Verdict::NotAvailable
    } else if work >= order - WORK_MARGIN {
        Verdict::Pass
    } else {
        Verdict::Below
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        0.0
    } else {
        a as f64 / b as f64
    }
}

/// The multirate part of the result.
pub fn multirate(mr: &MrResults) -> Multirate {
    let sweeps: Vec<MultirateSweep> = mr
        .sweeps
        .iter()
        .map(|s| {
            let (f, w) = (&s.fit, &s.fit_work);
            let x = |k: usize| s.points.get(k).map(|p| p.rtol).unwrap_or(f64::NAN);
            let n = |k: usize| s.points.get(k).map(|p| p.run.f_evals).unwrap_or(0);
            let work = -w.slope;
            let order = MULTIRATE_ORDER;
            let (refined, accepted) = s.points.iter().fold((0, 0), |a, p| {
                (a.0 + p.run.refined_steps, a.1 + p.run.accepted)
            });
            MultirateSweep {
                method: s.method.name().into(),
                order,
                slope_rtol: f.slope,
                order_from_work: work,
                fit_first_rtol: x(f.first),
                fit_last_rtol: x(f.last),
                fit_first_f_evals: n(w.first),
                fit_last_f_evals: n(w.last),
                local_work: w.local.iter().map(|x| -x).collect(),
                verdict_work: verdict_work(work, order),
                verdict_band: verdict(work, order, ORDER_BAND),
                refined_fraction: ratio(refined, accepted),
                points: s
                    .points
                    .iter()
                    .map(|p| {
                        let r = &p.run;
                        MultirateRow {
                            rtol: p.rtol,
                            error: p.err,
                            f_evals: r.f_evals,
                            partial_f_evals: r.partial_f_evals,
                            accepted: r.accepted,
                            rejected: r.rejected,
                            macro_rejected: r.macro_rejected,
                            refined_steps: r.refined_steps,
                            refined_fraction: ratio(r.refined_steps, r.accepted),
                            inner_steps: r.inner_steps,
                            refined_unknowns: r.refined_unknowns,
                            refined_per_refined_step: ratio(r.refined_unknowns, r.refined_steps),
                        }
                    })
                    .collect(),
            }
        })
        .collect();
    let work = |m: Method| {
        sweeps
            .iter()
            .find(|s| s.method == m.name())
            .map_or(f64::NAN, |s| s.order_from_work)
    };
    let p = &mr.problem;
    Multirate {
        problem: p.name.clone(),
        reference: p.reference.clone(),
        reference_check: p.reference_check,
        particles: p.n,
        t_s: p.t,
        multirate_order_from_work: work(Method::Multirate),
        ros34pw2_order_from_work: work(Method::Ros34pw2),
        order_departure: work(Method::Multirate) - MULTIRATE_ORDER,
        refine_target: capfilm::solvers::multirate::REFINE_TARGET,
        refine_max: capfilm::solvers::multirate::REFINE_MAX,
        bound_skins: capfilm::solvers::multirate::BOUND_SKINS,
        sweeps,
    }
}

fn departures(res: &Results) -> Vec<Departure> {
    let dep = |kind: &str, m: Method, problem: &str, observed: f64, theory: f64| Departure {
        kind: kind.into(),
        method: m.name().into(),
        problem: problem.into(),
        observed,
        theory,
    };
    let mut v = Vec::new();
    for s in &res.fixed {
        if (s.fit.slope - s.theory).abs() > ORDER_BAND {
            v.push(dep("fixed", s.method, s.problem, s.fit.slope, s.theory));
        }
    }
    for s in &res.adaptive {
        if -s.fit_work.slope < s.theory - WORK_MARGIN {
            v.push(dep(
                "adaptive",
                s.method,
                s.problem,
                -s.fit_work.slope,
                s.theory,
            ));
        }
    }
    for s in &res.strong {
        if (s.slope - STRONG_ORDER).abs() > ORDER_BAND {
            v.push(dep("strong", s.method, s.model, s.slope, STRONG_ORDER));
        }
    }
    v
}

/// The typed result of the measurements `res` (study wall time `wall`, s).
pub fn result(res: &Results, wall: f64) -> ConvergenceResult {
    let fixed = res
        .fixed
        .iter()
        .map(|s| {
            let f = &s.fit;
            let x = |k: usize| s.points.get(k).map(|p| p.x).unwrap_or(f64::NAN);
            FixedRow {
                problem: s.problem.into(),
                method: s.method.name().into(),
                theory: s.theory,
                observed: f.slope,
                fit_first_dt_s: x(f.first),
                fit_last_dt_s: x(f.last),
                fit_points: f.last + 1 - f.first,
                local: f.local.clone(),
                verdict: verdict(f.slope, s.theory, ORDER_BAND),
            }
        })
        .collect();
    let adaptive = res
        .adaptive
        .iter()
        .map(|s| {
            let (f, w) = (&s.fit, &s.fit_work);
            let x = |k: usize| s.points.get(k).map(|p| p.x).unwrap_or(f64::NAN);
            let n = |k: usize| s.points.get(k).map(|p| p.f_evals).unwrap_or(0);
            let work = -w.slope;
            AdaptiveRow {
                problem: s.problem.into(),
                method: s.method.name().into(),
                order: s.theory,
                slope_rtol: f.slope,
                order_from_work: work,
                has_points: !s.points.is_empty(),
                fit_first_rtol: x(f.first),
                fit_last_rtol: x(f.last),
                fit_first_f_evals: n(w.first),
                fit_last_f_evals: n(w.last),
                verdict: if work >= s.theory - WORK_MARGIN {
                    Verdict::Pass
                } else {
                    Verdict::Below
                },
            }
        })
        .collect();
    let strong = res
        .strong
        .iter()
        .map(|s| StrongRow {
            model: s.model.into(),
            method: s.method.name().into(),
            observed: s.slope,
            se: s.slope_se,
            fit_first_h_s: s.h.get(s.fit_first).copied().unwrap_or(f64::NAN),
            fit_last_h_s: s.h.last().copied().unwrap_or(f64::NAN),
            mean: s.mean.clone(),
            det: s.det.clone(),
            paths: s.paths,
            h_ref_s: s.h_ref,
            verdict: verdict(s.slope, STRONG_ORDER, ORDER_BAND),
        })
        .collect::<Vec<StrongRow>>();
    let msd = res
        .msd
        .iter()
        .map(|m| MsdRow {
            d: m.d,
            ratio: m.ratio,
            se: m.se,
            temperature_k: m.temperature,
            viscosity_pa_s: m.viscosity,
            radius_nm: m.radius * 1e9,
            samples: m.samples,
            deviation_over_se: (m.ratio - 1.0) / m.se,
        })
        .collect();
    let equipartition: Vec<EquipartitionRow> = res
        .equipartition
        .iter()
        .map(|e| EquipartitionRow {
            method: e.method.name().into(),
            x: e.x,
            ratio: e.ratio,
            ci: e.ci,
            predicted: e.predicted,
            mean_h_over_tau: e.mean_h_over_tau,
            samples: e.samples,
            z: (e.ratio - e.predicted) / (e.ci / Z95),
        })
        .collect();
    let mut eq_methods: Vec<Method> = Vec::new();
    for e in &res.equipartition {
        if !eq_methods.contains(&e.method) {
            eq_methods.push(e.method);
        }
    }
    let weak_bias = eq_methods
        .iter()
        .map(|&m| {
            let (measured, predicted) = bias_slopes(res, m);
            WeakBias {
                method: m.name().into(),
                measured,
                predicted,
                verdict: verdict(measured, predicted, ORDER_BAND),
            }
        })
        .collect::<Vec<_>>();
    let stochastic_all_pass = weak_bias.iter().all(|w| w.verdict == Verdict::Pass)
        && strong.iter().all(|s| s.verdict == Verdict::Pass);
    let zs: Vec<f64> = equipartition.iter().map(|e| e.z).collect();
    ConvergenceResult {
        summary: Summary {
            wall_s: wall,
            fixed,
            adaptive,
            strong,
            msd,
            equipartition,
            unavailable_methods: Vec::new(),
            n_fit_fixed: N_FIT_FIXED,
            n_fit_adaptive: N_FIT_ADAPTIVE,
        },
        quick: res.quick,
        command: format!(
            "cargo run --release -- study convergence{}",
            if res.quick { " --quick" } else { "" }
        ),
        limits: Limits::new(),
        timings: res
            .timings
            .iter()
            .map(|(part, t)| Timing {
                part: part.to_string(),
                wall_s: *t,
            })
            .collect(),
        problems: res
            .problems
            .iter()
            .map(|p| ProblemRow {
                name: p.name.into(),
                reference: p.reference.clone(),
                t_s: p.t,
                l_ref_m: p.l_ref,
            })
            .collect(),
        reference_checks: res.reference_checks.clone(),
        weak_bias,
        stochastic_all_pass,
        departures: departures(res),
        notes: notes(res),
        strong_problem: StrongProblem::new(),
        multirate: multirate(&res.multirate),
        msd_windows: res.msd_windows,
        msd_window_s: res.msd.first().map(|m| m.window),
        equipartition_max_abs_z: zs.iter().fold(0.0f64, |a, z| a.max(z.abs())),
        equipartition_inside: zs.iter().filter(|z| z.abs() <= Z95).count(),
    }
}

/// Write `convergence.json` and REPORT.md (rendered from [`TEMPLATE`]) into `out`.
pub fn write(out: &Path, r: &ConvergenceResult) -> Result<()> {
    let text = serde_json::to_string_pretty(r)
        .map_err(|e| Error::Input(format!("convergence result as JSON: {e}")))?;
    write_atomic(
        &out.join("convergence.json"),
        format!("{text}\n").as_bytes(),
    )?;
    let md = crate::template::render("REPORT.md.j2", TEMPLATE, r)?;
    write_atomic(&out.join("REPORT.md"), md.as_bytes())
}
