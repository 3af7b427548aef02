//! `capfilm study performance`: what the paper scene costs, with which
//! method it is cheapest at matching accuracy, how the cost grows with N,
//! where the time goes, how much memory it takes, and whether the neighbour
//! lists the rebuild policy uses are the ones a full rebuild would give.
//! Writes `REPORT.md`, CSVs and SVGs (default `validation/performance/`).
//!
//! Parts: (a) methods at matching observables (`methods`),
//! (b) scaling in N (`scaling`), (c) the time split of the
//! reference run, (d) peak memory, (e) neighbour-list exactness and
//! staleness (`neighbors`), (f) what limits the adaptive
//! solvers. Wall times are measured in this process, one run after another;
//! on a shared machine they carry the load of the moment (stated in the
//! report with the load average). The CSVs and figures are written by
//! `outputs`; the typed result (`result`, written as `performance.json`,
//! its headline figures as `summary.json`) is assembled by `report` and
//! rendered into REPORT.md from `REPORT.md.j2` (docs/DESIGN.md §13); the
//! targets and thresholds are in `limits`.

pub mod defaults;
pub mod floor;
pub mod lammps;
pub mod limits;
pub mod load;
pub mod methods;
pub mod neighbors;
pub mod outputs;
pub mod report;
pub mod result;
pub mod scaling;
pub mod step_limits;
pub mod targets;

pub use result::PerformanceResult;

use crate::performance::limits::{DT_REF, GIVE_UP, SD_FLOOR, SEED_AGREE_SES};
use crate::performance::load::load_average;
use crate::performance::methods::{
    adaptive_diagnostics, candidates, scene_for, timed_run, walk_ladder, AdaptiveDiagnostics,
    Reference, RunResult,
};
use crate::performance::neighbors::{delaunay_staleness, short_list_exactness, DelaunayStaleness};
use crate::performance::outputs::{opt, write_outputs};
use crate::performance::report::{Inputs, Setup};
use crate::performance::scaling::{scaling_point, vm_hwm_kb, ScalingPoint};
use crate::report::loglog_fit;
use crate::StudyOptions;
use capfilm::ensemble::mean_sd;
use capfilm::error::{Error, Result};
use std::path::Path;

/// Seeds of the reference run (and of the fastest method's validation).
pub const REFERENCE_SEEDS: u64 = 4;

fn progress(msg: &str) {
    eprintln!("study performance: {msg}");
}

/// Run the study into `out`; returns its typed result.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<PerformanceResult> {
    let quick = opts.quick;
    let load_before = load_average();
    let threads = rayon::current_num_threads();
    let (n, t_end, interval) = if quick {
        (60usize, 1e-7, 1e-8)
    } else {
        (2000usize, 1e-5, 1e-7)
    };
    let seeds = REFERENCE_SEEDS;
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
    // the median over the reference seeds: the machine is shared, and one
    // run's wall time can be 1.6× another's at identical work
    let ref_wall = {
        let mut w: Vec<f64> = reference_runs.iter().filter_map(|r| r.wall_s).collect();
        if w.is_empty() {
            reference.wall_s.0
        } else {
            capfilm::ensemble::median(&mut w)
        }
    };
    // a rung GIVE_UP× slower than the reference cannot win: tighter rungs are skipped
    let give_up = GIVE_UP * ref_wall;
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
    // seed means agree within SEED_AGREE_SES standard errors of their difference
    let k = fs_ok.len().max(1) as f64;
    let se =
        |a: (f64, f64), b: (f64, f64)| (a.1 * a.1 / reference.seeds as f64 + b.1 * b.1 / k).sqrt();
    let seed_means_agree = (fs_iof.0 - reference.iof.0).abs()
        <= SEED_AGREE_SES * se(reference.iof, fs_iof).max(SD_FLOOR)
        && (fs_nbl.0 - reference.nbl.0).abs()
            <= SEED_AGREE_SES * se(reference.nbl, fs_nbl).max(SD_FLOOR);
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
    // LAMMPS side by side and the per-step floor, in this run (LAMMPS.md)
    let side = crate::performance::lammps::side_by_side::measure(out, opts)?;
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
    let stiffest_k =
        capfilm::setup::stiffest_pair_law(&scene_for(n, &common, &[], "dt_s", DT_REF, 1)?).0;
    let res = report::result(
        Setup {
            n,
            t_end_s: t_end,
            coverage: if quick { 0.2 } else { 0.05 },
            threads,
            quick,
            load_before,
            load_after: load_average(),
        },
        Inputs {
            reference: &reference,
            reference_runs: &reference_runs,
            ref_wall,
            ladder: &ladder_runs,
            fastest: &fastest,
            fastest_seeds: &fastest_seeds,
            fs: (fs_iof, fs_nbl, fs_wall, seed_means_agree),
            best_adaptive: adaptive_best,
            diags: &diags,
            scaling: &scaling,
            exponent,
            stiffest: stiffest_k,
            hwm_methods,
            exact: &exact,
            stale: &stale,
            figures,
            lammps: side,
        },
    )?;
    report::write(out, &res)?;
    Ok(res)
}
