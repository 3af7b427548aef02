//! `capfilm reproduce` end to end on a reduced ensemble (200 particles,
//! 2 seeds, 2 µs): every figure's CSV exists with the documented columns,
//! the ensemble-mean IOF increases and NBL decreases over the run, the
//! results do not depend on the number of threads, and bad options give
//! one clear sentence.

mod common;

use common::{assert_clean_failure, assert_success, path, run, run_env, tmp};
use std::path::Path;

const SYSTEMS_MONO: [&str; 3] = ["mono-80nm", "mono-100nm", "mono-120nm"];
const SYSTEMS_BINARY: [&str; 3] = ["binary-80-100nm", "binary-100-120nm", "binary-80-120nm"];

fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("read {}: {e}", p.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(
            r.len(),
            header.len(),
            "{}: row {} width",
            p.display(),
            k + 1
        );
    }
    (header, rows)
}

fn col(header: &[String], rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let k = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    rows.iter()
        .map(|r| r[k].parse::<f64>().expect("number"))
        .collect()
}

fn check_timeseries(p: &Path, systems: &[&str]) {
    let (h, rows) = read_csv(p);
    assert_eq!(h[0], "t_s");
    assert_eq!(h.len(), 1 + 8 * systems.len(), "{h:?}");
    let t = col(&h, &rows, "t_s");
    assert_eq!(t[0], 0.0);
    assert!(
        (t[t.len() - 1] - 2e-6).abs() < 1e-18,
        "last time {}",
        t[t.len() - 1]
    );
    assert!(t.windows(2).all(|w| w[1] > w[0]), "times increase");
    for s in systems {
        for c in [
            "iof_mean",
            "iof_sd",
            "nbl_mean",
            "nbl_sd",
            "psi6_mean",
            "psi6_sd",
            "clusters_mean",
            "clusters_sd",
        ] {
            col(&h, &rows, &format!("{s}_{c}"));
        }
        let iof = col(&h, &rows, &format!("{s}_iof_mean"));
        let nbl = col(&h, &rows, &format!("{s}_nbl_mean"));
        let (i0, i1) = (iof[0], iof[iof.len() - 1]);
        let (n0, n1) = (nbl[0], nbl[nbl.len() - 1]);
        // dispersed start: IOF 0, NBL within a few random contacts of 1
        assert!(i0 < 0.01 && n0 > 0.98, "{s}: start IOF {i0}, NBL {n0}");
        // 2 µs of capillary aggregation at 200 particles: IOF reaches ~0.1
        // and NBL drops by ~0.3 (seed s.d. ~0.02), so these margins are
        // many standard deviations wide
        assert!(i1 > i0 + 0.03, "{s}: IOF {i0} → {i1} must increase");
        assert!(n1 < n0 - 0.1, "{s}: NBL {n0} → {n1} must decrease");
        let sd = col(&h, &rows, &format!("{s}_iof_sd"));
        assert!(sd.iter().all(|v| *v >= 0.0 && v.is_finite()));
    }
}

/// reproduce.json: the limits are the named constants, each system's
/// plateau flag and the C4/C7.4 verdicts follow from its numbers and them.
fn check_claims_against_limits(p: &Path) {
    use capfilm_studies::reproduce::claim::{NOT, PARTLY, REPRODUCED};
    use capfilm_studies::reproduce::limits::{IOF_CLOSE_TO_ONE, NBL_LOW, PLATEAU_TOLERANCE};
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
    let lim = &v["limits"];
    assert_eq!(lim["plateau_tolerance"].as_f64(), Some(PLATEAU_TOLERANCE));
    assert_eq!(lim["iof_close_to_one"].as_f64(), Some(IOF_CLOSE_TO_ONE));
    assert_eq!(lim["nbl_low"].as_f64(), Some(NBL_LOW));
    let systems = v["systems"].as_array().unwrap();
    assert_eq!(systems.len(), 6);
    let f = |x: &serde_json::Value| x.as_f64().unwrap();
    for s in systems {
        let pl = &s["plateau"];
        let met = f(&pl["iof_rel_change_last_decade"]) < PLATEAU_TOLERANCE
            && f(&pl["nbl_rel_change_last_decade"]) < PLATEAU_TOLERANCE;
        assert_eq!(pl["met"].as_bool(), Some(met), "{}", s["name"]);
    }
    let claims = v["claims"].as_array().unwrap();
    for (id, binary) in [("C4", false), ("C7.4", true)] {
        let ok: Vec<bool> = systems
            .iter()
            .filter(|s| s["binary"].as_bool() == Some(binary))
            .map(|s| {
                f(&s["final"]["iof"]["mean"]) > IOF_CLOSE_TO_ONE
                    && f(&s["final"]["nbl"]["mean"]) < NBL_LOW
            })
            .collect();
        let want = if ok.iter().all(|&b| b) {
            REPRODUCED
        } else if ok.iter().any(|&b| b) {
            PARTLY
        } else {
            NOT
        };
        let c = claims.iter().find(|c| c["id"] == id).unwrap();
        assert_eq!(c["verdict"].as_str(), Some(want), "{id}");
    }
}

