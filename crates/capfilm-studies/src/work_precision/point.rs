//! One point of the work–precision study: the algorithm of a row (a
//! capfilm method or an ode_solvers reference code), the measured numbers,
//! and how often a point is timed. Shared by `runner` and `ode`.

use capfilm::scene::Method;
use serde::Serialize;

/// An algorithm row: a capfilm method or an ode_solvers reference code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Algo {
    Native(Method),
    OdeDopri5,
    OdeDop853,
}

impl Algo {
    pub fn name(self) -> String {
        match self {
            Algo::Native(m) => m.name().to_string(),
            Algo::OdeDopri5 => "ode_solvers-dopri5".into(),
            Algo::OdeDop853 => "ode_solvers-dop853".into(),
        }
    }

    /// Adaptive (varied over tolerances) or fixed step (varied over Δt).
    pub fn is_adaptive(self) -> bool {
        match self {
            Algo::Native(m) => m.is_adaptive(),
            _ => true,
        }
    }
}

/// One measured point.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    pub problem: String,
    pub method: String,
    /// "rtol" or "dt_s".
    pub param_kind: &'static str,
    pub param: f64,
    /// Error of the solution at the grid times as stops (NaN when the run
    /// failed); see `Sampled`.
    pub error: f64,
    /// Error of the dense output on the grid.
    pub error_dense: f64,
    /// Minimum wall time of the timed runs, s (NaN when failed).
    pub time_s: f64,
    pub timed_runs: usize,
    pub f_evals: u64,
    pub jac_evals: u64,
    pub factorizations: u64,
    pub accepted: u64,
    pub rejected: u64,
    /// "ok" or the failure in one sentence.
    pub status: String,
}

/// How many timed repetitions follow the first run.
#[derive(Clone, Copy, Debug)]
pub struct Timing {
    pub max_reps: usize,
}

impl Timing {
    pub(crate) fn reps(&self, first_s: f64) -> usize {
        let by_cost = if first_s < 0.05 {
            5
        } else if first_s < 0.5 {
            3
        } else if first_s < 3.0 {
            2
        } else {
            1
        };
        by_cost.min(self.max_reps).max(1)
    }
}

/// Largest |l − l_ref| / l0 over a grid (NaN when the lengths differ or any
/// difference is NaN).
pub(crate) fn max_rel(l: &[f64], l_ref: &[f64], l0: f64) -> f64 {
    if l.len() != l_ref.len() {
        return f64::NAN;
    }
    l.iter()
        .zip(l_ref)
        .map(|(a, b)| (a - b).abs() / l0)
        .fold(0.0, |m, e| {
            if e.is_nan() || m.is_nan() {
                f64::NAN
            } else {
                m.max(e)
            }
        })
}
