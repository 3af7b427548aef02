//! From a sweep file to the list of runs (every scene resolved and checked
//! before anything is written), and writing them into the sweep directory.

use super::ids::{canonical, run_id};
use super::manifest::{self, Manifest};
use super::spec::SweepSpec;
use super::state::{self, RunState};
use crate::error::{Error, Result};
use crate::output::atomic::write_atomic;
use crate::scene::systems::SYSTEMS;
use crate::scene::{Resolved, Scene};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct RunDef {
    pub id: String,
    pub seed: u64,
    /// Grid values, in grid-key order.
    pub values: Vec<toml::Value>,
    pub resolved: Resolved,
    /// `scene.resolved.toml` of the run.
    pub scene_toml: String,
}

/// A checked sweep: its runs in manifest order (grid points in the order of
/// the `[grid]` table, the last key fastest; seeds innermost).
#[derive(Clone, Debug)]
pub struct Plan {
    pub origin: String,
    pub text: String,
    pub spec: SweepSpec,
    pub grid_keys: Vec<String>,
    pub runs: Vec<RunDef>,
}

impl Plan {
    /// Manifest rows (status from the run folders in `dir`).
    pub fn manifest(&self, dir: &Path) -> Manifest {
        Manifest {
            grid_keys: self.grid_keys.clone(),
            rows: self
                .runs
                .iter()
                .map(|r| manifest::Row {
                    id: r.id.clone(),
                    seed: r.seed,
                    values: r.values.iter().map(canonical).collect(),
                    status: state::of_folder(&dir.join("runs").join(&r.id))
                        .name()
                        .into(),
                })
                .collect(),
        }
    }
}

fn builtin(name: &str) -> Option<&'static str> {
    SYSTEMS.iter().find(|s| s.name == name).map(|s| s.toml)
}

/// The inner sentence of a scene error caused by one override, without the
/// `--set '...': ` prefix the scene module gives it.
fn inner(e: &Error) -> String {
    let m = e.to_string();
    if let Some(rest) = m.strip_prefix("--set '") {
        if let Some((_, tail)) = rest.split_once("': ") {
            return tail.to_string();
        }
    }
    m
}

fn set_string(key: &str, v: &toml::Value) -> String {
    format!("{key}={}", canonical(v))
}

fn resolve(base: &str, origin: &str, sets: &[String]) -> Result<Resolved> {
    Scene::from_toml_with_sets(base, origin, sets)?.resolve()
}

