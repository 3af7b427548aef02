//! `capfilm sweep` with the local engine: stable ids, the manifest, the
//! aggregate tables, runs identical to the `capfilm run` a SLURM task makes,
//! SIGTERM and resume, and the refusals of bad sweep files (before anything
//! is written). The SLURM engine itself is tested in `tests/slurm.rs`.

mod common;

use common::{
    assert_clean_failure, assert_same_files, assert_success, run, run_env, EXACT_OUTPUTS,
};
use std::path::Path;

/// A small, fast sweep (30 particles, 20 ns) with `grid` lines.
fn sweep_text(seeds: &str, grid: &str) -> String {
    format!(
        "scene = \"mono-100nm\"\nseeds = {seeds}\n[set]\n\"particles.count\" = 30\n\"particles.coverage\" = 0.3\n\"output.t_end_s\" = 2e-8\n\"output.interval_s\" = 2e-9\n[grid]\n{grid}\n"
    )
}

fn manifest(dir: &Path) -> Vec<Vec<String>> {
    let mut rd = csv::Reader::from_path(dir.join("manifest.csv")).unwrap();
    let mut rows = vec![rd.headers().unwrap().iter().map(String::from).collect()];
    for r in rd.records() {
        rows.push(r.unwrap().iter().map(String::from).collect());
    }
    rows
}

