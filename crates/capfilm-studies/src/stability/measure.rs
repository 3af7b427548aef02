//! Measured stability limits: two equal particles resting in contact with
//! lubrication through contact (the stiffest realistic configuration), run
//! with a fixed step from a small perturbation of the static balance, and
//! the largest stable Δt found by bisection.
//!
//! "Stable" for a run of `steps` steps: the state stays finite and in the
//! linear regime (|u| ≤ 100 u0 = 0.1 δ_eq, |w| ≤ 100 max(|w0|, ω u0); u = L −
//! L_eq, w = L'), and the perturbation energy E = a u² + w² + |V_com|²
//! (V_com the centre-of-mass velocity) does not grow:
//! its maximum over the last 10 % of the run is ≤ 1.5 × its maximum over
//! 40–50 % of the run (or it has decayed below 1e-12 E0, the round-off floor
//! being ~1e-16 E0). A mode with |ρ| = 1 + η grows by (1 + η)^steps between
//! the two windows, so the bisection resolves η ≈ 1e-4 at 4000 steps.

use crate::stability::limits::{
    DT_START, ENERGY_FLOOR, ENERGY_GROWTH, LAST_WINDOW_TENTHS, LINEAR_REGIME, MID_WINDOW_TENTHS,
    PERTURBATION, RESTITUTION,
};
use crate::stability::linear::{self as lin};
use crate::StudyOptions;
use capfilm::error::{Error, Result};
use capfilm::forces::PairTerm;
use capfilm::scene::{DynamicsModel, Method, Resolved};
use capfilm::simulation::Simulation;

/// A pair resting in contact and its linearisation.
#[derive(Clone, Debug)]
pub struct RestingPair {
    pub resolved: Resolved,
    pub k_p: f64,
    pub d_min: f64,
    /// Centre distance and overlap of the static balance, m.
    pub l_eq: f64,
    pub overlap: f64,
    /// u'' = −a u − b u' (1/s², 1/s).
    pub a: f64,
    pub b: f64,
    /// ζ/m (1/s).
    pub drag_rate: f64,
    pub m_red: f64,
    /// ∂s/∂L (N/m) and ∂s/∂v_n (kg/s) at rest.
    pub stiffness: f64,
    pub damping: f64,
}

/// The `--set`s of the resting pair (gap floor d_min for lubrication and
/// van der Waals; lubrication through contact or off in overlap).
pub fn resting_sets(k_p: f64, d_min: f64, through_contact: bool) -> Vec<String> {
    vec![
        "dynamics.model=inertial".into(),
        "contact.enabled=true".into(),
        format!("contact.spring_N_m={k_p:e}"),
        format!("contact.restitution={RESTITUTION}"),
        "vdw.enabled=true".into(),
        format!("vdw.min_gap_m={d_min:e}"),
        "lubrication.enabled=true".into(),
        format!("lubrication.min_gap_m={d_min:e}"),
        format!("lubrication.through_contact={through_contact}"),
        "brownian.enabled=false".into(),
        "capillary.model=asymptotic".into(),
    ]
}

/// The pair term of the two particles at distance `l`, normal velocity `vn`.
pub fn pair_term(sim: &Simulation, l: f64, vn: f64) -> Result<PairTerm> {
    let k = sim
        .system()
        .pairs
        .pairs
        .iter()
        .position(|p| *p == [0, 1])
        .ok_or_else(|| Error::Input("the two particles are not a pair".into()))?;
    let f = sim.system().pairs.flags[k];
    Ok(sim
        .system()
        .forces
        .pair_term(&sim.system().particles, f, 0, 1, l, Some(vn)))
}

/// Set up the resting pair for spring `k_p` (N/m) and gap floor `d_min` (m).
pub fn resting_pair(k_p: f64, d_min: f64, opts: &StudyOptions) -> Result<RestingPair> {
    resting_pair_with(k_p, d_min, true, opts)
}

