//! The typed result of the LAMMPS side by side (`capfilm study performance
//! --lammps`, and part of every performance study): written as
//! `lammps.json`, rendered into `LAMMPS.md` by the template `LAMMPS.md.j2`
//! and shown in the performance REPORT.md (docs/DESIGN.md §13).

use crate::performance::floor::FloorTiming;
use crate::performance::limits::Limits;
use serde::Serialize;

/// Everything the side by side measured and LAMMPS.md shows. The keys up to
/// `floor` are those `lammps.json` and the `lammps` key of the performance
/// headline always had (a contract, docs/DESIGN.md §8).
#[derive(Clone, Debug, Serialize)]
pub struct LammpsResult {
    pub n: usize,
    pub steps: u64,
    pub dt_s: f64,
    pub rounds: usize,
    /// LAMMPS's version, None when it is not installed.
    pub lammps: Option<String>,
    /// Why LAMMPS was not found, when it was not.
    pub lammps_missing: Option<String>,
    pub lammps_wheel: String,
    pub capfilm: String,
    pub load_average_before: String,
    pub load_average_after: String,
    pub configs: Vec<Config>,
    /// capfilm / LAMMPS particle-steps/s at 1 thread / 1 rank, and at each
    /// one's best configuration (None without LAMMPS).
    pub capfilm_vs_lammps_1_1: Option<f64>,
    pub capfilm_vs_lammps_best: Option<f64>,
    pub capfilm_1_2_threads_bit_identical: bool,
    pub table_points: usize,
    pub cutoff_m: f64,
    pub floor: FloorCompare,
    /// The one-line headline (rendered from `headline.txt.j2`).
    pub headline: String,
    pub quick: bool,
    /// The named targets the report checks.
    pub limits: Limits,
    /// How to install LAMMPS (shown when it is missing).
    pub install_hint: String,
    /// The fastest configuration of each code.
    pub best_lammps_config: Option<String>,
    pub best_capfilm_config: Option<String>,
    /// LAMMPS's particle-steps/s and capfilm's µs/step at 1 rank / 1 thread.
    pub lammps_single_particle_steps_per_s: Option<f64>,
    pub capfilm_single_us_per_step: Option<f64>,
    /// The targets: ≥ LAMMPS_TARGET at 1/1, ahead at best, ≤ FLOOR_TARGET.
    pub single_met: bool,
    pub best_met: bool,
    pub floor_met: bool,
    /// Cores of the machine and the highest 1-minute load at a run's start;
    /// `overloaded` when the load exceeded the cores.
    pub cores: usize,
    pub max_load1: f64,
    pub overloaded: bool,
    pub anchor: Anchor,
}

impl LammpsResult {
    /// What `capfilm --json study performance --lammps` prints.
    pub fn summary_json(&self) -> capfilm::error::Result<serde_json::Value> {
        let h = serde_json::to_value(self).map_err(|e| {
            capfilm::error::Error::Input(format!("LAMMPS side by side as JSON: {e}"))
        })?;
        Ok(serde_json::json!({ "headline": self.headline, "lammps": h }))
    }
}

/// The scene as both codes ran it (`AnchorScene`).
#[derive(Clone, Debug, Serialize)]
pub struct Anchor {
    /// Box side (m), capfilm's placement seed, Δt and t_end (s).
    pub side_m: f64,
    pub seed: u64,
    pub dt_s: f64,
    pub t_end_s: f64,
    /// ζ = 6πμR (kg/s), temperature (K), C = 2πγQ² (N·m), spring (N/m),
    /// radius (m).
    pub zeta: f64,
    pub temperature_k: f64,
    pub c: f64,
    pub spring: f64,
    pub radius_m: f64,
    /// The 1/L cut-off (µm) and the table's inner bound over R.
    pub cutoff_um: f64,
    pub r_lo_over_r: f64,
    /// Outputs of the run (one per 1e-7 s).
    pub outputs: f64,
}

/// Medians of one configuration.
#[derive(Clone, Debug, Serialize)]
pub struct Config {
    pub code: String,
    pub config: String,
    pub ranks: usize,
    pub threads: usize,
    pub runs: usize,
    pub wall_s: Option<f64>,
    pub loop_s: Option<f64>,
    pub particle_steps_per_s: Option<f64>,
    pub us_per_step: Option<f64>,
}

/// The paper step (the scaling part's N = 2000 point: 300 Verlet steps on
/// the clustered configuration, rebuilds included) against the floor on
/// the same configuration, interleaved, medians. The floor's loops are
/// serial; the paper step is timed on one thread (`ratio`, the named
/// comparison) and on two (`ratio_2_threads`: the parallel line-of-sight
/// weight pass, bit-identical results).
#[derive(Clone, Debug, Serialize)]
pub struct FloorCompare {
    pub floor: FloorTiming,
    pub floor_total_us: Vec<f64>,
    pub paper_us_per_step: Vec<f64>,
    pub paper_us_median: f64,
    pub floor_us_median: f64,
    pub ratio: f64,
    pub paper_2_threads_us_per_step: Vec<f64>,
    pub paper_2_threads_us_median: f64,
    pub ratio_2_threads: f64,
}
