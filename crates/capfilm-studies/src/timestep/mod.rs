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
//! figures in `figures`; the thresholds in `limits`.

pub mod figures;
pub mod limits;
pub mod measure;
pub mod report;
pub mod result;
pub mod tables;

pub use limits::Z_RESOLVED;
pub use result::TimestepResult;

use crate::timestep::measure::measure;
use crate::timestep::report::RunCounts;
use crate::StudyOptions;
use capfilm::ensemble::{job_dir, run_jobs, EnsembleProgress, Job, SeedRun};
use capfilm::error::Result;
use capfilm::scene::{Resolved, Scene, DEFAULT_SCENE};
use std::path::Path;
use std::time::Instant;

/// One setting of the study.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Family: "dt", "rtol", "h_max", "rebuild".
    pub family: &'static str,
    /// Short name (also the run directory).
    pub name: String,
    /// Human label.
    pub label: String,
    /// The setting's `--set` overrides.
    pub sets: Vec<String>,
}

fn v(family: &'static str, name: String, label: String, sets: &[String]) -> Variant {
    Variant {
        family,
        name,
        label,
        sets: sets.to_vec(),
    }
}

/// Size of the study: particles, seeds, end time.
#[derive(Clone, Copy, Debug)]
pub struct Size {
    pub particles: usize,
    pub seeds: usize,
    pub t_end_s: f64,
}

/// The full study's size.
pub const FULL: Size = Size {
    particles: 500,
    seeds: 4,
    t_end_s: 2e-6,
};
/// The `--quick` study's size.
pub const QUICK: Size = Size {
    particles: 150,
    seeds: 6,
    t_end_s: 1e-6,
};

const PROD: [&str; 2] = ["solver.method=\"rosenbrock\"", "solver.rtol=1e-2"];

/// The settings of the study (the first of each family is its finest).
pub fn variants(quick: bool) -> Vec<Variant> {
    let prod: Vec<String> = PROD.iter().map(|s| s.to_string()).collect();
    let mut out = Vec::new();
    let dts: &[f64] = if quick {
        &[0.5, 1.0, 2.0]
    } else {
        &[0.25, 0.5, 1.0, 2.0, 4.0]
    };
    for &f in dts {
        out.push(v(
            "dt",
            format!("verlet-dt{f}e-10"),
            format!("verlet Δt = {f}e-10 s"),
            &[
                "solver.method=\"verlet\"".into(),
                format!("solver.dt_s={f}e-10"),
            ],
        ));
    }
    let rtols: &[i32] = if quick {
        &[4, 3, 2]
    } else {
        &[7, 6, 5, 4, 3, 2]
    };
    for &k in rtols {
        out.push(v(
            "rtol",
            format!("rosenbrock-rtol1e-{k}"),
            format!("rosenbrock rtol = 1e-{k}"),
            &[
                "solver.method=\"rosenbrock\"".into(),
                format!("solver.rtol=1e-{k}"),
            ],
        ));
    }
    let hmax: &[i32] = if quick { &[9] } else { &[10, 9, 8] };
    for &k in hmax {
        let mut s = prod.clone();
        s.push(format!("solver.h_max_s=1e-{k}"));
        out.push(v(
            "h_max",
            format!("rosenbrock-hmax1e-{k}"),
            format!("rosenbrock rtol 1e-2, h_max = 1e-{k} s"),
            &s,
        ));
    }
    let od: &[i32] = if quick { &[2] } else { &[3, 2] };
    for &k in od {
        out.push(v(
            "model",
            format!("overdamped-rosenbrock-rtol1e-{k}"),
            format!("overdamped, rosenbrock rtol = 1e-{k}"),
            &[
                "dynamics.model=\"overdamped\"".into(),
                "solver.method=\"rosenbrock\"".into(),
                format!("solver.rtol=1e-{k}"),
            ],
        ));
    }
    let mut s = prod.clone();
    s.push("neighbors.rebuild=\"every-step\"".into());
    out.push(v(
        "rebuild",
        "rebuild-every-step".into(),
        "rosenbrock rtol 1e-2, rebuild every step".into(),
        &s,
    ));
    let fracs: &[f64] = if quick { &[0.25] } else { &[0.1, 0.25, 0.5] };
    for &f in fracs {
        let mut s = prod.clone();
        s.push("neighbors.rebuild=\"displacement\"".into());
        s.push(format!("neighbors.displacement_fraction={f}"));
        out.push(v(
            "rebuild",
            format!("rebuild-displacement{f}"),
            format!("rosenbrock rtol 1e-2, rebuild after {f} R_min"),
            &s,
        ));
    }
    out
}

/// The resolved scene of a variant and seed.
pub fn scene(variant: &Variant, size: Size, seed: u64, user: &[String]) -> Result<Resolved> {
    let mut sets = vec![
        format!("particles.count={}", size.particles),
        format!("output.t_end_s={:e}", size.t_end_s),
        "output.time_grid=\"log\"".into(),
        "output.interval_s=1e-8".into(),
        "output.points_per_decade=10".into(),
        "output.trajectory_interval_s=0".into(),
        "dynamics.model=\"inertial\"".into(),
    ];
    sets.extend(user.iter().cloned());
    sets.extend(variant.sets.iter().cloned());
    sets.push(format!("seed={seed}"));
    Scene::from_toml_with_sets(DEFAULT_SCENE, "data/scenes/mono-100nm.toml", &sets)?.resolve()
}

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