/// As `resting_pair`, with lubrication kept on through contact or not (the
/// scene default: off in overlap, the dashpot alone damps the resting pair).
pub fn resting_pair_with(
    k_p: f64,
    d_min: f64,
    through_contact: bool,
    opts: &StudyOptions,
) -> Result<RestingPair> {
    let mut sets = resting_sets(k_p, d_min, through_contact);
    sets.extend(opts.sets.iter().cloned());
    let r = capfilm::verify::two_particle::load_scene(None, &sets, Some(1e-6))?;
    let rsum = r.radii[0] + r.radii[1];
    if r.n != 2 || r.radii[0] != r.radii[1] {
        return Err(Error::Scene(
            "the stability study needs two equal particles".into(),
        ));
    }
    // place them in overlap so that the short-range pair exists
    let mut sim = Simulation::new(&r)?;
    let c = [sim.y()[0], sim.y()[1]];
    sim.y_mut()[2] = c[0] + rsum;
    sim.y_mut()[3] = c[1];
    sim.rebuild()?;
    // static balance s(L) = 0: the first sign change of s from δ = 0 up
    // (at large overlap the 1/L attraction wins again: that second root is
    // unstable), then bisection
    let s_of = |delta: f64| pair_term(&sim, rsum - delta, 0.0).map(|t| t.s);
    if s_of(0.0)? <= 0.0 {
        return Err(Error::Input(format!(
            "no attraction at touching for k_p = {k_p:e} N/m, d_min = {d_min:e} m"
        )));
    }
    let (mut lo, mut hi) = (0.0, f64::NAN);
    for k in 1..=900 {
        let d = rsum * k as f64 / 1000.0;
        if s_of(d)? < 0.0 {
            hi = d;
            break;
        }
        lo = d;
    }
    if !hi.is_finite() {
        // k_p δ (2R − δ) ≤ k_p R² < 2πγQ²: the 1/L attraction wins at every
        // overlap when k_p < 2πγ sin²φ (equal particles, vdW aside)
        let s = &r.scene;
        let sin_phi = s.capillary.filling_angle_deg.to_radians().sin();
        let k_min = 2.0 * std::f64::consts::PI * s.liquid.surface_tension_n_m * sin_phi * sin_phi;
        return Err(Error::Input(format!(
            "no static balance in overlap for k_p = {k_p:e} N/m, d_min = {d_min:e} m: the capillary \
             attraction 2πγQ²/L exceeds k_p δ at every overlap (a resting contact of equal particles \
             needs k_p > 2πγ sin²φ = {k_min:.4} N/m plus the van der Waals share)"
        )));
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if s_of(mid)? > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * rsum {
            break;
        }
    }
    let overlap = 0.5 * (lo + hi);
    let l_eq = rsum - overlap;
    let t = pair_term(&sim, l_eq, 0.0)?;
    let p = &sim.system().particles;
    let m_red = p.mass[0] * p.mass[1] / (p.mass[0] + p.mass[1]);
    let drag_rate = if sim.system().forces.drag {
        p.zeta[0] / p.mass[0]
    } else {
        0.0
    };
    Ok(RestingPair {
        resolved: r,
        k_p,
        d_min,
        l_eq,
        overlap,
        a: t.ds_dl / m_red,
        b: t.ds_dvn / m_red + drag_rate,
        drag_rate,
        m_red,
        stiffness: t.ds_dl,
        damping: t.ds_dvn,
    })
}

impl RestingPair {
    /// The linear-stability prediction for `m`.
    pub fn predicted(&self, m: Method) -> f64 {
        lin::predicted_dt_max(m, self.a, self.b, self.drag_rate)
    }

    /// Eigenvalues of the pair mode.
    pub fn eigenvalues(&self) -> [lin::C; 2] {
        lin::eigenvalues(self.a, self.b)
    }

    /// The perturbed initial state: u0 = 1e-3 δ_eq, relative velocity −b u0
    /// (exciting the fast mode too), centre-of-mass velocity 0.1 b u0 along y.
    fn initial_state(&self, sim: &Simulation) -> Vec<f64> {
        let mut y = sim.y().to_vec();
        let u0 = PERTURBATION * self.overlap;
        let w0 = -self.b * u0;
        let c = [0.5 * (y[0] + y[2]), y[1]];
        let l = self.l_eq + u0;
        y[0] = c[0] - 0.5 * l;
        y[1] = c[1];
        y[2] = c[0] + 0.5 * l;
        y[3] = c[1];
        let vc = 0.1 * self.b * u0;
        y[4] = -0.5 * w0;
        y[5] = vc;
        y[6] = 0.5 * w0;
        y[7] = vc;
        y
    }

