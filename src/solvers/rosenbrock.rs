//! TEMPORARY STUB (replaced by the Rosenbrock branch).
use super::{OdeSystem, Solver, SolverState, StepInfo, StepStats};
use crate::error::{Error, Result};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    Ros34pw2,
    Ros3p,
    Rodas4,
}

pub struct Rosenbrock {
    stats: StepStats,
}

impl Rosenbrock {
    pub fn new(
        _scheme: Scheme,
        _rtol: f64,
        _h_max: f64,
        _h_min: f64,
        _h_init: Option<f64>,
    ) -> Self {
        Rosenbrock {
            stats: StepStats::default(),
        }
    }
}

impl Solver for Rosenbrock {
    fn name(&self) -> &'static str {
        "rosenbrock"
    }
    fn order(&self) -> u32 {
        3
    }
    fn step(
        &mut self,
        _s: &mut dyn OdeSystem,
        _t: &mut f64,
        _y: &mut [f64],
        _ts: f64,
    ) -> Result<StepInfo> {
        Err(Error::Solver("rosenbrock: not built yet".into()))
    }
    fn invalidate(&mut self) {}
    fn dense(&mut self, _s: &mut dyn OdeSystem, _th: f64, _o: &mut [f64]) {}
    fn last_step(&self) -> (f64, f64) {
        (0.0, 0.0)
    }
    fn stats(&self) -> StepStats {
        self.stats
    }
    fn save(&self) -> SolverState {
        SolverState::default()
    }
    fn restore(&mut self, _s: &SolverState) {}
}
