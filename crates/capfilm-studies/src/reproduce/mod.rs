//! `capfilm reproduce`: the paper's figures from ensembles of seeds.
//!
//! Six systems (`data/scenes/{mono-80nm, mono-100nm, mono-120nm,
//! binary-80-100nm, binary-100-120nm, binary-80-120nm}.toml`), each run for
//! K seeds in parallel ([`capfilm::ensemble`]) with the protocol overrides of
//! [`PROTOCOL`] (then the user's `--set`s), into `DIR/runs/<system>/seed-k/`.
//! From those runs:
//!
//! - Fig. 1 (`fig1_iof_nbl_mono.{csv,svg}`): IOF and NBL against time of the
//!   three mono systems, mean and ±1 s.d. band over seeds;
//! - Fig. 2 (`fig2_iof_nbl_binary.{csv,svg}`): the same for the binary
//!   systems (80–100 first, the other two beside it);
//! - Fig. 3 (`fig3_rdf_mono-100nm.{csv,svg}`): g(r) of the final mono 100 nm
//!   structure (measured in [`crate::reproduce::rdf`]);
//! - Fig. 4a–c (`fig4{a,b,c}_rdf_<system>.{csv,svg}`): g(r) and the partials
//!   of the three binary systems;
//! - `snapshot_<system>.svg`: the final structure of seed 1;
//! - `final_structure.csv`, `plateau.csv`, `reproduce.json` and `CLAIMS.md`
//!   (every claim of the paper with our numbers and a verdict,
//!   [`crate::reproduce::claims`]).
//!
//! The per-system measures are in [`crate::reproduce::results`], the CSV
//! tables and Figs. 1–4 in [`crate::reproduce::figures`]; what the command
//! is asked to do in [`crate::reproduce::options`], the protocol and the
//! scenes in [`crate::reproduce::protocol`].

pub mod claim;
pub mod claims;
pub mod figures;
pub mod limits;
pub mod options;
pub mod protocol;
pub mod rdf;
pub mod results;
pub mod sensitivity;
pub mod structure_claims;

use crate::reproduce::figures::{
    figure3, figure4, timeseries_figure, write_final_table, write_plateau_table,
};
use crate::reproduce::results::{curves, initial_positions, plateau, structure_stats};
use capfilm::ensemble::{job_dir, run_jobs, EnsembleProgress, Job, SeedRun};
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use capfilm::output::plots::snapshot;
use capfilm::output::summary::write_json;
use capfilm::system::SimBox;
use std::time::Instant;

pub use crate::reproduce::figures::{write_csv, Field, CURVE_COLUMNS};
pub use crate::reproduce::limits::{EPS_SENSITIVITY, PLATEAU_TOLERANCE};
pub use crate::reproduce::options::{ReproduceOptions, MAX_SEEDS};
pub use crate::reproduce::protocol::{scene_for, PROTOCOL};
pub use crate::reproduce::rdf::{RDF_BINS, RDF_MAX_OVER_D};
pub use crate::reproduce::results::{
    first_crossing, interp, Curves, FinalStats, Plateau, SystemResult,
};

pub use capfilm::scene::systems::{SystemDef, SYSTEMS};

/// Progress of the whole reproduction (one bar).
pub type ProgressFn<'a> = &'a (dyn Fn(EnsembleProgress) + Sync);

