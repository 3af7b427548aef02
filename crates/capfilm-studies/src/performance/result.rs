//! The typed result of `capfilm study performance`: everything REPORT.md
//! shows, written as `performance.json` beside the CSVs (its headline
//! figures, [`Summary`], as `summary.json`) and rendered into REPORT.md by
//! the template `REPORT.md.j2` (docs/DESIGN.md §13).

use crate::performance::lammps::result::LammpsResult;
use crate::performance::limits::Limits;
use crate::performance::methods::{AdaptiveDiagnostics, RunResult};
use crate::performance::neighbors::DelaunayStaleness;
use crate::performance::scaling::ScalingPoint;
use serde::Serialize;
use std::collections::BTreeMap;

/// The headline figures: the keys `capfilm --json study performance` prints
/// and `summary.json` holds (a contract, docs/DESIGN.md §8: add freely,
/// rename nothing; `scripts/check-outputs.sh` compares them key for key).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub n: usize,
    pub t_end_s: f64,
    pub threads: usize,
    pub load_average_before: String,
    pub load_average_after: String,
    pub reference: ReferenceSummary,
    pub fastest: Fastest,
    pub best_adaptive: Option<BestAdaptive>,
    pub scaling_exponent: f64,
    pub stiffest_pair_law_n_m: f64,
    pub scaling: Vec<ScalingPoint>,
    pub peak_memory_kb_after_methods: Option<u64>,
    pub short_list_missing_pairs: u64,
    pub short_list_in_range_pairs: u64,
    pub short_list_steps: u64,
    pub delaunay_staleness: Vec<DelaunayStaleness>,
    pub figures: Vec<String>,
    pub lammps: LammpsResult,
}

/// The reference run (Verlet, inertial, the paper's Δt).
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceSummary {
    pub method: String,
    pub dynamics: String,
    pub dt_s: f64,
    /// Median wall time over the reference seeds (s).
    pub wall_s: f64,
    pub steps: u64,
    pub particle_steps_per_s: f64,
    /// capfilm / LAMMPS at 1 thread / 1 rank, side by side in this run.
    pub vs_lammps: Option<f64>,
    pub seeds: usize,
    pub iof_mean_sd: [f64; 2],
    pub nbl_mean_sd: [f64; 2],
    /// Wall time split of seed 1 (s), by part (null when it failed).
    pub time_split_s: Option<BTreeMap<String, f64>>,
}

/// The fastest method at matching observables.
#[derive(Clone, Debug, Serialize)]
pub struct Fastest {
    pub label: String,
    pub knob: String,
    pub value: f64,
    pub wall_s: Option<f64>,
    pub ratio_vs_reference: f64,
    pub seed_mean_iof: f64,
    pub seed_mean_nbl: f64,
    pub seed_means_agree: bool,
}

/// The fastest adaptive method at matching observables.
#[derive(Clone, Debug, Serialize)]
pub struct BestAdaptive {
    pub label: String,
    pub rtol: f64,
    pub wall_s: Option<f64>,
    pub ratio_vs_reference: f64,
}

/// The whole result.
#[derive(Clone, Debug, Serialize)]
pub struct PerformanceResult {
    #[serde(flatten)]
    pub summary: Summary,
    pub quick: bool,
    /// The command that regenerates the study.
    pub command: String,
    /// The named targets, limits and thresholds the study used.
    pub limits: Limits,
    /// Coverage of the scene.
    pub coverage: f64,
    /// The reference's cost per step (µs), over its steps and over its
    /// attempted steps (accepted + rejected, at least 1).
    pub ref_us_per_step: f64,
    pub ref_us_per_attempt: f64,
    /// Reference wall time over the fastest method's (∞ or NaN when it failed).
    pub fastest_speedup: f64,
    /// The fastest method is Verlet with a larger Δt (the main job's tip).
    pub fastest_is_verlet_dt: bool,
    pub targets: Targets,
    /// The adaptive target's details (None when no adaptive run matched).
    pub adaptive: Option<AdaptiveTarget>,
    /// Part (a): the reference runs and every rung of the ladders.
    pub reference_iof: (f64, f64),
    pub reference_nbl: (f64, f64),
    pub methods: Vec<MethodRow>,
    /// The fastest method re-run on every seed: seeds run, (mean, sd) of
    /// IOF, NBL and wall time (s).
    pub fastest_seeds: usize,
    pub fastest_iof: (f64, f64),
    pub fastest_nbl: (f64, f64),
    pub fastest_wall_s: (f64, f64),
    /// Part (f): diagnostics of the adaptive solvers to `diag_t_end_s`.
    pub diag_t_end_s: f64,
    pub diagnostics: Vec<DiagRow>,
    /// Part (b): steps per scaling point, its rows, and the growth beyond
    /// N log N when the exponent exceeds `STEEPER_THAN_NLOGN`.
    pub scaling_steps: u64,
    pub scaling_rows: Vec<ScalingRow>,
    pub steeper: Option<Steeper>,
    /// Part (c): the time split of seed 1.
    pub time_split: Vec<SplitRow>,
    /// Part (e): the short-range list and the staleness sweep.
    pub list_over_exact: f64,
    pub short_builds: u64,
    /// Staleness sampled every `stale_every` of `stale_steps` steps.
    pub stale_every: u64,
    pub stale_steps: u64,
}

