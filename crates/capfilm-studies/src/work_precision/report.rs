//! The report of `capfilm study work-precision`: the typed result assembled
//! from the measured points, written as `work-precision.json` and rendered
//! into REPORT.md from the template `REPORT.md.j2` (the prose lives there).

use crate::work_precision::limits::{
    DENSE_EXAMPLE_RTOL, FAILURES_SHOWN, LOOSE_TARGET, MAIN_TARGET, MANY_REJECTION_RTOL, RUNNERS_UP,
    TARGETS, TIMING_NOISE,
};
use crate::work_precision::problems::Problem;
use crate::work_precision::result::{
    Cheapest, Conclusions, Contact, ContactStiff, Cost, Dense, Entry, Failure, Limits, Many,
    MethodRow, MultirateProblem, MultirateRun, MultirateTimes, MultirateVs, OdeSolvers,
    ProblemWinners, Ranking, Ros3p, Section, Smooth, Summary, Winner, WorkPrecisionResult,
};
use crate::work_precision::runner::{algorithms, Point};
use crate::work_precision::summary::{at, cheapest, local_slope, ok, ranking, rows, winner};
use crate::StudyOptions;
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use capfilm::scene::Method;
use std::path::Path;

/// The report's template (Markdown with MiniJinja tags).
pub const TEMPLATE: &str = include_str!("REPORT.md.j2");
/// The one-line headline (`capfilm study work-precision` prints it).
pub const HEADLINE: &str = include_str!("headline.txt.j2");

fn entry(method: &str, q: &Point, winner_s: f64) -> Entry {
    Entry {
        method: method.to_string(),
        time_s: q.time_s,
        ratio: q.time_s / winner_s,
        param_kind: q.param_kind.to_string(),
        param: q.param,
        f_evals: q.f_evals,
    }
}

fn ranking_at(p: &Problem, pts: &[Point], target: f64) -> Ranking {
    let best = ranking(p, pts, target);
    let Some((wn, w)) = best.first() else {
        return Ranking {
            target,
            winner: None,
            tie: None,
            next: Vec::new(),
            missing: Vec::new(),
        };
    };
    Ranking {
        target,
        winner: Some(entry(wn, w, w.time_s)),
        tie: best
            .get(1)
            .filter(|(_, q)| q.time_s < TIMING_NOISE * w.time_s)
            .map(|(n, q)| entry(n, q, w.time_s)),
        next: best[1..]
            .iter()
            .take(RUNNERS_UP)
            .map(|(n, q)| entry(n, q, w.time_s))
            .collect(),
        missing: algorithms(p)
            .into_iter()
            .map(|a| a.name())
            .filter(|n| !best.iter().any(|(m, _)| m == n))
            .collect(),
    }
}

/// The cheapest method at `target` and a second one within timing noise.
fn cheapest_at(p: &Problem, pts: &[Point], target: f64) -> Option<Cheapest> {
    let best = ranking(p, pts, target);
    let (m, w) = best.first()?;
    Some(Cheapest {
        method: m.clone(),
        time_s: w.time_s,
        tie: best
            .get(1)
            .filter(|(_, q)| q.time_s < TIMING_NOISE * w.time_s)
            .map(|(n, q)| entry(n, q, w.time_s)),
    })
}

fn method_rows(p: &Problem, pts: &[Point]) -> Vec<MethodRow> {
    let mut out = Vec::new();
    for a in algorithms(p) {
        let name = a.name();
        let mine: Vec<&Point> = pts
            .iter()
            .filter(|q| q.problem == p.key && q.method == name)
            .collect();
        if mine.is_empty() {
            continue;
        }
        let good: Vec<&&Point> = mine.iter().filter(|q| ok(q)).collect();
        let best_err = good.iter().map(|q| q.error).fold(f64::INFINITY, f64::min);
        out.push(MethodRow {
            method: name.clone(),
            adaptive: a.is_adaptive(),
            runs_ok: good.len(),
            runs: mine.len(),
            smallest_error: best_err.is_finite().then_some(best_err),
            fastest_to_targets: TARGETS
                .iter()
                .map(|&t| {
                    cheapest(pts, p.key, &name, t).map(|q| Cost {
                        time_s: q.time_s,
                        f_evals: q.f_evals,
                    })
                })
                .collect(),
            local_slope: local_slope(pts, p.key, &name),
            failures: mine
                .iter()
                .filter(|q| !ok(q))
                .take(FAILURES_SHOWN)
                .map(|q| Failure {
                    param_kind: q.param_kind.to_string(),
                    param: q.param,
                    status: q.status.clone(),
                })
                .collect(),
        });
    }
    out
}