    /// (u, w, E) of a state: separation perturbation, relative normal
    /// velocity, perturbation energy.
    fn perturbation(&self, y: &[f64]) -> (f64, f64, f64) {
        let d = [y[2] - y[0], y[3] - y[1]];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let n = [d[0] / l, d[1] / l];
        let u = l - self.l_eq;
        let w = (y[6] - y[4]) * n[0] + (y[7] - y[5]) * n[1];
        let vc = [0.5 * (y[4] + y[6]), 0.5 * (y[5] + y[7])];
        (
            u,
            w,
            self.a.max(0.0) * u * u + w * w + vc[0] * vc[0] + vc[1] * vc[1],
        )
    }

    /// Whether `m` with fixed step `dt` is stable over `steps` steps.
    pub fn is_stable(&self, m: Method, dt: f64, steps: usize) -> Result<bool> {
        let mut r = self.resolved.clone();
        r.scene.solver.method = m;
        r.scene.solver.dt_s = dt;
        let probe = Simulation::new(&r)?;
        let mut sim = Simulation::with_state(&r, 0.0, probe.y().to_vec())?;
        sim.disable_noise();
        let y0 = self.initial_state(&probe);
        sim.y_mut().copy_from_slice(&y0);
        // no rebuild is needed while resting: the pair list covers the pair
        sim.rebuilder_mut().threshold = 1e-3;
        sim.rebuilder_mut().skin = 2e-3;
        sim.rebuild()?;
        sim.solver_mut().invalidate();
        let (u0, w0, e0) = self.perturbation(sim.y());
        // linear regime: the overlap stays within δ_eq (1 ± 0.1), the
        // velocity within 100× its initial scale
        let u_max = LINEAR_REGIME * u0.abs();
        let w_max = LINEAR_REGIME * w0.abs().max(self.a.max(0.0).sqrt() * u0.abs());
        let (mid_lo, mid_hi, last) = (
            steps * MID_WINDOW_TENTHS.0 / 10,
            steps * MID_WINDOW_TENTHS.1 / 10,
            steps - (steps * LAST_WINDOW_TENTHS / 10).max(1),
        );
        let (mut e_mid, mut e_last) = (0.0f64, 0.0f64);
        for k in 0..steps {
            let t_stop = sim.t() + 2.0 * dt;
            if sim.step(t_stop).is_err() {
                return Ok(false);
            }
            let (u, w, e) = self.perturbation(sim.y());
            if !e.is_finite() || u.abs() > u_max || w.abs() > w_max {
                return Ok(false);
            }
            if (mid_lo..mid_hi).contains(&k) {
                e_mid = e_mid.max(e);
            }
            if k >= last {
                e_last = e_last.max(e);
            }
        }
        Ok(e_last <= ENERGY_FLOOR * e0 || e_last <= ENERGY_GROWTH * e_mid)
    }

