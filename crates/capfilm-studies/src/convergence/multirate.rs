//! The multirate part of `capfilm study convergence`: the order of
//! `solver.method = "multirate"` (docs/DESIGN.md §17) on a problem where it
//! really refines, against plain ROS34PW2 (its macro and inner scheme).
//!
//! Problem: a small overdamped many-particle scene (the default scene with
//! `particles.count` particles, Brownian motion off, the pair graph of t = 0
//! frozen as in the work–precision study's `many`), error = RMS over
//! particles of the position difference at T against a tight ROS34PW2 run
//! (cross-checked with dop853), divided by the mean radius. The two-particle problems of the adaptive
//! part do not exercise the multirate strategy: with four unknowns any
//! refined set (an unknown and its coupled neighbours) exceeds
//! `REFINE_MAX`, so every macro step is a plain ROS34PW2 step.
//!
//! Besides error and f-evaluations, each point counts the macro steps that
//! refined (the solver's `refined_unknowns` counter grew during the step),
//! the inner steps and the refined unknowns (`Solver::details`).

use crate::convergence::deterministic::{fit_asymptotic, Fit};
use crate::convergence::limits::{
    MR_CHECK_RTOL, MR_ERROR_FLOOR, MR_REFERENCE_RTOL, N_FIT_ADAPTIVE,
};
use crate::work_precision::limits::MANY_THRESHOLD;
use crate::work_precision::problems::{rms_diff, with_method};
use capfilm::error::{Error, Result};
use capfilm::scene::{Method, Resolved, Scene};
use capfilm::simulation::Simulation;
use capfilm::system::SimBox;

/// The multirate test problem: an overdamped many-particle scene.
#[derive(Clone, Debug)]
pub struct MrProblem {
    pub name: String,
    pub r: Resolved,
    pub y0: Vec<f64>,
    pub t: f64,
    pub n: usize,
    pub x_ref: Vec<[f64; 2]>,
    pub mean_radius: f64,
    pub bbox: SimBox,
    pub reference: String,
    /// RMS difference / mean radius between the reference and the cross-check.
    pub reference_check: f64,
}

/// The `--set`s of the problem: `n` particles, overdamped, Brownian off.
pub fn problem_sets(n: usize, t: f64) -> Vec<String> {
    // on the list settings it was made with (`capfilm::scene::PAPER_SCHEME`)
    capfilm::scene::paper_scheme_with(&[
        format!("particles.count={n}"),
        "dynamics.model=overdamped".into(),
        "brownian.enabled=false".into(),
        format!("output.t_end_s={t:e}"),
        "name=\"convergence-multirate\"".into(),
    ])
}

/// Particles and end time of the quick and the full variant.
pub fn size(quick: bool) -> (usize, f64) {
    if quick {
        (60, 1e-7)
    } else {
        (150, 2e-7)
    }
}

/// The tolerances of the multirate sweeps (loosest first).
pub fn rtols(quick: bool) -> Vec<f64> {
    let (a, b) = if quick { (3, 8) } else { (3, 9) };
    (a..=b).map(|k| 10f64.powi(-k)).collect()
}

/// One run: final positions, counters, and the macro steps that refined.
#[derive(Clone, Debug, Default)]
pub struct MrRun {
    pub x: Vec<[f64; 2]>,
    pub f_evals: u64,
    pub partial_f_evals: u64,
    pub accepted: u64,
    /// Rejected attempts, macro and inner (the solver's counter).
    pub rejected: u64,
    /// Rejected macro steps alone (multirate: the solver's `rejected_macro`
    /// detail, the sum of its non-finite, too-many-refined, slow- and
    /// fast-displacement rejections; a single-rate method: all its
    /// rejections).
    pub macro_rejected: u64,
    /// Accepted macro steps whose refined set was not empty.
    pub refined_steps: u64,
    pub inner_steps: u64,
    pub refined_unknowns: u64,
    pub builds: u64,
}

