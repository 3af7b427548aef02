//! The typed result of `capfilm study stability`: everything REPORT.md
//! shows, written as `stability.json` beside the CSVs and rendered into
//! REPORT.md by the template `REPORT.md.j2` (docs/DESIGN.md §13).

use crate::stability::limits as lim;
use crate::stability::paper::{PAPER_DMIN, PAPER_DT, PAPER_KP};
use serde::Serialize;

/// The headline figures: the keys `capfilm --json study stability` prints
/// (a contract, docs/DESIGN.md §8: add freely, rename nothing).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub headline: String,
    /// Largest |measured / predicted − 1| over the map.
    pub worst_rel_diff: f64,
    /// Methods stable (as measured) at the paper's Δt, lubrication through contact.
    pub paper_dt_stable: Vec<String>,
    pub paper_dt_unstable: Vec<String>,
    /// DOPRI5's median accepted step at rest over its median linear limit.
    pub dopri5_rest_h_over_limit: f64,
    pub fevals_dopri5: u64,
    /// f-evaluations DOPRI5 / Rosenbrock (null without Rosenbrock).
    pub fevals_ratio: Option<f64>,
}

/// The whole result.
#[derive(Clone, Debug, Serialize)]
pub struct StabilityResult {
    #[serde(flatten)]
    pub summary: Summary,
    pub quick: bool,
    /// The command that regenerates the study.
    pub command: String,
    /// The named limits and thresholds the study used.
    pub limits: Limits,
    /// Steps per stability run and relative bisection width.
    pub steps: usize,
    pub rel_width: f64,
    pub wall_total_s: f64,
    pub wall_map_s: f64,
    /// Method names in `method_index` order.
    pub methods: Vec<String>,
    /// The softest spring of the map and its capillary softening 1 − (∂s/∂L)/k_p.
    pub softest_k_p: f64,
    pub softest_softening: f64,
    pub pairs: Vec<PairRow>,
    /// Cells whose prediction lies inside the measured bracket, of `cells`.
    pub inside: usize,
    pub cells: usize,
    /// Largest relative distance of a prediction outside its bracket.
    pub worst_miss: f64,
    pub paper: PaperPoint,
    pub paper_default: DefaultPoint,
    pub small_gap: SmallGap,
    pub adaptive: Adaptive,
    pub overdamped: Overdamped,
}

impl StabilityResult {
    /// The headline figures as JSON (what `capfilm --json study stability` prints).
    pub fn summary_json(&self) -> capfilm::error::Result<serde_json::Value> {
        serde_json::to_value(&self.summary)
            .map_err(|e| capfilm::error::Error::Input(format!("stability summary as JSON: {e}")))
    }
}

/// The named constants (`stability::limits` and the paper's point) as values
/// for the template.
#[derive(Clone, Debug, Serialize)]
pub struct Limits {
    pub paper_dt: f64,
    pub paper_k_p: f64,
    pub paper_d_min_nm: f64,
    pub perturbation: f64,
    pub linear_regime: f64,
    /// Overlap bound of the linear regime relative to δ_eq (LINEAR_REGIME × PERTURBATION).
    pub overlap_bound: f64,
    pub mid_window_pct: (usize, usize),
    pub last_window_pct: usize,
    pub energy_growth: f64,
    pub energy_floor: f64,
    pub dt_start: f64,
    pub restitution: f64,
    pub bracket_tol: f64,
    pub map_agreement: f64,
    pub growth_resolution: f64,
    pub trace_rtol: f64,
    pub thin_change: f64,
    pub thin_every: usize,
    pub pinned_band: (f64, f64),
    pub rosenbrock_feval_gain: f64,
    pub rosenbrock_step_gain: f64,
    pub overdamped_step_gain: f64,
}

impl Limits {
    pub fn new() -> Self {
        Limits {
            paper_dt: PAPER_DT,
            paper_k_p: PAPER_KP,
            paper_d_min_nm: PAPER_DMIN * 1e9,
            perturbation: lim::PERTURBATION,
            linear_regime: lim::LINEAR_REGIME,
            overlap_bound: lim::LINEAR_REGIME * lim::PERTURBATION,
            mid_window_pct: (10 * lim::MID_WINDOW_TENTHS.0, 10 * lim::MID_WINDOW_TENTHS.1),
            last_window_pct: 10 * lim::LAST_WINDOW_TENTHS,
            energy_growth: lim::ENERGY_GROWTH,
            energy_floor: lim::ENERGY_FLOOR,
            dt_start: lim::DT_START,
            restitution: lim::RESTITUTION,
            bracket_tol: lim::BRACKET_TOL,
            map_agreement: lim::MAP_AGREEMENT,
            growth_resolution: lim::GROWTH_RESOLUTION,
            trace_rtol: lim::TRACE_RTOL,
            thin_change: lim::THIN_CHANGE,
            thin_every: lim::THIN_EVERY,
            pinned_band: lim::PINNED_BAND,
            rosenbrock_feval_gain: lim::ROSENBROCK_FEVAL_GAIN,
            rosenbrock_step_gain: lim::ROSENBROCK_STEP_GAIN,
            overdamped_step_gain: lim::OVERDAMPED_STEP_GAIN,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self::new()
    }
}

/// An eigenvalue of the pair mode (1/s).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Eigen {
    pub re: f64,
    pub im: f64,
}

