//! The scene file (TOML): every key optional, defaults = the paper's Table 1
//! for the mono-disperse 100 nm system (docs/DESIGN.md §8). Unknown keys are
//! rejected. `resolve` turns a parsed scene into a checked [`Resolved`]
//! scene with derived values (box side, species of each particle).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The default scene, embedded in the binary (`data/scenes/mono-100nm.toml`).
pub const DEFAULT_SCENE: &str = include_str!("../../data/scenes/mono-100nm.toml");

/// The scene keys that select the paper's scheme (velocity Verlet with the
/// exact pairwise damping split on the inertial model at the scene's
/// `solver.dt_s`, default 1e-10 s) with the list and tolerance settings
/// that were the defaults until the default became the multirate method
/// (docs/DESIGN.md §17): `capfilm run --set` each of them reproduces a run
/// of the old defaults bit for bit, and the studies that measure the
/// paper's scheme, or that were made under the old defaults, put them
/// first in their overrides. The first [`PAPER_SCHEME_KEYS`] are the ones
/// a Verlet run uses (the 0.2 R skin: its fastest list, 33.8 s against
/// 43.9 s with 0.8 R, the default of stops 21–26, on the paper scene,
/// `scripts/rosenbrock-w.sh`; the default is now 1.6 R);
/// the rest only matter
/// for runs of other methods made under the old defaults.
pub const PAPER_SCHEME: [&str; 5] = [
    "dynamics.model=\"inertial\"",
    "solver.method=\"verlet\"",
    "neighbors.skin_fraction=0.2",
    "solver.rtol=1e-6",
    "solver.jacobian=\"auto\"",
];

/// How many of [`PAPER_SCHEME`]'s keys a run of the paper's scheme uses.
pub const PAPER_SCHEME_KEYS: usize = 3;

/// `PAPER_SCHEME` followed by `sets`.
pub fn paper_scheme_with(sets: &[String]) -> Vec<String> {
    PAPER_SCHEME
        .iter()
        .map(|s| s.to_string())
        .chain(sets.iter().cloned())
        .collect()
}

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

impl Scene {
    /// Parse TOML text; `origin` names the file in error messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Scene> {
        let value = toml_error::parse_table(&format!("scene file '{origin}'"), text)?;
        Scene::from_table(value, origin)
            .map_err(|e| toml_error::with_key_place(e, origin, text, &[]))
    }

    /// Parse TOML text and apply `--set key.path=VALUE` overrides.
    pub fn from_toml_with_sets(text: &str, origin: &str, sets: &[String]) -> Result<Scene> {
        let mut table = toml_error::parse_table(&format!("scene file '{origin}'"), text)?;
        for s in sets {
            apply_set(&mut table, s)?;
        }
        let overridden: Vec<&str> = sets
            .iter()
            .filter_map(|s| s.split_once('=').map(|(p, _)| p.trim()))
            .collect();
        Scene::from_table(table, origin)
            .map_err(|e| toml_error::with_key_place(e, origin, text, &overridden))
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

/// Whether a run directory's `scene.resolved.toml` describes `scene`. The
/// text is compared as written first; if it differs, it is parsed and
/// written again, so a run made before a key was added (its file lacks the
/// key, which then takes its default — the value that keeps the old
/// behaviour, by the scene-key contract of docs/DESIGN.md) still counts as
/// the same scene. A value that differs, or a file that no longer parses,
/// does not. `now` is [`Scene::to_toml`] of the scene.
pub fn same_scene(stored: &str, now: &str) -> bool {
    stored == now
        || Scene::from_toml(stored, "scene.resolved.toml").is_ok_and(|old| old.to_toml() == now)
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
    s.contact.switch_width_m = 1.0;
    s.vdw.switch_width_m = 1.0;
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
/// word that is not valid TOML is taken as a string, unless it opens or closes
/// like TOML (`[`, `{`, `"`, `'`): then it is a TOML error naming its column.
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
    let value = toml_error::parse_set_value(set, raw)?;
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
    fn a_run_from_before_a_key_was_added_is_the_same_scene() {
        let scene = Scene::default();
        let now = scene.to_toml();
        assert!(same_scene(&now, &now));
        // a file written before `solver.error_estimate` existed
        let old: String = now
            .lines()
            .filter(|l| !l.starts_with("error_estimate"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_ne!(old, now, "the key was not in the written scene");
        assert!(same_scene(&old, &now));
        // a value that differs is another scene
        let other = now.replace(
            "error_estimate = \"plain\"",
            "error_estimate = \"filtered\"",
        );
        assert_ne!(other, now);
        assert!(!same_scene(&other, &now));
        assert!(!same_scene("not = [toml", &now));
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

mod particles;
mod spec;
pub mod systems;
pub mod toml_error;
mod validate;
pub use particles::largest_remainder;
pub use spec::*;
pub use validate::Resolved;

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
