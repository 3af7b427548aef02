//! The typed result of `capfilm study convergence`: everything REPORT.md
//! shows, written as `convergence.json` beside the CSVs and rendered into
//! REPORT.md by the template `REPORT.md.j2` (docs/DESIGN.md §13).

use crate::convergence::limits as lim;
use crate::convergence::sde::{STRONG_INERTIAL_GAMMA_FACTOR, STRONG_TEMPERATURE_FACTOR};
use serde::Serialize;

/// The headline figures: the keys `capfilm --json study convergence`
/// prints (a contract, docs/DESIGN.md §8: add freely, rename nothing).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub wall_s: f64,
    pub fixed: Vec<FixedRow>,
    pub adaptive: Vec<AdaptiveRow>,
    pub strong: Vec<StrongRow>,
    pub msd: Vec<MsdRow>,
    pub equipartition: Vec<EquipartitionRow>,
    pub unavailable_methods: Vec<String>,
    pub n_fit_fixed: usize,
    pub n_fit_adaptive: usize,
}

/// An observed order against theory: within the band (`pass`), above it,
/// below it, or not measurable (`n/a`: the fit had fewer than two points).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Pass,
    Above,
    Below,
    #[serde(rename = "n/a")]
    NotAvailable,
}

/// One fixed-step sweep: slope of err against Δt.
#[derive(Clone, Debug, Serialize)]
pub struct FixedRow {
    pub problem: String,
    pub method: String,
    pub theory: f64,
    pub observed: f64,
    /// The fitted range: first and last Δt (s) and the number of points.
    pub fit_first_dt_s: f64,
    pub fit_last_dt_s: f64,
    pub fit_points: usize,
    /// Slopes between consecutive levels, coarse to fine.
    pub local: Vec<f64>,
    /// |observed − theory| against `ORDER_BAND`.
    pub verdict: Verdict,
}

/// One adaptive sweep: slopes of err against rtol and against f-evals.
#[derive(Clone, Debug, Serialize)]
pub struct AdaptiveRow {
    pub problem: String,
    pub method: String,
    pub order: f64,
    pub slope_rtol: f64,
    pub order_from_work: f64,
    /// False when the sweep has no points (left out of the summary table).
    pub has_points: bool,
    pub fit_first_rtol: f64,
    pub fit_last_rtol: f64,
    pub fit_first_f_evals: u64,
    pub fit_last_f_evals: u64,
    /// The work exponent against p − `WORK_MARGIN` (pass or below).
    pub verdict: Verdict,
}

/// One strong-order sweep.
#[derive(Clone, Debug, Serialize)]
pub struct StrongRow {
    pub model: String,
    pub method: String,
    pub observed: f64,
    pub se: f64,
    /// The fitted h range (s).
    pub fit_first_h_s: f64,
    pub fit_last_h_s: f64,
    /// E|X_h − X_ref| and the noise-free error (m), coarse to fine.
    pub mean: Vec<f64>,
    pub det: Vec<f64>,
    pub paths: usize,
    pub h_ref_s: f64,
    /// |observed − `STRONG_ORDER`| against `ORDER_BAND`.
    pub verdict: Verdict,
}

/// One free-diffusion case.
#[derive(Clone, Debug, Serialize)]
pub struct MsdRow {
    #[serde(rename = "D")]
    pub d: f64,
    pub ratio: f64,
    pub se: f64,
    pub temperature_k: f64,
    pub viscosity_pa_s: f64,
    pub radius_nm: f64,
    pub samples: usize,
    /// (ratio − 1) / se.
    pub deviation_over_se: f64,
}

/// One equipartition point.
#[derive(Clone, Debug, Serialize)]
pub struct EquipartitionRow {
    pub method: String,
    pub x: f64,
    pub ratio: f64,
    pub ci: f64,
    pub predicted: f64,
    pub mean_h_over_tau: f64,
    pub samples: usize,
    /// (ratio − predicted) / SE, SE = ci / `Z95`.
    pub z: f64,
}

