//! Observed orders of the integrators (cheap versions of `capfilm study
//! convergence`): fixed-step orders within ±0.15 of theory, adaptive work
//! exponents, strong order 1 of the Euler–Maruyama splitting (additive
//! noise), free-diffusion MSD and the equipartition bias within statistical
//! bounds derived below. Reference data: `data/reference/two_particle`
//! (embedded in the library).

mod common;

use capfilm::scene::Method;
use capfilm::solvers::tableau::{DOPRI5, EULER, RK4};
use capfilm_studies::convergence::deterministic::{
    adaptive_sweep, fit_asymptotic, fixed_levels, fixed_sweep, inertial_problem, k1_problem,
    overdamped_problem, rtol_grid,
};
use capfilm_studies::convergence::limits::{
    N_FIT_ADAPTIVE, N_FIT_FIXED, ORDER_BAND, STAT_SE_BOUND, STRONG_ORDER, WORK_MARGIN, Z95,
};
use capfilm_studies::convergence::sde::{
    equipartition, msd_free, predicted_ratio, stability_function, strong_sweep,
};

fn fixed_order(
    p: &capfilm_studies::convergence::deterministic::Problem,
    m: Method,
    inertial: bool,
    theory: f64,
) {
    let s = fixed_sweep(p, m, theory, &fixed_levels(m, inertial, true), N_FIT_FIXED).unwrap();
    assert!(
        (s.fit.slope - theory).abs() <= ORDER_BAND,
        "{} on {}: slope {:.3}, local {:?}",
        m.name(),
        p.name,
        s.fit.slope,
        s.fit.local
    );
}

#[test]
fn fixed_step_orders_overdamped() {
    let a = overdamped_problem(&[]).unwrap();
    let c = k1_problem(&[]).unwrap();
    fixed_order(&a, Method::Euler, false, 1.0);
    fixed_order(&a, Method::Rk4, false, 4.0);
    // Heun is superconvergent on 1/L (the h³ local term (f''f² − 2f'²f)/12
    // vanishes for f = −C/L) and second order on K1
    fixed_order(&a, Method::Heun, false, 3.0);
    fixed_order(&c, Method::Heun, false, 2.0);
    fixed_order(&c, Method::Euler, false, 1.0);
    fixed_order(&c, Method::Rk4, false, 4.0);
}

/// Rosenbrock schemes with constant steps: ROS34PW2 order 3 on all three
/// problems, ROS3P 3 on the overdamped one; Rodas4 approaches 4 from above
/// on the overdamped problem (local slopes 4.55 → 4.09 before round-off),
/// so its finest local slope is checked.
#[test]
fn fixed_step_orders_rosenbrock() {
    let a = overdamped_problem(&[]).unwrap();
    let c = k1_problem(&[]).unwrap();
    let d = inertial_problem(&[]).unwrap();
    fixed_order(&a, Method::Ros34pw2, false, 3.0);
    fixed_order(&c, Method::Ros34pw2, false, 3.0);
    fixed_order(&d, Method::Ros34pw2, true, 3.0);
    fixed_order(&a, Method::Ros3p, false, 3.0);
    let s = fixed_sweep(
        &a,
        Method::Rodas4,
        4.0,
        &fixed_levels(Method::Rodas4, false, false),
        N_FIT_FIXED,
    )
    .unwrap();
    let last = s.fit.local[s.fit.last - 1];
    assert!(
        (last - 4.0).abs() <= ORDER_BAND,
        "rodas4 finest local slope {last:.3}, {:?}",
        s.fit.local
    );
    assert!(
        s.fit
            .local
            .windows(2)
            .skip(2)
            .take(s.fit.last - 3)
            .all(|w| w[1] <= w[0] + 0.02),
        "not approaching from above: {:?}",
        s.fit.local
    );
}

#[test]
fn fixed_step_orders_inertial() {
    let d = inertial_problem(&[]).unwrap();
    fixed_order(&d, Method::Euler, true, 1.0);
    fixed_order(&d, Method::Heun, true, 2.0);
    fixed_order(&d, Method::Rk4, true, 4.0);
    fixed_order(&d, Method::Verlet, true, 2.0);
    // explicit Verlet's drag at the lagged half-step velocity: first order
    fixed_order(&d, Method::VerletExplicit, true, 1.0);
}

