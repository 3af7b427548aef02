//! The typed result of `capfilm study work-precision`: everything REPORT.md
//! shows, written as `work-precision.json` beside the CSV and rendered into
//! REPORT.md by the template `REPORT.md.j2` (docs/DESIGN.md §13).
//!
//! Which method is cheapest is decided by wall time: the winners, rankings
//! and ratios change from run to run on a loaded machine (the error and
//! f-evaluation columns of `work_precision.csv` do not). Every field chosen
//! or computed from wall times is named `fastest*` or `wall_*`, the names
//! `scripts/check-outputs.sh` exempts (the contract keys of `Summary` keep
//! their names).

use crate::work_precision::limits as lim;
use serde::Serialize;

/// The headline figures: the keys `capfilm --json study work-precision`
/// prints (a contract, docs/DESIGN.md §8: add freely, rename nothing).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub headline: String,
    /// Per problem, the cheapest method at each target some method reached.
    pub problems: Vec<ProblemWinners>,
    /// Number of measured points (rows of `work_precision.csv`).
    pub points: usize,
    /// Study wall time, s.
    pub seconds: f64,
}

/// The winners of one problem.
#[derive(Clone, Debug, Serialize)]
pub struct ProblemWinners {
    pub problem: String,
    pub winners: Vec<Winner>,
}

/// The cheapest method at one error target.
#[derive(Clone, Debug, Serialize)]
pub struct Winner {
    pub target: f64,
    pub winner: String,
    pub time_s: f64,
    pub f_evals: u64,
}

/// The whole result.
#[derive(Clone, Debug, Serialize)]
pub struct WorkPrecisionResult {
    #[serde(flatten)]
    pub summary: Summary,
    pub quick: bool,
    /// The command that regenerates the study.
    pub command: String,
    /// The named limits and thresholds the study used.
    pub limits: Limits,
    /// Loosest and tightest tolerance of the adaptive rows.
    pub rtol_loosest: f64,
    pub rtol_tightest: f64,
    /// Timed runs per point at most.
    pub max_reps: usize,
    pub wall_total_s: f64,
    /// Wall time of the problem set-up (references), s.
    pub wall_setup_s: f64,
    /// One section per problem: its ranking lines and method table.
    pub sections: Vec<Section>,
    pub conclusions: Conclusions,
}

impl WorkPrecisionResult {
    /// The headline figures as JSON (what `capfilm --json study work-precision` prints).
    pub fn summary_json(&self) -> capfilm::error::Result<serde_json::Value> {
        serde_json::to_value(&self.summary).map_err(|e| {
            capfilm::error::Error::Input(format!("work-precision summary as JSON: {e}"))
        })
    }
}

/// The named constants (`work_precision::limits`) as values for the template.
#[derive(Clone, Debug, Serialize)]
pub struct Limits {
    pub targets: [f64; 3],
    pub main_target: f64,
    pub loose_target: f64,
    pub round_off: f64,
    pub slope_floor: f64,
    pub timing_noise: f64,
    pub runners_up: usize,
    pub failures_shown: usize,
    pub many_rejection_rtol: f64,
    pub dense_example_rtol: f64,
}

