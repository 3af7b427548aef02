//! The scene file (TOML): every key optional, defaults = the paper's Table 1
//! for the mono-disperse 100 nm system (DESIGN.md §8). Unknown keys are
//! rejected. `resolve` turns a parsed scene into a checked [`Resolved`]
//! scene with derived values (box side, species of each particle).

use crate::error::{Error, Result};
use crate::system::Boundary;
use serde::{Deserialize, Serialize};

/// The default scene, embedded in the binary (`data/scenes/mono-100nm.toml`).
pub const DEFAULT_SCENE: &str = include_str!("../data/scenes/mono-100nm.toml");

/// Largest coverage random placement accepts. Random sequential addition of
/// discs jams at 0.547 (Feder 1980; Hinrichsen, Feder & Jøssang 1986) and slows
/// down sharply well before; 0.5 keeps placement fast and always possible.
pub const MAX_RANDOM_COVERAGE: f64 = 0.5;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    pub name: String,
    pub seed: u64,
    pub particles: ParticlesSpec,
    #[serde(rename = "box")]
    pub bbox: BoxSpec,
    pub liquid: LiquidSpec,
    pub capillary: CapillarySpec,
    pub contact: ContactSpec,
    pub vdw: VdwSpec,
    pub lubrication: LubricationSpec,
    pub brownian: BrownianSpec,
    pub dynamics: DynamicsSpec,
    pub solver: SolverSpec,
    pub neighbors: NeighborsSpec,
    pub analysis: AnalysisSpec,
    pub output: OutputSpec,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            name: "mono-100nm".into(),
            seed: 1,
            particles: ParticlesSpec::default(),
            bbox: BoxSpec::default(),
            liquid: LiquidSpec::default(),
            capillary: CapillarySpec::default(),
            contact: ContactSpec::default(),
            vdw: VdwSpec::default(),
            lubrication: LubricationSpec::default(),
            brownian: BrownianSpec::default(),
            dynamics: DynamicsSpec::default(),
            solver: SolverSpec::default(),
            neighbors: NeighborsSpec::default(),
            analysis: AnalysisSpec::default(),
            output: OutputSpec::default(),
        }
    }
}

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
            screening: ScreeningSpec::Gabriel,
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
}

impl Default for ContactSpec {
    fn default() -> Self {
        ContactSpec {
            enabled: true,
            spring_n_m: 1.0,
            restitution: 0.5,
            damping: true,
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
}

impl Default for VdwSpec {
    fn default() -> Self {
        VdwSpec {
            enabled: true,
            hamaker_j: 1.0e-20,
            min_gap_m: 0.4e-9,
            cutoff_gap_m: None,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LubricationSpec {
    pub enabled: bool,
    /// Gap floor d_min of the 1/d law.
    pub min_gap_m: f64,
    /// Range d_lub in units of the reduced radius R_ij (DESIGN: d_lub = R_ij).
    pub range_over_reduced_radius: f64,
    /// Keep lubrication on through contact (gap floored at `min_gap_m`).
    pub through_contact: bool,
}

impl Default for LubricationSpec {
    fn default() -> Self {
        LubricationSpec {
            enabled: true,
            min_gap_m: 0.4e-9,
            range_over_reduced_radius: 1.0,
            through_contact: false,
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
}

impl Default for BrownianSpec {
    fn default() -> Self {
        BrownianSpec {
            enabled: true,
            replayable: false,
        }
    }
}

/// Dynamics model (DESIGN.md §2).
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
            model: DynamicsModel::Inertial,
        }
    }
}

/// Integration method (DESIGN.md §4).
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
            Method::Rosenbrock | Method::Ros34pw2 | Method::Ros3p | Method::Rodas4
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
    /// ros3p, rodas4: exact with LU),
    /// `exact` or `spd-approx` (W-methods only: ros34pw2).
    pub jacobian: JacobianChoice,
    /// A particle faster than this in a step stops the run as diverged
    /// (physical speeds here are ≲ 10 m/s).
    pub max_speed_m_s: f64,
}

/// Which Jacobian the Rosenbrock schemes use.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum JacobianChoice {
    Auto,
    Exact,
    SpdApprox,
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            method: Method::Verlet,
            dt_s: 1.0e-10,
            rtol: 1.0e-6,
            h_max_s: None,
            h_init_s: None,
            h_min_s: 1.0e-18,
            jacobian: JacobianChoice::Auto,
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
            skin_fraction: 0.2,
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
        }
    }
}

