//! The two-particle study's numbers against the reference data in
//! `data/reference/two_particle` (embedded in the library; mpmath, 30–40
//! digits). Every run here takes milliseconds (two particles).

mod common;

use capfilm::scene::Method;
use capfilm::verify::cases::{case_scene, reference_case, trajectory, EventFn};
use capfilm_studies::two_particle::limits::{
    CASE_D_RADIUS, K1_L0, K1_LEVEL, RTOL, VERIFY_CRITERION,
};
use capfilm_studies::two_particle::measure::{
    inertial_gap, k1_gap, k1_sweep, k1_threshold, run_case, static_overlap,
};
use capfilm_studies::two_particle::overrides::run_override;

/// Case A and C (overdamped) contact times with the stiff solver, the
/// default method (multirate) and dopri5 at rtol 1e-10 to ≤ 10·rtol relative (a tolerance-proportional method over a
/// few hundred steps keeps its global error within a small multiple of
/// rtol; measured: ≤ 4.1e-10).
#[test]
fn case_a_and_c_contact_times_within_ten_rtol() {
    for case in ['A', 'C'] {
        for m in [Method::Rosenbrock, Method::Multirate, Method::Dopri5] {
            let run = run_case(case, m, &[]).expect("case runs");
            assert!(
                run.rel_error <= 10.0 * RTOL,
                "case {case} {}: t = {:e} vs {:e}, rel {:e}",
                m.name(),
                run.t_contact,
                run.t_contact_ref,
                run.rel_error
            );
            // the trajectory at the reference rows too (relative to L0)
            assert!(
                run.traj_max_abs / run.l0 <= 10.0 * RTOL,
                "case {case}: {:e}",
                run.traj_max_abs
            );
        }
    }
}

/// Case E (contact, vdW, lubrication; jump at d = 0): contact time, the
/// gap = d_min time, the settled overlap at 2 µs and the trajectory (an
/// inertial case: the multirate method, first order only, does not apply).
#[test]
fn case_e_events_and_settled_overlap() {
    for m in [Method::Rosenbrock, Method::Dopri5] {
        let run = run_case('E', m, &[]).expect("case E runs");
        assert!(
            run.rel_error <= 10.0 * RTOL,
            "{}: contact rel {:e}",
            m.name(),
            run.rel_error
        );
        let e_dmin = (run.t_dmin - run.t_dmin_ref).abs() / run.t_dmin_ref;
        assert!(
            e_dmin <= 10.0 * RTOL,
            "{}: t(d_min) rel {e_dmin:e}",
            m.name()
        );
        let e_ov = (run.overlap - run.overlap_ref).abs() / run.overlap_ref;
        // the overlap is 3% of R: its absolute error (≈ rtol·R per step
        // tolerance) is ~30 rtol relative to it
        assert!(e_ov <= 100.0 * RTOL, "{}: overlap rel {e_ov:e}", m.name());
        assert!(
            run.traj_max_abs <= 1e-14,
            "{}: max |ΔL| {:e} m",
            m.name(),
            run.traj_max_abs
        );
    }
    // our static balance against the reference's equilibrium overlap
    let r = case_scene('E', &[]).expect("scene");
    let d = static_overlap(&r);
    let d_ref = reference_case('E')
        .unwrap()
        .number("equilibrium_overlap")
        .unwrap();
    assert!((d - d_ref).abs() <= 1e-12 * d_ref, "{d:e} vs {d_ref:e}");
}

/// The K1 gap at water's q against caseA_params.json to 1e-3 relative, and
/// the K1 contact time to 1e-12 (GK15 at 1e-13 against mpmath).
#[test]
fn k1_gap_at_water_q_matches_case_a() {
    let (q, ta, tk) = k1_gap(None, 1e-6, &[]).unwrap();
    let a = reference_case('A').unwrap();
    let gap_ref = a.number("K1_vs_1overL_contact_rel_gap").unwrap();
    let tk_ref = a.number("t_contact_K1_water").unwrap();
    assert!((q - a.number("q_water_per_m").unwrap()).abs() < 1e-9 * q);
    let gap = tk / ta - 1.0;
    assert!(
        (gap - gap_ref).abs() <= 1e-3 * gap_ref,
        "{gap:e} vs {gap_ref:e}"
    );
    assert!(
        (tk - tk_ref).abs() <= 1e-12 * tk_ref,
        "{tk:e} vs {tk_ref:e}"
    );
}

