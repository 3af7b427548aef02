//! The Markdown report of `capfilm study stability`.

use crate::report::{sci, Report};
use crate::stability::linear as lin;
use crate::stability::measure::{RestingPair, StepTrace};
use crate::stability::{dopri5_x_real, eigenvalue_text, resting_medians, Cell, METHODS, PAPER_DT};
use crate::StudyOptions;
use capfilm::error::Result;
use capfilm::scene::Method;
use std::path::Path;

/// Everything the report shows.
pub struct Inputs<'a> {
    pub pairs: &'a [RestingPair],
    pub cells: &'a [Cell],
    pub paper: &'a RestingPair,
    /// (method, predicted Δt_max, stable at the paper's Δt as measured).
    pub verdicts: &'a [(Method, f64, bool)],
    /// The same pair with lubrication off in overlap (the scene default).
    pub paper_default: &'a RestingPair,
    pub default_verdicts: &'a [(Method, f64, bool)],
    pub dop: &'a StepTrace,
    pub ros: std::result::Result<&'a StepTrace, String>,
    pub rest: (f64, f64),
    pub steps: usize,
    pub rel: f64,
    pub map_s: f64,
    pub total_s: f64,
}

fn pct(x: f64) -> String {
    format!("{:+.2} %", 100.0 * x)
}

