//! `capfilm study timestep --quick` (150 particles, 3 seeds, 1 µs): the
//! report and its tables are written, and the numbers say what the study
//! concludes at full size — halving the paper's Verlet step, or replacing
//! Verlet by the loose-tolerance Rosenbrock method of the reproduction
//! protocol, does not move IOF or NBL beyond the seed-to-seed spread.

mod common;

use common::{assert_success, path, run, tmp};

/// Two ensembles of K = 3 seeds agree when their means differ by less than
/// this many standard errors of the difference (Welch's z). For ensembles
/// of the same distribution |z| exceeds 3 with probability ≈ 0.3 % (normal
/// approximation); a bias of one seed s.d. would give z ≈ 1.2 at K = 3, so
/// this asserts agreement at the resolution three seeds allow, no more.
const Z_AGREE: f64 = 3.0;

#[test]
fn quick_timestep_study_agrees_within_the_seed_spread() {
    let d = tmp();
    let out = path(&d, "timestep");
    let o = run(&[
        "study",
        "timestep",
        "--quick",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_success("study timestep --quick", &o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    for f in [
        "REPORT.md",
        "runs.csv",
        "summary.csv",
        "curves.csv",
        "timestep_iof_nbl.svg",
        "timestep_rdf.svg",
        "timestep_cost.svg",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(report.contains("verlet Δt = 1e-10 s") && report.contains("rosenbrock rtol = 1e-2"));
    assert_eq!(v["seeds"], 3);
    for key in [
        "verlet_0.5_vs_1",
        "rosenbrock_1e-2_vs_verlet_1",
        "overdamped_1e-2_vs_verlet_1",
    ] {
        let p = &v[key];
        for z in ["z_iof_end", "z_nbl_end", "z_iof_mid", "z_nbl_mid"] {
            let zv = p[z].as_f64().unwrap_or(f64::NAN);
            assert!(zv.is_finite() && zv < Z_AGREE, "{key}: {z} = {zv} ({p})");
        }
        // the same statement in the units of the brief: |Δ mean| within
        // 3 × sqrt(s_a²/K + s_b²/K)
        let m: Vec<f64> = p["iof_end"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let s: Vec<f64> = p["iof_end_sd"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let se = ((s[0] * s[0] + s[1] * s[1]) / 3.0).sqrt();
        assert!(
            (m[0] - m[1]).abs() <= Z_AGREE * se,
            "{key}: IOF {m:?}, s.d. {s:?}"
        );
    }
    // every setting aggregates: IOF from 0 to ≥ 0.05, NBL from ~1 down by ≥ 0.15
    for s in v["settings"].as_array().unwrap() {
        let i0 = s["iof_start"]["mean"].as_f64().unwrap();
        let i1 = s["iof_end"]["mean"].as_f64().unwrap();
        let n0 = s["nbl_start"]["mean"].as_f64().unwrap();
        let n1 = s["nbl_end"]["mean"].as_f64().unwrap();
        assert!(i0 < 0.01 && i1 > 0.05, "{}: IOF {i0} → {i1}", s["name"]);
        assert!(
            n0 > 0.98 && n1 < n0 - 0.15,
            "{}: NBL {n0} → {n1}",
            s["name"]
        );
    }
}