/// The 1% threshold of the asymptote: the small-x series
/// x K1(x) − 1 ≈ (x²/2) ln(x/2) makes the gap ≈ 1% near qL0 ≈ 0.11; the
/// bisection must land between the sweep points that bracket it, and the
/// sweep's gap must grow monotonically with qL0.
#[test]
fn k1_sweep_is_monotone_and_one_percent_threshold_bracketed() {
    let xs = [1e-3, 1e-2, 5e-2, 0.1, 0.2, 1.0];
    let sweep = k1_sweep(&xs, 1e-6, false, &[]).unwrap();
    for w in sweep.windows(2) {
        assert!(
            w[1].gap > w[0].gap,
            "gap not increasing at qL0 = {}",
            w[1].q_l0
        );
    }
    let th = k1_threshold(&sweep, K1_LEVEL, K1_L0, &[]).unwrap();
    assert!(th > 0.1 && th < 0.2, "threshold {th}");
    let (_, ta, tk) = k1_gap(Some(th / K1_L0), K1_L0, &[]).unwrap();
    assert!(((tk / ta - 1.0) - K1_LEVEL).abs() < 1e-8);
    // case C: the reference's ratio 4.2327 of K1 against 1/L
    let c = reference_case('C').unwrap();
    let (_, ta, tk) = k1_gap(Some(1.5e6), 2e-6, &[]).unwrap();
    let ratio = c.number("contact_ratio_K1_over_1overL").unwrap();
    assert!(
        (tk / ta - ratio).abs() < 1e-10 * ratio,
        "{} vs {ratio}",
        tk / ta
    );
}

/// Inertial lag at 100 nm against case D (2.5082 m/ζ) and the asymptotic
/// series: its 2nd- and 3rd-order partial sums bracket the measured lag at
/// every radius.
#[test]
fn inertial_lag_matches_case_d_and_is_bracketed_by_the_series() {
    let d = reference_case('D').unwrap();
    let lag_ref = d
        .number("inertial_minus_overdamped_in_units_of_m_over_zeta")
        .unwrap();
    for r in [80e-9, CASE_D_RADIUS, 120e-9] {
        let g = inertial_gap(r, &[]).unwrap();
        assert!(
            g.series[1] < g.gap_over_tau && g.gap_over_tau < g.series[2],
            "{r:e}: {g:?}"
        );
        assert!(
            g.cross_check.abs() < 1e-12,
            "ode_solvers cross-check {:e}",
            g.cross_check
        );
        if (r - CASE_D_RADIUS).abs() < 1e-15 {
            // the lag is a difference of two times 60× larger than itself:
            // 1e-13 relative in t gives ~1e-11 in the lag
            assert!(
                (g.gap_over_tau - lag_ref).abs() < 1e-9 * lag_ref,
                "{} vs {lag_ref}",
                g.gap_over_tau
            );
        }
    }
}

/// `verify` at rtol 1e-10 across overrides stays within `VERIFY_CRITERION`
/// (1e-8; both solvers where built).
#[test]
fn verify_across_overrides_within_1e_8() {
    let v = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let cases: Vec<(&str, Vec<String>, Option<f64>)> = vec![
        (
            "radii 80 + 120",
            v(&["particles.radii_m=[8e-8, 1.2e-7]"]),
            None,
        ),
        ("filling 60°", v(&["capillary.filling_angle_deg=60"]), None),
        ("L0 0.4 µm", vec![], Some(4e-7)),
        (
            "bessel q = 1e6",
            v(&[
                "capillary.model=\"bessel\"",
                "capillary.inverse_capillary_length_per_m=1e6",
                "output.t_end_s=1e-5",
            ]),
            None,
        ),
        ("inertial", v(&["dynamics.model=\"inertial\""]), None),
    ];
    let mut checked = 0;
    for (label, sets, l0) in cases {
        let row = run_override(label, &sets, l0, &[]).unwrap();
        for (name, (e, _)) in [("stiff", row.stiff), ("dopri5", row.dopri5)] {
            if e.is_nan() {
                continue;
            }
            checked += 1;
            assert!(e <= VERIFY_CRITERION, "{label} {name}: {e:e}");
        }
    }
    assert!(
        checked >= 4,
        "too few verify runs were available ({checked})"
    );
}

