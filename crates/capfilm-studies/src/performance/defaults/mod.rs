//! `capfilm study performance --defaults`: issue 11, item 4's condition on
//! the default settings. Every adaptive method with its default settings
//! (`--set solver.method=M` and nothing else, on the default overdamped
//! model and on the inertial one) on the paper scene to 10 µs, interleaved
//! seed by seed with the paper's scheme (`capfilm::scene::PAPER_SCHEME`),
//! and whether it is slower. A method held at its explicit stability limit
//! (dopri5 / dop853 on the inertial model) may be, if the run says so in
//! one line (`capfilm::setup::advisories`); every other one must not be.
//! Speed-ups are ratios of median wall times.
//!
//! Writes `DEFAULTS.md` (from `DEFAULTS.md.j2`, docs/DESIGN.md §13) and
//! `defaults.json` into the study directory.

use crate::performance::load::load_average as load3;
use crate::StudyOptions;
use capfilm::ensemble::median;
use capfilm::error::{Error, Result};
use capfilm::run;
use capfilm::scene::{paper_scheme_with, Resolved, Scene, DEFAULT_SCENE};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// DEFAULTS.md's template.
pub const TEMPLATE: &str = include_str!("DEFAULTS.md.j2");
/// Seeds per configuration (full study and `--quick`): one, because the
/// ratios that decide are far from 1 (DEFAULTS.md) and the slowest
/// configuration that runs to the end (rosenbrock on the inertial model)
/// takes more than 10× the paper's scheme (12× at stop 17; 20× and 16× in two runs at stop 23).
pub const SEEDS: u64 = 1;
/// Each run first goes to this fraction of the end time; when that alone
/// takes longer than the paper's scheme to the end, the method is slower
/// and the run stops there.
pub const PROBE_FRACTION: f64 = 0.1;
/// The adaptive methods (their scene names), each on both models where it
/// takes them (multirate: overdamped only).
pub const ADAPTIVE: [&str; 6] = [
    "multirate",
    "rosenbrock",
    "ros3p",
    "rodas4",
    "dopri5",
    "dop853",
];

/// A configuration: label, model, method, overrides.
#[derive(Clone, Debug, Serialize)]
pub struct ConfigDef {
    pub label: String,
    pub model: String,
    pub method: String,
    pub sets: Vec<String>,
}

/// The paper's scheme first, then every adaptive method on each model.
pub fn configs() -> Vec<ConfigDef> {
    let mut v = vec![ConfigDef {
        label: "the paper's scheme (verlet, dt = 1e-10 s, inertial)".into(),
        model: "inertial".into(),
        method: "verlet".into(),
        sets: paper_scheme_with(&[]),
    }];
    for model in ["overdamped", "inertial"] {
        for m in ADAPTIVE {
            if m == "multirate" && model == "inertial" {
                continue;
            }
            let mut sets = vec![format!("solver.method={m}")];
            if model == "inertial" {
                sets.push("dynamics.model=inertial".into());
            }
            v.push(ConfigDef {
                label: format!("{m}, {model}, default settings"),
                model: model.into(),
                method: m.into(),
                sets,
            });
        }
    }
    v
}

/// One run.
#[derive(Clone, Debug, Serialize)]
pub struct Run {
    pub config: String,
    pub seed: u64,
    /// Wall time to `t_s`.
    pub wall_s: Option<f64>,
    /// The time the run reached: the end time, or [`PROBE_FRACTION`] of it
    /// when that alone took longer than the paper's scheme to the end (a
    /// lower bound of the wall time to the end, so the method is slower).
    pub t_s: f64,
    pub error: Option<String>,
    pub steps: u64,
    pub iof: f64,
    pub nbl: f64,
    /// The resolved `solver.rtol` (NaN when the scene did not resolve).
    pub rtol: f64,
    /// The advice lines the run printed (`capfilm::setup::advisories`).
    pub advice: Vec<String>,
}

