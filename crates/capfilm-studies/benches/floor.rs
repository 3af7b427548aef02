//! The named per-step floor of the paper's scheme at N = 2000 (issue 16,
//! part 3; docs/DESIGN.md §16): plain loops over prepared arrays on the
//! paper scene's own pairs (clustered configuration, default screening
//! `"line-of-sight"`, `performance::floor`) — the conservative force pass
//! with the line-of-sight weight over each capillary pair's occluder list,
//! the pairwise damping split, 2N normal variates with the kick–drift
//! update — each alone and together, next to one step of the
//! scheme itself (`verlet_step`, as in `benches/steps.rs`; and
//! `verlet_step_threads/1`, `/2`: in pools of 1 and 2 threads, the second
//! with the helper thread) on the same configuration. `capfilm study performance --lammps` times the same loops
//! in its own run and prints "paper step / floor".

use capfilm_studies::performance::floor::{Floor, FLOOR_N};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;

fn floor(c: &mut Criterion) {
    let n = FLOOR_N;
    let mut g = c.benchmark_group("floor");
    g.throughput(Throughput::Elements(n as u64));
    let mut f = Floor::paper(n, &[]).expect("floor arrays");
    eprintln!(
        "floor N = {n}: {} pairs ({} capillary, {} short-range); {} capillary pairs with {} occluder candidates",
        f.pairs, f.capillary_pairs, f.short_pairs, f.los_pairs, f.occluders
    );
    g.bench_with_input(BenchmarkId::new("forces", n), &n, |b, _| {
        b.iter(|| f.forces())
    });
    g.bench_with_input(BenchmarkId::new("damping_split", n), &n, |b, _| {
        b.iter(|| f.damping())
    });
    g.bench_with_input(BenchmarkId::new("noise_and_update", n), &n, |b, _| {
        b.iter(|| f.noise())
    });
    f.reset();
    g.bench_with_input(BenchmarkId::new("floor_step", n), &n, |b, _| {
        b.iter(|| {
            f.step();
            black_box(f.damped_pairs())
        })
    });
    let mut sim =
        capfilm::init::clustered::clustered_simulation(n, 1, &[]).expect("clustered state");
    g.bench_with_input(BenchmarkId::new("verlet_step", n), &n, |b, _| {
        b.iter(|| sim.step(f64::INFINITY).unwrap())
    });
    // the same step in a pool of 1 and of 2 threads: with 2, the helper
    // thread (`capfilm::helper`) takes the force pass's tail, the damped
    // pairs and the variates beside it (the same bits)
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("rayon pool");
        let mut sim =
            capfilm::init::clustered::clustered_simulation(n, 1, &[]).expect("clustered state");
        g.bench_with_input(
            BenchmarkId::new("verlet_step_threads", threads),
            &n,
            |b, _| pool.install(|| b.iter(|| sim.step(f64::INFINITY).unwrap())),
        );
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2))
        .configure_from_args();
    targets = floor
}
criterion_main!(benches);
