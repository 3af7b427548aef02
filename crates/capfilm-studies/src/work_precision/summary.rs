//! Numbers drawn from the measured points: the cheapest point of a method
//! at an error target, the ranking of the methods there, local slopes (the
//! report's words about them are in `REPORT.md.j2`).

use crate::work_precision::limits::SLOPE_FLOOR;
use crate::work_precision::problems::Problem;
use crate::work_precision::runner::{algorithms, Point};

/// A usable point: the run succeeded with a finite error and time.
pub fn ok(p: &Point) -> bool {
    p.status == "ok" && p.error.is_finite() && p.time_s.is_finite()
}

/// The cheapest point (by wall time) of `method` on `problem` with error ≤ target.
pub fn cheapest<'a>(
    pts: &'a [Point],
    problem: &str,
    method: &str,
    target: f64,
) -> Option<&'a Point> {
    pts.iter()
        .filter(|p| p.problem == problem && p.method == method && ok(p) && p.error <= target)
        .min_by(|a, b| a.time_s.total_cmp(&b.time_s))
}

/// Every method of `p` that reaches `target`, cheapest first, with its
/// cheapest point there.
pub fn ranking<'a>(p: &Problem, pts: &'a [Point], target: f64) -> Vec<(String, &'a Point)> {
    let mut best: Vec<(String, &Point)> = algorithms(p)
        .into_iter()
        .filter_map(|a| cheapest(pts, p.key, &a.name(), target).map(|q| (a.name(), q)))
        .collect();
    best.sort_by(|a, b| a.1.time_s.total_cmp(&b.1.time_s));
    best
}

/// The cheapest method at `target` on `p`: (method, time).
pub fn winner(p: &Problem, pts: &[Point], target: f64) -> Option<(String, f64)> {
    algorithms(p)
        .into_iter()
        .filter_map(|a| cheapest(pts, p.key, &a.name(), target).map(|q| (a.name(), q.time_s)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The usable points of `method` on `problem`.
pub fn rows<'a>(
    pts: &'a [Point],
    problem: &'a str,
    method: &'a str,
) -> impl Iterator<Item = &'a Point> {
    pts.iter()
        .filter(move |q| q.problem == problem && q.method == method && ok(q))
}

/// (time, f-evals) of the cheapest point of `m` reaching `target`.
pub fn at(pts: &[Point], problem: &str, m: &str, target: f64) -> Option<(f64, u64)> {
    cheapest(pts, problem, m, target).map(|q| (q.time_s, q.f_evals))
}

/// Median of the local slopes d log(error) / d log(param) between
/// neighbouring points with error above `SLOPE_FLOOR` (the round-off and
/// reference floor): the observed order in Δt or the tolerance proportionality.
pub fn local_slope(pts: &[Point], problem: &str, method: &str) -> Option<f64> {
    let mut v: Vec<(f64, f64)> = rows(pts, problem, method)
        .filter(|q| q.error > SLOPE_FLOOR)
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