/// Run the reproduction; returns its headline figures as JSON.
pub fn reproduce(opts: &ReproduceOptions, progress: ProgressFn) -> Result<serde_json::Value> {
    opts.check()?;
    let start = Instant::now();
    let systems = opts.selected();
    let runs_root = opts.out.join("runs");
    let mut jobs = Vec::new();
    let mut first_scene = Vec::new();
    for sys in &systems {
        for k in 1..=opts.seeds as u64 {
            let r = scene_for(sys, k, opts)?;
            if k == 1 {
                first_scene.push(r.clone());
            }
            jobs.push(Job {
                group: sys.name.to_string(),
                dir: job_dir(&runs_root, sys.name, k),
                resolved: r,
            });
        }
    }
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| Error::io("create the output directory", &opts.out, e))?;
    let results = run_jobs(&jobs, opts.reuse, progress)?;
    let sim_wall = start.elapsed().as_secs_f64();
    let mut out_sys = Vec::new();
    for (sys, r) in systems.iter().zip(&first_scene) {
        let runs: Vec<&SeedRun> = results.iter().filter(|x| x.group == sys.name).collect();
        let finals: Vec<Vec<[f64; 2]>> = runs.iter().map(|x| x.positions.clone()).collect();
        let c = curves(&runs)?;
        let rdf = rdf::metrics(r, &finals, sys.binary)?;
        let bbox = SimBox::new(r.side, r.scene.bbox.boundary);
        if let Some(x) = finals.first() {
            snapshot(
                &opts.out.join(format!("snapshot_{}.svg", sys.name)),
                x,
                &r.radii,
                &r.species,
                &bbox,
                &format!(
                    "{}: final structure of seed 1 at t = {:.3} µs",
                    sys.name,
                    1e6 * r.scene.output.t_end_s
                ),
            )?;
        }
        out_sys.push(SystemResult {
            name: sys.name.to_string(),
            binary: sys.binary,
            radii_m: r.species_radii.clone(),
            mean_diameter_m: 2.0 * r.radii.iter().sum::<f64>() / r.n as f64,
            n: r.n,
            seeds: runs.len(),
            plateau: plateau(&runs, &c)?,
            curves: c,
            initial: structure_stats(r, &initial_positions(r, opts.seeds)?)?,
            fin: structure_stats(r, &finals)?,
            rdf,
            run_wall_s: runs.iter().map(|x| x.wall_s()).sum(),
            resolved: Some(r.clone()),
        });
    }
    let mono: Vec<&SystemResult> = out_sys.iter().filter(|s| !s.binary).collect();
    let binary: Vec<&SystemResult> = out_sys.iter().filter(|s| s.binary).collect();
    let mut files = Vec::new();
    if opts.wants(1) && !mono.is_empty() {
        files.extend(timeseries_figure(
            &opts.out,
            "fig1_iof_nbl_mono",
            "Fig. 1: IOF and NBL of the mono-disperse systems",
            &mono,
        )?);
    }
    if opts.wants(2) && !binary.is_empty() {
        files.extend(timeseries_figure(
            &opts.out,
            "fig2_iof_nbl_binary",
            "Fig. 2: IOF and NBL of the binary systems",
            &binary,
        )?);
    }
    if opts.wants(3) {
        if let Some(s) = out_sys.iter().find(|s| s.name == "mono-100nm") {
            files.extend(figure3(&opts.out, s, &mono)?);
        }
    }
    if opts.wants(4) {
        for (k, s) in binary.iter().enumerate() {
            let letter = ["a", "b", "c"].get(k).copied().unwrap_or("x");
            files.extend(figure4(&opts.out, letter, s)?);
        }
    }
    write_final_table(&opts.out.join("final_structure.csv"), &out_sys, &results)?;
    write_plateau_table(&opts.out.join("plateau.csv"), &out_sys)?;
    let wall = start.elapsed().as_secs_f64();
    let report = claims::report(&out_sys, opts, wall);
    write_atomic(
        &opts.out.join("CLAIMS.md"),
        claims::render(&report)?.as_bytes(),
    )?;
    let claims = &report.claims;
    let reused = results.iter().filter(|r| r.reused).count();
    let summary = serde_json::json!({
        "protocol": PROTOCOL,
        "sets": opts.sets,
        "seeds": opts.seeds,
        "particles": opts.particles,
        "t_end_s": opts.t_end_s,
        "threads": rayon::current_num_threads(),
        "runs": results.len(),
        "runs_reused": reused,
        "wall_time_s": wall,
        "simulation_wall_time_s": sim_wall,
        "sum_of_run_wall_times_s": results.iter().map(|r| r.wall_s()).sum::<f64>(),
        "systems": out_sys,
        "claims": claims,
        "files": files,
        "limits": report.limits,
    });
    write_json(&opts.out.join("reproduce.json"), &summary)?;
    let verdicts: Vec<String> = claims
        .iter()
        .map(|c| format!("{}: {}", c.id, c.verdict))
        .collect();
    Ok(serde_json::json!({
        "headline": format!(
            "{} runs ({} systems × {} seeds{}) in {:.0} s wall; plateau met for {} of {} systems; verdicts: {}",
            results.len(),
            out_sys.len(),
            opts.seeds,
            if reused > 0 { format!(", {reused} read back") } else { String::new() },
            wall,
            out_sys.iter().filter(|s| s.plateau.met).count(),
            out_sys.len(),
            verdicts.join(", ")
        ),
        "wall_time_s": wall,
        "runs": results.len(),
        "files": files,
        "out": opts.out,
    }))
}

#[cfg(test)]
mod tests;
