//! Scene → system: the force field with the model level each force needs,
//! the particle system, its initial state, and the solver. Every model
//! choice made here is recorded in [`ModelChoices`] (written to
//! `summary.json` and printed by `scene show`).

use crate::dynamics::{
    ParticleSystem, Resistance, LUMPED_PAIR_FRACTION, LUMPED_PAIR_H_LAMBDA, STIFF_PAIR_FRACTION,
};
use crate::error::{Error, Result};
use crate::forces::capillary::taper::{
    HALF_BOX_TAPER_FRACTION, JACOBIAN_REACH_DIAMETERS, NEAR_REACH_DIAMETERS, NEAR_TAPER_FRACTION,
    TAPER_FRACTION,
};
use crate::forces::capillary::{FarField, Taper};
use crate::forces::{
    capillary, contact, vertical, Capillary, CapillaryForm, Contact, ForceField, Lubrication, Vdw,
};
use crate::init::initial_positions;
use crate::neighbors::Screening;
use crate::scene::{
    CandidatesSpec, CapillaryModel, ControllerChoice, DynamicsModel, ErrorEstimateChoice,
    InnerJacobianChoice, JacobianChoice, Method, NoiseCoupling, OverdampedLubrication, Resolved,
    ScreeningSpec,
};
use crate::solvers::controller::ControlOptions;
use crate::solvers::erk::Erk;
use crate::solvers::multirate::Multirate;
use crate::solvers::rosenbrock::{Rosenbrock, Scheme};
use crate::solvers::tableau::{DOP853, DOPRI5, EULER, HEUN, RK4};
use crate::solvers::verlet::Verlet;
use crate::solvers::Solver;
use crate::system::{Particles, SimBox};
use serde::Serialize;

/// The model levels chosen for a scene and why.
#[derive(Clone, Debug, Serialize)]
pub struct ModelChoices {
    pub dynamics: DynamicsModel,
    /// "bessel", "asymptotic" or "off".
    pub capillary: String,
    /// q in 1/m.
    pub q_per_m: f64,
    /// Largest centre distance a pair can have (bound used by `auto`), m.
    pub max_pair_distance_m: f64,
    /// q times that distance.
    pub max_ql: f64,
    /// |qL K1(qL) − 1| at the largest qL: worst relative error of 1/L.
    pub asymptote_worst_rel_error: f64,
    /// Solver actually used (e.g. `verlet` maps to `heun` when overdamped).
    pub method: String,
    /// Vertical capillary force of each species, N (reported, not integrated).
    pub vertical_force_n: Vec<(f64, f64)>,
    /// Free-text notes on every reduction of the model.
    pub notes: Vec<String>,
}

