//! Force evaluation (all forces of the paper scene: capillary 1/L over the
//! screened Delaunay edges, contact, vdW, lubrication, drag) and Jacobian
//! assembly, N = 2000 and 32000, clustered configuration. Throughput is per
//! particle.

mod common;

use capfilm::solvers::{Jacobian, JacobianKind, OdeSystem};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

fn forces(c: &mut Criterion) {
    let mut g = c.benchmark_group("forces");
    for n in bench_sizes() {
        let mut sim = common::clustered_sim(n, &[]);
        let y = sim.y().to_vec();
        let mut dy = vec![0.0; y.len()];
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("rhs_inertial", n), &n, |b, _| {
            b.iter(|| sim.system_mut().rhs(0.0, &y, &mut dy))
        });
        let p = 2 * n;
        let mut a = vec![0.0; p];
        g.bench_with_input(BenchmarkId::new("conservative_accel", n), &n, |b, _| {
            b.iter(|| sim.system_mut().conservative_accel(&y[..p], &mut a))
        });
        let mut v = y[p..].to_vec();
        g.bench_with_input(BenchmarkId::new("damp_half_step", n), &n, |b, _| {
            b.iter(|| sim.system_mut().damp(&y[..p], &mut v, 0.5e-10, false))
        });
        // the two evaluation paths (bit-identical results), velocities on
        let sys = sim.system();
        let consts = sys.forces.pair_consts(&sys.particles, &sys.pairs);
        let x = capfilm::system::as_points(&y[..p]);
        let vel = capfilm::system::as_points(&y[p..]);
        let mut f = vec![[0.0; 2]; n];
        let mut buf = Vec::new();
        g.bench_with_input(BenchmarkId::new("eval_serial_fused", n), &n, |b, _| {
            b.iter(|| {
                sys.forces.eval_fused(
                    &sys.particles,
                    &sys.bbox,
                    &sys.pairs,
                    &consts,
                    x,
                    Some(vel),
                    &mut f,
                )
            })
        });
        g.bench_with_input(BenchmarkId::new("eval_parallel_two_pass", n), &n, |b, _| {
            b.iter(|| {
                sys.forces.eval_two_pass(
                    &sys.particles,
                    &sys.bbox,
                    &sys.pairs,
                    &consts,
                    x,
                    Some(vel),
                    &mut f,
                    &mut buf,
                    true,
                )
            })
        });
        let mut jac = Jacobian::default();
        g.bench_with_input(BenchmarkId::new("jacobian_spd", n), &n, |b, _| {
            b.iter(|| {
                sim.system_mut()
                    .jacobian(0.0, &y, JacobianKind::SpdApprox, &mut jac)
            })
        });
    }
    g.finish();
}

/// Locality: the same clustered configuration with the particle ids
/// shuffled at random (as after random placement) and sorted along a Morton
/// (Z-order) curve; serial fused force evaluation on each.
fn locality(c: &mut Criterion) {
    use capfilm::init::clustered::clustered_state;
    use capfilm::simulation::Simulation;
    use rand::seq::SliceRandom;
    use rand::SeedableRng;
    let mut g = c.benchmark_group("locality");
    for n in bench_sizes().into_iter().filter(|&n| n >= 32000) {
        let (r, y) = clustered_state(n, 1, &[]).unwrap();
        let mut shuffled: Vec<usize> = (0..n).collect();
        shuffled.shuffle(&mut rand_pcg::Pcg64::seed_from_u64(3));
        let by_morton =
            capfilm::init::morton_permutation(capfilm::system::as_points(&y[..2 * n]), r.side);
        g.throughput(Throughput::Elements(n as u64));
        for (name, perm) in [
            ("as_placed", (0..n).collect::<Vec<_>>()),
            ("random_ids", shuffled),
            ("morton_ids", by_morton),
        ] {
            let mut yp = vec![0.0; y.len()];
            for (new, &old) in perm.iter().enumerate() {
                yp[2 * new] = y[2 * old];
                yp[2 * new + 1] = y[2 * old + 1];
            }
            let mut sim = Simulation::with_state(&r, 0.0, yp.clone()).unwrap();
            sim.rebuild().unwrap();
            let sys = sim.system();
            let consts = sys.forces.pair_consts(&sys.particles, &sys.pairs);
            let x = capfilm::system::as_points(&yp[..2 * n]);
            let mut f = vec![[0.0; 2]; n];
            g.bench_with_input(
                BenchmarkId::new(format!("eval_serial_fused_{name}"), n),
                &n,
                |b, _| {
                    b.iter(|| {
                        sys.forces.eval_fused(
                            &sys.particles,
                            &sys.bbox,
                            &sys.pairs,
                            &consts,
                            x,
                            None,
                            &mut f,
                        )
                    })
                },
            );
        }
    }
    g.finish();
}

