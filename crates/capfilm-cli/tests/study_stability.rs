//! `capfilm study stability`: measured stability limits against the linear
//! prediction, the paper's Δt, DOPRI5 pinned at its limit, Rosenbrock's cost.

mod common;

use capfilm::scene::Method;
use capfilm_studies::stability::linear as lin;
use capfilm_studies::stability::measure::{median_in, resting_pair, resting_pair_with, step_trace};
use capfilm_studies::stability::{METHODS, PAPER_DMIN, PAPER_DT, PAPER_KP};
use capfilm_studies::work_precision::problems::case_e_scene;
use capfilm_studies::StudyOptions;

fn opts() -> StudyOptions {
    StudyOptions::default()
}

/// Measured limits (bisection without the prediction) within 2 % of the
/// linear prediction at three map points: the paper's (real eigenvalues,
/// damping-dominated), a stiff spring with a wide gap floor (complex
/// eigenvalues) and a soft spring (capillary softening 12 % of k_p).
#[test]
fn measured_limits_match_the_linear_prediction() {
    for (k, d) in [(PAPER_KP, PAPER_DMIN), (100.0, 4e-9), (0.3, 1e-9)] {
        let rp = resting_pair(k, d, &opts()).unwrap();
        for m in METHODS {
            let pred = rp.predicted(m);
            let b = rp.measured(m, 4000, 2e-3).unwrap();
            let rel = b.mid() / pred - 1.0;
            assert!(
                rel.abs() < 0.02,
                "{} at k_p = {k}, d_min = {d:e}: measured {:e} (bracket {:e}..{:e}), predicted {pred:e}",
                m.name(),
                b.mid(),
                b.stable,
                b.unstable
            );
            assert!(b.contains(pred, 0.01), "{}: {b:?} vs {pred:e}", m.name());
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
        let stable = rp.is_stable(m, PAPER_DT, 4000).unwrap();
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
        assert!(soft.is_stable(m, PAPER_DT, 4000).unwrap(), "{}", m.name());
    }
}

/// On the stiffer case E variant DOPRI5's accepted steps at rest sit within
/// a factor 2 of its linear-stability limit x_R/|λ_max| (≈ 7.3e-11 s), while
/// the Rosenbrock W-method takes steps ≥ 100× larger and ≥ 10× fewer
/// f-evaluations at the same rtol = 1e-6.
#[test]
fn dopri5_is_pinned_at_its_limit_and_rosenbrock_is_not() {
    let r = case_e_scene(true, &opts()).unwrap();
    let t_end = 1.2e-6;
    let dop = step_trace(&r, Method::Dopri5, 1e-6, t_end).unwrap();
    let (h, limit) = median_in(&dop, 1e-6, t_end).unwrap();
    assert!((6.5e-11..8e-11).contains(&limit), "limit {limit:e}");
    assert!(
        (0.5..2.0).contains(&(h / limit)),
        "dopri5 median h {h:e} vs limit {limit:e}"
    );
    let ros = step_trace(&r, Method::Rosenbrock, 1e-6, t_end).unwrap();
    let (hr, _) = median_in(&ros, 1e-6, t_end).unwrap();
    assert!(hr > 100.0 * limit, "rosenbrock median h {hr:e}");
    assert!(
        10 * ros.f_evals <= dop.f_evals,
        "f-evals: rosenbrock {} vs dopri5 {}",
        ros.f_evals,
        dop.f_evals
    );
}

/// The quick study through the CLI: files written and its JSON figures.
#[test]
fn quick_study_writes_its_report() {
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
    assert!(v["worst_rel_diff"].as_f64().unwrap() < 0.01, "{v}");
    assert_eq!(v["paper_dt_stable"], serde_json::json!(["verlet"]));
    assert!(v["fevals_ratio"].as_f64().unwrap() >= 10.0, "{v}");
    for f in [
        "REPORT.md",
        "stability_map.csv",
        "stability_map.svg",
        "dopri5_steps.csv",
        "dopri5_steps.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(report.contains("cargo run --release -- study stability"));
}
