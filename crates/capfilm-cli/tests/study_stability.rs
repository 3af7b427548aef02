//! `capfilm study stability`: measured stability limits against the linear
//! prediction, the paper's Δt, DOPRI5 pinned at its limit, Rosenbrock's cost.

mod common;

use capfilm::scene::Method;
use capfilm_studies::stability::limits::{
    MAP_AGREEMENT, OVERDAMPED_END_QUICK, OVERDAMPED_REST_START, OVERDAMPED_STEP_GAIN, PINNED_BAND,
    QUICK_REL_WIDTH, QUICK_STEPS, ROSENBROCK_FEVAL_GAIN, ROSENBROCK_STEP_GAIN, TRACE_END_QUICK,
    TRACE_RTOL,
};
use capfilm_studies::stability::linear as lin;
use capfilm_studies::stability::measure::{median_in, resting_pair, resting_pair_with, step_trace};
use capfilm_studies::stability::{
    METHODS, OVERDAMPED_METHODS, PAPER_DMIN, PAPER_DT, PAPER_KP, REST,
};
use capfilm_studies::work_precision::problems::{case_e_overdamped_scene, case_e_scene};
use capfilm_studies::StudyOptions;

fn opts() -> StudyOptions {
    StudyOptions::default()
}

/// Measured limits (bisection without the prediction) within the study's
/// claim `MAP_AGREEMENT` (1 %) of the linear prediction at three map points: the paper's (real eigenvalues,
/// damping-dominated), a stiff spring with a wide gap floor (complex
/// eigenvalues) and a soft spring (capillary softening 12 % of k_p).
#[test]
fn measured_limits_match_the_linear_prediction() {
    for (k, d) in [(PAPER_KP, PAPER_DMIN), (100.0, 4e-9), (0.3, 1e-9)] {
        let rp = resting_pair(k, d, &opts()).unwrap();
        for m in METHODS {
            let pred = rp.predicted(m);
            let b = rp.measured(m, QUICK_STEPS, QUICK_REL_WIDTH).unwrap();
            let rel = b.mid() / pred - 1.0;
            assert!(
                rel.abs() < MAP_AGREEMENT,
                "{} at k_p = {k}, d_min = {d:e}: measured {:e} (bracket {:e}..{:e}), predicted {pred:e}",
                m.name(),
                b.mid(),
                b.stable,
                b.unstable
            );
            assert!(
                b.contains(pred, MAP_AGREEMENT),
                "{}: {b:?} vs {pred:e}",
                m.name()
            );
        }
    }
}

/// The linearisation itself: ∂s/∂L = k_p − 2πγQ²/L² in overlap (vdW and
/// lubrication are floored there), ∂s/∂v_n = dashpot + 6πμR_ij²/d_min, and
/// the closed-form limits of Euler (2/|λ_fast| for real eigenvalues) and the
/// split Verlet (2/ω).
#[test]
fn linearisation_in_closed_form() {
    let k = 0.3;
    let rp = resting_pair(k, 1e-9, &opts()).unwrap();
    let q = 100e-9 * 30f64.to_radians().sin();
    let cap = 2.0 * std::f64::consts::PI * 0.072 * q * q / (rp.l_eq * rp.l_eq);
    assert!(
        (rp.stiffness - (k - cap)).abs() < 1e-9 * k,
        "{}",
        rp.stiffness
    );
    assert!(
        cap / k > 0.1,
        "the capillary softening is large at k_p = 0.3: {cap}"
    );
    let beta = capfilm::forces::contact::beta_from_restitution(0.5);
    let dashpot = 2.0 * beta * (rp.m_red * k).sqrt();
    let r_red = 50e-9;
    let lub = 6.0 * std::f64::consts::PI * 1e-3 * r_red * r_red / 1e-9;
    assert!((rp.damping / (dashpot + lub) - 1.0).abs() < 1e-12);
    let e = rp.eigenvalues();
    assert!(e[0].im == 0.0, "overdamped pair mode");
    let fast = e[0].re.abs().max(e[1].re.abs());
    assert!((rp.predicted(Method::Euler) * fast / 2.0 - 1.0).abs() < 1e-8);
    assert!((rp.predicted(Method::Verlet) * rp.a.sqrt() / 2.0 - 1.0).abs() < 1e-8);
    // RK4's real stability interval
    let x = lin::real_limit(lin::tableau_of(Method::Rk4).unwrap());
    assert!((rp.predicted(Method::Rk4) * fast / x - 1.0).abs() < 1e-8);
}

