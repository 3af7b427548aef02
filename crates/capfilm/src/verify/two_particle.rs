//! Two particles approaching under the lateral capillary force: the numeric
//! contact time (event located on the solver's solution) against references
//! computed inside the code:
//!
//! - overdamped, 1/L: dL/dt = −C/L with C = 2πγ Q_i Q_j (1/ζ_i + 1/ζ_j), so
//!   L(t) = sqrt(L0² − 2Ct) and t_c = (L0² − L_c²)/(2C), L_c = R_i + R_j;
//! - overdamped, K1: t_c = ∫_{L_c}^{L0} dL / (2πγ Q_i Q_j q K1(qL)(1/ζ_i + 1/ζ_j))
//!   by adaptive Gauss–Kronrod quadrature (relative error ≤ 1e-13);
//! - otherwise (inertial, or short-range forces acting before contact): the
//!   stiff solver at rtol 1e-12, cross-checked against `ode_solvers`' Dop853
//!   (an independent implementation) at rtol = atol = 1e-13 on the
//!   non-dimensionalised problem.

use super::quadrature;
use crate::error::{Error, Result};
use crate::forces::capillary::k1;
use crate::forces::CapillaryForm;
use crate::scene::{DynamicsModel, Method, Resolved};
use crate::simulation::Simulation;
use crate::solvers::events::locate;
use crate::solvers::OdeSystem;
use serde::Serialize;
use std::cell::RefCell;

/// Contact time found by a solver.
#[derive(Clone, Debug, Serialize)]
pub struct NumericContact {
    pub contact_time_s: f64,
    pub f_evals: u64,
    pub accepted_steps: u64,
    pub rejected_steps: u64,
    pub method: String,
}

/// Result of `capfilm verify two-particle`.
#[derive(Clone, Debug, Serialize)]
pub struct Verification {
    pub contact_time_s: f64,
    pub reference_contact_time_s: f64,
    pub rel_error: f64,
    pub f_evals: u64,
    pub method: String,
    pub rtol: f64,
    pub dynamics: DynamicsModel,
    pub capillary: String,
    pub reference: String,
    /// Relative difference of the ode_solvers Dop853 cross-check against the
    /// reference (numeric references only).
    pub cross_check_rel: Option<f64>,
    pub l0_m: f64,
    pub radii_m: [f64; 2],
    pub q_per_m: f64,
    pub q_l0: f64,
}

/// Initial centre distance of a checked two-particle scene.
fn l0_of(r: &Resolved) -> f64 {
    match r.scene.particles.positions_m.as_deref() {
        Some([a, b]) => ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt(),
        _ => f64::NAN,
    }
}

/// Distance between the two particles of state y.
fn distance(y: &[f64]) -> f64 {
    let dx = y[2] - y[0];
    let dy = y[3] - y[1];
    (dx * dx + dy * dy).sqrt()
}

fn check_pair(r: &Resolved) -> Result<()> {
    if r.n != 2 {
        return Err(Error::Scene(format!(
            "verify two-particle needs a scene with exactly 2 particles (particles.positions_m), this one has {}",
            r.n
        )));
    }
    if r.scene.particles.positions_m.is_none() {
        return Err(Error::Scene(
            "verify two-particle needs explicit particles.positions_m".into(),
        ));
    }
    if !r.scene.capillary.enabled {
        return Err(Error::Scene(
            "verify two-particle needs capillary.enabled = true".into(),
        ));
    }
    Ok(())
}

/// Integrate until the surface gap closes (L = R_i + R_j) and locate the
/// contact time on the solver's own solution with relative tolerance 1e-14.
pub fn numeric_contact(r: &Resolved) -> Result<NumericContact> {
    contact_then(r, None).map(|(c, _)| c)
}

