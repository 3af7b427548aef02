//! The scene's sections: one struct per TOML table, each with the paper's
//! Table 1 (mono 100 nm) defaults, and the enums naming model levels and
//! methods.

use crate::system::Boundary;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ParticlesSpec {
    /// Number of particles; with `positions_m` it defaults to their number.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub count: Option<usize>,
    /// Area fraction Σ π R² / side²; sets the box side unless `box.side_m`.
    pub coverage: f64,
    /// One radius (mono), two (binary by `fractions`), or with explicit
    /// positions one per particle.
    pub radii_m: Vec<f64>,
    /// Number fractions, same length as `radii_m` (random placement).
    pub fractions: Vec<f64>,
    pub density_kg_m3: f64,
    /// Explicit placement instead of random.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub positions_m: Option<Vec<[f64; 2]>>,
    /// Overlap explicit positions may have, as a fraction of the smaller
    /// radius of the pair (0: none; e.g. 0.1 to restart from a `final.csv`
    /// with particles in contact).
    pub allowed_overlap_fraction: f64,
    /// Initial velocities for the inertial model (default: at rest).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocities_m_s: Option<Vec<[f64; 2]>>,
}

impl Default for ParticlesSpec {
    fn default() -> Self {
        ParticlesSpec {
            count: None,
            coverage: 0.05,
            radii_m: vec![100e-9],
            fractions: vec![1.0],
            density_kg_m3: 1250.0,
            positions_m: None,
            allowed_overlap_fraction: 0.0,
            velocities_m_s: None,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BoxSpec {
    pub boundary: Boundary,
    /// Explicit box side instead of the one set by `particles.coverage`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub side_m: Option<f64>,
}

impl Default for BoxSpec {
    fn default() -> Self {
        BoxSpec {
            boundary: Boundary::Periodic,
            side_m: None,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LiquidSpec {
    #[serde(rename = "temperature_K")]
    pub temperature_k: f64,
    pub density_kg_m3: f64,
    #[serde(rename = "viscosity_Pa_s")]
    pub viscosity_pa_s: f64,
    #[serde(rename = "surface_tension_N_m")]
    pub surface_tension_n_m: f64,
    pub gravity_m_s2: f64,
}

impl Default for LiquidSpec {
    fn default() -> Self {
        LiquidSpec {
            temperature_k: 298.15,
            density_kg_m3: 1000.0,
            viscosity_pa_s: 1.0e-3,
            surface_tension_n_m: 0.0720,
            gravity_m_s2: 9.81,
        }
    }
}

/// Which form of the lateral capillary force.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum CapillaryModel {
    /// F = 2πγ Q_i Q_j q K1(qL) (paper Eq. 3).
    Bessel,
    /// F = 2πγ Q_i Q_j / L (paper Eq. 4, corrected).
    Asymptotic,
    /// Asymptotic when its worst relative error over the scene's qL range is
    /// below `auto_tolerance`, else Bessel.
    Auto,
}

/// Screening rule for capillary pairs among Delaunay neighbours.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ScreeningSpec {
    /// Every Delaunay edge interacts.
    None,
    /// A Delaunay edge is screened when a third particle lies inside the
    /// circle on the edge as diameter (Gabriel criterion).
    Gabriel,
    /// Every Delaunay edge, weighted by the unobstructed fraction of the
    /// band between the two contact lines (docs/DESIGN.md §14).
    LineOfSight,
}

/// Candidate pairs of the capillary force (docs/DESIGN.md §15).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum CandidatesSpec {
    /// The Delaunay edges of the centres (the paper's candidate set).
    #[default]
    Delaunay,
    /// Every pair closer than `capillary.cutoff_m` (cell list), the force
    /// tapered to zero over the last part of the cut-off (C¹).
    Cutoff,
    /// Every pair: pairwise superposition (screening "none"); periodic
    /// images by a C¹ taper below half the box; far pairs by a Barnes–Hut
    /// tree with opening angle `capillary.tree_theta`.
    All,
}

impl CandidatesSpec {
    /// The key's spelling.
    pub fn name(self) -> &'static str {
        match self {
            CandidatesSpec::Delaunay => "delaunay",
            CandidatesSpec::Cutoff => "cutoff",
            CandidatesSpec::All => "all",
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CapillarySpec {
    pub enabled: bool,
    pub model: CapillaryModel,
    pub filling_angle_deg: f64,
    pub contact_angle_deg: f64,
    /// Override q = sqrt(ρ_l g / γ) (to reach K1 regimes in verification).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inverse_capillary_length_per_m: Option<f64>,
    /// `auto` picks 1/L when |qL K1(qL) − 1| stays below this at the
    /// largest centre distance a pair can have.
    pub auto_tolerance: f64,
    pub screening: ScreeningSpec,
    /// Candidate pairs: "delaunay" | "cutoff" | "all".
    pub neighbors: CandidatesSpec,
    /// Cut-off centre distance of `neighbors = "cutoff"`, m.
    pub cutoff_m: f64,
    /// Barnes–Hut opening angle of `neighbors = "all"` (0: direct sum).
    pub tree_theta: f64,
}

impl Default for CapillarySpec {
    fn default() -> Self {
        CapillarySpec {
            enabled: true,
            model: CapillaryModel::Auto,
            filling_angle_deg: 30.0,
            contact_angle_deg: 30.0,
            inverse_capillary_length_per_m: None,
            auto_tolerance: 1e-3,
            screening: ScreeningSpec::LineOfSight,
            neighbors: CandidatesSpec::Delaunay,
            cutoff_m: 2.0e-6,
            tree_theta: 0.3,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSpec {
    pub enabled: bool,
    #[serde(rename = "spring_N_m")]
    pub spring_n_m: f64,
    pub restitution: f64,
    /// The dashpot −2β sqrt(m_ij k_p) v_n in overlap.
    pub damping: bool,
    /// Half-width of the C¹ bridge of the spring's onset (m; 0: the paper's
    /// sharp onset; docs/DESIGN.md §2).
    #[serde(skip_serializing_if = "is_zero")]
    pub switch_width_m: f64,
}

impl Default for ContactSpec {
    fn default() -> Self {
        ContactSpec {
            enabled: true,
            spring_n_m: 1.0,
            restitution: 0.5,
            damping: true,
            switch_width_m: 0.0,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct VdwSpec {
    pub enabled: bool,
    #[serde(rename = "hamaker_J")]
    pub hamaker_j: f64,
    pub min_gap_m: f64,
    /// Surface gap beyond which the force is cut off (default: the smallest radius).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cutoff_gap_m: Option<f64>,
    /// Half-width of the C¹ bridge of the gap floor (m; 0: the paper's sharp
    /// floor; docs/DESIGN.md §2).
    #[serde(skip_serializing_if = "is_zero")]
    pub switch_width_m: f64,
}

impl Default for VdwSpec {
    fn default() -> Self {
        VdwSpec {
            enabled: true,
            hamaker_j: 1.0e-20,
            min_gap_m: 0.4e-9,
            cutoff_gap_m: None,
            switch_width_m: 0.0,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LubricationSpec {
    pub enabled: bool,
    /// Gap floor d_min of the 1/d law.
    pub min_gap_m: f64,
    /// Range d_lub in units of the reduced radius R_ij (docs/DESIGN.md §2: d_lub = R_ij).
    pub range_over_reduced_radius: f64,
    /// Keep lubrication on through contact (gap floored at `min_gap_m`).
    pub through_contact: bool,
    /// How the overdamped model holds lubrication (docs/DESIGN.md §2,
    /// "Lubrication in the overdamped model"): left out, or as a pair
    /// resistance solved at every evaluation.
    pub overdamped: OverdampedLubrication,
    /// With `overdamped = "resistance"` and without `through_contact`: the
    /// overlap over which the resistance ramps from the floor's value to 0
    /// (`Lubrication::resistance`), m.
    pub overdamped_ramp_m: f64,
}

/// The default of `lubrication.overdamped_ramp_m`.
pub const OVERDAMPED_RAMP_M: f64 = 2e-9;

/// Largest `lubrication.overdamped_ramp_m`.
pub const MAX_OVERDAMPED_RAMP_M: f64 = 1e-8;

/// Lubrication in the overdamped model (`lubrication.overdamped`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum OverdampedLubrication {
    /// Left out: ζ x' = ΣF holds no velocity-dependent pair force.
    Off,
    /// Z(x) x' = ΣF + the Stokes noise force, with Z = diag(ζ) plus each
    /// lubricated pair's c(d) n nᵀ on its relative normal motion.
    Resistance,
}

impl OverdampedLubrication {
    pub fn name(self) -> &'static str {
        match self {
            OverdampedLubrication::Off => "off",
            OverdampedLubrication::Resistance => "resistance",
        }
    }
}

impl Default for LubricationSpec {
    fn default() -> Self {
        LubricationSpec {
            enabled: true,
            min_gap_m: 0.4e-9,
            range_over_reduced_radius: 1.0,
            through_contact: false,
            overdamped: OverdampedLubrication::Off,
            overdamped_ramp_m: OVERDAMPED_RAMP_M,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BrownianSpec {
    pub enabled: bool,
    /// Draw noise from a replayable Brownian path (same W(t) for any step
    /// sequence) instead of the plain fast stream.
    pub replayable: bool,
    /// How the increment of a step enters it (docs/DESIGN.md §4): `auto`
    /// (drift for the multirate method, split otherwise), `split`, `drift`.
    pub coupling: NoiseCoupling,
}

impl Default for BrownianSpec {
    fn default() -> Self {
        BrownianSpec {
            enabled: true,
            replayable: false,
            coupling: NoiseCoupling::Auto,
        }
    }
}

/// How a step's Brownian increment ΔW enters it (`brownian.coupling`,
/// docs/DESIGN.md §4).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseCoupling {
    /// `drift` for the multirate method, `split` for every other.
    Auto,
    /// Euler–Maruyama splitting: the deterministic step, then the kick
    /// amplitude · ΔW.
    Split,
    /// Drift-coupled: ΔW/h enters the drift as a constant forcing over the
    /// step, so the implicit stages relax against it (drift-implicit
    /// Euler–Maruyama); ΔW from a bridged stream (the replayable path with
    /// `brownian.replayable = true`), set per attempt. The multirate method
    /// only.
    Drift,
}

impl NoiseCoupling {
    pub fn name(self) -> &'static str {
        match self {
            NoiseCoupling::Auto => "auto",
            NoiseCoupling::Split => "split",
            NoiseCoupling::Drift => "drift",
        }
    }

    /// The coupling a run with `method` uses: `auto` resolved.
    pub fn for_method(self, method: Method) -> NoiseCoupling {
        match (self, method) {
            (NoiseCoupling::Auto, Method::Multirate) => NoiseCoupling::Drift,
            (NoiseCoupling::Auto, _) => NoiseCoupling::Split,
            (c, _) => c,
        }
    }
}

/// Dynamics model (docs/DESIGN.md §2).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum DynamicsModel {
    /// m r'' = ΣF, state (x, v).
    Inertial,
    /// ζ r' = ΣF, state x.
    Overdamped,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DynamicsSpec {
    pub model: DynamicsModel,
}

impl Default for DynamicsSpec {
    fn default() -> Self {
        DynamicsSpec {
            // the default method's model (multirate refuses second-order
            // systems); the paper's inertial model: `PAPER_SCHEME`
            model: DynamicsModel::Overdamped,
        }
    }
}

/// Integration method (docs/DESIGN.md §4).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Explicit Euler, fixed step.
    Euler,
    /// Velocity Verlet with the velocity-dependent forces (drag, dashpot,
    /// lubrication) integrated implicitly pair by pair (Shardlow splitting).
    Verlet,
    /// Velocity Verlet with every force explicit (textbook DEM).
    VerletExplicit,
    /// Heun's method (explicit trapezoid), fixed step, order 2.
    Heun,
    /// Classical Runge–Kutta, fixed step, order 4.
    Rk4,
    /// Dormand–Prince 5(4), adaptive.
    Dopri5,
    /// Dormand–Prince 8(5,3), adaptive.
    Dop853,
    /// The default Rosenbrock scheme (ROS34PW2).
    Rosenbrock,
    /// Rosenbrock W-method ROS34PW2 (Rang & Angermann 2005), order 3(2).
    Ros34pw2,
    /// Rosenbrock ROS3P (Lang & Verwer 2001), order 3(2).
    Ros3p,
    /// Rodas4 (Hairer & Wanner), order 4(3).
    Rodas4,
    /// Multirate ROS34PW2: a macro step for all unknowns, the unknowns it
    /// cannot resolve integrated again with their own steps (overdamped
    /// model only; docs/DESIGN.md §17).
    Multirate,
}

impl Method {
    /// Adaptive (error-controlled) methods.
    pub fn is_adaptive(self) -> bool {
        !matches!(
            self,
            Method::Euler | Method::Verlet | Method::VerletExplicit | Method::Heun | Method::Rk4
        )
    }

    /// Methods that factorise a Jacobian.
    pub fn is_implicit(self) -> bool {
        matches!(
            self,
            Method::Rosenbrock
                | Method::Ros34pw2
                | Method::Ros3p
                | Method::Rodas4
                | Method::Multirate
        )
    }

    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Euler => "euler",
            Method::Verlet => "verlet",
            Method::VerletExplicit => "verlet-explicit",
            Method::Heun => "heun",
            Method::Rk4 => "rk4",
            Method::Dopri5 => "dopri5",
            Method::Dop853 => "dop853",
            Method::Rosenbrock => "rosenbrock",
            Method::Ros34pw2 => "ros34pw2",
            Method::Ros3p => "ros3p",
            Method::Rodas4 => "rodas4",
            Method::Multirate => "multirate",
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSpec {
    pub method: Method,
    /// Step of the fixed-step methods.
    pub dt_s: f64,
    /// Relative tolerance of the adaptive methods.
    pub rtol: f64,
    /// Largest step of the adaptive methods (bounds the Euler–Maruyama
    /// splitting error when Brownian motion is on).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h_max_s: Option<f64>,
    /// First trial step of the adaptive methods (default: from the tolerance).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub h_init_s: Option<f64>,
    /// A step below this stops the run as a step-size collapse.
    pub h_min_s: f64,
    /// Jacobian of the Rosenbrock schemes: `auto` (ros34pw2: exact with LU
    /// up to 50 particles, the SPD approximation with sparse Cholesky above;
    /// ros3p, rodas4: exact with LU; multirate: the SPD approximation),
    /// `auto-short-range` (the default: `auto`, but the W-methods above 50
    /// particles take `short-range`, multirate `stiff-short-range`),
    /// `exact` or `spd-approx` (W-methods only: ros34pw2), `short-range`
    /// (W-methods only: the SPD approximation of the short-range pair laws
    /// alone, capillary pairs that are not short-range pairs left out, so
    /// the stage matrix falls apart into one small block per contact
    /// cluster; docs/DESIGN.md §17), or `stiff-short-range` (W-methods
    /// only: `short-range` without the pairs whose stiffness is below
    /// `dynamics::STIFF_PAIR_FRACTION` of the contact spring, judged at the
    /// first Jacobian after each list build, a pair that turns stiff while
    /// the pattern lacks it lumped onto its particles' diagonal blocks up to
    /// `dynamics::LUMPED_PAIR_FRACTION` of the spring; docs/DESIGN.md §17,
    /// "Stop 29", "Stop 33").
    pub jacobian: JacobianChoice,
    /// Error estimate of the Rosenbrock schemes: `plain` (the embedded
    /// difference Σ (m_i − m̂_i) U_i) or `filtered` ((I − hγJ)⁻¹ applied to
    /// it, one more stage solve per attempt: Hairer & Wanner II §IV.8; it
    /// damps the stiff components that an embedded formula which is not
    /// L-stable overestimates; docs/DESIGN.md §17).
    pub error_estimate: ErrorEstimateChoice,
    /// Step-size controller of the adaptive methods (docs/DESIGN.md §17):
    /// `auto` (I control for estimators of order ≤ 2 — ROS34PW2, ROS3P,
    /// the multirate steps —, Hairer's PI with β = 0.04 above), `i`, or
    /// `pi` (Gustafsson's PI: α = 0.7/k, β = 0.4/k).
    pub controller: ControllerChoice,
    /// Largest growth of the step after an accepted one (1 < fac_max ≤ 100).
    pub fac_max: f64,
    /// Safety factor of every step proposal (0.5 ≤ safety ≤ 1).
    pub safety: f64,
    /// Multirate: the fraction of the unknowns each macro step is aimed to
    /// leave for refinement (0 < refine_fraction < `REFINE_MAX` = 0.25): the
    /// macro controller sees the (1 − refine_fraction) quantile of the
    /// weighted errors (docs/DESIGN.md §17).
    pub refine_fraction: f64,
    /// Multirate: the W-matrix of the inner steps: `current` (the default:
    /// the Jacobian of the refined unknowns at each inner step's state, the
    /// slow ones on the macro interpolant) or `macro` (the macro step's
    /// Jacobian at its start, restricted to them; the scheme before stop 26,
    /// docs/DESIGN.md §17).
    pub inner_jacobian: InnerJacobianChoice,
    /// A particle faster than this in a step stops the run as diverged
    /// (physical speeds here are ≲ 10 m/s).
    pub max_speed_m_s: f64,
}

/// The W-matrix of the multirate method's inner steps.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum InnerJacobianChoice {
    #[default]
    Current,
    Macro,
}

/// The step-size controller of the adaptive methods.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerChoice {
    #[default]
    Auto,
    I,
    Pi,
}

/// The error estimate of the Rosenbrock schemes.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ErrorEstimateChoice {
    #[default]
    Plain,
    Filtered,
}

/// Which Jacobian the Rosenbrock schemes use.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum JacobianChoice {
    Auto,
    /// `auto`, except that the W-methods (ros34pw2 alias rosenbrock,
    /// multirate) above 50 particles take the short-range W-matrix (the
    /// default since the multirate default, docs/DESIGN.md §17); multirate
    /// takes the stiff short-range W-matrix (since stop 29).
    AutoShortRange,
    Exact,
    SpdApprox,
    ShortRange,
    /// The short-range W-matrix without its non-stiff pairs.
    StiffShortRange,
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            // the fastest method at matching observables on the paper scene
            // (docs/DESIGN.md §17, validation/performance/TARGETS.md); the
            // paper's scheme: `PAPER_SCHEME`
            method: Method::Multirate,
            dt_s: 1.0e-10,
            rtol: crate::setup::DEFAULT_RTOL,
            h_max_s: None,
            h_init_s: None,
            h_min_s: 1.0e-18,
            jacobian: JacobianChoice::AutoShortRange,
            error_estimate: ErrorEstimateChoice::Plain,
            controller: ControllerChoice::Auto,
            fac_max: crate::solvers::controller::FAC_MAX,
            safety: crate::solvers::controller::SAFETY,
            refine_fraction: crate::solvers::multirate::REFINE_TARGET,
            inner_jacobian: InnerJacobianChoice::Current,
            max_speed_m_s: 1.0e3,
        }
    }
}

/// When the Delaunay triangulation and the short-range pair list are rebuilt.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum RebuildPolicy {
    /// Triangulate again when a particle moved more than
    /// `displacement_fraction` × smallest radius since the last
    /// triangulation; the short-range list has its own exact skin rule.
    Displacement,
    /// Before every step.
    EveryStep,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NeighborsSpec {
    pub rebuild: RebuildPolicy,
    /// Re-triangulation threshold in units of the smallest radius.
    pub displacement_fraction: f64,
    /// Skin of the short-range pair list in units of the smallest radius; the
    /// list is rebuilt when a particle moved half of it, so it stays exact.
    pub skin_fraction: f64,
}

impl Default for NeighborsSpec {
    fn default() -> Self {
        NeighborsSpec {
            rebuild: RebuildPolicy::Displacement,
            displacement_fraction: 0.25,
            // the multirate macro step moves at most half the skin
            // (docs/DESIGN.md §17): 1.6 R with 10 % refined was the fastest
            // matching configuration of TARGETS.md and of the 1 ms runs
            // (stop 27)
            skin_fraction: 1.6,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AnalysisSpec {
    /// Bond: centre distance ≤ (1 + ε)(R_i + R_j).
    pub bond_tolerance: f64,
    /// Number of g(r) bins.
    pub rdf_bins: usize,
    /// Largest r of g(r) in mean diameters.
    pub rdf_max_over_d: f64,
}

impl Default for AnalysisSpec {
    fn default() -> Self {
        AnalysisSpec {
            bond_tolerance: 0.05,
            rdf_bins: 200,
            rdf_max_over_d: 5.0,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    pub t_end_s: f64,
    /// Interval of `timeseries.csv` rows.
    pub interval_s: f64,
    /// Interval of `trajectory.xyz` frames (default: `interval_s`; 0 = none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trajectory_interval_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub checkpoint_interval_s: Option<f64>,
    /// Time axis of the output grid: `linear` (every `interval_s`) or `log`
    /// (`points_per_decade` from `interval_s` to `t_end_s`).
    pub time_grid: TimeGrid,
    pub points_per_decade: usize,
    /// End the run early, at the first output where a contact overlaps by
    /// more than this fraction of the smaller radius (R_i + R_j − L >
    /// f · min(R_i, R_j)): the film has collapsed, beyond the range of the
    /// spring–dashpot contact. The final outputs are written at that time
    /// and `summary.json` says why (`stopped_early`). 0 (the default): off.
    pub stop_at_overlap: f64,
    /// End the run early, at the first output where the largest cluster
    /// (particles joined by bonds, `analysis.bond_tolerance`) holds at least this fraction of the
    /// particles: the film has aggregated (issue 11's long runs: "to 10 ms
    /// or until the largest cluster holds 90 % of the particles"). The final
    /// outputs are written at that time and `summary.json` says why
    /// (`stopped_early`). 0 (the default): off.
    pub stop_at_largest_cluster: f64,
}

/// Spacing of output times.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum TimeGrid {
    Linear,
    Log,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            t_end_s: 1.0e-5,
            interval_s: 1.0e-7,
            trajectory_interval_s: None,
            checkpoint_interval_s: None,
            time_grid: TimeGrid::Linear,
            points_per_decade: 20,
            stop_at_overlap: 0.0,
            stop_at_largest_cluster: 0.0,
        }
    }
}

/// Whether an optional model width is off (0), so scenes without it
/// serialise as before.
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}
