//! `capfilm study performance`: what the paper scene costs, with which
//! method it is cheapest at matching accuracy, how the cost grows with N,
//! where the time goes, how much memory it takes, and whether the neighbour
//! lists the rebuild policy uses are the ones a full rebuild would give.
//! Writes `REPORT.md`, CSVs and SVGs (default `validation/performance/`).
//!
//! Parts: (a) methods at matching observables (`performance_methods`),
//! (b) scaling in N (`performance_scaling`), (c) the time split of the
//! reference run, (d) peak memory, (e) neighbour-list exactness and
//! staleness (`performance_neighbors`), (f) what limits the adaptive
//! solvers. Wall times are measured in this process, one run after another;
//! on a shared machine they carry the load of the moment (stated in the
//! report with the load average).

use super::performance_methods::{
    adaptive_diagnostics, candidates, mean_sd, scene_for, stiffest, timed_run, walk_ladder,
    AdaptiveDiagnostics, Reference, RunResult, STABILITY_MARGIN,
};
use super::performance_neighbors::{delaunay_staleness, short_list_exactness, DelaunayStaleness};
use super::performance_scaling::{scaling_point, vm_hwm_kb, ScalingPoint};
use super::report::{loglog_fit, sci, Report};
use super::StudyOptions;
use crate::error::{Error, Result};
use crate::output::atomic::write_atomic;
use crate::output::plots::{line_chart, Axis, Series};
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// LAMMPS reference (issue text): 2000 particles, 1/L to 2 µm, Brownian at
/// Δt = 1e-10 s on one core: ~1.05 ms/step.
const LAMMPS_PARTICLE_STEPS_PER_S: f64 = 1.9e6;
/// Reference step of the paper.
const DT_REF: f64 = 1e-10;

/// (mean, sd) of IOF, NBL and wall time of the fastest method over seeds,
/// and whether its seed means agree with the reference's.
type SeedCheck = ((f64, f64), (f64, f64), (f64, f64), bool);

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn write_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    let mut s = header.join(",");
    s.push('\n');
    for r in rows {
        s.push_str(&r.join(","));
        s.push('\n');
    }
    write_atomic(path, s.as_bytes())
}

fn opt(x: Option<f64>, d: usize) -> String {
    x.map_or("failed".into(), |v| sci(v, d))
}

fn progress(msg: &str) {
    eprintln!("study performance: {msg}");
}

