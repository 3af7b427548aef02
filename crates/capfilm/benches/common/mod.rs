//! Shared set-up of the criterion benchmarks: the paper scene at N particles
//! in a partially aggregated configuration (`capfilm::init::clustered`),
//! with its neighbour lists built.
#![allow(dead_code)]

use capfilm::init::clustered::clustered_simulation;
use capfilm::simulation::Simulation;
use criterion::Criterion;
use std::time::Duration;

/// A simulation of the paper scene with `n` particles, clustered, lists built.
pub fn clustered_sim(n: usize, sets: &[&str]) -> Simulation {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let sim = clustered_simulation(n, 1, &sets).expect("clustered state");
    let pl = &sim.system().pairs;
    eprintln!(
        "clustered N = {n}: {} pairs ({} capillary, {} short-range)",
        pl.len(),
        pl.count(capfilm::neighbors::pairlist::CAPILLARY),
        pl.count(capfilm::neighbors::pairlist::SHORT)
    );
    sim
}

/// A simulation of the paper scene with `n` particles at its random start
/// (seed 1), lists built.
pub fn random_sim(n: usize) -> Simulation {
    let r = capfilm::init::clustered::paper_scene(n, &[]).expect("paper scene");
    let mut sim = Simulation::new(&r).expect("random start");
    sim.rebuild().expect("pair list");
    sim
}

/// The aggregated film: the paper scene at the final positions of the
/// committed 1 ms run of the default method
/// (`validation/performance/long-runs/multirate-1ms/seed-1/final.csv`: IOF
/// 0.82, 4 clusters, voids wider than a quarter box), lists built.
pub fn film_sim() -> Simulation {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../validation/performance/long-runs/multirate-1ms/seed-1/final.csv");
    let (pts, _) = capfilm::output::read_positions(&path).expect("the film's positions");
    capfilm::init::clustered::paper_simulation_at(&pts, &[]).expect("the film's state")
}

/// Criterion with a modest measurement time (the machine is shared).
pub fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .configure_from_args()
}
