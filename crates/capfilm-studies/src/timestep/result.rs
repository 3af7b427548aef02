//! The typed result of `capfilm study timestep`: everything REPORT.md
//! shows, written as `timestep.json` beside the CSVs and rendered into
//! REPORT.md by the template `REPORT.md.j2` (docs/DESIGN.md §13).

use crate::timestep::limits as lim;
use crate::timestep::measure::Cmp;
use capfilm::ensemble::Stat;
use serde::Serialize;

/// The headline figures: the keys `capfilm --json study timestep` prints
/// (a contract, docs/DESIGN.md §8: add freely, rename nothing).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub headline: String,
    /// Wall time of this invocation (s).
    pub wall_time_s: f64,
    pub particles: usize,
    pub seeds: usize,
    pub t_end_s: f64,
    /// One line per setting and observable changed beyond the seed spread
    /// (rendered from `flag.txt.j2`; the numbers are in `flags`).
    pub flagged: Vec<String>,
    /// Comparisons made (for the flags expected by chance).
    pub comparisons: usize,
    pub expected_chance_flags: f64,
    #[serde(rename = "verlet_0.5_vs_1")]
    pub verlet_half_vs_1: Option<Pair>,
    #[serde(rename = "rosenbrock_1e-2_vs_verlet_1")]
    pub rosenbrock_vs_verlet: Option<Pair>,
    #[serde(rename = "overdamped_1e-2_vs_verlet_1")]
    pub overdamped_vs_verlet: Option<Pair>,
    /// The default method at its own tolerance against the paper's scheme.
    #[serde(rename = "default_vs_verlet_1")]
    pub default_vs_verlet: Option<Pair>,
    pub settings: Vec<SettingSummary>,
}

/// Two settings side by side (a, b): ensemble means and the z of their
/// difference.
#[derive(Clone, Debug, Serialize)]
pub struct Pair {
    pub iof_end: [f64; 2],
    pub iof_end_sd: [f64; 2],
    pub z_iof_end: f64,
    pub nbl_end: [f64; 2],
    pub z_nbl_end: f64,
    pub z_iof_mid: f64,
    pub z_nbl_mid: f64,
}

/// A setting in the headline figures.
#[derive(Clone, Debug, Serialize)]
pub struct SettingSummary {
    pub name: String,
    pub family: String,
    /// Mean wall time per run (s).
    pub wall_s: f64,
    pub iof_end: Stat,
    pub nbl_end: Stat,
    pub iof_start: Stat,
    pub nbl_start: Stat,
}

/// The whole result.
#[derive(Clone, Debug, Serialize)]
pub struct TimestepResult {
    #[serde(flatten)]
    pub summary: Summary,
    pub quick: bool,
    /// The command that regenerates the study.
    pub command: String,
    /// The named limits and thresholds the study used.
    pub limits: Limits,
    /// rayon threads of this invocation.
    pub threads: usize,
    /// `--set` overrides of the user, joined by spaces (empty without).
    pub user_sets: String,
    /// Runs made, of them read back with `--reuse`, and the sum of their own
    /// wall times (s).
    pub runs: usize,
    pub reused: usize,
    pub wall_runs_sum_s: f64,
    /// Degrees of freedom ≈ 2(K − 1) of z between two ensembles, and
    /// P(z > Z_RESOLVED) under equal distributions.
    pub df: f64,
    pub p_chance: f64,
    /// Label of the global reference (the first setting).
    pub reference: String,
    /// Observable names, in the order of `SettingRow::obs`.
    pub observables: Vec<String>,
    pub table: Vec<SettingRow>,
    /// The flags of `flagged`, as numbers.
    pub flags: Vec<Flag>,
    /// Some flag is on an overdamped setting (a difference of the model).
    pub overdamped_flagged: bool,
    /// The reproduction protocol (overdamped, rosenbrock rtol 1e-2) and the
    /// inertial model at its tolerance, against the global reference.
    pub protocol_overdamped: Option<Protocol>,
    pub protocol_inertial: Option<Protocol>,
    /// The default method at its own tolerance against the global reference.
    pub protocol_default: Option<Protocol>,
}

impl TimestepResult {
    /// The headline figures as JSON (what `capfilm --json study timestep` prints).
    pub fn summary_json(&self) -> capfilm::error::Result<serde_json::Value> {
        serde_json::to_value(&self.summary)
            .map_err(|e| capfilm::error::Error::Input(format!("timestep summary as JSON: {e}")))
    }
}

/// The named constants (`timestep::limits`) as values for the template.
#[derive(Clone, Debug, Serialize)]
pub struct Limits {
    pub z_resolved: f64,
    pub z_agree: f64,
    pub iof_start_max: f64,
    pub iof_end_min: f64,
    pub nbl_start_min: f64,
    pub nbl_drop_min: f64,
}

impl Limits {
    pub fn new() -> Self {
        Limits {
            z_resolved: lim::Z_RESOLVED,
            z_agree: lim::Z_AGREE,
            iof_start_max: lim::IOF_START_MAX,
            iof_end_min: lim::IOF_END_MIN,
            nbl_start_min: lim::NBL_START_MIN,
            nbl_drop_min: lim::NBL_DROP_MIN,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self::new()
    }
}

/// One setting of the report's table (and of `summary.csv`).
#[derive(Clone, Debug, Serialize)]
pub struct SettingRow {
    pub name: String,
    pub family: String,
    pub label: String,
    /// Means over seeds: wall time per run (s), steps, f-evaluations.
    pub wall_s: f64,
    pub steps: f64,
    pub f_evals: f64,
    /// In `observables` order.
    pub obs: Vec<ObsRow>,
}

/// One observable of one setting: its statistics over seeds and its
/// comparison with the family's finest setting and with the global reference.
#[derive(Clone, Debug, Serialize)]
pub struct ObsRow {
    pub mean: f64,
    pub sd: f64,
    pub family: Cmp,
    pub global: Cmp,
}

/// A setting and observable changed beyond the seed spread.
#[derive(Clone, Debug, Serialize)]
pub struct Flag {
    pub setting: String,
    pub family: String,
    pub observable: String,
    pub global: Cmp,
    pub family_cmp: Cmp,
}

/// A setting of the reproduction protocol against the global reference.
#[derive(Clone, Debug, Serialize)]
pub struct Protocol {
    pub iof_end: Cmp,
    pub nbl_end: Cmp,
    /// Reference wall time over this setting's (how many times faster).
    pub speedup: f64,
    pub wall_s: f64,
    pub wall_reference_s: f64,
}
