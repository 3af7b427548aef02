//! The ensembles of `reproduce`, `reproduce --sensitivity` and `study
//! timestep` on SLURM: their jobs (one resolved scene and folder each, built
//! by the study as for the local pool) become a sweep directory — the
//! study's output folder with `manifest.csv` (id = the job's folder under
//! `runs/`, e.g. `mono-100nm/seed-3`), `sweep.sbatch` and
//! `sweep-command.json` — submitted as a job array. `capfilm sweep collect
//! DIR` then runs the same study command again with `--reuse`, which reads
//! the finished runs back (their resolved scenes are byte-identical) and
//! writes the same outputs as the local engine. Running the study command
//! with `--engine slurm` again once every run is done does the same.
//!
//! The hook is [`hand_off`], called first by `ensemble::run_jobs` inside
//! [`with_slurm`].

use super::manifest::{Manifest, Row};
use super::plan::is_done;
use super::slurm::{self, SlurmOptions};
use crate::ensemble::job::Job;
use crate::error::{Error, Result};
use crate::output::atomic::write_atomic;
use serde_json::{json, Value};
use std::cell::RefCell;
use std::path::{Path, PathBuf};

/// Name of the stored study command in a sweep directory.
pub const COMMAND: &str = "sweep-command.json";

/// What to hand to SLURM: the job-array settings and the study command
/// (arguments after `capfilm`) that `sweep collect` runs with `--reuse`.
#[derive(Clone, Debug)]
pub struct Handoff {
    pub opts: SlurmOptions,
    pub command: Vec<String>,
    /// The directory the command ran in (its relative paths are from there).
    pub cwd: String,
}

thread_local! {
    static HANDOFF: RefCell<Option<Handoff>> = const { RefCell::new(None) };
    static SUBMITTED: RefCell<Option<Value>> = const { RefCell::new(None) };
}

/// What [`hand_off`] decided for an ensemble.
pub enum Decision {
    /// No SLURM engine: run the jobs locally.
    Local,
    /// Every job is already done: read them back (reuse).
    AllDone,
    /// Submitted (or refused): stop the study with this error.
    Stop(Error),
}

/// Run `f` (a study) with its ensemble handed to SLURM: returns the
/// submission (job id, headline) when the jobs were submitted, else what `f`
/// returned (every run already done: the study's own outputs).
pub fn with_slurm(h: Handoff, f: impl FnOnce() -> Result<Value>) -> Result<Value> {
    HANDOFF.with(|c| *c.borrow_mut() = Some(h));
    SUBMITTED.with(|c| *c.borrow_mut() = None);
    let r = f();
    HANDOFF.with(|c| *c.borrow_mut() = None);
    match SUBMITTED.with(|c| c.borrow_mut().take()) {
        Some(v) => Ok(v),
        None => r,
    }
}

/// Called by `run_jobs` before it runs anything.
pub fn hand_off(jobs: &[Job]) -> Decision {
    let Some(h) = HANDOFF.with(|c| c.borrow_mut().take()) else {
        return Decision::Local;
    };
    match submit(&h, jobs) {
        Ok(None) => Decision::AllDone,
        Ok(Some(v)) => {
            SUBMITTED.with(|c| *c.borrow_mut() = Some(v));
            Decision::Stop(Error::Input("the ensemble was handed to SLURM".into()))
        }
        Err(e) => Decision::Stop(e),
    }
}

/// The sweep directory of the jobs (`X` for jobs in `X/runs/...`) and each
/// job's id (its folder under `X/runs`).
fn layout(jobs: &[Job]) -> Result<(PathBuf, Vec<String>)> {
    let first = jobs
        .first()
        .ok_or_else(|| Error::Input("an ensemble without jobs cannot be submitted".into()))?;
    let root = first
        .dir
        .ancestors()
        .find(|a| a.file_name().is_some_and(|n| n == "runs"))
        .ok_or_else(|| {
            Error::Input(format!(
                "job folder '{}' is not under a runs/ folder",
                first.dir.display()
            ))
        })?
        .to_path_buf();
    let mut ids = Vec::new();
    for j in jobs {
        let rel = j.dir.strip_prefix(&root).map_err(|_| {
            Error::Input(format!(
                "job folder '{}' is not under '{}'",
                j.dir.display(),
                root.display()
            ))
        })?;
        let id = rel.to_string_lossy().replace('\\', "/");
        if id.contains(',') || id.contains('"') {
            return Err(Error::Input(format!(
                "job folder '{id}' holds a comma or quote"
            )));
        }
        ids.push(id);
    }
    let dir = root.parent().unwrap_or(Path::new(".")).to_path_buf();
    Ok((dir, ids))
}

