//! Stochastic part of `capfilm study convergence` (Euler–Maruyama
//! splitting, docs/DESIGN.md §4: the deterministic step, then `amplitude · ΔW`):
//!
//! - strong order: pathwise error of two particles under the capillary
//!   drift plus Brownian motion at time T against a fine-step solution of
//!   the same method on the same replayable Brownian path, E|X_h − X_ref|
//!   over independent paths (seeds). The noise amplitude is state
//!   independent (additive noise), so the splitting has strong order 1 for
//!   every drift method;
//! - weak: free-diffusion MSD = 4Dt over disjoint windows (overdamped; exact
//!   for Euler–Maruyama, the error is statistical only), and equipartition
//!   ⟨v²⟩ = k_BT/m per component (inertial) against the closed-form
//!   stationary variance of each scheme at finite h/τ.

use crate::convergence::limits::Z95;
use crate::report::loglog_fit;
use capfilm::error::Result;
use capfilm::forces::brownian::K_B;
use capfilm::scene::{Method, Resolved, Scene};
use capfilm::simulation::Simulation;
use capfilm::solvers::tableau::{Tableau, DOP853, DOPRI5, EULER, HEUN, RK4};
use capfilm::verify::cases::case_scene;

/// Factor on room temperature of the strong-order problems: it raises the
/// noise so that the noise–drift coupling error dominates the drift
/// method's own (deterministic) error (the report shows both).
pub const STRONG_TEMPERATURE_FACTOR: f64 = 100.0;

/// Factor on the surface tension of the inertial strong-order problem. In
/// the inertial model the drift the noise couples to is mainly the drag
/// −v/τ, and the drag damps the pathwise error to ~ a h sqrt(τ) (a the
/// velocity-noise amplitude), far below the deterministic O(h²) error of the
/// capillary approach at the physical γ; a 100× weaker capillary drift keeps
/// the deterministic part below the noise-driven part at every level.
pub const STRONG_INERTIAL_GAMMA_FACTOR: f64 = 0.01;

/// The strong-order problem: case A (overdamped) or D (inertial) with
/// Brownian motion on a replayable path, run to T = 0.8 t_c of the
/// deterministic approach.
pub fn strong_problem(inertial: bool, sets: &[String]) -> Result<(Resolved, f64)> {
    let mut all = vec![
        "brownian.enabled=true".to_string(),
        "brownian.replayable=true".to_string(),
        format!(
            "liquid.temperature_K={:e}",
            298.15 * STRONG_TEMPERATURE_FACTOR
        ),
    ];
    if inertial {
        all.push(format!(
            "liquid.surface_tension_N_m={:e}",
            0.072 * STRONG_INERTIAL_GAMMA_FACTOR
        ));
    }
    all.extend(sets.iter().cloned());
    let case = if inertial { 'D' } else { 'A' };
    let mut r = case_scene(case, &all)?;
    let tc = capfilm::verify::cases::reference_case(case)?.number("t_contact")?;
    let t = 0.8 * tc;
    r.scene.output.t_end_s = t;
    Ok((r, t))
}

