//! `capfilm study timestep`: do the time step, the tolerance, the maximum
//! step and the neighbour-rebuild policy change the paper's observables
//! beyond the seed-to-seed spread?
//!
//! A reduced paper scene (mono 100 nm, Table 1, 500 particles at coverage
//! 0.05, 4 seeds, 2 µs; `--quick`: 150 particles, 6 seeds, 1 µs, fewer
//! variants) is run as an ensemble for each setting:
//!
//! - `verlet` (the paper's scheme, inertial) at Δt ∈ {0.25, 0.5, 1, 2, 4}×1e-10 s;
//! - `rosenbrock` (inertial) at rtol ∈ {1e-2 … 1e-7};
//! - `rosenbrock` at rtol = 1e-2 (the reproduction protocol) with
//!   `solver.h_max_s` ∈ {1e-8, 1e-9, 1e-10} s (h_max bounds the O(h)
//!   splitting error of the Brownian increments, docs/DESIGN.md §4);
//! - the overdamped model (the reproduction protocol's) with rosenbrock at
//!   rtol ∈ {1e-3, 1e-2};
//! - the default method (`capfilm run`'s: the overdamped model, multirate
//!   with the embedded scene's settings) at rtol ∈ {1e-3, 1e-2, 3e-2, 1e-1}
//!   (`--quick`: 3e-2, the default's own), the source of `capfilm::setup::DEFAULT_RTOL`
//!   and `MULTIRATE_LOOSEST_CHECKED_RTOL`
//!   for that method;
//! - the neighbour-rebuild policy at rtol = 1e-2: `every-step` against
//!   `displacement` with `displacement_fraction` ∈ {0.1, 0.25, 0.5}.
//!
//! Observables: IOF and NBL at t_end/10 and t_end, and the final g(r)
//! (contact-peak height and the second-shell maximum, from
//! [`crate::reproduce::rdf`]). Each is compared with the finest setting of its
//! family and with the global reference (verlet, Δt = 0.25e-10 s): the
//! difference of ensemble means, that difference over the seed-to-seed s.d.,
//! Welch's z (difference over its standard error) and the z of the
//! differences paired by seed (every setting starts seed k from the same
//! placement).
//!
//! Per-run observables and the comparison of two settings are in
//! [`crate::timestep::measure`]; the typed result in `result` (written as
//! `timestep.json`), assembled by `report` and rendered into REPORT.md
//! from `REPORT.md.j2` (docs/DESIGN.md §13); the CSVs in `tables`, the
//! figures in `figures`; the thresholds in `limits`; the settings, the
//! study's size and the scenes in `settings`.

pub mod figures;
pub mod limits;
pub mod measure;
pub mod report;
pub mod result;
pub mod settings;
pub mod tables;

pub use limits::Z_RESOLVED;
pub use result::TimestepResult;
pub use settings::{scene, variants, Size, Variant, FULL, QUICK};

use crate::timestep::measure::measure;
use crate::timestep::report::RunCounts;
use crate::StudyOptions;
use capfilm::ensemble::{job_dir, run_jobs, EnsembleProgress, Job, SeedRun};
use capfilm::error::Result;
use std::path::Path;
use std::time::Instant;

/// Run the study into `out`.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<TimestepResult> {
    let start = Instant::now();
    let size = if opts.quick { QUICK } else { FULL };
    let vars = variants(opts.quick);
    let runs_root = out.join("runs");
    let mut jobs = Vec::new();
    let mut first = Vec::new();
    for var in &vars {
        for k in 1..=size.seeds as u64 {
            let r = scene(var, size, k, &opts.sets)?;
            if k == 1 {
                first.push(r.clone());
            }
            jobs.push(Job {
                group: var.name.clone(),
                dir: job_dir(&runs_root, &var.name, k),
                resolved: r,
            });
        }
    }
    let quiet = |_: EnsembleProgress| {};
    let results = run_jobs(&jobs, opts.reuse, &quiet)?;
    let mut measured = Vec::new();
    for (var, r) in vars.iter().zip(&first) {
        let runs: Vec<SeedRun> = results
            .iter()
            .filter(|x| x.group == var.name)
            .cloned()
            .collect();
        measured.push(measure(var, runs, r, size.t_end_s)?);
    }
    tables::write_runs(out, &measured)?;
    figures::write_figures(out, size, &measured)?;
    let counts = RunCounts {
        runs: results.len(),
        reused: results.iter().filter(|r| r.reused).count(),
        wall_runs_sum_s: results.iter().map(|r| r.wall_s()).sum::<f64>(),
        wall_s: start.elapsed().as_secs_f64(),
    };
    let res = report::result(opts, size, &measured, &counts)?;
    tables::write_summary(out, &res)?;
    report::write(out, &res)?;
    Ok(res)
}