/// A configuration over its seeds.
#[derive(Clone, Debug, Serialize)]
pub struct Config {
    pub label: String,
    pub sets: Vec<String>,
    pub rtol: f64,
    pub seeds_done: usize,
    /// Median wall time over the seeds, to the end time (`stopped_early`
    /// false) or to the probe time (true: a lower bound of it).
    pub median_wall_s: f64,
    /// Some seed stopped at the probe time, already slower there.
    pub stopped_early: bool,
    /// The paper's scheme's median wall over this one's (an upper bound
    /// when `stopped_early`).
    pub speedup_vs_paper: f64,
    /// It printed that it is held at its stability limit.
    pub pinned_advice: bool,
    /// Not slower than the paper's scheme, or pinned and saying so.
    pub ok: bool,
    pub advice: Vec<String>,
}

#[derive(Clone, Debug, Serialize)]
pub struct DefaultsResult {
    pub n: usize,
    pub t_end_s: f64,
    pub probe_fraction: f64,
    /// The default list skin (`neighbors.skin_fraction`, in R_min) and the
    /// multirate refined share (`solver.refine_fraction`) of the runs.
    pub skin_fraction: f64,
    pub refine_fraction: f64,
    pub seeds: u64,
    pub runs: Vec<Run>,
    pub configs: Vec<Config>,
    pub all_ok: bool,
    pub wall_s: f64,
    pub load_average_before: String,
    pub load_average_after: String,
    pub quick: bool,
}

/// The embedded default scene with `common`, the configuration's overrides
/// and the seed.
fn scene(c: &ConfigDef, common: &[String], seed: u64) -> Result<Resolved> {
    let mut sets = c.sets.clone();
    sets.extend(common.iter().cloned());
    sets.push(format!("seed={seed}"));
    Scene::from_toml_with_sets(DEFAULT_SCENE, "the embedded default scene", &sets)?.resolve()
}

/// One run of `c`, to the end time unless the probe to [`PROBE_FRACTION`]
/// of it already took longer than `budget_s` (no probe when the budget is
/// unbounded: the reference).
fn one(
    c: &ConfigDef,
    common: &[String],
    seed: u64,
    t_end: f64,
    budget_s: f64,
    scratch: &Path,
) -> Run {
    let mut out = Run {
        config: c.label.clone(),
        seed,
        wall_s: None,
        t_s: t_end,
        error: None,
        steps: 0,
        iof: f64::NAN,
        nbl: f64::NAN,
        rtol: f64::NAN,
        advice: Vec::new(),
    };
    let dir = scratch.join(format!(
        "{}-seed{seed}",
        c.label.replace([' ', ',', '=', '\'', '(', ')'], "_")
    ));
    let res = scene(c, common, seed).and_then(|r| {
        out.rtol = r.scene.solver.rtol;
        let advice = capfilm::setup::advisories(&r);
        if budget_s.is_finite() {
            let mut probe = r.clone();
            probe.scene.output.t_end_s = PROBE_FRACTION * t_end;
            probe.scene.output.interval_s = probe
                .scene
                .output
                .interval_s
                .min(probe.scene.output.t_end_s);
            let start = Instant::now();
            let rep = run::run(&probe, &dir, &mut |_| {})?;
            let wall = start.elapsed().as_secs_f64();
            if wall > budget_s {
                return Ok((wall, probe.scene.output.t_end_s, rep, advice));
            }
            let _ = std::fs::remove_dir_all(&dir);
        }
        let start = Instant::now();
        let rep = run::run(&r, &dir, &mut |_| {})?;
        Ok((start.elapsed().as_secs_f64(), t_end, rep, advice))
    });
    match res {
        Ok((wall, t, rep, advice)) => {
            out.wall_s = Some(wall);
            out.t_s = t;
            out.steps = rep.summary["steps"].as_u64().unwrap_or(0);
            out.iof = rep.final_structure.iof;
            out.nbl = rep.final_structure.nbl;
            out.advice = advice;
        }
        Err(e) => out.error = Some(e.to_string()),
    }
    let _ = std::fs::remove_dir_all(&dir);
    out
}