/// Build the force field and the particle system of a resolved scene.
pub fn build_system(r: &Resolved) -> Result<(ParticleSystem, ModelChoices)> {
    let s = &r.scene;
    let particles = Particles::new(
        r.radii.clone(),
        r.species.clone(),
        s.particles.density_kg_m3,
        s.liquid.viscosity_pa_s,
    );
    let bbox = SimBox::new(r.side, s.bbox.boundary);
    let model = s.dynamics.model;
    let inertial = model == DynamicsModel::Inertial;
    let mut notes = Vec::new();
    let gamma = s.liquid.surface_tension_n_m;
    let q = s
        .capillary
        .inverse_capillary_length_per_m
        .unwrap_or_else(|| (s.liquid.density_kg_m3 * s.liquid.gravity_m_s2 / gamma).sqrt());
    let l_max = bbox
        .max_pair_distance()
        .unwrap_or(r.side * std::f64::consts::SQRT_2);
    let max_ql = q * l_max;
    let worst = capillary::asymptote_error(max_ql);
    let mut ff = ForceField::default();
    let cap_name;
    if s.capillary.enabled {
        let form = match s.capillary.model {
            CapillaryModel::Bessel => CapillaryForm::Bessel,
            CapillaryModel::Asymptotic => CapillaryForm::Asymptotic,
            CapillaryModel::Auto => {
                let f = if q == 0.0 || worst < s.capillary.auto_tolerance {
                    CapillaryForm::Asymptotic
                } else {
                    CapillaryForm::Bessel
                };
                notes.push(format!(
                    "capillary.model = auto chose {}: the largest qL is {max_ql:.3e} (q = {q:.4e} /m, L ≤ {l_max:.3e} m{}), where 1/L differs from K1 by {worst:.2e} relative ({} the tolerance {:.1e})",
                    if f == CapillaryForm::Asymptotic { "asymptotic (1/L)" } else { "bessel (K1)" },
                    if bbox.is_periodic() { ", half the box diagonal" } else { ", the box diagonal" },
                    if worst < s.capillary.auto_tolerance { "below" } else { "not below" },
                    s.capillary.auto_tolerance
                ));
                f
            }
        };
        if form == CapillaryForm::Bessel && q == 0.0 {
            return Err(Error::Scene("capillary.model = \"bessel\" needs q > 0 (liquid.gravity_m_s2 > 0 or capillary.inverse_capillary_length_per_m)".into()));
        }
        let sin_phi = s.capillary.filling_angle_deg.to_radians().sin();
        let (taper, far) = capillary_pairs(r, &bbox, particles.max_radius())?;
        notes.push(candidates_description(r));
        ff.capillary = Some(Capillary {
            two_pi_gamma: 2.0 * std::f64::consts::PI * gamma,
            q,
            charge: r.radii.iter().map(|&rad| rad * sin_phi).collect(),
            form,
            taper,
            far,
        });
        cap_name = match form {
            CapillaryForm::Bessel => "bessel",
            CapillaryForm::Asymptotic => "asymptotic",
        }
        .to_string();
    } else {
        cap_name = "off".into();
    }
    if s.contact.enabled {
        let damped = s.contact.damping && inertial;
        let beta = if damped {
            contact::beta_from_restitution(s.contact.restitution)
        } else {
            0.0
        };
        ff.contact = Some(Contact::new(
            s.contact.spring_n_m,
            beta,
            s.contact.switch_width_m,
        ));
        if s.contact.switch_width_m > 0.0 {
            notes.push(format!(
                "contact: the spring's onset bridged C¹ over gaps within ±{:.3e} m (contact.switch_width_m, a model option; the paper's onset is sharp)",
                s.contact.switch_width_m
            ));
        }
        if s.contact.damping && !inertial {
            notes.push("overdamped model: the contact dashpot (a velocity-dependent pair force) is not represented in ζ r' = ΣF and is off".into());
        }
    }
    if s.vdw.enabled && s.vdw.hamaker_j > 0.0 {
        ff.vdw = Some(Vdw::new(
            s.vdw.hamaker_j,
            s.vdw.min_gap_m,
            s.vdw.cutoff_gap_m.unwrap_or(particles.min_radius()),
            s.vdw.switch_width_m,
        ));
        if s.vdw.switch_width_m > 0.0 {
            notes.push(format!(
                "vdw: the gap floor bridged C¹ over gaps within ±{:.3e} m of vdw.min_gap_m (vdw.switch_width_m, a model option; the paper's floor is sharp)",
                s.vdw.switch_width_m
            ));
        }
    }
    let mut resistance = None;
    if s.lubrication.enabled {
        let law = Lubrication {
            six_pi_mu: 6.0 * std::f64::consts::PI * s.liquid.viscosity_pa_s,
            min_gap: s.lubrication.min_gap_m,
            range_factor: s.lubrication.range_over_reduced_radius,
            through_contact: s.lubrication.through_contact,
            overlap_ramp: s.lubrication.overdamped_ramp_m,
        };
        if inertial {
            ff.lubrication = Some(law);
        } else if s.lubrication.overdamped == OverdampedLubrication::Resistance {
            // in the force field for its constants and its reach (the
            // short-range list), left out of the force sum without
            // velocities; the resistance solve applies it
            ff.lubrication = Some(law);
            resistance = Some(Resistance::new(law, particles.len()));
            notes.push("overdamped model: lubrication as a pair resistance (lubrication.overdamped = \"resistance\", docs/DESIGN.md §2): Z(x) x' = ΣF + the Stokes drag's Brownian force, Z = diag(ζ) plus c(d) n nᵀ on each lubricated pair's relative normal motion, solved at every evaluation group by group; the noise-induced drift of the position-dependent Z (of order k_B T / d) is left out".into());
        } else {
            notes.push("overdamped model: lubrication (a velocity-dependent pair force) is not represented in ζ r' = ΣF and is off (lubrication.overdamped = \"off\"; \"resistance\" holds it as a pair resistance)".into());
        }
    }
    ff.drag = inertial;
    let vertical_force_n = r
        .species_radii
        .iter()
        .map(|&rad| {
            (
                rad,
                vertical::force(
                    gamma,
                    rad,
                    s.capillary.filling_angle_deg,
                    s.capillary.contact_angle_deg,
                ),
            )
        })
        .collect();
    let method = effective_method(s.solver.method, model);
    if method != s.solver.method {
        notes.push(format!(
            "solver.method = {} on the overdamped model: there are no velocities to stagger, so the second-order explicit {} is used",
            s.solver.method.name(),
            method.name()
        ));
    }
    notes.extend(advisories(r));
    if s.solver.method == Method::Multirate {
        let r_min = r.radii.iter().cloned().fold(f64::INFINITY, f64::min);
        notes.push(format!(
            "solver: multirate ROS34PW2 (docs/DESIGN.md §17): macro steps bounded to {:.3e} m of motion per unknown ({} × the short-range skin, neighbors.skin_fraction = {}), {:.0} % of the unknowns refined per macro step aimed at, the refined ones sub-stepped with a partial right-hand side; W-matrix {}",
            crate::solvers::multirate::displacement_bound(s.neighbors.skin_fraction * r_min),
            crate::solvers::multirate::BOUND_SKINS,
            s.neighbors.skin_fraction,
            100.0 * s.solver.refine_fraction,
            match stiff_w(r) {
                Some(k) => format!("of the stiff short-range pairs only (stiffness above {k:.1e} N/m at each list build, {STIFF_PAIR_FRACTION:e} of the contact spring; a pair that turns stiff while the pattern lacks it is lumped onto its particles' diagonal blocks up to {:.1e} N/m, {LUMPED_PAIR_FRACTION:e} of the spring, and h·k·(1/ζ_i + 1/ζ_j) ≤ {LUMPED_PAIR_H_LAMBDA} at the macro step h)", lump_w(r).unwrap_or(0.0)),
                None if short_range_w(r) => "of the short-range pairs only".into(),
                None => "of every pair".into(),
            }
        ));
        if s.brownian.enabled {
            let c = s.brownian.coupling;
            notes.push(match c.for_method(s.solver.method) {
                NoiseCoupling::Drift => format!(
                    "Brownian increments drift-coupled (brownian.coupling = {}{}, docs/DESIGN.md §4): over each attempted macro step ΔW/h of the Brownian motion enters the drift as a constant forcing (a bridged stream, or the replayable path with brownian.replayable = true); --set brownian.coupling=split adds them after each step instead (Euler–Maruyama splitting)",
                    c.name(),
                    if c == NoiseCoupling::Auto { " → drift" } else { "" }
                ),
                _ => format!(
                    "Brownian increments added after each macro step (brownian.coupling = {}: Euler–Maruyama splitting, docs/DESIGN.md §4)",
                    c.name()
                ),
            });
        }
        // (multirate takes the overdamped model only: validation refuses the other)
        notes.push(format!(
            "solver.method = multirate on the overdamped model is the default: the fastest method whose final IOF, NBL and g(r) contact peak match the paper's scheme over 4 seeds on the paper scene (validation/performance/TARGETS.md); the paper's scheme is --set {}",
            crate::scene::PAPER_SCHEME[..crate::scene::PAPER_SCHEME_KEYS].join(" --set ")
        ));
    }
    let mut sys = ParticleSystem::new(particles, bbox, ff, model);
    sys.resistance = resistance;
    sys.jacobian_short_range_only = short_range_w(r);
    sys.jacobian_stiff_min = stiff_w(r);
    sys.jacobian_lump_max = lump_w(r);
    Ok((
        sys,
        ModelChoices {
            dynamics: model,
            capillary: cap_name,
            q_per_m: q,
            max_pair_distance_m: l_max,
            max_ql,
            asymptote_worst_rel_error: worst,
            method: method.name().to_string(),
            vertical_force_n,
            notes,
        },
    ))
}