/// Reference data: long decimal strings parse to the float values, tables
/// have the documented shapes.
#[test]
fn reference_data_loads() {
    for (case, rows) in [('A', 500), ('B', 500), ('C', 500), ('D', 500), ('E', 2978)] {
        let r = reference_case(case).unwrap();
        assert_eq!(r.rows.len(), rows, "case {case}");
        let t = r.number("t_contact").unwrap();
        let f = r.params["t_contact"].as_f64().unwrap();
        assert!(
            (t - f).abs() <= 2.0 * f64::EPSILON * f,
            "case {case}: {t:e} vs {f:e}"
        );
    }
    assert!(reference_case('F').is_err());
}

/// Event location on a trajectory run: the first crossing of a distance
/// stays put when the output rows change the step sequence (within rtol).
#[test]
fn trajectory_events_do_not_depend_on_output_rows() {
    let mut r = case_scene('A', &[]).unwrap();
    r.scene.solver.method = Method::Dopri5;
    let g = |y: &[f64]| capfilm::verify::two_particle::pair_distance(y) - 5e-7;
    let ev: Vec<EventFn> = vec![&g];
    let free = trajectory(&r, &[], &ev, Some(0), 1e-6).unwrap();
    let rows: Vec<f64> = (1..40).map(|k| k as f64 * 1e-8).collect();
    let clipped = trajectory(&r, &rows, &ev, Some(0), 1e-6).unwrap();
    let (a, b) = (free.events[0].unwrap(), clipped.events[0].unwrap());
    // closed form: t = (L0² − L²)/(2C), C = 1.2e-6 m²/s
    let exact = (1e-12 - 25e-14) / 2.4e-6;
    assert!(
        (a - exact).abs() < 1e-9 * exact && (b - exact).abs() < 1e-9 * exact,
        "{a:e} {b:e} {exact:e}"
    );
    assert!(clipped.l[0].is_finite() && (clipped.l[0] - (1e-12f64 - 2.4e-14).sqrt()).abs() < 1e-16);
    // the same event with the stiff solver (dense output + polishing)
    let mut s = r.clone();
    s.scene.solver.method = Method::Rodas4;
    let st = trajectory(&s, &[], &ev, Some(0), 1e-6).unwrap();
    let c = st.events[0].unwrap();
    assert!((c - exact).abs() < 1e-9 * exact, "{c:e} {exact:e}");
}

