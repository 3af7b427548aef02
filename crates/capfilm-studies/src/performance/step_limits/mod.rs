//! `capfilm study performance --step-limits`: what limits the accepted step
//! of the adaptive method in each phase of a film's evolution (issue 11,
//! item 1), and what each candidate remedy buys there (item 3).
//!
//! One run of the reproduction protocol (`reproduce::PROTOCOL`: overdamped,
//! ROS34PW2, rtol 1e-2) on mono 100 nm, seed 1, with the default screening,
//! is taken to the start of each phase ([`PHASES`]); the states there are
//! kept. From each state every variant ([`variants`]: the protocol itself,
//! without Brownian motion, with the filtered error estimate, with the
//! short-range Jacobian, with both, with a doubled neighbour skin, the
//! multirate prototype with the short-range Jacobian and a 4× skin) steps one
//! window with every attempt recorded (`Solver::record_attempts`). Per
//! accepted step the study records the particle whose weighted error
//! decided the error norm (the worst component), its contacts at the step's
//! start, how many particles moved faster than it over the step, and
//! whether the neighbour lists were rebuilt just before the step.
//!
//! Writes `STEP_LIMITS.md` (from `STEP_LIMITS.md.j2` and the typed
//! [`StepLimitsResult`], docs/DESIGN.md §13), `step_limits.json` and
//! `step_limits.csv` into the study directory (default
//! `validation/performance/`). Wall times are of this process, one window
//! after another, on a shared machine: compare them within a phase only.

pub mod result;

use crate::performance::load::load_average as load3;
use crate::StudyOptions;
pub use result::{PhaseResult, StepLimitsResult, VariantResult};

use crate::reproduce::{scene_for, ReproduceOptions, SYSTEMS};
use capfilm::ensemble::median;
use capfilm::error::{Error, Result};
use capfilm::neighbors::pairlist::SHORT;
use capfilm::output::atomic::write_atomic;
use capfilm::scene::Resolved;
use capfilm::simulation::Simulation;
use capfilm::system::as_points;
use std::path::Path;
use std::time::Instant;

/// STEP_LIMITS.md's template.
pub const TEMPLATE: &str = include_str!("STEP_LIMITS.md.j2");
/// The one-line headline.
pub const HEADLINE: &str = include_str!("headline.txt.j2");

/// Phase starts and window lengths (s) of the full study: the phases of
/// issue 11 (0–1 µs, 1–10 µs, 10–100 µs, up to 1 ms), each sampled by one
/// window at its start, and the last one also at 500 µs, in the aggregated
/// film (since stop 22; the protocol run to all five starts took 820 s here).
pub const PHASES: [(f64, f64); 5] = [
    (0.0, 1e-6),
    (1e-6, 1e-6),
    (1e-5, 2e-6),
    (1e-4, 3e-6),
    (5e-4, 5e-6),
];
/// The same for `--quick` (200 particles).
pub const QUICK_PHASES: [(f64, f64); 2] = [(0.0, 1e-7), (1e-7, 1e-7)];
/// Particles of `--quick`.
pub const QUICK_N: usize = 200;
/// The system and seed.
pub const SYSTEM: &str = "mono-100nm";
pub const SEED: u64 = 1;
/// A particle is "fast" when it is among this fraction of the fastest over a step.
pub const FAST_FRACTION: f64 = 0.05;

/// The variants: (label, `--set` overrides on top of the protocol).
pub fn variants() -> Vec<(&'static str, Vec<&'static str>)> {
    vec![
        ("protocol", vec![]),
        ("no Brownian", vec!["brownian.enabled=false"]),
        (
            "filtered estimate",
            vec!["solver.error_estimate=\"filtered\""],
        ),
        ("short-range W", vec!["solver.jacobian=\"short-range\""]),
        (
            "short-range W + filtered",
            vec![
                "solver.jacobian=\"short-range\"",
                "solver.error_estimate=\"filtered\"",
            ],
        ),
        (
            "2x skin",
            vec![
                "neighbors.displacement_fraction=0.5",
                "neighbors.skin_fraction=0.4",
            ],
        ),
        (
            "multirate, short-range W, skin 0.8 R",
            vec![
                "solver.method=\"multirate\"",
                "solver.jacobian=\"short-range\"",
                "neighbors.skin_fraction=0.8",
                // the refined share this row was made with (stops 21-26)
                "solver.refine_fraction=0.02",
            ],
        ),
        (
            "multirate, stops 29-31's default (stiff short-range W, skin 1.6 R, 10 % refined, rtol 1e-2)",
            vec![
                "solver.method=\"multirate\"",
                "solver.jacobian=\"stiff-short-range\"",
                "neighbors.skin_fraction=1.6",
                "solver.refine_fraction=0.1",
            ],
        ),
        (
            "multirate, the default (stiff short-range W, skin 1.6 R, 10 % refined, rtol 3e-2)",
            vec![
                "solver.method=\"multirate\"",
                "solver.jacobian=\"stiff-short-range\"",
                "neighbors.skin_fraction=1.6",
                "solver.refine_fraction=0.1",
                DEFAULT_RTOL_SET,
            ],
        ),
    ]
}