/// The method actually run: `verlet` on the overdamped model is Heun.
pub fn effective_method(m: Method, model: DynamicsModel) -> Method {
    match (m, model) {
        (Method::Verlet, DynamicsModel::Overdamped) => Method::Heun,
        (m, _) => m,
    }
}

/// Name of the scene's screening rule as the scene key spells it
/// (`scene show`).
pub fn screening_name(r: &Resolved) -> &'static str {
    match r.scene.capillary.screening {
        ScreeningSpec::None => "none",
        ScreeningSpec::Gabriel => "gabriel",
        ScreeningSpec::LineOfSight => "line-of-sight",
    }
}

/// The taper and far field of the scene's capillary candidate set
/// (`capillary.neighbors`, docs/DESIGN.md §15), with the checks that need
/// the box and the radii.
fn capillary_pairs(
    r: &Resolved,
    bbox: &SimBox,
    r_max: f64,
) -> Result<(Option<Taper>, Option<FarField>)> {
    let c = &r.scene.capillary;
    let half_box = 0.5 * r.side;
    Ok(match c.neighbors {
        CandidatesSpec::Delaunay => (None, None),
        CandidatesSpec::Cutoff => {
            let t = Taper::at(c.cutoff_m, TAPER_FRACTION);
            let least = 2.0 * r_max / (1.0 - TAPER_FRACTION);
            if t.r_in < 2.0 * r_max {
                return Err(Error::Scene(format!(
                    "capillary.cutoff_m = {:e} is out of range: must be ≥ 2 R_max / (1 − {TAPER_FRACTION}) = {least:.4e} m, so that touching pairs feel the untapered force",
                    c.cutoff_m
                )));
            }
            if bbox.is_periodic() && c.cutoff_m > half_box {
                return Err(Error::Scene(format!(
                    "capillary.cutoff_m = {:e} is out of range: must be ≤ half the periodic box side, {half_box:.4e} m (minimum image)",
                    c.cutoff_m
                )));
            }
            (Some(t), None)
        }
        CandidatesSpec::All => {
            let near = Taper::at(NEAR_REACH_DIAMETERS * 2.0 * r_max, NEAR_TAPER_FRACTION);
            let half = bbox
                .is_periodic()
                .then(|| Taper::at(half_box, HALF_BOX_TAPER_FRACTION));
            if let Some(h) = half {
                if h.r_in < near.r_out {
                    return Err(Error::Scene(format!(
                        "box.side_m = {:e} is too small for capillary.neighbors = \"all\": (1 − {HALF_BOX_TAPER_FRACTION}) × half the side must be ≥ the near reach {NEAR_REACH_DIAMETERS} × 2 R_max = {:.4e} m",
                        r.side, near.r_out
                    )));
                }
            }
            (
                Some(near),
                Some(FarField {
                    theta: c.tree_theta,
                    near,
                    half,
                }),
            )
        }
    })
}