/// The whole result.
#[derive(Clone, Debug, Serialize)]
pub struct ConvergenceResult {
    #[serde(flatten)]
    pub summary: Summary,
    pub quick: bool,
    /// The command that regenerates the study.
    pub command: String,
    /// The named limits and thresholds the study used.
    pub limits: Limits,
    /// Wall time of each part.
    pub timings: Vec<Timing>,
    /// The three deterministic problems (case A, case C, case D).
    pub problems: Vec<ProblemRow>,
    /// |L_ref − our dop853| / L_ref for each problem.
    pub reference_checks: Vec<f64>,
    /// The equipartition bias exponent per method, measured and predicted.
    pub weak_bias: Vec<WeakBias>,
    /// Every strong-order slope within the band of 1 and every weak-bias
    /// exponent within the band of its exact-variance fit.
    pub stochastic_all_pass: bool,
    /// Fits outside their band (the summary's "Departures").
    pub departures: Vec<Departure>,
    /// The figures the fixed-step and adaptive discussions quote.
    pub notes: Notes,
    pub strong_problem: StrongProblem,
    /// The multirate scheme and ROS34PW2 on the many-particle problem.
    pub multirate: Multirate,
    pub msd_windows: usize,
    /// Length of one MSD window (s; absent without MSD cases).
    pub msd_window_s: Option<f64>,
    /// Largest |z| over the equipartition points and how many have |z| ≤ `Z95`.
    pub equipartition_max_abs_z: f64,
    pub equipartition_inside: usize,
}

impl ConvergenceResult {
    /// The headline figures as JSON (what `capfilm --json study convergence` prints).
    pub fn summary_json(&self) -> capfilm::error::Result<serde_json::Value> {
        serde_json::to_value(&self.summary)
            .map_err(|e| capfilm::error::Error::Input(format!("convergence summary as JSON: {e}")))
    }
}

/// The named constants (`convergence::limits`) as values for the template.
#[derive(Clone, Debug, Serialize)]
pub struct Limits {
    pub order_band: f64,
    pub work_margin: f64,
    pub strong_order: f64,
    pub n_fit_fixed: usize,
    pub n_fit_adaptive: usize,
    pub n_fit_strong: usize,
    pub reference_rtol: f64,
    pub z95: f64,
    pub stat_se_bound: f64,
    pub multirate_order: f64,
    pub mr_reference_rtol: f64,
    pub mr_check_rtol: f64,
    pub mr_error_floor: f64,
}