impl Scene {
    /// Parse TOML text; `origin` names the file in error messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Scene> {
        let value: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            Error::Scene(format!(
                "scene file '{origin}' is not valid TOML: {}",
                one_line(e.message())
            ))
        })?;
        Scene::from_table(value, origin)
    }

    /// Parse TOML text and apply `--set key.path=VALUE` overrides.
    pub fn from_toml_with_sets(text: &str, origin: &str, sets: &[String]) -> Result<Scene> {
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            Error::Scene(format!(
                "scene file '{origin}' is not valid TOML: {}",
                one_line(e.message())
            ))
        })?;
        for s in sets {
            apply_set(&mut table, s)?;
        }
        Scene::from_table(table, origin)
    }

    fn from_table(table: toml::Table, origin: &str) -> Result<Scene> {
        check_keys(&table, &schema(), "", origin)?;
        Scene::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
            let msg = plain_serde_message(&one_line(e.message()));
            match find_bad_leaf(&table, &[]) {
                Some((path, v)) => Error::Scene(format!(
                    "scene file '{origin}': {path} = {} is not allowed: {msg}",
                    short_value(&v)
                )),
                None => Error::Scene(format!("scene file '{origin}': {msg}")),
            }
        })
    }

    /// The scene as TOML text (every value, defaults included).
    /// Floats are written in the shortest form that parses back to the same
    /// value, in scientific notation outside [1e-3, 1e6) (`1e-7`, not
    /// `0.0000001`).
    pub fn to_toml(&self) -> String {
        match toml::Table::try_from(self) {
            Ok(t) => emit_table(&t),
            Err(e) => format!("# cannot serialise the scene: {e}\n"),
        }
    }
}

/// A float as TOML, exact and readable.
pub fn toml_float(x: f64) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    let a = x.abs();
    if a == 0.0 || (1e-3..1e6).contains(&a) {
        let s = format!("{x}");
        if s.contains('.') || s.contains('e') {
            s
        } else {
            format!("{s}.0")
        }
    } else {
        format!("{x:e}")
    }
}

fn emit_value(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => toml_float(*x),
        toml::Value::Array(a) => format!(
            "[{}]",
            a.iter().map(emit_value).collect::<Vec<_>>().join(", ")
        ),
        other => other.to_string(),
    }
}

/// Top-level scalars first, then one `[section]` per table (the scene has
/// no deeper nesting).
fn emit_table(t: &toml::Table) -> String {
    let mut out = String::new();
    for (k, v) in t {
        if !v.is_table() {
            out.push_str(&format!("{k} = {}\n", emit_value(v)));
        }
    }
    for (k, v) in t {
        if let toml::Value::Table(sub) = v {
            out.push_str(&format!("\n[{k}]\n"));
            for (kk, vv) in sub {
                out.push_str(&format!("{kk} = {}\n", emit_value(vv)));
            }
        }
    }
    out
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The first leaf value (as a key path) that does not deserialise on its
/// own, so a type error can name its key (serde's message does not).
fn find_bad_leaf(table: &toml::Table, prefix: &[&str]) -> Option<(String, toml::Value)> {
    for (k, v) in table {
        let mut path = prefix.to_vec();
        path.push(k);
        if let toml::Value::Table(sub) = v {
            if let Some(hit) = find_bad_leaf(sub, &path) {
                return Some(hit);
            }
            continue;
        }
        let mut single = toml::Value::Table(toml::Table::new());
        let mut t = &mut single;
        for p in &path {
            let toml::Value::Table(tt) = t else { break };
            t = tt
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        }
        *t = v.clone();
        if Scene::deserialize(single).is_err() {
            return Some((path.join("."), v.clone()));
        }
    }
    None
}

/// A value for an error message, cut to a readable length.
fn short_value(v: &toml::Value) -> String {
    let s = one_line(&v.to_string());
    if s.chars().count() > 60 {
        format!("{}…", s.chars().take(57).collect::<String>())
    } else {
        s
    }
}

/// serde's type names in words a scene author knows.
fn plain_serde_message(msg: &str) -> String {
    msg.replace("expected f64", "expected a number")
        .replace("expected usize", "expected a whole number ≥ 0")
        .replace("expected u64", "expected a whole number ≥ 0")
        .replace("expected u32", "expected a whole number ≥ 0")
        .replace("expected a sequence", "expected an array [..]")
}

/// A table holding every key the schema has (Options filled in), used to
/// check key paths before deserialising so errors name the full path.
fn schema() -> toml::Table {
    let mut s = Scene::default();
    s.particles.count = Some(1);
    s.particles.positions_m = Some(vec![]);
    s.particles.velocities_m_s = Some(vec![]);
    s.bbox.side_m = Some(1.0);
    s.capillary.inverse_capillary_length_per_m = Some(1.0);
    s.vdw.cutoff_gap_m = Some(1.0);
    s.solver.h_max_s = Some(1.0);
    s.solver.h_init_s = Some(1.0);
    s.output.trajectory_interval_s = Some(1.0);
    s.output.checkpoint_interval_s = Some(1.0);
    toml::Table::try_from(&s).unwrap_or_default()
}

fn check_keys(table: &toml::Table, schema: &toml::Table, prefix: &str, origin: &str) -> Result<()> {
    for (k, v) in table {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match schema.get(k) {
            None => {
                let allowed: Vec<&str> = schema.keys().map(|s| s.as_str()).collect();
                return Err(Error::Scene(format!(
                    "scene file '{origin}': unknown key '{path}' (allowed here: {})",
                    allowed.join(", ")
                )));
            }
            Some(toml::Value::Table(sub)) => match v {
                toml::Value::Table(t) => check_keys(t, sub, &path, origin)?,
                _ => {
                    return Err(Error::Scene(format!(
                        "scene file '{origin}': key '{path}' must be a table"
                    )))
                }
            },
            Some(_) => {}
        }
    }
    Ok(())
}

/// Apply one `key.path=VALUE` override. VALUE is parsed as a TOML value; a bare
/// word that is not valid TOML is taken as a string.
pub fn apply_set(table: &mut toml::Table, set: &str) -> Result<()> {
    let (path, raw) = set
        .split_once('=')
        .ok_or_else(|| Error::Scene(format!("--set '{set}' must have the form key.path=VALUE")))?;
    let path = path.trim();
    let raw = raw.trim();
    if path.is_empty() || path.split('.').any(|p| p.is_empty()) {
        return Err(Error::Scene(format!(
            "--set '{set}': the key path '{path}' is empty or has an empty part"
        )));
    }
    let value = parse_value(raw);
    let schema = schema();
    let parts: Vec<&str> = path.split('.').collect();
    // check the path against the schema
    let mut sch = &schema;
    for (i, p) in parts.iter().enumerate() {
        match sch.get(*p) {
            Some(toml::Value::Table(sub)) if i + 1 < parts.len() => sch = sub,
            Some(toml::Value::Table(_)) => {
                return Err(Error::Scene(format!(
                    "--set '{set}': '{path}' is a table, not a value; set one of its keys"
                )))
            }
            Some(_) if i + 1 == parts.len() => {}
            _ => {
                let allowed: Vec<&str> = sch.keys().map(|s| s.as_str()).collect();
                return Err(Error::Scene(format!(
                    "--set '{set}': the scene has no key '{path}' (allowed at '{}': {})",
                    parts[..i].join("."),
                    allowed.join(", ")
                )));
            }
        }
    }
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(sub) => sub,
            _ => {
                return Err(Error::Scene(format!(
                    "--set '{set}': '{p}' in the scene is not a table"
                )))
            }
        };
    }
    t.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

