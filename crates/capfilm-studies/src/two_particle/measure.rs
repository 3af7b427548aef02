//! The computations of `capfilm study two-particle` (the report is written
//! by `mod.rs`):
//!
//! - (a) reference cases A–E of `data/reference/two_particle`, each with the
//!   default stiff solver and with dopri5;
//! - (b) the K1 − 1/L contact-time gap as a function of qL0 (closed form
//!   against Gauss–Kronrod quadrature, both inside the code);
//! - (c) the inertial − overdamped contact-time gap in units of m/ζ against
//!   an asymptotic series in ε = (m/ζ) C / L_c²;
//! - (d) `verify two-particle` across scene overrides: in `overrides`,
//!   which uses this file's [`with_method`] and [`CASE_METHODS`].

use capfilm::error::{Error, Result};
use capfilm::scene::{Method, Resolved};
use capfilm::verify::cases::{case_scene, reference_case, trajectory, EventFn};
use capfilm::verify::two_particle::{
    analytic_reference, dop853_cross_check, load_scene, pair_distance, stiff_reference,
};

use crate::two_particle::limits::RTOL;

/// The solvers every case is run with: the default stiff solver of the
/// two-particle scene and the explicit Dormand–Prince 5(4).
pub const CASE_METHODS: [Method; 2] = [Method::Rosenbrock, Method::Dopri5];

pub(super) fn with_method(r: &Resolved, m: Method, rtol: f64) -> Resolved {
    let mut r = r.clone();
    r.scene.solver.method = m;
    r.scene.solver.rtol = rtol;
    r
}

/// One solver on one reference case.
#[derive(Clone, Debug, Default)]
pub struct CaseRun {
    pub case: char,
    pub method: String,
    pub t_contact: f64,
    pub t_contact_ref: f64,
    pub rel_error: f64,
    pub f_evals: u64,
    pub accepted: u64,
    pub rejected: u64,
    /// max |L − L_ref| over the reference rows, m.
    pub traj_max_abs: f64,
    pub l0: f64,
    /// Case E: time where the gap equals d_min, its reference, settled
    /// overlap at 2 µs and its references (file, and our static balance).
    pub t_dmin: f64,
    pub t_dmin_ref: f64,
    pub overlap: f64,
    pub overlap_ref: f64,
    pub overlap_balance: f64,
    pub wall_s: f64,
    /// (t, L, L_ref) of the trajectory run (for figures).
    pub samples: Vec<(f64, f64, f64)>,
}

/// Static balance of case E: k_p δ = 2πγQ²/(2R − δ) + A R_eff/(6 d_min²)
/// (capillary 1/L at L = 2R − δ, vdW at its floor), solved by Newton.
pub fn static_overlap(r: &Resolved) -> f64 {
    let s = &r.scene;
    let rad = r.radii[0];
    let q = rad * s.capillary.filling_angle_deg.to_radians().sin();
    let cap = 2.0 * std::f64::consts::PI * s.liquid.surface_tension_n_m * q * q;
    let reff = 0.5 * rad;
    let vdw = s.vdw.hamaker_j * reff / (6.0 * s.vdw.min_gap_m * s.vdw.min_gap_m);
    let k = s.contact.spring_n_m;
    let mut d = (cap / (2.0 * rad) + vdw) / k;
    for _ in 0..50 {
        let f = k * d - cap / (2.0 * rad - d) - vdw;
        let df = k - cap / (2.0 * rad - d).powi(2);
        let step = f / df;
        d -= step;
        if step.abs() <= 1e-17 * d.abs() {
            break;
        }
    }
    d
}

