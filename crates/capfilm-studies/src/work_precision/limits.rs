//! The work–precision study's limits and thresholds, each named once and
//! used by the code (`mod`, `summary`, `report`), the report (the template
//! receives them as values, `WorkPrecisionResult::limits`) and the tests.

/// Error targets at which the report names the cheapest method.
pub const TARGETS: [f64; 3] = [1e-4, 1e-7, 1e-10];
/// The target the conclusions compare methods at, and the looser one they
/// name the winner at too (both among `TARGETS`).
pub const MAIN_TARGET: f64 = 1e-7;
pub const LOOSE_TARGET: f64 = 1e-4;
/// A fixed-step row stops once its error falls below this (round-off).
pub const ROUND_OFF: f64 = 1e-13;
/// Local slopes (observed order, tolerance proportionality) use only points
/// whose error is above this floor (round-off and reference).
pub const SLOPE_FLOOR: f64 = 1e-11;
/// Two methods within this time ratio are a tie (timing noise on a shared
/// machine).
pub const TIMING_NOISE: f64 = 1.3;
/// Timed runs per point at most: quick, full.
pub const QUICK_REPS: usize = 1;
pub const FULL_REPS: usize = 5;
/// How many runners-up a ranking line names, and failures a table cell lists.
pub const RUNNERS_UP: usize = 3;
pub const FAILURES_SHOWN: usize = 2;
/// Rebuild threshold of the many-particle problem: 1 µm (skin 2 µm), so no
/// particle moves far enough to trigger a rebuild before t_end (checked):
/// the pair graph of t = 0 stays frozen.
pub const MANY_THRESHOLD: f64 = 1e-6;
/// The tolerance of the `many` row whose rejections the conclusions quote,
/// and of the dop853 row on `1/L` whose dense-output error they quote.
pub const MANY_REJECTION_RTOL: f64 = 1e-6;
pub const DENSE_EXAMPLE_RTOL: f64 = 1e-9;