impl Limits {
    pub fn new() -> Self {
        Limits {
            targets: lim::TARGETS,
            main_target: lim::MAIN_TARGET,
            loose_target: lim::LOOSE_TARGET,
            round_off: lim::ROUND_OFF,
            slope_floor: lim::SLOPE_FLOOR,
            timing_noise: lim::TIMING_NOISE,
            runners_up: lim::RUNNERS_UP,
            failures_shown: lim::FAILURES_SHOWN,
            many_rejection_rtol: lim::MANY_REJECTION_RTOL,
            dense_example_rtol: lim::DENSE_EXAMPLE_RTOL,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self::new()
    }
}

/// One problem: what it is, who is cheapest at each target, every method.
#[derive(Clone, Debug, Serialize)]
pub struct Section {
    pub key: String,
    pub title: String,
    pub reference: String,
    /// The ranking at each of `TARGETS`.
    pub fastest: Vec<Ranking>,
    pub methods: Vec<MethodRow>,
}

/// The methods reaching one target, cheapest first.
#[derive(Clone, Debug, Serialize)]
pub struct Ranking {
    pub target: f64,
    /// The cheapest (None: no method reached the target).
    pub winner: Option<Entry>,
    /// The second when within `TIMING_NOISE` of the winner.
    pub tie: Option<Entry>,
    /// Up to `RUNNERS_UP` after the winner.
    pub next: Vec<Entry>,
    /// Methods that did not reach the target.
    pub missing: Vec<String>,
}

/// A method's cheapest point at a target.
#[derive(Clone, Debug, Serialize)]
pub struct Entry {
    pub method: String,
    pub time_s: f64,
    /// Time over the winner's.
    pub ratio: f64,
    pub param_kind: String,
    pub param: f64,
    pub f_evals: u64,
}

/// One row of a problem's method table.
#[derive(Clone, Debug, Serialize)]
pub struct MethodRow {
    pub method: String,
    pub adaptive: bool,
    pub runs_ok: usize,
    pub runs: usize,
    /// Smallest error of the usable runs (None: none usable).
    pub smallest_error: Option<f64>,
    /// Cheapest point at each of `TARGETS` (None: not reached).
    pub fastest_to_targets: Vec<Option<Cost>>,
    /// Median local slope (error against rtol, or the order in Δt).
    pub local_slope: Option<f64>,
    /// The first `FAILURES_SHOWN` failed runs.
    pub failures: Vec<Failure>,
}

/// Time and f-evaluations of a point.
#[derive(Clone, Debug, Serialize)]
pub struct Cost {
    pub time_s: f64,
    pub f_evals: u64,
}

/// A failed run.
#[derive(Clone, Debug, Serialize)]
pub struct Failure {
    pub param_kind: String,
    pub param: f64,
    pub status: String,
}

/// The numbers the conclusions quote (each part absent when its problem or
/// its rows are).
#[derive(Clone, Debug, Serialize)]
pub struct Conclusions {
    pub fastest_smooth: Vec<Smooth>,
    pub contact_stiff: Option<ContactStiff>,
    pub fastest_contact: Option<Contact>,
    pub ros3p: Vec<Ros3p>,
    pub fastest_ode_solvers: Vec<OdeSolvers>,
    pub many: Option<Many>,
    pub dense: Option<Dense>,
    /// The multirate scheme against ROS34PW2 on the overdamped problems.
    pub multirate: Vec<MultirateProblem>,
}

/// A smooth two-particle problem at `MAIN_TARGET`.
#[derive(Clone, Debug, Serialize)]
pub struct Smooth {
    pub key: String,
    pub winner: String,
    pub time_s: f64,
    /// The cheapest Rosenbrock method, its time and its ratio to the winner.
    pub rosenbrock: Option<Entry>,
    pub rk4_s: Option<f64>,
    pub euler_s: Option<f64>,
}

/// The cheapest method at a target and, when another is within
/// `TIMING_NOISE`, that one (its ratio in `tie.ratio`).
#[derive(Clone, Debug, Serialize)]
pub struct Cheapest {
    pub method: String,
    pub time_s: f64,
    pub tie: Option<Entry>,
}

/// The stiff contact.
#[derive(Clone, Debug, Serialize)]
pub struct ContactStiff {
    /// Fewest and most f-evaluations of dopri5 over its usable rows.
    pub dopri5_f_evals: (u64, u64),
    /// rodas4 and dopri5 at `MAIN_TARGET`.
    pub fastest_rodas4: Option<Cost>,
    pub fastest_dopri5: Option<Cost>,
    /// dopri5's time over rodas4's (when both reached it).
    pub fastest_speedup: Option<f64>,
    pub fastest_loose: Option<Cheapest>,
}

/// The mild contact at `MAIN_TARGET`.
#[derive(Clone, Debug, Serialize)]
pub struct Contact {
    pub winner: String,
    pub time_s: f64,
    pub rodas4_s: Option<f64>,
    pub dopri5_s: Option<f64>,
}

/// ROS3P's smallest error on a contact problem against rodas4's.
#[derive(Clone, Debug, Serialize)]
pub struct Ros3p {
    pub key: String,
    pub error: f64,
    pub rodas4_error: f64,
    pub local_slope: Option<f64>,
}

/// ode_solvers against capfilm at `MAIN_TARGET` on one problem.
#[derive(Clone, Debug, Serialize)]
pub struct OdeSolvers {
    pub key: String,
    /// The capfilm method (dopri5 or dop853).
    pub ours: String,
    /// ode_solvers / capfilm: time and f-evaluations.
    pub time_ratio: f64,
    pub f_evals_ratio: f64,
}

/// The many-particle problem.
#[derive(Clone, Debug, Serialize)]
pub struct Many {
    pub title: String,
    pub fastest_loose: Option<Cheapest>,
    pub fastest_main: Option<Cheapest>,
    /// dopri5 at `MANY_REJECTION_RTOL`: rejected and attempted steps.
    pub dopri5_rejected: Option<(u64, u64)>,
    /// Cheapest time per step attempt (s).
    pub wall_per_step_rosenbrock_s: Option<f64>,
    pub wall_per_step_rodas4_s: Option<f64>,
    pub wall_per_step_dopri5_s: Option<f64>,
}

/// dop853 on `1/L` at `DENSE_EXAMPLE_RTOL`: error at the stops and of the dense output.
#[derive(Clone, Debug, Serialize)]
pub struct Dense {
    pub error: f64,
    pub error_dense: f64,
}

/// The multirate scheme on one overdamped problem: its runs and how it
/// compares with ROS34PW2 (`rosenbrock`, its macro and inner scheme).
#[derive(Clone, Debug, Serialize)]
pub struct MultirateProblem {
    pub key: String,
    /// The largest change of an unknown per macro step (½ ·
    /// `neighbors.skin_fraction` · R_min, set up from the scene), m.
    pub displacement_bound_m: f64,
    pub runs: Vec<MultirateRun>,
    /// At `LOOSE_TARGET` and `MAIN_TARGET`.
    pub targets: Vec<MultirateVs>,
}

/// One multirate run of the sweep.
#[derive(Clone, Debug, Serialize)]
pub struct MultirateRun {
    pub rtol: f64,
    pub error: f64,
    pub f_evals: u64,
    pub accepted: u64,
    pub rejected: u64,
}

/// Multirate against ROS34PW2 at one error target.
#[derive(Clone, Debug, Serialize)]
pub struct MultirateVs {
    pub target: f64,
    /// The fewest f-evaluations of a run reaching the target (None: no run did).
    pub f_evals_multirate: Option<u64>,
    pub f_evals_rosenbrock: Option<u64>,
    /// multirate / rosenbrock.
    pub f_evals_ratio: Option<f64>,
    /// Chosen by wall time.
    pub fastest: MultirateTimes,
}

/// The wall-time side of [`MultirateVs`]: the cheapest point of each and
/// the cheapest method of the problem.
#[derive(Clone, Debug, Serialize)]
pub struct MultirateTimes {
    pub multirate_s: Option<f64>,
    pub rosenbrock_s: Option<f64>,
    /// multirate / rosenbrock.
    pub ratio: Option<f64>,
    /// "wins", "loses" or "ties" (within `TIMING_NOISE`) against rosenbrock;
    /// "—" when either misses the target.
    pub outcome: String,
    pub winner: Option<String>,
    pub winner_s: Option<f64>,
}
