//! One run of an ensemble: what `ensemble::run_jobs` runs and the SLURM
//! hand-off (`sweep::jobs`) submits.

use crate::scene::Resolved;
use std::path::PathBuf;

/// One run of an ensemble.
#[derive(Clone, Debug)]
pub struct Job {
    /// Group the job belongs to (a system or a study variant).
    pub group: String,
    /// The resolved scene (its `seed` is the job's seed).
    pub resolved: Resolved,
    /// Output directory of the run.
    pub dir: PathBuf,
}
