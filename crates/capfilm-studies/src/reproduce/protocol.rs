//! The reproduction protocol ([`PROTOCOL`]) and the resolved scene of a
//! system and seed under it and the options ([`scene_for`]).

use crate::reproduce::options::ReproduceOptions;
use capfilm::error::Result;
use capfilm::scene::systems::SystemDef;
use capfilm::scene::{Resolved, Scene};

/// The reproduction protocol: overrides applied to every scene before the
/// user's `--set`s. The overdamped model (ζ r' = ΣF: m/ζ ≈ 2.8 ns is far
/// below the capillary approach time; it drops the contact dashpot and
/// lubrication, and `paper/ASSUMPTIONS.md` checks it against the paper's
/// inertial model) integrated with the sparse Rosenbrock method at a loose
/// tolerance (the timestep study, `validation/timestep/REPORT.md`, checks
/// that this does not move the observables beyond the seed spread), to
/// 100 µs (10× the paper's 10 µs) on a log output grid of 10 points per
/// decade from 10 ns, without trajectory files. The inertial model at the
/// same tolerance costs ~1.6× more steps; on this shared 2-core machine the
/// 48 runs to 100 µs take about 1900 CPU-seconds overdamped.
pub const PROTOCOL: [&str; 8] = [
    "dynamics.model=\"overdamped\"",
    "solver.method=\"rosenbrock\"",
    "solver.rtol=1e-2",
    "output.time_grid=\"log\"",
    "output.interval_s=1e-8",
    "output.points_per_decade=10",
    "output.t_end_s=1e-4",
    "output.trajectory_interval_s=0",
];

/// The resolved scene of `sys` for seed `seed` under the protocol and the
/// options.
pub fn scene_for(sys: &SystemDef, seed: u64, opts: &ReproduceOptions) -> Result<Resolved> {
    // the protocol on top of the paper's scheme's list settings (the
    // defaults it was made under: `capfilm::scene::PAPER_SCHEME`)
    let protocol: Vec<String> = PROTOCOL.iter().map(|s| s.to_string()).collect();
    let mut sets = capfilm::scene::paper_scheme_with(&protocol);
    if let Some(n) = opts.particles {
        sets.push(format!("particles.count={n}"));
    }
    if let Some(t) = opts.t_end_s {
        sets.push(format!("output.t_end_s={t:e}"));
    }
    sets.extend(opts.sets.iter().cloned());
    sets.push(format!("seed={seed}"));
    Scene::from_toml_with_sets(sys.toml, &format!("data/scenes/{}.toml", sys.name), &sets)?
        .resolve()
}
