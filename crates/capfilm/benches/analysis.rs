//! Structure measures at N = 2000 and 32000 (clustered configuration): the
//! full set of `analysis::measure` (bonds, IOF over the Delaunay triangles,
//! NBL, clusters, ψ6) given the triangulation, and g(r) to 5 diameters.
//! Throughput is per particle.

mod common;

use capfilm::analysis::{measure, rdf};
use capfilm::neighbors::delaunay;
use capfilm::system::as_points;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn analysis(c: &mut Criterion) {
    let mut g = c.benchmark_group("analysis");
    for n in [2000usize, 32000] {
        let sim = common::clustered_sim(n, &[]);
        let x = as_points(&sim.y()[..2 * n]).to_vec();
        let bbox = sim.system().bbox;
        let p = &sim.system().particles;
        let tri = delaunay(&x, &bbox).unwrap();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("iof_nbl_measure", n), &n, |b, _| {
            b.iter(|| measure(&x, &p.radius, &p.species, &bbox, &tri, 0.05).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("rdf_5d", n), &n, |b, _| {
            b.iter(|| rdf(&x, &p.radius, &p.species, &bbox, 1e-6, 200).unwrap())
        });
    }
    g.finish();
}

criterion_group! {name = benches; config = common::config(); targets = analysis}
criterion_main!(benches);
