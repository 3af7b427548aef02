//! `capfilm study timestep --quick` (150 particles, 6 seeds, 1 µs): the
//! report and its tables are written, and the numbers say what the study
//! concludes at full size — halving the paper's Verlet step, or replacing
//! Verlet by the loose-tolerance Rosenbrock method, does not move IOF or NBL
//! beyond the seed-to-seed spread; the overdamped model of the reproduction
//! protocol agrees at t_end. (At t_end/10 it is measurably ahead — NBL lower
//! by ≈ 0.025, z ≈ 5 at 6 seeds — because it drops lubrication and the
//! contact dashpot, docs/DESIGN.md §2; the study reports that, and this test does not
//! assert agreement there.)

mod common;

use capfilm_studies::timestep::limits::{
    IOF_END_MIN, IOF_START_MAX, NBL_DROP_MIN, NBL_START_MIN, Z_AGREE, Z_RESOLVED,
};
use capfilm_studies::timestep::QUICK;
use common::{assert_success, path, run, tmp};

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
        "timestep.json",
        "runs.csv",
        "summary.csv",
        "curves.csv",
        "timestep_iof_nbl.svg",
        "timestep_rdf.svg",
        "timestep_cost.svg",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // seeds of the quick study
    let k = QUICK.seeds as f64;
    assert_eq!(v["seeds"], QUICK.seeds as u64);
    // timestep.json: the whole result, its headline figures equal to --json's
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timestep.json")).unwrap())
            .expect("timestep.json");
    for key in ["seeds", "particles", "comparisons", "flagged", "settings"] {
        assert_eq!(r[key], v[key], "{key}");
    }
    assert_eq!(r["limits"]["z_resolved"].as_f64(), Some(Z_RESOLVED));
    // the flags are exactly the settings and observables with z > Z_RESOLVED
    // against the global reference or the family's finest setting
    let table = r["table"].as_array().unwrap();
    let names: Vec<&str> = table.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert!(names.contains(&"verlet-dt1e-10") && names.contains(&"rosenbrock-rtol1e-2"));
    // the default method at its own tolerance
    let default_name = format!(
        "{}{:e}",
        capfilm_studies::timestep::settings::DEFAULT_PREFIX,
        capfilm::setup::DEFAULT_RTOL
    );
    assert!(names.contains(&default_name.as_str()), "{default_name}");
    let mut flags = 0;
    for s in &table[1..] {
        for o in s["obs"].as_array().unwrap() {
            let z = |c: &str| o[c]["z"].as_f64().unwrap_or(f64::INFINITY);
            flags += usize::from(z("global") > Z_RESOLVED || z("family") > Z_RESOLVED);
        }
    }
    assert_eq!(flags, v["flagged"].as_array().unwrap().len());
    assert_eq!(flags, r["flags"].as_array().unwrap().len());
    // the flags expected by chance: P(z > Z_RESOLVED) per comparison
    let expected = r["comparisons"].as_f64().unwrap() * r["p_chance"].as_f64().unwrap();
    assert!((v["expected_chance_flags"].as_f64().unwrap() - expected).abs() <= 1e-12 * expected);
    for (key, zs) in [
        (
            "verlet_0.5_vs_1",
            &["z_iof_end", "z_nbl_end", "z_iof_mid", "z_nbl_mid"][..],
        ),
        (
            "rosenbrock_1e-2_vs_verlet_1",
            &["z_iof_end", "z_nbl_end", "z_iof_mid", "z_nbl_mid"][..],
        ),
        (
            "overdamped_1e-2_vs_verlet_1",
            &["z_iof_end", "z_nbl_end"][..],
        ),
        // the default method at its own tolerance (overdamped too: t_end only)
        ("default_vs_verlet_1", &["z_iof_end", "z_nbl_end"][..]),
    ] {
        let p = &v[key];
        for z in zs {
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
        let se = ((s[0] * s[0] + s[1] * s[1]) / k).sqrt();
        assert!(
            (m[0] - m[1]).abs() <= Z_AGREE * se,
            "{key}: IOF {m:?}, s.d. {s:?}"
        );
    }
    // every setting aggregates: IOF from ≈ 0 up, NBL from ≈ 1 down
    for s in v["settings"].as_array().unwrap() {
        let i0 = s["iof_start"]["mean"].as_f64().unwrap();
        let i1 = s["iof_end"]["mean"].as_f64().unwrap();
        let n0 = s["nbl_start"]["mean"].as_f64().unwrap();
        let n1 = s["nbl_end"]["mean"].as_f64().unwrap();
        assert!(
            i0 < IOF_START_MAX && i1 > IOF_END_MIN,
            "{}: IOF {i0} → {i1}",
            s["name"]
        );
        assert!(
            n0 > NBL_START_MIN && n1 < n0 - NBL_DROP_MIN,
            "{}: NBL {n0} → {n1}",
            s["name"]
        );
    }
}