/// One line naming the capillary candidate set and screening rule
/// (`scene show`, `summary.json` notes).
pub fn candidates_description(r: &Resolved) -> String {
    let c = &r.scene.capillary;
    let rule = screening_name(r);
    match c.neighbors {
        CandidatesSpec::Delaunay => {
            format!("capillary pairs: Delaunay edges (capillary.neighbors = \"delaunay\"), screening = {rule}")
        }
        CandidatesSpec::Cutoff => format!(
            "capillary pairs: every pair closer than capillary.cutoff_m = {:e} m (cell list), the force tapered (C¹) from {:e} m, screening = {rule}; pairs beyond {JACOBIAN_REACH_DIAMETERS} × 2 R_max at a build are left out of the Jacobian",
            c.cutoff_m,
            (1.0 - TAPER_FRACTION) * c.cutoff_m
        ),
        CandidatesSpec::All => format!(
            "capillary pairs: all pairs (pairwise superposition, screening = {rule}); within {NEAR_REACH_DIAMETERS} × 2 R_max summed directly, beyond by a Barnes–Hut tree (θ = {}){}",
            c.tree_theta,
            if r.scene.bbox.boundary == crate::system::Boundary::Periodic {
                format!("; periodic images: the force tapered (C¹) over the last {} of half the box side", HALF_BOX_TAPER_FRACTION)
            } else {
                String::new()
            }
        ),
    }
}

