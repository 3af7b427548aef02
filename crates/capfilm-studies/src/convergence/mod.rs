//! `capfilm study convergence`: observed orders of every method.
//!
//! - fixed step (`deterministic.rs`): error of L(T) against Δt on the
//!   overdamped and the inertial two-particle problems (exact references);
//! - adaptive: error against rtol and against f-evaluations;
//! - stochastic (`sde.rs`): strong order on replayable paths,
//!   free-diffusion MSD, equipartition with the schemes' predicted bias.
//!
//! `measure.rs` runs every sweep; `outputs.rs` writes the CSVs and SVGs;
//! the typed result (`result.rs`) is assembled and rendered into REPORT.md
//! (template `REPORT.md.j2`) by `report.rs`; the thresholds are in
//! `limits.rs` (docs/DESIGN.md §13).

pub mod deterministic;
pub mod limits;
pub mod measure;
pub mod multirate;
pub mod outputs;
pub mod report;
pub mod result;
pub mod sde;

pub use measure::{
    equipartition_configs, measure, msd_cases, strong_configs, Results, StrongConfig,
};
pub use result::ConvergenceResult;

use crate::StudyOptions;
use capfilm::error::Result;
use std::path::Path;
use std::time::Instant;

/// Run the study into `out`.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<ConvergenceResult> {
    let start = Instant::now();
    let res = measure(opts)?;
    let wall = start.elapsed().as_secs_f64();
    outputs::write(out, &res)?;
    let r = report::result(&res, wall);
    report::write(out, &r)?;
    Ok(r)
}