/// One map point: the resting pair and every method's limits.
#[derive(Clone, Debug, Serialize)]
pub struct PairRow {
    pub k_p: f64,
    pub d_min_nm: f64,
    pub overlap_m: f64,
    /// ∂s/∂L (N/m) and ∂s/∂v_n (kg/s).
    pub stiffness: f64,
    pub damping: f64,
    pub eigenvalues: [Eigen; 2],
    /// In `methods` order.
    pub cells: Vec<CellRow>,
    pub dopri5_predicted_s: f64,
}

/// One method at one map point.
#[derive(Clone, Debug, Serialize)]
pub struct CellRow {
    pub method: String,
    pub predicted_s: f64,
    /// Midpoint of the measured bracket.
    pub measured_s: f64,
    pub largest_stable_s: f64,
    pub smallest_unstable_s: f64,
    /// measured / predicted − 1.
    pub rel_diff: f64,
    pub runs: usize,
}

/// A method at the paper's Δt.
#[derive(Clone, Debug, Serialize)]
pub struct Verdict {
    pub method: String,
    pub predicted_s: f64,
    /// The prediction says stable (predicted Δt_max ≥ paper Δt).
    pub predicted_stable: bool,
    /// The run at the paper's Δt is stable.
    pub measured_stable: bool,
    /// paper Δt / predicted Δt_max.
    pub dt_over_limit: f64,
}

/// The paper's point, lubrication through contact.
#[derive(Clone, Debug, Serialize)]
pub struct PaperPoint {
    pub k_p: f64,
    pub d_min_nm: f64,
    pub m_red_kg: f64,
    pub damping: f64,
    pub b: f64,
    pub omega: f64,
    pub eigenvalues: [Eigen; 2],
    pub verdicts: Vec<Verdict>,
    /// The spring limit 2/ω (s) and its margin over the paper's Δt.
    pub spring_limit_s: f64,
    pub spring_margin: f64,
}

/// The paper's point with the scene default (lubrication off in overlap).
#[derive(Clone, Debug, Serialize)]
pub struct DefaultPoint {
    pub b: f64,
    pub eigenvalues: [Eigen; 2],
    pub all_stable: bool,
    pub verdicts: Vec<Verdict>,
}

/// Gaps below which lubrication alone breaks the explicit methods at the paper's Δt.
#[derive(Clone, Debug, Serialize)]
pub struct SmallGap {
    /// Euler, Heun, verlet-explicit (x_R = 2) (nm).
    pub d_star_nm: f64,
    /// RK4's real stability interval and its gap (nm).
    pub x_rk4: f64,
    pub d_star_rk4_nm: f64,
}

/// One adaptive run on the stiff case E.
#[derive(Clone, Debug, Serialize)]
pub struct TraceRow {
    pub method: String,
    pub f_evals: u64,
    pub accepted: u64,
    pub rejected: u64,
    /// Accepted steps that end in the resting phase.
    pub rest_steps: usize,
    /// Median accepted step at rest (s) and over the median DOPRI5 limit.
    pub median_h_s: f64,
    pub h_over_limit: f64,
}

/// DOPRI5 pinned at its limit, next to Rosenbrock.
#[derive(Clone, Debug, Serialize)]
pub struct Adaptive {
    /// DOPRI5's real stability interval.
    pub x_r: f64,
    /// Resting phase [t0, t1] (s); t1 is the end of the runs.
    pub rest: (f64, f64),
    pub median_limit_s: f64,
    pub dopri5: TraceRow,
    pub rosenbrock: Option<TraceRow>,
    /// Why the Rosenbrock run is missing, when it is.
    pub rosenbrock_error: Option<String>,
}

/// Part 3: the adaptive methods of the overdamped model on case E, against
/// DOPRI5's linear-stability limit of the overdamped pair mode.
#[derive(Clone, Debug, Serialize)]
pub struct Overdamped {
    /// Resting phase [t0, t1] (s); t1 is the end of the runs.
    pub rest: (f64, f64),
    /// DOPRI5's median limit x_R/|λ| in the resting phase (s).
    pub median_limit_s: f64,
    /// dopri5, rosenbrock, multirate (`stability::OVERDAMPED_METHODS`).
    pub rows: Vec<TraceRow>,
}