    /// Largest stable Δt of `m`, found without using the prediction: from
    /// Δt = 1e-13 s doubling until a run is unstable, then bisection (in
    /// log Δt) to relative width `rel`. Returns the bracket (largest stable,
    /// smallest unstable Δt found) and the number of runs.
    pub fn measured(&self, m: Method, steps: usize, rel: f64) -> Result<Bracket> {
        let mut runs = 0;
        let mut stable = |dt: f64| {
            runs += 1;
            self.is_stable(m, dt, steps)
        };
        let mut lo = DT_START;
        while !stable(lo)? {
            lo *= 0.5;
            if lo < 1e-18 {
                return Ok(Bracket {
                    stable: 0.0,
                    unstable: lo,
                    runs,
                });
            }
        }
        let mut hi = 2.0 * lo;
        while stable(hi)? {
            lo = hi;
            hi *= 2.0;
            if hi > 1e-3 {
                return Ok(Bracket {
                    stable: lo,
                    unstable: f64::INFINITY,
                    runs,
                });
            }
        }
        while hi / lo - 1.0 > rel {
            let mid = (lo * hi).sqrt();
            if stable(mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(Bracket {
            stable: lo,
            unstable: hi,
            runs,
        })
    }
}

/// A measured stability limit: the largest stable and the smallest unstable
/// Δt found (s).
#[derive(Clone, Copy, Debug)]
pub struct Bracket {
    pub stable: f64,
    pub unstable: f64,
    pub runs: usize,
}

impl Bracket {
    /// Geometric midpoint of the bracket.
    pub fn mid(&self) -> f64 {
        (self.stable * self.unstable).sqrt()
    }

    /// Whether `x` lies in the bracket widened by the relative tolerance `tol`.
    pub fn contains(&self, x: f64, tol: f64) -> bool {
        x >= self.stable * (1.0 - tol) && x <= self.unstable * (1.0 + tol)
    }
}

/// Accepted steps of an adaptive run and the local DOPRI5 stability limit.
#[derive(Clone, Debug, Default)]
pub struct StepTrace {
    pub method: String,
    /// (t at the step's end, h, local predicted DOPRI5 limit at the step's start).
    pub steps: Vec<(f64, f64, f64)>,
    pub f_evals: u64,
    pub accepted: u64,
    pub rejected: u64,
    pub jac_evals: u64,
}

/// Run `r` with `method` at `rtol` to `t_end` recording accepted steps and
/// the local linear-stability limit of DOPRI5, x_R / |λ_max| from the pair's
/// (a, b) at the start of each step (inertial), or from the overdamped pair
/// mode λ = −(∂s/∂L)(1/ζ_0 + 1/ζ_1) (`dynamics.model = "overdamped"`: the
/// separation obeys u' = λ u; the viscous terms vanish without velocities).
pub fn step_trace(r: &Resolved, method: Method, rtol: f64, t_end: f64) -> Result<StepTrace> {
    let mut r = r.clone();
    r.scene.solver.method = method;
    r.scene.solver.rtol = rtol;
    r.scene.solver.h_init_s = None;
    let mut sim = Simulation::new(&r)?;
    sim.disable_noise();
    sim.rebuilder_mut().threshold = 1e-3;
    sim.rebuilder_mut().skin = 2e-3;
    sim.rebuild()?;
    let tab =
        lin::tableau_of(Method::Dopri5).ok_or_else(|| Error::Input("no DOPRI5 tableau".into()))?;
    let x_real = lin::real_limit(tab);
    let p = &sim.system().particles;
    let m_red = p.mass[0] * p.mass[1] / (p.mass[0] + p.mass[1]);
    let drag = if sim.system().forces.drag {
        p.zeta[0] / p.mass[0]
    } else {
        0.0
    };
    let overdamped = r.scene.dynamics.model == DynamicsModel::Overdamped;
    let mobility = 1.0 / p.zeta[0] + 1.0 / p.zeta[1];
    let mut tr = StepTrace {
        method: method.name().into(),
        ..StepTrace::default()
    };
    while sim.t() < t_end {
        let y = sim.y();
        let d = [y[2] - y[0], y[3] - y[1]];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let limit = if overdamped {
            let t = pair_term(&sim, l, 0.0)?;
            lin::erk_limit(tab, x_real, &[lin::C::new(-t.ds_dl * mobility, 0.0)])
        } else {
            let vn = ((y[6] - y[4]) * d[0] + (y[7] - y[5]) * d[1]) / l;
            let t = pair_term(&sim, l, vn)?;
            let eig = lin::eigenvalues(t.ds_dl / m_red, t.ds_dvn / m_red + drag);
            lin::erk_limit(tab, x_real, &eig)
        };
        let info = sim.step(t_end)?;
        tr.steps.push((sim.t(), info.h, limit));
    }
    let s = sim.stats();
    tr.f_evals = s.f_evals;
    tr.accepted = s.accepted;
    tr.rejected = s.rejected;
    tr.jac_evals = s.jac_evals;
    Ok(tr)
}

/// The accepted steps (t, h, limit) of `tr` that end in [t0, t1].
pub fn steps_in(tr: &StepTrace, t0: f64, t1: f64) -> impl Iterator<Item = &(f64, f64, f64)> {
    tr.steps.iter().filter(move |s| s.0 >= t0 && s.0 <= t1)
}

/// Median of the accepted steps and of their limits with t in [t0, t1].
pub fn median_in(tr: &StepTrace, t0: f64, t1: f64) -> Option<(f64, f64)> {
    let (mut h, mut lim): (Vec<f64>, Vec<f64>) =
        steps_in(tr, t0, t1).map(|&(_, hh, l)| (hh, l)).unzip();
    if h.is_empty() {
        return None;
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Some((med(&mut h), med(&mut lim)))
}

/// Median step and limit of a trace in the resting phase.
pub fn resting_medians(tr: &StepTrace, rest: (f64, f64)) -> Option<(f64, f64)> {
    median_in(tr, rest.0, rest.1)
}
