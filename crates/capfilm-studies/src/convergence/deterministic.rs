//! Deterministic part of `capfilm study convergence`: the observed order of
//! the fixed-step methods (error of L(T) against Δt) and of the adaptive
//! methods (error against rtol and against f-evaluations) on two
//! two-particle problems with exact references:
//!
//! - overdamped 1/L (reference case A): L(T) = sqrt(L0² − 2CT) in closed
//!   form, T = 0.8 t_c;
//! - inertial 1/L (reference case D): L(T) from `caseD_ref.csv` row 400,
//!   t = 400/500 · t_c (mpmath, 40 digits), cross-checked with our dop853 at
//!   rtol 1e-13.

use crate::report::loglog_fit;
use capfilm::error::{Error, Result};
use capfilm::scene::{Method, Resolved};
use capfilm::simulation::Simulation;
use capfilm::solvers::rosenbrock::{Rosenbrock, Scheme};
use capfilm::verify::cases::{case_scene, reference_case};
use capfilm::verify::two_particle::pair_distance;

/// A deterministic test problem with an exact value of L at time `t`.
#[derive(Clone, Debug)]
pub struct Problem {
    pub name: &'static str,
    pub r: Resolved,
    pub t: f64,
    pub l_ref: f64,
    pub reference: String,
}

/// Overdamped 1/L (case A), T = 0.8 t_c, closed-form L(T).
pub fn overdamped_problem(sets: &[String]) -> Result<Problem> {
    let r = case_scene('A', sets)?;
    let (sys, _) = capfilm::setup::build_system(&r)?;
    let cap = sys
        .forces
        .capillary
        .as_ref()
        .ok_or_else(|| Error::Scene("convergence needs the capillary force".into()))?;
    let p = &sys.particles;
    let c = cap.two_pi_gamma * cap.charge[0] * cap.charge[1] * (1.0 / p.zeta[0] + 1.0 / p.zeta[1]);
    let pos = r.scene.particles.positions_m.clone().unwrap_or_default();
    if pos.len() != 2 {
        return Err(Error::Scene(
            "convergence needs two explicit positions".into(),
        ));
    }
    let l0 = ((pos[1][0] - pos[0][0]).powi(2) + (pos[1][1] - pos[0][1]).powi(2)).sqrt();
    let lc = r.radii[0] + r.radii[1];
    let tc = (l0 * l0 - lc * lc) / (2.0 * c);
    let t = 0.8 * tc;
    Ok(Problem {
        name: "overdamped 1/L (case A)",
        l_ref: (l0 * l0 - 2.0 * c * t).sqrt(),
        t,
        r,
        reference: "closed form L(T) = sqrt(L0² − 2CT), T = 0.8 t_c".into(),
    })
}

/// Overdamped K1 with q = 1.5e6 /m (case C, qL from 3 down to ~1.6),
/// T = row 400 of caseC_ref.csv (= 0.8 t_c). Needed because on the 1/L
/// problem the explicit trapezoid (Heun) is superconvergent: its leading
/// local error (h³/12)(f''f² − 2f'²f) vanishes identically for f = −C/L.
pub fn k1_problem(sets: &[String]) -> Result<Problem> {
    table_problem('C', "overdamped K1 (case C)", sets)
}

/// Inertial 1/L (case D), T = row 400 of caseD_ref.csv (= 0.8 t_c).
pub fn inertial_problem(sets: &[String]) -> Result<Problem> {
    table_problem('D', "inertial 1/L (case D)", sets)
}

fn table_problem(case: char, name: &'static str, sets: &[String]) -> Result<Problem> {
    let r = case_scene(case, sets)?;
    let d = reference_case(case)?;
    let (ct, cl) = (d.column("t_s")?, d.column("L_m")?);
    let row = d
        .rows
        .get(400)
        .ok_or_else(|| Error::Input(format!("case{case}_ref.csv has fewer than 401 rows")))?;
    Ok(Problem {
        name,
        t: row[ct],
        l_ref: row[cl],
        r,
        reference: format!("case{case}_ref.csv row 400 (t = 0.8 t_c, mpmath)"),
    })
}

/// One run of a method on a problem.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunPoint {
    /// Δt (fixed step) or rtol (adaptive).
    pub x: f64,
    /// |L(T) − L_ref|, m.
    pub err: f64,
    pub f_evals: u64,
    pub steps: u64,
    pub rejected: u64,
}

