//! The timestep study's limits and thresholds, each named once and used by
//! the code (`tables`, `report`), the report (the template receives them as
//! values, `TimestepResult::limits`) and the tests.

/// z above which a difference counts as resolved beyond the seed spread
/// (against the global reference or the family's finest setting).
pub const Z_RESOLVED: f64 = 3.0;

/// The tests' agreement bound: two ensembles of K = 6 seeds (the quick
/// study) agree when their means differ by less than this many standard
/// errors of the difference (Welch's z). Under equal distributions z follows
/// Student's t with ≈ 2(K−1) = 10 degrees of freedom; the tests assert 10
/// comparisons, and Bonferroni at a family-wise false-alarm rate of 1 % asks
/// for the two-sided 1e-3 quantile of t(10), 4.59. A bias of 3 seed s.d.
/// gives z ≈ 5.2 at K = 6, so this asserts agreement at the resolution six
/// seeds allow, no more.
pub const Z_AGREE: f64 = 4.59;

/// Every setting aggregates: IOF starts below `IOF_START_MAX` and ends above
/// `IOF_END_MIN`; NBL starts above `NBL_START_MIN` and drops by at least
/// `NBL_DROP_MIN`.
pub const IOF_START_MAX: f64 = 0.01;
pub const IOF_END_MIN: f64 = 0.05;
pub const NBL_START_MIN: f64 = 0.98;
pub const NBL_DROP_MIN: f64 = 0.15;
