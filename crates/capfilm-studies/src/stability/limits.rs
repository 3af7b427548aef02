//! The stability study's limits and thresholds, each named once and used by
//! the code (`measure`, `map`, `mod`), the report (the template receives
//! them as values, `StabilityResult::limits`) and the tests.

/// Initial perturbation of the separation: u0 = `PERTURBATION` × δ_eq.
pub const PERTURBATION: f64 = 1e-3;
/// Linear regime of a stable run: |u| ≤ `LINEAR_REGIME` × u0 and
/// |w| ≤ `LINEAR_REGIME` × max(|w0|, ω u0).
pub const LINEAR_REGIME: f64 = 100.0;
/// Energy windows of a run, in tenths of its steps: the middle window
/// [4/10, 5/10) and the last tenth.
pub const MID_WINDOW_TENTHS: (usize, usize) = (4, 5);
pub const LAST_WINDOW_TENTHS: usize = 1;
/// A run does not grow when max E over the last window ≤ `ENERGY_GROWTH` ×
/// max E over the middle window ...
pub const ENERGY_GROWTH: f64 = 1.5;
/// ... or when it decayed below `ENERGY_FLOOR` × E0.
pub const ENERGY_FLOOR: f64 = 1e-12;
/// First Δt of the search for the largest stable step (s); it doubles from here.
pub const DT_START: f64 = 1e-13;
/// Contact restitution of the resting pair (the dashpot).
pub const RESTITUTION: f64 = 0.5;

/// Steps per stability run and relative bisection width: quick and full.
pub const QUICK_STEPS: usize = 4000;
pub const QUICK_REL_WIDTH: f64 = 2e-3;
pub const FULL_STEPS: usize = 20000;
pub const FULL_REL_WIDTH: f64 = 2e-4;

/// Relative tolerance with which the prediction counts as inside a
/// measured bracket (the report's "inside in N of M cells").
pub const BRACKET_TOL: f64 = 1e-6;
/// The study's claim: the measured limit is within `MAP_AGREEMENT`
/// (relative) of the linear prediction at every map point, for every method.
pub const MAP_AGREEMENT: f64 = 0.01;
/// A mode with spectral radius 1 + η with η below this goes undetected in a
/// finite run (the report's resolution remark).
pub const GROWTH_RESOLUTION: f64 = 1e-5;

/// The adaptive runs on the stiff case E: relative tolerance and end time
/// (quick, full) (s).
pub const TRACE_RTOL: f64 = 1e-6;
pub const TRACE_END_QUICK: f64 = 1.2e-6;
pub const TRACE_END_FULL: f64 = 2e-6;
/// Thinning of the step trace for CSV and chart: keep a step when h or the
/// limit moved by more than `THIN_CHANGE` (relative) since the last kept
/// one, every `THIN_EVERY`-th step, and the last.
pub const THIN_CHANGE: f64 = 0.02;
pub const THIN_EVERY: usize = 100;
/// DOPRI5 is "pinned" when its median accepted step at rest lies within
/// this band of its linear-stability limit (lower, upper factor).
pub const PINNED_BAND: (f64, f64) = (0.5, 2.0);
/// Rosenbrock's advantage on the same run: at least this many times fewer
/// f-evaluations, and a median step at rest at least this many times the
/// DOPRI5 limit.
pub const ROSENBROCK_FEVAL_GAIN: f64 = 10.0;
pub const ROSENBROCK_STEP_GAIN: f64 = 100.0;
/// Overdamped case E (the methods of the overdamped model, multirate among
/// them): end time (quick, full) and the resting phase's start (s).
pub const OVERDAMPED_END_QUICK: f64 = 3e-6;
pub const OVERDAMPED_END_FULL: f64 = 4e-6;
pub const OVERDAMPED_REST_START: f64 = 2e-6;
/// The L-stable methods there (ROS34PW2, multirate): a median step at rest
/// at least this many times DOPRI5's linear-stability limit.
pub const OVERDAMPED_STEP_GAIN: f64 = 10.0;