#[test]
fn reduced_reproduction_writes_every_figure() {
    let d = tmp();
    let out = path(&d, "paper");
    let o = run(&[
        "reproduce",
        "--particles",
        "200",
        "--seeds",
        "2",
        "--t-end",
        "2e-6",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_success("reproduce", &o);
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("--json prints one JSON object");
    assert_eq!(v["runs"], 12);
    check_timeseries(&out.join("fig1_iof_nbl_mono.csv"), &SYSTEMS_MONO);
    check_timeseries(&out.join("fig2_iof_nbl_binary.csv"), &SYSTEMS_BINARY);
    // Fig. 3: g(r) of mono 100 nm with the other sizes beside it
    let (h, rows) = read_csv(&out.join("fig3_rdf_mono-100nm.csv"));
    assert_eq!(
        h,
        [
            "r_over_d",
            "g_mean",
            "g_sd",
            "mono-80nm_g_mean",
            "mono-80nm_g_sd",
            "mono-120nm_g_mean",
            "mono-120nm_g_sd"
        ]
    );
    let r = col(&h, &rows, "r_over_d");
    let g = col(&h, &rows, "g_mean");
    assert_eq!(r.len(), 500);
    // the contact peak: every bond is near r = d (overlap of a few nm)
    let k = (0..g.len()).max_by(|&a, &b| g[a].total_cmp(&g[b])).unwrap();
    assert!((r[k] - 1.0).abs() < 0.05, "contact peak at r/d = {}", r[k]);
    // Fig. 4a–c: total and partial g of each binary system
    for (letter, s) in ["a", "b", "c"].iter().zip(SYSTEMS_BINARY) {
        let (h, _) = read_csv(&out.join(format!("fig4{letter}_rdf_{s}.csv")));
        assert_eq!(
            h,
            [
                "r_over_d",
                "g_mean",
                "g_sd",
                "g_AA_mean",
                "g_AA_sd",
                "g_AB_mean",
                "g_AB_sd",
                "g_BB_mean",
                "g_BB_sd"
            ]
        );
        assert!(out.join(format!("fig4{letter}_rdf_{s}.svg")).exists());
    }
    for f in [
        "fig1_iof_nbl_mono.svg",
        "fig2_iof_nbl_binary.svg",
        "fig3_rdf_mono-100nm.svg",
        "CLAIMS.md",
        "reproduce.json",
        "final_structure.csv",
        "plateau.csv",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    for s in SYSTEMS_MONO.iter().chain(&SYSTEMS_BINARY) {
        assert!(out.join(format!("snapshot_{s}.svg")).exists());
    }
    let (h, rows) = read_csv(&out.join("final_structure.csv"));
    assert_eq!(rows.len(), 12);
    assert!(h.contains(&"iof_eps0.02".to_string()) && h.contains(&"nbl_eps0.10".to_string()));
    // a larger bond tolerance can only add bonds: IOF up, NBL down
    let (i2, i10) = (col(&h, &rows, "iof_eps0.02"), col(&h, &rows, "iof_eps0.10"));
    let (n2, n10) = (col(&h, &rows, "nbl_eps0.02"), col(&h, &rows, "nbl_eps0.10"));
    for k in 0..rows.len() {
        assert!(i10[k] >= i2[k] && n10[k] <= n2[k]);
    }
    check_claims_against_limits(&out.join("reproduce.json"));
    // --reuse reads the finished runs back and regenerates the same figures
    let fig1 = std::fs::read(out.join("fig1_iof_nbl_mono.csv")).unwrap();
    let o = run(&[
        "reproduce",
        "--particles",
        "200",
        "--seeds",
        "2",
        "--t-end",
        "2e-6",
        "--out",
        out.to_str().unwrap(),
        "--reuse",
        "--json",
    ]);
    assert_success("reproduce --reuse", &o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["headline"].as_str().unwrap().contains("12 read back"),
        "{v}"
    );
    assert_eq!(
        fig1,
        std::fs::read(out.join("fig1_iof_nbl_mono.csv")).unwrap()
    );
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let d = tmp();
    let mut files = Vec::new();
    for threads in ["1", "2"] {
        let out = path(&d, &format!("t{threads}"));
        let o = run_env(
            &[
                "reproduce",
                "--figure",
                "3",
                "--particles",
                "120",
                "--seeds",
                "3",
                "--t-end",
                "5e-7",
                "--out",
                out.to_str().unwrap(),
            ],
            &[("RAYON_NUM_THREADS", threads)],
        );
        assert_success("reproduce --figure 3", &o);
        files.push((
            std::fs::read(out.join("fig3_rdf_mono-100nm.csv")).unwrap(),
            std::fs::read(out.join("final_structure.csv")).unwrap(),
        ));
        // only the system Fig. 3 needs was run
        assert!(!out.join("runs/mono-80nm").exists());
    }
    assert_eq!(
        files[0].0, files[1].0,
        "g(r) differs between 1 and 2 threads"
    );
    // final_structure.csv holds wall times in its last column: compare the rest
    let strip = |b: &[u8]| -> Vec<String> {
        String::from_utf8_lossy(b)
            .lines()
            .map(|l| l.rsplit_once(',').map_or(l, |x| x.0).to_string())
            .collect()
    };
    assert_eq!(strip(&files[0].1), strip(&files[1].1));
}

#[test]
fn bad_options_give_one_sentence() {
    let d = tmp();
    let out = path(&d, "x");
    let o = out.to_str().unwrap();
    for (args, needles) in [
        (
            vec!["reproduce", "--figure", "5", "--out", o],
            vec!["--figure 5", "1, 2, 3, 4"],
        ),
        (
            vec!["reproduce", "--seeds", "0", "--out", o],
            vec!["--seeds 0", "1 to"],
        ),
        (
            vec!["reproduce", "--system", "mono-90nm", "--out", o],
            vec!["mono-90nm", "mono-100nm"],
        ),
        (
            vec!["reproduce", "--t-end", "-1", "--out", o],
            vec!["--t-end", "positive"],
        ),
        (
            vec!["reproduce", "--particles", "3", "--out", o],
            vec!["--particles 3", "at least 10"],
        ),
        (
            vec!["reproduce", "--set", "solver.rtool=1", "--out", o],
            vec!["solver.rtool"],
        ),
        (
            vec!["reproduce", "--seeds", "many", "--out", o],
            vec!["many"],
        ),
    ] {
        let r = run(&args);
        assert_clean_failure(&args.join(" "), &r, &needles);
    }
}

/// The checks `paper/ERRATA.md` cites, through the command line.
#[test]
fn errata_checks() {
    // Erratum 3 (Eq. 2): F_z = −2πγ R sin φ sin(θ + φ), not sin θ sin(θ + φ).
    // At θ = φ the two agree, so take θ = 60°, φ = 30°: sin φ sin(θ+φ) = 0.5
    // against the printed 0.866.
    let o = run(&[
        "scene",
        "show",
        "--json",
        "--set",
        "capillary.contact_angle_deg=60",
    ]);
    assert_success("scene show", &o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let fz = v["model"]["vertical_force_n"][0][1].as_f64().unwrap();
    let two_pi_gamma_r = 2.0 * std::f64::consts::PI * 0.072 * 1e-7;
    let corrected = -two_pi_gamma_r * 0.5 * 1.0;
    let printed = -two_pi_gamma_r * 0.75f64.sqrt() * 1.0;
    assert!(
        (fz - corrected).abs() < 1e-12 * corrected.abs(),
        "{fz} vs {corrected}"
    );
    assert!((fz - printed).abs() > 0.5 * corrected.abs());
    // Erratum 2 (Eq. 4 holds for qL ≪ 1): the paper scene's largest qL and
    // the error of 1/L against K1 there, qL K1(qL) − 1
    let o = run(&["scene", "show", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ql = v["model"]["max_ql"].as_f64().unwrap();
    let err = v["model"]["asymptote_worst_rel_error"].as_f64().unwrap();
    assert!(ql < 1e-2 && err < 3e-4, "qL = {ql}, error {err}");
    assert_eq!(v["model"]["capillary"], "asymptotic");
    // Erratum 1 (stray q in Eq. 4): with F = 2πγQ²/L two 100 nm particles
    // 1 µm apart touch after (L0² − (2R)²)ζ / (4·2πγQ²) = 0.4 µs (closed
    // form); the printed 2πγQ²q/L would make it 1/q = 2.7 mm times shorter
    let o = run(&["verify", "two-particle", "--json"]);
    assert_success("verify two-particle", &o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let t = v["contact_time_s"].as_f64().unwrap();
    // within 10·rtol of the closed form (the adaptive methods' bound, issue
    // 3), rtol read from the same output
    let tol = 10.0 * v["rtol"].as_f64().unwrap();
    assert!((t - 4e-7).abs() < tol * 4e-7, "contact time {t}");
    assert!(v["rel_error"].as_f64().unwrap() < tol);
}
