//! `--engine slurm`: `DIR/sweep.sbatch`, a job array with one task per run
//! (task index = row of `manifest.csv`), submitted with `sbatch`; the queue
//! read back with `squeue` (no accounting: the minimal cluster has no
//! `sacct`, so what left the queue is judged from the run folders).
//!
//! Each task runs `capfilm run DIR/runs/<id>/scene.resolved.toml --out
//! DIR/runs/<id>`, or `capfilm run --resume DIR/runs/<id>` when a scheduled
//! checkpoint is there (a requeued task), and records its exit status in
//! `exit_code`. SIGTERM (preemption, `scancel --signal=TERM`, the time limit
//! through `--signal=B:TERM@S`) reaches the batch shell, which passes it to
//! capfilm; capfilm stops at the next step boundary (`run::stop`) and a
//! requeued task (`--requeue`, `scontrol requeue`) resumes bit-identically.

use super::spec::SlurmSpec;
use super::state::RunState;
use crate::error::{Error, Result};
use crate::output::atomic::write_atomic;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Folder of the SLURM logs and the list of submitted job ids.
pub const SLURM_DIR: &str = "slurm";
/// Job ids of every submission, one per line.
pub const JOBS: &str = "jobs.txt";

/// Settings of the job array (flags over the sweep's `[slurm]` table).
#[derive(Clone, Debug, Default)]
pub struct SlurmOptions {
    pub spec: SlurmSpec,
}

impl SlurmOptions {
    /// The `[slurm]` table with the flags that were given laid over it.
    pub fn merge(table: &SlurmSpec, flags: &SlurmSpec) -> SlurmOptions {
        let pick = |f: &Option<String>, t: &Option<String>| f.clone().or_else(|| t.clone());
        let mut setup = table.setup.clone();
        setup.extend(flags.setup.iter().cloned());
        let mut sbatch = table.sbatch.clone();
        sbatch.extend(flags.sbatch.iter().cloned());
        SlurmOptions {
            spec: SlurmSpec {
                partition: pick(&flags.partition, &table.partition),
                account: pick(&flags.account, &table.account),
                time: pick(&flags.time, &table.time),
                mem: pick(&flags.mem, &table.mem),
                cpus_per_task: flags.cpus_per_task.or(table.cpus_per_task),
                throttle: flags.throttle.or(table.throttle),
                signal_s: flags.signal_s.or(table.signal_s),
                setup,
                sbatch,
                capfilm: pick(&flags.capfilm, &table.capfilm),
            },
        }
    }
}

/// The path of `name` on the PATH, if any.
pub fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// Fail with one sentence when a SLURM command is not on the PATH.
pub fn require(name: &str) -> Result<PathBuf> {
    on_path(name).ok_or_else(|| {
        Error::Input(format!(
            "'{name}' is not on the PATH: --engine slurm and the sweep commands that talk to the queue need the SLURM client commands (sbatch, squeue) on this machine"
        ))
    })
}

