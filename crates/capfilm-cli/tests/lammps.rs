//! LAMMPS as an anchor (`performance::lammps`): the table and data file capfilm
//! writes for LAMMPS, checked against capfilm's own laws and initial
//! positions; and (ignored by default: it needs LAMMPS, which `.ci/run`
//! installs with `scripts/lammps/install.sh` before running it) LAMMPS's
//! forces from that table against capfilm's 1/L + spring at a few
//! distances, within the table's interpolation bound.

mod common;

use capfilm::init::clustered::paper_scene;
use capfilm::init::initial_positions;
use capfilm_studies::performance::lammps::{AnchorScene, Lammps, CUTOFF_M, INSTALL_HINT};
use capfilm_studies::performance::limits::{FLOOR_TARGET, LAMMPS_TARGET};
use std::path::Path;

fn anchor() -> AnchorScene {
    AnchorScene::from_resolved(&paper_scene(2000, &[]).unwrap()).unwrap()
}

/// Distances of the check, m: deep and shallow overlap, just inside and
/// outside contact, and the 1/L range up to just below the 2 µm cut-off.
const DISTANCES: [f64; 9] = [
    1.2e-7, 1.5e-7, 1.95e-7, 1.995e-7, 2.02e-7, 2.5e-7, 5e-7, 1e-6, 1.9e-6,
];

fn parse_table(path: &Path) -> Vec<(f64, f64, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip_while(|l| !l.starts_with("N "))
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (v[1], v[2], v[3])
        })
        .collect()
}

/// The table holds capfilm's force at every node (to the 17 digits it is
/// written with), the spring onset 2R is a node, and the energy column is
/// consistent with the force column (trapezoid rule between nodes, to its
/// own error h_r² |F''|/12 per bin).
#[test]
fn table_holds_capfilm_laws() {
    let a = anchor();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.table");
    a.write_table(&p).unwrap();
    let rows = parse_table(&p);
    assert_eq!(rows.len(), a.table_points);
    assert!((rows[0].0 - a.r_lo).abs() <= 1e-15 * a.r_lo);
    assert!((rows[rows.len() - 1].0 - CUTOFF_M).abs() <= 1e-15 * CUTOFF_M);
    let mut onset_is_node = false;
    for &(r, _, f) in &rows {
        let want = a.capfilm_force(r);
        assert!(
            (f - want).abs() <= 1e-15 * (a.c / r + a.spring * (2.0 * a.radius - r).max(0.0)),
            "r = {r:e}: table {f:e}, capfilm {want:e}"
        );
        onset_is_node |= (r - 2.0 * a.radius).abs() <= 1e-12 * a.radius;
    }
    assert!(onset_is_node, "r = 2R is not a table node");
    // E(r_c) = 0 and −dE/dr = F
    assert!(rows[rows.len() - 1].1.abs() < 1e-30);
    for w in rows.windows(2).step_by(97) {
        let (r0, e0, f0) = w[0];
        let (r1, e1, f1) = w[1];
        let hr = r1 - r0;
        let de = -(e1 - e0);
        let trap = 0.5 * (f0 + f1) * hr;
        // |F''| ≤ 2C/r³ (the spring is linear in r)
        let tol = hr.powi(3) / 12.0 * 2.0 * a.c / r0.powi(3) + 1e-12 * (e0.abs() + e1.abs());
        assert!((de - trap).abs() <= tol, "r = {r0:e}: {de:e} vs {trap:e}");
    }
}

/// The interpolation LAMMPS does (F/r linear in r² between nodes) stays
/// within the stated bound of capfilm's force, between and at nodes, and
/// the bound is small against the force at the check's distances.
#[test]
fn interpolation_error_within_the_stated_bound() {
    let a = anchor();
    let mut worst: f64 = 0.0;
    let m = 20_000;
    for k in 0..m {
        let r = a.r_lo + (CUTOFF_M - a.r_lo) * (k as f64 + 0.37) / m as f64;
        let interp = a.table_force_interpolated(r).unwrap();
        let err = (interp - a.capfilm_force(r)).abs();
        let bound = a.interpolation_bound(r);
        assert!(err <= bound, "r = {r:e}: error {err:e} > bound {bound:e}");
        worst = worst.max(err / bound);
    }
    // against the size of the two terms (the net force crosses zero near
    // r ≈ 194 nm, where spring and 1/L cancel)
    for r in DISTANCES {
        let scale = a.c / r + (a.spring * (2.0 * a.radius - r)).max(0.0);
        let rel = a.interpolation_bound(r) / scale;
        eprintln!("r = {r:e}: bound / (|1/L| + |spring|) = {rel:.2e}");
        assert!(rel < 1e-4, "r = {r:e}: bound {rel:e} of the force terms");
    }
    eprintln!("largest interpolation error / bound: {worst:.3}");
}

