//! The criteria of `capfilm reproduce` (CLAIMS.md) and of its sensitivity
//! runs (SENSITIVITY.md), each named once and used by the code (`claims`,
//! `structure_claims`, `results`, `sensitivity`), the reports (the
//! templates receive them as values, [`Limits`]) and the tests. They were
//! fixed before the numbers were seen.

use serde::Serialize;

/// Plateau: the relative change of the ensemble-mean IOF and NBL over the
/// last decade of time, |m(t_end) − m(t_end/10)| / m(t_end), below this.
pub const PLATEAU_TOLERANCE: f64 = 0.01;
/// Bond tolerances at which the final structures are re-analysed (the
/// scene's ε = 0.05 is the main one).
pub const EPS_SENSITIVITY: [f64; 3] = [0.02, 0.05, 0.10];

/// C1.1/C7.1: dispersed start, IOF(0) below this ...
pub const IOF0_MAX: f64 = 0.01;
/// ... and NBL(0) above this.
pub const NBL0_MIN: f64 = 0.98;
/// C1.3/C7.3: "fast, then slow": the mean rate of change over [0, t1] at
/// least this many times the mean rate over [t1, t2] ...
pub const EARLY_RATE_RATIO: f64 = 3.0;
/// ... with t1 = this (or t_end/10 when shorter) ...
pub const EARLY_WINDOW_S: f64 = 1e-6;
/// ... and t2 = this (or t_end when shorter).
pub const LATE_WINDOW_S: f64 = 1e-5;
/// C4/C7.4: final IOF above this counts as "close to 1".
pub const IOF_CLOSE_TO_ONE: f64 = 0.8;
/// C4/C7.4: final NBL below this counts as "low".
pub const NBL_LOW: f64 = 0.2;
/// C5/C7.5: differences of ensemble means below this (absolute, in IOF or
/// NBL) count as "little difference" when they are also within
/// [`Z_LITTLE`] standard errors.
pub const LITTLE: f64 = 0.05;
/// C5/C7.5: "within 3 standard errors" (z below this).
pub const Z_LITTLE: f64 = 3.0;

/// C8: the contact peak of mono 100 nm within this of r/d = 1 ...
pub const CONTACT_POS_TOL: f64 = 0.05;
/// ... and higher than this.
pub const CONTACT_HEIGHT_MIN: f64 = 3.0;
/// C8: the √3 and 2 maxima (and the third-shell maximum) above this.
pub const SHELL_HEIGHT_MIN: f64 = 1.2;
/// C9a: each partial's contact peak within this of its expected position ...
pub const PARTIAL_POS_TOL: f64 = 0.04;
/// ... and higher than this.
pub const PARTIAL_HEIGHT_MIN: f64 = 2.0;
/// C9b, C10, C11: two ensembles differ (or are similar) at z above (below) this.
pub const Z_ORDER: f64 = 2.0;

/// Sensitivity: a variant changes the result beyond the seed spread when
/// z exceeds this for the final IOF or NBL.
pub const Z_BEYOND: f64 = 3.0;

/// The limits as the templates see them.
#[derive(Clone, Debug, Serialize)]
pub struct Limits {
    pub plateau_tolerance: f64,
    pub eps_sensitivity: [f64; 3],
    pub iof0_max: f64,
    pub nbl0_min: f64,
    pub early_rate_ratio: f64,
    pub early_window_s: f64,
    pub late_window_s: f64,
    pub iof_close_to_one: f64,
    pub nbl_low: f64,
    pub little: f64,
    pub z_little: f64,
    pub contact_pos_tol: f64,
    pub contact_height_min: f64,
    pub shell_height_min: f64,
    pub partial_pos_tol: f64,
    pub partial_height_min: f64,
    pub z_order: f64,
    pub z_beyond: f64,
}

impl Limits {
    pub fn new() -> Self {
        Limits {
            plateau_tolerance: PLATEAU_TOLERANCE,
            eps_sensitivity: EPS_SENSITIVITY,
            iof0_max: IOF0_MAX,
            nbl0_min: NBL0_MIN,
            early_rate_ratio: EARLY_RATE_RATIO,
            early_window_s: EARLY_WINDOW_S,
            late_window_s: LATE_WINDOW_S,
            iof_close_to_one: IOF_CLOSE_TO_ONE,
            nbl_low: NBL_LOW,
            little: LITTLE,
            z_little: Z_LITTLE,
            contact_pos_tol: CONTACT_POS_TOL,
            contact_height_min: CONTACT_HEIGHT_MIN,
            shell_height_min: SHELL_HEIGHT_MIN,
            partial_pos_tol: PARTIAL_POS_TOL,
            partial_height_min: PARTIAL_HEIGHT_MIN,
            z_order: Z_ORDER,
            z_beyond: Z_BEYOND,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self::new()
    }
}