/// Read a sweep file and resolve every run. Refuses (one sentence naming the
/// key) unknown keys, empty or duplicated seeds or grid values, values out
/// of range, and a grid key also in `[set]`.
pub fn plan(path: &Path) -> Result<Plan> {
    let origin = path.display().to_string();
    let (spec, text) = SweepSpec::read(path)?;
    let bad = |msg: String| Error::Input(format!("sweep file '{origin}': {msg}"));
    if spec.seeds.is_empty() {
        return Err(bad("seeds = [] is empty: list at least one seed".into()));
    }
    let mut seen = BTreeSet::new();
    for s in &spec.seeds {
        if !seen.insert(*s) {
            return Err(bad(format!("seeds lists seed {s} twice")));
        }
    }
    let (base, scene_origin): (String, String) = match builtin(&spec.scene) {
        Some(t) => (t.to_string(), format!("built-in system '{}'", spec.scene)),
        None => {
            let p = PathBuf::from(&spec.scene);
            let p = if p.is_relative() {
                path.parent().unwrap_or(Path::new(".")).join(p)
            } else {
                p
            };
            let names: Vec<&str> = SYSTEMS.iter().map(|s| s.name).collect();
            let t = std::fs::read_to_string(&p).map_err(|e| {
                bad(format!(
                    "scene = \"{}\" is neither a built-in system ({}) nor a readable scene file ('{}': {e})",
                    spec.scene,
                    names.join(", "),
                    p.display()
                ))
            })?;
            (t, p.display().to_string())
        }
    };
    let reserved = |k: &str, table: &str| -> Result<()> {
        if k == "seed" {
            return Err(bad(format!(
                "[{table}] \"seed\": give the seeds as seeds = [...]"
            )));
        }
        if k == "output.checkpoint_interval_s" && spec.checkpoint_interval_s.is_some() {
            return Err(bad(format!("[{table}] \"{k}\" and checkpoint_interval_s both set the checkpoint interval; keep one")));
        }
        Ok(())
    };
    // [set]: every override parsed on its own first (unknown keys, wrong
    // types), so that an error names it; then all together (ranges, which
    // may depend on each other: t_end_s and interval_s)
    let mut sets = Vec::new();
    for (k, v) in &spec.set {
        reserved(k, "set")?;
        let s = set_string(k, v);
        Scene::from_toml_with_sets(&base, &scene_origin, std::slice::from_ref(&s))
            .map_err(|e| bad(format!("[set] \"{k}\" = {}: {}", canonical(v), inner(&e))))?;
        sets.push(s);
    }
    resolve(&base, &scene_origin, &sets).map_err(|e| bad(format!("[set]: {}", inner(&e))))?;
    if let Some(c) = spec.checkpoint_interval_s {
        if !(c.is_finite() && c > 0.0) {
            return Err(bad(format!(
                "checkpoint_interval_s = {c} is out of range: a time > 0 in s"
            )));
        }
        sets.push(format!(
            "output.checkpoint_interval_s={}",
            crate::scene::toml_float(c)
        ));
        resolve(&base, &scene_origin, &sets)
            .map_err(|e| bad(format!("checkpoint_interval_s = {c}: {}", inner(&e))))?;
    }
    // [grid]
    let mut grid_keys = Vec::new();
    let mut grid_values: Vec<Vec<toml::Value>> = Vec::new();
    if let Some(grid) = &spec.grid {
        if grid.is_empty() {
            return Err(bad(
                "[grid] has no keys: list values to sweep, or leave the table out".into(),
            ));
        }
        for (k, v) in grid {
            reserved(k, "grid")?;
            if spec.set.contains_key(k) {
                return Err(bad(format!(
                    "\"{k}\" is both in [set] and in [grid]; keep one"
                )));
            }
            let toml::Value::Array(vals) = v else {
                return Err(bad(format!(
                    "[grid] \"{k}\" = {} must be a list of values",
                    canonical(v)
                )));
            };
            if vals.is_empty() {
                return Err(bad(format!(
                    "[grid] \"{k}\" = [] is empty: list at least one value"
                )));
            }
            let mut seen = BTreeSet::new();
            for x in vals {
                if !seen.insert(canonical(x)) {
                    return Err(bad(format!("[grid] \"{k}\" lists {} twice", canonical(x))));
                }
                let mut s = sets.clone();
                s.push(set_string(k, x));
                resolve(&base, &scene_origin, &s).map_err(|e| {
                    bad(format!("[grid] \"{k}\" = {}: {}", canonical(x), inner(&e)))
                })?;
            }
            grid_keys.push(k.clone());
            grid_values.push(vals.clone());
        }
    }
    // every combination (last key fastest), seeds innermost
    let mut combos: Vec<Vec<toml::Value>> = vec![Vec::new()];
    for vals in &grid_values {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                vals.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push(v.clone());
                    c
                })
            })
            .collect();
    }
    let mut runs = Vec::new();
    let mut ids = BTreeSet::new();
    for combo in &combos {
        let overrides: Vec<(String, toml::Value)> = grid_keys
            .iter()
            .cloned()
            .zip(combo.iter().cloned())
            .collect();
        let mut s = sets.clone();
        s.extend(overrides.iter().map(|(k, v)| set_string(k, v)));
        let point = overrides
            .iter()
            .map(|(k, v)| format!("{k} = {}", canonical(v)))
            .collect::<Vec<_>>()
            .join(", ");
        for &seed in &spec.seeds {
            let mut s = s.clone();
            s.push(format!("seed={seed}"));
            let mut r = resolve(&base, &scene_origin, &s)
                .map_err(|e| bad(format!("the run with {point}: {}", inner(&e))))?;
            if r.scene.output.checkpoint_interval_s.is_none() {
                // scheduled checkpoints on every engine: t_end / 10 by default
                s.push(format!(
                    "output.checkpoint_interval_s={}",
                    crate::scene::toml_float(r.scene.output.t_end_s / 10.0)
                ));
                r = resolve(&base, &scene_origin, &s)
                    .map_err(|e| bad(format!("the run with {point}: {}", inner(&e))))?;
            }
            let id = run_id(&overrides, seed);
            if !ids.insert(id.clone()) {
                return Err(bad(format!(
                    "two runs get the id '{id}'; make their grid values differ"
                )));
            }
            let scene_toml = r.scene.to_toml();
            runs.push(RunDef {
                id,
                seed,
                values: combo.clone(),
                resolved: r,
                scene_toml,
            });
        }
    }
    Ok(Plan {
        origin,
        text,
        spec,
        grid_keys,
        runs,
    })
}

