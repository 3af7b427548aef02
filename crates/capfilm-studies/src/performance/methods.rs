//! Part of the performance study: which method and dynamics model reaches
//! the paper scene's observables fastest at matching accuracy.
//!
//! The reference is the paper's scheme: velocity Verlet (with the exact
//! pairwise damping split), inertial, Δt = 1e-10 s, on `seeds` seeds; the
//! seed spread of its final IOF and NBL defines "matching". Each candidate
//! (method, dynamics model) walks a ladder of step sizes or tolerances from
//! the loosest: the first rung whose final IOF and NBL both lie within
//! mean ± 2 sd of the reference seeds is its result. Every run is a full
//! `capfilm run` of the scene (`run::run`, outputs included), timed in this
//! process, one after another.

use crate::performance::limits::{MATCH_SDS, SD_FLOOR};
use capfilm::ensemble::{mean_sd, median};
use capfilm::error::{Error, Result};
use capfilm::init::clustered::paper_scene;
use capfilm::neighbors::pairlist::SHORT;
use capfilm::output::csv_out::read_table;
use capfilm::run;
use capfilm::scene::Resolved;
use capfilm::setup::stiffest_pair_law;
use capfilm::simulation::Simulation;
use capfilm::system::as_points;
use serde::Serialize;
use serde_json::Value;
use std::path::Path;
use std::time::Instant;

/// One candidate: a method on a dynamics model, with a ladder of values of
/// one knob (`solver.dt_s` or `solver.rtol`), loosest first.
#[derive(Clone, Debug)]
pub struct Candidate {
    pub label: &'static str,
    pub sets: Vec<String>,
    pub knob: &'static str,
    pub ladder: Vec<f64>,
    pub adaptive: bool,
}

/// Stability number of a fixed step h on the stiffest pair law: ω h for
/// Verlet (ω² = k / m_ij; the method's limit is 2), λ h for Heun on the
/// overdamped model (λ = 2k/ζ, the relative rate of an equal pair; limit 2).
/// Adaptive methods: None.
pub fn stability_number(r: &Resolved, label: &str, h: f64) -> Option<f64> {
    let (k, m_red, zeta) = stiffest_pair_law(r);
    if label.starts_with("verlet") {
        Some((k / m_red).sqrt() * h)
    } else if label.starts_with("heun") {
        Some(2.0 * k / zeta * h)
    } else {
        None
    }
}

pub use crate::performance::limits::STABILITY_MARGIN;

/// The candidates of the study.
pub fn candidates(quick: bool) -> Vec<Candidate> {
    let c = |label, sets: &[&str], knob, ladder: &[f64], adaptive| Candidate {
        label,
        sets: sets.iter().map(|s| s.to_string()).collect(),
        knob,
        ladder: ladder.to_vec(),
        adaptive,
    };
    if quick {
        return vec![
            c(
                "verlet inertial",
                &["solver.method=verlet"],
                "dt_s",
                &[1e-9],
                false,
            ),
            c(
                "dopri5 overdamped",
                &["solver.method=dopri5", "dynamics.model=overdamped"],
                "rtol",
                &[1e-1],
                true,
            ),
            c(
                "rosenbrock overdamped",
                &["solver.method=rosenbrock", "dynamics.model=overdamped"],
                "rtol",
                &[1e-1],
                true,
            ),
        ];
    }
    vec![
        c(
            "verlet inertial",
            &["solver.method=verlet"],
            "dt_s",
            &[2e-9, 1e-9, 5e-10, 2e-10],
            false,
        ),
        c(
            "heun overdamped",
            &["solver.method=heun", "dynamics.model=overdamped"],
            "dt_s",
            &[2e-9, 1e-9, 5e-10],
            false,
        ),
        c(
            "dopri5 overdamped",
            &["solver.method=dopri5", "dynamics.model=overdamped"],
            "rtol",
            &[1e-1, 1e-2, 1e-3],
            true,
        ),
        c(
            "rosenbrock overdamped",
            &["solver.method=rosenbrock", "dynamics.model=overdamped"],
            "rtol",
            &[1e-1, 1e-2],
            true,
        ),
        c(
            "rosenbrock overdamped, short-range W",
            &[
                "solver.method=rosenbrock",
                "dynamics.model=overdamped",
                "solver.jacobian=short-range",
            ],
            "rtol",
            &[1e-1, 1e-2],
            true,
        ),
        c(
            "multirate overdamped, short-range W, skin 0.8 R",
            &[
                "solver.method=multirate",
                "dynamics.model=overdamped",
                "solver.jacobian=short-range",
                "neighbors.skin_fraction=0.8",
                // the refined share these rows were made with (stops 21-26)
                "solver.refine_fraction=0.02",
            ],
            "rtol",
            &[1e-1, 1e-2],
            true,
        ),
        c(
            "multirate overdamped, the default (stiff short-range W, skin 1.6 R, 10 % refined)",
            &[
                "solver.method=multirate",
                "dynamics.model=overdamped",
                "solver.jacobian=stiff-short-range",
                "neighbors.skin_fraction=1.6",
                "solver.refine_fraction=0.1",
            ],
            "rtol",
            &[3e-2, 1e-2],
            true,
        ),
        c(
            "rosenbrock inertial",
            &["solver.method=rosenbrock"],
            "rtol",
            &[1e-1, 1e-2],
            true,
        ),
        c(
            "rosenbrock inertial, lubrication through contact",
            &[
                "solver.method=rosenbrock",
                "lubrication.through_contact=true",
            ],
            "rtol",
            &[1e-1],
            true,
        ),
    ]
}

