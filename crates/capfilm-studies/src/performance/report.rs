//! The report of `capfilm study performance`: the typed result assembled
//! from the measurements, written as `performance.json` (and its headline
//! figures as `summary.json`) and rendered into REPORT.md from the template
//! `REPORT.md.j2` (the prose lives there, not here).

use crate::performance::lammps::result::LammpsResult;
use crate::performance::limits::{
    Limits, ADAPTIVE_TARGET, DT_REF, FLOOR_TARGET, MAIN_JOB_TARGET_S, STEEPER_THAN_NLOGN,
};
use crate::performance::methods::{AdaptiveDiagnostics, Reference, RunResult};
use crate::performance::neighbors::{DelaunayStaleness, ShortExactness};
use crate::performance::result::{
    AdaptiveTarget, BestAdaptive, DiagRow, Fastest, MethodRow, PerformanceResult, ReferenceSummary,
    ScalingRow, SplitRow, Steeper, Summary, Targets,
};
use crate::performance::scaling::ScalingPoint;
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use std::collections::BTreeMap;
use std::path::Path;

/// The report's template (Markdown with MiniJinja tags).
pub const TEMPLATE: &str = include_str!("REPORT.md.j2");

/// The study's set-up: particles, end time, coverage, threads, and the load
/// average before and after.
pub(super) struct Setup {
    pub n: usize,
    pub t_end_s: f64,
    pub coverage: f64,
    pub threads: usize,
    pub quick: bool,
    pub load_before: String,
    pub load_after: String,
}

/// (mean, sd) of IOF, NBL and wall time of the fastest method over its
/// seeds, and whether its seed means agree with the reference's.
pub(super) type SeedCheck = ((f64, f64), (f64, f64), (f64, f64), bool);

/// Everything the study measured.
pub(super) struct Inputs<'a> {
    pub reference: &'a Reference,
    pub reference_runs: &'a [RunResult],
    /// Median wall time over the reference seeds (s).
    pub ref_wall: f64,
    pub ladder: &'a [RunResult],
    pub fastest: &'a RunResult,
    pub fastest_seeds: &'a [RunResult],
    pub fs: SeedCheck,
    pub best_adaptive: Option<&'a RunResult>,
    pub diags: &'a [AdaptiveDiagnostics],
    pub scaling: &'a [ScalingPoint],
    pub exponent: f64,
    pub stiffest: f64,
    pub hwm_methods: Option<u64>,
    pub exact: &'a ShortExactness,
    pub stale: &'a [DelaunayStaleness],
    pub figures: Vec<String>,
    pub lammps: LammpsResult,
}

fn adaptive_target(
    i: &Inputs,
    best: Option<&BestAdaptive>,
    ref_steps: f64,
) -> Option<AdaptiveTarget> {
    let best = best?;
    let b = i
        .ladder
        .iter()
        .find(|r| r.seed == 1 && r.label == best.label && r.value == best.rtol)?;
    let bw = b.wall_s?;
    // multirate: macro attempts (its inner rejections apart)
    let rejected = b.macro_rejected.unwrap_or(b.rejected);
    let attempts = (b.accepted + rejected).max(1) as f64;
    let inner_rejected_pct = b.macro_rejected.zip(b.inner_steps).map(|(m, inner)| {
        let r = b.rejected.saturating_sub(m);
        100.0 * r as f64 / (inner + r).max(1) as f64
    });
    Some(AdaptiveTarget {
        label: b.label.clone(),
        rtol: b.value,
        speedup: i.ref_wall / bw,
        h_median_s: b.h_median_s,
        h_over_paper_dt: b.h_median_s / DT_REF,
        cost_per_attempt: (bw / attempts) / (i.ref_wall / ref_steps),
        f_evals_per_attempt: b.f_evals as f64 / attempts,
        factorizations: b.factorizations,
        rejected_pct: 100.0 * rejected as f64 / attempts,
        inner_rejected_pct,
        regime_changes: i
            .diags
            .iter()
            .map(|d| (d.label.clone(), d.regime_changes_per_step))
            .collect(),
    })
}