/// Contact time, then — restarting the solver at the contact event, where
/// the right-hand side jumps (dashpot and lubrication switch) — the overlap
/// R_i + R_j − L at `t_end` if given.
///
/// Up to contact the integration uses the pre-contact force law continued
/// smoothly past d = 0 (contact spring and dashpot off, lubrication kept with
/// its gap floor, which is constant there, as are vdW's), so no trial step
/// ever straddles the jump; the event is located on that smooth solution and
/// the post-contact law takes over from the event state (the piecewise
/// approach of the reference data).
pub fn contact_then(r: &Resolved, t_end: Option<f64>) -> Result<(NumericContact, Option<f64>)> {
    check_pair(r)?;
    let mut before = r.clone();
    before.scene.contact.enabled = false;
    before.scene.lubrication.through_contact = true;
    let mut sim = Simulation::new(&before)?;
    sim.disable_noise();
    let lc = r.radii[0] + r.radii[1];
    let g = move |y: &[f64]| distance(y) - lc;
    let t_max = r.scene.output.t_end_s;
    sim.rebuild()?;
    if g(sim.y()) <= 0.0 {
        return Err(Error::Scene(
            "verify two-particle: the particles start in contact".into(),
        ));
    }
    loop {
        let (t0, y0) = (sim.t(), sim.y().to_vec());
        sim.step(t_max)?;
        if g(sim.y()) <= 0.0 {
            let (t1, y1) = (sim.t(), sim.y().to_vec());
            let (solver, sys) = sim.solver_and_system_mut();
            let (tc, yc) = locate(solver, sys, &g, t0, &y0, t1, &y1, 1e-14)?;
            let mut st = sim.stats();
            let overlap = match t_end {
                Some(te) => {
                    // the post-contact law from the event state
                    let mut after = Simulation::with_state(r, tc, yc)?;
                    after.disable_noise();
                    after.rebuild()?;
                    after.advance_to(te)?;
                    let s2 = after.stats();
                    st.f_evals += s2.f_evals;
                    st.accepted += s2.accepted;
                    st.rejected += s2.rejected;
                    Some(lc - distance(after.y()))
                }
                None => None,
            };
            let contact = NumericContact {
                contact_time_s: tc,
                f_evals: st.f_evals,
                accepted_steps: st.accepted,
                rejected_steps: st.rejected,
                method: sim.solver().name().to_string(),
            };
            return Ok((contact, overlap));
        }
        if sim.t() >= t_max {
            return Err(Error::Scene(format!(
                "verify two-particle: no contact before output.t_end_s = {t_max:e} s (L = {:e} m); raise output.t_end_s",
                distance(sim.y())
            )));
        }
    }
}

/// The closed-form or quadrature reference of the overdamped approach, if
/// the scene has no force other than capillary attraction and drag acting
/// before contact.
pub fn analytic_reference(r: &Resolved) -> Result<Option<(f64, String)>> {
    check_pair(r)?;
    let s = &r.scene;
    if s.dynamics.model != DynamicsModel::Overdamped
        || (s.vdw.enabled && s.vdw.hamaker_j > 0.0)
        || s.particles.velocities_m_s.is_some()
    {
        return Ok(None);
    }
    let (sys, _) = crate::setup::build_system(r)?;
    let cap = sys
        .forces
        .capillary
        .as_ref()
        .ok_or_else(|| Error::Scene("verify two-particle needs the capillary force".into()))?;
    let p = &sys.particles;
    let mob = 1.0 / p.zeta[0] + 1.0 / p.zeta[1];
    let qq = cap.charge[0] * cap.charge[1];
    let l0 = l0_of(r);
    let lc = r.radii[0] + r.radii[1];
    Ok(Some(match cap.form {
        CapillaryForm::Asymptotic => {
            let c = cap.two_pi_gamma * qq * mob;
            (
                (l0 * l0 - lc * lc) / (2.0 * c),
                "closed form L(t) = sqrt(L0² − 2Ct)".to_string(),
            )
        }
        CapillaryForm::Bessel => {
            let q = cap.q;
            let rate = move |l: f64| cap.two_pi_gamma * qq * q * k1(q * l) * mob;
            let (t, err) = quadrature::integrate(&|l| 1.0 / rate(l), lc, l0, 1e-13);
            (
                t,
                format!(
                    "Gauss–Kronrod quadrature of ∫ dL / rate(L) (error estimate {:.1e} relative)",
                    err / t
                ),
            )
        }
    }))
}