/// Run `method` on `p` with step `dt` (fixed) or tolerance `rtol` (adaptive).
pub fn run_point(p: &Problem, method: Method, x: f64) -> Result<RunPoint> {
    run_point_mode(p, method, x, !method.is_adaptive())
}

/// The Rosenbrock scheme of a method, if it is one.
pub fn rosenbrock_scheme(m: Method) -> Option<Scheme> {
    match m {
        Method::Rosenbrock | Method::Ros34pw2 => Some(Scheme::Ros34pw2),
        Method::Ros3p => Some(Scheme::Ros3p),
        Method::Rodas4 => Some(Scheme::Rodas4),
        _ => None,
    }
}

/// As [`run_point`], with `fixed` selecting constant steps of size `x` also
/// for the Rosenbrock schemes (`Rosenbrock::with_fixed_step`, exact
/// Jacobian as the scene would choose for two particles).
pub fn run_point_mode(p: &Problem, method: Method, x: f64, fixed: bool) -> Result<RunPoint> {
    let mut r = p.r.clone();
    r.scene.solver.method = method;
    if method.is_adaptive() && !fixed {
        r.scene.solver.rtol = x;
    } else {
        r.scene.solver.dt_s = x;
    }
    r.scene.solver.h_init_s = None;
    r.scene.output.t_end_s = p.t;
    let mut sim = Simulation::new(&r)?;
    sim.disable_noise();
    if fixed && method.is_adaptive() {
        let scheme = rosenbrock_scheme(method)
            .ok_or_else(|| Error::Input(format!("{} has no fixed-step mode", method.name())))?;
        sim.set_solver(Box::new(
            Rosenbrock::new(scheme, 1.0, f64::INFINITY, 0.0, None)
                .with_exact_jacobian()
                .with_fixed_step(x),
        ));
    }
    sim.advance_to(p.t)?;
    let st = sim.stats();
    Ok(RunPoint {
        x,
        err: (pair_distance(sim.y()) - p.l_ref).abs(),
        f_evals: st.f_evals,
        steps: st.accepted,
        rejected: st.rejected,
    })
}

/// A least-squares slope over a chosen range of a sweep.
#[derive(Clone, Debug, Default)]
pub struct Fit {
    pub slope: f64,
    pub intercept: f64,
    /// Indices (into the sweep) of the points used, first..=last.
    pub first: usize,
    pub last: usize,
    /// Slopes between consecutive points (log-log).
    pub local: Vec<f64>,
}

/// Fit log err against log x over the asymptotic range: the sweep is cut at
/// its first point whose error is at or below `floor` (round-off: what
/// follows is noise, even if it pops back above the floor), and of the
/// points before the cut the `n` that come last in the sweep (the finest
/// steps, the tightest tolerances or the most f-evaluations) are used.
/// `pts` are (x, err) in sweep order.
pub fn fit_asymptotic(pts: &[(f64, f64)], floor: f64, n: usize) -> Fit {
    let local = pts
        .windows(2)
        .map(|w| (w[1].1 / w[0].1).log10() / (w[1].0 / w[0].0).log10())
        .collect();
    let cut = pts
        .iter()
        .position(|p| !(p.1 > floor && p.1.is_finite() && p.0 > 0.0))
        .unwrap_or(pts.len());
    if cut < 2 {
        return Fit {
            slope: f64::NAN,
            intercept: f64::NAN,
            first: 0,
            last: 0,
            local,
        };
    }
    let take = cut.min(n.max(2));
    let sel = &pts[cut - take..cut];
    let (slope, intercept, _) = loglog_fit(sel);
    Fit {
        slope,
        intercept,
        first: cut - take,
        last: cut - 1,
        local,
    }
}

/// A sweep of one method on one problem.
#[derive(Clone, Debug)]
pub struct Sweep {
    pub problem: &'static str,
    pub method: Method,
    pub theory: f64,
    pub points: Vec<RunPoint>,
    /// Fixed step: slope of err against Δt. Adaptive: slope against rtol.
    pub fit: Fit,
    /// Adaptive: slope of err against f-evals (theory −p).
    pub fit_work: Fit,
}

/// Round-off floor of the error of L(T): 1000 ulp of L.
pub fn floor_of(p: &Problem) -> f64 {
    1e3 * f64::EPSILON * p.l_ref.abs()
}

