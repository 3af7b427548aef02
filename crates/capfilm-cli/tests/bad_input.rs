//! Bad-input catalogue: every bad scene value, scene file, `--set`, positions
//! file and output directory is refused with a non-zero exit, one line on
//! stderr (`error: ...`) that names the field or file and what is allowed,
//! no panic, and no output left behind.

mod common;

use common::{assert_clean_failure, run};
use std::path::Path;

/// The output directory must not exist after a refused run, or be empty.
fn assert_no_output(case: &str, out: &Path) {
    if out.exists() {
        let left: Vec<_> = std::fs::read_dir(out)
            .map(|d| d.filter_map(|e| e.ok()).map(|e| e.file_name()).collect())
            .unwrap_or_default();
        assert!(left.is_empty(), "{case}: files left in --out: {left:?}");
    }
}

/// `capfilm run --out DIR` on the small scene plus `sets`; must fail cleanly
/// naming every needle, and leave DIR absent or empty.
fn refuse_sets(sets: &[&str], needles: &[&str]) {
    let d = common::tmp();
    let out = d.path().join("out");
    let mut args: Vec<String> = vec!["run".into(), "--out".into(), out.display().to_string()];
    args.extend(common::small_scene_args(20, sets));
    let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    let case = sets.join(" ");
    let o = run(&args);
    assert_clean_failure(&case, &o, needles);
    assert_no_output(&case, &out);
}