/// One timed run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RunResult {
    pub label: String,
    pub knob: String,
    pub value: f64,
    pub seed: u64,
    /// None when the run failed (then `error` says why).
    pub wall_s: Option<f64>,
    pub error: Option<String>,
    pub steps: u64,
    pub accepted: u64,
    /// Rejected attempts (multirate: macro and inner).
    pub rejected: u64,
    /// Multirate only: the rejected macro steps (its `rejected_macro`
    /// details) and its inner steps.
    pub macro_rejected: Option<u64>,
    pub inner_steps: Option<u64>,
    pub f_evals: u64,
    pub jac_evals: u64,
    pub factorizations: u64,
    pub h_min_s: f64,
    pub h_median_s: f64,
    pub h_max_s: f64,
    pub rebuilds: u64,
    pub iof: f64,
    pub nbl: f64,
    pub matches: Option<bool>,
    /// Fixed steps: stability number on the stiffest pair law (see
    /// [`stability_number`]) and whether it is below [`STABILITY_MARGIN`].
    pub stability: Option<f64>,
    pub eligible: bool,
    /// Wall time split of the run (summary.json `time_split_s`).
    #[serde(skip)]
    pub split: Value,
    /// (t, iof, nbl) at the output times.
    #[serde(skip)]
    pub series: Vec<(f64, f64, f64)>,
}

fn f(v: &Value, path: &[&str]) -> f64 {
    let mut v = v;
    for p in path {
        v = &v[*p];
    }
    v.as_f64().unwrap_or(f64::NAN)
}

/// The resolved paper scene with `n` particles, the study's common `--set`s,
/// the candidate's, a knob value and a seed.
pub fn scene_for(
    n: usize,
    common: &[String],
    extra: &[String],
    knob: &str,
    value: f64,
    seed: u64,
) -> Result<Resolved> {
    let mut sets: Vec<String> = common.to_vec();
    sets.extend(extra.iter().cloned());
    sets.push(format!("solver.{knob}={value:e}"));
    sets.push(format!("seed={seed}"));
    paper_scene(n, &sets)
}

