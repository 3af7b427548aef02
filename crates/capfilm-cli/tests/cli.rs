//! The command line end to end: a small run writes every output of
//! docs/DESIGN.md §6 with the documented columns; `analyze`, `scene show` and
//! `scene check` answer as documented.

mod common;

use common::{path, run, tmp};
use std::collections::HashMap;

const SMALL: [&str; 8] = [
    "--set",
    "particles.count=40",
    "--set",
    "output.t_end_s=2e-8",
    "--set",
    "output.interval_s=5e-9",
    "--set",
    "particles.coverage=0.2",
];

fn small_run(extra: &[&str]) -> (tempfile::TempDir, std::path::PathBuf) {
    let d = tmp();
    let out = path(&d, "run");
    let mut args = vec!["run", "--out", out.to_str().unwrap()];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(
        o.status.success(),
        "run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (d, out)
}

/// Parse an extended-XYZ comment line into key → value (quoted values kept whole).
fn parse_extxyz_header(line: &str) -> HashMap<String, String> {
    let mut out = HashMap::new();
    let mut rest = line.trim();
    while !rest.is_empty() {
        let eq = rest.find('=').expect("key=value");
        let key = rest[..eq].trim().to_string();
        rest = &rest[eq + 1..];
        let (val, tail) = if let Some(stripped) = rest.strip_prefix('"') {
            let end = stripped.find('"').expect("closing quote");
            (stripped[..end].to_string(), &stripped[end + 1..])
        } else {
            let end = rest.find(' ').unwrap_or(rest.len());
            (rest[..end].to_string(), &rest[end..])
        };
        out.insert(key, val);
        rest = tail.trim_start();
    }
    out
}

#[test]
fn run_writes_every_output() {
    // the paper's scheme, whose step count is known (the default method's
    // outputs: the other tests here)
    let (_d, out) = small_run(&[
        "--set",
        "dynamics.model=inertial",
        "--set",
        "solver.method=verlet",
    ]);
    for f in [
        "scene.resolved.toml",
        "timeseries.csv",
        "rdf.csv",
        "trajectory.xyz",
        "final.csv",
        "summary.json",
        "iof_nbl.svg",
        "rdf.svg",
        "snapshot.svg",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    // timeseries: documented columns, one row per output time (0, 5, 10, 15, 20 ns)
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = ts.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for c in [
        "t_s",
        "iof",
        "nbl",
        "mean_coordination",
        "clusters",
        "accepted_steps",
        "rejected_steps",
        "h_s",
        "f_evals",
    ] {
        assert!(header.contains(&c), "timeseries.csv lacks column {c}");
    }
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 5);
    assert_eq!(rows[0][0], 0.0);
    assert!((rows[4][0] - 2e-8).abs() < 1e-20);
    // verlet at dt = 1e-10: 200 steps, f evaluated once per step plus once per rebuild
    assert_eq!(rows[4][7], 200.0);
    // rdf: uniform bins, columns r_over_d, g
    let rdf = std::fs::read_to_string(out.join("rdf.csv")).unwrap();
    assert!(rdf.starts_with("r_over_d,g"));
    let r: Vec<f64> = rdf
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let dr = r[1] - r[0];
    assert!(r.windows(2).all(|w| ((w[1] - w[0]) - dr).abs() < 1e-9 * dr));
    // final.csv
    let fin = std::fs::read_to_string(out.join("final.csv")).unwrap();
    assert!(fin.starts_with("id,x_m,y_m,radius_m"));
    assert_eq!(fin.lines().count(), 41);
    // summary.json
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["n"], 40);
    assert_eq!(s["solver"]["method"], "verlet");
    assert!(s["model"]["capillary"].is_string());
    // snapshot: one circle per particle
    let svg = std::fs::read_to_string(out.join("snapshot.svg")).unwrap();
    assert_eq!(svg.matches("<circle").count(), 40);
}

