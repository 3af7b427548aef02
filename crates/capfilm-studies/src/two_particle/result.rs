//! The typed result of `capfilm study two-particle`: everything REPORT.md
//! shows, written as `two-particle.json` beside the CSVs and rendered into
//! REPORT.md by the template `REPORT.md.j2` (docs/DESIGN.md §13).

use crate::two_particle::limits as lim;
use serde::Serialize;

/// The headline figures: the keys `capfilm --json study two-particle`
/// prints (a contract, docs/DESIGN.md §8: add freely, rename nothing).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub headline: String,
    pub wall_s: f64,
    pub cases: Vec<CaseRow>,
    /// Part (b) at water's q: the K1 − 1/L gap, its reference, t_K1.
    pub k1_water_gap: f64,
    pub k1_water_gap_reference: f64,
    pub k1_water_t_contact_s: f64,
    /// qL0 where the 1/L asymptote is off by `K1_LEVEL`.
    pub k1_one_percent_q_l0: f64,
    pub inertial_gap_over_tau: Vec<GapSummary>,
    pub inertial_gap_reference_100nm: f64,
    pub overrides: Vec<OverrideSummary>,
    /// Largest rel_error of part (d) over both solvers (NaN rows skipped).
    pub worst_override_rel_error: f64,
    pub unavailable_methods: Vec<String>,
}

/// One solver on one reference case (part a).
#[derive(Clone, Debug, Serialize)]
pub struct CaseRow {
    pub case: String,
    pub method: String,
    pub available: bool,
    pub contact_time_s: f64,
    pub reference_s: f64,
    pub rel_error: f64,
    pub f_evals: u64,
    pub trajectory_max_abs_m: f64,
    /// Case E only (NaN, i.e. null, otherwise).
    pub t_dmin_s: f64,
    pub overlap_m: f64,
    pub accepted: u64,
    pub rejected: u64,
    /// max |L − L_ref| / L0 over the reference rows.
    pub trajectory_max_rel: f64,
}

/// Part (c) in the headline: lag in units of τ and the series' partial sums.
#[derive(Clone, Debug, Serialize)]
pub struct GapSummary {
    pub radius_m: f64,
    pub gap_over_tau: f64,
    pub series: [f64; 3],
}

/// Part (d) in the headline.
#[derive(Clone, Debug, Serialize)]
pub struct OverrideSummary {
    pub label: String,
    pub rel_error_stiff: f64,
    pub rel_error_dopri5: f64,
}

/// The whole result.
#[derive(Clone, Debug, Serialize)]
pub struct TwoParticleResult {
    #[serde(flatten)]
    pub summary: Summary,
    pub quick: bool,
    /// The command that regenerates the study.
    pub command: String,
    /// The named limits and thresholds the study used.
    pub limits: Limits,
    /// Wall time of parts (a)–(d), s.
    pub wall_parts_s: [f64; 4],
    /// The case letters run in part (a), in order.
    pub case_letters: String,
    /// Worst contact-time rel. error of part (a) and where ("case A with dopri5").
    pub worst_case_rel_error: f64,
    pub worst_case: String,
    /// Case E in detail (absent when case E was not run).
    pub case_e: Option<CaseE>,
    pub k1: K1,
    pub inertial: Vec<GapRow>,
    /// The 100 nm row against case D (absent when not run).
    pub inertial_100nm: Option<Gap100>,
    pub verify: Vec<OverrideRow>,
    /// Labels of the overrides above `VERIFY_CRITERION`.
    pub verify_failures: Vec<String>,
}

impl TwoParticleResult {
    /// The headline figures as JSON (what `capfilm --json study two-particle` prints).
    pub fn summary_json(&self) -> capfilm::error::Result<serde_json::Value> {
        serde_json::to_value(&self.summary)
            .map_err(|e| capfilm::error::Error::Input(format!("two-particle summary as JSON: {e}")))
    }
}

/// The named constants (`two_particle::limits`) as values for the template.
#[derive(Clone, Debug, Serialize)]
pub struct Limits {
    pub rtol: f64,
    pub k1_level: f64,
    pub k1_l0: f64,
    pub verify_criterion: f64,
    pub case_d_radius_nm: f64,
}

impl Limits {
    pub fn new() -> Self {
        Limits {
            rtol: lim::RTOL,
            k1_level: lim::K1_LEVEL,
            k1_l0: lim::K1_L0,
            verify_criterion: lim::VERIFY_CRITERION,
            case_d_radius_nm: lim::CASE_D_RADIUS * 1e9,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self::new()
    }
}

/// Case E: the references, our static balance, and per solver the events.
#[derive(Clone, Debug, Serialize)]
pub struct CaseE {
    pub t_dmin_reference_s: f64,
    pub overlap_reference_m: f64,
    pub overlap_balance_m: f64,
    pub rows: Vec<CaseERow>,
}

/// One solver on case E.
#[derive(Clone, Debug, Serialize)]
pub struct CaseERow {
    pub method: String,
    pub t_dmin_s: f64,
    pub t_dmin_rel_error: f64,
    pub overlap_m: f64,
    pub overlap_rel_error: f64,
    /// |static balance − reference| / reference.
    pub balance_rel_error: f64,
    pub trajectory_max_abs_m: f64,
}

/// Part (b): the sweep and the water point.
#[derive(Clone, Debug, Serialize)]
pub struct K1 {
    pub sweep: Vec<K1Row>,
    pub threshold_q_l0: f64,
    /// qL_c at the threshold (L_c = L0/5).
    pub threshold_q_lc: f64,
    pub water_q_per_m: f64,
    pub water_q_l0: f64,
    pub water_t_1overl_s: f64,
    pub water_t_k1_s: f64,
    pub water_t_k1_reference_s: f64,
    pub water_t_k1_rel_error: f64,
    pub water_gap_rel_error: f64,
}

/// One point of the K1 sweep.
#[derive(Clone, Debug, Serialize)]
pub struct K1Row {
    pub q_l0: f64,
    pub q_per_m: f64,
    pub t_k1_s: f64,
    pub gap: f64,
    /// Rel. error of the solvers against t_K1 (None: not run).
    pub stiff_rel_error: Option<f64>,
    pub dopri5_rel_error: Option<f64>,
}

/// Part (c): one radius.
#[derive(Clone, Debug, Serialize)]
pub struct GapRow {
    pub radius_nm: f64,
    pub tau_s: f64,
    pub t_overdamped_s: f64,
    pub t_inertial_s: f64,
    pub reference: String,
    pub reference_spread: Option<f64>,
    pub cross_check: f64,
    pub gap_over_tau: f64,
    pub eps: f64,
    pub series: [f64; 3],
}

/// Part (c) at 100 nm against case D.
#[derive(Clone, Debug, Serialize)]
pub struct Gap100 {
    pub gap_over_tau: f64,
    pub reference: f64,
    pub rel_error: f64,
}

/// Part (d): one override.
#[derive(Clone, Debug, Serialize)]
pub struct OverrideRow {
    pub label: String,
    /// The `--set` arguments (and `--l0`) as one string, "—" when none.
    pub sets: String,
    pub q_l0: f64,
    pub reference: String,
    /// rel_error with the default stiff solver and with dopri5 (None: not
    /// run) and whether each is within `VERIFY_CRITERION`.
    pub stiff_rel_error: Option<f64>,
    pub stiff_pass: bool,
    pub dopri5_rel_error: Option<f64>,
    pub dopri5_pass: bool,
    pub cross_check: Option<f64>,
}
