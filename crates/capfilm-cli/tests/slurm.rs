//! `capfilm sweep --engine slurm` on a real SLURM (ignored by default: run
//! `scripts/slurm-local.sh start`, then
//! `cargo test --release --test slurm -- --ignored`; `.ci/run` does both).
//!
//! - a sweep of 2 grid values × 2 seeds (200 particles, 0.5 µs) submitted as
//!   a job array, waited for and collected, is byte-identical run by run and
//!   table by table to the local engine (wall-time fields of `summary.json`
//!   aside); a lost run is found by `sweep status` and resubmitted alone by
//!   `sweep submit --missing`;
//! - a task stopped by SIGTERM mid-way (2000 particles to 5 µs, a checkpoint
//!   every 1 µs) and requeued resumes from its last scheduled checkpoint and
//!   ends byte-identical to the uninterrupted local run.

mod common;

use common::assert_success;
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// Fields of `summary.json` that measure wall time (they differ run to run).
const WALL_FIELDS: [&str; 4] = [
    "wall_time_s",
    "time_split_s",
    "per_step_us",
    "particle_steps_per_s",
];

fn require_slurm() {
    let ok = Command::new("sinfo")
        .arg("-h")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        ok,
        "no SLURM cluster answers (sinfo failed): start one with scripts/slurm-local.sh start"
    );
}

fn json(args: &[&str]) -> Value {
    let mut a = vec!["--json"];
    a.extend_from_slice(args);
    let o = common::run(&a);
    assert_success(&args.join(" "), &o);
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{args:?}: not JSON ({e})"))
}

fn status(dir: &Path) -> Value {
    json(&["sweep", "status", dir.to_str().unwrap()])
}