#[test]
fn trajectory_is_extended_xyz() {
    let (_d, out) = small_run(&[]);
    let text = std::fs::read_to_string(out.join("trajectory.xyz")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut at = 0;
    let mut frames = 0;
    while at < lines.len() {
        let n: usize = lines[at].trim().parse().expect("atom count");
        let h = parse_extxyz_header(lines[at + 1]);
        let lat: Vec<f64> = h["Lattice"]
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(lat.len(), 9, "Lattice has 9 numbers");
        assert_eq!(h["Properties"], "species:S:1:pos:R:3:radius:R:1:id:I:1");
        // ASE and OVITO need real element symbols and the unit: species 0 is Au
        assert_eq!(h["species_map"], "0:Au", "mono run");
        assert_eq!(
            (h["length_unit"].as_str(), h["time_unit"].as_str()),
            ("m", "s")
        );
        let t: f64 = h["Time"].parse().unwrap();
        assert!((0.0..=2e-8 * (1.0 + 1e-12)).contains(&t));
        for k in 0..n {
            let f: Vec<&str> = lines[at + 2 + k].split_whitespace().collect();
            assert_eq!(f.len(), 6, "species x y z radius id");
            assert_eq!(f[0], "Au");
            for v in &f[1..5] {
                v.parse::<f64>().unwrap();
            }
            assert_eq!(f[5].parse::<usize>().unwrap(), k);
        }
        at += n + 2;
        frames += 1;
    }
    assert_eq!(frames, 5);
}

#[test]
fn iof_rises_and_nbl_falls_in_a_dense_scene() {
    let (_d, out) = small_run(&[
        "--set",
        "output.t_end_s=1e-7",
        "--set",
        "output.interval_s=5e-8",
        "--set",
        "particles.count=60",
    ]);
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let rows: Vec<Vec<f64>> = ts
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (first, last) = (&rows[0], &rows[rows.len() - 1]);
    assert!(
        last[3] > first[3],
        "mean coordination grows: {} -> {}",
        first[3],
        last[3]
    );
    assert!(last[2] < first[2], "NBL falls: {} -> {}", first[2], last[2]);
    assert!(
        last[1] >= first[1],
        "IOF does not fall: {} -> {}",
        first[1],
        last[1]
    );
}

#[test]
fn analyze_reports_json_and_rdf() {
    let d = tmp();
    // a perfect 4×4 square lattice at spacing 2R in a periodic box: k = 4, NBL = 1/3, IOF = 0
    let r = 1e-7;
    let mut csv = String::from("x_m,y_m,radius_m\n");
    for i in 0..4 {
        for j in 0..4 {
            csv.push_str(&format!(
                "{:e},{:e},{r:e}\n",
                (i as f64 + 0.5) * 2.0 * r,
                (j as f64 + 0.5) * 2.0 * r
            ));
        }
    }
    let p = path(&d, "pos.csv");
    std::fs::write(&p, csv).unwrap();
    let out = path(&d, "an");
    let o = run(&[
        "analyze",
        p.to_str().unwrap(),
        "--box",
        "8e-7",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["n"], 16);
    assert_eq!(v["iof"], 0.0);
    assert!((v["nbl"].as_f64().unwrap() - 1.0 / 3.0).abs() < 1e-12);
    assert!((v["mean_coordination"].as_f64().unwrap() - 4.0).abs() < 1e-12);
    assert!(std::fs::read_to_string(out.join("rdf.csv"))
        .unwrap()
        .starts_with("r_over_d,g"));
}

#[test]
fn scene_show_and_check() {
    let o = run(&["scene", "show", "--set", "solver.rtol=1e-7"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("model choices"));
    // the printed scene is itself a valid scene with every value filled in
    let t: toml::Table = text.parse().expect("scene show prints TOML");
    assert_eq!(t["solver"]["rtol"].as_float(), Some(1e-7));
    assert_eq!(t["particles"]["count"].as_integer(), Some(2000));
    assert_eq!(t["contact"]["spring_N_m"].as_float(), Some(1.0));
    let side = t["box"]["side_m"].as_float().unwrap();
    assert!((2000.0 * std::f64::consts::PI * 1e-14 / (side * side) - 0.05).abs() < 1e-12);
    // the rule and the candidate set are logged (issue 12)
    let rule = t["capillary"]["screening"].as_str().unwrap().to_string();
    assert_eq!(t["capillary"]["neighbors"].as_str(), Some("delaunay"));
    assert!(
        text.contains(&format!("# capillary pairs: Delaunay edges (capillary.neighbors = \"delaunay\"), screening = {rule}")),
        "{text}"
    );
    for (sets, line) in [
        (
            ["capillary.neighbors=cutoff", "capillary.screening=line-of-sight"],
            "# capillary pairs: every pair closer than capillary.cutoff_m = 2e-6 m (cell list), the force tapered (C¹) from 1.6e-6 m, screening = line-of-sight",
        ),
        (
            ["capillary.neighbors=all", "capillary.screening=none"],
            "# capillary pairs: all pairs (pairwise superposition, screening = none); within 3 × 2 R_max summed directly, beyond by a Barnes–Hut tree (θ = 0.3)",
        ),
    ] {
        let o = run(&["scene", "show", "--set", sets[0], "--set", sets[1]]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains(line), "{sets:?}");
    }
    // the scene files live in the core crate (`data/` at the top level links there)
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../capfilm/data/scenes/mono-100nm.toml"
    );
    let o = run(&["scene", "check", file, "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["valid"], true);
    assert_eq!(v["n"], 2000);
}

#[test]
fn basic_bad_input_is_one_sentence() {
    let d = tmp();
    let bad = path(&d, "bad.toml");
    for (text, key) in [
        ("[particles]\ncuont = 3\n", "particles.cuont"),
        ("[particles]\nradii_m = [-1e-7]\n", "particles.radii_m[0]"),
        ("[particles]\ncoverage = 0.9\n", "particles.coverage"),
        ("[particles]\ncount = 1\n", "particles.count"),
        (
            "[particles]\nradii_m = [8e-8, 1.2e-7]\nfractions = [0.5, 0.6]\n",
            "particles.fractions",
        ),
        ("[solver]\ndt_s = 0.0\n", "solver.dt_s"),
        ("[solver]\nfac_max = 1.0\n", "solver.fac_max"),
        ("[solver]\nsafety = 1.5\n", "solver.safety"),
        (
            "[solver]\nrefine_fraction = 0.25\n",
            "solver.refine_fraction",
        ),
        (
            "[solver]\nrefine_fraction = 0.0\n",
            "solver.refine_fraction",
        ),
        ("[solver]\ncontroller = \"pid\"\n", "solver.controller"),
    ] {
        std::fs::write(&bad, text).unwrap();
        let out = path(&d, "never");
        let o = run(&["run", bad.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{text}");
        assert!(err.contains(key), "'{key}' not named in: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one sentence: {err}");
        assert!(!err.contains("panicked"));
        assert!(!out.exists(), "no output for bad input");
    }
    let o = run(&["run", "/nonexistent/scene.toml"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("/nonexistent/scene.toml"),
        "{err}"
    );
}

/// `capfilm run` prints one line of advice before a many-particle run whose
/// solver settings cost steps for nothing (issue 11 item 4): an explicit
/// adaptive method held at its stability limit on the inertial model, and
/// a Rosenbrock or multirate tolerance below the loosest one that gives
/// the same observables, or above the loosest one the timestep study
/// checked; none for the paper's scheme and the default method.
#[test]
fn run_advises_on_costly_solver_settings() {
    use capfilm::setup::{DEFAULT_RTOL, LOOSEST_MATCHING_RTOL, MULTIRATE_LOOSEST_CHECKED_RTOL};
    let d = common::tmp();
    let run = |name: &str, scene_args: Vec<String>| {
        let mut args = vec![
            "run".to_string(),
            "--out".into(),
            d.path().join(name).display().to_string(),
        ];
        args.extend(scene_args);
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let o = common::run(&args);
        common::assert_success(name, &o);
        String::from_utf8_lossy(&o.stderr)
            .lines()
            .filter(|l| l.starts_with("advice:"))
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    let case = |name: &str, extra: &[&str]| run(name, common::small_scene_args(60, extra));
    let on_default = |name: &str, extra: &[&str]| run(name, common::default_scene_args(60, extra));
    let a = case(
        "dopri5",
        &[
            "solver.method=dopri5",
            "solver.rtol=1e-3",
            "output.t_end_s=2e-9",
            "output.interval_s=1e-9",
        ],
    );
    assert_eq!(a.len(), 1, "{a:?}");
    assert!(
        a[0].contains("dopri5 on the inertial model")
            && a[0].contains(capfilm::setup::PINNED_ADVICE)
            && a[0].contains("rosenbrock"),
        "{a:?}"
    );
    let a = case(
        "ros",
        &[
            "dynamics.model=overdamped",
            "solver.method=rosenbrock",
            "solver.rtol=1e-5",
        ],
    );
    assert_eq!(a.len(), 1, "{a:?}");
    // (1e-2 / 1e-5)^(1/3) = 10.0
    let ratio = (LOOSEST_MATCHING_RTOL / 1e-5f64).powf(1.0 / 3.0);
    assert!(
        a[0].contains("solver.rtol = 1e-5") && a[0].contains(&format!("{ratio:.1}×")),
        "{a:?}"
    );
    let a = case(
        "ros-loose",
        &[
            "dynamics.model=overdamped",
            "solver.method=rosenbrock",
            "solver.rtol=1e-2",
        ],
    );
    assert!(a.is_empty(), "{a:?}");
    // ROS34PW2 on the inertial model with the lubrication-to-dashpot jump:
    // one line; with lubrication through contact, none
    let a = case(
        "ros-inertial",
        &[
            "solver.method=rosenbrock",
            "solver.rtol=1e-2",
            "output.t_end_s=2e-9",
            "output.interval_s=1e-9",
        ],
    );
    assert_eq!(a.len(), 1, "{a:?}");
    assert!(
        a[0].contains("lubrication to the contact dashpot") && a[0].contains("multirate"),
        "{a:?}"
    );
    let a = case(
        "ros-inertial-through",
        &[
            "solver.method=rosenbrock",
            "solver.rtol=1e-2",
            "lubrication.through_contact=true",
            "output.t_end_s=2e-9",
            "output.interval_s=1e-9",
        ],
    );
    assert!(a.is_empty(), "{a:?}");
    // a method that needs the exact Jacobian: one line, naming the W-methods
    let a = case(
        "rodas4",
        &[
            "dynamics.model=overdamped",
            "solver.method=rodas4",
            "solver.rtol=1e-2",
            "output.t_end_s=2e-9",
            "output.interval_s=1e-9",
        ],
    );
    assert_eq!(a.len(), 1, "{a:?}");
    assert!(
        a[0].contains("rodas4 is not a W-method") && a[0].contains("multirate"),
        "{a:?}"
    );
    let a = case("verlet", &[]);
    assert!(a.is_empty(), "{a:?}");
    // the default method at its default tolerance: none; tighter: the cost,
    // (3e-2 / 1e-2)^(1/3) = 1.4
    let a = on_default("multirate", &[]);
    assert!(a.is_empty(), "{a:?}");
    let a = on_default("multirate-tight", &["solver.rtol=1e-2"]);
    assert_eq!(a.len(), 1, "{a:?}");
    let ratio = (DEFAULT_RTOL / 1e-2f64).powf(1.0 / 3.0);
    assert!(
        a[0].contains(&format!("is below {DEFAULT_RTOL:e}"))
            && a[0].contains(&format!("{ratio:.1}×")),
        "{a:?}"
    );
    // its family's loosest, the largest rtol a scene may set: none
    let a = on_default(
        "multirate-loosest",
        &[&format!("solver.rtol={MULTIRATE_LOOSEST_CHECKED_RTOL:e}")],
    );
    assert!(a.is_empty(), "{a:?}");
    // rosenbrock at the default tolerance, past the loosest its rows of the
    // timestep study ran at: one line naming the checked one
    let a = on_default("ros-default", &["solver.method=rosenbrock"]);
    assert_eq!(a.len(), 1, "{a:?}");
    assert!(
        a[0].contains(&format!("is above {LOOSEST_MATCHING_RTOL:e}"))
            && a[0].contains(&format!("--set solver.rtol={LOOSEST_MATCHING_RTOL:e}")),
        "{a:?}"
    );
}

#[test]
fn a_c1_switch_width_is_logged_with_the_run() {
    // a model option (docs/DESIGN.md §2): in scene.resolved.toml and the notes
    // of summary.json when set, absent from both when off
    let (_d, out) = small_run(&[
        "--set",
        "contact.switch_width_m=2e-10",
        "--set",
        "vdw.switch_width_m=1e-10",
    ]);
    let scene = |dir: &std::path::Path| -> toml::Table {
        toml::from_str(&std::fs::read_to_string(dir.join("scene.resolved.toml")).unwrap()).unwrap()
    };
    let width =
        |t: &toml::Table, law: &str| t[law].get("switch_width_m").and_then(|v| v.as_float());
    let notes = |dir: &std::path::Path| {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        s["model"]["notes"].to_string()
    };
    let t = scene(&out);
    assert_eq!(width(&t, "contact"), Some(2e-10));
    assert_eq!(width(&t, "vdw"), Some(1e-10));
    let n = notes(&out);
    assert!(n.contains("contact.switch_width_m") && n.contains("vdw.switch_width_m"));
    let (_d2, sharp) = small_run(&[]);
    let t2 = scene(&sharp);
    assert_eq!((width(&t2, "contact"), width(&t2, "vdw")), (None, None));
    assert!(!notes(&sharp).contains("switch_width_m"));
}
