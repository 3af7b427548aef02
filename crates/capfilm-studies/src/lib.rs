//! Studies (OrdinaryDiffEq/DiffEqDevTools style): each is a data producer,
//! a function of (problem, set of methods, tolerances or steps) returning
//! tables that are written as CSV, drawn as SVG and summarised in a
//! Markdown report under `validation/<study>/`.
//!
//! `capfilm study NAME [--out DIR] [--quick]` runs one; `--quick` is the
//! cheap variant the tests run in CI.

// Tables index several columns with one loop variable on purpose (as in the core).
#![allow(clippy::needless_range_loop)]

pub mod convergence;
pub mod performance;
pub mod report;
pub mod reproduce;
pub mod screening;
pub mod stability;
pub mod template;
pub mod timestep;
pub mod two_particle;
pub mod work_precision;

use capfilm::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Options shared by every study.
#[derive(Clone, Debug, Default)]
pub struct StudyOptions {
    /// Cheap variant (CI tests): fewer tolerances, steps, seeds, particles.
    pub quick: bool,
    /// `--set` overrides applied to every scene the study builds.
    pub sets: Vec<String>,
    /// Ensemble studies (`timestep`): read back finished runs of identical
    /// resolved scenes in `DIR/runs` instead of running them again.
    pub reuse: bool,
    /// Run only these variants of the study (screening: rule names); the
    /// others are read back where finished (`--variant`). Empty: all.
    pub variants: Vec<String>,
}

/// Names of the studies `capfilm study` knows.
pub const STUDIES: [&str; 7] = [
    "two-particle",
    "convergence",
    "work-precision",
    "stability",
    "timestep",
    "performance",
    "screening",
];

/// Default output directory of a study: `validation/<name>`; the
/// screening study belongs to the reproduction: `paper/screening`.
pub fn default_out(name: &str) -> PathBuf {
    match name {
        "screening" => Path::new("paper").join(name),
        _ => Path::new("validation").join(name),
    }
}

/// Run the study `name` into `out`; returns its headline figures as JSON.
pub fn run_study(name: &str, out: &Path, opts: &StudyOptions) -> Result<serde_json::Value> {
    std::fs::create_dir_all(out).map_err(|e| Error::io("create the output directory", out, e))?;
    match name {
        "two-particle" => two_particle::run(out, opts).and_then(|r| r.summary_json()),
        "convergence" => convergence::run(out, opts).and_then(|r| r.summary_json()),
        "work-precision" => work_precision::run(out, opts).and_then(|r| r.summary_json()),
        "stability" => stability::run(out, opts).and_then(|r| r.summary_json()),
        "timestep" => timestep::run(out, opts).and_then(|r| r.summary_json()),
        "performance" => performance::run(out, opts).and_then(|r| r.summary_json()),
        "screening" => screening::run(out, opts).and_then(|r| r.summary_json()),
        other => Err(Error::Input(format!(
            "unknown study '{other}' (allowed: {})",
            STUDIES.join(", ")
        ))),
    }
}