/// Screening rule of the scene.
pub fn screening(r: &Resolved) -> Screening {
    match r.scene.capillary.screening {
        ScreeningSpec::None => Screening::None,
        ScreeningSpec::Gabriel => Screening::Gabriel,
        ScreeningSpec::LineOfSight => Screening::LineOfSight,
    }
}

/// The initial state y0 of a resolved scene.
pub fn initial_state(r: &Resolved) -> Result<Vec<f64>> {
    let pos = initial_positions(r)?;
    let n = r.n;
    let mut y = Vec::with_capacity(4 * n);
    for p in &pos {
        y.push(p[0]);
        y.push(p[1]);
    }
    if r.scene.dynamics.model == DynamicsModel::Inertial {
        match &r.scene.particles.velocities_m_s {
            Some(v) => {
                for q in v {
                    y.push(q[0]);
                    y.push(q[1]);
                }
            }
            None => y.extend(std::iter::repeat_n(0.0, 2 * n)),
        }
    }
    Ok(y)
}

/// The tolerance of the reproduction protocol and of the Rosenbrock
/// methods' advice: the loosest the timestep study (`validation/timestep`)
/// ran the Rosenbrock methods at, where IOF, NBL and g(r) stay within the
/// seed spread.
pub const LOOSEST_MATCHING_RTOL: f64 = 1e-2;

/// The default tolerance (`solver.rtol`), the default method's (multirate
/// on the overdamped model): its IOF, NBL and g(r) matched the paper's
/// scheme's at 3e-2 on the paper scene in every `TARGETS.md` run since
/// stop 29 and up to 1e-1 at the timestep study's size (500 particles);
/// on the paper scene 1e-1 misses the g(r) contact peak's height and is
/// hardly faster, the macro steps being held by the displacement bound and
/// the outputs there (docs/DESIGN.md §17, "Stop 32"). So 3e-2 is also
/// where the multirate advice on costly tolerances starts. A Rosenbrock
/// method at this tolerance is past the loosest one the timestep study ran
/// it at ([`LOOSEST_MATCHING_RTOL`]), and [`advisories`] says so
/// ([`rtol_range`]).
pub const DEFAULT_RTOL: f64 = 3e-2;

/// The loosest tolerance the timestep study checked the default method at
/// on the many-particle scene (its own family: 1e-3 … 1e-1, every one
/// matching); also the largest `solver.rtol` a scene may set.
pub const MULTIRATE_LOOSEST_CHECKED_RTOL: f64 = 1e-1;