/// Part (a): case `case` with `method` at rtol 1e-10 (user `sets` applied).
pub fn run_case(case: char, method: Method, sets: &[String]) -> Result<CaseRun> {
    let reference = reference_case(case)?;
    let base = case_scene(case, sets)?;
    let r = with_method(&base, method, RTOL);
    let lc = r.radii[0] + r.radii[1];
    let l0 = reference.number("L0")?;
    let mut run = CaseRun {
        case,
        method: method.name().to_string(),
        l0,
        t_contact_ref: reference.number("t_contact")?,
        t_dmin: f64::NAN,
        t_dmin_ref: f64::NAN,
        overlap: f64::NAN,
        overlap_ref: f64::NAN,
        overlap_balance: f64::NAN,
        ..CaseRun::default()
    };
    let contact = move |y: &[f64]| pair_distance(y) - lc;
    let is_e = case == 'E';
    let d_min = r.scene.vdw.min_gap_m;
    let dmin_event = move |y: &[f64]| pair_distance(y) - lc - d_min;
    let events: Vec<EventFn> = if is_e {
        vec![&dmin_event, &contact]
    } else {
        vec![&contact]
    };
    let ic = events.len() - 1;
    let (terminal, t_end) = if is_e {
        (None, reference.number("t_end")?)
    } else {
        (Some(ic), r.scene.output.t_end_s)
    };
    if is_e {
        run.t_dmin_ref = reference.number("t_gap_equals_dmin")?;
        run.overlap_ref = reference.number("equilibrium_overlap")?;
        run.overlap_balance = static_overlap(&r);
    }
    // 1. contact time (and case E's events) on the solver's free step sequence
    let ev = trajectory(&r, &[], &events, terminal, t_end)?;
    let tc = ev.events[ic].ok_or_else(|| {
        Error::Solver(format!(
            "case {case} with {}: no contact before {t_end:e} s",
            method.name()
        ))
    })?;
    run.t_contact = tc;
    run.rel_error = (tc - run.t_contact_ref).abs() / run.t_contact_ref;
    run.f_evals = ev.stats.f_evals;
    run.accepted = ev.stats.accepted;
    run.rejected = ev.stats.rejected;
    run.wall_s = ev.wall_s;
    if is_e {
        run.t_dmin = ev.events[0].unwrap_or(f64::NAN);
        run.overlap = lc - pair_distance(&ev.y_end);
    }
    // 2. L(t) at the reference rows (steps clipped there)
    let (ct, cl) = (reference.column("t_s")?, reference.column("L_m")?);
    let times: Vec<f64> = reference.rows.iter().map(|row| row[ct]).collect();
    let tr = trajectory(&r, &times, &[], None, times.last().copied().unwrap_or(0.0))?;
    let mut worst: f64 = 0.0;
    for (k, row) in reference.rows.iter().enumerate() {
        let d = (tr.l[k] - row[cl]).abs();
        if d.is_finite() {
            worst = worst.max(d);
        }
        run.samples.push((row[ct], tr.l[k], row[cl]));
    }
    run.traj_max_abs = worst;
    Ok(run)
}

/// One point of the K1 sweep (part b).
#[derive(Clone, Debug)]
pub struct K1Point {
    pub q: f64,
    pub q_l0: f64,
    pub t_asym: f64,
    pub t_k1: f64,
    /// t_K1 / t_1/L − 1.
    pub gap: f64,
    /// |t_numeric − t_K1| / t_K1 with the default stiff solver (NaN when
    /// the sweep is not `numeric`) and with dopri5, both at rtol 1e-10.
    pub num_stiff: f64,
    pub num_dopri5: f64,
}

fn k1_scene(q: Option<f64>, bessel: bool, l0: f64, sets: &[String]) -> Result<Resolved> {
    let mut all = vec![format!(
        "capillary.model=\"{}\"",
        if bessel { "bessel" } else { "asymptotic" }
    )];
    if let Some(q) = q {
        all.push(format!("capillary.inverse_capillary_length_per_m={q:e}"));
    }
    all.push("output.t_end_s=1e-4".into());
    all.extend(sets.iter().cloned());
    load_scene(None, &all, Some(l0))
}

/// The K1 and 1/L contact times at q (None: water's q from ρ, g, γ).
pub fn k1_gap(q: Option<f64>, l0: f64, sets: &[String]) -> Result<(f64, f64, f64)> {
    let rb = k1_scene(q, true, l0, sets)?;
    let ra = k1_scene(q, false, l0, sets)?;
    let none = || Error::Solver("K1 sweep: the scene has no analytic reference".into());
    let (tk, _) = analytic_reference(&rb)?.ok_or_else(none)?;
    let (ta, _) = analytic_reference(&ra)?.ok_or_else(none)?;
    let (_, ch) = capfilm::setup::build_system(&rb)?;
    Ok((ch.q_per_m, ta, tk))
}

/// Part (b): the gap over `q_l0s` at centre distance `l0`, with numeric
/// checks by both solvers when `numeric`.
pub fn k1_sweep(q_l0s: &[f64], l0: f64, numeric: bool, sets: &[String]) -> Result<Vec<K1Point>> {
    let mut out = Vec::new();
    for &x in q_l0s {
        let q = x / l0;
        let (q, ta, tk) = k1_gap(Some(q), l0, sets)?;
        let mut p = K1Point {
            q,
            q_l0: q * l0,
            t_asym: ta,
            t_k1: tk,
            gap: tk / ta - 1.0,
            num_stiff: f64::NAN,
            num_dopri5: f64::NAN,
        };
        if numeric {
            let rb = k1_scene(Some(q), true, l0, sets)?;
            for (m, slot) in [(Method::Rosenbrock, 0), (Method::Dopri5, 1)] {
                let c = capfilm::verify::two_particle::numeric_contact(&with_method(&rb, m, RTOL))?;
                let e = (c.contact_time_s - tk).abs() / tk;
                if slot == 0 {
                    p.num_stiff = e;
                } else {
                    p.num_dopri5 = e;
                }
            }
        }
        out.push(p);
    }
    Ok(out)
}

