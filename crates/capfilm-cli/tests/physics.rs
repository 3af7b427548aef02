//! Physics invariants of the force field and the dynamics.

mod common;

use capfilm::simulation::Simulation;
use capfilm::solvers::{Jacobian, JacobianKind, OdeSystem};

/// A small dense random configuration with every force on, some pairs in
/// contact, inside lubrication range and far apart.
fn crowded(sets: &[&str]) -> Simulation {
    let mut all = vec![
        "particles.count=60",
        "particles.coverage=0.35",
        "particles.radii_m=[80e-9, 120e-9]",
        "particles.fractions=[0.5, 0.5]",
        "lubrication.through_contact=true",
        // a method both models take (the default, multirate, is overdamped
        // only); the forces and Jacobians tested here do not depend on it
        "solver.method=verlet",
    ];
    all.extend_from_slice(sets);
    let r = common::resolved("", &all);
    let mut sim = Simulation::new(&r).unwrap();
    // push particles together so that contacts exist: shrink the box image
    let n = r.n;
    for q in 0..2 * n {
        sim.y_mut()[q] *= 0.93;
    }
    if sim.system().second_order().is_some() {
        for q in 2 * n..4 * n {
            sim.y_mut()[q] = 0.3 * (((q * 7919) % 13) as f64 - 6.0) / 6.0;
        }
    }
    sim.rebuild().unwrap();
    sim
}

#[test]
fn pair_forces_sum_to_zero() {
    for model in ["inertial", "overdamped"] {
        let mut sim = crowded(&[&format!("dynamics.model={model}")]);
        std::sync::Arc::make_mut(&mut sim.system_mut().forces).drag = false;
        let y = sim.y().to_vec();
        let f = sim.system_mut().total_force(&y).to_vec();
        let (mut sx, mut sy, mut scale) = (0.0, 0.0, 0.0f64);
        for v in &f {
            sx += v[0];
            sy += v[1];
            scale = scale.max(v[0].abs()).max(v[1].abs());
        }
        // each pair adds +f and −f exactly; only the summation order rounds
        let bound = 64.0 * f64::EPSILON * scale * f.len() as f64;
        assert!(
            sx.abs() <= bound && sy.abs() <= bound,
            "{model}: Σ F = ({sx:e}, {sy:e}), bound {bound:e}"
        );
        assert!(scale > 0.0);
        let short = sim
            .system()
            .pairs
            .count(capfilm::neighbors::pairlist::SHORT);
        assert!(
            short > 0,
            "the configuration must exercise the short-range forces"
        );
    }
}

/// The analytic Jacobian against central finite differences of f.
#[test]
fn analytic_jacobian_matches_finite_differences() {
    for model in ["inertial", "overdamped"] {
        let mut sim = crowded(&[
            &format!("dynamics.model={model}"),
            "capillary.model=bessel",
            "capillary.inverse_capillary_length_per_m=2e6",
        ]);
        let y = sim.y().to_vec();
        let dim = y.len();
        let mut jac = Jacobian::default();
        assert!(sim
            .system_mut()
            .jacobian(0.0, &y, JacobianKind::Exact, &mut jac));
        // dense J from the reduced form
        let m = jac.m;
        let mut kx = vec![0.0; m * m];
        let mut kv = vec![0.0; m * m];
        let mut mass = vec![0.0; m];
        for (t, &(r, c)) in jac.idx.iter().enumerate() {
            kx[r as usize * m + c as usize] += jac.kx[t];
            kv[r as usize * m + c as usize] += jac.kv[t];
            if r == c {
                mass[r as usize] += jac.mass[t];
            }
        }
        let mut f_plus = vec![0.0; dim];
        let mut f_minus = vec![0.0; dim];
        let mut worst = 0.0f64;
        let mut compared = 0usize;
        for col in 0..dim {
            let h = if col < m { 1e-13 } else { 1e-7 };
            let mut yp = y.clone();
            let mut ym = y.clone();
            yp[col] += h;
            ym[col] -= h;
            sim.system_mut().rhs(0.0, &yp, &mut f_plus);
            sim.system_mut().rhs(0.0, &ym, &mut f_minus);
            for row in 0..dim {
                let fd = (f_plus[row] - f_minus[row]) / (2.0 * h);
                // analytic entry of the full Jacobian
                let an = if jac.second_order {
                    match (row < m, col < m) {
                        (true, true) => 0.0,
                        (true, false) => {
                            if row == col - m {
                                1.0
                            } else {
                                0.0
                            }
                        }
                        (false, true) => kx[(row - m) * m + col] / mass[row - m],
                        (false, false) => kv[(row - m) * m + col - m] / mass[row - m],
                    }
                } else {
                    kx[row * m + col] / mass[row]
                };
                let scale = an.abs().max(fd.abs()).max(1e-300);
                if scale > 1e-3 * col_scale(&kx, &kv, &mass, m, jac.second_order, row) {
                    worst = worst.max((an - fd).abs() / scale);
                    compared += 1;
                }
            }
        }
        eprintln!("{model}: {compared} entries compared, worst relative error {worst:e}");
        assert!(
            compared > 4 * dim,
            "{model}: too few non-zero entries compared ({compared})"
        );
        // central differences: truncation O(h²) plus round-off O(ε/h) relative
        assert!(
            worst < 1e-4,
            "{model}: worst relative Jacobian error {worst:e}"
        );
    }
}

fn col_scale(kx: &[f64], kv: &[f64], mass: &[f64], m: usize, second: bool, row: usize) -> f64 {
    let r = if second && row >= m {
        row - m
    } else {
        row.min(m - 1)
    };
    let mut s = 0.0f64;
    for c in 0..m {
        s = s
            .max(kx[r * m + c].abs() / mass[r])
            .max(kv[r * m + c].abs() / mass[r]);
    }
    s
}

/// Without noise the overdamped dynamics is a gradient flow of the
/// conservative potential: U(t) never increases (checked at every step of
/// an adaptive run, allowing for the local error of each step).
#[test]
fn overdamped_potential_never_increases() {
    let mut sim = crowded(&[
        "dynamics.model=overdamped",
        "brownian.enabled=false",
        "solver.method=dopri5",
        "solver.rtol=1e-8",
    ]);
    let mut steps = 0;
    let mut total_drop = 0.0;
    while sim.t() < 2e-8 && steps < 20000 {
        // compare U before and after a step on the same frozen pair list
        let x = capfilm::system::as_points(&sim.y()[..2 * sim.n()]).to_vec();
        if sim.rebuilder().needs_rebuild(&x) {
            sim.rebuild().unwrap();
        }
        let u0 = sim.system().potential(sim.y());
        sim.step(2e-8).unwrap();
        let u1 = sim.system().potential(sim.y());
        assert!(
            u1 <= u0 + 1e-12 * u0.abs(),
            "step {steps}: U rose from {u0:e} to {u1:e}"
        );
        total_drop += u0 - u1;
        steps += 1;
    }
    assert!(steps > 10 && total_drop > 0.0);
}