/// A word for a shell script, single-quoted.
fn sh(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// Check the values that go into `#SBATCH` lines (no line breaks; paths
/// without white space, which `#SBATCH` cannot quote).
pub fn check(opts: &SlurmOptions, dir: &Path) -> Result<()> {
    let d = dir.display().to_string();
    if d.chars()
        .any(|c| c.is_whitespace() || c == '\'' || c == '"')
    {
        return Err(Error::Input(format!(
            "--out '{d}': the SLURM engine needs a directory path without spaces or quotes (#SBATCH lines cannot quote them)"
        )));
    }
    let s = &opts.spec;
    for (name, v) in [
        ("partition", &s.partition),
        ("account", &s.account),
        ("time", &s.time),
        ("mem", &s.mem),
    ] {
        if let Some(v) = v {
            if v.is_empty() || v.chars().any(|c| c.is_whitespace()) {
                return Err(Error::Input(format!(
                    "[slurm] {name} = \"{v}\" must be one word without spaces"
                )));
            }
        }
    }
    for (name, v) in [("cpus_per_task", s.cpus_per_task), ("throttle", s.throttle)] {
        if v == Some(0) {
            return Err(Error::Input(format!(
                "[slurm] {name} = 0 is out of range: an integer ≥ 1"
            )));
        }
    }
    for l in s.setup.iter().chain(&s.sbatch) {
        if l.contains('\n') {
            return Err(Error::Input(format!(
                "[slurm] setup/sbatch entry '{}' holds a line break: give one line per entry",
                l.escape_debug()
            )));
        }
    }
    Ok(())
}

/// The job-array script for `n` runs in the (absolute) sweep directory `dir`.
pub fn script(dir: &Path, n: usize, opts: &SlurmOptions, capfilm: &Path) -> String {
    let s = &opts.spec;
    let d = dir.display().to_string();
    let throttle = s.throttle.unwrap_or(n.clamp(1, 1000) as u32);
    let mut t = String::new();
    t.push_str("#!/bin/bash\n");
    t.push_str("# capfilm sweep: one array task per row of manifest.csv (written by capfilm; resubmit with `capfilm sweep submit DIR --missing`)\n");
    t.push_str("#SBATCH --job-name=capfilm-sweep\n");
    t.push_str(&format!(
        "#SBATCH --array=0-{}%{throttle}\n",
        n.saturating_sub(1)
    ));
    t.push_str("#SBATCH --requeue\n");
    t.push_str(&format!(
        "#SBATCH --signal=B:TERM@{}\n",
        s.signal_s.unwrap_or(120)
    ));
    t.push_str("#SBATCH --open-mode=append\n");
    t.push_str(&format!("#SBATCH --output={d}/{SLURM_DIR}/%A_%a.out\n"));
    t.push_str(&format!(
        "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task={}\n",
        s.cpus_per_task.unwrap_or(1)
    ));
    if let Some(v) = &s.partition {
        t.push_str(&format!("#SBATCH --partition={v}\n"));
    }
    if let Some(v) = &s.account {
        t.push_str(&format!("#SBATCH --account={v}\n"));
    }
    if let Some(v) = &s.time {
        t.push_str(&format!("#SBATCH --time={v}\n"));
    }
    if let Some(v) = &s.mem {
        t.push_str(&format!("#SBATCH --mem={v}\n"));
    }
    for l in &s.sbatch {
        t.push_str(&format!("#SBATCH {l}\n"));
    }
    t.push_str("set -u\n");
    for l in &s.setup {
        t.push_str(l);
        t.push('\n');
    }
    t.push_str(&format!(
        "DIR={}\nCAPFILM={}\n",
        sh(&d),
        sh(&capfilm.display().to_string())
    ));
    t.push_str(
        r#"id=$(awk -F, -v row=$((SLURM_ARRAY_TASK_ID + 2)) 'NR == row { print $1 }' "$DIR/manifest.csv")
if [ -z "$id" ]; then
    echo "capfilm sweep: array task $SLURM_ARRAY_TASK_ID has no row in $DIR/manifest.csv" >&2
    exit 1
fi
run="$DIR/runs/$id"
# a requeued task whose run already finished has nothing to do
if [ -f "$run/summary.json" ]; then exit 0; fi
rm -f "$run/exit_code"
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
echo "capfilm sweep: task $SLURM_ARRAY_TASK_ID (job ${SLURM_ARRAY_JOB_ID:-?}, restart ${SLURM_RESTART_COUNT:-0}) runs $id on $(hostname -s)" >&2
if [ -f "$run/checkpoint.bin" ]; then
    "$CAPFILM" run --resume "$run" >>"$run/stdout.log" 2>>"$run/stderr.log" &
else
    "$CAPFILM" run "$run/scene.resolved.toml" --out "$run" >>"$run/stdout.log" 2>>"$run/stderr.log" &
fi
pid=$!
# SIGTERM to the batch shell (time limit via --signal=B:TERM, scancel --batch, preemption): pass it on
trap 'kill -TERM "$pid" 2>/dev/null' TERM
rc=0
wait "$pid" || rc=$?
while kill -0 "$pid" 2>/dev/null; do
    rc=0
    wait "$pid" || rc=$?
done
echo "$rc" > "$run/exit_code"
exit "$rc"
"#,
    );
    t
}

/// Write `DIR/sweep.sbatch`.
pub fn write_script(dir: &Path, n: usize, opts: &SlurmOptions) -> Result<PathBuf> {
    let capfilm = match &opts.spec.capfilm {
        Some(p) => PathBuf::from(p),
        None => std::env::current_exe().map_err(|e| {
            Error::Input(format!(
                "cannot find the capfilm binary for the tasks ({e}); give it with --capfilm PATH"
            ))
        })?,
    };
    let slurm_dir = dir.join(SLURM_DIR);
    std::fs::create_dir_all(&slurm_dir).map_err(|e| Error::io("create", &slurm_dir, e))?;
    let p = dir.join(super::SBATCH);
    write_atomic(&p, script(dir, n, opts, &capfilm).as_bytes())?;
    Ok(p)
}

/// Submit `DIR/sweep.sbatch` (optionally only the task indices `array`,
/// e.g. "1,4,7%2"); returns the job id and records it in `slurm/jobs.txt`.
pub fn submit(dir: &Path, array: Option<&str>) -> Result<String> {
    let sbatch = require("sbatch")?;
    let mut cmd = Command::new(sbatch);
    cmd.arg("--parsable");
    if let Some(a) = array {
        cmd.arg(format!("--array={a}"));
    }
    cmd.arg(dir.join(super::SBATCH)).current_dir(dir);
    let out = cmd
        .output()
        .map_err(|e| Error::Input(format!("cannot run sbatch: {e}")))?;
    if !out.status.success() {
        return Err(Error::Input(format!(
            "sbatch refused '{}': {}",
            dir.join(super::SBATCH).display(),
            String::from_utf8_lossy(&out.stderr)
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ")
        )));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(Error::Input(format!(
            "sbatch printed no job id ('{}')",
            text.trim()
        )));
    }
    let jobs = dir.join(SLURM_DIR).join(JOBS);
    let mut all = std::fs::read_to_string(&jobs).unwrap_or_default();
    all.push_str(&id);
    all.push('\n');
    write_atomic(&jobs, all.as_bytes())?;
    Ok(id)
}

/// The job ids submitted for this sweep.
pub fn job_ids(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join(SLURM_DIR).join(JOBS))
        .unwrap_or_default()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect()
}

