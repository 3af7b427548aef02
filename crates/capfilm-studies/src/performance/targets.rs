//! The "Against the targets" section of the performance report: fixed-step
//! throughput against LAMMPS measured side by side in the same run, cost
//! per step against the named floor measured in the same run,
//! the adaptive/fixed-step ratio and what limits it, the main job's time.

use crate::performance::methods::{AdaptiveDiagnostics, RunResult};
use crate::performance::opt;
use crate::report::{sci, Report};
use std::fmt::Write as _;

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
    let lm = &h["lammps"];
    let mut t = String::new();
    match (
        lm["capfilm_vs_lammps_1_1"].as_f64(),
        lm["capfilm_vs_lammps_best"].as_f64(),
    ) {
        (Some(x1), Some(xb)) => {
            let _ = writeln!(
                t,
                "- **Fixed-step throughput against LAMMPS**, side by side in this run (`LAMMPS.md`: {}, N = {}, {} steps, medians of {} interleaved rounds): the paper's scheme runs {x1:.2}× LAMMPS's particle-steps/s at 1 thread / 1 rank each (target ≥ 5×: {}) and {xb:.2}× at each one's best configuration (target: ahead, {}).",
                lm["lammps"].as_str().unwrap_or("LAMMPS"),
                lm["n"],
                lm["steps"],
                lm["rounds"],
                met(x1 >= 5.0),
                met(xb > 1.0)
            );
        }
        _ => {
            let _ = writeln!(
                t,
                "- **Fixed-step throughput against LAMMPS**: not measured, LAMMPS is not installed here ({}); `LAMMPS.md` says how to install it.",
                lm["lammps_missing"].as_str().unwrap_or("it failed")
            );
        }
    }
    let fl = &lm["floor"];
    let _ = writeln!(
        t,
        "- **Cost per step**: the paper step at N = {} (clustered configuration, rebuilds included) costs {:.1} µs against the named floor (`benches/floor.rs`: force pass, damping split, 2N variates with kicks, on the same pairs) of {:.1} µs, measured interleaved in this run: {:.2}× (target ≤ 1.3×: {}). The whole reference run above costs {us_step:.0} µs per step (100 structure analyses and the files included).",
        fl["floor"]["n"],
        fl["paper_us_median"].as_f64().unwrap_or(f64::NAN),
        fl["floor_us_median"].as_f64().unwrap_or(f64::NAN),
        fl["ratio"].as_f64().unwrap_or(f64::NAN),
        met(fl["ratio"].as_f64().is_some_and(|r| r <= 1.3))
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
