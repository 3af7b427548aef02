//! Neighbour lists: periodic Delaunay triangulation (spade, ghosts,
//! canonical edges), Gabriel screening, the short-range cell-list pairs and
//! the full pair-list rebuild, N = 2000 and 32000, clustered configuration;
//! and the re-triangulation of a run (both lists rebuilt after a small move:
//! flip repair, occluder lists, cell list, merge; the probe's `PROBE=retri`)
//! at N = 2000 in the clustered film, at the random start and in the
//! aggregated film of a 1 ms run (voids wider than a quarter box).
//! Throughput is per particle.

mod common;

use capfilm::neighbors::rebuild::Rebuilder;
use capfilm::neighbors::{capillary_edges, delaunay, pairs_within, Screening};
use capfilm::scene::RebuildPolicy;
use capfilm::system::as_points;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn neighbors(c: &mut Criterion) {
    let mut g = c.benchmark_group("neighbors");
    for n in [2000usize, 32000] {
        let sim = common::clustered_sim(n, &[]);
        let x = as_points(&sim.y()[..2 * n]).to_vec();
        let bbox = sim.system().bbox;
        let p = &sim.system().particles;
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("delaunay_periodic", n), &n, |b, _| {
            b.iter(|| delaunay(&x, &bbox).unwrap())
        });
        let tri = delaunay(&x, &bbox).unwrap();
        g.bench_with_input(BenchmarkId::new("gabriel_screening", n), &n, |b, _| {
            b.iter(|| capillary_edges(&tri, &x, &bbox, Screening::Gabriel))
        });
        let gap = sim.system().forces.short_range_gap(0.5 * p.max_radius()) + sim.rebuilder().skin;
        g.bench_with_input(BenchmarkId::new("cell_list_pairs", n), &n, |b, _| {
            b.iter(|| pairs_within(&x, &p.radius, &bbox, gap))
        });
        let mut rb: Rebuilder = sim.rebuilder().clone();
        g.bench_with_input(BenchmarkId::new("full_rebuild", n), &n, |b, _| {
            b.iter(|| {
                rb.reset();
                rb.build(&x, p, &bbox).unwrap()
            })
        });
    }
    for (state, sim) in [
        ("clustered", common::clustered_sim(2000, &[])),
        ("random", common::random_sim(2000)),
        ("aggregated", common::film_sim()),
    ] {
        let n = sim.n();
        let xp = as_points(&sim.y()[..2 * n]).to_vec();
        let mut xm = xp.clone();
        let (p, bbox) = (&sim.system().particles, sim.system().bbox);
        let mut rb: Rebuilder = sim.rebuilder().clone();
        rb.policy = RebuildPolicy::EveryStep;
        rb.build(&xm, p, &bbox).unwrap();
        let mut k = 0usize;
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("retriangulation", state), &n, |b, _| {
            b.iter(|| {
                k += 1;
                for (q, (moved, start)) in xm.iter_mut().zip(&xp).enumerate() {
                    let s = 1e-9 * (((q * 7 + k * 13) % 11) as f64 / 5.0 - 1.0);
                    *moved = [start[0] + s, start[1] - s];
                }
                rb.build(&xm, p, &bbox).unwrap()
            })
        });
    }
    g.finish();
}

criterion_group! {name = benches; config = common::config(); targets = neighbors}
criterion_main!(benches);