/// Screening rules: the serial fused force evaluation (overdamped, no
/// velocities) at N = 2000, clustered, under "gabriel" and under
/// "line-of-sight" (the weight from the current positions at every call).
fn screening(c: &mut Criterion) {
    let mut g = c.benchmark_group("screening");
    let n = 2000;
    g.throughput(Throughput::Elements(n as u64));
    for rule in ["gabriel", "line-of-sight"] {
        let set = format!("capillary.screening=\"{rule}\"");
        let sim = common::clustered_sim(n, &[set.as_str()]);
        let sys = sim.system();
        if let Some(o) = &sys.pairs.occluders {
            eprintln!("line-of-sight N = {n}: {} occluder candidates", o.total());
        }
        let consts = sys.forces.pair_consts(&sys.particles, &sys.pairs);
        let x = capfilm::system::as_points(&sim.y()[..2 * n]);
        let mut f = vec![[0.0; 2]; n];
        g.bench_with_input(BenchmarkId::new(format!("eval_{rule}"), n), &n, |b, _| {
            b.iter(|| {
                sys.forces.eval_fused(
                    &sys.particles,
                    &sys.bbox,
                    &sys.pairs,
                    &consts,
                    x,
                    None,
                    &mut f,
                )
            })
        });
    }
    g.finish();
}

/// `capillary.neighbors = "all"`: the Barnes–Hut far field alone
/// (`FarField::add`, tree built at every call, θ = 0.3) on the clustered
/// paper scene at N = 2000 … 128000 (`CAPFILM_FAR_N` to change), for the
/// N log N claim of docs/DESIGN.md §15: µs per particle should grow like
/// log N. The form is pinned (`capillary.model = "auto"` switches from 1/L
/// to K1 between N = 8000 and 32000, as the box grows): `tree_asymptotic`
/// and `tree_bessel` (K1 costs more per kernel, the same walk). The work
/// per target (cells visited, kernel evaluations) is printed: it does not
/// depend on the machine's load.
fn far_field(c: &mut Criterion) {
    let mut g = c.benchmark_group("far_field");
    let sizes: Vec<usize> = std::env::var("CAPFILM_FAR_N")
        .ok()
        .map(|s| s.split(',').filter_map(|v| v.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![2000, 8000, 32000, 128000]);
    for model in ["asymptotic", "bessel"] {
        for &n in &sizes {
            let set = format!("capillary.model=\"{model}\"");
            let sim = common::clustered_sim(
                n,
                &[
                    "capillary.screening=\"none\"",
                    "capillary.neighbors=\"all\"",
                    set.as_str(),
                ],
            );
            let sys = sim.system();
            let cap = sys.forces.capillary.as_ref().expect("capillary on");
            let far = cap.far.as_ref().expect("a far field");
            let x = capfilm::system::as_points(&sim.y()[..2 * n]);
            let mut f = vec![[0.0; 2]; n];
            let w = far.add_counted(
                x,
                &cap.charge,
                cap.two_pi_gamma,
                cap.form,
                cap.q,
                &sys.bbox,
                &mut f,
            );
            eprintln!(
                "far_field {model} N = {n}: per target {:.1} cells visited, {:.1} kernel evaluations",
                w.cells as f64 / n as f64,
                w.kernels as f64 / n as f64
            );
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(BenchmarkId::new(format!("tree_{model}"), n), &n, |b, _| {
                b.iter(|| {
                    far.add(
                        x,
                        &cap.charge,
                        cap.two_pi_gamma,
                        cap.form,
                        cap.q,
                        &sys.bbox,
                        &mut f,
                    )
                })
            });
        }
    }
    g.finish();
}

criterion_group! {name = benches; config = common::config(); targets = forces, locality, screening, far_field}
criterion_main!(benches);

/// N = 2000, 8000, 32000, or the list in `CAPFILM_BENCH_N` (comma-separated).
fn bench_sizes() -> Vec<usize> {
    std::env::var("CAPFILM_BENCH_N")
        .ok()
        .map(|s| s.split(',').filter_map(|v| v.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![2000, 8000, 32000])
}
