//! Sweeps: a scene × seeds × a grid of overrides, one resolved scene per
//! run in `DIR/runs/<id>/scene.resolved.toml` and `DIR/manifest.csv`, run
//! on a local pool ([`local`]) or handed to SLURM as a job array
//! ([`slurm`]); [`state`] tells what each run is doing from its folder (and
//! the queue), [`collect`] writes the aggregate tables.
//!
//! Every run is a plain `capfilm run` of its resolved scene with scheduled
//! checkpoints at the same interval on every engine, so a run's outputs do
//! not depend on where it ran, and a run stopped by SIGTERM resumes from
//! its last scheduled checkpoint bit-identically.

pub mod collect;
pub mod commands;
pub mod ids;
pub mod jobs;
pub mod local;
pub mod manifest;
pub mod plan;
pub mod slurm;
pub mod spec;
pub mod state;

pub use plan::{plan, prepare, Plan, RunDef};

/// Name of the run table in a sweep directory.
pub const MANIFEST: &str = "manifest.csv";
/// Copy of the sweep file in a sweep directory.
pub const SWEEP_COPY: &str = "sweep.toml";
/// The job-array script in a sweep directory.
pub const SBATCH: &str = "sweep.sbatch";
/// Exit status of a run, written into its folder when it ends (both engines).
pub const EXIT_CODE: &str = "exit_code";
/// Standard error of a run (both engines append to it).
pub const STDERR: &str = "stderr.log";