fn positions_at(
    r: &Resolved,
    method: Method,
    h: f64,
    t: f64,
    seed: u64,
    noise: bool,
) -> Result<(Vec<f64>, u64)> {
    let mut r = r.clone();
    r.scene.seed = seed;
    r.scene.solver.method = method;
    r.scene.solver.dt_s = h;
    if method.is_adaptive() {
        // adaptive + noise: the maximum step bounds the splitting error; a
        // loose rtol lets every step be h_max (the steps taken are reported)
        r.scene.solver.h_max_s = Some(h);
        r.scene.solver.h_init_s = Some(h);
        r.scene.solver.rtol = 1e-2;
    }
    let mut sim = Simulation::new(&r)?;
    if !noise {
        sim.disable_noise();
    }
    sim.advance_to(t)?;
    let n = r.n;
    Ok((sim.y()[..2 * n].to_vec(), sim.stats().accepted))
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Result of a strong-order sweep.
#[derive(Clone, Debug)]
pub struct Strong {
    pub model: &'static str,
    pub method: Method,
    pub h: Vec<f64>,
    /// Mean steps taken per run at each level (= T/h for fixed steps).
    pub steps: Vec<f64>,
    /// E|X_h(T) − X_ref(T)| (Euclidean over the 4 position components), m.
    pub mean: Vec<f64>,
    /// 95% half-width of the mean (1.96 · sample sd / sqrt(paths)).
    pub ci: Vec<f64>,
    /// Error of the same method without noise against its own fine solution.
    pub det: Vec<f64>,
    pub slope: f64,
    /// Jackknife standard error of the slope (over paths).
    pub slope_se: f64,
    pub paths: usize,
    pub h_ref: f64,
    /// First level of the fit (the fit runs to the finest level).
    pub fit_first: usize,
}

/// Strong error of `method` at h = T/2^k (k in `levels`) against h_ref =
/// T/2^`ref_level` on `paths` replayable paths (seeds 1000, 1001, …); the
/// slope is fitted over the `n_fit` finest levels.
#[allow(clippy::too_many_arguments)]
pub fn strong_sweep(
    inertial: bool,
    method: Method,
    levels: &[u32],
    ref_level: u32,
    paths: usize,
    n_fit: usize,
    sets: &[String],
) -> Result<Strong> {
    let (r, t) = strong_problem(inertial, sets)?;
    let h_of = |k: u32| t / 2f64.powi(k as i32);
    let mut out = Strong {
        model: if inertial { "inertial" } else { "overdamped" },
        method,
        h: levels.iter().map(|&k| h_of(k)).collect(),
        steps: vec![0.0; levels.len()],
        mean: vec![0.0; levels.len()],
        ci: vec![0.0; levels.len()],
        det: vec![f64::NAN; levels.len()],
        slope: f64::NAN,
        slope_se: f64::NAN,
        paths,
        h_ref: h_of(ref_level),
        fit_first: 0,
    };
    let mut errs = vec![vec![0.0; levels.len()]; paths];
    for (p, row) in errs.iter_mut().enumerate() {
        let seed = 1000 + p as u64;
        let (x_ref, _) = positions_at(&r, method, out.h_ref, t, seed, true)?;
        for (k, &h) in out.h.iter().enumerate() {
            let (x, steps) = positions_at(&r, method, h, t, seed, true)?;
            row[k] = dist(&x, &x_ref);
            out.steps[k] += steps as f64 / paths as f64;
        }
    }
    // deterministic error of the drift method alone
    let (x_ref, _) = positions_at(&r, method, out.h_ref, t, 1000, false)?;
    for (k, &h) in out.h.iter().enumerate() {
        let (x, _) = positions_at(&r, method, h, t, 1000, false)?;
        out.det[k] = dist(&x, &x_ref);
    }
    let np = paths as f64;
    for k in 0..levels.len() {
        let m = errs.iter().map(|e| e[k]).sum::<f64>() / np;
        let var = errs.iter().map(|e| (e[k] - m).powi(2)).sum::<f64>() / (np - 1.0).max(1.0);
        out.mean[k] = m;
        out.ci[k] = Z95 * (var / np).sqrt();
    }
    let first = levels.len().saturating_sub(n_fit.max(2));
    out.fit_first = first;
    let slope_of = |rows: &[&Vec<f64>]| {
        let pts: Vec<(f64, f64)> = (first..levels.len())
            .map(|k| {
                (
                    out.h[k],
                    rows.iter().map(|e| e[k]).sum::<f64>() / rows.len() as f64,
                )
            })
            .collect();
        loglog_fit(&pts).0
    };
    let all: Vec<&Vec<f64>> = errs.iter().collect();
    out.slope = slope_of(&all);
    if paths > 2 {
        let loo: Vec<f64> = (0..paths)
            .map(|i| {
                let sub: Vec<&Vec<f64>> = errs
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, e)| e)
                    .collect();
                slope_of(&sub)
            })
            .collect();
        let mean = loo.iter().sum::<f64>() / np;
        out.slope_se =
            ((np - 1.0) / np * loo.iter().map(|s| (s - mean).powi(2)).sum::<f64>()).sqrt();
    }
    Ok(out)
}

