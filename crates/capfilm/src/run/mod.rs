//! `capfilm run`: the main job. Drives a [`Simulation`] to `t_end`, observes
//! the structure at the output times, and writes the outputs of docs/DESIGN.md §6:
//! `scene.resolved.toml`, `timeseries.csv`, `trajectory.xyz`, `final.csv`,
//! `rdf.csv`, `summary.json`, SVG figures and checkpoints.
//!
//! Every file is written so that a run killed at any moment leaves only
//! parseable files: whole-file outputs go through a temporary name and a
//! rename; `timeseries.csv` rows and `trajectory.xyz` frames are appended
//! whole. `run --resume DIR` truncates them to what the last checkpoint had
//! written and continues bit-identically.
//!
//! The final outputs (`final.csv`, `rdf.csv`, the figures, `summary.json`)
//! are written by the child module `final_outputs.rs`.

mod final_outputs;
mod record;
pub mod stop;

use crate::analysis::{self, Structure};
use crate::error::{Error, Result};
use crate::neighbors::{delaunay, Triangulation};
use crate::output::atomic::{write_atomic, AppendCsv};
use crate::output::checkpoint::{self, CheckpointMeta};
use crate::output::csv_out::read_table;
use crate::output::xyz::XyzWriter;
use crate::scene::{OutputSpec, Resolved, TimeGrid};
use crate::simulation::Simulation;
use crate::system::SimBox;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Columns of `timeseries.csv`.
pub const TIMESERIES_HEADER: [&str; 15] = [
    "t_s",
    "iof",
    "nbl",
    "mean_coordination",
    "clusters",
    "largest_cluster",
    "psi6",
    "accepted_steps",
    "rejected_steps",
    "h_s",
    "f_evals",
    "jac_evals",
    "factorizations",
    "rebuilds",
    "potential_J",
];

/// Name of the scheduled checkpoint in a run directory.
pub const CHECKPOINT: &str = "checkpoint.bin";
/// Name of the checkpoint written when a run fails.
pub const CHECKPOINT_LAST_GOOD: &str = "checkpoint-last-good.bin";

/// Test hook: when this environment variable holds a positive integer k, the
/// process exits with status [`STOP_EXIT_CODE`] right after writing its k-th
/// scheduled checkpoint (counted from the start of this process, so a
/// resumed run counts afresh), leaving the run directory exactly as a kill
/// at that instant would. Used by the restart tests to interrupt a run at a
/// deterministic point; not meant for users.
pub const STOP_AFTER_CHECKPOINTS_ENV: &str = "CAPFILM_STOP_AFTER_CHECKPOINTS";
/// Exit status of a run stopped by [`STOP_AFTER_CHECKPOINTS_ENV`].
pub const STOP_EXIT_CODE: i32 = 3;

fn stop_after_checkpoints() -> Result<Option<u64>> {
    match std::env::var(STOP_AFTER_CHECKPOINTS_ENV) {
        Err(_) => Ok(None),
        Ok(v) => match v.trim().parse::<u64>() {
            Ok(k) if k > 0 => Ok(Some(k)),
            _ => Err(Error::Input(format!(
                "environment variable {STOP_AFTER_CHECKPOINTS_ENV} = '{v}' must be a positive integer (a test hook: stop after that many checkpoints)"
            ))),
        },
    }
}

/// What the progress callback sees.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub t: f64,
    pub t_end: f64,
    pub steps: u64,
    pub wall_s: f64,
}

/// Result of a run.
#[derive(Clone, Debug)]
pub struct RunReport {
    pub out_dir: PathBuf,
    pub summary: serde_json::Value,
    pub final_structure: Structure,
    /// Set when the run ended before `output.t_end_s` (the final outputs
    /// are at that time).
    pub stopped_early: Option<EarlyStop>,
}

