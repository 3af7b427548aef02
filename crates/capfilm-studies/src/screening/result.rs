//! The screening study's typed result (written as `screening.json`,
//! rendered into `REPORT.md` by `REPORT.md.j2`).

use super::limits::Limits;
use capfilm::ensemble::Stat;
use serde::Serialize;

/// One seed of one rule.
#[derive(Clone, Debug, Serialize)]
pub struct SeedResult {
    pub seed: u64,
    /// Reached the end time.
    pub completed: bool,
    /// Neither run nor found (a `--variant` selection left it out).
    pub not_run: bool,
    /// The run's error when it stopped early.
    pub error: Option<String>,
    /// Last output time reached, s.
    pub t_reached_s: f64,
    pub iof: f64,
    pub nbl: f64,
    pub clusters: f64,
    pub largest_cluster: f64,
    /// Local |ψ6| of the final structure (completed runs).
    pub psi6_local: Option<f64>,
    /// Particles with exactly two bonds in clusters of ≥ 3, over N
    /// (completed runs).
    pub chain_fraction: Option<f64>,
    /// Largest contact overlap over the smaller radius (completed runs).
    pub max_overlap: Option<f64>,
    pub wall_s: f64,
}

/// The ensemble of one rule.
#[derive(Clone, Debug, Serialize)]
pub struct RuleResult {
    pub name: String,
    pub label: String,
    /// The rule's `--set` overrides.
    pub sets: Vec<String>,
    /// Rank of closeness to the paper's words (0 closest).
    pub words_rank: usize,
    pub seeds: Vec<SeedResult>,
    /// Every seed reached the end time.
    pub completed: bool,
    /// No seed was run (or found).
    pub not_run: bool,
    /// Ensemble statistics at the last output (completed rules).
    pub iof: Stat,
    pub nbl: Stat,
    /// Standard error of the mean final IOF.
    pub iof_se: f64,
    pub clusters: Stat,
    pub largest_cluster: Stat,
    pub psi6_local: Stat,
    pub chain_fraction: Stat,
    /// Largest overlap over the smaller radius, over the completed seeds.
    pub max_overlap: Option<f64>,
    /// Some completed seed's largest overlap exceeds the collapse limit.
    pub collapsed: bool,
    /// g(r) contact peak of the final structures (in mean diameters) and
    /// its height (completed rules).
    pub rdf_peak_pos: Option<Stat>,
    pub rdf_peak_height: Option<Stat>,
    /// First output time at which mean IOF ≥ and mean NBL ≤ the
    /// thresholds (over the seeds that reached it), s.
    pub t_thresholds_s: Option<f64>,
    /// Met by the paper's time.
    pub within_paper_time: bool,
    /// Mean IOF and NBL at the paper's time (seeds that reached it).
    pub iof_at_paper_time: Option<f64>,
    pub nbl_at_paper_time: Option<f64>,
    /// Criterion 1 of the default (docs/DESIGN.md §15).
    pub supported: bool,
    pub wall_s: f64,
}

/// The whole study.
#[derive(Clone, Debug, Serialize)]
pub struct ScreeningResult {
    pub particles: usize,
    pub seeds: usize,
    pub t_end_s: f64,
    pub protocol: Vec<String>,
    pub rules: Vec<RuleResult>,
    /// The rule the two criteria choose (None: no rule is supported).
    pub choice: Option<String>,
    /// Rules meeting the thresholds by the paper's time.
    pub meeting_by_paper_time: Vec<String>,
    pub limits: Limits,
    pub wall_s: f64,
}

impl ScreeningResult {
    /// The `--json` figures.
    pub fn summary_json(&self) -> capfilm::error::Result<serde_json::Value> {
        let rules: Vec<serde_json::Value> = self
            .rules
            .iter()
            .map(|r| {
                serde_json::json!({
                    "name": r.name,
                    "completed": r.completed,
                    "iof_final_mean": r.iof.mean,
                    "nbl_final_mean": r.nbl.mean,
                    "t_thresholds_s": r.t_thresholds_s,
                    "supported": r.supported,
                })
            })
            .collect();
        Ok(serde_json::json!({
            "choice": self.choice,
            "meeting_by_paper_time": self.meeting_by_paper_time,
            "rules": rules,
        }))
    }
}
