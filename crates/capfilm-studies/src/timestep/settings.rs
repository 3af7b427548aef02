//! What `capfilm study timestep` runs: its settings (one [`Variant`] each,
//! listed by [`variants`]), its size ([`Size`]: [`FULL`], [`QUICK`]) and the
//! resolved scene of a setting and seed.

use capfilm::error::Result;
use capfilm::scene::{Resolved, Scene, DEFAULT_SCENE};

/// One setting of the study.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Family: "dt", "rtol", "h_max", "rebuild".
    pub family: &'static str,
    /// Short name (also the run directory).
    pub name: String,
    /// Human label.
    pub label: String,
    /// The setting's `--set` overrides.
    pub sets: Vec<String>,
}

fn v(family: &'static str, name: String, label: String, sets: &[String]) -> Variant {
    Variant {
        family,
        name,
        label,
        sets: sets.to_vec(),
    }
}

/// Size of the study: particles, seeds, end time.
#[derive(Clone, Copy, Debug)]
pub struct Size {
    pub particles: usize,
    pub seeds: usize,
    pub t_end_s: f64,
}

/// The full study's size.
pub const FULL: Size = Size {
    particles: 500,
    seeds: 4,
    t_end_s: 2e-6,
};
/// The `--quick` study's size.
pub const QUICK: Size = Size {
    particles: 150,
    seeds: 6,
    t_end_s: 1e-6,
};

const PROD: [&str; 2] = ["solver.method=\"rosenbrock\"", "solver.rtol=1e-2"];

/// The settings of the study (the first of each family is its finest).
pub fn variants(quick: bool) -> Vec<Variant> {
    let prod: Vec<String> = PROD.iter().map(|s| s.to_string()).collect();
    let mut out = Vec::new();
    let dts: &[f64] = if quick {
        &[0.5, 1.0, 2.0]
    } else {
        &[0.25, 0.5, 1.0, 2.0, 4.0]
    };
    for &f in dts {
        out.push(v(
            "dt",
            format!("verlet-dt{f}e-10"),
            format!("verlet Δt = {f}e-10 s"),
            &[
                "solver.method=\"verlet\"".into(),
                format!("solver.dt_s={f}e-10"),
            ],
        ));
    }
    let rtols: &[i32] = if quick {
        &[4, 3, 2]
    } else {
        &[7, 6, 5, 4, 3, 2]
    };
    for &k in rtols {
        out.push(v(
            "rtol",
            format!("rosenbrock-rtol1e-{k}"),
            format!("rosenbrock rtol = 1e-{k}"),
            &[
                "solver.method=\"rosenbrock\"".into(),
                format!("solver.rtol=1e-{k}"),
            ],
        ));
    }
    let hmax: &[i32] = if quick { &[9] } else { &[10, 9, 8] };
    for &k in hmax {
        let mut s = prod.clone();
        s.push(format!("solver.h_max_s=1e-{k}"));
        out.push(v(
            "h_max",
            format!("rosenbrock-hmax1e-{k}"),
            format!("rosenbrock rtol 1e-2, h_max = 1e-{k} s"),
            &s,
        ));
    }
    let od: &[i32] = if quick { &[2] } else { &[3, 2] };
    for &k in od {
        out.push(v(
            "model",
            format!("overdamped-rosenbrock-rtol1e-{k}"),
            format!("overdamped, rosenbrock rtol = 1e-{k}"),
            &[
                "dynamics.model=\"overdamped\"".into(),
                "solver.method=\"rosenbrock\"".into(),
                format!("solver.rtol=1e-{k}"),
            ],
        ));
    }
    let mut s = prod.clone();
    s.push("neighbors.rebuild=\"every-step\"".into());
    out.push(v(
        "rebuild",
        "rebuild-every-step".into(),
        "rosenbrock rtol 1e-2, rebuild every step".into(),
        &s,
    ));
    // the default method (`capfilm run`'s: overdamped multirate with the
    // embedded scene's settings, [`Variant::on_default`]) at its tolerances
    let mr: &[(&str, &str)] = if quick {
        &[("3e-2", "3e-2")]
    } else {
        &[
            ("1e-3", "1e-3"),
            ("1e-2", "1e-2"),
            ("3e-2", "3e-2"),
            ("1e-1", "1e-1"),
        ]
    };
    for &(name, value) in mr {
        out.push(v(
            DEFAULT_FAMILY,
            format!("{DEFAULT_PREFIX}{name}"),
            format!("overdamped, multirate rtol = {value} (the default method)"),
            &[format!("solver.rtol={value}")],
        ));
    }
    let fracs: &[f64] = if quick { &[0.25] } else { &[0.1, 0.25, 0.5] };
    for &f in fracs {
        let mut s = prod.clone();
        s.push("neighbors.rebuild=\"displacement\"".into());
        s.push(format!("neighbors.displacement_fraction={f}"));
        out.push(v(
            "rebuild",
            format!("rebuild-displacement{f}"),
            format!("rosenbrock rtol 1e-2, rebuild after {f} R_min"),
            &s,
        ));
    }
    out
}

/// The family of the default method's settings: the embedded default scene's
/// dynamics and solver (`capfilm run`'s), only the tolerance varied.
pub const DEFAULT_FAMILY: &str = "default";
/// The run-directory prefix of that family's settings (`…3e-2` is the
/// default's own tolerance, `capfilm::setup::DEFAULT_RTOL`).
pub const DEFAULT_PREFIX: &str = "overdamped-multirate-rtol";

impl Variant {
    /// Whether the setting runs on the embedded default scene's dynamics and
    /// solver settings (the default method) rather than on the paper
    /// scheme's list and tolerance settings and the inertial model.
    pub fn on_default(&self) -> bool {
        self.family == DEFAULT_FAMILY
    }
}

/// The resolved scene of a variant and seed.
pub fn scene(variant: &Variant, size: Size, seed: u64, user: &[String]) -> Result<Resolved> {
    // the study was made under the paper's scheme's list and tolerance
    // settings (the defaults until issue 11's switch); its variants choose
    // the methods, except the default method's family, which keeps the
    // default scene's
    let mut sets = if variant.on_default() {
        Vec::new()
    } else {
        capfilm::scene::paper_scheme_with(&[])
    };
    sets.extend([
        format!("particles.count={}", size.particles),
        format!("output.t_end_s={:e}", size.t_end_s),
        "output.time_grid=\"log\"".into(),
        "output.interval_s=1e-8".into(),
        "output.points_per_decade=10".into(),
        "output.trajectory_interval_s=0".into(),
    ]);
    if !variant.on_default() {
        sets.push("dynamics.model=\"inertial\"".into());
    }
    sets.extend(user.iter().cloned());
    sets.extend(variant.sets.iter().cloned());
    sets.push(format!("seed={seed}"));
    Scene::from_toml_with_sets(DEFAULT_SCENE, "data/scenes/mono-100nm.toml", &sets)?.resolve()
}