/// Run the study into `out`; returns its headline figures.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<serde_json::Value> {
    let quick = opts.quick;
    let load_before = load_average();
    let threads = rayon::current_num_threads();
    let (n, t_end, interval) = if quick {
        (60usize, 1e-7, 1e-8)
    } else {
        (2000usize, 1e-5, 1e-7)
    };
    let seeds: u64 = 4;
    let mut common: Vec<String> = vec![
        format!("output.t_end_s={t_end:e}"),
        format!("output.interval_s={interval:e}"),
    ];
    if quick {
        common.push("particles.coverage=0.2".into());
    }
    common.extend(opts.sets.iter().cloned());
    let scratch = out.join(".runs");
    std::fs::create_dir_all(&scratch)
        .map_err(|e| Error::io("create the scratch directory", &scratch, e))?;

    // (a) reference on `seeds` seeds
    let mut reference_runs = Vec::new();
    for seed in 1..=seeds {
        let r = scene_for(
            n,
            &common,
            &["solver.method=verlet".to_string()],
            "dt_s",
            DT_REF,
            seed,
        )?;
        let res = timed_run(&r, "verlet inertial (reference)", "dt_s", DT_REF, &scratch);
        progress(&format!(
            "reference seed {seed}: {} s, IOF {:.4}, NBL {:.4}{}",
            opt(res.wall_s, 3),
            res.iof,
            res.nbl,
            res.error
                .as_deref()
                .map_or(String::new(), |e| format!(" ({e})"))
        ));
        reference_runs.push(res);
    }
    let reference = Reference::from_runs(&reference_runs)?;
    for r in reference_runs.iter_mut() {
        r.matches = r.wall_s.map(|_| reference.matches(r.iof, r.nbl));
    }
    let ref1 = reference_runs[0].clone();
    let ref_wall = ref1.wall_s.unwrap_or(reference.wall_s.0);
    // a rung 3× slower than the reference cannot win: tighter rungs are skipped
    let give_up = 3.0 * ref_wall;
    let mut ladder_runs: Vec<RunResult> = Vec::new();
    for c in candidates(quick) {
        let mut log = |r: &RunResult| {
            progress(&format!(
                "{} {} = {:e}: {} s, IOF {:.4}, NBL {:.4}, match {:?}{}",
                r.label,
                r.knob,
                r.value,
                opt(r.wall_s, 3),
                r.iof,
                r.nbl,
                r.matches,
                r.error
                    .as_deref()
                    .map_or(String::new(), |e| format!(" ({e})"))
            ))
        };
        ladder_runs.extend(walk_ladder(
            &c, n, &common, &reference, give_up, &scratch, &mut log,
        )?);
    }
    // fastest matching run (the reference itself is a candidate)
    let mut all: Vec<&RunResult> = vec![&ref1];
    all.extend(
        ladder_runs
            .iter()
            .filter(|r| r.matches == Some(true) && r.eligible),
    );
    let fastest = all
        .iter()
        .copied()
        .filter(|r| r.wall_s.is_some())
        .min_by(|a, b| {
            a.wall_s
                .unwrap_or(f64::MAX)
                .total_cmp(&b.wall_s.unwrap_or(f64::MAX))
        })
        .cloned()
        .unwrap_or_else(|| ref1.clone());
    // validate the fastest on the other seeds
    let mut fastest_seeds = vec![fastest.clone()];
    if fastest.label != ref1.label {
        let c = candidates(quick)
            .into_iter()
            .find(|c| c.label == fastest.label)
            .ok_or_else(|| Error::Solver("performance study: lost the fastest candidate".into()))?;
        for seed in 2..=seeds {
            let r = scene_for(n, &common, &c.sets, c.knob, fastest.value, seed)?;
            let mut res = timed_run(&r, c.label, c.knob, fastest.value, &scratch);
            res.matches = res.wall_s.map(|_| reference.matches(res.iof, res.nbl));
            progress(&format!(
                "validation {} seed {seed}: {} s, IOF {:.4}, NBL {:.4}",
                res.label,
                opt(res.wall_s, 3),
                res.iof,
                res.nbl
            ));
            fastest_seeds.push(res);
        }
    }
    let fs_ok: Vec<&RunResult> = fastest_seeds
        .iter()
        .filter(|r| r.wall_s.is_some())
        .collect();
    let fs_iof = mean_sd(&fs_ok.iter().map(|r| r.iof).collect::<Vec<_>>());
    let fs_nbl = mean_sd(&fs_ok.iter().map(|r| r.nbl).collect::<Vec<_>>());
    let fs_wall = mean_sd(
        &fs_ok
            .iter()
            .map(|r| r.wall_s.unwrap_or(0.0))
            .collect::<Vec<_>>(),
    );
    // seed means agree within 2 standard errors of their difference
    let k = fs_ok.len().max(1) as f64;
    let se =
        |a: (f64, f64), b: (f64, f64)| (a.1 * a.1 / reference.seeds as f64 + b.1 * b.1 / k).sqrt();
    let seed_means_agree = (fs_iof.0 - reference.iof.0).abs()
        <= 2.0 * se(reference.iof, fs_iof).max(1e-3)
        && (fs_nbl.0 - reference.nbl.0).abs() <= 2.0 * se(reference.nbl, fs_nbl).max(1e-3);
    let hwm_methods = vm_hwm_kb();

    // (f) what limits the adaptive solvers: diagnostics on the early phase,
    // and on variants of the scene with the non-smooth parts removed one by
    // one (same tolerance)
    let t_diag = if quick { 2e-8 } else { 1e-6 };
    let mut diags: Vec<AdaptiveDiagnostics> = Vec::new();
    let mut diag_cases: Vec<(String, Vec<String>, f64)> = Vec::new();
    for c in candidates(quick).into_iter().filter(|c| c.adaptive) {
        let tried: Vec<&RunResult> = ladder_runs.iter().filter(|r| r.label == c.label).collect();
        let Some(last) = tried.last() else { continue };
        diag_cases.push((c.label.to_string(), c.sets.clone(), last.value));
        if c.label == "rosenbrock overdamped" {
            let mut v = c.sets.clone();
            v.push("brownian.enabled=false".into());
            diag_cases.push((format!("{}, no Brownian", c.label), v.clone(), last.value));
            v.push("vdw.enabled=false".into());
            diag_cases.push((
                format!("{}, no Brownian, no vdW", c.label),
                v.clone(),
                last.value,
            ));
            v.push("neighbors.displacement_fraction=1".into());
            v.push("neighbors.skin_fraction=0.8".into());
            diag_cases.push((
                format!("{}, no Brownian, no vdW, 4x rarer rebuilds", c.label),
                v,
                last.value,
            ));
        }
    }
    for (label, sets, value) in &diag_cases {
        let r = scene_for(n, &common, sets, "rtol", *value, 1)?;
        match adaptive_diagnostics(&r, label, t_diag) {
            Ok(d) => {
                progress(&format!(
                    "diagnostics {}: {} accepted, {} rejected",
                    d.label, d.accepted, d.rejected
                ));
                diags.push(d);
            }
            Err(e) => progress(&format!("diagnostics {label} failed: {e}")),
        }
    }

    // (b) scaling
    let (ns, steps): (Vec<usize>, u64) = if quick {
        (vec![200, 800], 20)
    } else {
        (vec![2000, 8000, 32000, 128000], 300)
    };
    let mut scaling: Vec<ScalingPoint> = Vec::new();
    for &m in &ns {
        let p = scaling_point(m, steps, &opts.sets)?;
        progress(&format!(
            "scaling N = {m}: {:.1} µs/step, {:.1} ns/particle-step",
            p.us_per_step, p.ns_per_particle_step
        ));
        scaling.push(p);
    }
    let (exponent, _, _) = loglog_fit(
        &scaling
            .iter()
            .map(|p| (p.n as f64, p.us_per_step))
            .collect::<Vec<_>>(),
    );

    // (e) neighbour lists
    let exact_steps = if quick { 200 } else { 3000 };
    let r_ex = scene_for(
        n,
        &common,
        &["solver.method=verlet".into()],
        "dt_s",
        DT_REF,
        1,
    )?;
    let exact = short_list_exactness(&r_ex, exact_steps)?;
    progress(&format!(
        "short-range list: {} missing of {} in-range pairs over {} steps",
        exact.missing, exact.in_range_pairs, exact.steps
    ));
    let (fractions, st_steps, every): (Vec<f64>, u64, u64) = if quick {
        (vec![0.25], 100, 10)
    } else {
        (vec![0.05, 0.1, 0.25, 0.5, 1.0], 2000, 20)
    };
    let mut stale: Vec<DelaunayStaleness> = Vec::new();
    for &fr in &fractions {
        let s = delaunay_staleness(&r_ex, fr, st_steps, every)?;
        progress(&format!(
            "Delaunay staleness at {fr}: mean {:.2e}, max {:.2e}",
            s.mean_differing_fraction, s.max_differing_fraction
        ));
        stale.push(s);
    }
    let _ = std::fs::remove_dir_all(&scratch);

    // outputs
    let figures = write_outputs(
        out,
        &reference_runs,
        &ladder_runs,
        &fastest_seeds,
        &scaling,
        &stale,
        &diags,
    )?;
    let ref_ps = n as f64 * ref1.steps as f64 / ref_wall;
    let ratio = ref_wall / fastest.wall_s.unwrap_or(ref_wall);
    let adaptive_best = ladder_runs
        .iter()
        .filter(|r| {
            r.matches == Some(true)
                && candidates(quick)
                    .iter()
                    .any(|c| c.adaptive && c.label == r.label)
        })
        .min_by(|a, b| {
            a.wall_s
                .unwrap_or(f64::MAX)
                .total_cmp(&b.wall_s.unwrap_or(f64::MAX))
        });
    let headline = json!({
        "n": n,
        "t_end_s": t_end,
        "threads": threads,
        "load_average_before": load_before,
        "load_average_after": load_average(),
        "reference": {
            "method": "verlet", "dynamics": "inertial", "dt_s": DT_REF,
            "wall_s": ref_wall, "steps": ref1.steps,
            "particle_steps_per_s": ref_ps,
            "vs_lammps": ref_ps / LAMMPS_PARTICLE_STEPS_PER_S,
            "seeds": reference.seeds,
            "iof_mean_sd": [reference.iof.0, reference.iof.1],
            "nbl_mean_sd": [reference.nbl.0, reference.nbl.1],
            "time_split_s": ref1.split,
        },
        "fastest": {
            "label": fastest.label, "knob": fastest.knob, "value": fastest.value,
            "wall_s": fastest.wall_s, "ratio_vs_reference": ratio,
            "seed_mean_iof": fs_iof.0, "seed_mean_nbl": fs_nbl.0,
            "seed_means_agree": seed_means_agree,
        },
        "best_adaptive": adaptive_best.map(|r| json!({
            "label": r.label, "rtol": r.value, "wall_s": r.wall_s,
            "ratio_vs_reference": ref_wall / r.wall_s.unwrap_or(f64::NAN),
        })),
        "scaling_exponent": exponent,
        "stiffest_pair_law_n_m": stiffest(&scene_for(n, &common, &[], "dt_s", DT_REF, 1)?).0,
        "scaling": scaling,
        "peak_memory_kb_after_methods": hwm_methods,
        "short_list_missing_pairs": exact.missing,
        "short_list_in_range_pairs": exact.in_range_pairs,
        "short_list_steps": exact.steps,
        "delaunay_staleness": stale,
        "figures": figures,
    });
    crate::output::summary::write_json(&out.join("summary.json"), &headline)?;
    write_report(
        out,
        &headline,
        &reference,
        &reference_runs,
        &ladder_runs,
        &fastest,
        &fastest_seeds,
        (fs_iof, fs_nbl, fs_wall, seed_means_agree),
        &scaling,
        exponent,
        &exact,
        &stale,
        &diags,
        quick,
    )?;
    Ok(headline)
}

