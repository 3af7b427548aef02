//! The map of `capfilm study stability`: its axes over (k_p, d_min), the
//! fixed-step methods on it, and one measured cell per pair and method.

use crate::stability::limits::{FULL_REL_WIDTH, FULL_STEPS, QUICK_REL_WIDTH, QUICK_STEPS};
use crate::stability::measure::{resting_pair, Bracket, RestingPair};
use crate::StudyOptions;
use capfilm::error::Result;
use capfilm::scene::Method;

/// The fixed-step methods of the map.
pub const METHODS: [Method; 5] = [
    Method::Euler,
    Method::VerletExplicit,
    Method::Verlet,
    Method::Heun,
    Method::Rk4,
];

/// One map cell for one method.
#[derive(Clone, Debug)]
pub struct Cell {
    pub k_p: f64,
    pub d_min: f64,
    pub method: Method,
    pub predicted: f64,
    /// Midpoint of the measured bracket.
    pub measured: f64,
    pub bracket: Bracket,
}

/// Map axes of the full or quick study. k_p starts at 0.3 N/m: below
/// 2πγ sin²φ = 0.113 N/m (plus the vdW share) no resting contact exists,
/// the 1/L attraction beats the spring at every overlap.
pub fn axes(quick: bool) -> (Vec<f64>, Vec<f64>) {
    if quick {
        (vec![1.0, 100.0], vec![0.4e-9, 4e-9])
    } else {
        (
            vec![0.3, 1.0, 10.0, 100.0],
            vec![0.2e-9, 0.4e-9, 1e-9, 4e-9],
        )
    }
}

/// Steps per stability run and relative bisection width.
pub fn run_length(quick: bool) -> (usize, f64) {
    if quick {
        (QUICK_STEPS, QUICK_REL_WIDTH)
    } else {
        (FULL_STEPS, FULL_REL_WIDTH)
    }
}

/// The map: every (k_p, d_min) pair and method.
pub fn map(opts: &StudyOptions) -> Result<(Vec<RestingPair>, Vec<Cell>)> {
    let (kps, dmins) = axes(opts.quick);
    let (steps, rel) = run_length(opts.quick);
    let mut pairs = Vec::new();
    let mut cells = Vec::new();
    for &k in &kps {
        for &d in &dmins {
            let rp = resting_pair(k, d, opts)?;
            for m in METHODS {
                let bracket = rp.measured(m, steps, rel)?;
                cells.push(Cell {
                    k_p: k,
                    d_min: d,
                    method: m,
                    predicted: rp.predicted(m),
                    measured: bracket.mid(),
                    bracket,
                });
            }
            pairs.push(rp);
        }
    }
    Ok((pairs, cells))
}