fn conclusions(probs: &[Problem], pts: &[Point]) -> Conclusions {
    let find = |k: &str| probs.iter().find(|p| p.key == k);
    let cost = |c: (f64, u64)| Cost {
        time_s: c.0,
        f_evals: c.1,
    };
    // 1. the smooth two-particle problems
    let smooth = ["1/L", "K1"]
        .iter()
        .filter_map(|&key| {
            let p = find(key)?;
            let (w, t) = winner(p, pts, MAIN_TARGET)?;
            let rosenbrock = ["rosenbrock", "rodas4", "ros3p"]
                .iter()
                .filter_map(|m| cheapest(pts, key, m, MAIN_TARGET).map(|q| entry(m, q, t)))
                .min_by(|a, b| a.time_s.total_cmp(&b.time_s));
            Some(Smooth {
                key: key.to_string(),
                winner: w,
                time_s: t,
                rosenbrock,
                rk4_s: at(pts, key, "rk4", MAIN_TARGET).map(|x| x.0),
                euler_s: at(pts, key, "euler", MAIN_TARGET).map(|x| x.0),
            })
        })
        .collect();
    // 2. the stiff and the mild contact
    let contact_stiff = find("contact-stiff").map(|p| {
        let k = p.key;
        let f: Vec<u64> = rows(pts, k, "dopri5").map(|q| q.f_evals).collect();
        let r = at(pts, k, "rodas4", MAIN_TARGET);
        let dp = at(pts, k, "dopri5", MAIN_TARGET);
        ContactStiff {
            dopri5_f_evals: (
                f.iter().copied().min().unwrap_or(0),
                f.iter().copied().max().unwrap_or(0),
            ),
            fastest_rodas4: r.map(cost),
            fastest_dopri5: dp.map(cost),
            fastest_speedup: match (r, dp) {
                (Some(r), Some(dp)) => Some(dp.0 / r.0),
                _ => None,
            },
            fastest_loose: cheapest_at(p, pts, LOOSE_TARGET),
        }
    });
    let contact = find("contact").and_then(|p| {
        let (w, t) = winner(p, pts, MAIN_TARGET)?;
        Some(Contact {
            winner: w,
            time_s: t,
            rodas4_s: at(pts, p.key, "rodas4", MAIN_TARGET).map(|x| x.0),
            dopri5_s: at(pts, p.key, "dopri5", MAIN_TARGET).map(|x| x.0),
        })
    });
    // 3. ROS3P on the contact problems
    let smallest = |k: &str, m: &str| {
        rows(pts, k, m)
            .map(|q| q.error)
            .fold(f64::INFINITY, f64::min)
    };
    let ros3p = ["contact", "contact-stiff"]
        .iter()
        .filter_map(|&k| {
            let e = smallest(k, "ros3p");
            e.is_finite().then(|| Ros3p {
                key: k.to_string(),
                error: e,
                rodas4_error: smallest(k, "rodas4"),
                local_slope: local_slope(pts, k, "ros3p"),
            })
        })
        .collect();
    // 4. against ode_solvers
    let mut ode_solvers = Vec::new();
    for k in ["1/L", "K1", "contact", "contact-stiff"] {
        for (ours, theirs) in [
            ("dopri5", "ode_solvers-dopri5"),
            ("dop853", "ode_solvers-dop853"),
        ] {
            if let (Some(a), Some(b)) = (
                at(pts, k, ours, MAIN_TARGET),
                at(pts, k, theirs, MAIN_TARGET),
            ) {
                ode_solvers.push(OdeSolvers {
                    key: k.to_string(),
                    ours: ours.to_string(),
                    time_ratio: b.0 / a.0,
                    f_evals_ratio: b.1 as f64 / a.1.max(1) as f64,
                });
            }
        }
    }
    // 5. many particles
    let many = find("many").map(|p| {
        let k = p.key;
        let per_step = |m: &str| -> Option<f64> {
            rows(pts, k, m)
                .map(|q| q.time_s / (q.accepted + q.rejected).max(1) as f64)
                .min_by(f64::total_cmp)
        };
        Many {
            title: p.title.clone(),
            fastest_loose: cheapest_at(p, pts, LOOSE_TARGET),
            fastest_main: cheapest_at(p, pts, MAIN_TARGET),
            dopri5_rejected: rows(pts, k, "dopri5")
                .find(|q| (q.param / MANY_REJECTION_RTOL - 1.0).abs() < 1e-6)
                .map(|q| (q.rejected, q.accepted + q.rejected)),
            wall_per_step_rosenbrock_s: per_step("rosenbrock"),
            wall_per_step_rodas4_s: per_step("rodas4"),
            wall_per_step_dopri5_s: per_step("dopri5"),
        }
    });
    // 6. dense output
    let dense = rows(pts, "1/L", "dop853")
        .find(|q| q.param <= 1.01 * DENSE_EXAMPLE_RTOL && q.param >= 0.99 * DENSE_EXAMPLE_RTOL)
        .map(|q| Dense {
            error: q.error,
            error_dense: q.error_dense,
        });
    // 7. the multirate scheme against its single-rate scheme
    let multirate = ["1/L", "K1", "many-overdamped"]
        .iter()
        .filter_map(|&k| find(k))
        .filter(|p| p.adaptive.contains(&Method::Multirate))
        .map(|p| multirate_on(p, pts))
        .collect();
    Conclusions {
        fastest_smooth: smooth,
        contact_stiff,
        fastest_contact: contact,
        ros3p,
        fastest_ode_solvers: ode_solvers,
        many,
        dense,
        multirate,
    }
}