/// The numeric reference: the stiff solver at rtol 1e-12.
pub fn stiff_reference(r: &Resolved) -> Result<NumericContact> {
    let mut tight = r.clone();
    tight.scene.solver.method = Method::Rodas4;
    tight.scene.solver.rtol = 1e-12;
    tight.scene.solver.h_init_s = None;
    numeric_contact(&tight)
}

struct OdeWrap {
    sys: RefCell<crate::dynamics::ParticleSystem>,
    len: f64,
    time: f64,
    buf: RefCell<(Vec<f64>, Vec<f64>)>,
    half: usize,
}

impl ode_solvers::System<f64, ode_solvers::DVector<f64>> for OdeWrap {
    fn system(&self, _x: f64, y: &ode_solvers::DVector<f64>, dy: &mut ode_solvers::DVector<f64>) {
        // y holds positions / len and velocities · time / len
        let mut b = self.buf.borrow_mut();
        let (ys, dys) = &mut *b;
        let n = y.len();
        for q in 0..n {
            ys[q] = if q < self.half {
                y[q] * self.len
            } else {
                y[q] * self.len / self.time
            };
        }
        self.sys.borrow_mut().rhs(0.0, ys, dys);
        for q in 0..n {
            dy[q] = if q < self.half {
                dys[q] * self.time / self.len
            } else {
                dys[q] * self.time * self.time / self.len
            };
        }
    }
}

/// Cross-check of a contact time with `ode_solvers` Dop853: integrate to
/// `t_ref` and convert the gap left there into a time difference
/// Δt = (L(t_ref) − L_c)/|dL/dt|. Returns Δt / t_ref.
pub fn dop853_cross_check(r: &Resolved, t_ref: f64) -> Result<f64> {
    let y0 = crate::setup::initial_state(r)?;
    let sys = system_at(r, &y0)?;
    let len = distance(&y0);
    let half = 4;
    let dim = y0.len();
    let wrap = OdeWrap {
        sys: RefCell::new(sys),
        len,
        time: t_ref,
        buf: RefCell::new((vec![0.0; dim], vec![0.0; dim])),
        half,
    };
    let ys: Vec<f64> = y0
        .iter()
        .enumerate()
        .map(|(q, v)| if q < half { v / len } else { v * t_ref / len })
        .collect();
    let mut solver = ode_solvers::Dop853::from_param(
        wrap,
        0.0,
        1.0,
        1.0,
        ode_solvers::DVector::from_vec(ys),
        1e-13,
        1e-13,
        0.9,
        0.0,
        0.333,
        6.0,
        1.0,
        0.0,
        10_000_000,
        u32::MAX,
        ode_solvers::dop_shared::OutputType::Sparse,
    );
    solver
        .integrate()
        .map_err(|e| Error::Solver(format!("ode_solvers Dop853 cross-check failed: {e:?}")))?;
    let yend = solver
        .y_out()
        .last()
        .ok_or_else(|| Error::Solver("ode_solvers Dop853 returned no output".into()))?;
    let y: Vec<f64> = yend
        .iter()
        .enumerate()
        .map(|(q, v)| if q < half { v * len } else { v * len / t_ref })
        .collect();
    let lc = r.radii[0] + r.radii[1];
    let gap = distance(&y) - lc;
    // dL/dt from the state (inertial) or from f (overdamped)
    let wrap = solver_system(r, &y)?;
    Ok(gap / wrap.abs() / t_ref)
}