impl PerformanceResult {
    /// The headline figures as JSON (what `capfilm --json study performance`
    /// prints and `summary.json` holds), keys sorted.
    pub fn summary_json(&self) -> capfilm::error::Result<serde_json::Value> {
        serde_json::to_value(&self.summary)
            .map_err(|e| capfilm::error::Error::Input(format!("performance summary as JSON: {e}")))
    }
}

/// Which targets the run met (the LAMMPS ones are in `lammps`).
#[derive(Clone, Debug, Serialize)]
pub struct Targets {
    pub floor_met: bool,
    pub adaptive_met: bool,
    pub main_job_met: bool,
}

/// The best adaptive run against Verlet at the paper's Δt.
#[derive(Clone, Debug, Serialize)]
pub struct AdaptiveTarget {
    pub label: String,
    pub rtol: f64,
    /// Reference wall time over this run's.
    pub speedup: f64,
    pub h_median_s: f64,
    /// Median accepted step over the paper's Δt.
    pub h_over_paper_dt: f64,
    /// Cost of one attempted step over one Verlet step.
    pub cost_per_attempt: f64,
    pub f_evals_per_attempt: f64,
    pub factorizations: u64,
    /// Rejected attempts, percent (multirate: macro attempts).
    pub rejected_pct: f64,
    /// Multirate: rejected inner attempts, percent of its inner attempts.
    pub inner_rejected_pct: Option<f64>,
    /// Pairs changing regime per accepted step, per diagnosed candidate.
    pub regime_changes: Vec<(String, f64)>,
}

/// One run of part (a).
#[derive(Clone, Debug, Serialize)]
pub struct MethodRow {
    #[serde(flatten)]
    pub run: RunResult,
    /// Reference wall time over this run's (None when it failed).
    pub speedup: Option<f64>,
    /// The error's first 90 characters.
    pub error_short: Option<String>,
}

/// One diagnosed adaptive candidate of part (f).
#[derive(Clone, Debug, Serialize)]
pub struct DiagRow {
    #[serde(flatten)]
    pub diag: AdaptiveDiagnostics,
    /// Rejected / (accepted + rejected).
    pub rejected_rate: f64,
}

/// One scaling point of part (b).
#[derive(Clone, Debug, Serialize)]
pub struct ScalingRow {
    #[serde(flatten)]
    pub point: ScalingPoint,
    /// Particle-steps/s over LAMMPS's (1 rank, at the side-by-side N).
    pub x_lammps: Option<f64>,
    /// Forces, rebuild and noise, percent of the wall time.
    pub pct_forces: f64,
    pub pct_rebuild: f64,
    pub pct_noise: f64,
}

/// The growth of the cost per particle-step over the scaling range.
#[derive(Clone, Debug, Serialize)]
pub struct Steeper {
    pub growth: f64,
    pub n_from: usize,
    pub n_to: usize,
}

/// One part of the reference's time split.
#[derive(Clone, Debug, Serialize)]
pub struct SplitRow {
    pub part: String,
    pub s: f64,
    /// Percent of seed 1's wall time.
    pub pct: f64,
}