/// The default's tolerance over the protocol's (`capfilm::setup::DEFAULT_RTOL`).
pub const DEFAULT_RTOL_SET: &str = "solver.rtol=3e-2";

fn progress(msg: &str) {
    eprintln!("study performance --step-limits: {msg}");
}

fn scene(opts: &StudyOptions, extra: &[&str], t_end: f64) -> Result<Resolved> {
    let sys = SYSTEMS
        .iter()
        .find(|d| d.name == SYSTEM)
        .ok_or_else(|| Error::Input(format!("no system {SYSTEM}")))?;
    let mut sets: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
    sets.extend(opts.sets.iter().cloned());
    let rep = ReproduceOptions {
        figures: vec![],
        systems: vec![SYSTEM.to_string()],
        seeds: 1,
        out: std::path::PathBuf::new(),
        sets,
        particles: opts.quick.then_some(QUICK_N),
        t_end_s: Some(t_end),
        ..Default::default()
    };
    scene_for(sys, SEED, &rep)
}

/// Contacts (overlapping short-range pairs) of each particle at `x`.
fn contacts(sim: &Simulation, x: &[[f64; 2]]) -> Vec<u32> {
    let sys = sim.system();
    let p = &sys.particles;
    let mut c = vec![0u32; x.len()];
    for (k, &[i, j]) in sys.pairs.pairs.iter().enumerate() {
        if sys.pairs.flags[k] & SHORT == 0 {
            continue;
        }
        let (i, j) = (i as usize, j as usize);
        let d = sys.bbox.delta(x[i], x[j]);
        if d[0].hypot(d[1]) < p.radius[i] + p.radius[j] {
            c[i] += 1;
            c[j] += 1;
        }
    }
    c
}

/// Step `r` from (t0, y0) for `window` seconds, recording every attempt.
fn window(r: &Resolved, t0: f64, y0: &[f64], len: f64, label: &str) -> Result<VariantResult> {
    let mut sim = Simulation::with_state(r, t0, y0.to_vec())?;
    sim.rebuild()?;
    let n = r.n;
    let t_end = t0 + len;
    sim.solver_mut().record_attempts(true);
    let start = Instant::now();
    let (mut hs, mut med_speed, mut p99_speed, mut max_speed) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut worst_faster, mut worst_speed) = (Vec::new(), Vec::new());
    let (mut rebuild_steps, mut worst_in_contact, mut worst_fast, mut worst_known) =
        (0u64, 0u64, 0u64, 0u64);
    let mut rejected_after_rebuild = 0u64;
    let mut rejected = 0u64;
    let b0 = sim.rebuilder().builds + sim.rebuilder().short_builds;
    while sim.t() < t_end {
        let before = sim.rebuilder().builds + sim.rebuilder().short_builds;
        sim.rebuild_if_stale()?;
        let rebuilt = sim.rebuilder().builds + sim.rebuilder().short_builds != before;
        let x0 = as_points(&sim.y()[..2 * n]).to_vec();
        let c = contacts(&sim, &x0);
        let info = sim.step(t_end)?;
        let attempts = sim.solver_mut().take_attempts();
        let rej = attempts.iter().filter(|a| !a.accepted).count() as u64;
        rejected += rej;
        if rebuilt {
            rebuild_steps += 1;
            rejected_after_rebuild += rej;
        }
        hs.push(info.h);
        let x1 = as_points(&sim.y()[..2 * n]);
        let mut sp: Vec<f64> = (0..n)
            .map(|i| (x1[i][0] - x0[i][0]).hypot(x1[i][1] - x0[i][1]) / info.h)
            .collect();
        let worst = attempts
            .iter()
            .rev()
            .find(|a| a.accepted)
            .and_then(|a| a.worst);
        if let Some(q) = worst.filter(|&q| q < 2 * n) {
            let i = q / 2;
            let v = sp[i];
            let faster = sp.iter().filter(|&&s| s > v).count() as f64 / n as f64;
            worst_known += 1;
            worst_faster.push(faster);
            worst_speed.push(v);
            if c[i] > 0 {
                worst_in_contact += 1;
            }
            if faster < FAST_FRACTION {
                worst_fast += 1;
            }
        }
        sp.sort_by(f64::total_cmp);
        med_speed.push(sp[n / 2]);
        p99_speed.push(sp[(n * 99 / 100).min(n - 1)]);
        max_speed.push(sp[n - 1]);
    }
    let wall = start.elapsed().as_secs_f64();
    let st = sim.stats();
    let accepted = hs.len() as u64;
    let frac = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    Ok(VariantResult {
        label: label.to_string(),
        wall_s: wall,
        accepted,
        rejected,
        rejected_fraction: frac(rejected, accepted + rejected),
        h_median_s: median(&mut hs.clone()),
        h_mean_s: len / accepted.max(1) as f64,
        h_max_s: hs.iter().cloned().fold(0.0, f64::max),
        f_evals: st.f_evals,
        factorizations: st.factorizations,
        rebuild_events: sim.rebuilder().builds + sim.rebuilder().short_builds - b0,
        rebuild_step_fraction: frac(rebuild_steps, accepted),
        rejected_after_rebuild_fraction: frac(rejected_after_rebuild, rejected),
        speed_median_m_s: median(&mut med_speed),
        speed_p99_m_s: median(&mut p99_speed),
        speed_max_m_s: median(&mut max_speed),
        worst_speed_m_s: median(&mut worst_speed),
        worst_faster_fraction: median(&mut worst_faster),
        worst_fast_fraction: frac(worst_fast, worst_known),
        worst_in_contact_fraction: frac(worst_in_contact, worst_known),
        us_per_accepted_step: 1e6 * wall / accepted.max(1) as f64,
    })
}