/// The typed result of the study from its measurements.
pub(super) fn result(s: Setup, i: Inputs) -> Result<PerformanceResult> {
    let ref1 = i
        .reference_runs
        .first()
        .ok_or_else(|| Error::Solver("performance study: no reference run".into()))?;
    let ref_wall = i.ref_wall;
    let fastest = i.fastest;
    let (fs_iof, fs_nbl, fs_wall, seed_means_agree) = i.fs;
    let best_adaptive = i.best_adaptive.map(|r| BestAdaptive {
        label: r.label.clone(),
        rtol: r.value,
        wall_s: r.wall_s,
        ratio_vs_reference: ref_wall / r.wall_s.unwrap_or(f64::NAN),
    });
    let ref_steps = (ref1.accepted + ref1.rejected).max(1) as f64;
    let adaptive = adaptive_target(&i, best_adaptive.as_ref(), ref_steps);
    let lammps_ps = i.lammps.lammps_single_particle_steps_per_s;
    let methods = i
        .reference_runs
        .iter()
        .chain(i.ladder)
        .map(|r| MethodRow {
            run: r.clone(),
            speedup: r.wall_s.map(|w| ref_wall / w),
            error_short: r.error.as_ref().map(|e| e.chars().take(90).collect()),
        })
        .collect();
    let diagnostics = i
        .diags
        .iter()
        .map(|d| DiagRow {
            diag: d.clone(),
            rejected_rate: d.rejected as f64 / (d.accepted + d.rejected).max(1) as f64,
        })
        .collect();
    let scaling_rows = i
        .scaling
        .iter()
        .map(|p| ScalingRow {
            point: p.clone(),
            x_lammps: lammps_ps.map(|l| p.particle_steps_per_s / l),
            pct_forces: 100.0 * p.forces_s / p.wall_s,
            pct_rebuild: 100.0 * p.rebuild_s / p.wall_s,
            pct_noise: 100.0 * p.noise_s / p.wall_s,
        })
        .collect();
    let steeper = match (i.scaling.first(), i.scaling.last()) {
        (Some(a), Some(b)) if i.exponent > STEEPER_THAN_NLOGN => Some(Steeper {
            growth: b.ns_per_particle_step / a.ns_per_particle_step,
            n_from: a.n,
            n_to: b.n,
        }),
        _ => None,
    };
    let time_split_s: Option<BTreeMap<String, f64>> = serde_json::from_value(ref1.split.clone())
        .map_err(|e| {
            Error::Input(format!(
                "performance study: the reference's time split: {e}"
            ))
        })?;
    let seed1_wall = ref1.wall_s.unwrap_or(ref_wall);
    let time_split = time_split_s
        .iter()
        .flatten()
        .map(|(k, &v)| SplitRow {
            part: k.clone(),
            s: v,
            pct: 100.0 * v / seed1_wall,
        })
        .collect();
    let summary = Summary {
        n: s.n,
        t_end_s: s.t_end_s,
        threads: s.threads,
        load_average_before: s.load_before,
        load_average_after: s.load_after,
        reference: ReferenceSummary {
            method: "verlet".into(),
            dynamics: "inertial".into(),
            dt_s: DT_REF,
            wall_s: ref_wall,
            steps: ref1.steps,
            particle_steps_per_s: s.n as f64 * ref1.steps as f64 / ref_wall,
            vs_lammps: i.lammps.capfilm_vs_lammps_1_1,
            seeds: i.reference.seeds,
            iof_mean_sd: [i.reference.iof.0, i.reference.iof.1],
            nbl_mean_sd: [i.reference.nbl.0, i.reference.nbl.1],
            time_split_s,
        },
        fastest: Fastest {
            label: fastest.label.clone(),
            knob: fastest.knob.clone(),
            value: fastest.value,
            wall_s: fastest.wall_s,
            ratio_vs_reference: ref_wall / fastest.wall_s.unwrap_or(ref_wall),
            seed_mean_iof: fs_iof.0,
            seed_mean_nbl: fs_nbl.0,
            seed_means_agree,
        },
        best_adaptive,
        scaling_exponent: i.exponent,
        stiffest_pair_law_n_m: i.stiffest,
        scaling: i.scaling.to_vec(),
        peak_memory_kb_after_methods: i.hwm_methods,
        short_list_missing_pairs: i.exact.missing,
        short_list_in_range_pairs: i.exact.in_range_pairs,
        short_list_steps: i.exact.steps,
        delaunay_staleness: i.stale.to_vec(),
        figures: i.figures,
        lammps: i.lammps,
    };
    Ok(PerformanceResult {
        quick: s.quick,
        command: format!(
            "capfilm study performance{}",
            if s.quick { " --quick" } else { "" }
        ),
        limits: Limits::new(),
        coverage: s.coverage,
        ref_us_per_step: 1e6 * ref_wall / ref1.steps as f64,
        ref_us_per_attempt: 1e6 * ref_wall / ref_steps,
        fastest_speedup: ref_wall / fastest.wall_s.unwrap_or(f64::NAN),
        fastest_is_verlet_dt: fastest.knob == "dt_s" && fastest.label == "verlet inertial",
        targets: Targets {
            floor_met: summary.lammps.floor.ratio <= FLOOR_TARGET,
            adaptive_met: adaptive
                .as_ref()
                .is_some_and(|a| a.speedup >= ADAPTIVE_TARGET),
            main_job_met: ref_wall < MAIN_JOB_TARGET_S,
        },
        adaptive,
        reference_iof: i.reference.iof,
        reference_nbl: i.reference.nbl,
        methods,
        fastest_seeds: i.fastest_seeds.len(),
        fastest_iof: fs_iof,
        fastest_nbl: fs_nbl,
        fastest_wall_s: fs_wall,
        diag_t_end_s: i.diags.first().map_or(0.0, |d| d.t_end_s),
        diagnostics,
        scaling_steps: i.scaling.first().map_or(0, |p| p.steps),
        scaling_rows,
        steeper,
        time_split,
        list_over_exact: i.exact.list_over_exact,
        short_builds: i.exact.short_builds,
        stale_every: i.stale.first().map_or(0, |s| s.steps / s.samples.max(1)),
        stale_steps: i.stale.first().map_or(0, |s| s.steps),
        summary,
    })
}

/// Write `summary.json` (the headline figures), `performance.json` (the
/// whole result) and REPORT.md (rendered from [`TEMPLATE`]) into `out`.
pub(super) fn write(out: &Path, res: &PerformanceResult) -> Result<()> {
    capfilm::output::summary::write_json(&out.join("summary.json"), &res.summary_json()?)?;
    let text = serde_json::to_string_pretty(res)
        .map_err(|e| Error::Input(format!("performance result as JSON: {e}")))?;
    write_atomic(
        &out.join("performance.json"),
        format!("{text}\n").as_bytes(),
    )?;
    let md = crate::template::render("REPORT.md.j2", TEMPLATE, res)?;
    write_atomic(&out.join("REPORT.md"), md.as_bytes())
}