/// The queue state of each of the `n` task indices (None: not in the queue).
/// Without submitted jobs the queue is not asked.
pub fn queue(dir: &Path, n: usize) -> Result<Vec<Option<RunState>>> {
    let mut states = vec![None; n];
    let jobs = job_ids(dir);
    if jobs.is_empty() {
        return Ok(states);
    }
    let squeue = require("squeue")?;
    for job in jobs {
        let out = Command::new(&squeue)
            .args(["-h", "-r", "-j", &job, "-o", "%K|%T"])
            .output()
            .map_err(|e| Error::Input(format!("cannot run squeue: {e}")))?;
        // a job that left the queue long ago is an error for squeue: no tasks
        if !out.status.success() {
            continue;
        }
        for l in String::from_utf8_lossy(&out.stdout).lines() {
            let Some((k, st)) = l.trim().split_once('|') else {
                continue;
            };
            let Ok(k) = k.parse::<usize>() else { continue };
            let s = match st {
                "RUNNING" | "COMPLETING" | "CONFIGURING" | "STAGE_OUT" | "SIGNALING" => {
                    RunState::Running
                }
                "PENDING" | "REQUEUED" | "REQUEUE_HOLD" | "REQUEUE_FED" | "SUSPENDED"
                | "RESIZING" => RunState::Pending,
                _ => continue,
            };
            if k < n {
                states[k] = Some(match states[k] {
                    Some(prev) => prev.min(s),
                    None => s,
                });
            }
        }
    }
    Ok(states)
}

/// The `--array` throttle written in `DIR/sweep.sbatch`.
pub fn throttle(dir: &Path) -> Option<u32> {
    let t = std::fs::read_to_string(dir.join(super::SBATCH)).ok()?;
    t.lines()
        .find_map(|l| l.strip_prefix("#SBATCH --array="))
        .and_then(|a| a.split_once('%'))
        .and_then(|(_, k)| k.trim().parse().ok())
}

/// A SLURM array index list for these indices: ranges compressed
/// ("0-3,7,9-10").
pub fn index_list(idx: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut k = 0;
    while k < idx.len() {
        let start = idx[k];
        let mut end = start;
        while k + 1 < idx.len() && idx[k + 1] == end + 1 {
            k += 1;
            end = idx[k];
        }
        parts.push(if start == end {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        k += 1;
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_lists_compress_ranges() {
        assert_eq!(index_list(&[0, 1, 2, 3, 7, 9, 10]), "0-3,7,9-10");
        assert_eq!(index_list(&[5]), "5");
        assert_eq!(index_list(&[]), "");
    }

    #[test]
    fn script_has_the_array_requeue_and_signal() {
        let o = SlurmOptions::merge(
            &SlurmSpec {
                partition: Some("short".into()),
                throttle: Some(2),
                setup: vec!["module load gcc".into()],
                ..SlurmSpec::default()
            },
            &SlurmSpec {
                partition: Some("long".into()),
                mem: Some("2G".into()),
                ..SlurmSpec::default()
            },
        );
        let s = script(Path::new("/x/sweep"), 4, &o, Path::new("/bin/capfilm"));
        for line in [
            "#SBATCH --array=0-3%2",
            "#SBATCH --requeue",
            "#SBATCH --signal=B:TERM@120",
            "#SBATCH --partition=long",
            "#SBATCH --mem=2G",
            "module load gcc",
            "DIR='/x/sweep'",
        ] {
            assert!(s.lines().any(|l| l == line), "{line} missing in\n{s}");
        }
        assert_eq!(sh("a'b"), "'a'\\''b'");
    }
}
