//! The two-particle study's limits and thresholds, each named once and used
//! by the code (`measure`, `overrides`, `report`), the report (the template
//! receives them as values, `TwoParticleResult::limits`) and the tests.

/// Relative tolerance of every run of parts (a), (b) and (d).
pub const RTOL: f64 = 1e-10;
/// Part (b): the 1/L asymptote "fails" where its contact time is off the
/// K1 one by more than this (relative); the threshold qL0 is bisected.
pub const K1_LEVEL: f64 = 0.01;
/// Part (b): centre distance of the K1 sweep (the default scene's), m.
pub const K1_L0: f64 = 1e-6;
/// Part (d): an override passes (✓) when `verify`'s rel_error is at most this.
pub const VERIFY_CRITERION: f64 = 1e-8;
/// Part (c): the radius whose lag is compared with reference case D, m.
pub const CASE_D_RADIUS: f64 = 100e-9;
