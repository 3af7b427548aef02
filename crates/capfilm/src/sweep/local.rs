//! `--engine local`: the runs on the rayon pool of this machine (as
//! `reproduce` runs its seeds), each exactly what a SLURM task runs: the
//! run's `scene.resolved.toml` read back, `capfilm run` into its folder, or
//! `run --resume` when a scheduled checkpoint is there. Runs already done
//! (same scene) are left alone, so a stopped sweep continues where it was.

use super::plan::{is_done, Plan};
use crate::error::{Error, Result};
use crate::run::stop::{self, STOPPED_EXIT_CODE};
use crate::scene::Scene;
use rayon::prelude::*;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What happened to the runs of a local sweep.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LocalOutcome {
    pub ran: usize,
    pub resumed: usize,
    pub already_done: usize,
    pub failed: usize,
}

fn record(dir: &Path, code: i32, err: Option<&str>) {
    if let Some(msg) = err {
        if let Ok(mut f) = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(dir.join(super::STDERR))
        {
            let _ = writeln!(f, "error: {msg}");
        }
    }
    let _ = crate::output::atomic::write_atomic(
        &dir.join(super::EXIT_CODE),
        format!("{code}\n").as_bytes(),
    );
}

enum How {
    Ran,
    Resumed,
    Done,
}

fn one(dir: &Path, scene_toml: &str) -> Result<How> {
    if is_done(dir, scene_toml) {
        return Ok(How::Done);
    }
    let _ = std::fs::remove_file(dir.join(super::EXIT_CODE));
    let mut quiet = |_: crate::run::Progress| {};
    if dir.join(crate::run::CHECKPOINT).exists() {
        crate::run::resume(dir, &mut quiet)?;
        return Ok(How::Resumed);
    }
    let p = dir.join("scene.resolved.toml");
    let r = Scene::from_toml(scene_toml, &p.display().to_string())?.resolve()?;
    crate::run::run(&r, dir, &mut quiet)?;
    Ok(How::Ran)
}

/// Run every run of `plan` (already written into `out` by
/// [`super::prepare`]) on the global rayon pool. `progress(done, total)`
/// is called from the worker threads.
pub fn run(
    plan: &Plan,
    out: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<LocalOutcome> {
    let total = plan.runs.len();
    let done = AtomicUsize::new(0);
    let results: Vec<(usize, How)> = plan
        .runs
        .par_iter()
        .map(|r| {
            let dir = out.join("runs").join(&r.id);
            // the runs go on in parallel, a core each: no helper thread
            let res = crate::helper::without(|| one(&dir, &r.scene_toml));
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(k, total);
            match res {
                Ok(How::Done) => (0, How::Done),
                Ok(h) => {
                    record(&dir, 0, None);
                    (0, h)
                }
                Err(e) => {
                    let code = if stop::requested() {
                        STOPPED_EXIT_CODE
                    } else {
                        1
                    };
                    record(&dir, code, Some(&e.to_string()));
                    (1, How::Ran)
                }
            }
        })
        .collect();
    let mut o = LocalOutcome::default();
    for (failed, how) in results {
        if failed == 1 {
            o.failed += 1;
        } else {
            match how {
                How::Ran => o.ran += 1,
                How::Resumed => o.resumed += 1,
                How::Done => o.already_done += 1,
            }
        }
    }
    if stop::requested() {
        return Err(Error::Solver(format!(
            "the sweep in '{}' stopped on SIGTERM; run the same command again to continue it",
            out.display()
        )));
    }
    Ok(o)
}
