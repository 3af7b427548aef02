//! `capfilm study work-precision`: the problems reproduce their references,
//! the errors behave as the methods' orders and tolerances say, and the quick
//! study writes its report. No assertion on times.

mod common;

use capfilm::scene::Method;
use capfilm_studies::work_precision::limits::{ROUND_OFF, TARGETS, TIMING_NOISE};
use capfilm_studies::work_precision::problems;
use capfilm_studies::work_precision::runner::{measure, Algo, Point, Timing};
use capfilm_studies::work_precision::summary::local_slope;
use capfilm_studies::StudyOptions;

const T: Timing = Timing { max_reps: 1 };

fn opts() -> StudyOptions {
    StudyOptions {
        quick: true,
        sets: Vec::new(),
        reuse: false,
        variants: Vec::new(),
    }
}

fn sweep(p: &problems::Problem, a: Algo, params: &[f64]) -> Vec<Point> {
    params
        .iter()
        .map(|&x| {
            let pt = measure(p, a, x, T);
            assert_eq!(
                pt.status, "ok",
                "{} {} {x:e}: {}",
                p.key, pt.method, pt.status
            );
            pt
        })
        .collect()
}

/// Each adaptive method's error falls with rtol: no tightening by 100× raises
/// it by more than a factor 2 (near-monotone), and over 1e-3 → 1e-9 it falls
/// by at least 1e3 — 1e2 for ROS3P, whose embedded estimate is blind to
/// linear dynamics (R ≡ R̂) and so follows the tolerance poorly on the
/// resting contact (see the report).
fn assert_tolerance_convergence(p: &problems::Problem, algos: &[Algo]) {
    let rtols = [1e-3, 1e-5, 1e-7, 1e-9];
    for &a in algos {
        let pts = sweep(p, a, &rtols);
        let e: Vec<f64> = pts.iter().map(|q| q.error).collect();
        for k in 1..e.len() {
            assert!(
                e[k] <= 2.0 * e[k - 1],
                "{} on {}: error {:e} at rtol {:e} after {:e} at {:e}",
                a.name(),
                p.key,
                e[k],
                rtols[k],
                e[k - 1],
                rtols[k - 1]
            );
        }
        let gain = if a == Algo::Native(Method::Ros3p) {
            1e-2
        } else {
            1e-3
        };
        assert!(
            e[3] < gain * e[0] || e[3] < 1e-10,
            "{} on {}: errors {e:?}",
            a.name(),
            p.key
        );
    }
}

fn adaptive_algos(ode_solvers: bool) -> Vec<Algo> {
    let mut v: Vec<Algo> = [
        Method::Dopri5,
        Method::Dop853,
        Method::Rosenbrock,
        Method::Ros3p,
        Method::Rodas4,
    ]
    .into_iter()
    .map(Algo::Native)
    .collect();
    if ode_solvers {
        v.extend([Algo::OdeDopri5, Algo::OdeDop853]);
    }
    v
}

#[test]
fn closed_form_problem_errors_fall_with_rtol() {
    let p = problems::case_a(&opts()).unwrap();
    assert_tolerance_convergence(&p, &adaptive_algos(true));
}

#[test]
fn stiff_contact_errors_fall_with_rtol() {
    let p = problems::case_e_stiff(&opts()).unwrap();
    // the in-code reference agrees with its dop853 cross-check
    assert!(
        p.reference.contains("rodas4 at rtol 1e-12"),
        "{}",
        p.reference
    );
    assert_tolerance_convergence(&p, &adaptive_algos(true));
}

/// The problem set-ups reproduce the mpmath references: tight runs of two
/// independent codes land within 1e-8 L0 on the whole grid.
#[test]
fn problems_match_their_references() {
    for (p, tol) in [
        (problems::case_a(&opts()).unwrap(), 1e-10),
        (problems::case_c(&opts()).unwrap(), 1e-10),
        (problems::case_e(&opts()).unwrap(), 1e-10),
    ] {
        for a in [Algo::Native(Method::Rodas4), Algo::OdeDop853] {
            let pt = measure(&p, a, tol, T);
            assert!(
                pt.error < 1e-8,
                "{} on {}: error {:e} ({})",
                pt.method,
                p.key,
                pt.error,
                pt.status
            );
        }
    }
}

/// Fixed-step errors on the smooth K1 problem follow the orders 1, 2, 4
/// (median local slope over four halvings in the asymptotic range).
#[test]
fn fixed_step_orders_on_the_k1_problem() {
    let p = problems::case_c(&opts()).unwrap();
    let dts: Vec<f64> = (10..14).map(|k| p.t_end / 2f64.powi(k)).collect();
    for (m, order) in [
        (Method::Euler, 1.0),
        (Method::Heun, 2.0),
        (Method::Rk4, 4.0),
    ] {
        let pts = sweep(&p, Algo::Native(m), &dts);
        let slope = local_slope(&pts, p.key, m.name()).unwrap();
        assert!(
            (slope - order).abs() < 0.15,
            "{}: observed order {slope:.2}, expected {order}",
            m.name()
        );
    }
}

/// Heun is third-order on the 1/L problem: for L' = −C/L its leading error
/// term h³ (f'²f/6 − f''f²/12) vanishes identically (f' = C/L², f'' = −2C/L³).
#[test]
fn heun_superconverges_on_the_closed_form_problem() {
    let p = problems::case_a(&opts()).unwrap();
    let dts: Vec<f64> = (8..12).map(|k| p.t_end / 2f64.powi(k)).collect();
    let pts = sweep(&p, Algo::Native(Method::Heun), &dts);
    let slope = local_slope(&pts, p.key, "heun").unwrap();
    assert!((slope - 3.0).abs() < 0.15, "heun on 1/L: order {slope:.2}");
}