impl Limits {
    pub fn new() -> Self {
        Limits {
            order_band: lim::ORDER_BAND,
            work_margin: lim::WORK_MARGIN,
            strong_order: lim::STRONG_ORDER,
            n_fit_fixed: lim::N_FIT_FIXED,
            n_fit_adaptive: lim::N_FIT_ADAPTIVE,
            n_fit_strong: lim::N_FIT_STRONG,
            reference_rtol: lim::REFERENCE_RTOL,
            z95: lim::Z95,
            stat_se_bound: lim::STAT_SE_BOUND,
            multirate_order: lim::MULTIRATE_ORDER,
            mr_reference_rtol: lim::MR_REFERENCE_RTOL,
            mr_check_rtol: lim::MR_CHECK_RTOL,
            mr_error_floor: lim::MR_ERROR_FLOOR,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self::new()
    }
}

/// Wall time of one part of the study.
#[derive(Clone, Debug, Serialize)]
pub struct Timing {
    pub part: String,
    pub wall_s: f64,
}

/// A deterministic problem: its reference value of L at time T.
#[derive(Clone, Debug, Serialize)]
pub struct ProblemRow {
    pub name: String,
    pub reference: String,
    pub t_s: f64,
    pub l_ref_m: f64,
}

/// The weak (equipartition bias) exponent of one method.
#[derive(Clone, Debug, Serialize)]
pub struct WeakBias {
    pub method: String,
    pub measured: f64,
    /// The same fit applied to the scheme's exact stationary variance.
    pub predicted: f64,
    pub verdict: Verdict,
}

/// A fit outside its band.
#[derive(Clone, Debug, Serialize)]
pub struct Departure {
    /// "fixed", "adaptive" or "strong".
    pub kind: String,
    pub method: String,
    /// The problem (fixed, adaptive) or the model (strong).
    pub problem: String,
    pub observed: f64,
    pub theory: f64,
}

/// The numbers the discussion of the fixed-step and adaptive results quotes.
#[derive(Clone, Debug, Serialize)]
pub struct Notes {
    /// ROS34PW2's fixed-step slope on each problem (None: not run).
    pub ros34pw2_slopes: Vec<Option<f64>>,
    /// The finest local slope inside the fitted range (None: no such slope).
    pub ros3p_c_finest: Option<f64>,
    pub rodas4_a_finest: Option<f64>,
    pub rodas4_c_finest: Option<f64>,
    /// Rodas4 on the inertial problem: slope and local slopes in the fitted range.
    pub rodas4_d_slope: Option<f64>,
    pub rodas4_d_local_fitted: Vec<f64>,
    /// ROS3P's fixed-step slope on the inertial problem (NaN: not run).
    pub ros3p_d_slope: f64,
    /// ROS3P adaptive on the inertial problem: slope against rtol and work exponent.
    pub ros3p_d_slope_rtol: f64,
    pub ros3p_d_work: f64,
    /// (lowest, highest) over the three problems of the rtol slope and the work exponent.
    pub ros34pw2_rtol_range: (f64, f64),
    pub rodas4_rtol_range: (f64, f64),
    pub ros34pw2_work_range: (f64, f64),
    pub rodas4_work_range: (f64, f64),
    /// The multirate scheme on the two overdamped two-particle problems.
    pub multirate_rtol_range: (f64, f64),
    pub multirate_work_range: (f64, f64),
    /// The multirate scheme's displacement bound per macro step on case A
    /// (`multirate::displacement_bound` of the skin `neighbors.skin_fraction`
    /// · R_min, m) and its accepted macro
    /// steps at each tolerance there, (rtol, steps), loosest first.
    pub multirate_displacement_bound_m: f64,
    pub multirate_a_steps: Vec<(f64, u64)>,
}

/// The strong-order problem's parameters.
#[derive(Clone, Debug, Serialize)]
pub struct StrongProblem {
    pub temperature_factor: f64,
    pub temperature_k: f64,
    pub gamma_factor: f64,
    /// 1 / `gamma_factor` and the weakened surface tension (N/m).
    pub gamma_weakening: f64,
    pub gamma_n_m: f64,
}

impl StrongProblem {
    pub fn new() -> Self {
        StrongProblem {
            temperature_factor: STRONG_TEMPERATURE_FACTOR,
            temperature_k: 298.15 * STRONG_TEMPERATURE_FACTOR,
            gamma_factor: STRONG_INERTIAL_GAMMA_FACTOR,
            gamma_weakening: 1.0 / STRONG_INERTIAL_GAMMA_FACTOR,
            gamma_n_m: 0.072 * STRONG_INERTIAL_GAMMA_FACTOR,
        }
    }
}

impl Default for StrongProblem {
    fn default() -> Self {
        Self::new()
    }
}

/// The multirate part: the many-particle problem and one sweep per method.
#[derive(Clone, Debug, Serialize)]
pub struct Multirate {
    pub problem: String,
    pub reference: String,
    /// RMS difference / mean radius between the reference and its cross-check.
    pub reference_check: f64,
    pub particles: usize,
    pub t_s: f64,
    pub sweeps: Vec<MultirateSweep>,
    /// Work exponents of the multirate scheme and of ROS34PW2 (NaN: a fit
    /// failed), and the multirate one minus `MULTIRATE_ORDER`.
    pub multirate_order_from_work: f64,
    pub ros34pw2_order_from_work: f64,
    pub order_departure: f64,
    /// The solver's refinement constants (`solvers::multirate`).
    pub refine_target: f64,
    pub refine_max: f64,
    /// The displacement bound of a macro step, in skins (`BOUND_SKINS`).
    pub bound_skins: f64,
}

/// One method's sweep on the multirate problem, with its fits and verdicts.
#[derive(Clone, Debug, Serialize)]
pub struct MultirateSweep {
    pub method: String,
    pub order: f64,
    pub slope_rtol: f64,
    pub order_from_work: f64,
    pub fit_first_rtol: f64,
    pub fit_last_rtol: f64,
    pub fit_first_f_evals: u64,
    pub fit_last_f_evals: u64,
    /// Local work exponents (−slope between consecutive tolerances, loose to tight).
    pub local_work: Vec<f64>,
    /// The work exponent against p − `WORK_MARGIN` (the adaptive criterion).
    pub verdict_work: Verdict,
    /// |work exponent − p| against `ORDER_BAND` (the fixed-step criterion).
    pub verdict_band: Verdict,
    /// Refined macro steps / accepted macro steps over the whole sweep.
    pub refined_fraction: f64,
    pub points: Vec<MultirateRow>,
}

/// One run of the multirate problem.
#[derive(Clone, Debug, Serialize)]
pub struct MultirateRow {
    pub rtol: f64,
    /// RMS position error at T / mean radius.
    pub error: f64,
    pub f_evals: u64,
    /// Evaluations of the refined unknowns' right-hand side only (multirate).
    pub partial_f_evals: u64,
    pub accepted: u64,
    /// Rejected attempts, macro and inner.
    pub rejected: u64,
    /// Rejected macro steps alone.
    pub macro_rejected: u64,
    /// Accepted macro steps whose refined set was not empty, and their share.
    pub refined_steps: u64,
    pub refined_fraction: f64,
    pub inner_steps: u64,
    /// Unknowns refined, summed over the macro steps, and per refined step.
    pub refined_unknowns: u64,
    pub refined_per_refined_step: f64,
}