/// A scene of `n` free particles (no pair forces), Brownian motion on.
fn free_scene(
    n: usize,
    inertial: bool,
    temperature: f64,
    viscosity: f64,
    radius: f64,
    seed: u64,
    sets: &[String],
) -> Result<Resolved> {
    let text = format!(
        "name = \"free-diffusion\"\nseed = {seed}\n[particles]\ncount = {n}\ncoverage = 0.05\nradii_m = [{radius:e}]\n[liquid]\ntemperature_K = {temperature:e}\nviscosity_Pa_s = {viscosity:e}\n[capillary]\nenabled = false\n[contact]\nenabled = false\n[vdw]\nenabled = false\n[lubrication]\nenabled = false\n[brownian]\nenabled = true\n[dynamics]\nmodel = \"{}\"\n[solver]\nmethod = \"verlet\"\nrtol = 1e-6\n[neighbors]\nskin_fraction = 0.2\n",
        if inertial { "inertial" } else { "overdamped" }
    );
    Scene::from_toml_with_sets(&text, "the free-diffusion scene", sets)?.resolve()
}

/// Free-diffusion MSD over disjoint windows.
#[derive(Clone, Debug)]
pub struct Msd {
    pub temperature: f64,
    pub viscosity: f64,
    pub radius: f64,
    pub d: f64,
    pub dt: f64,
    pub window: f64,
    pub samples: usize,
    /// mean |Δr|² / (4 D t_w) and its standard error.
    pub ratio: f64,
    pub se: f64,
}

/// MSD of `n` free overdamped particles with Euler–Maruyama at step `dt`,
/// over `windows` disjoint windows of `steps_per_window` steps. Each
/// particle and window gives one independent sample of |Δr|²/(4Dt_w)
/// (mean 1, variance 1: |Δr|²/(2Dt_w) is χ² with 2 degrees of freedom).
#[allow(clippy::too_many_arguments)]
pub fn msd_free(
    n: usize,
    temperature: f64,
    viscosity: f64,
    radius: f64,
    dt: f64,
    steps_per_window: usize,
    windows: usize,
    seed: u64,
    sets: &[String],
) -> Result<Msd> {
    let mut r = free_scene(n, false, temperature, viscosity, radius, seed, sets)?;
    r.scene.solver.method = Method::Euler;
    r.scene.solver.dt_s = dt;
    let window = dt * steps_per_window as f64;
    r.scene.output.t_end_s = window * windows as f64;
    let mut sim = Simulation::new(&r)?;
    let zeta = sim.system().particles.zeta[0];
    let d = K_B * temperature / zeta;
    let mut samples = Vec::with_capacity(n * windows);
    for w in 0..windows {
        let x0 = sim.y()[..2 * n].to_vec();
        let t1 = window * (w + 1) as f64;
        sim.advance_to(t1)?;
        let tw = t1 - window * w as f64;
        for i in 0..n {
            let dx = sim.y()[2 * i] - x0[2 * i];
            let dy = sim.y()[2 * i + 1] - x0[2 * i + 1];
            samples.push((dx * dx + dy * dy) / (4.0 * d * tw));
        }
    }
    let m = samples.len() as f64;
    let mean = samples.iter().sum::<f64>() / m;
    let var = samples.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (m - 1.0);
    Ok(Msd {
        temperature,
        viscosity,
        radius,
        d,
        dt,
        window,
        samples: samples.len(),
        ratio: mean,
        se: (var / m).sqrt(),
    })
}

/// Stability function R(z) of an explicit Runge–Kutta tableau: the scheme
/// maps y' = λy to y1 = R(hλ) y0.
pub fn stability_function(tab: &Tableau, z: f64) -> f64 {
    let s = tab.stages();
    let mut k = vec![0.0; s];
    for i in 0..s {
        let mut yi = 1.0;
        for (j, &a) in tab.a[i].iter().enumerate() {
            yi += a * k[j];
        }
        k[i] = z * yi;
    }
    1.0 + tab.b.iter().zip(&k).map(|(b, k)| b * k).sum::<f64>()
}