fn run_row(r: &RunResult) -> Vec<String> {
    vec![
        format!("\"{}\"", r.label),
        r.knob.clone(),
        sci(r.value, 3),
        r.seed.to_string(),
        opt(r.wall_s, 4),
        r.steps.to_string(),
        r.accepted.to_string(),
        r.rejected.to_string(),
        r.f_evals.to_string(),
        r.jac_evals.to_string(),
        r.factorizations.to_string(),
        sci(r.h_median_s, 3),
        r.rebuilds.to_string(),
        format!("{:.4}", r.iof),
        format!("{:.4}", r.nbl),
        r.matches.map_or("-".into(), |m| m.to_string()),
        format!(
            "\"{}\"",
            r.error.clone().unwrap_or_default().replace('"', "'")
        ),
    ]
}

const RUN_HEADER: [&str; 17] = [
    "label",
    "knob",
    "value",
    "seed",
    "wall_s",
    "steps",
    "accepted",
    "rejected",
    "f_evals",
    "jac_evals",
    "factorizations",
    "h_median_s",
    "triangulations",
    "iof",
    "nbl",
    "matches",
    "error",
];

#[allow(clippy::too_many_arguments)]
fn write_outputs(
    out: &Path,
    reference: &[RunResult],
    ladder: &[RunResult],
    fastest_seeds: &[RunResult],
    scaling: &[ScalingPoint],
    stale: &[DelaunayStaleness],
    diags: &[AdaptiveDiagnostics],
) -> Result<Vec<String>> {
    let rows: Vec<Vec<String>> = reference
        .iter()
        .chain(ladder)
        .chain(fastest_seeds.iter().skip(1))
        .map(run_row)
        .collect();
    write_csv(&out.join("methods.csv"), &RUN_HEADER, &rows)?;
    let rows: Vec<Vec<String>> = scaling
        .iter()
        .map(|p| {
            vec![
                p.n.to_string(),
                p.steps.to_string(),
                p.pairs.to_string(),
                format!("{:.4}", p.setup_s),
                format!("{:.5}", p.wall_s),
                format!("{:.2}", p.us_per_step),
                format!("{:.2}", p.ns_per_particle_step),
                format!("{:.4e}", p.particle_steps_per_s),
                p.triangulations.to_string(),
                p.flip_repairs.to_string(),
                p.short_builds.to_string(),
                format!("{:.5}", p.forces_s),
                format!("{:.5}", p.rebuild_s),
                format!("{:.5}", p.noise_s),
                p.vm_hwm_kb.map_or("-".into(), |v| v.to_string()),
            ]
        })
        .collect();
    write_csv(
        &out.join("scaling.csv"),
        &[
            "n",
            "steps",
            "pairs",
            "setup_s",
            "wall_s",
            "us_per_step",
            "ns_per_particle_step",
            "particle_steps_per_s",
            "triangulations",
            "flip_repairs",
            "short_builds",
            "forces_s",
            "rebuild_s",
            "noise_s",
            "vm_hwm_kb",
        ],
        &rows,
    )?;
    let rows: Vec<Vec<String>> = stale
        .iter()
        .map(|s| {
            vec![
                s.displacement_fraction.to_string(),
                s.steps.to_string(),
                s.samples.to_string(),
                s.triangulations.to_string(),
                s.flip_repairs.to_string(),
                format!("{:.4e}", s.mean_differing_fraction),
                format!("{:.4e}", s.max_differing_fraction),
                format!("{:.4e}", s.mean_force_rel_error),
                format!("{:.4e}", s.max_force_rel_error),
            ]
        })
        .collect();
    write_csv(
        &out.join("delaunay_staleness.csv"),
        &[
            "displacement_fraction",
            "steps",
            "samples",
            "triangulations",
            "flip_repairs",
            "mean_differing_fraction",
            "max_differing_fraction",
            "mean_force_rel_error",
            "max_force_rel_error",
        ],
        &rows,
    )?;
    let mut rows = Vec::new();
    for d in diags {
        for (h, c) in &d.h_hist {
            rows.push(vec![
                format!("\"{}\"", d.label),
                sci(d.rtol, 2),
                sci(*h, 4),
                c.to_string(),
            ]);
        }
    }
    write_csv(
        &out.join("adaptive_step_histogram.csv"),
        &["label", "rtol", "h_bin_lo_s", "count"],
        &rows,
    )?;
    let mut figures = Vec::new();
    // scaling
    let pts = |g: fn(&ScalingPoint) -> f64| -> Vec<(f64, f64)> {
        scaling.iter().map(|p| (p.n as f64, g(p))).collect()
    };
    line_chart(
        &out.join("scaling.svg"),
        "Verlet step cost against N (clustered paper scene)",
        &Axis::log("particles N"),
        &Axis::log("ns per particle-step / µs per step"),
        &[
            Series::new("ns per particle-step", pts(|p| p.ns_per_particle_step)).with_markers(),
            Series::new("µs per step", pts(|p| p.us_per_step))
                .with_markers()
                .dashed(),
        ],
    )?;
    figures.push("scaling.svg".to_string());
    // observables against time: reference seeds and the chosen runs
    let chosen: Vec<&RunResult> = ladder.iter().filter(|r| r.matches == Some(true)).collect();
    for (col, name, file) in [
        (1usize, "IOF", "iof_methods.svg"),
        (2, "NBL", "nbl_methods.svg"),
    ] {
        let mut series = Vec::new();
        for r in reference.iter() {
            let pts: Vec<(f64, f64)> = r
                .series
                .iter()
                .map(|s| (s.0 * 1e6, if col == 1 { s.1 } else { s.2 }))
                .collect();
            let mut srs = Series::new(
                if r.seed == 1 {
                    "verlet 1e-10 (reference seeds)".to_string()
                } else {
                    String::new()
                },
                pts,
            );
            if r.seed != 1 {
                srs = srs.dashed();
            }
            series.push(srs);
        }
        for r in &chosen {
            let pts: Vec<(f64, f64)> = r
                .series
                .iter()
                .map(|s| (s.0 * 1e6, if col == 1 { s.1 } else { s.2 }))
                .collect();
            series.push(Series::new(
                format!("{} {}={:e}", r.label, r.knob, r.value),
                pts,
            ));
        }
        line_chart(
            &out.join(file),
            &format!("{name} against time: reference seeds and matching candidates"),
            &Axis::linear("t (µs)"),
            &Axis::linear(name),
            &series,
        )?;
        figures.push(file.to_string());
    }
    if !diags.is_empty() {
        let series: Vec<Series> = diags
            .iter()
            .map(|d| {
                Series::new(
                    format!("{} rtol {:e}", d.label, d.rtol),
                    d.h_hist.iter().map(|(h, c)| (*h, *c as f64)).collect(),
                )
                .with_markers()
            })
            .collect();
        line_chart(
            &out.join("adaptive_step_histogram.svg"),
            "Accepted step sizes of the adaptive solvers (early phase), 5 bins per decade",
            &Axis::log("h (s)"),
            &Axis::log("accepted steps"),
            &series,
        )?;
        figures.push("adaptive_step_histogram.svg".to_string());
    }
    if stale.len() > 1 {
        line_chart(
            &out.join("delaunay_staleness.svg"),
            "Stale capillary neighbours against the re-triangulation threshold",
            &Axis::log("neighbors.displacement_fraction (× R_min)"),
            &Axis::log("fraction of differing edges / relative force error"),
            &[
                Series::new(
                    "mean differing edge fraction",
                    stale
                        .iter()
                        .map(|s| (s.displacement_fraction, s.mean_differing_fraction))
                        .collect(),
                )
                .with_markers(),
                Series::new(
                    "max differing edge fraction",
                    stale
                        .iter()
                        .map(|s| (s.displacement_fraction, s.max_differing_fraction))
                        .collect(),
                )
                .with_markers()
                .dashed(),
                Series::new(
                    "mean relative capillary force error",
                    stale
                        .iter()
                        .map(|s| (s.displacement_fraction, s.mean_force_rel_error))
                        .collect(),
                )
                .with_markers(),
            ],
        )?;
        figures.push("delaunay_staleness.svg".to_string());
    }
    Ok(figures)
}

