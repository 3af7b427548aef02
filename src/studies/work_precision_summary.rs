//! Plain-words conclusions of the work–precision study, computed from the
//! measured points (so that they stay true when the study is regenerated).

use super::report::sci;
use super::work_precision::{algorithms, cheapest, TARGETS};
use super::work_precision_problems::Problem;
use super::work_precision_runner::Point;

/// The cheapest method at `target` on `p`: (method, time).
pub fn winner(p: &Problem, pts: &[Point], target: f64) -> Option<(String, f64)> {
    algorithms(p)
        .into_iter()
        .filter_map(|a| cheapest(pts, p.key, &a.name(), target).map(|q| (a.name(), q.time_s)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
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

/// The conclusions paragraph.
pub fn conclusions(probs: &[Problem], pts: &[Point]) -> String {
    headline(probs, pts)
}
