//! Whole steps at N = 2000 (clustered configuration, paper scene):
//! one velocity-Verlet step with the damping split and the Brownian
//! increment (rebuilds amortised as they fall), and one Rosenbrock
//! (ROS34PW2) step split into its parts: SPD Jacobian assembly, numeric
//! Cholesky with the symbolic analysis reused, a fresh symbolic + numeric
//! factorisation, one stage solve; and a complete fixed-size step.
//! Throughput is per particle.

mod common;

use capfilm::solvers::rosenbrock::linsolve::{Factorization, StageSolver};
use capfilm::solvers::rosenbrock::{Rosenbrock, Scheme};
use capfilm::solvers::{Jacobian, JacobianKind, OdeSystem, Solver};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn steps(c: &mut Criterion) {
    let n = 2000usize;
    let mut g = c.benchmark_group("steps");
    g.throughput(Throughput::Elements(n as u64));
    let mut sim = common::clustered_sim(n, &[]);
    g.bench_with_input(BenchmarkId::new("verlet_step", n), &n, |b, _| {
        b.iter(|| sim.step(f64::INFINITY).unwrap())
    });
    for model in ["inertial", "overdamped"] {
        let set = format!("dynamics.model={model}");
        let mut sim = common::clustered_sim(n, &[&set]);
        let y = sim.y().to_vec();
        let mut jac = Jacobian::default();
        g.bench_with_input(
            BenchmarkId::new(format!("ros_jacobian_{model}"), n),
            &n,
            |b, _| {
                b.iter(|| {
                    sim.system_mut()
                        .jacobian(0.0, &y, JacobianKind::SpdApprox, &mut jac)
                })
            },
        );
        sim.system_mut()
            .jacobian(0.0, &y, JacobianKind::SpdApprox, &mut jac);
        let h = if model == "inertial" { 2e-9 } else { 5e-9 };
        let hg = h * 0.435866521508459;
        let mut lin = StageSolver::default();
        lin.factor(&jac, hg, Factorization::Llt).unwrap();
        lin.factor(&jac, hg, Factorization::Llt).unwrap();
        g.bench_with_input(
            BenchmarkId::new(format!("ros_llt_numeric_{model}"), n),
            &n,
            |b, _| b.iter(|| lin.factor(&jac, hg, Factorization::Llt).unwrap()),
        );
        g.bench_with_input(
            BenchmarkId::new(format!("ros_llt_symbolic_numeric_{model}"), n),
            &n,
            |b, _| {
                b.iter(|| {
                    lin.invalidate_pattern();
                    lin.factor(&jac, hg, Factorization::Llt).unwrap()
                })
            },
        );
        let mut jac2 = jac.clone();
        g.bench_with_input(
            BenchmarkId::new(format!("ros_llt_symbolic_reused_order_numeric_{model}"), n),
            &n,
            |b, _| {
                b.iter(|| {
                    // a new pattern id: the analysis reuses the previous ordering
                    jac2.pattern += 1;
                    lin.factor(&jac2, hg, Factorization::Llt).unwrap()
                })
            },
        );
        let r = vec![1e-9; y.len()];
        let mut u = vec![0.0; y.len()];
        g.bench_with_input(
            BenchmarkId::new(format!("ros_stage_solve_{model}"), n),
            &n,
            |b, _| b.iter(|| lin.solve(&jac, &r, &mut u)),
        );
        let mut ros =
            Rosenbrock::new(Scheme::Ros34pw2, 1e-3, f64::INFINITY, 1e-18, None).with_fixed_step(h);
        let mut t = 0.0;
        let mut yy = y.clone();
        g.bench_with_input(
            BenchmarkId::new(format!("ros34pw2_step_{model}"), n),
            &n,
            |b, _| {
                b.iter(|| {
                    ros.invalidate();
                    ros.step(sim.system_mut(), &mut t, &mut yy, f64::INFINITY)
                        .unwrap()
                })
            },
        );
    }
    g.finish();
}

criterion_group! {name = benches; config = common::config(); targets = steps}
criterion_main!(benches);
