//! The convergence study's limits and thresholds, each named once and used
//! by the code (`measure`, `sde`, `report`), the report (the template
//! receives them as values, `ConvergenceResult::limits`) and the tests.

/// A fitted order (fixed-step slope, strong order, weak bias exponent)
/// agrees with theory when it lies within ± `ORDER_BAND` of it.
pub const ORDER_BAND: f64 = 0.15;
/// An adaptive method's work exponent passes when it is at least
/// p − `WORK_MARGIN` (on these short integrations it approaches p from
/// above, and dop853's 5–20 steps leave it uncertain by about ±1).
pub const WORK_MARGIN: f64 = 1.0;
/// The strong order of the Euler–Maruyama splitting under additive noise.
pub const STRONG_ORDER: f64 = 1.0;
/// Number of finest points each deterministic (fixed-step) fit uses.
pub const N_FIT_FIXED: usize = 4;
/// Number of tightest points each adaptive fit uses.
pub const N_FIT_ADAPTIVE: usize = 4;
/// Number of finest levels the strong-order fits use.
pub const N_FIT_STRONG: usize = 4;
/// Relative tolerance of the dop853 run that cross-checks each reference.
pub const REFERENCE_RTOL: f64 = 1e-13;
/// The normal quantile of a two-sided 95 % interval (CI = `Z95` × SE).
pub const Z95: f64 = 1.96;
/// The statistical checks (MSD, equipartition) allow this many standard
/// errors between measured and predicted values (false-alarm rate 6e-5).
pub const STAT_SE_BOUND: f64 = 4.0;
/// The order the multirate scheme states (docs/DESIGN.md §17): that of
/// ROS34PW2, its macro and inner scheme. Its verdicts use `WORK_MARGIN`
/// (the adaptive criterion) and `ORDER_BAND` (the fixed-step one).
pub const MULTIRATE_ORDER: f64 = 3.0;
/// Relative tolerance of the ROS34PW2 run that is the multirate problem's
/// reference, and of the dop853 run that cross-checks it.
pub const MR_REFERENCE_RTOL: f64 = 1e-12;
pub const MR_CHECK_RTOL: f64 = 1e-13;
/// The multirate problem's fits use only errors (RMS position error / mean
/// radius) above this floor: 100× the reference's own error (about the
/// cross-check difference).
pub const MR_ERROR_FLOOR: f64 = 1e-10;