/// A method's tolerances on the many-particle scene, for [`advisories`]:
/// the one below which steps are spent without changing the observables,
/// and the loosest one the timestep study checked its observables at when
/// a scene may set a looser one (multirate: `None`, its family reaches the
/// largest allowed rtol, [`MULTIRATE_LOOSEST_CHECKED_RTOL`]); `None` for a
/// method whose tolerance the study did not vary.
pub fn rtol_range(m: Method) -> Option<(f64, Option<f64>)> {
    match m {
        Method::Multirate => Some((DEFAULT_RTOL, None)),
        Method::Rosenbrock | Method::Ros34pw2 | Method::Ros3p | Method::Rodas4 => {
            Some((LOOSEST_MATCHING_RTOL, Some(LOOSEST_MATCHING_RTOL)))
        }
        _ => None,
    }
}

/// The stiffest pair law of a scene, for an equal pair of the smallest
/// particles: (k, m_ij, ζ) with k = max(k_p, vdW stiffness at the gap floor
/// A R_ij / (3 d_min³)), the reduced mass m/2 and the drag ζ of one particle.
/// Its ω = √(k/m_ij) and λ = 2k/ζ bound the explicit methods' steps.
pub fn stiffest_pair_law(r: &Resolved) -> (f64, f64, f64) {
    let s = &r.scene;
    let rad = r.radii.iter().cloned().fold(f64::INFINITY, f64::min);
    let r_red = 0.5 * rad;
    let k_vdw = if s.vdw.enabled {
        s.vdw.hamaker_j * r_red / (3.0 * s.vdw.min_gap_m.powi(3))
    } else {
        0.0
    };
    let k = k_vdw.max(if s.contact.enabled {
        s.contact.spring_n_m
    } else {
        0.0
    });
    let m = s.particles.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * rad.powi(3);
    let zeta = 6.0 * std::f64::consts::PI * s.liquid.viscosity_pa_s * rad;
    (k, 0.5 * m, zeta)
}

/// The words of the advice line of an explicit method held at its stability
/// limit ([`advisories`]); `capfilm study performance --defaults` reads a
/// run's advice for them.
pub const PINNED_ADVICE: &str = "is held at its explicit stability limit";

/// One-line advice on a many-particle scene's solver settings (also in the
/// model notes; `capfilm run` prints them first): an explicit adaptive
/// method on the inertial model is held at its stability limit, a
/// Rosenbrock or multirate tolerance below the first of [`rtol_range`]
/// costs steps without changing the observables, and a Rosenbrock one above
/// its second was not checked by the timestep study.
pub fn advisories(r: &Resolved) -> Vec<String> {
    let s = &r.scene;
    let mut out = Vec::new();
    if r.n <= SMALL_SYSTEM {
        return out;
    }
    let m = effective_method(s.solver.method, s.dynamics.model);
    if matches!(m, Method::Dopri5 | Method::Dop853) && s.dynamics.model == DynamicsModel::Inertial {
        let (k, m_red, _) = stiffest_pair_law(r);
        if k > 0.0 {
            let omega = (k / m_red).sqrt();
            out.push(format!(
                "advice: {} on the inertial model {PINNED_ADVICE} by the stiffest pair law (k = {k:.3} N/m, ω = √(k/m_ij) = {omega:.3e} /s: steps of order 1/ω = {:.2e} s whatever solver.rtol); solver.method = \"rosenbrock\" (implicit) or dynamics.model = \"overdamped\" avoids it",
                m.name(),
                1.0 / omega
            ));
        }
    }
    if matches!(m, Method::Rosenbrock | Method::Ros34pw2)
        && s.dynamics.model == DynamicsModel::Inertial
        && s.lubrication.enabled
        && !s.lubrication.through_contact
    {
        out.push(format!(
            "advice: {} on the inertial model meets the jump from lubrication to the contact dashpot at touching (lubrication.through_contact = false) at every contact, and its error control takes tiny steps there: on the paper scene to 10 µs it takes more than 10× the paper's scheme's wall time (validation/performance/DEFAULTS.md; with lubrication.through_contact = true and rtol 1e-1 it ran at about the paper's scheme's speed, validation/performance/REPORT.md); dynamics.model = \"overdamped\" with solver.method = \"multirate\" (the default) avoids it",
            m.name()
        ));
    }
    if matches!(m, Method::Ros3p | Method::Rodas4) {
        out.push(format!(
            "advice: {} is not a W-method: it needs the exact Jacobian of every pair, factorised by sparse LU at every step, which on a many-particle scene costs more than its steps save (the paper scene to 10 µs: slower than the paper's scheme, validation/performance/DEFAULTS.md); solver.method = \"multirate\" or \"rosenbrock\" (W-methods with the short-range W-matrix) is faster there",
            m.name()
        ));
    }
    if let Some((enough, checked)) = rtol_range(m) {
        let order = if m == Method::Rodas4 { 4.0 } else { 3.0 };
        if s.solver.rtol < enough {
            out.push(format!(
                "advice: solver.rtol = {:e} is below {enough:e}, a tolerance at which every {} setting of the timestep study gave the same IOF, NBL and g(r) on the many-particle scene (validation/timestep); a method of order {order} takes about (rtol ratio)^(1/{order}) = {:.1}× the steps there, where they are set by accuracy",
                s.solver.rtol,
                if m == Method::Multirate { "multirate" } else { "Rosenbrock" },
                (enough / s.solver.rtol).powf(1.0 / order)
            ));
        } else if let Some(checked) = checked.filter(|&c| s.solver.rtol > c) {
            out.push(format!(
                "advice: solver.rtol = {:e} is above {checked:e}, the loosest tolerance at which the timestep study checked a Rosenbrock method's IOF, NBL and g(r) on the many-particle scene (its ROS34PW2 rows, validation/timestep); --set solver.rtol={checked:e} runs at the checked one",
                s.solver.rtol
            ));
        }
    }
    out
}