/// `capfilm run SCENE --out DIR` on a scene file with `text`.
fn refuse_file(text: &[u8], needles: &[&str]) {
    let d = common::tmp();
    let scene = d.path().join("bad-scene.toml");
    std::fs::write(&scene, text).unwrap();
    let out = d.path().join("out");
    let case = String::from_utf8_lossy(text).to_string();
    let o = run(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_clean_failure(&case, &o, &[&["bad-scene.toml"], needles].concat());
    assert_no_output(&case, &out);
    // `scene check` refuses it the same way
    let o = run(&["scene", "check", scene.to_str().unwrap()]);
    assert_clean_failure(&format!("scene check: {case}"), &o, needles);
}

#[test]
fn malformed_scene_files() {
    refuse_file(
        b"name = \"x\"\n[particles\ncount = 3\n",
        &[
            "not valid TOML",
            "at line 2, column 11",
            "line 2 reads `[particles`",
        ],
    );
    refuse_file(
        b"[particles]\ncount = = 3\n",
        &[
            "not valid TOML",
            "at line 2, column 9",
            "line 2 reads `count = = 3`",
        ],
    );
    refuse_file(b"\xff\xfe\x00garbage", &["read the scene file"]);
    refuse_file(
        b"[particles]\ncuont = 3\n",
        &[
            "particles.cuont",
            "allowed here",
            "the key is at line 2, column 1: `cuont = 3`",
        ],
    );
    refuse_file(
        b"[solverr]\nmethod = \"rk4\"\n",
        &["solverr", "allowed here", "line 1, column 2: `[solverr]`"],
    );
    refuse_file(
        b"particles = 3\n",
        &["particles", "must be a table", "line 1, column 1"],
    );
    refuse_file(
        b"seed = 2\n\n[particles]\ncount = \"many\"\n",
        &[
            "particles.count",
            "whole number",
            "line 4, column 1: `count = \"many\"`",
        ],
    );
    refuse_file(
        b"[particles]\nradii_m = 1e-7\n",
        &["particles.radii_m", "array"],
    );
    refuse_file(b"[output]\nt_end_s = true\n", &["output.t_end_s", "number"]);
}

#[test]
fn non_positive_or_non_finite_physical_values() {
    for v in ["-1e-7", "0.0", "nan", "inf"] {
        refuse_sets(
            &[&format!("particles.radii_m=[{v}]")],
            &["particles.radii_m[0]", "finite and > 0"],
        );
    }
    let keys = [
        "particles.density_kg_m3",
        "liquid.density_kg_m3",
        "liquid.viscosity_Pa_s",
        "liquid.temperature_K",
        "liquid.surface_tension_N_m",
        "solver.dt_s",
        "output.t_end_s",
        "contact.spring_N_m",
    ];
    for key in keys {
        for v in ["-1", "0", "nan", "-inf", "inf"] {
            refuse_sets(&[&format!("{key}={v}")], &[key, "finite and > 0"]);
        }
    }
    for v in ["0", "-1e-6", "nan", "1"] {
        refuse_sets(
            &["solver.method=dopri5", &format!("solver.rtol={v}")],
            &["solver.rtol", "1e-14 ≤ rtol ≤ 0.1"],
        );
    }
    refuse_sets(
        &["particles.radii_m=[2e-3]"],
        &["particles.radii_m[0]", "1e-3"],
    );
    refuse_sets(
        &["contact.restitution=1.5"],
        &["contact.restitution", "≤ 1"],
    );
    refuse_sets(
        &["contact.switch_width_m=-1e-10"],
        &["contact.switch_width_m", "0 ≤ w ≤ 1e-8 m"],
    );
    refuse_sets(
        &["vdw.switch_width_m=1e-9"],
        &["vdw.switch_width_m", "0 ≤ w ≤ vdw.min_gap_m"],
    );
    for v in ["-1e-10", "2e-8", "nan"] {
        refuse_sets(
            &[&format!("lubrication.overdamped_ramp_m={v}")],
            &["lubrication.overdamped_ramp_m", "0 ≤ w ≤ 1e-8 m"],
        );
    }
    refuse_sets(
        &["lubrication.overdamped=\"implicit\""],
        &["lubrication.overdamped"],
    );
    refuse_sets(
        &["capillary.filling_angle_deg=120"],
        &["capillary.filling_angle_deg", "90"],
    );
}

#[test]
fn coverage_count_fractions_and_radii() {
    for v in ["0", "-0.1", "nan"] {
        refuse_sets(
            &[&format!("particles.coverage={v}")],
            &["particles.coverage", "0 < coverage ≤ 0.5"],
        );
    }
    // above the random-placement limit, with the reason
    refuse_sets(
        &["particles.coverage=0.6"],
        &["particles.coverage", "0.5", "jams at 0.547"],
    );
    for n in ["0", "1"] {
        refuse_sets(
            &[&format!("particles.count={n}")],
            &["particles.count", "at least 2"],
        );
    }
    refuse_sets(
        &["particles.count=-3"],
        &["particles.count", "whole number"],
    );
    refuse_sets(
        &["particles.fractions=[0.5, 0.5]"],
        &["particles.fractions", "same length as particles.radii_m"],
    );
    refuse_sets(
        &[
            "particles.radii_m=[80e-9, 120e-9]",
            "particles.fractions=[0.3, 0.3]",
        ],
        &["particles.fractions", "sum to 1"],
    );
    refuse_sets(
        &[
            "particles.radii_m=[80e-9, 120e-9]",
            "particles.fractions=[1.5, -0.5]",
        ],
        &["particles.fractions[0]", "0 ≤ fraction ≤ 1"],
    );
    refuse_sets(
        &[
            "particles.radii_m=[80e-9, 100e-9, 120e-9]",
            "particles.fractions=[0.3, 0.3, 0.4]",
        ],
        &["particles.radii_m", "positions_m"],
    );
    refuse_sets(&["particles.radii_m=[]"], &["particles.radii_m", "empty"]);
    // a box too small for the implied coverage
    refuse_sets(&["box.side_m=1e-6"], &["particles.coverage", "0.5"]);
}

#[test]
fn explicit_positions() {
    let two = |a: &str, b: &str| format!("particles.positions_m=[{a}, {b}]");
    refuse_sets(
        &[
            "particles.count=2",
            "box.side_m=2e-6",
            &two("[5e-7, 5e-7]", "[6e-7, 5e-7]"),
        ],
        &["particles.positions_m[0] and [1] overlap", "radius sum"],
    );
    // overlapping only through the periodic seam
    refuse_sets(
        &[
            "particles.count=2",
            "box.side_m=2e-6",
            &two("[1e-8, 5e-7]", "[1.99e-6, 5e-7]"),
        ],
        &["overlap"],
    );
    refuse_sets(
        &[
            "particles.count=2",
            "box.side_m=2e-6",
            &two("[5e-7, 5e-7]", "[3e-6, 5e-7]"),
        ],
        &["particles.positions_m[1]", "must lie in the box"],
    );
    refuse_sets(
        &[
            "particles.count=2",
            "box.side_m=2e-6",
            &two("[5e-7, 5e-7]", "[-1e-7, 5e-7]"),
        ],
        &["particles.positions_m[1]", "must lie in the box"],
    );
    refuse_sets(
        &[
            "particles.count=2",
            "box.side_m=2e-6",
            &two("[5e-7, 5e-7]", "[1e-6, nan]"),
        ],
        &["particles.positions_m[1]", "finite"],
    );
    refuse_sets(
        &[
            "particles.count=3",
            "box.side_m=2e-6",
            &two("[5e-7, 5e-7]", "[1e-6, 1e-6]"),
        ],
        &["particles.count", "number of particles.positions_m (2)"],
    );
    refuse_sets(
        &["particles.count=2", &two("[5e-7, 5e-7]", "[1e-6]")],
        &["particles.positions_m", "length 2"],
    );
    refuse_sets(
        &[
            "particles.count=1",
            "box.side_m=2e-6",
            "particles.positions_m=[[5e-7, 5e-7]]",
        ],
        &["particles.positions_m", "at least 2"],
    );
    refuse_sets(
        &[
            "particles.count=2",
            "box.side_m=2e-6",
            "particles.radii_m=[1e-7, 1e-7, 1e-7]",
            &two("[5e-7, 5e-7]", "[1e-6, 1e-6]"),
        ],
        &["particles.radii_m", "one per particle (2)"],
    );
}

#[test]
fn unknown_names_and_bad_set_arguments() {
    refuse_sets(
        &["solver.method=leapfrog"],
        &["solver.method", "leapfrog", "dopri5"],
    );
    refuse_sets(
        &["capillary.model=exact"],
        &["capillary.model", "bessel", "asymptotic"],
    );
    refuse_sets(
        &["dynamics.model=brownian"],
        &["dynamics.model", "inertial", "overdamped"],
    );
    refuse_sets(&["box.boundary=closed"], &["box.boundary", "periodic"]);
    refuse_sets(
        &["solver.rtool=1e-6"],
        &["solver.rtool", "allowed at 'solver'"],
    );
    refuse_sets(&["nosuch.key=1"], &["nosuch.key"]);
    refuse_sets(&["solver=1"], &["solver", "is a table"]);
    refuse_sets(&["solver.dt_s"], &["key.path=VALUE"]);
    refuse_sets(&["=3"], &["empty"]);
    refuse_sets(&["solver..dt_s=1"], &["empty part"]);
    refuse_sets(&["solver.dt_s=abc"], &["solver.dt_s", "number"]);
    // meant as TOML (opens an array): a TOML error at that flag, not a string
    refuse_sets(
        &["particles.count=[1"],
        &[
            "--set 'particles.count=[1'",
            "not valid TOML at line 1, column 3",
            "line 1 reads `[1`",
        ],
    );
    refuse_sets(
        &["name=\"unclosed"],
        &[
            "--set 'name=\"unclosed'",
            "not valid TOML at line 1, column",
        ],
    );
    refuse_sets(&["solver.dt_s=[1e-10]"], &["solver.dt_s", "number"]);
    refuse_sets(
        &["solver.method=verlet-explicit", "dynamics.model=overdamped"],
        &["verlet-explicit", "inertial"],
    );
    refuse_sets(
        &[
            "brownian.coupling=drift",
            "solver.method=rosenbrock",
            "dynamics.model=overdamped",
        ],
        &["brownian.coupling", "multirate", "split"],
    );
    refuse_sets(&["brownian.coupling=kick"], &["brownian.coupling", "drift"]);
}

#[test]
fn output_grid_limits() {
    // a tiny interval once exhausted memory building the output times
    refuse_sets(&["output.interval_s=1e-300"], &["output.interval_s", "1e7"]);
    refuse_sets(
        &["output.checkpoint_interval_s=1e-300"],
        &["output.checkpoint_interval_s", "1e7"],
    );
    refuse_sets(
        &["output.interval_s=1e-6"],
        &["output.interval_s", "t_end_s"],
    );
    refuse_sets(
        &["output.checkpoint_interval_s=0"],
        &["checkpoint_interval_s"],
    );
    refuse_sets(
        &["output.trajectory_interval_s=-1"],
        &["output.trajectory_interval_s", "≥ 0"],
    );
    // the step count of a fixed-step method (the default method is adaptive)
    refuse_sets(
        &["solver.method=verlet", "solver.dt_s=1e-30"],
        &["solver.dt_s", "1e13"],
    );
    refuse_sets(&["analysis.rdf_bins=0"], &["analysis.rdf_bins"]);
    for bad in ["-0.1", "2.5", "nan"] {
        refuse_sets(
            &[&format!("output.stop_at_overlap={bad}")],
            &["output.stop_at_overlap", "0 ≤ fraction ≤ 2"],
        );
        refuse_sets(
            &[&format!("output.stop_at_largest_cluster={bad}")],
            &["output.stop_at_largest_cluster", "0 ≤ fraction ≤ 1"],
        );
    }
}

#[test]
fn missing_files_and_unwritable_output() {
    let d = common::tmp();
    let missing = d.path().join("no-such-scene.toml");
    let o = run(&["run", missing.to_str().unwrap()]);
    assert_clean_failure("missing scene", &o, &["no-such-scene.toml"]);
    let o = run(&["scene", "check", missing.to_str().unwrap()]);
    assert_clean_failure("missing scene (check)", &o, &["no-such-scene.toml"]);
    let o = run(&["run", d.path().to_str().unwrap()]);
    assert_clean_failure("scene is a directory", &o, &["scene file"]);

    // --out under a regular file (root ignores permissions, so use this)
    let file = d.path().join("plain-file");
    std::fs::write(&file, b"x").unwrap();
    let out = file.join("out");
    let mut args: Vec<String> = vec!["run".into(), "--out".into(), out.display().to_string()];
    args.extend(common::small_scene_args(20, &[]));
    let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    let o = run(&args);
    assert_clean_failure("out under a file", &o, &["plain-file", "output directory"]);
    assert_eq!(std::fs::read(&file).unwrap(), b"x");

    // --out is itself a regular file
    let o = run(&[
        "run",
        "--out",
        file.to_str().unwrap(),
        "--set",
        "particles.count=20",
    ]);
    assert_clean_failure("out is a file", &o, &["plain-file"]);
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
}

/// `capfilm analyze` on a positions file with `text`.
fn refuse_analyze(text: &[u8], extra: &[&str], needles: &[&str]) {
    let d = common::tmp();
    let csv = d.path().join("positions.csv");
    std::fs::write(&csv, text).unwrap();
    let out = d.path().join("out");
    let mut args = vec![
        "analyze",
        csv.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    if !extra.contains(&"--box") {
        args.extend_from_slice(&["--box", "1e-6"]);
    }
    args.extend_from_slice(extra);
    let case = format!("analyze {:?} {extra:?}", String::from_utf8_lossy(text));
    let o = run(&args);
    assert_clean_failure(&case, &o, needles);
    assert_no_output(&case, &out);
}

#[test]
fn bad_positions_files_for_analyze() {
    const H: &str = "x_m,y_m,radius_m\n";
    let ok2 = format!("{H}1e-7,1e-7,5e-8\n4e-7,4e-7,5e-8\n");
    refuse_analyze(b"", &[], &["positions.csv", "empty"]);
    refuse_analyze(H.as_bytes(), &[], &["positions.csv", "no particle rows"]);
    refuse_analyze(
        b"x,y,r\n1,2,3\n",
        &[],
        &["positions.csv", "missing column 'x_m'"],
    );
    refuse_analyze(
        format!("{H}1e-7,1e-7\n").as_bytes(),
        &[],
        &["positions.csv", "line 2", "fields"],
    );
    refuse_analyze(
        format!("{H}1e-7,abc,5e-8\n4e-7,4e-7,5e-8\n").as_bytes(),
        &[],
        &["positions.csv", "line 2", "y_m", "not a number"],
    );
    refuse_analyze(
        format!("{H}1e-7,1e-7,5e-8\nnan,4e-7,5e-8\n").as_bytes(),
        &[],
        &["positions.csv", "line 3", "not finite"],
    );
    refuse_analyze(
        format!("{H}1e-7,1e-7,-5e-8\n4e-7,4e-7,5e-8\n").as_bytes(),
        &[],
        &["positions.csv", "radius"],
    );
    refuse_analyze(
        format!("{H}1e-7,1e-7,5e-8\n").as_bytes(),
        &[],
        &["positions.csv", "at least 2"],
    );
    refuse_analyze(b"\xff\xfe\x00\x01binary", &[], &["positions.csv"]);
    refuse_analyze(
        ok2.as_bytes(),
        &["--bond-tolerance", "5"],
        &["--bond-tolerance"],
    );
    refuse_analyze(
        ok2.as_bytes(),
        &["--bond-tolerance", "nan"],
        &["--bond-tolerance"],
    );
    refuse_analyze(ok2.as_bytes(), &["--box", "-1"], &["--box", "> 0"]);
    refuse_analyze(ok2.as_bytes(), &["--box", "abc"], &["--box", "invalid"]);

    let d = common::tmp();
    let o = run(&[
        "analyze",
        d.path().join("nope.csv").to_str().unwrap(),
        "--box",
        "1e-6",
    ]);
    assert_clean_failure("analyze missing file", &o, &["nope.csv"]);
    let o = run(&["analyze", d.path().to_str().unwrap(), "--box", "1e-6"]);
    assert_clean_failure("analyze a directory", &o, &["cannot read"]);
    // output directory under a regular file
    let csv = d.path().join("p.csv");
    std::fs::write(&csv, &ok2).unwrap();
    let file = d.path().join("plain-file");
    std::fs::write(&file, b"x").unwrap();
    let out = file.join("out");
    let o = run(&[
        "analyze",
        csv.to_str().unwrap(),
        "--box",
        "1e-6",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_clean_failure("analyze out under a file", &o, &["plain-file"]);
}

#[test]
fn command_line_usage_errors_are_one_line() {
    for (case, args, needle) in [
        ("unknown command", vec!["frobnicate"], "frobnicate"),
        ("missing scene", vec!["scene", "check"], "<SCENE>"),
        ("unknown flag", vec!["run", "--bogus"], "--bogus"),
        (
            "resume with scene",
            vec!["run", "x.toml", "--resume", "d"],
            "--resume",
        ),
    ] {
        let o = run(&args);
        assert_clean_failure(case, &o, &[needle]);
    }
}

#[test]
fn resume_without_a_valid_checkpoint() {
    let d = common::tmp();
    let o = run(&["run", "--resume", d.path().to_str().unwrap()]);
    assert_clean_failure(
        "no checkpoint",
        &o,
        &["checkpoint", "checkpoint_interval_s"],
    );
    std::fs::write(d.path().join("checkpoint.bin"), b"garbage").unwrap();
    let o = run(&["run", "--resume", d.path().to_str().unwrap()]);
    assert_clean_failure("garbage checkpoint", &o, &["checkpoint.bin", "not a valid"]);
    let o = run(&[
        "run",
        "--resume",
        d.path().to_str().unwrap(),
        "--set",
        "solver.dt_s=1e-11",
    ]);
    assert_clean_failure("--set with --resume", &o, &["--set", "--resume"]);
    let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().collect();
    assert_eq!(names.len(), 1, "a refused resume must not create files");
}

#[test]
fn capillary_candidate_sets() {
    // the rule and the candidate set must fit together
    refuse_sets(
        &["capillary.neighbors=cutoff", "capillary.screening=gabriel"],
        &["capillary.screening", "gabriel", "delaunay"],
    );
    refuse_sets(
        &[
            "capillary.neighbors=all",
            "capillary.screening=line-of-sight",
        ],
        &["capillary.neighbors", "all", "none"],
    );
    refuse_sets(
        &[
            "capillary.neighbors=cutoff",
            "capillary.screening=none",
            "capillary.cutoff_m=2e-7",
        ],
        &["capillary.cutoff_m", "2 R_max"],
    );
    // the 20-particle scene's box is 1.45 µm wide
    refuse_sets(
        &[
            "capillary.neighbors=cutoff",
            "capillary.screening=none",
            "capillary.cutoff_m=2e-6",
        ],
        &["capillary.cutoff_m", "half the periodic box side"],
    );
    refuse_sets(
        &["capillary.neighbors=all", "capillary.screening=none"],
        &["box.side_m", "too small", "near reach"],
    );
    for v in ["-0.1", "1.5", "nan"] {
        refuse_sets(
            &[&format!("capillary.tree_theta={v}")],
            &["capillary.tree_theta", "0 ≤ θ ≤ 1"],
        );
    }
    refuse_sets(&["capillary.cutoff_m=0"], &["capillary.cutoff_m", "> 0"]);
    refuse_sets(&["capillary.neighbors=ring"], &["capillary.neighbors"]);
}

#[test]
fn rosenbrock_options_need_a_rosenbrock_method() {
    refuse_sets(
        &["solver.method=dopri5", "solver.error_estimate=filtered"],
        &["solver.error_estimate", "filtered", "Rosenbrock", "plain"],
    );
    refuse_sets(
        &["solver.method=rodas4", "solver.jacobian=short-range"],
        &["solver.jacobian", "short-range", "W-method"],
    );
    refuse_sets(
        &["solver.error_estimate=smoothed"],
        &["solver.error_estimate", "smoothed"],
    );
    let o = run(&["study", "timestep", "--step-limits", "--quick"]);
    assert_clean_failure(
        "--step-limits elsewhere",
        &o,
        &["--step-limits", "performance"],
    );
}
