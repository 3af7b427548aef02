//! Plain-words conclusions of the work–precision study, computed from the
//! measured points (so that they stay true when the study is regenerated).

use crate::report::sci;
use crate::work_precision::problems::Problem;
use crate::work_precision::runner::Point;
use crate::work_precision::{algorithms, cheapest, fmt_time, TARGETS};

/// The cheapest method at `target` on `p`: (method, time).
pub fn winner(p: &Problem, pts: &[Point], target: f64) -> Option<(String, f64)> {
    algorithms(p)
        .into_iter()
        .filter_map(|a| cheapest(pts, p.key, &a.name(), target).map(|q| (a.name(), q.time_s)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The cheapest method at `target` and, when another is within ×1.3 (timing
/// noise on a shared machine), that one and its ratio.
pub fn winner_text(p: &Problem, pts: &[Point], target: f64) -> Option<String> {
    let mut all: Vec<(String, f64)> = algorithms(p)
        .into_iter()
        .filter_map(|a| cheapest(pts, p.key, &a.name(), target).map(|q| (a.name(), q.time_s)))
        .collect();
    all.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (m, t) = all.first()?.clone();
    Some(match all.get(1) {
        Some((m2, t2)) if *t2 < 1.3 * t => format!(
            "{m} is cheapest ({}; {m2} within timing noise, ×{:.2})",
            fmt_time(t),
            t2 / t
        ),
        _ => format!("{m} is cheapest ({})", fmt_time(t)),
    })
}

/// One line naming the winners.
pub fn headline(probs: &[Problem], pts: &[Point]) -> String {
    let parts: Vec<String> = probs
        .iter()
        .map(|p| {
            let w: Vec<String> = TARGETS
                .iter()
                .filter_map(|&t| winner(p, pts, t).map(|(m, _)| format!("{m}@{}", sci(t, 0))))
                .collect();
            format!("{}: {}", p.key, w.join(" "))
        })
        .collect();
    format!("cheapest method per error target — {}", parts.join("; "))
}

fn ok(p: &Point) -> bool {
    p.status == "ok" && p.error.is_finite() && p.time_s.is_finite()
}

fn rows<'a>(
    pts: &'a [Point],
    problem: &'a str,
    method: &'a str,
) -> impl Iterator<Item = &'a Point> {
    pts.iter()
        .filter(move |q| q.problem == problem && q.method == method && ok(q))
}

/// "m (time)" of the cheapest point of `m` reaching `target`.
fn at(pts: &[Point], problem: &str, m: &str, target: f64) -> Option<(f64, u64)> {
    cheapest(pts, problem, m, target).map(|q| (q.time_s, q.f_evals))
}

/// Median of the local slopes d log(error) / d log(param) between
/// neighbouring points with error above 1e-11 (the round-off and reference
/// floor): the observed order in Δt or the tolerance proportionality.
pub fn local_slope(pts: &[Point], problem: &str, method: &str) -> Option<f64> {
    let mut v: Vec<(f64, f64)> = rows(pts, problem, method)
        .filter(|q| q.error > 1e-11)
        .map(|q| (q.param, q.error))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut s: Vec<f64> = v
        .windows(2)
        .map(|w| (w[1].1 / w[0].1).ln() / (w[1].0 / w[0].0).ln())
        .filter(|x| x.is_finite())
        .collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    Some(s[s.len() / 2])
}

/// The conclusions paragraph(s).
pub fn conclusions(probs: &[Problem], pts: &[Point]) -> String {
    let mut out: Vec<String> = Vec::new();
    let has = |k: &str| probs.iter().any(|p| p.key == k);
    // 1. smooth two-particle problems
    for key in ["1/L", "K1"] {
        if !has(key) {
            continue;
        }
        let p = probs.iter().find(|p| p.key == key).unwrap_or(&probs[0]);
        if let Some((w, t)) = winner(p, pts, 1e-7) {
            let ros = ["rosenbrock", "rodas4", "ros3p"]
                .iter()
                .filter_map(|m| at(pts, key, m, 1e-7).map(|x| (m, x.0)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            out.push(format!(
                "- **`{key}` (smooth, non-stiff)**: the explicit adaptive pairs win. To reach 1e-7, {w} needs {}{}. \
                 Fixed-step RK4 needs {} and Euler {}.",
                fmt_time(t),
                match ros {
                    Some((m, tr)) => format!("; the best Rosenbrock method ({m}) {} (×{:.0})", fmt_time(tr), tr / t),
                    None => String::new(),
                },
                at(pts, key, "rk4", 1e-7).map(|x| fmt_time(x.0)).unwrap_or("more than the budget".into()),
                at(pts, key, "euler", 1e-7).map(|x| fmt_time(x.0)).unwrap_or("more than the budget (not reached)".into()),
            ));
        }
    }
    // 2. the stiff contact
    if has("contact-stiff") {
        let k = "contact-stiff";
        let d: Vec<&Point> = rows(pts, k, "dopri5").collect();
        let (lo, hi) = (
            d.iter().map(|q| q.f_evals).min().unwrap_or(0),
            d.iter().map(|q| q.f_evals).max().unwrap_or(0),
        );
        let r = at(pts, k, "rodas4", 1e-7);
        let dp = at(pts, k, "dopri5", 1e-7);
        out.push(format!(
            "- **`contact-stiff`** (damping rate 4.5e10 /s at rest): the explicit methods are pinned at their \
             stability limit, so their cost does not depend on the tolerance — dopri5 spends {lo}–{hi} f-evaluations \
             for every rtol from 1e-3 to 1e-10 (its error still falls: the limit-sized steps are very accurate). \
             The Rosenbrock methods take steps set by accuracy: {}{}",
            match (r, dp) {
                (Some(r), Some(dp)) => format!(
                    "at error ≤ 1e-7 rodas4 needs {} ({} f-evaluations) against dopri5's {} ({} f-evaluations), ×{:.0} faster",
                    fmt_time(r.0), r.1, fmt_time(dp.0), dp.1, dp.0 / r.0
                ),
                _ => "no Rosenbrock row reached 1e-7".into(),
            },
            match winner_text(probs.iter().find(|p| p.key == k).unwrap_or(&probs[0]), pts, 1e-4) {
                Some(s) => format!("; at error ≤ 1e-4 {s}."),
                None => ".".into(),
            }
        ));
    }
    if has("contact") {
        let k = "contact";
        if let Some((w, t)) = winner(
            probs.iter().find(|p| p.key == k).unwrap_or(&probs[0]),
            pts,
            1e-7,
        ) {
            out.push(format!(
                "- **`contact`** (case E, lubrication off in overlap, d_min = 1 nm): milder stiffness; at 1e-7 {w} wins \
                 ({}), rodas4 {}, dopri5 {}: with the damping switched to the dashpot in overlap the resting pair is only \
                 moderately stiff (dashpot + drag rate ≈ 6e8 /s, ω ≈ 6e8 /s), and an explicit method's stability-limited steps cost little on two particles.",
                fmt_time(t),
                at(pts, k, "rodas4", 1e-7).map(|x| fmt_time(x.0)).unwrap_or("—".into()),
                at(pts, k, "dopri5", 1e-7).map(|x| fmt_time(x.0)).unwrap_or("—".into()),
            ));
        }
    }
    // 3. ROS3P
    let ros3p: Vec<String> = ["contact", "contact-stiff"]
        .iter()
        .filter_map(|k| {
            let e = rows(pts, k, "ros3p")
                .map(|q| q.error)
                .fold(f64::INFINITY, f64::min);
            let rd = rows(pts, k, "rodas4")
                .map(|q| q.error)
                .fold(f64::INFINITY, f64::min);
            let sl = local_slope(pts, k, "ros3p");
            e.is_finite().then(|| {
                format!(
                    "{} on `{k}` (rodas4: {}; median slope of error against rtol {})",
                    sci(e, 1),
                    sci(rd, 1),
                    sl.map(|v| format!("{v:.2}")).unwrap_or("—".into())
                )
            })
        })
        .collect();
    if !ros3p.is_empty() {
        out.push(format!(
            "- **ROS3P follows the tolerance poorly on the contact problems**: its smallest error over rtol 1e-3…1e-10 \
             is {}. Its embedded estimate equals the main solution on linear dynamics (R ≡ R̂, see \
             `rosenbrock/coeffs.rs`), and the resting contact is linear: steps grow without the error being seen. \
             Use rodas4 or ros34pw2 there.",
            ros3p.join(", ")
        ));
    }
    // 4. ode_solvers
    let mut cmp = Vec::new();
    for k in ["1/L", "K1", "contact", "contact-stiff"] {
        for (ours, theirs) in [
            ("dopri5", "ode_solvers-dopri5"),
            ("dop853", "ode_solvers-dop853"),
        ] {
            if let (Some(a), Some(b)) = (at(pts, k, ours, 1e-7), at(pts, k, theirs, 1e-7)) {
                cmp.push(format!(
                    "{ours} ×{:.1} in time, ×{:.2} in f-evaluations on `{k}`",
                    b.0 / a.0,
                    b.1 as f64 / a.1.max(1) as f64
                ));
            }
        }
    }
    if !cmp.is_empty() {
        out.push(format!(
            "- **Against ode_solvers** (an independent implementation of the same pairs on the same right-hand side), time \
             to 1e-7 (cheapest point reaching it), ode_solvers / capfilm: {}. Both codes converge to the same reference \
             data; ode_solvers' time includes nalgebra vector allocation per stage and the storage of every step.",
            cmp.join(", ")
        ));
    }
    // 5. many
    if has("many") {
        let k = "many";
        let p = probs.iter().find(|p| p.key == k).unwrap_or(&probs[0]);
        let w4 = winner_text(p, pts, 1e-4);
        let w7 = winner_text(p, pts, 1e-7);
        let per_step = |m: &str| -> Option<f64> {
            rows(pts, k, m)
                .map(|q| q.time_s / (q.accepted + q.rejected).max(1) as f64)
                .min_by(f64::total_cmp)
        };
        let d6 = rows(pts, k, "dopri5").find(|q| (q.param / 1e-6 - 1.0).abs() < 1e-6);
        out.push(format!(
            "- **`many`** ({}): {}{}. Every method meets the contact onsets (a jump of the damping force at d = 0, \
             where lubrication hands over to the dashpot, and kinks at d_min), which cost rejected steps{}. The \
             Rosenbrock methods pay {} (rosenbrock), {} (rodas4) per step attempt for the sparse factorisation, \
             against {} for a dopri5 step, so on this short, mostly non-stiff run with many contact onsets they do \
             not pay off.",
            p.title,
            w4.map(|s| format!("to 1e-4 {s}")).unwrap_or("no method reached 1e-4".into()),
            w7.map(|s| format!(", to 1e-7 {s}")).unwrap_or_default(),
            d6.map(|q| format!(
                ": dopri5 at rtol 1e-6 rejects {} of {} attempted steps",
                q.rejected,
                q.accepted + q.rejected
            ))
            .unwrap_or_default(),
            per_step("rosenbrock").map(fmt_time).unwrap_or("—".into()),
            per_step("rodas4").map(fmt_time).unwrap_or("—".into()),
            per_step("dopri5").map(fmt_time).unwrap_or("—".into()),
        ));
    }
    // 6. dense output
    if let Some(q) = rows(pts, "1/L", "dop853").find(|q| q.param <= 1.01e-9 && q.param >= 0.99e-9) {
        out.push(format!(
            "- **Dense output**: the error is measured at the grid times as stops (a partial step from the enclosing \
             step's start, as a run stopping at output times reports it). The dense output is worse for every method \
             but dopri5 (which has its native 4th-order interpolant): dop853, the Rosenbrock methods and the fixed-step \
             methods interpolate with cubic Hermite, e.g. dop853 at rtol 1e-9 on `1/L`: {} at the stops, {} from the \
             dense output (`error_dense` column). Event location does not inherit it: `solvers::events::locate` only \
             brackets the root on the dense output and then polishes it on the method's own solution (integrating \
             to each trial time), so contact times carry the method's accuracy.",
            sci(q.error, 2),
            sci(q.error_dense, 2)
        ));
    }
    out.join("\n")
}