/// Stop-time errors against dense-output errors: DOPRI5 has a native 4th-order
/// continuous extension, DOP853 a cubic Hermite one, so at tight tolerance its
/// dense error is far above its error at the steps.
#[test]
fn dense_output_quality() {
    let p = problems::case_a(&opts()).unwrap();
    let d5 = measure(&p, Algo::Native(Method::Dopri5), 1e-9, T);
    assert!(d5.error_dense < 10.0 * d5.error.max(1e-12), "{d5:?}");
    let d8 = measure(&p, Algo::Native(Method::Dop853), 1e-9, T);
    assert!(d8.error < 1e-8, "{d8:?}");
    assert!(d8.error_dense > 10.0 * d8.error, "{d8:?}");
}

/// The quick study through the CLI: files, its `--json` figures, the typed
/// result it writes (`work-precision.json`: the same figures, every ranking
/// and method row) against the CSV and the named limits, and the numbers its
/// REPORT.md renders. Which method wins is timing: only its consistency is
/// checked.
#[test]
fn quick_study_writes_its_result_and_report() {
    let dir = common::tmp();
    let out = dir.path().join("wp");
    let o = common::run(&[
        "--json",
        "study",
        "work-precision",
        "--quick",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["points"].as_u64().unwrap() > 100, "{v}");
    for f in [
        "REPORT.md",
        "work-precision.json",
        "work_precision.csv",
        "work_precision_time.svg",
        "work_precision_fevals.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("work_precision.csv")).unwrap();
    for m in ["rosenbrock", "rodas4", "ode_solvers-dop853", "verlet"] {
        assert!(csv.contains(&format!(",{m},")), "{m} rows missing");
    }
    let text = std::fs::read_to_string(out.join("work-precision.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    for (k, x) in v.as_object().unwrap() {
        assert_eq!(&r[k], x, "{k}");
    }
    let targets: Vec<f64> = r["limits"]["targets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect();
    assert_eq!(targets, TARGETS);
    assert_eq!(r["limits"]["round_off"].as_f64(), Some(ROUND_OFF));
    // the CSV's usable rows: (problem, method) → errors
    let mut rd = csv::Reader::from_reader(csv.as_bytes());
    let head = rd.headers().unwrap().clone();
    let col = |n: &str| head.iter().position(|h| h == n).unwrap();
    let (cp, cm, ce, cs) = (col("problem"), col("method"), col("error"), col("status"));
    let rows: Vec<csv::StringRecord> = rd.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len() as u64, v["points"].as_u64().unwrap());
    let sections = r["sections"].as_array().unwrap();
    assert_eq!(sections.len(), v["problems"].as_array().unwrap().len());
    for sec in sections {
        let key = sec["key"].as_str().unwrap();
        // smallest error of each method row = the CSV's over its usable rows
        for m in sec["methods"].as_array().unwrap() {
            let name = m["method"].as_str().unwrap();
            let errs: Vec<f64> = rows
                .iter()
                .filter(|x| &x[cp] == key && &x[cm] == name && &x[cs] == "ok")
                .map(|x| x[ce].parse::<f64>().unwrap())
                .filter(|e| e.is_finite())
                .collect();
            assert_eq!(m["runs_ok"].as_u64(), Some(errs.len() as u64), "{m}");
            let best = errs.iter().cloned().fold(f64::INFINITY, f64::min);
            assert_eq!(
                m["smallest_error"].as_f64(),
                best.is_finite().then_some(best)
            );
            assert_eq!(
                m["fastest_to_targets"].as_array().unwrap().len(),
                TARGETS.len()
            );
        }
        // each ranking: cheapest first, a tie exactly when within TIMING_NOISE
        let rankings = sec["fastest"].as_array().unwrap();
        assert_eq!(rankings.len(), TARGETS.len());
        for rk in rankings {
            if rk["winner"].is_null() {
                continue;
            }
            let next = rk["next"].as_array().unwrap();
            let ratios: Vec<f64> = next.iter().map(|e| e["ratio"].as_f64().unwrap()).collect();
            assert!(ratios.windows(2).all(|w| w[0] <= w[1]), "{rk}");
            assert!(ratios.iter().all(|&x| x >= 1.0), "{rk}");
            let tie = ratios.first().is_some_and(|&x| x < TIMING_NOISE);
            assert_eq!(!rk["tie"].is_null(), tie, "{rk}");
        }
    }
    // REPORT.md shows the result's numbers as the template formats them
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    let stiff = &r["conclusions"]["contact_stiff"]["dopri5_f_evals"];
    let lo_hi = format!("{}–{} f-evaluations", stiff[0], stiff[1]);
    assert!(report.contains(&lo_hi), "{lo_hi} not in REPORT.md");
    for sec in sections {
        for m in sec["methods"].as_array().unwrap() {
            if let Some(e) = m["smallest_error"].as_f64() {
                let cell = format!(
                    "| `{}` | {}/{} | {e:.1e} |",
                    m["method"].as_str().unwrap(),
                    m["runs_ok"],
                    m["runs"]
                );
                assert!(report.contains(&cell), "{cell} not in REPORT.md");
            }
        }
    }
}
