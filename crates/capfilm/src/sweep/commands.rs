//! The `capfilm sweep` commands: start a sweep on an engine, and `status`,
//! `collect`, `submit --missing` on its directory. Each returns one JSON
//! object (what `--json` prints) with a `headline` sentence.

use super::collect::{not_done, write_tables, FINAL_TABLE, MEANS_TABLE};
use super::manifest::Manifest;
use super::plan::{check_out, plan, prepare};
use super::slurm::{self, SlurmOptions};
use super::spec::SlurmSpec;
use super::state::{self, RunState};
use crate::error::{Error, Result};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Where the runs go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    Local,
    Slurm,
}

impl std::str::FromStr for Engine {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "local" => Ok(Engine::Local),
            "slurm" => Ok(Engine::Slurm),
            _ => Err(format!("--engine '{s}' is not an engine: local or slurm")),
        }
    }
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).map_err(|e| Error::io("find the absolute path of", p, e))
}

fn read_manifest(dir: &Path) -> Result<Manifest> {
    let p = dir.join(super::MANIFEST);
    if !p.exists() {
        return Err(Error::Input(format!(
            "'{}' holds no sweep ({} missing); start one with 'capfilm sweep SWEEP.toml --out {}'",
            dir.display(),
            super::MANIFEST,
            dir.display()
        )));
    }
    Manifest::read(&p)
}

/// The state of every run of the sweep in `dir` (queue first, then folder).
pub fn states(dir: &Path, m: &Manifest) -> Result<Vec<RunState>> {
    let q = slurm::queue(dir, m.rows.len())?;
    Ok(m.rows
        .iter()
        .zip(q)
        .map(|(r, q)| q.unwrap_or_else(|| state::of_folder(&dir.join("runs").join(&r.id))))
        .collect())
}

fn counts(states: &[RunState]) -> Value {
    let mut c = serde_json::Map::new();
    for s in [
        RunState::Pending,
        RunState::Running,
        RunState::Done,
        RunState::Failed,
        RunState::Stopped,
        RunState::Missing,
    ] {
        c.insert(
            s.name().into(),
            json!(states.iter().filter(|x| **x == s).count()),
        );
    }
    Value::Object(c)
}

fn count_line(states: &[RunState]) -> String {
    let c = counts(states);
    let parts: Vec<String> = c
        .as_object()
        .map(|o| {
            o.iter()
                .filter(|(_, v)| v.as_u64() != Some(0))
                .map(|(k, v)| format!("{v} {k}"))
                .collect()
        })
        .unwrap_or_default();
    format!("{} runs: {}", states.len(), parts.join(", "))
}

fn update_manifest(dir: &Path, m: &mut Manifest, states: &[RunState]) -> Result<()> {
    for (r, s) in m.rows.iter_mut().zip(states) {
        r.status = s.name().into();
    }
    m.write(&dir.join(super::MANIFEST))
}