/// The run of `m` on `key` with the fewest f-evaluations reaching `target`.
fn fewest_f_evals(pts: &[Point], key: &str, m: &str, target: f64) -> Option<u64> {
    rows(pts, key, m)
        .filter(|q| q.error <= target)
        .map(|q| q.f_evals)
        .min()
}

/// The multirate conclusions on one problem.
fn multirate_on(p: &Problem, pts: &[Point]) -> MultirateProblem {
    let (mr, ros) = (Method::Multirate.name(), Method::Rosenbrock.name());
    let r_min = p
        .resolved
        .radii
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let targets = [LOOSE_TARGET, MAIN_TARGET]
        .iter()
        .map(|&target| {
            let (fm, fr) = (
                fewest_f_evals(pts, p.key, mr, target),
                fewest_f_evals(pts, p.key, ros, target),
            );
            let (tm, tr) = (
                at(pts, p.key, mr, target).map(|x| x.0),
                at(pts, p.key, ros, target).map(|x| x.0),
            );
            let ratio = tm.zip(tr).map(|(a, b)| a / b);
            let w = winner(p, pts, target);
            MultirateVs {
                target,
                f_evals_multirate: fm,
                f_evals_rosenbrock: fr,
                f_evals_ratio: fm.zip(fr).map(|(a, b)| a as f64 / b.max(1) as f64),
                fastest: MultirateTimes {
                    multirate_s: tm,
                    rosenbrock_s: tr,
                    ratio,
                    outcome: match ratio {
                        None => "—",
                        Some(x) if x * TIMING_NOISE < 1.0 => "wins",
                        Some(x) if x > TIMING_NOISE => "loses",
                        Some(_) => "ties",
                    }
                    .into(),
                    winner_s: w.as_ref().map(|w| w.1),
                    winner: w.map(|w| w.0),
                },
            }
        })
        .collect();
    MultirateProblem {
        key: p.key.to_string(),
        displacement_bound_m: capfilm::solvers::multirate::displacement_bound(
            p.resolved.scene.neighbors.skin_fraction * r_min,
        ),
        runs: rows(pts, p.key, mr)
            .map(|q| MultirateRun {
                rtol: q.param,
                error: q.error,
                f_evals: q.f_evals,
                accepted: q.accepted,
                rejected: q.rejected,
            })
            .collect(),
        targets,
    }
}

/// The typed result (headline rendered from [`HEADLINE`]).
pub fn result(
    opts: &StudyOptions,
    probs: &[Problem],
    pts: &[Point],
    max_reps: usize,
    setup_s: f64,
    total_s: f64,
) -> Result<WorkPrecisionResult> {
    let sections: Vec<Section> = probs
        .iter()
        .map(|p| Section {
            key: p.key.to_string(),
            title: p.title.clone(),
            reference: p.reference.clone(),
            fastest: TARGETS.iter().map(|&t| ranking_at(p, pts, t)).collect(),
            methods: method_rows(p, pts),
        })
        .collect();
    let problems = sections
        .iter()
        .map(|s| ProblemWinners {
            problem: s.key.clone(),
            winners: s
                .fastest
                .iter()
                .filter_map(|r| {
                    r.winner.as_ref().map(|w| Winner {
                        target: r.target,
                        winner: w.method.clone(),
                        time_s: w.time_s,
                        f_evals: w.f_evals,
                    })
                })
                .collect(),
        })
        .collect();
    let rtols = probs.first().map(|p| p.rtols.as_slice()).unwrap_or(&[]);
    let mut r = WorkPrecisionResult {
        summary: Summary {
            headline: String::new(),
            problems,
            points: pts.len(),
            seconds: total_s,
        },
        quick: opts.quick,
        command: format!(
            "cargo run --release -- study work-precision{}",
            if opts.quick { " --quick" } else { "" }
        ),
        limits: Limits::new(),
        rtol_loosest: rtols.first().copied().unwrap_or(f64::NAN),
        rtol_tightest: rtols.last().copied().unwrap_or(0.0),
        max_reps,
        wall_total_s: total_s,
        wall_setup_s: setup_s,
        sections,
        conclusions: conclusions(probs, pts),
    };
    r.summary.headline = crate::template::render("headline.txt.j2", HEADLINE, &r)?
        .trim_end()
        .to_string();
    Ok(r)
}

/// Write `work-precision.json` and REPORT.md (rendered from [`TEMPLATE`]) into `out`.
pub fn write(out: &Path, r: &WorkPrecisionResult) -> Result<()> {
    let text = serde_json::to_string_pretty(r)
        .map_err(|e| Error::Input(format!("work-precision result as JSON: {e}")))?;
    write_atomic(
        &out.join("work-precision.json"),
        format!("{text}\n").as_bytes(),
    )?;
    let md = crate::template::render("REPORT.md.j2", TEMPLATE, r)?;
    write_atomic(&out.join("REPORT.md"), md.as_bytes())
}