/// Fixed-step sweep: Δt = T / 2^k for k in `levels`; fit over the `n_fit`
/// finest points above the round-off floor.
pub fn fixed_sweep(
    p: &Problem,
    method: Method,
    theory: f64,
    levels: &[u32],
    n_fit: usize,
) -> Result<Sweep> {
    let mut points = Vec::new();
    for &k in levels {
        points.push(run_point_mode(p, method, p.t / 2f64.powi(k as i32), true)?);
    }
    let pts: Vec<(f64, f64)> = points.iter().map(|q| (q.x, q.err)).collect();
    let fit = fit_asymptotic(&pts, floor_of(p), n_fit);
    Ok(Sweep {
        problem: p.name,
        method,
        theory,
        points,
        fit,
        fit_work: Fit::default(),
    })
}

/// Adaptive sweep over `rtols` (loosest first); fits over the `n_fit`
/// tightest points above the floor.
pub fn adaptive_sweep(
    p: &Problem,
    method: Method,
    order: f64,
    rtols: &[f64],
    n_fit: usize,
) -> Result<Sweep> {
    let mut points = Vec::new();
    for &tol in rtols {
        points.push(run_point(p, method, tol)?);
    }
    // in sweep order x decreases; the fit selects the last (tightest) points
    let pts: Vec<(f64, f64)> = points.iter().map(|q| (q.x, q.err)).collect();
    let fit = fit_asymptotic(&pts, floor_of(p), n_fit);
    let work: Vec<(f64, f64)> = points.iter().map(|q| (q.f_evals as f64, q.err)).collect();
    let fit_work = fit_asymptotic(&work, floor_of(p), n_fit);
    Ok(Sweep {
        problem: p.name,
        method,
        theory: order,
        points,
        fit,
        fit_work,
    })
}

/// Fixed-step methods with their theoretical order on each problem
/// (`verlet` on the overdamped model runs as Heun, so it is listed once).
pub fn fixed_methods(inertial: bool) -> Vec<(Method, f64)> {
    if inertial {
        vec![
            (Method::Euler, 1.0),
            (Method::Heun, 2.0),
            (Method::Rk4, 4.0),
            (Method::Verlet, 2.0),
            // explicit velocity Verlet evaluates the drag at the previous
            // half-step velocity: first order with damping (see the report)
            (Method::VerletExplicit, 1.0),
        ]
    } else {
        vec![
            (Method::Euler, 1.0),
            (Method::Heun, 2.0),
            (Method::Rk4, 4.0),
        ]
    }
    .into_iter()
    // Rosenbrock schemes with constant steps (`with_fixed_step`)
    .chain([
        (Method::Ros34pw2, 3.0),
        (Method::Ros3p, 3.0),
        (Method::Rodas4, 4.0),
    ])
    .collect()
}

/// Adaptive methods with the order of their propagated solution.
pub fn adaptive_methods() -> Vec<(Method, f64)> {
    vec![
        (Method::Dopri5, 5.0),
        (Method::Dop853, 8.0),
        (Method::Ros34pw2, 3.0),
        (Method::Ros3p, 3.0),
        (Method::Rodas4, 4.0),
    ]
}

/// Levels k (Δt = T/2^k) of each fixed-step method on each problem: from
/// the first stable step down to where the error nears the round-off floor.
pub fn fixed_levels(method: Method, inertial: bool, quick: bool) -> Vec<u32> {
    let (a, b) = match (inertial, method) {
        (_, Method::Ros34pw2 | Method::Ros3p | Method::Rodas4) => {
            if inertial {
                (5, 12)
            } else {
                (2, 10)
            }
        }
        (false, Method::Euler) => (4, 12),
        (false, Method::Heun) => (3, 10),
        (false, _) => (2, 8),
        // inertial: τ = m/ζ = 2.8 ns against T = 0.33 µs (T/τ ≈ 117); explicit
        // stability needs Δt ≲ 2τ, i.e. k ≥ 6
        (true, Method::Euler) => (7, 15),
        (true, Method::Rk4) => (6, 11),
        (true, _) => (7, 14),
    };
    let b = if quick { (a + 5).min(b) } else { b };
    (a..=b).collect()
}

/// The f-evals-to-rtol tolerance grid of the adaptive sweeps.
pub fn rtol_grid(quick: bool) -> Vec<f64> {
    let (a, b) = if quick { (4, 11) } else { (3, 13) };
    (a..=b).map(|k| 10f64.powi(-k)).collect()
}