/// The data file places capfilm's initial positions, ids in capfilm order.
#[test]
fn data_file_has_capfilm_positions() {
    let r = paper_scene(2000, &[]).unwrap();
    let a = AnchorScene::from_resolved(&r).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.data");
    a.write_data(&p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    let want = initial_positions(&r).unwrap();
    let atoms: Vec<Vec<f64>> = text
        .lines()
        .skip_while(|l| !l.starts_with("Atoms"))
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(atoms.len(), want.len());
    for (k, (row, w)) in atoms.iter().zip(&want).enumerate() {
        assert_eq!(row[0] as usize, k + 1);
        assert_eq!([row[2], row[3]], *w, "atom {}", k + 1);
    }
    assert!(text.contains(&format!("0 {:.17e} xlo xhi", r.side)));
}

/// LAMMPS's forces from the table against capfilm's 1/L + spring, at
/// `DISTANCES`: pairs far apart in one box (more than the cut-off plus
/// skin between pairs), `run 0`, forces written by `write_dump`.
#[test]
#[ignore = "needs LAMMPS: scripts/lammps/install.sh (run by .ci/run)"]
fn lammps_forces_match_capfilm() {
    let l = Lammps::find().unwrap_or_else(|e| panic!("{e}; {INSTALL_HINT}"));
    eprintln!("{} at {}", l.version, l.lmp.display());
    let a = anchor();
    let dir = tempfile::tempdir().unwrap();
    a.write_table(&dir.path().join("t.table")).unwrap();
    let gap = 5e-6;
    let (wx, wy) = (4.0 * gap, gap * DISTANCES.len() as f64);
    let mut data = format!(
        "pairs\n\n{} atoms\n1 atom types\n\n0 {wx:e} xlo xhi\n0 {wy:e} ylo yhi\n-1e-6 1e-6 zlo zhi\n\nMasses\n\n1 {:e}\n\nAtoms # atomic\n\n",
        2 * DISTANCES.len(),
        a.mass
    );
    for (k, d) in DISTANCES.iter().enumerate() {
        let y = (k as f64 + 0.5) * gap;
        data += &format!(
            "{} 1 {:.17e} {y:.17e} 0\n{} 1 {:.17e} {y:.17e} 0\n",
            2 * k + 1,
            gap,
            2 * k + 2,
            gap + d
        );
    }
    std::fs::write(dir.path().join("p.data"), data).unwrap();
    let input = format!(
        "units si\ndimension 2\nboundary p p p\natom_style atomic\nread_data p.data\n\
         pair_style table linear {}\npair_coeff 1 1 t.table CAPFILM {CUTOFF_M:e}\n\
         neighbor 1e-7 bin\nrun 0\n\
         write_dump all custom f.dump id fx fy modify sort id format float %.17e\n",
        a.table_points
    );
    std::fs::write(dir.path().join("in.check"), input).unwrap();
    let out = l
        .command(1, 1, &["-in", "in.check", "-log", "none", "-nocite"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "LAMMPS failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let dump = std::fs::read_to_string(dir.path().join("f.dump")).unwrap();
    let f: Vec<[f64; 2]> = dump
        .lines()
        .skip_while(|l| !l.starts_with("ITEM: ATOMS"))
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[1], v[2]]
        })
        .collect();
    assert_eq!(f.len(), 2 * DISTANCES.len());
    for (k, &d) in DISTANCES.iter().enumerate() {
        // atom 2k+2 sits at +d along x from atom 2k+1: its fx is F(d), > 0 repulsive
        let (f1, f2) = (f[2 * k], f[2 * k + 1]);
        let want = a.capfilm_force(d);
        let emulated = a.table_force_interpolated(d).unwrap();
        let bound = a.interpolation_bound(d);
        eprintln!(
            "r = {d:.4e} m: LAMMPS {:.10e} N, capfilm {want:.10e} N, rel diff {:.2e}, bound {:.2e}",
            f2[0],
            ((f2[0] - want) / want).abs(),
            bound / want.abs()
        );
        assert!(
            (f2[0] - want).abs() <= bound,
            "r = {d:e}: LAMMPS {:e} vs capfilm {want:e} (bound {bound:e})",
            f2[0]
        );
        assert!(
            (f2[0] - emulated).abs() <= 1e-9 * want.abs(),
            "r = {d:e}: LAMMPS {:e} vs the emulated table {emulated:e}",
            f2[0]
        );
        // Newton's third law and no force across
        assert!((f1[0] + f2[0]).abs() <= 1e-12 * want.abs());
        assert!(f1[1].abs() <= 1e-12 * want.abs() && f2[1].abs() <= 1e-12 * want.abs());
    }
}

/// The floor's force loop computes the scheme's conservative accelerations
/// on the default scene (line-of-sight screening: the weight of every
/// capillary pair from its occluder list) and on the Gabriel scene (same
/// pairs, same laws; it sums in the same pair order, so only the rounding
/// of the running sums and of L and the unit vector may differ: 1e-12 of
/// the largest |a|).
#[test]
fn floor_forces_are_the_schemes_conservative_forces() {
    for sets in [vec![], vec!["capillary.screening=\"gabriel\"".to_string()]] {
        floor_matches_scheme(&sets);
    }
}