/// Run the comparison into `out`; returns its typed result.
pub fn measure(out: &Path, opts: &StudyOptions) -> Result<DefaultsResult> {
    let started = Instant::now();
    let load_before = load3();
    let seeds = SEEDS;
    let (n, t_end, mut common, scratch) =
        crate::performance::targets::side_by_side(out, opts, "defaults")?;
    common.insert(0, format!("particles.count={n}"));
    let cfgs = configs();
    let mut runs = Vec::new();
    for seed in 1..=seeds {
        // the paper's scheme of this seed sets the budget of the others
        let mut budget = f64::INFINITY;
        for (k, c) in cfgs.iter().enumerate() {
            let r = one(c, &common, seed, t_end, budget, &scratch);
            if k == 0 {
                budget = r.wall_s.unwrap_or(f64::INFINITY);
            }
            eprintln!(
                "study performance --defaults: {} seed {seed}: {} s to {:e} s, {} steps{}",
                c.label,
                r.wall_s.map_or("failed".into(), |w| format!("{w:.2}")),
                r.t_s,
                r.steps,
                r.error
                    .as_deref()
                    .map_or(String::new(), |e| format!(" ({e})"))
            );
            runs.push(r);
        }
    }
    let med_wall = |label: &str| {
        let mut w: Vec<f64> = runs
            .iter()
            .filter(|r| r.config == label)
            .filter_map(|r| r.wall_s)
            .collect();
        if w.is_empty() {
            f64::NAN
        } else {
            median(&mut w)
        }
    };
    let paper_wall = med_wall(&cfgs[0].label);
    let configs_out: Vec<Config> = cfgs
        .iter()
        .map(|c| {
            let done: Vec<&Run> = runs
                .iter()
                .filter(|r| r.config == c.label && r.wall_s.is_some())
                .collect();
            let wall = med_wall(&c.label);
            let stopped = done.iter().any(|r| r.t_s < t_end);
            let speedup = paper_wall / wall;
            let advice = done.first().map(|r| r.advice.clone()).unwrap_or_default();
            let rtol = done.first().map_or(f64::NAN, |r| r.rtol);
            let pinned = advice
                .iter()
                .any(|a| a.contains(capfilm::setup::PINNED_ADVICE));
            Config {
                label: c.label.clone(),
                sets: c.sets.clone(),
                rtol,
                seeds_done: done.len(),
                median_wall_s: wall,
                stopped_early: stopped,
                speedup_vs_paper: speedup,
                pinned_advice: pinned,
                ok: done.len() as u64 == seeds && ((speedup >= 1.0 && !stopped) || pinned),
                advice,
            }
        })
        .collect();
    let res = DefaultsResult {
        n,
        t_end_s: t_end,
        probe_fraction: PROBE_FRACTION,
        skin_fraction: capfilm::scene::NeighborsSpec::default().skin_fraction,
        refine_fraction: capfilm::scene::SolverSpec::default().refine_fraction,
        seeds,
        all_ok: configs_out.iter().skip(1).all(|c| c.ok),
        runs,
        configs: configs_out,
        wall_s: started.elapsed().as_secs_f64(),
        load_average_before: load_before,
        load_average_after: load3(),
        quick: opts.quick,
    };
    crate::performance::targets::write_side_by_side(out, "defaults", TEMPLATE, &res, &scratch)?;
    Ok(res)
}

/// The study's figures as JSON (the CLI prints them).
pub fn run(out: &Path, opts: &StudyOptions) -> Result<serde_json::Value> {
    let r = measure(out, opts)?;
    serde_json::to_value(&r).map_err(|e| Error::Input(format!("defaults: {e}")))
}