/// Run the study into `out`; returns its typed result.
pub fn measure(out: &Path, opts: &StudyOptions) -> Result<StepLimitsResult> {
    let started = Instant::now();
    let load_before = load3();
    let phases: Vec<(f64, f64)> = if opts.quick {
        QUICK_PHASES.to_vec()
    } else {
        PHASES.to_vec()
    };
    let t_last = phases.iter().map(|p| p.0).fold(0.0, f64::max);
    let t_end_all = phases.iter().map(|p| p.0 + p.1).fold(0.0, f64::max);
    // the states at the phase starts, from one protocol run
    let base = scene(opts, &[], t_end_all)?;
    let mut sim = Simulation::new(&base)?;
    sim.rebuild()?;
    let mut states = Vec::new();
    for &(t0, _) in &phases {
        if t0 > sim.t() {
            progress(&format!("protocol run to t = {t0:e} s"));
            sim.advance_to(t0)?;
        }
        states.push((sim.t(), sim.y().to_vec()));
    }
    let approach_wall_s = started.elapsed().as_secs_f64();
    drop(sim);
    let mut res_phases = Vec::new();
    for (&(t0, len), (t_state, y)) in phases.iter().zip(&states) {
        let mut vs = Vec::new();
        for (label, sets) in variants() {
            progress(&format!("phase from {t0:e} s: {label}"));
            let r = scene(opts, &sets, t_end_all.max(t_last + len))?;
            vs.push(window(&r, *t_state, y, len, label)?);
        }
        res_phases.push(PhaseResult {
            t_start_s: t0,
            window_s: len,
            variants: vs,
        });
    }
    let mut res = StepLimitsResult {
        system: SYSTEM.to_string(),
        seed: SEED,
        n: base.n,
        protocol: crate::reproduce::PROTOCOL
            .iter()
            .map(|s| s.to_string())
            .collect(),
        screening: serde_json::to_value(base.scene.capillary.screening)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
        fast_fraction: FAST_FRACTION,
        phases: res_phases,
        approach_wall_s,
        wall_s: started.elapsed().as_secs_f64(),
        load_average_before: load_before,
        load_average_after: load3(),
        quick: opts.quick,
        headline: String::new(),
    };
    res.headline = crate::template::render("headline.txt.j2", HEADLINE, &res)?
        .trim()
        .to_string();
    std::fs::create_dir_all(out).map_err(|e| Error::io("create the output directory", out, e))?;
    let json = serde_json::to_string_pretty(&res)
        .map_err(|e| Error::Input(format!("step_limits.json: {e}")))?;
    write_atomic(&out.join("step_limits.json"), json.as_bytes())?;
    write_atomic(&out.join("step_limits.csv"), res.csv().as_bytes())?;
    let md = crate::template::render("STEP_LIMITS.md.j2", TEMPLATE, &res)?;
    write_atomic(&out.join("STEP_LIMITS.md"), md.as_bytes())?;
    Ok(res)
}

/// The study's headline figures as JSON (the CLI prints them).
pub fn run(out: &Path, opts: &StudyOptions) -> Result<serde_json::Value> {
    let r = measure(out, opts)?;
    serde_json::to_value(&r).map_err(|e| Error::Input(format!("step limits: {e}")))
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_default_row_runs_at_the_default_tolerance() {
        let rtol = capfilm::setup::DEFAULT_RTOL;
        assert_eq!(super::DEFAULT_RTOL_SET, format!("solver.rtol={rtol:e}"));
        let (label, sets) = super::variants().pop().unwrap();
        assert!(label.contains("the default (") && label.contains(&format!("rtol {rtol:e}")));
        assert!(sets.contains(&super::DEFAULT_RTOL_SET));
    }
}