/// The quick study through the CLI: its `--json` figures, the typed result
/// it writes (`two-particle.json`: the same figures and every table row)
/// against the named limits, and the numbers its REPORT.md renders.
#[test]
fn quick_study_writes_its_result_and_report() {
    let dir = common::tmp();
    let out = dir.path().join("tp");
    let o = common::run(&[
        "--json",
        "study",
        "two-particle",
        "--quick",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for f in [
        "REPORT.md",
        "two-particle.json",
        "cases.csv",
        "k1_gap.csv",
        "inertial_gap.csv",
        "verify_overrides.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let text = std::fs::read_to_string(out.join("two-particle.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    for (k, x) in v.as_object().unwrap() {
        assert_eq!(&r[k], x, "{k}");
    }
    assert_eq!(r["limits"]["rtol"].as_f64(), Some(RTOL));
    assert_eq!(
        r["limits"]["verify_criterion"].as_f64(),
        Some(VERIFY_CRITERION)
    );
    // (a) quick: cases A, C, D with both solvers, each within 10 rtol
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 6);
    let mut worst: f64 = 0.0;
    for c in cases {
        let e = c["rel_error"].as_f64().unwrap();
        assert!(e <= 10.0 * RTOL, "{c}");
        worst = worst.max(e);
    }
    assert_eq!(r["worst_case_rel_error"].as_f64(), Some(worst));
    // (b) the threshold between the quick sweep's points 0.1 and 1
    let th = v["k1_one_percent_q_l0"].as_f64().unwrap();
    assert!(th > 0.1 && th < 0.2, "{th}");
    let sweep = r["k1"]["sweep"].as_array().unwrap();
    for p in sweep {
        let gap = p["gap"].as_f64().unwrap();
        let q_l0 = p["q_l0"].as_f64().unwrap();
        assert_eq!(gap.abs() >= K1_LEVEL, q_l0 > th, "{p}");
    }
    let (gap, gap_ref) = (
        v["k1_water_gap"].as_f64().unwrap(),
        v["k1_water_gap_reference"].as_f64().unwrap(),
    );
    assert!(
        (gap - gap_ref).abs() <= 1e-3 * gap_ref,
        "{gap} vs {gap_ref}"
    );
    // (c) the lag at 100 nm against case D
    let lag = r["inertial_100nm"]["gap_over_tau"].as_f64().unwrap();
    let lag_ref = v["inertial_gap_reference_100nm"].as_f64().unwrap();
    assert!((lag - lag_ref).abs() < 1e-9 * lag_ref, "{lag} vs {lag_ref}");
    // (d) every override within the criterion, none listed as failing
    let worst_override = v["worst_override_rel_error"].as_f64().unwrap();
    assert!(worst_override <= VERIFY_CRITERION, "{worst_override}");
    assert_eq!(r["verify_failures"].as_array().map(|a| a.len()), Some(0));
    for o in r["verify"].as_array().unwrap() {
        assert_eq!(o["stiff_pass"].as_bool(), Some(true), "{o}");
        assert_eq!(o["dopri5_pass"].as_bool(), Some(true), "{o}");
    }
    // REPORT.md shows the result's numbers as the template formats them
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    for number in [
        format!("{th:.4}"),
        format!("{lag:.6}"),
        format!("{worst:.1e}"),
        format!("{VERIFY_CRITERION:e}"),
    ] {
        assert!(report.contains(&number), "{number} not in REPORT.md");
    }
}

/// `verify` with the default method (multirate on the overdamped model) at
/// rtol 1e-10 stays within `VERIFY_CRITERION` (1e-8) of the references on
/// the embedded two-particle scene and its overdamped overrides (issue 11:
/// the default method still meets the two-particle references).
#[test]
fn default_method_verifies_within_1e_8() {
    use capfilm::verify::two_particle::{load_scene, verify};
    let cases: [(&str, &[&str], Option<f64>); 5] = [
        ("embedded scene", &[], None),
        (
            "radii 80 + 120",
            &["particles.radii_m=[8e-8, 1.2e-7]"],
            None,
        ),
        ("filling 60°", &["capillary.filling_angle_deg=60"], None),
        ("L0 0.4 µm", &[], Some(4e-7)),
        (
            "bessel q = 1e6",
            &[
                "capillary.model=\"bessel\"",
                "capillary.inverse_capillary_length_per_m=1e6",
            ],
            None,
        ),
    ];
    for (label, sets, l0) in cases {
        let mut all = vec![
            "output.t_end_s=1e-4".to_string(),
            "solver.method=\"multirate\"".to_string(),
            format!("solver.rtol={RTOL:e}"),
        ];
        all.extend(sets.iter().map(|s| s.to_string()));
        let r = load_scene(None, &all, l0).unwrap();
        assert_eq!(r.scene.solver.method, Method::Multirate);
        let v = verify(&r).unwrap();
        assert!(
            v.rel_error <= VERIFY_CRITERION,
            "{label}: relative error {:e}",
            v.rel_error
        );
    }
}