#[allow(clippy::too_many_arguments)]
fn write_report(
    out: &Path,
    h: &serde_json::Value,
    reference: &Reference,
    reference_runs: &[RunResult],
    ladder: &[RunResult],
    fastest: &RunResult,
    fastest_seeds: &[RunResult],
    fs: SeedCheck,
    scaling: &[ScalingPoint],
    exponent: f64,
    exact: &super::performance_neighbors::ShortExactness,
    stale: &[DelaunayStaleness],
    diags: &[AdaptiveDiagnostics],
    quick: bool,
) -> Result<()> {
    let mut rep =
        Report::new("Performance: cost of the paper scene, methods, scaling, neighbour lists");
    let n = h["n"].as_u64().unwrap_or(0);
    let ref_wall = h["reference"]["wall_s"].as_f64().unwrap_or(f64::NAN);
    let ref_ps = h["reference"]["particle_steps_per_s"]
        .as_f64()
        .unwrap_or(f64::NAN);
    let mut intro = String::new();
    let _ = write!(
        intro,
        "{}Measured in one run of `capfilm study performance` on {} rayon thread(s); load average \
         before/after: {} / {} (the machine is shared: wall times carry that load). The scene is \
         the paper's mono 100 nm system ({n} particles, coverage {}, Brownian on) to t = {} s.",
        if quick {
            "**Quick variant (CI): small N and short t; the numbers only show that the study runs.**\n\n"
        } else {
            ""
        },
        h["threads"],
        h["load_average_before"].as_str().unwrap_or("?"),
        h["load_average_after"].as_str().unwrap_or("?"),
        if quick { "0.2" } else { "0.05" },
        sci(h["t_end_s"].as_f64().unwrap_or(0.0), 2),
    );
    rep.para(&intro);
    rep.section("Headline");
    let best_ad = &h["best_adaptive"];
    let rows = vec![
        vec![
            "reference (verlet, inertial, Δt = 1e-10 s): wall".into(),
            format!(
                "{} s ({} steps, {} µs/step)",
                sci(ref_wall, 3),
                h["reference"]["steps"],
                sci(
                    1e6 * ref_wall / h["reference"]["steps"].as_f64().unwrap_or(1.0),
                    3
                )
            ),
        ],
        vec![
            "reference particle-steps/s vs LAMMPS (1.9e6)".into(),
            format!(
                "{} ({:.1}×)",
                sci(ref_ps, 3),
                ref_ps / LAMMPS_PARTICLE_STEPS_PER_S
            ),
        ],
        vec![
            "fastest at matching observables".into(),
            format!(
                "{} {} = {:e}: {} s, {:.1}× faster than the reference",
                fastest.label,
                fastest.knob,
                fastest.value,
                opt(fastest.wall_s, 3),
                ref_wall / fastest.wall_s.unwrap_or(f64::NAN)
            ),
        ],
        vec![
            "best adaptive at matching observables".into(),
            if best_ad.is_null() {
                "none matched".into()
            } else {
                format!(
                    "{} rtol = {:e}: {} s, {:.2}× the reference speed",
                    best_ad["label"].as_str().unwrap_or(""),
                    best_ad["rtol"].as_f64().unwrap_or(f64::NAN),
                    sci(best_ad["wall_s"].as_f64().unwrap_or(f64::NAN), 3),
                    best_ad["ratio_vs_reference"].as_f64().unwrap_or(f64::NAN)
                )
            },
        ],
        vec![
            "growth exponent of the Verlet step cost (µs/step ∝ N^p)".into(),
            format!(
                "p = {exponent:.3} over N = {}",
                scaling
                    .iter()
                    .map(|p| p.n.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ],
        vec![
            format!("peak memory (VmHWM) after the N = {n} runs / after the largest scaling N"),
            format!(
                "{} kB / {} kB",
                h["peak_memory_kb_after_methods"],
                scaling
                    .last()
                    .and_then(|p| p.vm_hwm_kb)
                    .map_or("-".into(), |v| v.to_string())
            ),
        ],
        vec![
            "short-range list: pairs missing against a fresh search, every step".into(),
            format!(
                "{} of {} over {} steps",
                exact.missing, exact.in_range_pairs, exact.steps
            ),
        ],
    ];
    rep.table(&["quantity", "value"], &rows);

    rep.section("(a) Methods at matching observables");
    rep.para(&format!(
        "Reference: velocity Verlet with the exact pairwise damping split, inertial, Δt = 1e-10 s, \
         seeds 1–{}: final IOF = {:.4} ± {:.4}, NBL = {:.4} ± {:.4} (mean ± sample sd over seeds). \
         A candidate **matches** when its final IOF and NBL (seed 1) both lie within mean ± 2 sd \
         (sd floored at 1e-3). Each candidate walks its ladder (step size or tolerance) from the \
         loosest and stops at the first match, or when a rung took more than 3× the reference \
         wall time (tighter rungs only cost more). Wall time is the whole `capfilm run` code path \
         (set-up, initial neighbour lists, steps, 100 outputs with structure analysis, final files). \
         A fixed step only counts as a result (a default candidate) with a margin below its \
         stability limit on the stiffest pair law k = max(k_p, vdW stiffness at the gap floor \
         A R_ij/(3 d_min³)) = {:.2} N/m: ωh ≤ {STABILITY_MARGIN} for Verlet (ω² = k/m_ij, limit 2), \
         λh ≤ {STABILITY_MARGIN} for Heun overdamped (λ = 2k/ζ, limit 2); rungs beyond it are run \
         and shown but the ladder goes on.",
        reference.seeds, reference.iof.0, reference.iof.1, reference.nbl.0, reference.nbl.1,
        h["stiffest_pair_law_n_m"].as_f64().unwrap_or(f64::NAN)
    ));
    let mut rows: Vec<Vec<String>> = Vec::new();
    for r in reference_runs.iter().chain(ladder) {
        rows.push(vec![
            r.label.clone(),
            format!("{} = {:e}", r.knob, r.value),
            r.seed.to_string(),
            opt(r.wall_s, 3),
            r.wall_s
                .map_or("-".into(), |w| format!("{:.2}", ref_wall / w)),
            r.accepted.to_string(),
            r.rejected.to_string(),
            r.f_evals.to_string(),
            sci(r.h_median_s, 2),
            r.stability.map_or("-".into(), |x| {
                format!("{x:.2}{}", if r.eligible { "" } else { " (no margin)" })
            }),
            format!("{:.4}", r.iof),
            format!("{:.4}", r.nbl),
            match (&r.error, r.matches) {
                (Some(e), _) => format!("failed: {}", e.chars().take(90).collect::<String>()),
                (None, Some(true)) => "yes".into(),
                (None, Some(false)) => "no".into(),
                _ => "-".into(),
            },
        ]);
    }
    rep.table(
        &[
            "method",
            "knob",
            "seed",
            "wall (s)",
            "speed-up",
            "accepted",
            "rejected",
            "f-evals",
            "median h (s)",
            "ωh or λh",
            "IOF",
            "NBL",
            "matches",
        ],
        &rows,
    );
    let (fi, fnb, fw, agree) = fs;
    rep.para(&format!(
        "Fastest matching: **{} with {} = {:e}**. Re-run on seeds 1–{}: IOF = {:.4} ± {:.4}, NBL = \
         {:.4} ± {:.4}, wall {:.2} ± {:.2} s; its seed means {} the reference seed means within 2 \
         standard errors of the difference.",
        fastest.label,
        fastest.knob,
        fastest.value,
        fastest_seeds.len(),
        fi.0, fi.1, fnb.0, fnb.1, fw.0, fw.1,
        if agree { "agree with" } else { "do NOT agree with" }
    ));
    rep.figure(
        "iof_methods.svg",
        "IOF against time: reference seeds (dashed: seeds 2–4) and the matching candidates",
    );
    rep.figure("nbl_methods.svg", "NBL against time");

    rep.section("(f) What limits the adaptive solvers");
    let mut rows = Vec::new();
    for d in diags {
        let rate = d.rejected as f64 / (d.accepted + d.rejected).max(1) as f64;
        rows.push(vec![
            d.label.clone(),
            sci(d.rtol, 2),
            d.accepted.to_string(),
            format!("{} ({:.0} %)", d.rejected, 100.0 * rate),
            sci(d.h_median_s, 2),
            format!("{:.1}", d.regime_changes_per_step),
            format!("{} / {}", d.kink_steps, d.kink_rejections),
            format!("{} / {}", d.rebuild_steps, d.rebuild_rejections),
            format!("{} / {}", d.rebuild_events, d.pattern_changes),
            sci(d.h_median_kink_s, 2),
            sci(d.h_median_smooth_s, 2),
        ]);
    }
    rep.para(&format!(
        "Each adaptive candidate (at the last tolerance its ladder tried) stepped from t = 0 to {} s \
         with a record per accepted step: the rejections before it; whether some short-range pair \
         changed regime during it (contact onset or release, the vdW gap floor, the lubrication \
         range — the kinks and jumps of the short-range laws); whether the neighbour lists were \
         rebuilt just before it.",
        sci(diags.first().map_or(0.0, |d| d.t_end_s), 2)
    ));
    rep.table(
        &[
            "method",
            "rtol",
            "accepted",
            "rejected",
            "median h (s)",
            "regime changes per step",
            "steps with a regime change / their rejections",
            "steps after a rebuild / their rejections",
            "rebuild events / Jacobian pattern changes",
            "median h, regime change (s)",
            "median h, smooth (s)",
        ],
        &rows,
    );
    rep.figure(
        "adaptive_step_histogram.svg",
        "Accepted step sizes of the adaptive solvers",
    );

    rep.section("(b) Scaling in N");
    rep.para(&format!(
        "Velocity Verlet (damping split), Δt = 1e-10 s, the paper scene at coverage 0.05 in a \
         partially aggregated configuration (hexagonal patches of 1–37 particles in contact, \
         `studies::performance_config`); {} steps each after the first, rebuilds included. Fit: \
         µs/step ∝ N^{exponent:.3} (N log N would give ≈ 1.1 over this range).",
        scaling.first().map_or(0, |p| p.steps)
    ));
    let rows: Vec<Vec<String>> = scaling
        .iter()
        .map(|p| {
            vec![
                p.n.to_string(),
                p.pairs.to_string(),
                format!("{:.1}", p.us_per_step),
                format!("{:.1}", p.ns_per_particle_step),
                sci(p.particle_steps_per_s, 3),
                format!(
                    "{:.1}",
                    p.particle_steps_per_s / LAMMPS_PARTICLE_STEPS_PER_S
                ),
                format!("{} ({} flips)", p.triangulations, p.flip_repairs),
                p.short_builds.to_string(),
                format!(
                    "{:.0} / {:.0} / {:.0}",
                    100.0 * p.forces_s / p.wall_s,
                    100.0 * p.rebuild_s / p.wall_s,
                    100.0 * p.noise_s / p.wall_s
                ),
                format!("{:.2}", p.setup_s),
                p.vm_hwm_kb.map_or("-".into(), |v| v.to_string()),
            ]
        })
        .collect();
    rep.table(
        &[
            "N",
            "pairs",
            "µs/step",
            "ns/particle-step",
            "particle-steps/s",
            "× LAMMPS",
            "triangulations",
            "short-list builds",
            "% forces / rebuild / noise",
            "set-up (s)",
            "VmHWM after (kB)",
        ],
        &rows,
    );
    rep.figure(
        "scaling.svg",
        "Cost per step and per particle-step against N",
    );

    rep.section("(c) Time split of the reference run (seed 1)");
    let split = &h["reference"]["time_split_s"];
    let mut rows = Vec::new();
    if let Some(m) = split.as_object() {
        for (k, v) in m {
            let s = v.as_f64().unwrap_or(0.0);
            rows.push(vec![
                k.clone(),
                format!("{s:.3}"),
                format!("{:.1}", 100.0 * s / ref_wall),
            ]);
        }
    }
    rep.table(&["part", "s", "% of wall"], &rows);
    rep.para(
        "`forces` is the conservative force pass (pair loop + scatter); \
         `linear_algebra_and_solver_overhead` is, for Verlet, the damping split (pair geometry, \
         exponentials, two colour-ordered sweeps) and the update loops; \
         `triangulation_and_pair_lists` the rebuilds (flip repairs, spade fallbacks, cell lists, \
         merged pair list and its constants); `noise` the 2N normal variates and kicks; \
         `output_and_analysis` the 100 structure analyses and the files.",
    );

    rep.section("(d) Peak memory");
    rep.para(&format!(
        "VmHWM of the study process (peak resident set since it started, so each figure bounds the \
         runs before it): {} kB after all N = {n} runs; after each scaling point see the table \
         above (the largest N dominates).",
        h["peak_memory_kb_after_methods"]
    ));

    rep.section("(e) Neighbour lists against a full rebuild");
    rep.para(&format!(
        "**Short-range pairs** (contact, vdW, lubrication): at every one of {} steps of the \
         reference scene from t = 0 (the most mobile phase), a fresh `pairs_within` without skin \
         found {} in-range pairs in total; **{} of them were missing** from the frozen list the \
         step used. The list carries {:.2}× the exact pairs (the skin) and was rebuilt {} times.",
        exact.steps, exact.in_range_pairs, exact.missing, exact.list_over_exact, exact.short_builds
    ));
    let rows: Vec<Vec<String>> = stale
        .iter()
        .map(|s| {
            vec![
                s.displacement_fraction.to_string(),
                format!("{} ({} by flips)", s.triangulations, s.flip_repairs),
                sci(s.mean_differing_fraction, 2),
                sci(s.max_differing_fraction, 2),
                sci(s.mean_force_rel_error, 2),
                sci(s.max_force_rel_error, 2),
            ]
        })
        .collect();
    rep.para(&format!(
        "**Capillary pairs** (screened Delaunay edges), re-triangulated after a move of \
         `displacement_fraction` × R_min: every {} steps of {} from t = 0, the frozen edges were \
         compared with a fresh screened triangulation. Differing fraction = (missing + extra) / \
         fresh edges; force error = RMS over particles of the capillary force difference over the \
         RMS capillary force.",
        stale.first().map_or(0, |s| s.steps / s.samples.max(1)),
        stale.first().map_or(0, |s| s.steps)
    ));
    rep.table(
        &[
            "displacement_fraction",
            "triangulations",
            "mean differing",
            "max differing",
            "mean force error",
            "max force error",
        ],
        &rows,
    );
    if stale.len() > 1 {
        rep.figure(
            "delaunay_staleness.svg",
            "Stale capillary neighbours against the threshold",
        );
    }
    rep.para(
        "A re-triangulation first repairs the previous triangulation by Lawson edge flips \
         (`neighbors/flips.rs`; the result is the Delaunay triangulation again, tested equal to \
         spade's) and falls back to a fresh spade triangulation when a triangle has inverted.",
    );
    rep.command(if quick {
        "capfilm study performance --quick"
    } else {
        "capfilm study performance"
    });
    rep.write(&out.join("REPORT.md"))
}
