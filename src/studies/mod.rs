//! Studies (OrdinaryDiffEq/DiffEqDevTools style): each is a data producer,
//! a function of (problem, set of methods, tolerances or steps) returning
//! tables that are written as CSV, drawn as SVG and summarised in a
//! Markdown report under `validation/<study>/`.
//!
//! `capfilm study NAME [--out DIR] [--quick]` runs one; `--quick` is the
//! cheap variant the tests run in CI.

pub mod analyze;
pub mod convergence;
pub mod convergence_det;
pub mod convergence_report;
pub mod convergence_sde;
pub mod convergence_text;
pub mod ensemble;
pub mod floor;
pub mod lammps;
pub mod lammps_bench;
pub mod performance;
pub mod performance_config;
pub mod performance_methods;
pub mod performance_neighbors;
pub mod performance_outputs;
pub mod performance_report;
pub mod performance_scaling;
pub mod performance_targets;
pub mod quadrature;
pub mod report;
pub mod reproduce;
pub mod reproduce_claims;
pub mod reproduce_claims_structure;
pub mod reproduce_figures;
pub mod reproduce_rdf;
pub mod reproduce_results;
pub mod reproduce_sensitivity;
pub mod stability;
pub mod stability_linear;
pub mod stability_measure;
pub mod stability_report;
pub mod timestep;
pub mod timestep_measure;
pub mod timestep_report;
pub mod two_particle;
pub mod two_particle_cases;
pub mod two_particle_study;
pub mod two_particle_study_output;
pub mod two_particle_study_overrides;
pub mod two_particle_study_parts;
pub mod work_precision;
pub mod work_precision_ode;
pub mod work_precision_problems;
pub mod work_precision_runner;
pub mod work_precision_sampling;
pub mod work_precision_summary;

use crate::error::{Error, Result};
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
}

/// Names of the studies `capfilm study` knows.
pub const STUDIES: [&str; 6] = [
    "two-particle",
    "convergence",
    "work-precision",
    "stability",
    "timestep",
    "performance",
];

/// Default output directory of a study: `validation/<name>`.
pub fn default_out(name: &str) -> PathBuf {
    Path::new("validation").join(name)
}

/// Run the study `name` into `out`; returns its headline figures as JSON.
pub fn run_study(name: &str, out: &Path, opts: &StudyOptions) -> Result<serde_json::Value> {
    std::fs::create_dir_all(out).map_err(|e| Error::io("create the output directory", out, e))?;
    match name {
        "two-particle" => two_particle_study::run(out, opts),
        "convergence" => convergence::run(out, opts),
        "work-precision" => work_precision::run(out, opts),
        "stability" => stability::run(out, opts),
        "timestep" => timestep::run(out, opts),
        "performance" => performance::run(out, opts),
        other => Err(Error::Input(format!(
            "unknown study '{other}' (allowed: {})",
            STUDIES.join(", ")
        ))),
    }
}