/// Run one scene with `capfilm run`'s code path into a scratch directory.
pub fn timed_run(r: &Resolved, label: &str, knob: &str, value: f64, scratch: &Path) -> RunResult {
    let dir = scratch.join(format!(
        "{}-{knob}{value:e}-seed{}",
        label.replace([' ', ','], "_"),
        r.scene.seed
    ));
    let mut res = RunResult {
        label: label.to_string(),
        knob: knob.to_string(),
        value,
        seed: r.scene.seed,
        ..Default::default()
    };
    res.stability = stability_number(r, label, value);
    res.eligible = res.stability.is_none_or(|s| s <= STABILITY_MARGIN);
    let start = Instant::now();
    match run::run(r, &dir, &mut |_| {}) {
        Ok(rep) => {
            let s = &rep.summary;
            // the whole command: set-up, initial lists, steps, outputs
            res.wall_s = Some(start.elapsed().as_secs_f64());
            res.steps = s["steps"].as_u64().unwrap_or(0);
            res.accepted = s["solver"]["accepted_steps"].as_u64().unwrap_or(0);
            res.rejected = s["solver"]["rejected_steps"].as_u64().unwrap_or(0);
            let d = &s["solver"]["details"];
            if d["inner_steps"].is_number() {
                res.inner_steps = d["inner_steps"].as_f64().map(|v| v as u64);
                res.macro_rejected = d["rejected_macro"].as_f64().map(|v| v as u64);
            }
            res.f_evals = s["solver"]["f_evals"].as_u64().unwrap_or(0);
            res.jac_evals = s["solver"]["jac_evals"].as_u64().unwrap_or(0);
            res.factorizations = s["solver"]["factorizations"].as_u64().unwrap_or(0);
            res.h_min_s = f(s, &["solver", "h_min_s"]);
            res.h_median_s = f(s, &["solver", "h_median_s"]);
            res.h_max_s = f(s, &["solver", "h_max_used_s"]);
            res.rebuilds = s["rebuilds"].as_u64().unwrap_or(0);
            res.iof = rep.final_structure.iof;
            res.nbl = rep.final_structure.nbl;
            res.split = s["time_split_s"].clone();
            if let Ok((_, rows)) = read_table(&dir.join("timeseries.csv")) {
                res.series = rows.iter().map(|r| (r[0], r[1], r[2])).collect();
            }
        }
        Err(e) => {
            res.error = Some(e.to_string());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    res
}

/// The reference statistics: (mean, sd) of IOF and NBL over seeds.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Reference {
    pub iof: (f64, f64),
    pub nbl: (f64, f64),
    pub wall_s: (f64, f64),
    pub seeds: usize,
}

impl Reference {
    pub fn from_runs(runs: &[RunResult]) -> Result<Reference> {
        let ok: Vec<&RunResult> = runs.iter().filter(|r| r.wall_s.is_some()).collect();
        if ok.len() < 2 {
            return Err(Error::Solver(format!(
                "performance study: only {} reference run(s) succeeded; the seed spread needs at least 2 ({})",
                ok.len(),
                runs.iter().filter_map(|r| r.error.clone()).collect::<Vec<_>>().join("; ")
            )));
        }
        let col = |g: fn(&RunResult) -> f64| -> Vec<f64> { ok.iter().map(|r| g(r)).collect() };
        Ok(Reference {
            iof: mean_sd(&col(|r| r.iof)),
            nbl: mean_sd(&col(|r| r.nbl)),
            wall_s: mean_sd(&col(|r| r.wall_s.unwrap_or(f64::NAN))),
            seeds: ok.len(),
        })
    }

    /// Final IOF and NBL both within mean ± `MATCH_SDS` sd of the reference
    /// seeds (an sd of zero — identical seeds — is replaced by `SD_FLOOR`).
    pub fn matches(&self, iof: f64, nbl: f64) -> bool {
        let ok = |x: f64, (m, s): (f64, f64)| (x - m).abs() <= MATCH_SDS * s.max(SD_FLOOR);
        ok(iof, self.iof) && ok(nbl, self.nbl)
    }
}

/// Walk a candidate's ladder; stop at the first matching rung that is
/// eligible (fixed steps: within the stability margin), or when a rung took
/// longer than `give_up_s` (a tighter one would only be slower).
pub fn walk_ladder(
    c: &Candidate,
    n: usize,
    common: &[String],
    reference: &Reference,
    give_up_s: f64,
    scratch: &Path,
    log: &mut dyn FnMut(&RunResult),
) -> Result<Vec<RunResult>> {
    let mut out = Vec::new();
    for &v in &c.ladder {
        let r = scene_for(n, common, &c.sets, c.knob, v, 1)?;
        let mut res = timed_run(&r, c.label, c.knob, v, scratch);
        res.matches = res.wall_s.map(|_| reference.matches(res.iof, res.nbl));
        log(&res);
        let (matched, slow) = (
            res.matches == Some(true) && res.eligible,
            res.wall_s.is_some_and(|w| w > give_up_s),
        );
        out.push(res);
        if matched || slow {
            break;
        }
    }
    Ok(out)
}

/// Per-step record of an adaptive run (diagnostics of what limits it).
#[derive(Clone, Debug, Default, Serialize)]
pub struct AdaptiveDiagnostics {
    pub label: String,
    pub rtol: f64,
    pub t_end_s: f64,
    pub accepted: u64,
    pub rejected: u64,
    /// Accepted steps during which some short-range pair changed regime
    /// (contact onset or release, vdW floor, lubrication range), and the
    /// rejections that preceded them.
    pub kink_steps: u64,
    pub kink_rejections: u64,
    /// Accepted steps right after a neighbour rebuild (new pattern), and
    /// the rejections that preceded them.
    pub rebuild_steps: u64,
    pub rebuild_rejections: u64,
    /// Histogram of accepted step sizes: (decade bin lower edge, count), 5
    /// bins per decade.
    pub h_hist: Vec<(f64, u64)>,
    /// Median accepted step with and without a kink crossing.
    pub h_median_kink_s: f64,
    pub h_median_smooth_s: f64,
    /// Median accepted step, and the mean number of short-range pairs that
    /// changed regime per accepted step.
    pub h_median_s: f64,
    pub regime_changes_per_step: f64,
    /// Neighbour-list rebuild events and Jacobian pattern changes.
    pub rebuild_events: u64,
    pub pattern_changes: u64,
}

/// Regime code of every short-range pair of the frozen list at positions x:
/// bit 0 overlap, bit 1 below the vdW floor, bit 2 inside the lubrication
/// range.
fn regimes(sim: &Simulation, x: &[[f64; 2]], out: &mut Vec<u8>) {
    out.clear();
    let p = &sim.system().particles;
    let ff = &sim.system().forces;
    let d_min = ff.vdw.map_or(0.0, |v| v.min_gap);
    let lub = ff.lubrication.map(|l| l.range_factor);
    for (k, &[i, j]) in sim.system().pairs.pairs.iter().enumerate() {
        if sim.system().pairs.flags[k] & SHORT == 0 {
            continue;
        }
        let (i, j) = (i as usize, j as usize);
        let d = sim.system().bbox.delta(x[i], x[j]);
        let rsum = p.radius[i] + p.radius[j];
        let gap = d[0].hypot(d[1]) - rsum;
        let r_red = p.radius[i] * p.radius[j] / rsum;
        let mut c = u8::from(gap < 0.0);
        c |= u8::from(gap < d_min) << 1;
        if let Some(f) = lub {
            c |= u8::from(gap < f * r_red) << 2;
        }
        out.push(c);
    }
}

/// Step an adaptive scene to `t_end` recording what precedes rejections.
pub fn adaptive_diagnostics(r: &Resolved, label: &str, t_end: f64) -> Result<AdaptiveDiagnostics> {
    let mut r = r.clone();
    r.scene.output.t_end_s = t_end;
    let mut sim = Simulation::new(&r)?;
    sim.rebuild()?;
    let n = r.n;
    let mut d = AdaptiveDiagnostics {
        label: label.to_string(),
        rtol: r.scene.solver.rtol,
        t_end_s: t_end,
        ..Default::default()
    };
    let (mut before, mut after) = (Vec::new(), Vec::new());
    let (mut hk, mut hs) = (Vec::new(), Vec::new());
    let mut hist = std::collections::BTreeMap::<i64, u64>::new();
    let (ev0, pat0) = (
        sim.rebuilder().builds + sim.rebuilder().short_builds,
        sim.system().jac_pattern,
    );
    let mut changes = 0u64;
    while sim.t() < t_end {
        let builds = sim.rebuilder().builds + sim.rebuilder().short_builds;
        sim.rebuild_if_stale()?;
        let rebuilt = sim.rebuilder().builds + sim.rebuilder().short_builds != builds;
        let x0 = as_points(&sim.y()[..2 * n]).to_vec();
        regimes(&sim, &x0, &mut before);
        let rej0 = sim.stats().rejected;
        let info = sim.step(t_end)?;
        let rej = sim.stats().rejected - rej0;
        // the positions at the end of the deterministic step (before the
        // noise increment, which the overdamped model adds to positions, the
        // inertial one to velocities) are not kept; the positions after the
        // step differ from them only by the noise of one step
        let x1 = as_points(&sim.y()[..2 * n]).to_vec();
        regimes(&sim, &x1, &mut after);
        let kink = before != after;
        changes += before.iter().zip(&after).filter(|(a, b)| a != b).count() as u64;
        d.accepted += 1;
        d.rejected += rej;
        if kink {
            d.kink_steps += 1;
            d.kink_rejections += rej;
            hk.push(info.h);
        } else {
            hs.push(info.h);
        }
        if rebuilt {
            d.rebuild_steps += 1;
            d.rebuild_rejections += rej;
        }
        *hist
            .entry((info.h.log10() * 5.0).floor() as i64)
            .or_default() += 1;
    }
    d.h_hist = hist
        .into_iter()
        .map(|(b, c)| (10f64.powf(b as f64 / 5.0), c))
        .collect();
    let mut all: Vec<f64> = hk.iter().chain(&hs).copied().collect();
    d.h_median_s = median(&mut all);
    d.h_median_kink_s = median(&mut hk);
    d.h_median_smooth_s = median(&mut hs);
    d.regime_changes_per_step = changes as f64 / d.accepted.max(1) as f64;
    d.rebuild_events = sim.rebuilder().builds + sim.rebuilder().short_builds - ev0;
    d.pattern_changes = sim.system().jac_pattern - pat0;
    Ok(d)
}