/// Poll `sweep status` until nothing is pending or running.
fn wait_queue_empty(dir: &Path, timeout: Duration) -> Value {
    let start = Instant::now();
    loop {
        let v = status(dir);
        let busy =
            v["counts"]["pending"].as_u64().unwrap() + v["counts"]["running"].as_u64().unwrap();
        if busy == 0 {
            return v;
        }
        assert!(
            start.elapsed() < timeout,
            "SLURM tasks still busy after {timeout:?}: {v}"
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

fn wait_for(what: &str, timeout: Duration, mut cond: impl FnMut() -> bool) {
    assert!(
        common::wait_until(timeout, &mut cond),
        "timed out waiting for {what}"
    );
}

fn without_wall(p: &Path) -> Value {
    let mut v: Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
    for f in WALL_FIELDS {
        v.as_object_mut().unwrap().remove(f);
    }
    v
}

/// Every file the local sweep wrote (aggregate tables, manifest, each run's
/// outputs) is byte-identical in the SLURM sweep, except checkpoints (they
/// hold the wall time), the logs of the SLURM tasks and `summary.json`,
/// which is compared without its wall-time fields. Returns the number of
/// files compared.
fn assert_same_sweep(local: &Path, slurm: &Path) -> usize {
    let mut n = 0;
    for a in common::files_under(local) {
        let rel = a.strip_prefix(local).unwrap();
        let name = rel.file_name().unwrap().to_str().unwrap();
        if name.starts_with("checkpoint") || name.ends_with(".log") {
            continue;
        }
        let b = slurm.join(rel);
        assert!(
            b.exists(),
            "{} is missing in the SLURM sweep",
            rel.display()
        );
        if name == "summary.json" {
            assert_eq!(without_wall(&a), without_wall(&b), "{}", rel.display());
        } else {
            common::assert_same_files(
                &rel.display().to_string(),
                a.parent().unwrap(),
                b.parent().unwrap(),
                &[name],
            );
        }
        n += 1;
    }
    n
}

fn run_ids(dir: &Path) -> Vec<String> {
    status(dir)["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap().to_string())
        .collect()
}

#[test]
#[ignore = "needs a SLURM cluster: scripts/slurm-local.sh start"]
fn slurm_sweep_is_byte_identical_to_local_and_resubmits_missing_runs() {
    require_slurm();
    let d = common::tmp();
    let spec = common::write(
        d.path(),
        "sweep.toml",
        "scene = \"mono-100nm\"\nseeds = [1, 2]\n[set]\n\"particles.count\" = 200\n\"output.t_end_s\" = 5e-7\n[grid]\n\"capillary.filling_angle_deg\" = [20.0, 30.0]\n[slurm]\nthrottle = 2\n",
    );
    let local = d.path().join("local");
    let slurm = d.path().join("slurm");
    json(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        local.to_str().unwrap(),
    ]);
    let v = json(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        slurm.to_str().unwrap(),
        "--engine",
        "slurm",
    ]);
    assert!(v["job_id"].as_str().unwrap().parse::<u64>().is_ok(), "{v}");
    let script = std::fs::read_to_string(slurm.join("sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-3%2\n"), "{script}");
    let st = wait_queue_empty(&slurm, Duration::from_secs(600));
    assert_eq!(st["counts"]["done"], 4, "{st}");
    json(&["sweep", "collect", slurm.to_str().unwrap()]);
    let compared = assert_same_sweep(&local, &slurm);
    assert!(compared >= 4 * 9 + 3, "only {compared} files compared");

    // a lost run (its folder emptied but for its scene): found and resubmitted alone
    let ids = run_ids(&slurm);
    let lost = slurm.join("runs").join(&ids[2]);
    for f in common::files_under(&lost) {
        if f.file_name().unwrap() != "scene.resolved.toml" {
            std::fs::remove_file(f).unwrap();
        }
    }
    let st = status(&slurm);
    assert_eq!(
        (
            st["counts"]["missing"].as_u64(),
            st["counts"]["done"].as_u64()
        ),
        (Some(1), Some(3)),
        "{st}"
    );
    let o = common::run(&["sweep", "collect", slurm.to_str().unwrap()]);
    common::assert_clean_failure(
        "collect with a lost run",
        &o,
        &[&ids[2], "missing", "--missing"],
    );
    let v = json(&["sweep", "submit", slurm.to_str().unwrap(), "--missing"]);
    assert_eq!(v["submitted"], 1, "{v}");
    assert_eq!(v["array"], "2%2", "{v}");
    let st = wait_queue_empty(&slurm, Duration::from_secs(600));
    assert_eq!(st["counts"]["done"], 4, "{st}");
    let v = json(&["sweep", "submit", slurm.to_str().unwrap(), "--missing"]);
    assert_eq!(v["submitted"], 0, "{v}");
    // the same sweep again into the same directory: nothing left to submit
    let v = json(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        slurm.to_str().unwrap(),
        "--engine",
        "slurm",
    ]);
    assert_eq!(v["submitted"], 0, "{v}");
    json(&["sweep", "collect", slurm.to_str().unwrap()]);
    assert_same_sweep(&local, &slurm);
}

fn slurm_cmd(args: &[&str]) {
    let o = Command::new(args[0]).args(&args[1..]).output().unwrap();
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
#[ignore = "needs a SLURM cluster: scripts/slurm-local.sh start"]
fn slurm_task_stopped_by_sigterm_and_requeued_is_byte_identical() {
    require_slurm();
    let d = common::tmp();
    let spec = common::write(
        d.path(),
        "sweep.toml",
        "scene = \"mono-100nm\"\nseeds = [1]\ncheckpoint_interval_s = 1e-6\n[set]\n\"particles.count\" = 2000\n\"output.t_end_s\" = 5e-6\n",
    );
    let local = d.path().join("local");
    let slurm = d.path().join("slurm");
    let v = json(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        slurm.to_str().unwrap(),
        "--engine",
        "slurm",
    ]);
    let job = v["job_id"].as_str().unwrap().to_string();
    let task = format!("{job}_0");
    let run = slurm.join("runs").join(&run_ids(&slurm)[0]);
    // at the first scheduled checkpoint (1 µs of 5), SIGTERM to the task's batch shell
    wait_for("the first checkpoint", Duration::from_secs(600), || {
        run.join("checkpoint.bin").exists()
    });
    slurm_cmd(&["scancel", "--batch", "--signal=TERM", &task]);
    wait_for(
        "the stopped task's exit code",
        Duration::from_secs(120),
        || std::fs::read_to_string(run.join("exit_code")).is_ok_and(|s| s.trim() == "143"),
    );
    let st = wait_queue_empty(&slurm, Duration::from_secs(120));
    assert_eq!(st["counts"]["stopped"], 1, "{st}");
    let err = std::fs::read_to_string(run.join("stderr.log")).unwrap();
    let t: f64 = err
        .split("stopped on SIGTERM at t = ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no stop in stderr.log: {err}"));
    assert!((1e-6..5e-6).contains(&t), "stopped at t = {t}, not mid-way");
    // the uninterrupted reference, while the cluster is idle
    json(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        local.to_str().unwrap(),
    ]);
    // requeue; SLURM holds a requeued job back for two minutes unless told otherwise
    slurm_cmd(&["scontrol", "requeue", &task]);
    slurm_cmd(&[
        "scontrol",
        "update",
        &format!("JobId={task}"),
        "StartTime=now",
    ]);
    wait_for("the requeued task", Duration::from_secs(600), || {
        run.join("summary.json").exists()
    });
    let st = wait_queue_empty(&slurm, Duration::from_secs(120));
    assert_eq!(st["counts"]["done"], 1, "{st}");
    json(&["sweep", "collect", slurm.to_str().unwrap()]);
    assert_same_sweep(&local, &slurm);
    let log = std::fs::read_to_string(slurm.join("slurm").join(format!("{job}_0.out"))).unwrap();
    assert!(
        log.contains("restart 1"),
        "the task was not requeued: {log}"
    );
}

