//! Failure handling: a non-finite state or a step-size collapse stops the run
//! with one sentence naming time, particle and force (or solver), a last
//! good checkpoint and a non-zero exit; a run killed with SIGKILL leaves
//! every output parseable and resumes to the uninterrupted result.

mod common;

use capfilm::output::checkpoint;
use capfilm::run::{CHECKPOINT, CHECKPOINT_LAST_GOOD};
use common::{assert_clean_failure, assert_same_files, assert_success, run};
use std::path::Path;
use std::time::Duration;

fn run_into(out: &Path, sets: &[&str], n: usize) -> std::process::Output {
    let mut args = vec!["run".to_string(), "--out".into(), out.display().to_string()];
    args.extend(common::small_scene_args(n, sets));
    let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    run(&args)
}

/// Explicit Euler at h = 3e-8 s ≫ 2 m/ζ ≈ 5.5 ns with the speed guard off:
/// |1 − h ζ/m| ≈ 10, so the velocities overflow to non-finite values after
/// ~300 steps.
const EULER_BLOW_UP: [&str; 5] = [
    "solver.method=euler",
    "solver.dt_s=3e-8",
    "solver.max_speed_m_s=1e300",
    "output.t_end_s=1e-4",
    "output.interval_s=3e-7",
];

/// The time `t = <number> s` right after "stopped at" in a fault message.
fn stop_time(msg: &str) -> f64 {
    let rest = msg.split("stopped at t = ").nth(1).expect("stop time");
    rest.split(' ').next().unwrap().parse().expect("a number")
}

/// The last good checkpoint is readable, finite, at the reported time, and
/// the outputs written before the fault are complete and parseable.
fn check_last_good(dir: &Path, t_fault: f64) {
    let (meta, y) = checkpoint::read(&dir.join(CHECKPOINT_LAST_GOOD)).expect("readable");
    assert_eq!(meta.t, t_fault, "checkpoint time = reported time");
    assert!(y.iter().all(|v| v.is_finite()), "last good state is finite");
    let rows = common::parse_timeseries(&dir.join("timeseries.csv"));
    assert_eq!(rows.len() as u64, meta.rows_written);
    let (frames, torn) = common::parse_xyz(&dir.join("trajectory.xyz"));
    assert!(!torn);
    assert_eq!(frames as u64, meta.frames_written);
    assert!(
        !dir.join("final.csv").exists(),
        "no final output of a failed run"
    );
}

/// With the default speed guard (1e3 m/s) the same blow-up stops as soon as
/// a particle moves unphysically fast, long before values overflow.
#[test]
fn divergence_is_caught_by_the_speed_guard() {
    let d = common::tmp();
    let out = d.path().join("run");
    let o = run_into(
        &out,
        &[
            "solver.method=euler",
            "solver.dt_s=3e-8",
            "output.t_end_s=1e-4",
            "output.interval_s=3e-7",
        ],
        40,
    );
    let msg = assert_clean_failure(
        "speed guard",
        &o,
        &[
            "stopped at t = ",
            "euler",
            "diverged",
            "solver.max_speed_m_s",
            "particle ",
            "forces on it",
            CHECKPOINT_LAST_GOOD,
        ],
    );
    let t = stop_time(&msg);
    // |1 − hζ/m| ≈ 10 per step: the guard fires within a few steps
    assert!(t > 0.0 && t < 3e-7, "{msg}");
    check_last_good(&out, t);
}