/// Error against rtol has slope ≈ 1 (tolerance proportionality; bound
/// [0.7, 1.3]) and error against f-evals falls at least as fast as
/// f-evals^(−(p − 0.5)) (p − 1 for dop853, whose 5–20 steps on these
/// problems at 13 f-evals each, 12 per rejection, leave the exponent
/// uncertain by about ±1; the exponent approaches p from above on these
/// short integrations; an upper bound p + 2.5 catches a broken error
/// estimate that would make the work explode or vanish). Left out, with
/// the reason measured in the study's report: dop853's rtol slope on the
/// inertial problem (stability-limited steps make its error at loose rtol
/// far smaller than the tolerance) and ROS3P on the inertial problem (its
/// embedded estimate is blind on linear dynamics such as the drag).
#[test]
fn adaptive_tolerance_proportionality_and_work_exponents() {
    let problems = [
        overdamped_problem(&[]).unwrap(),
        k1_problem(&[]).unwrap(),
        inertial_problem(&[]).unwrap(),
    ];
    let mut checked = 0;
    for (pi, p) in problems.iter().enumerate() {
        let inertial = pi == 2;
        for (m, order) in [
            (Method::Dopri5, 5.0),
            (Method::Dop853, 8.0),
            (Method::Ros34pw2, 3.0),
            (Method::Ros3p, 3.0),
            (Method::Rodas4, 4.0),
        ] {
            if inertial && m == Method::Ros3p {
                continue;
            }
            let s = adaptive_sweep(p, m, order, &rtol_grid(true), N_FIT_ADAPTIVE).unwrap();
            checked += 1;
            if !(inertial && m == Method::Dop853) {
                assert!(
                    s.fit.slope > 0.7 && s.fit.slope < 1.3,
                    "{} on {}: slope vs rtol {:.3}",
                    m.name(),
                    p.name,
                    s.fit.slope
                );
            }
            let w = -s.fit_work.slope;
            let lo = if m == Method::Dop853 {
                order - WORK_MARGIN
            } else {
                order - 0.5
            };
            assert!(
                w >= lo && w <= order + 2.5,
                "{} on {}: work exponent {w:.3}",
                m.name(),
                p.name
            );
        }
    }
    assert_eq!(checked, 14);
}

/// Strong order 1 (additive noise). Bound ±`ORDER_BAND` (0.15): the jackknife standard
/// error of the slope over 20 paths is ≈ 0.05 (measured), so ±0.15 is 3 SE,
/// and at these levels the pre-asymptotic O(h/τ) / O(h f') correction adds
/// ≤ 0.1 (measured local slopes 1.0–1.1). The noise-free error of the same
/// method must be well below the noisy one, so the test measures the
/// splitting and not the drift method.
#[test]
fn strong_order_one_overdamped_heun() {
    let s = strong_sweep(false, Method::Heun, &[5, 6, 7, 8], 12, 20, 4, &[]).unwrap();
    assert!(
        (s.slope - STRONG_ORDER).abs() <= ORDER_BAND,
        "slope {:.3} ± {:.3}, {:?}",
        s.slope,
        s.slope_se,
        s.mean
    );
    assert!(s.slope_se < 0.1, "jackknife SE {}", s.slope_se);
    for k in 0..s.h.len() {
        assert!(
            s.det[k] < 0.2 * s.mean[k],
            "level {k}: noise-free {:e} vs {:e}",
            s.det[k],
            s.mean[k]
        );
    }
}

#[test]
fn strong_order_one_inertial_verlet() {
    let s = strong_sweep(true, Method::Verlet, &[10, 11, 12], 16, 20, 3, &[]).unwrap();
    assert!(
        (s.slope - STRONG_ORDER).abs() <= ORDER_BAND,
        "slope {:.3} ± {:.3}, {:?}",
        s.slope,
        s.slope_se,
        s.mean
    );
    for k in 0..s.h.len() {
        assert!(
            s.det[k] < 0.2 * s.mean[k],
            "level {k}: noise-free {:e} vs {:e}",
            s.det[k],
            s.mean[k]
        );
    }
}

