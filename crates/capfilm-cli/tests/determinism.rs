//! Same scene and seed → byte-identical outputs whatever the number of
//! threads (docs/DESIGN.md §7), on a scene large enough that the force loop takes its
//! parallel path; a different seed gives different outputs.

mod common;

use capfilm::simulation::Simulation;
use common::{assert_same_files, assert_success, run_env};
use std::path::Path;

/// Pairs at which the force and gather passes go parallel.
const PARALLEL_PAIRS: usize = capfilm::forces::PAR_MIN_PAIRS;

/// 48000 particles without capillary screening: ~3N Delaunay edges plus the
/// short-range pairs, above the parallel threshold (checked below). 30
/// verlet steps.
const BIG: [&str; 7] = [
    "particles.count=48000",
    "capillary.screening=none",
    "output.t_end_s=3e-9",
    "output.interval_s=1e-9",
    "brownian.enabled=true",
    "solver.method=verlet",
    "dynamics.model=inertial",
];

fn sets(extra: &[&str]) -> Vec<String> {
    BIG.iter()
        .chain(extra)
        .flat_map(|s| ["--set".to_string(), s.to_string()])
        .collect()
}

fn run_threads(out: &Path, threads: &str, extra: &[&str]) {
    let mut args = vec!["run".to_string(), "--out".into(), out.display().to_string()];
    args.extend(sets(extra));
    let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    let o = run_env(&args, &[("RAYON_NUM_THREADS", threads)]);
    assert_success(&format!("{threads} threads {extra:?}"), &o);
}

#[test]
fn the_scene_uses_the_parallel_force_path() {
    let r = common::resolved("", &BIG);
    let mut sim = Simulation::new(&r).unwrap();
    sim.rebuild().unwrap();
    let pairs = sim.system().pairs.pairs.len();
    assert!(
        pairs >= PARALLEL_PAIRS,
        "{pairs} pairs: the determinism scene must exceed {PARALLEL_PAIRS}"
    );
}

fn same_for_any_thread_count(extra: &[&str]) {
    let d = common::tmp();
    let one = d.path().join("t1");
    run_threads(&one, "1", extra);
    for threads in ["2", "3"] {
        let other = d.path().join(format!("t{threads}"));
        run_threads(&other, threads, extra);
        assert_same_files(
            &format!("{threads} threads vs 1 {extra:?}"),
            &one,
            &other,
            &common::EXACT_OUTPUTS,
        );
    }
}

#[test]
fn inertial_verlet_is_identical_on_1_2_and_3_threads() {
    same_for_any_thread_count(&[]);
}

#[test]
fn overdamped_dopri5_is_identical_on_1_2_and_3_threads() {
    same_for_any_thread_count(&[
        "dynamics.model=overdamped",
        "solver.method=dopri5",
        "output.t_end_s=1e-9",
        "output.interval_s=5e-10",
    ]);
}

/// The default method (multirate, overdamped, rtol 1e-2, skin 1.6 R; the
/// short-range W above 50 particles): the overrides only undo BIG's verlet.
#[test]
fn overdamped_multirate_is_identical_on_1_2_and_3_threads() {
    same_for_any_thread_count(&[
        "dynamics.model=overdamped",
        "solver.method=multirate",
        "solver.rtol=1e-2",
        "output.t_end_s=1e-9",
        "output.interval_s=5e-10",
    ]);
}

/// The same with the split noise (`brownian.coupling = "split"`; the
/// default `auto` is the drift coupling for multirate).
#[test]
fn split_coupled_multirate_is_identical_on_1_2_and_3_threads() {
    same_for_any_thread_count(&[
        "dynamics.model=overdamped",
        "solver.method=multirate",
        "solver.rtol=1e-2",
        "brownian.coupling=split",
        "output.t_end_s=1e-9",
        "output.interval_s=5e-10",
    ]);
}

#[test]
fn a_different_seed_gives_different_output() {
    let d = common::tmp();
    let small = |out: &Path, seed: &str| {
        let mut args = vec!["run".to_string(), "--out".into(), out.display().to_string()];
        args.extend(common::small_scene_args(40, &[&format!("seed={seed}")]));
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        assert_success(seed, &run_env(&args, &[]));
    };
    let (a, b, c) = (d.path().join("a"), d.path().join("b"), d.path().join("c"));
    small(&a, "1");
    small(&b, "2");
    small(&c, "1");
    assert_same_files("same seed", &a, &c, &common::EXACT_OUTPUTS);
    for n in ["final.csv", "timeseries.csv", "trajectory.xyz"] {
        assert_ne!(
            std::fs::read(a.join(n)).unwrap(),
            std::fs::read(b.join(n)).unwrap(),
            "{n}: seeds 1 and 2 gave the same bytes"
        );
    }
}

/// With explicit positions the seed drives only the Brownian stream: two
/// seeds must still give different trajectories (the stream is seeded).
#[test]
fn the_seed_drives_the_noise_stream() {
    let d = common::tmp();
    let pos: Vec<String> = (0..16)
        .map(|k| {
            format!(
                "[{:e}, {:e}]",
                2.5e-7 + 5e-7 * (k % 4) as f64,
                2.5e-7 + 5e-7 * (k / 4) as f64
            )
        })
        .collect();
    let placement = format!("particles.positions_m=[{}]", pos.join(", "));
    let run_seed = |out: &Path, seed: &str| {
        let mut args = vec!["run".to_string(), "--out".into(), out.display().to_string()];
        args.extend(common::small_scene_args(
            16,
            &[&placement, "box.side_m=2e-6", &format!("seed={seed}")],
        ));
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        assert_success(seed, &run_env(&args, &[]));
    };
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    run_seed(&a, "7");
    run_seed(&b, "8");
    let frame0 = |dir: &Path| -> Vec<String> {
        std::fs::read_to_string(dir.join("trajectory.xyz"))
            .unwrap()
            .lines()
            .skip(2)
            .take(16)
            .map(str::to_string)
            .collect()
    };
    assert_eq!(frame0(&a), frame0(&b), "same explicit placement at t = 0");
    assert_ne!(
        std::fs::read(a.join("final.csv")).unwrap(),
        std::fs::read(b.join("final.csv")).unwrap(),
        "seeds 7 and 8 gave the same final state"
    );
}