/// Whether the W-matrix holds the short-range pair blocks only
/// (`solver.jacobian = "short-range"`, docs/DESIGN.md §17): set so, or
/// `auto-short-range` (the default) for the W-methods (ros34pw2 alias
/// rosenbrock, multirate) above [`SMALL_SYSTEM`] particles — the default
/// method's configuration in `validation/performance/TARGETS.md`; at or
/// below it, for the other methods, and under `auto` every pair is kept.
pub fn short_range_w(r: &Resolved) -> bool {
    match r.scene.solver.jacobian {
        JacobianChoice::ShortRange | JacobianChoice::StiffShortRange => true,
        JacobianChoice::AutoShortRange => {
            matches!(
                effective_method(r.scene.solver.method, r.scene.dynamics.model),
                Method::Multirate | Method::Rosenbrock | Method::Ros34pw2
            ) && r.n > SMALL_SYSTEM
        }
        _ => false,
    }
}

/// The smallest pair stiffness (N/m) the short-range W-matrix keeps
/// (`ParticleSystem::jacobian_stiff_min`): [`STIFF_PAIR_FRACTION`] of the
/// contact spring for `solver.jacobian = "stiff-short-range"`, or
/// `auto-short-range` (the default) on multirate above [`SMALL_SYSTEM`]
/// particles (docs/DESIGN.md §17, "Stop 29"); `None`: every short-range
/// pair.
pub fn stiff_w(r: &Resolved) -> Option<f64> {
    let stiff = match r.scene.solver.jacobian {
        JacobianChoice::StiffShortRange => true,
        JacobianChoice::AutoShortRange => {
            r.scene.solver.method == Method::Multirate && r.n > SMALL_SYSTEM
        }
        _ => false,
    };
    (stiff && short_range_w(r)).then_some(STIFF_PAIR_FRACTION * r.scene.contact.spring_n_m)
}

/// The largest stiffness (N/m) of a pair lumped onto the diagonal of the
/// stiff W-matrix while its pattern lacks the pair
/// (`ParticleSystem::jacobian_lump_max`): [`LUMPED_PAIR_FRACTION`] of the
/// contact spring wherever [`stiff_w`] sorts the pairs out.
pub fn lump_w(r: &Resolved) -> Option<f64> {
    stiff_w(r).map(|_| LUMPED_PAIR_FRACTION * r.scene.contact.spring_n_m)
}