fn parse_value(raw: &str) -> toml::Value {
    let doc = format!("v = {raw}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_file_equals_builtin_defaults() {
        let s = Scene::from_toml(DEFAULT_SCENE, "default").unwrap();
        let mut d = Scene::default();
        d.particles.count = s.particles.count;
        assert_eq!(s, d);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Scene::from_toml("[particles]\ncuont = 3\n", "x.toml").unwrap_err();
        assert!(e.to_string().contains("particles.cuont"), "{e}");
    }

    #[test]
    fn set_parses_toml_values_and_bare_words() {
        let s = Scene::from_toml_with_sets(
            "",
            "x",
            &[
                "solver.rtol=1e-7".into(),
                "capillary.model=bessel".into(),
                "particles.radii_m=[1e-7, 2e-7]".into(),
            ],
        )
        .unwrap();
        assert_eq!(s.solver.rtol, 1e-7);
        assert_eq!(s.capillary.model, CapillaryModel::Bessel);
        assert_eq!(s.particles.radii_m, vec![1e-7, 2e-7]);
        let e = Scene::from_toml_with_sets("", "x", &["solver.rtool=1".into()]).unwrap_err();
        assert!(e.to_string().contains("solver.rtool"), "{e}");
    }

    #[test]
    fn resolved_toml_round_trips() {
        let mut s = Scene::default();
        s.particles.positions_m = Some(vec![[1.0 / 3.0 * 1e-6, 2e-7], [5e-7, 7.123456789e-6]]);
        s.solver.rtol = 1.0 / 3.0 * 1e-7;
        let text = s.to_toml();
        assert!(text.contains("radii_m = [1e-7]"), "{text}");
        let back = Scene::from_toml(&text, "rt").unwrap();
        assert_eq!(s, back);
        assert_eq!(toml_float(1e-7), "1e-7");
        assert_eq!(toml_float(1250.0), "1250.0");
        assert_eq!(toml_float(0.05), "0.05");
        assert_eq!(toml_float(369.12), "369.12");
    }
}

mod validate;
pub use validate::{largest_remainder, Resolved};

/// Load a scene file (or the embedded default when `path` is `None`) and
/// apply `--set` overrides.
pub fn load(path: Option<&std::path::Path>, sets: &[String]) -> Result<Scene> {
    match path {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).map_err(|e| Error::io("read the scene file", p, e))?;
            Scene::from_toml_with_sets(&text, &p.display().to_string(), sets)
        }
        None => Scene::from_toml_with_sets(DEFAULT_SCENE, "the embedded default scene", sets),
    }
}