/// Free diffusion: |Δr|²/(4Dt_w) is χ²₂/2 (mean 1, variance 1), so the mean
/// of n independent samples has standard error 1/sqrt(n); assert within
/// `STAT_SE_BOUND` = 4 standard errors (false-alarm rate 6e-5 per case) at
/// D far from 1.
#[test]
fn free_diffusion_msd_is_4dt() {
    for (k, (t, mu, r)) in [
        (298.15, 1e-3, 100e-9),
        (2981.5, 1e-1, 80e-9),
        (29.815, 1e-5, 120e-9),
    ]
    .into_iter()
    .enumerate()
    {
        let m = msd_free(1000, t, mu, r, 1e-9, 10, 20, 11 + k as u64, &[]).unwrap();
        let se = 1.0 / (m.samples as f64).sqrt();
        assert!(
            (m.ratio - 1.0).abs() <= STAT_SE_BOUND * se,
            "D = {:e}: ratio {} (se {se})",
            m.d,
            m.ratio
        );
        assert!(
            (m.se - se).abs() < 0.2 * se,
            "sample SE {} vs theory {se}",
            m.se
        );
    }
}

/// Equipartition: measured ⟨v²⟩/(k_BT/m) against the scheme's stationary
/// variance 2x/(1 − R²) (or 1 + 3x/2 for verlet-explicit). v²/s is χ²₁
/// (relative sd sqrt 2), so the standard error of the mean of n samples is
/// s·sqrt(2/n); assert within `STAT_SE_BOUND` (4) of them, and that the
/// bias is resolved (the prediction is more than that away from 1).
#[test]
fn equipartition_matches_the_predicted_bias() {
    for (m, x) in [
        (Method::Verlet, 0.2),
        (Method::VerletExplicit, 0.4),
        (Method::Euler, 0.4),
        (Method::Dopri5, 0.3),
    ] {
        let e = equipartition(m, x, 1000, 20, 5, &[]).unwrap();
        let se = e.predicted * (2.0 / e.samples as f64).sqrt();
        assert!(
            (e.ratio - e.predicted).abs() <= STAT_SE_BOUND * se,
            "{} x = {x}: {} vs {} (se {se})",
            m.name(),
            e.ratio,
            e.predicted
        );
        assert!(
            (e.predicted - 1.0).abs() > STAT_SE_BOUND * se,
            "{}: bias not resolved",
            m.name()
        );
        assert!(
            (e.mean_h_over_tau - x).abs() < 1e-2 * x,
            "{}: mean step {}",
            m.name(),
            e.mean_h_over_tau
        );
    }
}

/// Stability functions from the tableaux against their closed forms.
#[test]
fn stability_functions_of_the_tableaux() {
    for z in [-0.3f64, -1.0, -2.5] {
        assert!((stability_function(&EULER, z) - (1.0 + z)).abs() < 1e-15);
        let rk4 = 1.0 + z + z * z / 2.0 + z.powi(3) / 6.0 + z.powi(4) / 24.0;
        assert!((stability_function(&RK4, z) - rk4).abs() < 1e-14);
        let dp5 = rk4 + z.powi(5) / 120.0 + z.powi(6) / 600.0;
        assert!((stability_function(&DOPRI5, z) - dp5).abs() < 1e-13, "{z}");
    }
    // Verlet: 2x/(1 − e^{−2x}) = 1 + x + x²/3 + O(x⁴)
    let x = 1e-3;
    let v = predicted_ratio(Method::Verlet, x).unwrap();
    assert!((v - (1.0 + x + x * x / 3.0)).abs() < 1e-11);
    // Euler: 1/(1 − x/2)
    assert!((predicted_ratio(Method::Euler, 0.4).unwrap() - 1.0 / 0.8).abs() < 1e-14);
}