#[test]
fn explicit_euler_blow_up_is_reported_with_particle_and_force() {
    let d = common::tmp();
    let out = d.path().join("run");
    // h = 3e-8 s ≫ 2 m/ζ ≈ 5.5 ns: |1 − h ζ/m| ≈ 10, velocities overflow
    // after ~300 steps
    let o = run_into(&out, &EULER_BLOW_UP, 40);
    let msg = assert_clean_failure(
        "euler blow-up",
        &o,
        &[
            "stopped at t = ",
            "euler",
            "non-finite",
            "particle ",
            "forces on it",
            "drag",
            CHECKPOINT_LAST_GOOD,
        ],
    );
    let t = stop_time(&msg);
    assert!(t > 0.0 && t < 1e-4, "{msg}");
    check_last_good(&out, t);
    // resuming from the last good state replays the fault identically
    let o = run(&["run", "--resume", out.to_str().unwrap()]);
    let again = assert_clean_failure("resume after blow-up", &o, &["non-finite"]);
    assert_eq!(again, msg, "the fault is deterministic");
}

#[test]
fn step_size_collapse_is_reported_with_solver_and_floor() {
    let d = common::tmp();
    let out = d.path().join("run");
    let o = run_into(
        &out,
        &[
            "solver.method=dopri5",
            "solver.h_min_s=1e-9",
            "output.t_end_s=1e-6",
        ],
        40,
    );
    let msg = assert_clean_failure(
        "collapse",
        &o,
        &[
            "stopped at t = ",
            "dopri5",
            "step size collapsed",
            "solver.h_min_s = 1e-9",
            CHECKPOINT_LAST_GOOD,
        ],
    );
    check_last_good(&out, stop_time(&msg));
    let o = run(&["run", "--resume", out.to_str().unwrap()]);
    assert_clean_failure("resume after collapse", &o, &["step size collapsed"]);
}

/// A fault after some scheduled checkpoints: the last good state is later
/// than the scheduled checkpoint and both are readable.
#[test]
fn fault_after_scheduled_checkpoints_keeps_both() {
    let d = common::tmp();
    let out = d.path().join("run");
    let o = run_into(
        &out,
        &[&EULER_BLOW_UP[..], &["output.checkpoint_interval_s=3e-6"]].concat(),
        40,
    );
    let msg = assert_clean_failure("fault with checkpoints", &o, &["non-finite"]);
    let t = stop_time(&msg);
    check_last_good(&out, t);
    let (sched, _) = checkpoint::read(&out.join(CHECKPOINT)).expect("scheduled checkpoint");
    assert!(sched.t <= t && sched.t > 0.0);
}

/// Scene of the kill test: long enough (~1 s) that the kill lands mid-run.
const KILL_SCENE: [&str; 5] = [
    "particles.count=60",
    "output.t_end_s=3e-6",
    "output.interval_s=1e-8",
    "output.trajectory_interval_s=5e-8",
    "output.checkpoint_interval_s=2e-7",
];

fn kill_args(out: &Path) -> Vec<String> {
    let mut args = vec!["run".to_string(), "--out".into(), out.display().to_string()];
    args.extend(common::small_scene_args(60, &KILL_SCENE));
    args
}

#[test]
fn sigkill_leaves_parseable_outputs_and_resumes_bit_identically() {
    let d = common::tmp();
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    let mut child = common::capfilm()
        .args(kill_args(&b))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    let rows = |p: &Path| {
        std::fs::read(p.join("timeseries.csv"))
            .map(|t| t.iter().filter(|&&c| c == b'\n').count())
            .unwrap_or(0)
    };
    // after the first checkpoint (row 21) and some rows past it
    let ready = common::wait_until(Duration::from_secs(60), || {
        b.join(CHECKPOINT).exists() && rows(&b) >= 26
    });
    child.kill().expect("SIGKILL");
    let status = child.wait().unwrap();
    assert!(ready, "the run never reached its first checkpoint");
    assert!(
        !status.success() && !b.join("final.csv").exists(),
        "the run finished before the kill: make KILL_SCENE longer"
    );
    // every output parseable after the kill
    let (ts, _partial) = common::parse_timeseries_after_kill(&b.join("timeseries.csv"));
    assert!(ts.len() >= 25);
    let (frames, _torn) = common::parse_xyz(&b.join("trajectory.xyz"));
    assert!(frames >= 5);
    let (meta, y) = checkpoint::read(&b.join(CHECKPOINT)).expect("checkpoint readable");
    assert!(meta.rows_written as usize <= ts.len());
    assert!(meta.frames_written as usize <= frames);
    assert!(y.iter().all(|v| v.is_finite()));
    let scene = std::fs::read_to_string(b.join("scene.resolved.toml")).unwrap();
    capfilm::scene::Scene::from_toml(&scene, "scene.resolved.toml").expect("scene parses");

    assert_success("resume", &run(&["run", "--resume", b.to_str().unwrap()]));
    let args = kill_args(&a);
    let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    assert_success("uninterrupted", &run(&args));
    assert_same_files("kill + resume", &a, &b, &common::EXACT_OUTPUTS);
    let names: Vec<String> = std::fs::read_dir(&b)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.iter().all(|n| !n.ends_with(".tmp")),
        "temporary files left: {names:?}"
    );
}

