//! The "Against the targets" section of the performance report: fixed-step
//! throughput against the LAMMPS figure, cost per step against its floor,
//! the adaptive/fixed-step ratio and what limits it, the main job's time.

use crate::performance::methods::{AdaptiveDiagnostics, RunResult};
use crate::performance::opt;
use crate::report::{sci, Report};
use std::fmt::Write as _;

/// The floor of one fixed step at N = 2000 measured on this machine before
/// the project (the figures): force loop with 1/L 45 µs + noise
/// 25 µs.
const STEP_FLOOR_US: f64 = 70.0;

fn met(ok: bool) -> &'static str {
    if ok {
        "met"
    } else {
        "**not met**"
    }
}

/// The performance targets against the measured numbers.
pub(super) fn targets(
    rep: &mut Report,
    h: &serde_json::Value,
    reference_runs: &[RunResult],
    ladder: &[RunResult],
    fastest: &RunResult,
    diags: &[AdaptiveDiagnostics],
) {
    rep.section("Against the targets");
    let Some(r1) = reference_runs.first() else {
        return;
    };
    let ref_wall = h["reference"]["wall_s"].as_f64().unwrap_or(f64::NAN);
    let ref_steps = (r1.accepted + r1.rejected).max(1) as f64;
    let us_step = 1e6 * ref_wall / ref_steps;
    let n = h["n"].as_f64().unwrap_or(2000.0);
    // the floor scales with N (both parts are per particle)
    let floor_us = STEP_FLOOR_US * n / 2000.0;
    let x_lammps = h["reference"]["vs_lammps"].as_f64().unwrap_or(f64::NAN);
    let mut t = String::new();
    let _ = writeln!(
        t,
        "- **Fixed-step throughput**: Verlet at the paper's Δt = 1e-10 s runs {} particle-steps/s, \
         {x_lammps:.1}× the LAMMPS figure of 1.9e6 (target ≥ 5×: {}).",
        sci(h["reference"]["particle_steps_per_s"].as_f64().unwrap_or(f64::NAN), 3),
        met(x_lammps >= 5.0)
    );
    let _ = writeln!(
        t,
        "- **Cost per step**: {us_step:.0} µs per step for the whole run (forces, damping split, \
         noise, rebuilds, 100 structure analyses and the files) against the floor of ≈ \
         {floor_us:.0} µs (at N = 2000: force loop 45 µs + noise 25 µs, scaled by N): {:.1}× \
         (target within 3×: {}).",
        us_step / floor_us,
        met(us_step <= 3.0 * floor_us)
    );
    let best = &h["best_adaptive"];
    let b = ladder.iter().find(|r| {
        r.seed == 1
            && Some(r.label.as_str()) == best["label"].as_str()
            && Some(r.value) == best["rtol"].as_f64()
    });
    if let (Some(b), Some(bw)) = (b, b.and_then(|b| b.wall_s)) {
        let ratio = ref_wall / bw;
        let attempts = (b.accepted + b.rejected).max(1) as f64;
        let cost = (bw / attempts) / (ref_wall / ref_steps);
        let per_diag = diags
            .iter()
            .map(|d| format!("{} {:.1}", d.label, d.regime_changes_per_step))
            .collect::<Vec<_>>()
            .join("; ");
        let _ = writeln!(
            t,
            "- **Adaptive against fixed step at matching observables**: the best adaptive run, \
             {} at rtol = {:e}, is {ratio:.2}× faster than Verlet at the paper's Δt (target ≥ 30×: \
             {}). Its median accepted step, {} s, is {:.0}× the paper's Δt, but one attempted \
             step costs {cost:.0}× a Verlet step ({:.1} f-evals per attempt, {} factorisations) \
             and {:.0} % of the attempts are rejected. The steps cannot grow further because the \
             short-range laws have kinks and jumps (contact onset and release, the vdW gap floor, \
             the lubrication range) that the error estimator must resolve; pairs changing regime per \
             accepted step (part f): {per_diag}. The fastest method at matching \
             observables (fixed steps only within their stability margin): {} {} = {:e}, {:.1}× \
             the reference.",
            b.label,
            b.value,
            met(ratio >= 30.0),
            sci(b.h_median_s, 2),
            b.h_median_s / 1e-10,
            b.f_evals as f64 / attempts,
            b.factorizations,
            100.0 * b.rejected as f64 / attempts,
            fastest.label,
            fastest.knob,
            fastest.value,
            ref_wall / fastest.wall_s.unwrap_or(f64::NAN)
        );
    } else {
        let _ = writeln!(
            t,
            "- **Adaptive against fixed step**: no adaptive candidate matched the reference \
             observables within the ladder (target ≥ 30×: **not met**)."
        );
    }
    let faster = if fastest.knob == "dt_s" && fastest.label == "verlet inertial" {
        format!(
            "; `--set solver.dt_s={:e}` gives matching observables in {} s",
            fastest.value,
            opt(fastest.wall_s, 3)
        )
    } else {
        String::new()
    };
    let _ = writeln!(
        t,
        "- **Main job**: `capfilm run` on this scene (Verlet at the paper's Δt) takes {} s of \
         wall time to {} s here under the load above (target for the default scene to 1e-5 s: \
         well under a minute: {}){faster}.",
        sci(ref_wall, 3),
        sci(h["t_end_s"].as_f64().unwrap_or(f64::NAN), 2),
        met(ref_wall < 60.0),
    );
    rep.para(t.trim_end());
}