/// qL0 where the gap reaches `level` (bisection in log qL0 on the
/// quadrature), given a sweep that brackets it.
pub fn k1_threshold(sweep: &[K1Point], level: f64, l0: f64, sets: &[String]) -> Result<f64> {
    let k = sweep
        .windows(2)
        .position(|w| w[0].gap.abs() < level && w[1].gap.abs() >= level)
        .ok_or_else(|| Error::Solver(format!("K1 sweep does not bracket a gap of {level}")))?;
    let (mut lo, mut hi) = (sweep[k].q_l0.ln(), sweep[k + 1].q_l0.ln());
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        let (_, ta, tk) = k1_gap(Some(mid.exp() / l0), l0, sets)?;
        if (tk / ta - 1.0).abs() < level {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-10 {
            break;
        }
    }
    Ok((0.5 * (lo + hi)).exp())
}

/// Part (c): inertial against overdamped for one radius.
#[derive(Clone, Debug)]
pub struct InertialGap {
    pub radius: f64,
    pub tau: f64,
    pub t_overdamped: f64,
    pub t_inertial: f64,
    pub reference: String,
    /// Difference of the two inertial references (stiff and explicit), relative.
    pub reference_spread: f64,
    /// ode_solvers Dop853 cross-check, relative.
    pub cross_check: f64,
    /// (t_inertial − t_overdamped) / τ.
    pub gap_over_tau: f64,
    /// ε_c = τ C / L_c².
    pub eps: f64,
    /// Partial sums of the asymptotic series (orders 1, 2, 3 in ε).
    pub series: [f64; 3],
}

/// The contact time of an inertial scene: rodas4 at rtol 1e-12, checked
/// against our dop853 at rtol 1e-13 (the problem is not stiff:
/// |λ| = ζ/m ≈ 3.6e8 /s against a 0.4 µs approach), and their spread.
pub fn inertial_reference(r: &Resolved) -> Result<(f64, String, f64)> {
    let mut explicit = r.clone();
    explicit.scene.solver.method = Method::Dop853;
    explicit.scene.solver.rtol = 1e-13;
    let e = capfilm::verify::two_particle::numeric_contact(&explicit)?.contact_time_s;
    let s = stiff_reference(r)?;
    Ok((
        s.contact_time_s,
        "rodas4 rtol 1e-12".into(),
        (s.contact_time_s - e).abs() / e,
    ))
}

/// Part (c) for a mono pair of radius `radius` at the default L0.
pub fn inertial_gap(radius: f64, sets: &[String]) -> Result<InertialGap> {
    let mut all = vec![format!("particles.radii_m=[{radius:e}]")];
    all.extend(sets.iter().cloned());
    let od = load_scene(None, &all, None)?;
    let mut all_in = all.clone();
    all_in.push("dynamics.model=\"inertial\"".into());
    let inr = load_scene(None, &all_in, None)?;
    let none = || Error::Solver("inertial gap: the overdamped scene has no closed form".into());
    let (t_od, _) = analytic_reference(&od)?.ok_or_else(none)?;
    let (t_in, name, spread) = inertial_reference(&inr)?;
    let cross = dop853_cross_check(&inr, t_in)?;
    let (sys, _) = capfilm::setup::build_system(&inr)?;
    let p = &sys.particles;
    let tau = p.mass[0] / p.zeta[0];
    let cap = sys
        .forces
        .capillary
        .as_ref()
        .ok_or_else(|| Error::Scene("inertial gap needs the capillary force".into()))?;
    let c = cap.two_pi_gamma * cap.charge[0] * cap.charge[1] * (1.0 / p.zeta[0] + 1.0 / p.zeta[1]);
    let pos = inr.scene.particles.positions_m.clone().unwrap_or_default();
    let l0 = if pos.len() == 2 {
        ((pos[1][0] - pos[0][0]).powi(2) + (pos[1][1] - pos[0][1]).powi(2)).sqrt()
    } else {
        f64::NAN
    };
    let lc = 2.0 * radius;
    let eps = tau * c / (lc * lc);
    let rho = lc / l0;
    let s1 = 1.0 + (l0 / lc).ln();
    let s2 = s1 - 1.5 * eps * (1.0 - rho * rho);
    let s3 = s2 + 5.0 * eps * eps * (1.0 - rho.powi(4));
    Ok(InertialGap {
        radius,
        tau,
        t_overdamped: t_od,
        t_inertial: t_in,
        reference: name,
        reference_spread: spread,
        cross_check: cross,
        gap_over_tau: (t_in - t_od) / tau,
        eps,
        series: [s1, s2, s3],
    })
}
