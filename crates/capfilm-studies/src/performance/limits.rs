//! The performance study's targets, limits and thresholds, each named once
//! and used by the code (`mod`, `methods`, `lammps::side_by_side`), the
//! reports (the templates receive them as values,
//! `PerformanceResult::limits`, `LammpsResult::limits`, both a [`Limits`])
//! and the tests.

use serde::Serialize;

/// The paper's time step, the reference run's (s).
pub const DT_REF: f64 = 1e-10;

/// Target: the paper's scheme runs at least this many times LAMMPS's
/// particle-steps/s at 1 thread / 1 rank each, side by side.
pub const LAMMPS_TARGET: f64 = 5.0;
/// Target: ahead of LAMMPS (ratio above this) at each one's best configuration.
pub const LAMMPS_BEST_TARGET: f64 = 1.0;
/// Target: the paper step costs at most this many times the named floor.
pub const FLOOR_TARGET: f64 = 1.3;
/// Target: the best adaptive run at matching observables is at least this
/// many times faster than Verlet at the paper's Δt.
pub const ADAPTIVE_TARGET: f64 = 30.0;
/// Target: the main job (Verlet at the paper's Δt on the study's scene)
/// takes less wall time than this (s): "well under a minute".
pub const MAIN_JOB_TARGET_S: f64 = 60.0;

/// A candidate matches the reference when its final IOF and NBL both lie
/// within mean ± `MATCH_SDS` sd of the reference seeds, the sd floored at
/// `SD_FLOOR` (identical seeds).
pub const MATCH_SDS: f64 = 2.0;
pub const SD_FLOOR: f64 = 1e-3;
/// The fastest method's seed means agree with the reference's within
/// `SEED_AGREE_SES` standard errors of the difference (floored at `SD_FLOOR`).
pub const SEED_AGREE_SES: f64 = 2.0;
/// A ladder stops when a rung took more than `GIVE_UP` × the reference wall
/// time (tighter rungs only cost more).
pub const GIVE_UP: f64 = 3.0;
/// A fixed step is eligible as a default only with a margin below the
/// method's stability limit 2 on the stiffest pair law.
pub const STABILITY_MARGIN: f64 = 1.5;

/// Growth exponent of µs/step against N that N log N gives over the
/// scaling range, and the exponent above which the report calls the growth
/// steeper than N log N (and points to the causes measured with the probe).
pub const NLOGN_EXPONENT: f64 = 1.1;
pub const STEEPER_THAN_NLOGN: f64 = 1.15;

/// The named constants (`performance::limits`) as values for the templates.
#[derive(Clone, Debug, Serialize)]
pub struct Limits {
    pub dt_ref: f64,
    pub lammps_target: f64,
    pub lammps_best_target: f64,
    pub floor_target: f64,
    pub adaptive_target: f64,
    pub main_job_target_s: f64,
    pub match_sds: f64,
    pub sd_floor: f64,
    pub seed_agree_ses: f64,
    pub give_up: f64,
    pub stability_margin: f64,
    pub nlogn_exponent: f64,
    pub steeper_than_nlogn: f64,
}

impl Limits {
    pub fn new() -> Self {
        Limits {
            dt_ref: DT_REF,
            lammps_target: LAMMPS_TARGET,
            lammps_best_target: LAMMPS_BEST_TARGET,
            floor_target: FLOOR_TARGET,
            adaptive_target: ADAPTIVE_TARGET,
            main_job_target_s: MAIN_JOB_TARGET_S,
            match_sds: MATCH_SDS,
            sd_floor: SD_FLOOR,
            seed_agree_ses: SEED_AGREE_SES,
            give_up: GIVE_UP,
            stability_margin: STABILITY_MARGIN,
            nlogn_exponent: NLOGN_EXPONENT,
            steeper_than_nlogn: STEEPER_THAN_NLOGN,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self::new()
    }
}