/// Kill, resume, kill the resumed run at a different point, …, then finish:
/// still the uninterrupted result.
#[test]
fn repeated_kills_during_resumes_still_converge() {
    let d = common::tmp();
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    let lines = |p: &Path| {
        std::fs::read(p.join("timeseries.csv"))
            .map(|t| t.iter().filter(|&&c| c == b'\n').count())
            .unwrap_or(0)
    };
    let mut target = 26;
    for cycle in 0..4 {
        let mut cmd = common::capfilm();
        if cycle == 0 {
            cmd.args(kill_args(&b));
        } else {
            cmd.args(["run", "--resume", b.to_str().unwrap()]);
        }
        let mut child = cmd
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn");
        // kill at staggered points: a few rows, then a few more, …
        common::wait_until(Duration::from_secs(60), || {
            b.join(CHECKPOINT).exists() && lines(&b) >= target
        });
        std::thread::sleep(Duration::from_millis(7 * cycle as u64));
        let _ = child.kill();
        child.wait().unwrap();
        common::parse_timeseries_after_kill(&b.join("timeseries.csv"));
        common::parse_xyz(&b.join("trajectory.xyz"));
        target = lines(&b) + 25;
        if b.join("final.csv").exists() {
            break;
        }
    }
    assert_success(
        "final resume",
        &run(&["run", "--resume", b.to_str().unwrap()]),
    );
    let args = kill_args(&a);
    let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    assert_success("uninterrupted", &run(&args));
    assert_same_files("kills + resumes", &a, &b, &common::EXACT_OUTPUTS);
}

/// A failed run in a directory that held an earlier, successful run must not
/// leave that run's results beside its own partial outputs.
#[test]
fn a_failed_rerun_leaves_no_stale_results() {
    let d = common::tmp();
    let out = d.path().join("run");
    assert_success("first run", &run_into(&out, &[], 20));
    assert!(out.join("final.csv").exists() && out.join("summary.json").exists());
    let o = run_into(
        &out,
        &[&EULER_BLOW_UP[..], &["output.trajectory_interval_s=0"]].concat(),
        40,
    );
    assert_clean_failure("failed rerun", &o, &["non-finite"]);
    for stale in [
        "final.csv",
        "rdf.csv",
        "summary.json",
        "trajectory.xyz",
        "snapshot.svg",
    ] {
        assert!(
            !out.join(stale).exists(),
            "stale {stale} left from the first run"
        );
    }
}