/// The keys (as paths) whose values differ between two scene texts, the
/// ones a user sets first (the derived `box.side_m` and `particles.count`
/// last), at most three.
fn first_difference(a: &str, b: &str) -> String {
    let (Ok(ta), Ok(tb)) = (a.parse::<toml::Table>(), b.parse::<toml::Table>()) else {
        return "its scene".into();
    };
    fn walk(a: &toml::Table, b: &toml::Table, prefix: &str, out: &mut Vec<(String, String)>) {
        let keys: BTreeSet<&String> = a.keys().chain(b.keys()).collect();
        for k in keys {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match (a.get(k), b.get(k)) {
                (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
                    walk(x, y, &path, out)
                }
                (x, y) if x != y => {
                    let show = |v: Option<&toml::Value>| v.map_or("(unset)".to_string(), canonical);
                    let text = format!("{path} = {} there, {} here", show(x), show(y));
                    out.push((path, text));
                }
                _ => {}
            }
        }
    }
    let mut d = Vec::new();
    walk(&ta, &tb, "", &mut d);
    d.sort_by_key(|(p, _)| p == "box.side_m" || p == "particles.count");
    if d.is_empty() {
        return "its scene".into();
    }
    d.into_iter()
        .take(3)
        .map(|(_, t)| t)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Check that `out` is empty, absent, or holds this same sweep (possibly
/// with fewer grid values or seeds); nothing is written.
pub fn check_out(plan: &Plan, out: &Path) -> Result<()> {
    if out.exists() && !out.is_dir() {
        return Err(Error::Input(format!(
            "--out '{}' is a file, not a directory",
            out.display()
        )));
    }
    let mpath = out.join(super::MANIFEST);
    if !mpath.exists() {
        let non_empty = std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_some());
        if non_empty {
            return Err(Error::Input(format!(
                "--out '{}' is not empty and holds no sweep ({} missing); give an empty or new directory",
                out.display(),
                super::MANIFEST
            )));
        }
        return Ok(());
    }
    let old = Manifest::read(&mpath)?;
    let different = |why: String| {
        Error::Input(format!(
            "--out '{}' holds a different sweep ({why}); give another directory",
            out.display()
        ))
    };
    if old.grid_keys != plan.grid_keys {
        return Err(different(format!(
            "grid keys [{}] there, [{}] here",
            old.grid_keys.join(", "),
            plan.grid_keys.join(", ")
        )));
    }
    for row in &old.rows {
        let Some(run) = plan.runs.iter().find(|r| r.id == row.id) else {
            return Err(different(format!(
                "its run '{}' (seed {}) is not in this sweep",
                row.id, row.seed
            )));
        };
        let p = out.join("runs").join(&row.id).join("scene.resolved.toml");
        if let Ok(t) = std::fs::read_to_string(&p) {
            if t != run.scene_toml {
                return Err(different(format!(
                    "run '{}': {}",
                    row.id,
                    first_difference(&t, &run.scene_toml)
                )));
            }
        }
    }
    Ok(())
}

/// Write the sweep into `out`: `runs/<id>/scene.resolved.toml` (left alone
/// when already there), `sweep.toml` and `manifest.csv`. Call
/// [`check_out`] first.
pub fn prepare(plan: &Plan, out: &Path) -> Result<()> {
    check_out(plan, out)?;
    for r in &plan.runs {
        let dir = out.join("runs").join(&r.id);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io("create", &dir, e))?;
        let p = dir.join("scene.resolved.toml");
        if std::fs::read_to_string(&p).ok().as_deref() != Some(r.scene_toml.as_str()) {
            write_atomic(&p, r.scene_toml.as_bytes())?;
        }
    }
    write_atomic(&out.join(super::SWEEP_COPY), plan.text.as_bytes())?;
    plan.manifest(out).write(&out.join(super::MANIFEST))
}

/// Whether a run folder holds a finished run of this scene
/// ([`crate::scene::same_scene`]: keys added since it ran take their defaults).
pub fn is_done(dir: &Path, scene_toml: &str) -> bool {
    state::of_folder(dir) == RunState::Done
        && std::fs::read_to_string(dir.join("scene.resolved.toml"))
            .is_ok_and(|stored| crate::scene::same_scene(&stored, scene_toml))
}