/// Largest particle count for which `solver.jacobian = "auto"` picks the
/// exact Jacobian for ros34pw2.
pub const SMALL_SYSTEM: usize = 50;

/// The solver of a scene.
pub fn build_solver(r: &Resolved) -> Result<Box<dyn Solver>> {
    let s = &r.scene.solver;
    let m = effective_method(s.method, r.scene.dynamics.model);
    let h_max = s.h_max_s.unwrap_or(f64::INFINITY);
    let control = ControlOptions {
        pi: match s.controller {
            ControllerChoice::Auto => None,
            ControllerChoice::I => Some(false),
            ControllerChoice::Pi => Some(true),
        },
        fac_max: s.fac_max,
        safety: s.safety,
    };
    Ok(match m {
        Method::Euler => Box::new(Erk::fixed(EULER, s.dt_s)),
        Method::Heun => Box::new(Erk::fixed(HEUN, s.dt_s)),
        Method::Rk4 => Box::new(Erk::fixed(RK4, s.dt_s)),
        Method::Verlet => Box::new(Verlet::new(s.dt_s, true)),
        Method::VerletExplicit => Box::new(Verlet::new(s.dt_s, false)),
        Method::Dopri5 => Box::new(
            Erk::adaptive(DOPRI5, s.rtol, h_max, s.h_min_s, s.h_init_s).with_control(&control),
        ),
        Method::Dop853 => Box::new(
            Erk::adaptive(DOP853, s.rtol, h_max, s.h_min_s, s.h_init_s).with_control(&control),
        ),
        Method::Multirate => {
            // the displacement bound per macro step, in skins of the
            // short-range list (whose exactness the list guard checks)
            let max_change = crate::solvers::multirate::displacement_bound(
                r.scene.neighbors.skin_fraction
                    * r.radii.iter().cloned().fold(f64::INFINITY, f64::min),
            );
            Box::new(
                Multirate::new(s.rtol, h_max, s.h_min_s, s.h_init_s, max_change)
                    .with_macro_options(
                        s.jacobian == JacobianChoice::Exact,
                        s.error_estimate == ErrorEstimateChoice::Filtered,
                    )
                    .with_control(&control)
                    .with_refine_target(s.refine_fraction)
                    .with_inner_jacobian(s.inner_jacobian == InnerJacobianChoice::Current),
            )
        }
        Method::Rosenbrock | Method::Ros34pw2 | Method::Ros3p | Method::Rodas4 => {
            let scheme = match m {
                Method::Ros3p => Scheme::Ros3p,
                Method::Rodas4 => Scheme::Rodas4,
                _ => Scheme::Ros34pw2,
            };
            let ros = Rosenbrock::new(scheme, s.rtol, h_max, s.h_min_s, s.h_init_s)
                .with_error_filter(s.error_estimate == ErrorEstimateChoice::Filtered)
                .with_control(&control);
            // auto: the exact Jacobian (LU) for small systems, where it costs
            // nothing and keeps the error within 10·rtol on the stiff contact
            // case E (the SPD approximation gave 12–16·rtol there at
            // rtol ≤ 1e-8); the SPD approximation (Cholesky, ~2.5× cheaper)
            // from 50 particles up
            let exact = match s.jacobian {
                JacobianChoice::Exact => true,
                JacobianChoice::SpdApprox
                | JacobianChoice::ShortRange
                | JacobianChoice::StiffShortRange => false,
                JacobianChoice::Auto | JacobianChoice::AutoShortRange => {
                    scheme != Scheme::Ros34pw2 || r.n <= SMALL_SYSTEM
                }
            };
            Box::new(if exact {
                ros.with_exact_jacobian()
            } else {
                ros
            })
        }
    })
}
