//! Checkpoints and `run --resume`: a run interrupted after a checkpoint and
//! resumed gives `final.csv`, `timeseries.csv`, `trajectory.xyz` and
//! `rdf.csv` byte-identical to the same run uninterrupted, for fixed-step
//! and adaptive methods, both dynamics models, Brownian motion on.
//!
//! Interruption uses the test hook `CAPFILM_STOP_AFTER_CHECKPOINTS=k`
//! (`capfilm::run::STOP_AFTER_CHECKPOINTS_ENV`): the process exits with
//! status 3 right after writing its k-th checkpoint, as a kill at that
//! instant would leave it. The SIGKILL variant is in `tests/faults.rs`.

mod common;

use capfilm::run::{STOP_AFTER_CHECKPOINTS_ENV, STOP_EXIT_CODE};
use common::{assert_clean_failure, assert_same_files, assert_success, run_env};
use std::path::Path;

/// The scene of the restart tests: 40 particles at coverage 0.3 (contacts
/// within the run), Brownian on, 20 output rows, trajectory every 2nd,
/// checkpoints at an interval that is not a multiple of the output interval.
fn scene_args(method: &str, model: &str, extra: &[&str]) -> Vec<String> {
    let mut sets = vec![
        format!("solver.method={method}"),
        format!("dynamics.model={model}"),
        "brownian.enabled=true".to_string(),
        "output.t_end_s=4e-8".into(),
        "output.interval_s=2e-9".into(),
        "output.trajectory_interval_s=4e-9".into(),
        "output.checkpoint_interval_s=7e-9".into(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
    common::small_scene_args(40, &sets)
}

fn run_into(out: &Path, scene: &[String], env: &[(&str, &str)]) -> std::process::Output {
    let mut args = vec!["run", "--out", out.to_str().unwrap()];
    args.extend(scene.iter().map(|s| s.as_str()));
    run_env(&args, env)
}

fn resume(dir: &Path, env: &[(&str, &str)]) -> std::process::Output {
    run_env(&["run", "--resume", dir.to_str().unwrap()], env)
}

/// Solver counters of summary.json that must match too (wall time differs).
fn counters(dir: &Path) -> Vec<String> {
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let sol = &s["solver"];
    [
        &s["steps"],
        &s["rebuilds"],
        &s["t_end_s"],
        &sol["f_evals"],
        &sol["accepted_steps"],
        &sol["rejected_steps"],
        &sol["h_min_s"],
        &sol["h_median_s"],
        &sol["h_max_used_s"],
        // the method's own counters (multirate: inner steps, rejections by
        // cause, the macro W's pattern analyses), restored from the checkpoint
        &sol["details"],
        &s["final"],
    ]
    .iter()
    .map(|v| v.to_string())
    .collect()
}

/// Methods to test: rosenbrock only once it is built in this tree.
fn methods() -> Vec<&'static str> {
    let mut m = vec!["verlet", "dopri5"];
    let d = common::tmp();
    let o = run_into(
        &d.path().join("probe"),
        &common::small_scene_args(20, &["solver.method=rosenbrock", "output.interval_s=1e-9"]),
        &[],
    );
    if o.status.success() {
        m.push("rosenbrock");
    } else {
        eprintln!(
            "note: rosenbrock left out of the restart tests: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        );
    }
    m
}

/// Run A uninterrupted; run B stopped after `stop_at` checkpoints, then
/// resumed (each resume stopped again after `then_every` checkpoints until
/// it completes); compare.
fn split_equals_uninterrupted(method: &str, model: &str, stop_at: u32, then_every: Option<u32>) {
    let case = format!("{method}/{model} stop {stop_at} then {then_every:?}");
    let scene = scene_args(method, model, &[]);
    split_scene_equals_uninterrupted(&case, &scene, stop_at, then_every, 40.0);
}

/// [`split_equals_uninterrupted`] on the `--set` arguments `scene`; the run
/// takes at least `min_steps` steps (so the checkpoints fall inside it).
fn split_scene_equals_uninterrupted(
    case: &str,
    scene: &[String],
    stop_at: u32,
    then_every: Option<u32>,
    min_steps: f64,
) {
    let case = case.to_string();
    let d = common::tmp();
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    let scene = scene.to_vec();
    assert_success(&case, &run_into(&a, &scene, &[]));
    let k = stop_at.to_string();
    let o = run_into(&b, &scene, &[(STOP_AFTER_CHECKPOINTS_ENV, &k)]);
    assert_eq!(
        o.status.code(),
        Some(STOP_EXIT_CODE),
        "{case}: the hook must stop the run; stderr {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(b.join("checkpoint.bin").exists(), "{case}");
    assert!(
        !b.join("final.csv").exists(),
        "{case}: B must be unfinished"
    );
    let mut resumes = 0;
    loop {
        let every = then_every.map(|k| k.to_string());
        let env: Vec<(&str, &str)> = every
            .as_deref()
            .map(|k| vec![(STOP_AFTER_CHECKPOINTS_ENV, k)])
            .unwrap_or_default();
        let o = resume(&b, &env);
        resumes += 1;
        if o.status.success() {
            break;
        }
        assert_eq!(
            o.status.code(),
            Some(STOP_EXIT_CODE),
            "{case}: resume failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(resumes < 20, "{case}: resume never finishes");
    }
    assert_same_files(&case, &a, &b, &common::EXACT_OUTPUTS);
    assert_eq!(counters(&a), counters(&b), "{case}: summary counters");
    let rows = common::parse_timeseries(&a.join("timeseries.csv"));
    assert_eq!(rows.len(), 21, "{case}: 0, 2, …, 40 ns");
    let steps = rows.last().unwrap()[7];
    assert!(steps >= min_steps, "{case}: only {steps} steps");
}

/// The default method (multirate, overdamped, rtol 1e-2, short-range W
/// above 50 particles) on 60 particles resumes bit-identically, stopped
/// once or after every checkpoint.
#[test]
fn resumed_default_run_is_bit_identical() {
    let scene = common::default_scene_args(
        60,
        &[
            "brownian.enabled=true",
            "output.t_end_s=4e-8",
            "output.interval_s=2e-9",
            "output.trajectory_interval_s=4e-9",
            "output.checkpoint_interval_s=7e-9",
        ],
    );
    let d = common::tmp();
    let dir = d.path().join("probe");
    assert_success("default probe", &run_into(&dir, &scene, &[]));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["solver"]["method"], "multirate", "{}", s["solver"]);
    split_scene_equals_uninterrupted("default stop 2", &scene, 2, None, 10.0);
    split_scene_equals_uninterrupted("default stop 1 then 1", &scene, 1, Some(1), 10.0);
}

/// The drift-coupled noise (`brownian.coupling = "drift"`, the default's
/// `auto` for multirate: its bridged stream and the values drawn ahead are
/// in the checkpoint, `resumed_default_run_is_bit_identical`) drawn from
/// the replayable path instead: the path is a function of the scene.
#[test]
fn resumed_drift_coupled_replayable_run_is_bit_identical() {
    let scene = common::default_scene_args(
        60,
        &[
            "brownian.enabled=true",
            "brownian.coupling=drift",
            "brownian.replayable=true",
            "output.t_end_s=4e-8",
            "output.interval_s=2e-9",
            "output.trajectory_interval_s=4e-9",
            "output.checkpoint_interval_s=7e-9",
        ],
    );
    split_scene_equals_uninterrupted("drift stop 2", &scene, 2, None, 10.0);
    split_scene_equals_uninterrupted("drift stop 1 then 1", &scene, 1, Some(1), 10.0);
}

#[test]
fn resumed_run_is_bit_identical_inertial() {
    for m in methods() {
        split_equals_uninterrupted(m, "inertial", 2, None);
    }
}

/// The multirate method (overdamped only): its macro and inner step
/// memories are in the checkpoint (`SolverState::aux`), with the default
/// drift-coupled noise and with the split one.
#[test]
fn resumed_multirate_run_is_bit_identical() {
    // the scene refines (inner steps taken), so the inner step memory in
    // the checkpoint is exercised by the comparisons below
    let d = common::tmp();
    let dir = d.path().join("probe");
    assert_success(
        "multirate probe",
        &run_into(&dir, &scene_args("multirate", "overdamped", &[]), &[]),
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let inner = s["solver"]["details"]["inner_steps"]
        .as_f64()
        .unwrap_or(0.0);
    assert!(
        inner > 0.0,
        "no refinement in the restart scene: {}",
        s["solver"]
    );
    split_equals_uninterrupted("multirate", "overdamped", 2, None);
    split_equals_uninterrupted("multirate", "overdamped", 1, Some(1));
    // the split coupling (the default `auto` is the drift coupling here)
    let split = scene_args("multirate", "overdamped", &["brownian.coupling=split"]);
    split_scene_equals_uninterrupted("multirate split noise", &split, 2, None, 40.0);
    // the stiff W-matrix of the default above 50 particles, whose pairs
    // that turn stiff are lumped onto the diagonal between patterns
    // (docs/DESIGN.md §17, "Stop 33"; this scene's outputs differ from
    // stop 32's, which had no lumping, so pairs are lumped in it)
    let stiff = scene_args(
        "multirate",
        "overdamped",
        &["solver.jacobian=\"stiff-short-range\""],
    );
    split_scene_equals_uninterrupted("multirate stiff W", &stiff, 2, None, 40.0);
    split_scene_equals_uninterrupted("multirate stiff W, every", &stiff, 1, Some(1), 40.0);
    // lubrication as a pair resistance (its mass in W, the partial
    // evaluations through the groups), with both noise couplings
    for (case, more) in [
        (
            "multirate resistance",
            "solver.jacobian=\"stiff-short-range\"",
        ),
        ("multirate resistance, split", "brownian.coupling=split"),
    ] {
        let res = scene_args(
            "multirate",
            "overdamped",
            &["lubrication.overdamped=\"resistance\"", more],
        );
        split_scene_equals_uninterrupted(case, &res, 2, None, 40.0);
    }
}

#[test]
fn resumed_run_is_bit_identical_overdamped() {
    for m in methods() {
        split_equals_uninterrupted(m, "overdamped", 2, None);
    }
}

#[test]
fn run_resumed_after_every_checkpoint_is_bit_identical() {
    split_equals_uninterrupted("dopri5", "inertial", 1, Some(1));
    split_equals_uninterrupted("verlet", "overdamped", 1, Some(1));
}

#[test]
fn replayable_noise_path_resumes_bit_identically() {
    let case = "replayable";
    let d = common::tmp();
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    let scene = scene_args("dopri5", "overdamped", &["brownian.replayable=true"]);
    assert_success(case, &run_into(&a, &scene, &[]));
    let o = run_into(&b, &scene, &[(STOP_AFTER_CHECKPOINTS_ENV, "3")]);
    assert_eq!(o.status.code(), Some(STOP_EXIT_CODE));
    assert_success(case, &resume(&b, &[]));
    assert_same_files(case, &a, &b, &common::EXACT_OUTPUTS);
}

/// Rows and a torn frame appended after the checkpoint (what a kill between
/// two checkpoints leaves) are cut off on resume.
#[test]
fn resume_cuts_rows_and_torn_frames_written_after_the_checkpoint() {
    let case = "torn tail";
    let d = common::tmp();
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    let scene = scene_args("verlet", "inertial", &[]);
    assert_success(case, &run_into(&a, &scene, &[]));
    let o = run_into(&b, &scene, &[(STOP_AFTER_CHECKPOINTS_ENV, "2")]);
    assert_eq!(o.status.code(), Some(STOP_EXIT_CODE));
    // graft the uninterrupted run's later rows and half a frame onto B
    use std::io::Write;
    let ts_b = std::fs::read(b.join("timeseries.csv")).unwrap();
    let ts_a = std::fs::read(a.join("timeseries.csv")).unwrap();
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(b.join("timeseries.csv"))
        .unwrap();
    f.write_all(&ts_a[ts_b.len()..ts_b.len() + 150]).unwrap();
    let xyz_b = std::fs::read(b.join("trajectory.xyz")).unwrap();
    let xyz_a = std::fs::read(a.join("trajectory.xyz")).unwrap();
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(b.join("trajectory.xyz"))
        .unwrap();
    f.write_all(&xyz_a[xyz_b.len()..xyz_b.len() + 1000])
        .unwrap();
    drop(f);
    let (_, torn) = common::parse_xyz(&b.join("trajectory.xyz"));
    assert!(torn, "the test must leave a torn frame");
    assert_success(case, &resume(&b, &[]));
    assert_same_files(case, &a, &b, &common::EXACT_OUTPUTS);
}

#[test]
fn resuming_a_finished_run_reproduces_it() {
    let case = "finished";
    let d = common::tmp();
    let a = d.path().join("a");
    let scene = scene_args("verlet", "inertial", &["output.checkpoint_interval_s=1e-8"]);
    assert_success(case, &run_into(&a, &scene, &[]));
    let keep = d.path().join("keep");
    std::fs::create_dir(&keep).unwrap();
    for n in common::EXACT_OUTPUTS {
        std::fs::copy(a.join(n), keep.join(n)).unwrap();
    }
    assert_success(case, &resume(&a, &[]));
    assert_same_files(case, &a, &keep, &common::EXACT_OUTPUTS);
}

/// Write a finished run with checkpoints into `dir` and return the bytes of
/// its checkpoint.
fn make_checkpoint(dir: &Path) -> Vec<u8> {
    let scene = scene_args("verlet", "inertial", &[]);
    let o = run_into(dir, &scene, &[(STOP_AFTER_CHECKPOINTS_ENV, "1")]);
    assert_eq!(o.status.code(), Some(STOP_EXIT_CODE));
    std::fs::read(dir.join("checkpoint.bin")).unwrap()
}

#[test]
fn damaged_checkpoints_are_refused_clearly() {
    let d = common::tmp();
    let dir = d.path().join("run");
    let good = make_checkpoint(&dir);
    let ts_before = std::fs::read(dir.join("timeseries.csv")).unwrap();
    let ck = dir.join("checkpoint.bin");
    let swap = |from: &[u8], to: &[u8]| -> Vec<u8> {
        let k = good
            .windows(from.len())
            .position(|w| w == from)
            .expect("pattern in checkpoint");
        let mut v = good.clone();
        v[k..k + from.len()].copy_from_slice(to);
        v
    };
    let reads = format!("reads {}", capfilm::output::checkpoint::VERSION);
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        (
            "garbage",
            b"not a checkpoint at all".to_vec(),
            vec!["wrong header"],
        ),
        ("empty", Vec::new(), vec!["wrong header"]),
        (
            "future format",
            swap(b"CAPFILM-CHECKPOINT 1", b"CAPFILM-CHECKPOINT 2"),
            vec!["wrong header", "version 1"],
        ),
        (
            "version field",
            swap(
                format!("\"version\":{}", capfilm::output::checkpoint::VERSION).as_bytes(),
                b"\"version\":7",
            ),
            vec!["version 7", &reads],
        ),
        (
            "truncated",
            good[..good.len() / 2].to_vec(),
            vec!["truncated"],
        ),
        (
            "truncated state",
            good[..good.len() - 4].to_vec(),
            vec!["truncated state"],
        ),
        (
            "trailing bytes",
            [&good[..], b"xx"].concat(),
            vec!["trailing"],
        ),
        (
            "bad metadata",
            swap(b"\"scene_toml\"", b"\"scene_tomX\""),
            vec!["metadata"],
        ),
    ];
    for (case, bytes, needles) in cases {
        std::fs::write(&ck, &bytes).unwrap();
        let o = resume(&dir, &[]);
        let mut all = vec!["checkpoint.bin", "not a valid capfilm checkpoint"];
        all.extend(needles);
        assert_clean_failure(case, &o, &all);
        assert_eq!(
            std::fs::read(dir.join("timeseries.csv")).unwrap(),
            ts_before,
            "{case}: a refused resume must not touch the outputs"
        );
        assert!(!dir.join("final.csv").exists(), "{case}");
    }
    // a state vector of the wrong length for the scene
    let mut short = good.clone();
    let n_at = short.len() - 8 * 160 - 8;
    short[n_at..n_at + 8].copy_from_slice(&159u64.to_le_bytes());
    short.truncate(short.len() - 8);
    std::fs::write(&ck, &short).unwrap();
    assert_clean_failure("state length", &resume(&dir, &[]), &["159", "160"]);
    // the good checkpoint still resumes
    std::fs::write(&ck, &good).unwrap();
    assert_success("good", &resume(&dir, &[]));
}

#[test]
fn resume_refuses_outputs_shorter_than_the_checkpoint() {
    let d = common::tmp();
    let dir = d.path().join("run");
    make_checkpoint(&dir);
    let ts = dir.join("timeseries.csv");
    let text = std::fs::read_to_string(&ts).unwrap();
    let first_two: String = text.lines().take(2).map(|l| format!("{l}\n")).collect();
    std::fs::write(&ts, first_two).unwrap();
    let o = resume(&dir, &[]);
    assert_clean_failure("short timeseries", &o, &["timeseries.csv", "complete rows"]);
    std::fs::remove_file(&ts).unwrap();
    let o = resume(&dir, &[]);
    assert_clean_failure("missing timeseries", &o, &["timeseries.csv"]);
}

#[test]
fn stop_hook_rejects_a_bad_value() {
    let d = common::tmp();
    let o = run_into(
        &d.path().join("x"),
        &scene_args("verlet", "inertial", &[]),
        &[(STOP_AFTER_CHECKPOINTS_ENV, "soon")],
    );
    assert_clean_failure("hook", &o, &[STOP_AFTER_CHECKPOINTS_ENV]);
}

#[test]
fn a_checkpoint_scene_that_is_not_toml_names_its_line_and_column() {
    let d = common::tmp();
    let dir = d.path().join("run");
    let good = make_checkpoint(&dir);
    let ts_before = std::fs::read(dir.join("timeseries.csv")).unwrap();
    // the stored scene is scene.resolved.toml; break its [solver] header
    let stored = std::fs::read_to_string(dir.join("scene.resolved.toml")).unwrap();
    let line = stored.lines().position(|l| l == "[solver]").unwrap() + 1;
    let k = good
        .windows(8)
        .position(|w| w == b"[solver]")
        .expect("[solver] in the checkpoint");
    let mut bad = good.clone();
    bad[k + 7] = b'}';
    std::fs::write(dir.join("checkpoint.bin"), &bad).unwrap();
    let o = resume(&dir, &[]);
    let at = format!("at line {line}, column 8");
    let shown = format!("line {line} reads `[solver}}`");
    assert_clean_failure(
        "scene in checkpoint",
        &o,
        &[
            "the scene stored in checkpoint",
            "checkpoint.bin",
            "not valid TOML",
            &at,
            &shown,
        ],
    );
    assert_eq!(
        std::fs::read(dir.join("timeseries.csv")).unwrap(),
        ts_before,
        "a refused resume must not touch the outputs"
    );
}

/// An ensemble job whose folder holds a scheduled checkpoint of its scene
/// (a run stopped after it) resumes from it: its outputs equal the same
/// job run uninterrupted, byte for byte.
#[test]
fn an_interrupted_ensemble_job_resumes_from_its_checkpoint() {
    use capfilm::ensemble::{run_jobs, Job};
    let d = common::tmp();
    let scene = scene_args("rosenbrock", "overdamped", &[]);
    let sets: Vec<&str> = scene
        .iter()
        .filter(|a| *a != "--set")
        .map(|s| s.as_str())
        .collect();
    let r = common::resolved("", &sets);
    let job = |name: &str| Job {
        group: "g".into(),
        resolved: r.clone(),
        dir: d.path().join(name),
    };
    // stopped right after its 2nd checkpoint, then run as an ensemble job
    let o = run_into(
        &d.path().join("stopped"),
        &scene,
        &[(STOP_AFTER_CHECKPOINTS_ENV, "2")],
    );
    assert_eq!(o.status.code(), Some(STOP_EXIT_CODE));
    assert!(!d.path().join("stopped/final.csv").exists());
    let jobs = [job("stopped"), job("whole")];
    // the stopped job resumes (not run again from t = 0); the other starts
    assert!(capfilm::ensemble::resumable(&jobs[0]));
    assert!(!capfilm::ensemble::resumable(&jobs[1]));
    // a checkpoint of another scene (another seed) is not resumed
    let mut other = job("stopped");
    other.resolved.scene.seed += 1;
    assert!(!capfilm::ensemble::resumable(&other));
    let runs = run_jobs(&jobs, false, &|_| {}).unwrap();
    assert_eq!(runs.len(), 2);
    assert_same_files(
        "ensemble resume",
        &d.path().join("stopped"),
        &d.path().join("whole"),
        &["final.csv", "timeseries.csv", "trajectory.xyz", "rdf.csv"],
    );
    assert_eq!(
        counters(&d.path().join("stopped")),
        counters(&d.path().join("whole"))
    );
}