fn sweep(spec: &Path, out: &Path) -> std::process::Output {
    run(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

#[test]
fn local_sweep_ids_manifest_tables_and_task_equivalence() {
    let d = common::tmp();
    let spec = common::write(
        d.path(),
        "s.toml",
        &sweep_text("[1, 2]", "\"capillary.filling_angle_deg\" = [20.0, 30.0]"),
    );
    let out = d.path().join("out");
    let o = sweep(&spec, &out);
    assert_success("sweep", &o);
    let m = manifest(&out);
    assert_eq!(
        m[0],
        ["id", "seed", "capillary.filling_angle_deg", "status"]
    );
    assert_eq!(m.len(), 5);
    for r in &m[1..] {
        assert_eq!(r[3], "done", "{r:?}");
        assert!(r[0].starts_with(&format!("{}-s{}-", r[2], r[1])), "{r:?}");
        // the resolved scene carries the override, the seed and a scheduled checkpoint interval
        let scene =
            std::fs::read_to_string(out.join("runs").join(&r[0]).join("scene.resolved.toml"))
                .unwrap();
        assert!(
            scene.contains(&format!("filling_angle_deg = {}", r[2])),
            "{scene}"
        );
        assert!(scene.contains(&format!("seed = {}\n", r[1])), "{scene}");
        assert!(scene.contains("checkpoint_interval_s = 2e-9"), "{scene}");
    }
    // the aggregate table holds exactly the last timeseries row of each run
    let mut rd = csv::Reader::from_path(out.join("final_structure.csv")).unwrap();
    let h: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let iof_col = h.iter().position(|c| c == "iof").unwrap();
    let mut iofs = Vec::new();
    for rec in rd.records() {
        let rec = rec.unwrap();
        let ts = common::parse_timeseries(&out.join("runs").join(&rec[0]).join("timeseries.csv"));
        let last = ts.last().unwrap();
        assert_eq!(rec[iof_col].parse::<f64>().unwrap(), last[1]);
        iofs.push((rec[2].to_string(), last[1]));
    }
    // ensemble means per grid point: mean of the two seeds (exact up to one rounding)
    let mut rd = csv::Reader::from_path(out.join("ensemble_means.csv")).unwrap();
    let h: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let k = h.iter().position(|c| c == "iof_mean").unwrap();
    let mut points = 0;
    for rec in rd.records() {
        let rec = rec.unwrap();
        let v: Vec<f64> = iofs
            .iter()
            .filter(|(g, _)| *g == rec[0])
            .map(|(_, x)| *x)
            .collect();
        assert_eq!(v.len(), 2);
        assert_eq!(&rec[1], "2");
        let mean = (v[0] + v[1]) / 2.0;
        assert!((rec[k].parse::<f64>().unwrap() - mean).abs() <= 1e-15 * mean.abs().max(1e-300));
        points += 1;
    }
    assert_eq!(points, 2);

    // what a SLURM task runs (`capfilm run DIR/runs/<id>/scene.resolved.toml
    // --out ...`) gives the same bytes as the local pool
    let id = &m[1][0];
    let task = d.path().join("task");
    let o = run(&[
        "run",
        out.join("runs")
            .join(id)
            .join("scene.resolved.toml")
            .to_str()
            .unwrap(),
        "--out",
        task.to_str().unwrap(),
    ]);
    assert_success("task run", &o);
    let mut names = EXACT_OUTPUTS.to_vec();
    names.push("scene.resolved.toml");
    assert_same_files("task vs local", &out.join("runs").join(id), &task, &names);

    // adding a grid value and a seed keeps the existing ids and runs
    let before: Vec<String> = m[1..].iter().map(|r| r[0].clone()).collect();
    let ts_before = std::fs::read(out.join("runs").join(id).join("timeseries.csv")).unwrap();
    let spec2 = common::write(
        d.path(),
        "s2.toml",
        &sweep_text(
            "[1, 2, 3]",
            "\"capillary.filling_angle_deg\" = [20.0, 25.0, 30.0]",
        ),
    );
    let o = run(&[
        "--json",
        "sweep",
        spec2.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_success("extended sweep", &o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["already_done"], 4, "{v}");
    assert_eq!(v["ran"], 5, "{v}");
    let m2 = manifest(&out);
    let after: Vec<String> = m2[1..].iter().map(|r| r[0].clone()).collect();
    for id in &before {
        assert!(after.contains(id), "{id} renamed: {after:?}");
    }
    assert_eq!(
        std::fs::read(out.join("runs").join(id).join("timeseries.csv")).unwrap(),
        ts_before
    );
    // a fresh directory with the extended sweep gives the same ids
    let fresh = d.path().join("fresh");
    assert_success("fresh", &sweep(&spec2, &fresh));
    assert_eq!(manifest(&fresh), m2);
    assert_eq!(
        std::fs::read(fresh.join("final_structure.csv")).unwrap(),
        std::fs::read(out.join("final_structure.csv")).unwrap()
    );
    // `sweep status` and `sweep collect` read the directory back
    let o = run(&["--json", "sweep", "status", out.to_str().unwrap()]);
    assert_success("status", &o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["counts"]["done"], 9, "{v}");
    let tables = std::fs::read(out.join("ensemble_means.csv")).unwrap();
    assert_success(
        "collect",
        &run(&["sweep", "collect", out.to_str().unwrap()]),
    );
    assert_eq!(
        std::fs::read(out.join("ensemble_means.csv")).unwrap(),
        tables
    );
}

#[test]
fn collect_lists_missing_and_failed_runs_with_their_stderr() {
    let d = common::tmp();
    let spec = common::write(
        d.path(),
        "s.toml",
        &sweep_text("[1, 2]", "\"solver.rtol\" = [1e-6]"),
    );
    let out = d.path().join("out");
    assert_success("sweep", &sweep(&spec, &out));
    let m = manifest(&out);
    let lost = out.join("runs").join(&m[1][0]);
    std::fs::remove_file(lost.join("summary.json")).unwrap();
    std::fs::write(lost.join("exit_code"), "1\n").unwrap();
    std::fs::write(lost.join("stderr.log"), "error: the node caught fire\n").unwrap();
    let o = run(&["sweep", "collect", out.to_str().unwrap()]);
    assert_clean_failure(
        "collect",
        &o,
        &[
            "1 of 2 runs",
            &m[1][0],
            "failed",
            "the node caught fire",
            "--missing",
        ],
    );
    let o = run(&["--json", "sweep", "status", out.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["counts"]["failed"], 1, "{v}");
    assert_eq!(v["counts"]["done"], 1, "{v}");
    // a local sweep run again reruns only that one
    let o = run(&[
        "--json",
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_success("rerun", &o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // (from its last scheduled checkpoint, as a requeued task would)
    assert_eq!(
        v["ran"].as_u64().unwrap() + v["resumed"].as_u64().unwrap(),
        1,
        "{v}"
    );
    assert_eq!(v["already_done"], 1, "{v}");
}

#[cfg(unix)]
#[test]
fn sigterm_stops_a_run_which_resumes_bit_identically() {
    // long enough that the signal, sent at the first scheduled checkpoint
    // (5 % of the run), lands mid-way
    let d = common::tmp();
    let sets = [
        "particles.count=300",
        "output.t_end_s=2e-6",
        "output.interval_s=5e-8",
        "output.checkpoint_interval_s=1e-7",
    ];
    let mut args: Vec<String> = Vec::new();
    for s in sets {
        args.push("--set".into());
        args.push(s.into());
    }
    let reference = d.path().join("ref");
    let mut a = vec!["run", "--out", reference.to_str().unwrap()];
    a.extend(args.iter().map(String::as_str));
    assert_success("reference", &run_env(&a, &[]));

    let out = d.path().join("stopped");
    let mut a = vec!["run".to_string(), "--out".into(), out.display().to_string()];
    a.extend(args.iter().cloned());
    let child = common::capfilm()
        .args(&a)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    assert!(common::wait_until(
        std::time::Duration::from_secs(120),
        || out.join("checkpoint.bin").exists()
    ));
    let kill = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(capfilm::run::stop::STOPPED_EXIT_CODE));
    let err = assert_clean_failure("stopped run", &o, &["stopped on SIGTERM", "--resume"]);
    // stopped mid-way, after the first checkpoint and before the end
    let t: f64 = err
        .split("at t = ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!((1e-7..2e-6).contains(&t), "stopped at t = {t}");
    assert!(!out.join("summary.json").exists());
    let o = run(&["run", "--resume", out.to_str().unwrap()]);
    assert_success("resume", &o);
    assert_same_files("resumed after SIGTERM", &reference, &out, &EXACT_OUTPUTS);
}

/// A refused sweep: one clean error line naming `needles`; `out` not created.
fn refuse(text: &str, needles: &[&str]) {
    let d = common::tmp();
    let spec = common::write(d.path(), "bad-sweep.toml", text);
    let out = d.path().join("out");
    let o = sweep(&spec, &out);
    assert_clean_failure(text, &o, needles);
    assert!(!out.exists(), "{text}: --out was created");
}

#[test]
fn bad_sweep_files_are_refused_before_anything_is_written() {
    refuse(
        "scene = \"mono-100nm\"\nseeds = [1]\nsedes = [2]\n",
        &["bad-sweep.toml", "line 3, column 1", "sedes"],
    );
    refuse(
        "scene = \"mono-100nm\"\nseeds = [1\n",
        &["bad-sweep.toml", "line 2"],
    );
    refuse("scene = \"mono-100nm\"\nseeds = []\n", &["seeds", "empty"]);
    refuse(
        "scene = \"mono-100nm\"\nseeds = [1, 1]\n",
        &["seed 1 twice"],
    );
    refuse(
        "scene = \"no-such-system\"\nseeds = [1]\n",
        &["no-such-system", "mono-100nm"],
    );
    refuse(
        &sweep_text("[1]", "\"capillary.filling_angle\" = [20.0]"),
        &["[grid]", "capillary.filling_angle"],
    );
    refuse(
        "scene = \"mono-100nm\"\nseeds = [1]\n[set]\n\"solver.rtool\" = 1e-6\n",
        &["[set]", "solver.rtool"],
    );
    refuse(
        &sweep_text("[1]", "\"capillary.filling_angle_deg\" = []"),
        &["capillary.filling_angle_deg", "empty"],
    );
    refuse(&sweep_text("[1]", ""), &["[grid] has no keys"]);
    refuse(
        &sweep_text("[1]", "\"capillary.filling_angle_deg\" = [20.0, 200.0]"),
        &["capillary.filling_angle_deg", "200"],
    );
    refuse(
        "scene = \"mono-100nm\"\nseeds = [1]\n[set]\n\"particles.coverage\" = 2.0\n",
        &["particles.coverage", "2"],
    );
    refuse(
        &sweep_text("[1]", "\"capillary.filling_angle_deg\" = 20.0"),
        &["must be a list"],
    );
    refuse(
        &sweep_text("[1]", "\"particles.count\" = [10, 20]"),
        &["particles.count", "[set] and in [grid]"],
    );
    refuse(&sweep_text("[1]", "\"seed\" = [1, 2]"), &["seeds = [...]"]);
}

#[test]
fn an_out_holding_a_different_sweep_or_no_sbatch_is_refused() {
    let d = common::tmp();
    let spec = common::write(
        d.path(),
        "s.toml",
        &sweep_text("[1]", "\"solver.rtol\" = [1e-6]"),
    );
    let out = d.path().join("out");
    assert_success("sweep", &sweep(&spec, &out));
    let listing = |p: &Path| {
        let mut v: Vec<String> = common::files_under(p)
            .into_iter()
            .map(|x| x.display().to_string())
            .collect();
        v.sort();
        v
    };
    let before = listing(&out);
    let other = common::write(
        d.path(),
        "other.toml",
        &sweep_text("[1]", "\"solver.rtol\" = [1e-6]").replace("0.3", "0.2"),
    );
    assert_clean_failure(
        "different sweep",
        &sweep(&other, &out),
        &["holds a different sweep", "particles.coverage"],
    );
    let other = common::write(
        d.path(),
        "other2.toml",
        &sweep_text("[1]", "\"solver.dt_s\" = [1e-10]"),
    );
    assert_clean_failure(
        "other grid",
        &sweep(&other, &out),
        &["holds a different sweep", "solver.dt_s"],
    );
    assert_eq!(listing(&out), before);
    // no sbatch on the PATH: one sentence, nothing written
    let empty = d.path().join("empty-bin");
    std::fs::create_dir(&empty).unwrap();
    let out2 = d.path().join("out2");
    let o = common::capfilm()
        .args([
            "sweep",
            spec.to_str().unwrap(),
            "--out",
            out2.to_str().unwrap(),
            "--engine",
            "slurm",
        ])
        .env("PATH", &empty)
        .output()
        .unwrap();
    assert_clean_failure("no sbatch", &o, &["'sbatch' is not on the PATH"]);
    assert!(!out2.exists());
}

#[test]
fn engine_flags_are_refused_where_they_do_not_apply() {
    let d = common::tmp();
    let empty = d.path().join("empty-bin");
    std::fs::create_dir(&empty).unwrap();
    let no_sbatch = |args: &[&str]| {
        common::capfilm()
            .args(args)
            .env("PATH", &empty)
            .output()
            .unwrap()
    };
    let p = d.path().join("paper");
    let o = no_sbatch(&[
        "reproduce",
        "--quick",
        "--system",
        "mono-100nm",
        "--figure",
        "1",
        "--seeds",
        "1",
        "--particles",
        "20",
        "--t-end",
        "1e-8",
        "--out",
        p.to_str().unwrap(),
        "--engine",
        "slurm",
    ]);
    assert_clean_failure(
        "reproduce without sbatch",
        &o,
        &["'sbatch' is not on the PATH"],
    );
    assert!(
        common::files_under(&p).is_empty(),
        "files written: {:?}",
        common::files_under(&p)
    );
    let o = run(&[
        "study",
        "stability",
        "--quick",
        "--engine",
        "slurm",
        "--out",
        d.path().join("st").to_str().unwrap(),
    ]);
    assert_clean_failure("study stability on slurm", &o, &["stability", "timestep"]);
    let o = run(&["reproduce", "--engine", "cloud"]);
    assert_clean_failure("unknown engine", &o, &["cloud", "local or slurm"]);
    // a local sweep directory has no job array to resubmit
    let spec = common::write(
        d.path(),
        "s.toml",
        &sweep_text("[1]", "\"solver.rtol\" = [1e-6]"),
    );
    let out = d.path().join("out");
    assert_success("sweep", &sweep(&spec, &out));
    let o = run(&["sweep", "submit", out.to_str().unwrap(), "--missing"]);
    assert_clean_failure(
        "submit a local sweep",
        &o,
        &["sweep.sbatch", "--engine slurm"],
    );
    let o = run(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--partition",
        "x",
    ]);
    assert_clean_failure("partition on local", &o, &["--engine slurm"]);
    let o = run(&[
        "sweep",
        "status",
        d.path().join("nothing").to_str().unwrap(),
    ]);
    assert_clean_failure(
        "status of no sweep",
        &o,
        &["holds no sweep", "manifest.csv"],
    );
}