/// Below k_p = 2πγ sin²φ ≈ 0.113 N/m no resting contact exists: the 1/L
/// capillary attraction beats the linear spring at every overlap.
#[test]
fn soft_springs_have_no_resting_contact() {
    let e = resting_pair(0.1, 1e-9, &opts()).unwrap_err().to_string();
    assert!(
        e.contains("no static balance") && e.contains("0.1131"),
        "{e}"
    );
    assert!(resting_pair(0.3, 1e-9, &opts()).is_ok());
}

/// The paper's Δt = 1e-10 s at k_p = 1 N/m, d_min = 0.4 nm, lubrication
/// through contact: only the split Verlet is stable (limit 3.3e-9 s); the
/// explicit schemes are limited to ≈ 2/b = 4.4e-11 s (RK4 6.1e-11 s).
#[test]
fn paper_time_step_is_stable_only_for_the_split_verlet() {
    let rp = resting_pair(PAPER_KP, PAPER_DMIN, &opts()).unwrap();
    assert!((4.4e10..4.7e10).contains(&rp.b), "b = {:e}", rp.b);
    for m in METHODS {
        let stable = rp.is_stable(m, PAPER_DT, QUICK_STEPS).unwrap();
        let pred = rp.predicted(m) >= PAPER_DT;
        assert_eq!(stable, pred, "{}: measured vs predicted verdict", m.name());
        assert_eq!(stable, m == Method::Verlet, "{}", m.name());
    }
    assert!((rp.predicted(Method::Euler) / 4.38e-11 - 1.0).abs() < 0.01);
    assert!((rp.predicted(Method::Rk4) / 6.11e-11 - 1.0).abs() < 0.01);
    assert!((rp.predicted(Method::Verlet) / 3.29e-9 - 1.0).abs() < 0.01);
    // the scene default (lubrication off in overlap): the dashpot and drag
    // alone (b ≈ 6.3e8 /s) leave every method stable at 1e-10 s at rest
    let soft = resting_pair_with(PAPER_KP, PAPER_DMIN, false, &opts()).unwrap();
    assert!((6.0e8..6.6e8).contains(&soft.b), "b = {:e}", soft.b);
    for m in METHODS {
        assert!(soft.predicted(m) > PAPER_DT, "{}", m.name());
        assert!(
            soft.is_stable(m, PAPER_DT, QUICK_STEPS).unwrap(),
            "{}",
            m.name()
        );
    }
}

/// On the stiffer case E variant DOPRI5's accepted steps at rest sit within
/// `PINNED_BAND` (a factor 2) of its linear-stability limit x_R/|λ_max|
/// (≈ 7.3e-11 s), while the Rosenbrock W-method takes steps
/// ≥ `ROSENBROCK_STEP_GAIN` (100×) larger and ≥ `ROSENBROCK_FEVAL_GAIN` (10×)
/// fewer f-evaluations at the same rtol (`TRACE_RTOL`).
#[test]
fn dopri5_is_pinned_at_its_limit_and_rosenbrock_is_not() {
    let r = case_e_scene(true, &opts()).unwrap();
    let t_end = TRACE_END_QUICK;
    let dop = step_trace(&r, Method::Dopri5, TRACE_RTOL, t_end).unwrap();
    let (h, limit) = median_in(&dop, REST.0, t_end).unwrap();
    assert!((6.5e-11..8e-11).contains(&limit), "limit {limit:e}");
    assert!(
        (PINNED_BAND.0..PINNED_BAND.1).contains(&(h / limit)),
        "dopri5 median h {h:e} vs limit {limit:e}"
    );
    let ros = step_trace(&r, Method::Rosenbrock, TRACE_RTOL, t_end).unwrap();
    let (hr, _) = median_in(&ros, REST.0, t_end).unwrap();
    assert!(
        hr > ROSENBROCK_STEP_GAIN * limit,
        "rosenbrock median h {hr:e}"
    );
    assert!(
        ROSENBROCK_FEVAL_GAIN * ros.f_evals as f64 <= dop.f_evals as f64,
        "f-evals: rosenbrock {} vs dopri5 {}",
        ros.f_evals,
        dop.f_evals
    );
}