fn floor_matches_scheme(sets: &[String]) {
    use capfilm::solvers::OdeSystem;
    let (r, y) = capfilm::init::clustered::clustered_state(2000, 1, sets).unwrap();
    let mut sim = capfilm::simulation::Simulation::with_state(&r, 0.0, y).unwrap();
    sim.rebuild().unwrap();
    let mut f = capfilm_studies::performance::floor::Floor::from_sim(&sim).unwrap();
    // the default scene's capillary pairs carry occluders, the Gabriel scene's none
    assert_eq!(f.los_pairs > 0, sets.is_empty(), "{sets:?}");
    f.forces();
    let n = sim.n();
    let x = sim.y()[..2 * n].to_vec();
    let mut a = vec![0.0; 2 * n];
    assert!(sim.system_mut().conservative_accel(&x, &mut a));
    let fa = f.accelerations();
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for i in 0..n {
        for c in 0..2 {
            let d = (fa[i][c] - a[2 * i + c]).abs();
            assert!(
                d <= 1e-12 * scale,
                "{sets:?} particle {i}.{c}: floor {} vs scheme {}",
                fa[i][c],
                a[2 * i + c]
            );
        }
    }
    // and the damping loop finds damped pairs in this clustered state
    f.damping();
    assert!(f.damped_pairs() > 0 && f.damped_pairs() <= f.short_pairs);
}

/// `capfilm study performance --lammps --quick`: LAMMPS.md with its
/// sections, the floor measured, capfilm bit-identical on 1 and 2 threads;
/// LAMMPS's numbers where it is installed, else the install hint.
#[test]
fn lammps_side_by_side_quick_writes_its_report() {
    let d = common::tmp();
    let out = d.path().join("perf");
    let o = common::run(&[
        "study",
        "performance",
        "--lammps",
        "--quick",
        "--out",
        out.to_str().unwrap(),
    ]);
    common::assert_success("study performance --lammps --quick", &o);
    let report = std::fs::read_to_string(out.join("LAMMPS.md")).unwrap();
    let h: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("lammps.json")).unwrap()).unwrap();
    assert_eq!(h["capfilm_1_2_threads_bit_identical"], true);
    let fl = &h["floor"];
    for k in ["paper_us_median", "floor_us_median", "ratio"] {
        let v = fl[k].as_f64().unwrap();
        assert!(v.is_finite() && v > 0.0, "floor {k} = {v}");
    }
    // the targets as the named limits judge them, and LAMMPS.md shows the
    // result's numbers as the template's filters format them
    let ratio = fl["ratio"].as_f64().unwrap();
    assert_eq!(h["floor_met"], ratio <= FLOOR_TARGET);
    assert_eq!(h["limits"]["floor_target"].as_f64(), Some(FLOOR_TARGET));
    assert!(report.contains(&format!("**{ratio:.2}×**")), "{report}");
    assert!(report.contains(&format!("N = {}", h["n"])));
    if Lammps::find().is_ok() {
        let x1 = h["capfilm_vs_lammps_1_1"].as_f64().unwrap();
        assert!(x1 > 0.0);
        assert_eq!(h["single_met"], x1 >= LAMMPS_TARGET);
        assert!(report.contains(&format!("{x1:.2}×")));
    } else {
        assert_eq!(h["single_met"], false);
        assert!(report.contains(INSTALL_HINT));
    }
    assert!(
        !out.join(".lammps-runs").exists(),
        "scratch runs left behind"
    );
}

#[test]
fn lammps_flag_is_for_the_performance_study_only() {
    let d = common::tmp();
    let out = d.path().join("x");
    let o = common::run(&[
        "study",
        "stability",
        "--lammps",
        "--out",
        out.to_str().unwrap(),
    ]);
    common::assert_clean_failure("study stability --lammps", &o, &["--lammps", "performance"]);
}

/// Without LAMMPS the side-by-side section says so and how to install it,
/// and the capfilm and floor parts still run.
#[test]
fn without_lammps_the_report_says_how_to_install_it() {
    let d = common::tmp();
    let out = d.path().join("perf");
    let empty = d.path().join("no-lammps");
    let o = common::run_env(
        &[
            "study",
            "performance",
            "--lammps",
            "--quick",
            "--out",
            out.to_str().unwrap(),
        ],
        &[
            ("CAPFILM_LMP", ""),
            ("LAMMPS_HOME", empty.to_str().unwrap()),
            ("PATH", "/usr/bin:/bin"),
        ],
    );
    common::assert_success("study performance --lammps --quick without LAMMPS", &o);
    let report = std::fs::read_to_string(out.join("LAMMPS.md")).unwrap();
    let h: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("lammps.json")).unwrap()).unwrap();
    assert!(h["capfilm_vs_lammps_1_1"].is_null());
    assert!(h["lammps"].is_null() && h["lammps_missing"].is_string());
    // the report gives the reason and the install hint, and still the floor
    assert!(
        report.contains(h["lammps_missing"].as_str().unwrap()),
        "{report}"
    );
    assert!(report.contains(INSTALL_HINT));
    let ratio = h["floor"]["ratio"].as_f64().unwrap();
    assert!(report.contains(&format!("**{ratio:.2}×**")), "{report}");
}