/// Write REPORT.md; returns the study's JSON figures.
pub fn write(out: &Path, opts: &StudyOptions, i: &Inputs) -> Result<serde_json::Value> {
    let mut rep = Report::new("Stability study: where each method fails");
    rep.command(&format!(
        "cargo run --release -- study stability{}",
        if opts.quick { " --quick" } else { "" }
    ));
    rep.para(&format!(
        "Two 100 nm particles (ρ = 1250 kg/m³, inertial, Stokes drag) rest in contact at the static balance \
         k_p δ = 2πγQ²/L + A R_ij/(6 d_min²), with lubrication kept on through contact (gap floored at d_min: \
         the stiffest realistic configuration) and the contact dashpot (e = 0.5). Each fixed-step method is run \
         {} steps from a perturbation u0 = 1e-3 δ_eq of the separation (relative velocity −b u0, so the fast mode \
         is excited, plus a small centre-of-mass velocity). A run is **stable** when the state stays finite and \
         in the linear regime (|u| ≤ 100 u0 = 0.1 δ_eq: the overlap stays within 10 % of δ_eq; |w| ≤ 100 × \
         max(|w0|, ω u0)) and the perturbation energy E = a u² + w² + |V_com|² does not grow (its maximum over \
         the last 10 % of the run ≤ 1.5 × its maximum over 40–50 %, or decayed below 1e-12 E0). The largest \
         stable Δt is found by bisection to a relative width of {} (study time {:.0} s, map {:.0} s).",
        i.steps,
        sci(i.rel, 1),
        i.total_s,
        i.map_s
    ));
    rep.section("Linear-stability prediction");
    let soft = i
        .pairs
        .iter()
        .min_by(|a, b| a.k_p.total_cmp(&b.k_p))
        .unwrap_or(i.paper);
    rep.para(&format!(
        "Linearised about the resting contact, the separation u = L − L_eq obeys u'' = −a u − b u' with \
         a = (∂s/∂L)/m_ij (k_p minus the capillary softening 2πγQ²/L², {:.0} % of k_p at k_p = {} N/m) and \
         b = (∂s/∂v_n)/m_ij + ζ/m (dashpot 2β sqrt(m_ij k_p), lubrication 6πμR_ij²/d_min, Stokes drag); the \
         centre-of-mass and tangential modes have (a, b) = (0, ζ/m). The prediction is the largest h with \
         spectral radius ≤ 1 of the method's one-step matrix on this 2×2 system, minimised over both modes: \
         for Euler, Heun and RK4, M = R(hJ) with the stability polynomial R (|R(hλ)| ≤ 1 for both eigenvalues \
         λ of J; real intervals 2, 2 and 2.785); for `verlet-explicit` (forces at (x_{{n+1}}, v_{{n+1/2}})), \
         M = [[1 − h²a, h(1 − hb)], [−ha, 1 − hb]] on (u_n, v_{{n−1/2}}), i.e. h²a + 2hb ≤ 4 (2/ω undamped, \
         ≈ 2/b when damping dominates); for `verlet` (damping split off and integrated exactly, Shardlow), \
         M = D V D with D = diag(1, e^{{−bh/2}}), stable iff h ≤ 2/ω, ω = sqrt(a), whatever the damping. The map starts at k_p = {} N/m: below 2πγ sin²φ = 0.113 N/m (plus the van der \
         Waals share) no resting contact exists, since k_p δ(2R − δ) ≤ k_p R² stays below 2πγQ² and the 1/L \
         attraction beats the spring at every overlap (k_p = 0.1 N/m collapses).",
        100.0 * (1.0 - soft.stiffness / soft.k_p),
        soft.k_p,
        soft.k_p
    ));
    let mut rows = Vec::new();
    for rp in i.pairs {
        let mut row = vec![
            format!("{}", rp.k_p),
            format!("{}", rp.d_min * 1e9),
            sci(rp.overlap, 3),
            sci(rp.stiffness, 3),
            sci(rp.damping, 3),
            eigenvalue_text(rp),
        ];
        for m in METHODS {
            if let Some(c) = i
                .cells
                .iter()
                .find(|c| c.k_p == rp.k_p && c.d_min == rp.d_min && c.method == m)
            {
                row.push(format!(
                    "{} / {} ({})",
                    sci(c.predicted, 3),
                    sci(c.measured, 3),
                    pct(c.measured / c.predicted - 1.0)
                ));
            }
        }
        row.push(sci(rp.predicted(Method::Dopri5), 3));
        rows.push(row);
    }
    let mut header: Vec<String> = vec![
        "k_p (N/m)".into(),
        "d_min (nm)".into(),
        "δ_eq (m)".into(),
        "∂s/∂L (N/m)".into(),
        "∂s/∂v_n (kg/s)".into(),
        "eigenvalues of the pair mode (1/s)".into(),
    ];
    header.extend(
        METHODS
            .iter()
            .map(|m| format!("{}: predicted / measured Δt_max (s)", m.name())),
    );
    header.push("dopri5 predicted limit (s)".into());
    let header: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    rep.section("Map over (k_p, d_min)");
    rep.table(&header, &rows);
    rep.figure(
        "stability_map.svg",
        "Largest stable Δt (measured) against d_min, one line per k_p, the paper's Δt = 1e-10 s dashed; last panel: deviation of the measured limit from the linear prediction",
    );
    let worst = i
        .cells
        .iter()
        .map(|c| (c.measured / c.predicted - 1.0).abs())
        .fold(0.0, f64::max);
    let inside = i
        .cells
        .iter()
        .filter(|c| c.bracket.contains(c.predicted, 1e-6))
        .count();
    let miss = i
        .cells
        .iter()
        .map(|c| {
            if c.predicted < c.bracket.stable {
                c.bracket.stable / c.predicted - 1.0
            } else if c.predicted > c.bracket.unstable {
                1.0 - c.bracket.unstable / c.predicted
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max);
    rep.para(&format!(
        "The measurement does not use the prediction: Δt doubles from 1e-13 s until a run is unstable, then \
         bisection narrows the bracket [largest stable, smallest unstable] to a relative width of {}; the table \
         shows its midpoint. Measured and predicted limits agree to within {:.2} % at every map point and for \
         every method; the prediction lies inside the measured bracket in {inside} of {} cells, and misses it \
         elsewhere by at most {:.3} %, the resolution of a finite run (a mode with spectral radius 1 + η grows \
         undetected over {} steps when η ≲ 1e-5, and an amplification just below 1 may still read as growth \
         through the transient). `stability_map.csv` has every number (method_index 0–4 = {}).",
        sci(i.rel, 1),
        100.0 * worst,
        i.cells.len(),
        100.0 * miss,
        i.steps,
        METHODS.iter().map(|m| m.name()).collect::<Vec<_>>().join(", ")
    ));

    rep.section("The paper's Δt = 1e-10 s");
    let p = i.paper;
    let mut vrows = Vec::new();
    for &(m, pred, stable) in i.verdicts {
        vrows.push(vec![
            format!("`{}`", m.name()),
            sci(pred, 3),
            if pred >= PAPER_DT {
                "stable"
            } else {
                "unstable"
            }
            .into(),
            if stable { "stable" } else { "unstable" }.into(),
            format!("{:.2}", PAPER_DT / pred),
        ]);
    }
    rep.para(&format!(
        "Paper parameters: k_p = {} N/m, d_min = {} nm, R = 100 nm, ρ = 1250 kg/m³ (m_ij = {} kg), lubrication \
         through contact: ∂s/∂v_n = {} kg/s, b = {} /s, ω = sqrt(a) = {} /s, eigenvalues {}.",
        p.k_p,
        p.d_min * 1e9,
        sci(p.m_red, 4),
        sci(p.damping, 4),
        sci(p.b, 4),
        sci(p.a.sqrt(), 4),
        eigenvalue_text(p)
    ));
    rep.table(
        &[
            "method",
            "predicted Δt_max (s)",
            "prediction at 1e-10 s",
            "measured run at 1e-10 s",
            "1e-10 s / Δt_max",
        ],
        &vrows,
    );
    let stable: Vec<&str> = i
        .verdicts
        .iter()
        .filter(|v| v.2)
        .map(|v| v.0.name())
        .collect();
    let unstable: Vec<&str> = i
        .verdicts
        .iter()
        .filter(|v| !v.2)
        .map(|v| v.0.name())
        .collect();
    rep.para(&format!(
        "At the paper's Δt = 1e-10 s with lubrication through contact, {} {} stable and {} {} unstable. The \
         explicit schemes are limited by the damping rate b ≈ {} /s (Δt_max ≈ 2/b for Euler and \
         verlet-explicit), not by the contact spring (2/ω = {} s): the split Verlet, which integrates the \
         damping exactly, keeps only the spring limit and is stable with a margin of {:.0}×.",
        if stable.is_empty() { "none".into() } else { stable.join(", ") },
        if stable.len() == 1 { "is" } else { "are" },
        if unstable.is_empty() { "none".into() } else { unstable.join(", ") },
        if unstable.len() == 1 { "is" } else { "are" },
        sci(p.b, 2),
        sci(2.0 / p.a.sqrt(), 3),
        2.0 / p.a.sqrt() / PAPER_DT
    ));

    let d = i.paper_default;
    let mut drows = Vec::new();
    for &(m, pred, stable) in i.default_verdicts {
        drows.push(vec![
            format!("`{}`", m.name()),
            sci(pred, 3),
            if stable { "stable" } else { "unstable" }.into(),
        ]);
    }
    // gap below which lubrication alone exceeds Euler's bound 2/Δt
    let r = &p.resolved.radii;
    let r_red = r[0] * r[1] / (r[0] + r[1]);
    let six_pi_mu_r2 =
        6.0 * std::f64::consts::PI * p.resolved.scene.liquid.viscosity_pa_s * r_red * r_red;
    let d_star = six_pi_mu_r2 * PAPER_DT / (2.0 * p.m_red);
    let all_stable = i.default_verdicts.iter().all(|v| v.2);
    rep.para(&format!(
        "With the scene default instead (lubrication off in overlap, only the dashpot damps the resting pair: \
         b = {} /s, eigenvalues {}), the resting contact is mild{}:",
        sci(d.b, 3),
        eigenvalue_text(d),
        if all_stable {
            " and every method is stable at 1e-10 s"
        } else {
            ""
        }
    ));
    rep.table(
        &["method", "predicted Δt_max (s)", "measured run at 1e-10 s"],
        &drows,
    );
    let x_rk4 =
        lin::real_limit(lin::tableau_of(Method::Rk4).unwrap_or(&capfilm::solvers::tableau::RK4));
    rep.para(&format!(
        "But every approach passes through small gaps, where the lubrication rate 6πμR_ij²/(m_ij d) alone exceeds \
         the real stability bound x_R/Δt at Δt = 1e-10 s of Euler, Heun and verlet-explicit (x_R = 2) once \
         d < {:.2} nm and of RK4 (x_R = {:.3}) once d < {:.2} nm: while a pair's gap is that small these methods \
         are locally unstable at the paper's Δt; the split Verlet is not.",
        d_star * 1e9,
        x_rk4,
        d_star * 2.0 / x_rk4 * 1e9
    ));

    rep.section("The adaptive explicit method pinned at its stability limit");
    let x_r = dopri5_x_real();
    let (dh, dl) = resting_medians(i.dop, i.rest).unwrap_or((f64::NAN, f64::NAN));
    let mut trows = vec![vec![
        "`dopri5`".into(),
        i.dop.f_evals.to_string(),
        i.dop.accepted.to_string(),
        i.dop.rejected.to_string(),
        sci(dh, 3),
        format!("{:.2}", dh / dl),
    ]];
    let mut ratio = f64::NAN;
    match &i.ros {
        Ok(r) => {
            let (rh, _) = resting_medians(r, i.rest).unwrap_or((f64::NAN, f64::NAN));
            ratio = i.dop.f_evals as f64 / r.f_evals as f64;
            trows.push(vec![
                "`rosenbrock`".into(),
                r.f_evals.to_string(),
                r.accepted.to_string(),
                r.rejected.to_string(),
                sci(rh, 3),
                format!("{:.0}", rh / dl),
            ]);
        }
        Err(e) => trows.push(vec![
            "`rosenbrock`".into(),
            format!("not available: {e}"),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
        ]),
    }
    rep.para(&format!(
        "The stiffer case E variant (lubrication through contact, d_min = 0.4 nm) run to {} s at rtol = 1e-6. \
         The local limit is x_R/|λ_max| with x_R = {:.4} (DOPRI5's real stability interval) and λ from the \
         pair's (a, b) at the start of each step; in the resting phase t ∈ [{}, {}] s its median is {} s.",
        sci(i.rest.1, 2),
        x_r,
        sci(i.rest.0, 2),
        sci(i.rest.1, 2),
        sci(dl, 3)
    ));
    rep.table(
        &[
            "method",
            "f-evals",
            "accepted",
            "rejected",
            "median h at rest (s)",
            "median h / DOPRI5 limit",
        ],
        &trows,
    );
    rep.figure(
        "dopri5_steps.svg",
        "Accepted step sizes against time, dopri5 and rosenbrock, with the DOPRI5 linear-stability limit along the dopri5 run (chart and dopri5_steps.csv thinned: every step where h or the limit moved by more than 2 % since the last kept one, and every 100th)",
    );
    rep.para(&format!(
        "DOPRI5's step sits at {:.2} × its linear-stability limit once the pair rests: the step size is set \
         by stability, not accuracy, so tightening or loosening rtol hardly changes its cost. {}",
        dh / dl,
        if ratio.is_finite() {
            format!(
                "The Rosenbrock W-method needs {ratio:.0}× fewer f-evaluations for the same run."
            )
        } else {
            "The Rosenbrock rows are missing: the Rosenbrock solvers were not available in this build.".into()
        }
    ));
    rep.write(&out.join("REPORT.md"))?;
    let headline = format!(
        "paper Δt = 1e-10 s at k_p = 1, d_min = 0.4 nm: stable: {}; unstable: {}; worst |measured/predicted − 1| = {:.2} %; dopri5 median h at rest = {:.2} × its limit; f-evals dopri5/rosenbrock = {}",
        stable.join(", "),
        unstable.join(", "),
        100.0 * worst,
        dh / dl,
        if ratio.is_finite() { format!("{ratio:.0}") } else { "n/a".into() }
    );
    Ok(serde_json::json!({
        "headline": headline,
        "worst_rel_diff": worst,
        "paper_dt_stable": stable,
        "paper_dt_unstable": unstable,
        "dopri5_rest_h_over_limit": dh / dl,
        "fevals_dopri5": i.dop.f_evals,
        "fevals_ratio": if ratio.is_finite() { serde_json::json!(ratio) } else { serde_json::Value::Null },
    }))
}