/// Output times: linear (every `interval_s`, plus `t_end_s`) or log
/// (`points_per_decade` from `interval_s` to `t_end_s`), always starting at 0.
pub fn output_times(o: &OutputSpec) -> Vec<f64> {
    let mut t = vec![0.0];
    match o.time_grid {
        TimeGrid::Linear => {
            let k = (o.t_end_s / o.interval_s).round().max(1.0) as u64;
            for i in 1..=k {
                let ti = i as f64 * o.interval_s;
                if ti < o.t_end_s * (1.0 - 1e-12) {
                    t.push(ti);
                }
            }
        }
        TimeGrid::Log => {
            let decades = (o.t_end_s / o.interval_s).log10();
            let m = (decades * o.points_per_decade as f64).ceil().max(0.0) as u64;
            for i in 0..m {
                let ti = o.interval_s * 10f64.powf(i as f64 / o.points_per_decade as f64);
                if ti < o.t_end_s * (1.0 - 1e-12) {
                    t.push(ti);
                }
            }
        }
    }
    t.push(o.t_end_s);
    t
}

/// Which output indices also get a trajectory frame.
fn frame_stride(o: &OutputSpec) -> Option<u64> {
    match (o.trajectory_interval_s, o.time_grid) {
        (Some(ti), _) if ti <= 0.0 => None,
        (Some(ti), TimeGrid::Linear) => Some((ti / o.interval_s).round().max(1.0) as u64),
        (_, _) => Some(1),
    }
}

fn checkpoint_time(o: &OutputSpec, k: u64) -> f64 {
    match o.checkpoint_interval_s {
        Some(c) => (k + 1) as f64 * c,
        None => f64::INFINITY,
    }
}

/// Structure measures of the current configuration.
pub fn observe(sim: &Simulation) -> Result<Structure> {
    let p = &sim.system().particles;
    let x = sim.positions();
    let bbox = &sim.system().bbox;
    let tri = sim.rebuilder().triangulation_at(x, bbox);
    let tol = sim.resolved().scene.analysis.bond_tolerance;
    measure_with(tri, x, &p.radius, &p.species, bbox, tol)
}

/// The structure measures at `x` on `tri`, the last re-triangulation's
/// mesh repaired to x where there is one (the same triangulation as
/// spade's, far cheaper), else on spade's: [`observe`], and an output's
/// analysis on the helper thread (`record.rs`).
fn measure_with(
    tri: Option<Triangulation>,
    x: &[[f64; 2]],
    radius: &[f64],
    species: &[u8],
    bbox: &SimBox,
    bond_tolerance: f64,
) -> Result<Structure> {
    let tri = match tri {
        Some(t) => t,
        None => delaunay(x, bbox)?,
    };
    analysis::measure(x, radius, species, bbox, &tri, bond_tolerance)
}

struct Writers {
    ts: AppendCsv,
    xyz: Option<XyzWriter>,
    rows: Vec<Vec<f64>>,
    /// Outputs analysed on the helper thread (`record.rs`).
    background: record::Background,
}

