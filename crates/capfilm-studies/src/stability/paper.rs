//! The paper's point of `capfilm study stability`: its time step and the
//! pair parameters it is checked at.

/// The paper's time step (s) and parameters (k_p = 1 N/m, d_min = 0.4 nm).
pub const PAPER_DT: f64 = 1e-10;
pub const PAPER_KP: f64 = 1.0;
pub const PAPER_DMIN: f64 = 0.4e-9;