/// Predicted stationary ⟨v²⟩ / (k_BT/m) of free particles (v' = −v/τ +
/// sqrt(2k_BT/m/τ) ξ) for the scheme the code runs, at x = h/τ:
///
/// - one-step linear schemes v ← R v + a ΔW (ERK methods, R = R(−x) of the
///   tableau; `verlet` with the Shardlow split, R = e^{−x/2} e^{−x/2}):
///   s = R² s + a²h, a²h = 2x k_BT/m, so s/(k_BT/m) = 2x / (1 − R²);
/// - `verlet-explicit` reuses the drag evaluated at the half-step velocity
///   of the previous step: w_{n+1/2} = (1 − x) w_{n−1/2} + ξ_{n−1} and
///   v_n = (1 − x/2) w_{n−1/2} + ξ_{n−1}, so s/(k_BT/m) = 1 + 3x/2.
pub fn predicted_ratio(method: Method, x: f64) -> Option<f64> {
    let r = match method {
        Method::Verlet => (-x).exp(),
        Method::VerletExplicit => return Some(1.0 + 1.5 * x),
        Method::Euler => stability_function(&EULER, -x),
        Method::Heun => stability_function(&HEUN, -x),
        Method::Rk4 => stability_function(&RK4, -x),
        Method::Dopri5 => stability_function(&DOPRI5, -x),
        Method::Dop853 => stability_function(&DOP853, -x),
        _ => return None,
    };
    Some(2.0 * x / (1.0 - r * r))
}

/// Equipartition of free inertial particles.
#[derive(Clone, Debug)]
pub struct Equipartition {
    pub method: Method,
    pub x: f64,
    pub samples: usize,
    pub ratio: f64,
    pub ci: f64,
    pub predicted: f64,
    /// Mean accepted step over the sampling (adaptive methods), in τ.
    pub mean_h_over_tau: f64,
}

/// ⟨v²⟩/(k_BT/m) of `n` free inertial particles at h = x τ, started at rest,
/// equilibrated for 10τ (plus 3/(1 − |R|) steps when the scheme relaxes
/// slowly), then sampled at `m` times spaced 5τ apart: particles are
/// independent and the velocity autocorrelation at lag 5τ is ≈ e^{−5} in
/// the variance (e^{−10}), so the 2·n·m squared components are treated
/// as independent samples of a χ²₁ variable times the variance.
pub fn equipartition(
    method: Method,
    x: f64,
    n: usize,
    m: usize,
    seed: u64,
    sets: &[String],
) -> Result<Equipartition> {
    let mut r = free_scene(n, true, 298.15, 1e-3, 100e-9, seed, sets)?;
    let (sys, _) = capfilm::setup::build_system(&r)?;
    let tau = sys.particles.mass[0] / sys.particles.zeta[0];
    let kt_m = K_B * r.scene.liquid.temperature_k / sys.particles.mass[0];
    let h = x * tau;
    r.scene.solver.method = method;
    r.scene.solver.dt_s = h;
    if method.is_adaptive() {
        r.scene.solver.h_max_s = Some(h);
        r.scene.solver.h_init_s = Some(h);
        r.scene.solver.rtol = 1e-3;
    }
    // whole numbers of steps, so that no step is clipped at a sample time
    let t_eq = (10.0 / x).ceil() * h;
    let spacing = (5.0 / x).ceil() * h;
    r.scene.output.t_end_s = t_eq + spacing * m as f64;
    let predicted = predicted_ratio(method, x).unwrap_or(f64::NAN);
    let mut out = Equipartition {
        method,
        x,
        samples: 0,
        ratio: f64::NAN,
        ci: f64::NAN,
        predicted,
        mean_h_over_tau: f64::NAN,
    };
    let mut sim = Simulation::new(&r)?;
    sim.advance_to(t_eq)?;
    let steps0 = sim.stats().accepted;
    let mut vals = Vec::with_capacity(2 * n * m);
    for k in 0..m {
        sim.advance_to(t_eq + spacing * (k + 1) as f64)?;
        for q in 2 * n..4 * n {
            vals.push(sim.y()[q] * sim.y()[q] / kt_m);
        }
    }
    let steps = (sim.stats().accepted - steps0).max(1);
    out.mean_h_over_tau = spacing * m as f64 / steps as f64 / tau;
    let cnt = vals.len() as f64;
    let mean = vals.iter().sum::<f64>() / cnt;
    let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (cnt - 1.0);
    out.samples = vals.len();
    out.ratio = mean;
    out.ci = Z95 * (var / cnt).sqrt();
    Ok(out)
}