/// The fit cuts the sweep at the round-off floor and uses the finest
/// points before it.
#[test]
fn fit_uses_finest_points_above_the_floor() {
    let pts: Vec<(f64, f64)> = (0..8)
        .map(|k| {
            let h = 0.5f64.powi(k);
            let e = (1e-3 * h * h).max(1e-5) * if k == 0 { 5.0 } else { 1.0 };
            // round-off noise that pops back above the floor is ignored
            (h, if k == 6 { 1e-3 } else { e })
        })
        .collect();
    let f = fit_asymptotic(&pts, 1.2e-5, 3);
    assert!((f.slope - 2.0).abs() < 1e-12, "{f:?}");
    assert_eq!((f.first, f.last), (1, 3));
}

/// The quick study through the CLI: its `--json` figures, the typed result
/// it writes (`convergence.json`: the same figures and every table row) and
/// its verdicts against the named limits, and the numbers REPORT.md renders.
#[test]
fn quick_study_writes_its_result_and_report() {
    let dir = common::tmp();
    let out = dir.path().join("conv");
    let o = common::run(&[
        "--json",
        "study",
        "convergence",
        "--quick",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for f in [
        "REPORT.md",
        "convergence.json",
        "fixed_step.csv",
        "adaptive.csv",
        "strong.csv",
        "msd.csv",
        "equipartition.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let text = std::fs::read_to_string(out.join("convergence.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    for (k, x) in v.as_object().unwrap() {
        assert_eq!(&r[k], x, "{k}");
    }
    assert_eq!(v["n_fit_fixed"].as_u64(), Some(N_FIT_FIXED as u64));
    assert_eq!(r["limits"]["order_band"].as_f64(), Some(ORDER_BAND));
    assert_eq!(r["limits"]["z95"].as_f64(), Some(Z95));
    // every fixed-step verdict is the band test on the fitted slope, and
    // every departure listed is a fit outside its band
    let num = |x: &serde_json::Value, k: &str| x[k].as_f64().unwrap_or(f64::NAN);
    let fixed = v["fixed"].as_array().unwrap();
    assert!(!fixed.is_empty());
    for s in fixed {
        let (obs, th) = (num(s, "observed"), num(s, "theory"));
        let want = if obs.is_nan() {
            "n/a"
        } else if (obs - th).abs() <= ORDER_BAND {
            "pass"
        } else if obs > th {
            "above"
        } else {
            "below"
        };
        assert_eq!(s["verdict"].as_str(), Some(want), "{s}");
    }
    for d in r["departures"].as_array().unwrap() {
        let (obs, th) = (num(d, "observed"), num(d, "theory"));
        if d["kind"] == "adaptive" {
            assert!(obs < th - WORK_MARGIN, "{d}");
        } else {
            assert!((obs - th).abs() > ORDER_BAND, "{d}");
        }
    }
    // strong order 1 and the free-diffusion MSD within the statistical bound
    for s in v["strong"].as_array().unwrap() {
        assert!(
            (num(s, "observed") - STRONG_ORDER).abs() <= ORDER_BAND,
            "{s}"
        );
    }
    for m in v["msd"].as_array().unwrap() {
        assert!(num(m, "deviation_over_se").abs() <= STAT_SE_BOUND, "{m}");
    }
    let eq = v["equipartition"].as_array().unwrap();
    let zmax = eq.iter().map(|e| num(e, "z").abs()).fold(0.0, f64::max);
    assert!(zmax <= STAT_SE_BOUND, "{zmax}");
    assert_eq!(r["equipartition_max_abs_z"].as_f64(), Some(zmax));
    let inside = eq.iter().filter(|e| num(e, "z").abs() <= Z95).count();
    assert_eq!(r["equipartition_inside"].as_u64(), Some(inside as u64));
    // REPORT.md shows the result's numbers as the template formats them
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    for number in [
        format!("{zmax:.2} standard errors, {inside} of {}", eq.len()),
        format!("{:.3}", num(&fixed[0], "observed")),
        format!("±{ORDER_BAND}"),
    ] {
        assert!(report.contains(&number), "{number} not in REPORT.md");
    }
}
