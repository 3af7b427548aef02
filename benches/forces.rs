//! Force evaluation (all forces of the paper scene: capillary 1/L over the
//! screened Delaunay edges, contact, vdW, lubrication, drag) and Jacobian
//! assembly, N = 2000 and 32000, clustered configuration. Throughput is per
//! particle.

mod common;

use capfilm::solvers::{Jacobian, JacobianKind, OdeSystem};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn forces(c: &mut Criterion) {
    let mut g = c.benchmark_group("forces");
    for n in [2000usize, 32000] {
        let mut sim = common::clustered_sim(n, &[]);
        let y = sim.y.clone();
        let mut dy = vec![0.0; y.len()];
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("rhs_inertial", n), &n, |b, _| {
            b.iter(|| sim.sys.rhs(0.0, &y, &mut dy))
        });
        let p = 2 * n;
        let mut a = vec![0.0; p];
        g.bench_with_input(BenchmarkId::new("conservative_accel", n), &n, |b, _| {
            b.iter(|| sim.sys.conservative_accel(&y[..p], &mut a))
        });
        let mut v = y[p..].to_vec();
        g.bench_with_input(BenchmarkId::new("damp_half_step", n), &n, |b, _| {
            b.iter(|| sim.sys.damp(&y[..p], &mut v, 0.5e-10, false))
        });
        let mut jac = Jacobian::default();
        g.bench_with_input(BenchmarkId::new("jacobian_spd", n), &n, |b, _| {
            b.iter(|| sim.sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut jac))
        });
    }
    g.finish();
}

criterion_group! {name = benches; config = common::config(); targets = forces}
criterion_main!(benches);