/// `capfilm sweep SWEEP.toml --out DIR --engine E`.
pub fn start(
    sweep: &Path,
    out: &Path,
    engine: Engine,
    flags: &SlurmSpec,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Value> {
    let p = plan(sweep)?;
    check_out(&p, out)?;
    let n = p.runs.len();
    match engine {
        Engine::Local => {
            prepare(&p, out)?;
            let o = super::local::run(&p, out, progress)?;
            let mut m = read_manifest(out)?;
            let st = states(out, &m)?;
            update_manifest(out, &mut m, &st)?;
            let bad = not_done(out, &m, &st);
            if !bad.is_empty() {
                return Err(incomplete(out, &bad, n));
            }
            write_tables(out, &m, &st)?;
            Ok(json!({
                "engine": "local",
                "dir": out.display().to_string(),
                "runs": n,
                "ran": o.ran,
                "resumed": o.resumed,
                "already_done": o.already_done,
                "tables": [FINAL_TABLE, MEANS_TABLE],
                "headline": format!("{n} runs done ({} run, {} resumed, {} already done); tables in {}", o.ran, o.resumed, o.already_done, out.join(FINAL_TABLE).display()),
            }))
        }
        Engine::Slurm => {
            let opts = SlurmOptions::merge(&p.spec.slurm, flags);
            let abs = absolute(out)?;
            slurm::check(&opts, &abs)?;
            slurm::require("sbatch")?;
            prepare(&p, out)?;
            slurm::write_script(&abs, n, &opts)?;
            // runs already done (an extended sweep in the same --out) are not submitted
            let done: Vec<bool> = p
                .runs
                .iter()
                .map(|r| super::plan::is_done(&out.join("runs").join(&r.id), &r.scene_toml))
                .collect();
            let idx: Vec<usize> = (0..n).filter(|&k| !done[k]).collect();
            if idx.is_empty() {
                return Ok(json!({
                    "engine": "slurm",
                    "dir": out.display().to_string(),
                    "runs": n,
                    "submitted": 0,
                    "headline": format!("all {n} runs are done; nothing submitted; the tables: 'capfilm sweep collect {}'", out.display()),
                }));
            }
            let array = if idx.len() == n {
                None
            } else {
                let mut a = slurm::index_list(&idx);
                if let Some(k) = slurm::throttle(&abs) {
                    a.push_str(&format!("%{k}"));
                }
                Some(a)
            };
            let job = slurm::submit(&abs, array.as_deref())?;
            let mut m = read_manifest(out)?;
            let st: Vec<RunState> = m
                .rows
                .iter()
                .map(|r| match state::of_folder(&out.join("runs").join(&r.id)) {
                    RunState::Done => RunState::Done,
                    _ => RunState::Pending,
                })
                .collect();
            update_manifest(out, &mut m, &st)?;
            Ok(json!({
                "engine": "slurm",
                "dir": out.display().to_string(),
                "runs": n,
                "job_id": job,
                "submitted": idx.len(),
                "script": abs.join(super::SBATCH).display().to_string(),
                "headline": format!("submitted job {job}: {} of {n} runs as array tasks ({}); watch with 'capfilm sweep status {}'", idx.len(), abs.join(super::SBATCH).display(), out.display()),
            }))
        }
    }
}

fn incomplete(dir: &Path, bad: &[super::collect::NotDone], n: usize) -> Error {
    let mut listing = String::new();
    for b in bad {
        listing.push_str(&format!("{} {}", b.id, b.state));
        if !b.stderr_tail.is_empty() {
            listing.push_str(&format!(
                " (stderr: {})",
                b.stderr_tail.lines().collect::<Vec<_>>().join(" | ")
            ));
        }
        listing.push_str("; ");
    }
    Error::Input(format!(
        "{} of {n} runs in '{}' are not done: {listing}resubmit them with 'capfilm sweep submit {} --missing' (SLURM) or run the sweep again (local), or collect what is there with --partial",
        bad.len(),
        dir.display(),
        dir.display()
    ))
}

/// `capfilm sweep status DIR`.
pub fn status(dir: &Path) -> Result<Value> {
    let mut m = read_manifest(dir)?;
    let st = states(dir, &m)?;
    update_manifest(dir, &mut m, &st)?;
    let runs: Vec<Value> = m
        .rows
        .iter()
        .zip(&st)
        .enumerate()
        .map(|(k, (r, s))| json!({"task": k, "id": r.id, "seed": r.seed, "state": s.name()}))
        .collect();
    let nd = not_done(dir, &m, &st);
    let mut headline = count_line(&st);
    for b in nd.iter().filter(|b| b.state != "pending").take(10) {
        headline.push_str(&format!("\n  {} {}", b.state, b.id));
        if let Some(last) = b.stderr_tail.lines().last() {
            headline.push_str(&format!(": {last}"));
        }
    }
    Ok(json!({
        "dir": dir.display().to_string(),
        "counts": counts(&st),
        "jobs": slurm::job_ids(dir),
        "runs": runs,
        "not_done": nd,
        "headline": headline,
    }))
}

/// `capfilm sweep collect DIR [--partial]`.
pub fn collect(dir: &Path, partial: bool) -> Result<Value> {
    let mut m = read_manifest(dir)?;
    let st = states(dir, &m)?;
    update_manifest(dir, &mut m, &st)?;
    let bad = not_done(dir, &m, &st);
    if let Some((cmd, cwd)) = super::jobs::stored_command(dir)? {
        // a study's ensemble: the study itself, reading the runs back
        if !bad.is_empty() {
            return Err(incomplete(dir, &bad, m.rows.len()));
        }
        return run_study_command(dir, &cmd, &cwd, m.rows.len());
    }
    if !bad.is_empty() && !partial {
        return Err(incomplete(dir, &bad, m.rows.len()));
    }
    let k = write_tables(dir, &m, &st)?;
    Ok(json!({
        "dir": dir.display().to_string(),
        "runs": m.rows.len(),
        "collected": k,
        "not_done": bad,
        "tables": [FINAL_TABLE, MEANS_TABLE],
        "headline": format!("{k} of {} runs collected into {} and {}", m.rows.len(), dir.join(FINAL_TABLE).display(), dir.join(MEANS_TABLE).display()),
    }))
}

/// `capfilm sweep submit DIR --missing`.
pub fn submit_missing(dir: &Path) -> Result<Value> {
    let mut m = read_manifest(dir)?;
    if !dir.join(super::SBATCH).exists() {
        return Err(Error::Input(format!(
            "'{}' has no {}: it was not started with --engine slurm (a local sweep continues when you run it again)",
            dir.display(),
            super::SBATCH
        )));
    }
    slurm::require("sbatch")?;
    let st = states(dir, &m)?;
    let idx: Vec<usize> = st
        .iter()
        .enumerate()
        .filter(|(_, s)| s.needs_submit())
        .map(|(k, _)| k)
        .collect();
    if idx.is_empty() {
        return Ok(json!({
            "dir": dir.display().to_string(),
            "submitted": 0,
            "headline": format!("nothing to resubmit: {}", count_line(&st)),
        }));
    }
    let mut array = slurm::index_list(&idx);
    if let Some(k) = slurm::throttle(dir) {
        array.push_str(&format!("%{k}"));
    }
    let abs = absolute(dir)?;
    let job = slurm::submit(&abs, Some(&array))?;
    let mut st2 = st.clone();
    for &k in &idx {
        st2[k] = RunState::Pending;
    }
    update_manifest(dir, &mut m, &st2)?;
    let ids: Vec<&str> = idx.iter().map(|&k| m.rows[k].id.as_str()).collect();
    Ok(json!({
        "dir": dir.display().to_string(),
        "submitted": idx.len(),
        "job_id": job,
        "array": array,
        "ids": ids,
        "headline": format!("resubmitted {} runs as job {job} (--array={array})", idx.len()),
    }))
}

fn run_study_command(dir: &Path, cmd: &[String], cwd: &Path, n: usize) -> Result<Value> {
    let exe = std::env::current_exe().map_err(|e| {
        Error::Input(format!(
            "cannot find the capfilm binary to run the study ({e})"
        ))
    })?;
    let status = std::process::Command::new(exe)
        .args(cmd)
        .current_dir(cwd)
        .stdout(std::process::Stdio::null())
        .status()
        .map_err(|e| Error::Input(format!("cannot run 'capfilm {}': {e}", cmd.join(" "))))?;
    if !status.success() {
        return Err(Error::Input(format!(
            "'capfilm {}' (the collection of '{}') failed with {status}",
            cmd.join(" "),
            dir.display()
        )));
    }
    Ok(json!({
        "dir": dir.display().to_string(),
        "runs": n,
        "command": cmd,
        "headline": format!("{n} runs collected: ran 'capfilm {}'", cmd.join(" ")),
    }))
}