fn detail(d: &[(&'static str, f64)], key: &str) -> f64 {
    d.iter().find(|(k, _)| *k == key).map_or(0.0, |(_, v)| *v)
}

/// Run `m` at `rtol` on `p`'s scene from its initial state to T.
fn run(r: &Resolved, y0: &[f64], t: f64, m: Method, rtol: f64) -> Result<MrRun> {
    let r = with_method(r, m, rtol);
    let mut sim = Simulation::with_state(&r, 0.0, y0.to_vec())?;
    sim.disable_noise();
    // the work-precision `many` problem's threshold, which freezes the pair
    // graph of t = 0 (checked: the reference run builds the lists once)
    sim.rebuilder_mut().threshold = MANY_THRESHOLD;
    sim.rebuild()?;
    let mut refined_steps = 0;
    let mut last = 0.0;
    while sim.t() < t {
        sim.step(t)?;
        let now = detail(&sim.solver().details(), "refined_unknowns");
        if now > last {
            refined_steps += 1;
        }
        last = now;
    }
    let d = sim.solver().details();
    let st = sim.stats();
    Ok(MrRun {
        x: sim.positions().to_vec(),
        f_evals: st.f_evals,
        partial_f_evals: detail(&d, "partial_f_evals") as u64,
        accepted: st.accepted,
        rejected: st.rejected,
        // a single-rate method's steps are all macro steps
        macro_rejected: if m == Method::Multirate {
            detail(&d, "rejected_macro") as u64
        } else {
            st.rejected
        },
        refined_steps,
        inner_steps: detail(&d, "inner_steps") as u64,
        refined_unknowns: last as u64,
        builds: sim.rebuilder().builds,
    })
}

/// The problem of the quick or full variant, with its reference (ROS34PW2
/// at `MR_REFERENCE_RTOL`, cross-checked with dop853 at `MR_CHECK_RTOL`;
/// Rodas4 is no reference here: at rtol 1e-12 it takes 632 000 steps on
/// the quick problem, against ROS34PW2's 51 000 and dop853's 1 400).
pub fn problem(quick: bool, sets: &[String]) -> Result<MrProblem> {
    let (n, t) = size(quick);
    let mut all = problem_sets(n, t);
    all.extend(sets.iter().cloned());
    let r = Scene::from_toml_with_sets(capfilm::scene::DEFAULT_SCENE, "the default scene", &all)?
        .resolve()?;
    let y0 = capfilm::setup::initial_state(&r)?;
    let mean_radius = r.radii.iter().sum::<f64>() / r.n as f64;
    let bbox = SimBox::new(r.side, r.scene.bbox.boundary);
    let reference = run(&r, &y0, t, Method::Ros34pw2, MR_REFERENCE_RTOL)?;
    if reference.builds != 1 {
        return Err(Error::Input(format!(
            "convergence multirate problem: the pair graph was rebuilt {} times; lower T",
            reference.builds - 1
        )));
    }
    let check = run(&r, &y0, t, Method::Dop853, MR_CHECK_RTOL)?;
    let diff = rms_diff(&reference.x, &check.x, &bbox) / mean_radius;
    Ok(MrProblem {
        name: format!("overdamped, {n} particles"),
        reference_check: diff,
        reference: format!(
            "ros34pw2 at rtol {MR_REFERENCE_RTOL:.0e} (dop853 at rtol {MR_CHECK_RTOL:.0e} differs by {diff:.1e})"
        ),
        r,
        y0,
        t,
        n,
        x_ref: reference.x,
        mean_radius,
        bbox,
    })
}

/// One point of a sweep.
#[derive(Clone, Debug)]
pub struct MrPoint {
    pub rtol: f64,
    /// RMS position error at T / mean radius.
    pub err: f64,
    pub run: MrRun,
}

/// A sweep of one method over the tolerances.
#[derive(Clone, Debug)]
pub struct MrSweep {
    pub method: Method,
    pub points: Vec<MrPoint>,
    /// Slope of err against rtol (tolerance proportionality: 1).
    pub fit: Fit,
    /// Slope of err against f-evals (theory −3).
    pub fit_work: Fit,
}

/// Sweep `m` over `rtols` on `p`; fits over the `N_FIT_ADAPTIVE` tightest
/// points whose error is above `MR_ERROR_FLOOR`.
pub fn sweep(p: &MrProblem, m: Method, rtols: &[f64]) -> Result<MrSweep> {
    let mut points = Vec::new();
    for &rtol in rtols {
        let run = run(&p.r, &p.y0, p.t, m, rtol)?;
        let err = rms_diff(&run.x, &p.x_ref, &p.bbox) / p.mean_radius;
        points.push(MrPoint { rtol, err, run });
    }
    let pts: Vec<(f64, f64)> = points.iter().map(|q| (q.rtol, q.err)).collect();
    let fit = fit_asymptotic(&pts, MR_ERROR_FLOOR, N_FIT_ADAPTIVE);
    let work: Vec<(f64, f64)> = points
        .iter()
        .map(|q| (q.run.f_evals as f64, q.err))
        .collect();
    let fit_work = fit_asymptotic(&work, MR_ERROR_FLOOR, N_FIT_ADAPTIVE);
    Ok(MrSweep {
        method: m,
        points,
        fit,
        fit_work,
    })
}

/// The methods compared on the problem: the multirate scheme and its
/// single-rate scheme.
pub const METHODS: [Method; 2] = [Method::Multirate, Method::Ros34pw2];

/// Everything the multirate part measured.
#[derive(Clone, Debug)]
pub struct MrResults {
    pub problem: MrProblem,
    pub sweeps: Vec<MrSweep>,
}

/// Build the problem and sweep both methods.
pub fn measure(quick: bool, sets: &[String]) -> Result<MrResults> {
    let problem = problem(quick, sets)?;
    let sweeps = METHODS
        .iter()
        .map(|&m| sweep(&problem, m, &rtols(quick)))
        .collect::<Result<Vec<_>>>()?;
    Ok(MrResults { problem, sweeps })
}