/// The quick study through the CLI: its `--json` figures, the typed result
/// it writes (`stability.json`, the same figures and every map cell) and the
/// numbers its REPORT.md renders from that result.
/// The overdamped model: DOPRI5 is held at x_R/|λ| of the overdamped pair
/// mode, λ = −(∂s/∂L)(1/ζ_0 + 1/ζ_1) ≈ −(1 N/m)(2/(6πμR)) ≈ −1.06e9 /s, i.e.
/// 3.31/1.06e9 ≈ 3.1 ns; ROS34PW2 and the multirate method (L-stable macro
/// step) take median steps at rest at least `OVERDAMPED_STEP_GAIN` (10×)
/// that limit, with fewer f-evaluations.
#[test]
fn overdamped_dopri5_is_pinned_and_the_l_stable_methods_are_not() {
    let r = case_e_overdamped_scene(&opts()).unwrap();
    let t_end = OVERDAMPED_END_QUICK;
    let mu = 1e-3;
    let zeta = 6.0 * std::f64::consts::PI * mu * 100e-9;
    let x_r = lin::real_limit(lin::tableau_of(Method::Dopri5).unwrap());
    // the spring alone; vdW (floored in overlap) and the capillary softening
    // change ∂s/∂L by a few per cent
    let expect = x_r / (1.0 * 2.0 / zeta);
    let traces: Vec<_> = OVERDAMPED_METHODS
        .iter()
        .map(|&m| step_trace(&r, m, TRACE_RTOL, t_end).unwrap())
        .collect();
    let (h, limit) = median_in(&traces[0], OVERDAMPED_REST_START, t_end).unwrap();
    assert!(
        (limit / expect - 1.0).abs() < 0.1,
        "limit {limit:e} against {expect:e}"
    );
    assert!(
        (PINNED_BAND.0..PINNED_BAND.1).contains(&(h / limit)),
        "dopri5 median h {h:e} vs limit {limit:e}"
    );
    for tr in &traces[1..] {
        let (hl, _) = median_in(tr, OVERDAMPED_REST_START, t_end).unwrap();
        assert!(
            hl > OVERDAMPED_STEP_GAIN * limit,
            "{}: median h at rest {hl:e} against the limit {limit:e}",
            tr.method
        );
        assert!(tr.f_evals < traces[0].f_evals, "{}", tr.method);
    }
}

#[test]
fn quick_study_writes_its_result_and_report() {
    let dir = common::tmp();
    let out = dir.path().join("stab");
    let o = common::run(&[
        "--json",
        "study",
        "stability",
        "--quick",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let worst = v["worst_rel_diff"].as_f64().unwrap();
    assert!(worst < MAP_AGREEMENT, "{v}");
    assert_eq!(v["paper_dt_stable"], serde_json::json!(["verlet"]));
    assert!(
        v["fevals_ratio"].as_f64().unwrap() >= ROSENBROCK_FEVAL_GAIN,
        "{v}"
    );
    for f in [
        "REPORT.md",
        "stability.json",
        "stability_map.csv",
        "stability_map.svg",
        "dopri5_steps.csv",
        "dopri5_steps.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // the result file holds the --json figures unchanged, and more
    let text = std::fs::read_to_string(out.join("stability.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    for (k, x) in v.as_object().unwrap() {
        assert_eq!(&r[k], x, "{k}");
    }
    // 2 × 2 map points × 5 methods; every cell within the worst deviation
    let pairs = r["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 4);
    assert_eq!(r["cells"].as_u64(), Some(4 * METHODS.len() as u64));
    let inside = r["inside"].as_u64().unwrap();
    assert!(inside <= 4 * METHODS.len() as u64);
    for p in pairs {
        let cells = p["cells"].as_array().unwrap();
        assert_eq!(cells.len(), METHODS.len());
        for (c, m) in cells.iter().zip(METHODS) {
            assert_eq!(c["method"], m.name());
            let rel = c["rel_diff"].as_f64().unwrap();
            assert!(rel.abs() <= worst, "{c}");
            let mid = (c["largest_stable_s"].as_f64().unwrap()
                * c["smallest_unstable_s"].as_f64().unwrap())
            .sqrt();
            assert_eq!(c["measured_s"].as_f64(), Some(mid));
        }
    }
    assert_eq!(r["limits"]["map_agreement"].as_f64(), Some(MAP_AGREEMENT));
    assert_eq!(r["limits"]["paper_dt"].as_f64(), Some(PAPER_DT));
    assert_eq!(r["steps"].as_u64(), Some(QUICK_STEPS as u64));
    let pinned = r["adaptive"]["dopri5"]["h_over_limit"].as_f64().unwrap();
    assert!((PINNED_BAND.0..PINNED_BAND.1).contains(&pinned), "{pinned}");
    // the paper's point: only the split Verlet stable, as predicted
    for verdict in r["paper"]["verdicts"].as_array().unwrap() {
        assert_eq!(verdict["measured_stable"], verdict["predicted_stable"]);
        let verlet = verdict["method"] == Method::Verlet.name();
        assert_eq!(verdict["measured_stable"].as_bool(), Some(verlet));
    }
    // REPORT.md shows the result's numbers as the template formats them
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    for number in [
        format!("{:.2} %", 100.0 * worst),
        format!("{:.2} ×", pinned),
        format!("{inside} of {}", 4 * METHODS.len()),
    ] {
        assert!(report.contains(&number), "{number} not in REPORT.md");
    }
}