/// The particle system of a two-particle scene with its pair list built at
/// state y (the list never changes for two particles).
fn system_at(r: &Resolved, y: &[f64]) -> Result<crate::dynamics::ParticleSystem> {
    let (mut sys, _) = crate::setup::build_system(r)?;
    let x = crate::system::as_points(&y[..4]).to_vec();
    let mut rb = crate::neighbors::rebuild::Rebuilder::new(
        crate::scene::RebuildPolicy::Displacement,
        1.0,
        1.0,
        crate::setup::screening(r),
        sys.forces.pair_ranges(&sys.particles),
    );
    let pl = rb.build(&x, &sys.particles, &sys.bbox)?;
    sys.set_pairs(pl);
    Ok(sys)
}

/// dL/dt at state y.
fn solver_system(r: &Resolved, y: &[f64]) -> Result<f64> {
    let mut sys = system_at(r, y)?;
    let mut dy = vec![0.0; y.len()];
    sys.rhs(0.0, y, &mut dy);
    let d = [y[2] - y[0], y[3] - y[1]];
    let l = distance(y);
    Ok((d[0] * (dy[2] - dy[0]) + d[1] * (dy[3] - dy[1])) / l)
}

/// `capfilm verify two-particle`: numeric contact time against the best
/// available reference.
pub fn verify(r: &Resolved) -> Result<Verification> {
    let num = numeric_contact(r)?;
    let (reference, name, cross) = match analytic_reference(r)? {
        Some((t, name)) => (t, name, None),
        None => {
            let st = stiff_reference(r)?;
            let cross = dop853_cross_check(r, st.contact_time_s)?;
            (
                st.contact_time_s,
                "rodas4 at rtol 1e-12 (cross-checked with ode_solvers Dop853 at rtol 1e-13)"
                    .to_string(),
                Some(cross),
            )
        }
    };
    let (_, choices) = crate::setup::build_system(r)?;
    let l0 = l0_of(r);
    Ok(Verification {
        contact_time_s: num.contact_time_s,
        reference_contact_time_s: reference,
        rel_error: (num.contact_time_s - reference).abs() / reference,
        f_evals: num.f_evals,
        method: num.method,
        rtol: r.scene.solver.rtol,
        dynamics: r.scene.dynamics.model,
        capillary: choices.capillary,
        reference: name,
        cross_check_rel: cross,
        l0_m: l0,
        radii_m: [r.radii[0], r.radii[1]],
        q_per_m: choices.q_per_m,
        q_l0: choices.q_per_m * l0,
    })
}

/// The embedded default scene of `verify two-particle` (reference case A).
pub const DEFAULT_SCENE: &str = include_str!("../../data/scenes/two-particle.toml");

/// Load the verify scene (file or embedded default) with overrides and an
/// optional centre distance L0 (particles placed on a horizontal line in
/// the middle of a box wide enough for them).
pub fn load_scene(
    path: Option<&std::path::Path>,
    sets: &[String],
    l0: Option<f64>,
) -> Result<Resolved> {
    let mut scene = match path {
        Some(_) => crate::scene::load(path, sets)?,
        None => crate::scene::Scene::from_toml_with_sets(
            DEFAULT_SCENE,
            "the embedded two-particle scene",
            sets,
        )?,
    };
    if let Some(l0) = l0 {
        if !(l0.is_finite() && l0 > 0.0) {
            return Err(Error::Scene(format!(
                "--l0 = {l0} is out of range: the centre distance must be finite and > 0 (m)"
            )));
        }
        let r_max = scene.particles.radii_m.iter().cloned().fold(0.0, f64::max);
        let side = scene.bbox.side_m.unwrap_or(0.0).max(2.0 * l0 + 8.0 * r_max);
        let c = 0.5 * side;
        scene.bbox.side_m = Some(side);
        scene.particles.positions_m = Some(vec![[c - 0.5 * l0, c], [c + 0.5 * l0, c]]);
    }
    scene.resolve()
}

// ---------------------------------------------------------------------------
// Small helpers for the studies (the reference cases, case scenes and
// trajectories are in `two_particle_cases.rs`).

/// Centre distance of the two particles in state y.
pub fn pair_distance(y: &[f64]) -> f64 {
    distance(y)
}