fn submit(h: &Handoff, jobs: &[Job]) -> Result<Option<Value>> {
    let (dir, ids) = layout(jobs)?;
    let abs =
        std::path::absolute(&dir).map_err(|e| Error::io("find the absolute path of", &dir, e))?;
    slurm::check(&h.opts, &abs)?;
    let toml: Vec<String> = jobs.iter().map(|j| j.resolved.scene.to_toml()).collect();
    let done: Vec<bool> = jobs
        .iter()
        .zip(&toml)
        .map(|(j, t)| is_done(&j.dir, t))
        .collect();
    if done.iter().all(|d| *d) {
        return Ok(None);
    }
    slurm::require("sbatch")?;
    for ((j, t), d) in jobs.iter().zip(&toml).zip(&done) {
        if !d {
            std::fs::create_dir_all(&j.dir).map_err(|e| Error::io("create", &j.dir, e))?;
            // a stale run of another scene must not pass for this one
            for stale in [
                crate::run::CHECKPOINT,
                crate::run::CHECKPOINT_LAST_GOOD,
                "summary.json",
            ] {
                if std::fs::read_to_string(j.dir.join("scene.resolved.toml"))
                    .ok()
                    .as_deref()
                    != Some(t.as_str())
                {
                    let _ = std::fs::remove_file(j.dir.join(stale));
                }
            }
            write_atomic(&j.dir.join("scene.resolved.toml"), t.as_bytes())?;
        }
    }
    let m = Manifest {
        grid_keys: vec!["group".into()],
        rows: jobs
            .iter()
            .zip(&ids)
            .zip(&done)
            .map(|((j, id), d)| Row {
                id: id.clone(),
                seed: j.resolved.scene.seed,
                values: vec![j.group.clone()],
                status: if *d { "done" } else { "pending" }.into(),
            })
            .collect(),
    };
    m.write(&dir.join(super::MANIFEST))?;
    write_atomic(
        &dir.join(COMMAND),
        serde_json::to_string_pretty(&json!({ "command": h.command, "cwd": h.cwd }))
            .unwrap_or_default()
            .as_bytes(),
    )?;
    slurm::write_script(&abs, jobs.len(), &h.opts)?;
    let idx: Vec<usize> = done
        .iter()
        .enumerate()
        .filter(|(_, d)| !**d)
        .map(|(k, _)| k)
        .collect();
    let mut array = slurm::index_list(&idx);
    if let Some(k) = slurm::throttle(&abs) {
        array.push_str(&format!("%{k}"));
    }
    let job = slurm::submit(&abs, Some(&array))?;
    Ok(Some(json!({
        "engine": "slurm",
        "dir": dir.display().to_string(),
        "runs": jobs.len(),
        "submitted": idx.len(),
        "job_id": job,
        "headline": format!(
            "submitted job {job}: {} of {} runs as array tasks ({}); watch with 'capfilm sweep status {}', then 'capfilm sweep collect {}' writes the outputs",
            idx.len(), jobs.len(), abs.join(super::SBATCH).display(), dir.display(), dir.display()
        ),
    })))
}

/// The stored study command of a sweep directory and the directory to run
/// it in, if it is a study's.
pub fn stored_command(dir: &Path) -> Result<Option<(Vec<String>, PathBuf)>> {
    let p = dir.join(COMMAND);
    let Ok(text) = std::fs::read_to_string(&p) else {
        return Ok(None);
    };
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| Error::Input(format!("'{}' is not valid JSON: {e}", p.display())))?;
    let cmd = v["command"]
        .as_array()
        .ok_or_else(|| Error::Input(format!("'{}' has no command list", p.display())))?
        .iter()
        .map(|x| x.as_str().map(str::to_string))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| {
            Error::Input(format!(
                "'{}': the command must be a list of strings",
                p.display()
            ))
        })?;
    let cwd = PathBuf::from(v["cwd"].as_str().unwrap_or("."));
    Ok(Some((cmd, cwd)))
}

/// The study command for `sweep collect`: the arguments after `capfilm`
/// without `--engine X` and the job-array flags, with `--reuse`.
pub fn collect_command(argv: &[String]) -> Vec<String> {
    const WITH_VALUE: [&str; 9] = [
        "--engine",
        "--partition",
        "--account",
        "--time",
        "--mem",
        "--cpus-per-task",
        "--throttle",
        "--signal-s",
        "--capfilm",
    ];
    let mut out = Vec::new();
    let mut skip = false;
    for a in argv {
        if skip {
            skip = false;
            continue;
        }
        if WITH_VALUE.contains(&a.as_str()) {
            skip = true;
            continue;
        }
        if a == "--json" || WITH_VALUE.iter().any(|f| a.starts_with(&format!("{f}="))) {
            continue;
        }
        out.push(a.clone());
    }
    if !out.iter().any(|a| a == "--reuse") {
        out.push("--reuse".into());
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn collect_command_drops_the_engine_and_adds_reuse() {
        let a: Vec<String> = [
            "--json",
            "reproduce",
            "--quick",
            "--engine",
            "slurm",
            "--throttle=2",
            "--out",
            "p",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert_eq!(
            super::collect_command(&a),
            ["reproduce", "--quick", "--out", "p", "--reuse"]
        );
    }
}