fn ensure_dir(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|e| Error::io("create the output directory", out, e))?;
    let probe = out.join(".capfilm-write-test");
    std::fs::write(&probe, b"")
        .map_err(|e| Error::io("write into the output directory", out, e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Run a resolved scene from t = 0 into `out`.
pub fn run(r: &Resolved, out: &Path, progress: &mut dyn FnMut(Progress)) -> Result<RunReport> {
    let mut sim = Simulation::new(r)?;
    ensure_dir(out)?;
    write_atomic(
        &out.join("scene.resolved.toml"),
        r.scene.to_toml().as_bytes(),
    )?;
    // outputs of an earlier run in the same directory would otherwise sit
    // beside this run's files (and pass for its results if it fails)
    for stale in [
        CHECKPOINT,
        CHECKPOINT_LAST_GOOD,
        "final.csv",
        "rdf.csv",
        "summary.json",
        "trajectory.xyz",
        "iof_nbl.svg",
        "rdf.svg",
        "snapshot.svg",
    ] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    let o = &r.scene.output;
    let stride = frame_stride(o);
    let mut w = Writers {
        ts: AppendCsv::create(&out.join("timeseries.csv"), &TIMESERIES_HEADER)?,
        xyz: match stride {
            Some(_) => Some(XyzWriter::create(&out.join("trajectory.xyz"))?),
            None => None,
        },
        rows: Vec::new(),
        background: record::Background::default(),
    };
    sim.rebuild()?;
    record::record(&sim, &mut w, 0, stride)?;
    drive(sim, out, w, 1, 0, Duration::ZERO, progress)
}

/// Continue a run from the checkpoint in `dir`.
pub fn resume(dir: &Path, progress: &mut dyn FnMut(Progress)) -> Result<RunReport> {
    let path = [CHECKPOINT, CHECKPOINT_LAST_GOOD]
        .iter()
        .map(|n| dir.join(n))
        .find(|p| p.exists())
        .ok_or_else(|| Error::Input(format!("run --resume: no checkpoint ('{CHECKPOINT}') in '{}'; set output.checkpoint_interval_s to write checkpoints", dir.display())))?;
    let (meta, y) = checkpoint::read(&path)?;
    let scene = crate::scene::toml_error::scene_from_labelled_toml(
        &meta.scene_toml,
        &format!("the scene stored in checkpoint '{}'", path.display()),
        &path.display().to_string(),
    )?;
    let r = scene.resolve()?;
    let mut sim = Simulation::with_state(&r, meta.t, y)
        .map_err(|e| Error::Input(format!("checkpoint '{}': {e}", path.display())))?;
    sim.restore(&meta)?;
    let stride = frame_stride(&r.scene.output);
    let ts_path = dir.join("timeseries.csv");
    let ts = AppendCsv::open_truncated(&ts_path, &TIMESERIES_HEADER, meta.rows_written)?;
    let xyz = match stride {
        Some(_) => Some(XyzWriter::open_truncated(
            &dir.join("trajectory.xyz"),
            meta.frames_written,
        )?),
        None => None,
    };
    let (_, rows) = read_table(&ts_path)?;
    let w = Writers {
        ts,
        xyz,
        rows,
        background: record::Background::default(),
    };
    drive(
        sim,
        dir,
        w,
        meta.next_output,
        meta.next_checkpoint,
        Duration::from_secs_f64(meta.wall_s),
        progress,
    )
}

#[allow(clippy::too_many_arguments)]
fn drive(
    mut sim: Simulation,
    out: &Path,
    mut w: Writers,
    mut next_out: u64,
    mut next_ckpt: u64,
    wall_before: Duration,
    progress: &mut dyn FnMut(Progress),
) -> Result<RunReport> {
    let stop_after = stop_after_checkpoints()?;
    let mut checkpoints_written = 0u64;
    let start = Instant::now();
    let o = sim.resolved().scene.output.clone();
    let times = output_times(&o);
    let stride = frame_stride(&o);
    let mut out_time = Duration::ZERO;
    let mut last_progress = Instant::now();
    while (next_out as usize) < times.len() {
        let t_out = times[next_out as usize];
        let t_ck = checkpoint_time(&o, next_ckpt);
        let t_stop = t_out.min(t_ck);
        while sim.t() < t_stop {
            if stop::requested() {
                let _ = record::settle(&mut w);
                return Err(stopped(&sim, out, next_ckpt));
            }
            if let Err(e) = sim.step(t_stop) {
                // the rows before the failure are written (an error of a
                // pending analysis aside: the step's error is the report)
                let _ = record::settle(&mut w);
                return Err(fail(
                    &mut sim,
                    out,
                    &w,
                    next_out,
                    next_ckpt,
                    wall_before + start.elapsed(),
                    e,
                ));
            }
            if last_progress.elapsed().as_secs_f64() > 0.2 {
                last_progress = Instant::now();
                progress(Progress {
                    t: sim.t(),
                    t_end: o.t_end_s,
                    steps: sim.steps(),
                    wall_s: (wall_before + start.elapsed()).as_secs_f64(),
                });
            }
        }
        let t0 = Instant::now();
        if sim.t() >= t_out {
            let s = record::record(&sim, &mut w, next_out, stride)?;
            next_out += 1;
            let aggregated = s.as_ref().and_then(|s| aggregated(&sim, s));
            if let Some(stop) = collapsed(&sim).or(aggregated) {
                record::settle(&mut w)?;
                out_time += t0.elapsed();
                let wall = wall_before + start.elapsed();
                return final_outputs::finish(&mut sim, out, &w, wall, out_time, Some(stop));
            }
        }
        if sim.t() >= t_ck {
            record::settle(&mut w)?;
            sim.rebuild()?;
            next_ckpt += 1;
            write_checkpoint(
                &sim,
                &out.join(CHECKPOINT),
                &w,
                next_out,
                next_ckpt,
                wall_before + start.elapsed(),
            )?;
            checkpoints_written += 1;
            if stop_after == Some(checkpoints_written) {
                std::process::exit(STOP_EXIT_CODE);
            }
        }
        out_time += t0.elapsed();
    }
    record::settle(&mut w)?;
    let wall = wall_before + start.elapsed();
    final_outputs::finish(&mut sim, out, &w, wall, out_time, None)
}

/// Why a run ended before `output.t_end_s` (`output.stop_at_overlap`,
/// `output.stop_at_largest_cluster`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum EarlyStop {
    /// The film collapsed: a contact overlaps beyond the limit.
    Overlap {
        /// The largest overlap over the smaller radius at the stop.
        overlap: f64,
        /// Its pair (particle ids).
        pair: [u32; 2],
        /// The limit it passed.
        limit: f64,
    },
    /// The film aggregated: the largest cluster holds at least the limit's
    /// share of the particles.
    Aggregated {
        /// Particles in the largest cluster at the stop.
        largest_cluster: usize,
        /// Its share of all particles.
        fraction: f64,
        /// The limit it reached.
        limit: f64,
    },
}

impl EarlyStop {
    /// One sentence: why the run stopped.
    pub fn reason(&self) -> String {
        match self {
            EarlyStop::Overlap {
                overlap,
                pair,
                limit,
            } => format!(
                "a contact overlaps by {overlap:.3} of the smaller radius (particles {} and {}), beyond output.stop_at_overlap = {limit}",
                pair[0], pair[1]
            ),
            EarlyStop::Aggregated {
                largest_cluster,
                fraction,
                limit,
            } => format!(
                "the largest cluster holds {largest_cluster} particles ({fraction:.3} of all), at least output.stop_at_largest_cluster = {limit}"
            ),
        }
    }
}

/// The early stop of `output.stop_at_overlap`, if on and passed now.
fn collapsed(sim: &Simulation) -> Option<EarlyStop> {
    let limit = sim.resolved().scene.output.stop_at_overlap;
    if limit <= 0.0 {
        return None;
    }
    let p = &sim.system().particles;
    analysis::largest_overlap(sim.positions(), &p.radius, &sim.system().bbox)
        .filter(|&(o, _)| o > limit)
        .map(|(overlap, pair)| EarlyStop::Overlap {
            overlap,
            pair,
            limit,
        })
}

/// The early stop of `output.stop_at_largest_cluster`, if on and reached by
/// the output just recorded (`s`, its structure).
fn aggregated(sim: &Simulation, s: &Structure) -> Option<EarlyStop> {
    let limit = sim.resolved().scene.output.stop_at_largest_cluster;
    let n = sim.n();
    if limit <= 0.0 || n == 0 {
        return None;
    }
    let fraction = s.largest_cluster as f64 / n as f64;
    (fraction >= limit).then_some(EarlyStop::Aggregated {
        largest_cluster: s.largest_cluster,
        fraction,
        limit,
    })
}

fn write_checkpoint(
    sim: &Simulation,
    path: &Path,
    w: &Writers,
    next_out: u64,
    next_ckpt: u64,
    wall: Duration,
) -> Result<()> {
    w.ts.sync()?;
    if let Some(x) = &w.xyz {
        x.sync()?;
    }
    let meta = CheckpointMeta {
        version: checkpoint::VERSION,
        scene_toml: sim.resolved().scene.to_toml(),
        t: sim.t(),
        steps: sim.steps(),
        solver: sim.solver().save(),
        noise: sim.noise_state(),
        rebuilds: sim.rebuilder().builds,
        rows_written: w.ts.rows(),
        frames_written: w.xyz.as_ref().map_or(0, |x| x.frames()),
        next_output: next_out,
        next_checkpoint: next_ckpt,
        step_sizes: sim.step_sizes().clone(),
        wall_s: wall.as_secs_f64(),
    };
    checkpoint::write(path, &meta, sim.y())
}

/// Turn a step failure into one sentence naming time, particle and force,
/// after saving the last good state.
fn fail(
    sim: &mut Simulation,
    out: &Path,
    w: &Writers,
    next_out: u64,
    next_ckpt: u64,
    wall: Duration,
    e: Error,
) -> Error {
    let saved = write_checkpoint(
        sim,
        &out.join(CHECKPOINT_LAST_GOOD),
        w,
        next_out,
        next_ckpt,
        wall,
    );
    let where_saved = match saved {
        Ok(()) => format!(
            "the last good state (t = {:e} s) is in '{}'",
            sim.t(),
            out.join(CHECKPOINT_LAST_GOOD).display()
        ),
        Err(s) => format!("the last good state could not be saved ({s})"),
    };
    match e {
        Error::NonFinite { method, t, h, component } => Error::Solver(format!(
            "the run stopped at t = {t:e} s: {method} produced a non-finite value in the step of h = {h:e} s at {}; {where_saved}",
            sim.describe_component(component)
        )),
        Error::Diverged { particle, .. } => {
            let forces = sim.describe_component(2 * particle);
            Error::Solver(format!("the run stopped at t = {:e} s: {e}; {forces}; {where_saved}", sim.t()))
        }
        other => Error::Solver(format!("the run stopped at t = {:e} s: {other}; {where_saved}", sim.t())),
    }
}

/// The error of a run stopped by SIGTERM ([`stop`]): nothing is written; the
/// last scheduled checkpoint (if any) is where `run --resume` continues.
fn stopped(sim: &Simulation, out: &Path, next_ckpt: u64) -> Error {
    let o = &sim.resolved().scene.output;
    let resume = if next_ckpt > 0 && out.join(CHECKPOINT).exists() {
        format!(
            "continue from the last scheduled checkpoint (t = {:e} s) with 'capfilm run --resume {}'",
            checkpoint_time(o, next_ckpt - 1),
            out.display()
        )
    } else {
        "no scheduled checkpoint was written yet, so a new run starts from t = 0".to_string()
    };
    Error::Solver(format!(
        "the run in '{}' stopped on SIGTERM at t = {:e} s; {resume}",
        out.display(),
        sim.t()
    ))
}

#[cfg(test)]
mod tests {
    use crate::neighbors::delaunay;
    use crate::scene::paper_scheme_with;

    /// The structure measures' triangulation (the last mesh repaired to the
    /// current positions) is spade's, at the random start and as the film
    /// moves, before and after re-triangulations.
    #[test]
    fn observed_triangulation_equals_spades() {
        let sets = paper_scheme_with(&["solver.dt_s=1e-10".into()]);
        let r = crate::init::clustered::paper_scene(500, &sets).unwrap();
        let mut sim = crate::simulation::Simulation::new(&r).unwrap();
        sim.rebuild().unwrap();
        // comparisons whose mesh came from a re-triangulation since the
        // previous comparison (not only from the first build)
        let (mut after_rebuild, mut builds) = (0, sim.rebuilder().builds);
        for step in 0..400 {
            if step % 40 == 0 {
                let (x, bbox) = (sim.positions(), &sim.system().bbox);
                let repaired = sim.rebuilder().triangulation_at(x, bbox);
                let fresh = delaunay(x, bbox).unwrap();
                assert_eq!(repaired.as_ref(), Some(&fresh), "step {step}");
                after_rebuild += usize::from(sim.rebuilder().builds > builds);
                builds = sim.rebuilder().builds;
            }
            sim.step(1.0).unwrap();
        }
        assert!(
            after_rebuild >= 3,
            "{after_rebuild} of 10 comparisons followed a rebuild"
        );
    }
}