/// `output.stop_at_overlap`: the run ends at the first output where a
/// contact overlaps by more than the fraction, writes its final outputs
/// there and says why.
#[test]
fn a_collapsed_film_ends_the_run_at_its_first_output_past_the_limit() {
    use capfilm::analysis::largest_overlap;
    use capfilm::system::{Boundary, SimBox};
    let d = common::tmp();
    let out = d.path().join("run");
    // dense (coverage 0.3) and pulled together: the springs compress by a
    // few 1e-2 R within 0.2 µs; the limit 1e-3 R is passed before t_end
    let limit = 1e-3;
    let sets = [
        "output.t_end_s=2e-7".to_string(),
        "output.interval_s=1e-8".to_string(),
        format!("output.stop_at_overlap={limit}"),
    ];
    let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
    let o = run_into(&out, &sets, 60);
    assert_success("stop at overlap", &o);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("stopped early"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let t_stop = summary["t_end_s"].as_f64().unwrap();
    assert!(t_stop > 0.0 && t_stop < 2e-7, "stopped at {t_stop}");
    let stop = &summary["stopped_early"];
    assert_eq!(stop["limit"].as_f64(), Some(limit));
    let overlap = stop["overlap"].as_f64().unwrap();
    assert!(overlap > limit);
    // the final state is the state at the stop: its largest overlap is the
    // reported one (final.csv holds the positions exactly)
    let (x, r) = capfilm::output::read_positions(&out.join("final.csv")).unwrap();
    let bbox = SimBox::new(summary["box_side_m"].as_f64().unwrap(), Boundary::Periodic);
    let (o_final, pair) = largest_overlap(&x, &r, &bbox).unwrap();
    assert_eq!(o_final, overlap);
    assert_eq!(serde_json::json!(pair), stop["pair"]);
    // the time series ends at the stop
    let rows = common::parse_timeseries(&out.join("timeseries.csv"));
    assert_eq!(rows.last().unwrap()[0], t_stop);
}

/// `output.stop_at_largest_cluster` (default method): the run ends at the
/// first output where the largest cluster holds at least the fraction, its
/// rows up to there are the uninterrupted run's (the check leaves the
/// trajectory alone), and `summary.json` says why with the run's own count.
#[test]
fn an_aggregated_film_ends_the_run_at_its_first_output_past_the_limit() {
    let n = 60;
    let d = common::tmp();
    let base = [
        "particles.coverage=0.3",
        "output.t_end_s=2e-7",
        "output.interval_s=1e-8",
    ];
    let run_default = |out: &Path, extra: &[&str]| {
        let mut sets: Vec<&str> = base.to_vec();
        sets.extend_from_slice(extra);
        let mut args = vec!["run".to_string(), "--out".into(), out.display().to_string()];
        args.extend(common::default_scene_args(n, &sets));
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        run(&args)
    };
    let full = d.path().join("full");
    assert_success("uninterrupted", &run_default(&full, &[]));
    let rows = common::parse_timeseries(&full.join("timeseries.csv"));
    // column 5: largest_cluster; a limit first reached after the start and
    // before the end
    let largest: Vec<f64> = rows.iter().map(|r| r[5]).collect();
    let target = largest[largest.len() / 2];
    assert!(
        target > largest[0] && target <= *largest.last().unwrap(),
        "the film must grow its largest cluster: {largest:?}"
    );
    let k = largest.iter().position(|&l| l >= target).unwrap();
    let limit = target / n as f64;
    let stopped = d.path().join("stopped");
    let set = format!("output.stop_at_largest_cluster={limit}");
    let o = run_default(&stopped, &[&set]);
    assert_success("stop at largest cluster", &o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("stopped early"));
    let got = common::parse_timeseries(&stopped.join("timeseries.csv"));
    assert_eq!(got.len(), k + 1, "stops at the first row reaching {target}");
    assert_eq!(
        got[..],
        rows[..=k],
        "rows up to the stop are the uninterrupted run's"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(stopped.join("summary.json")).unwrap())
            .unwrap();
    let stop = &summary["stopped_early"];
    assert_eq!(stop["largest_cluster"].as_f64(), Some(largest[k]));
    assert_eq!(stop["limit"].as_f64(), Some(limit));
    assert_eq!(summary["t_end_s"].as_f64(), Some(rows[k][0]));
}