/// `summary.json`/`reproduce.json` without wall-time fields (any key with
/// "wall" in it) and `runs_reused` (how the outputs were made: all runs are
/// read back after a SLURM sweep), recursively.
fn strip_wall(v: &mut Value) {
    match v {
        Value::Object(o) => {
            o.retain(|k, _| {
                !k.contains("wall") && k != "runs_reused" && !WALL_FIELDS.contains(&k.as_str())
            });
            o.values_mut().for_each(strip_wall);
        }
        Value::Array(a) => a.iter_mut().for_each(strip_wall),
        _ => {}
    }
}

#[test]
#[ignore = "needs a SLURM cluster: scripts/slurm-local.sh start"]
fn slurm_reproduce_gives_the_local_paper_outputs() {
    require_slurm();
    let d = common::tmp();
    let local = d.path().join("local");
    let slurm = d.path().join("slurm");
    let args = [
        "reproduce",
        "--quick",
        "--system",
        "mono-100nm",
        "--figure",
        "1",
        "--seeds",
        "2",
        "--particles",
        "100",
        "--t-end",
        "5e-7",
    ];
    let mut a = args.to_vec();
    a.extend(["--out", local.to_str().unwrap()]);
    assert_success("local reproduce", &common::run(&a));
    let mut a = args.to_vec();
    a.extend(["--out", slurm.to_str().unwrap(), "--engine", "slurm"]);
    let v = json(&a);
    assert_eq!(v["submitted"], 2, "{v}");
    let st = wait_queue_empty(&slurm, Duration::from_secs(600));
    assert_eq!(st["counts"]["done"], 2, "{st}");
    json(&["sweep", "collect", slurm.to_str().unwrap()]);
    let mut n = 0;
    for f in common::files_under(&local) {
        let rel = f.strip_prefix(&local).unwrap();
        let name = rel.file_name().unwrap().to_str().unwrap();
        if name.starts_with("checkpoint") {
            continue;
        }
        let g = slurm.join(rel);
        assert!(g.exists(), "{} missing after sweep collect", rel.display());
        if name.ends_with(".json") {
            let mut x: Value = serde_json::from_slice(&std::fs::read(&f).unwrap()).unwrap();
            let mut y: Value = serde_json::from_slice(&std::fs::read(&g).unwrap()).unwrap();
            strip_wall(&mut x);
            strip_wall(&mut y);
            assert_eq!(x, y, "{}", rel.display());
        } else if name == "CLAIMS.md" {
            // its one wall-time figure masked
            let mask = |p: &Path| -> String {
                let t = std::fs::read_to_string(p).unwrap();
                let key = "Wall time of this `capfilm reproduce`: ";
                match t.split_once(key) {
                    Some((a, b)) => format!("{a}{key}X{}", &b[b.find(" s on").unwrap()..]),
                    None => t,
                }
            };
            assert_eq!(mask(&f), mask(&g), "CLAIMS.md");
        } else if name == "final_structure.csv" {
            // every column but the runs' wall times
            let cut = |p: &Path| -> Vec<String> {
                std::fs::read_to_string(p)
                    .unwrap()
                    .lines()
                    .map(|l| l.rsplit_once(',').unwrap().0.to_string())
                    .collect()
            };
            assert!(std::fs::read_to_string(&f)
                .unwrap()
                .lines()
                .next()
                .unwrap()
                .ends_with(",wall_s"));
            assert_eq!(cut(&f), cut(&g));
        } else {
            common::assert_same_files(
                &rel.display().to_string(),
                f.parent().unwrap(),
                g.parent().unwrap(),
                &[name],
            );
        }
        n += 1;
    }
    assert!(n >= 10, "only {n} files compared");
}
