//! Physics invariants of whole runs (the force-field invariants are in
//! `tests/physics.rs`): conservation of total momentum when only pair forces
//! act, and no tunnelling through the contact spring at the paper's
//! parameters.

mod common;

use capfilm::simulation::Simulation;

/// Unit round-off u = ε/2.
const U: f64 = f64::EPSILON / 2.0;

/// Total momentum Σ m_i v_i.
fn momentum(sim: &Simulation) -> [f64; 2] {
    let n = sim.n();
    let m = &sim.system().particles.mass;
    let mut p = [0.0; 2];
    for (i, mi) in m.iter().enumerate() {
        p[0] += mi * sim.y()[2 * n + 2 * i];
        p[1] += mi * sim.y()[2 * n + 2 * i + 1];
    }
    p
}

/// Σ_i m_i (|v_x| + |v_y|), Σ_pairs |s_e| (pair-force magnitudes) and the
/// largest number of pairs at one particle.
fn scales(sim: &Simulation) -> (f64, f64, usize) {
    let n = sim.n();
    let p = &sim.system().particles;
    let y = sim.y();
    let mv: f64 = (0..n)
        .map(|i| p.mass[i] * (y[2 * n + 2 * i].abs() + y[2 * n + 2 * i + 1].abs()))
        .sum();
    let pl = &sim.system().pairs;
    let mut fsum = 0.0;
    let mut degree = vec![0usize; n];
    for (k, &[i, j]) in pl.pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        degree[i] += 1;
        degree[j] += 1;
        let r = sim
            .system()
            .bbox
            .delta([y[2 * i], y[2 * i + 1]], [y[2 * j], y[2 * j + 1]]);
        let l = r[0].hypot(r[1]);
        let nrm = [r[0] / l, r[1] / l];
        let vn = (y[2 * n + 2 * j] - y[2 * n + 2 * i]) * nrm[0]
            + (y[2 * n + 2 * j + 1] - y[2 * n + 2 * i + 1]) * nrm[1];
        fsum += sim
            .system()
            .forces
            .pair_term(p, pl.flags[k], i, j, l, Some(vn))
            .s
            .abs();
    }
    (mv, fsum, degree.into_iter().max().unwrap_or(0))
}

/// A dense inertial scene with random initial velocities, no noise.
fn moving(method: &str) -> Simulation {
    let r = common::resolved(
        "",
        &[
            "particles.count=50",
            "particles.coverage=0.4",
            "particles.radii_m=[80e-9, 120e-9]",
            "particles.fractions=[0.5, 0.5]",
            "brownian.enabled=false",
            "dynamics.model=inertial",
            &format!("solver.method={method}"),
            "solver.dt_s=1e-10",
            "output.t_end_s=1e-6",
        ],
    );
    let mut sim = Simulation::new(&r).unwrap();
    let n = r.n;
    for q in 0..2 * n {
        // deterministic pseudo-random velocities up to ±0.5 m/s, net drift
        sim.y_mut()[2 * n + q] = 0.5 * (((q * 7919 + 13) % 101) as f64 / 50.0 - 1.0);
    }
    sim.rebuild().unwrap();
    sim
}

/// Run `steps` steps and return (|ΔP| max over the run, accumulated
/// round-off bound, largest pair-force sum seen).
///
/// Bound: pair forces enter particle i and j with opposite signs, so every
/// step changes P only by rounding. Per step each velocity component is
/// updated by at most (2 + 2z) additions (two half-kicks or one RK
/// combination, and up to two damping-split pair updates per incident
/// pair, z = most pairs at a particle), each rounding m_i v_i by ≤ u m_i|v_i|;
/// each increment carries ≤ (z + 4) u relative error (summation over z
/// pairs, the product with h and the division by m_i), on a total of
/// ≤ b h Σ_i Σ_{e∋i}|s_e| = 2 b h Σ_e |s_e| (b = Σ|b_k| ≤ 2 of the RK
/// weights). A safety factor 4 covers the rounding of the Euclidean terms
/// this count leaves out.
fn drift(sim: &mut Simulation, steps: usize) -> (f64, f64, f64) {
    let p0 = momentum(sim);
    let (mut worst, mut bound, mut fmax) = (0.0f64, 0.0, 0.0f64);
    for _ in 0..steps {
        let (mv, fsum, z) = scales(sim);
        let info = sim.step(1e-6).unwrap();
        let z = z as f64;
        bound += 4.0 * U * ((2.0 + 2.0 * z) * mv + (z + 4.0) * 2.0 * 2.0 * info.h * fsum);
        fmax = fmax.max(fsum);
        let p = momentum(sim);
        worst = worst.max((p[0] - p0[0]).abs()).max((p[1] - p0[1]).abs());
    }
    (worst, bound, fmax)
}

#[test]
fn momentum_is_conserved_without_drag_and_noise() {
    for method in ["verlet", "verlet-explicit", "rk4", "dopri5"] {
        let mut sim = moving(method);
        std::sync::Arc::make_mut(&mut sim.system_mut().forces).drag = false;
        let p0 = momentum(&sim);
        let (mv0, _, _) = scales(&sim);
        let (worst, bound, fmax) = drift(&mut sim, 1500);
        let short = sim.system().pairs.short.len();
        eprintln!(
            "{method}: |ΔP| = {worst:.3e}, bound {bound:.3e}, Σm|v| = {mv0:.3e}, P0 = {p0:?}, Σ|s| max {fmax:.2e} N, {short} short pairs, t = {:.2e}",
            sim.t()
        );
        assert!(
            worst <= bound,
            "{method}: |ΔP| = {worst:e} > bound {bound:e}"
        );
        // the bound is tight enough to mean something
        assert!(
            bound < 1e-9 * mv0,
            "{method}: bound {bound:e} vs Σm|v| {mv0:e}"
        );
        assert!(short > 0, "{method}: no short-range pairs exercised");
    }
}

/// With drag on, momentum decays by far more than the round-off bound: the
/// test above would see a momentum leak.
#[test]
fn drag_makes_momentum_decay_far_beyond_the_bound() {
    let mut sim = moving("verlet");
    let (worst, bound, _) = drift(&mut sim, 200);
    assert!(worst > 1e6 * bound, "|ΔP| = {worst:e}, bound {bound:e}");
}

/// Static overlap at contact of two 100 nm particles: k_p δ = F_cap + F_vdW
/// with F_cap = 2πγ Q²/L (Q = R sin φ, L ≈ 2R) and F_vdW = A R_ij/(6 d_min²):
/// 5.65e-9 N + 5.2e-10 N over k_p = 1 N/m gives δ ≈ 6.2 nm.
fn static_overlap() -> f64 {
    let (r, gamma, phi, a, dmin, kp) = (100e-9, 0.072, 30f64.to_radians(), 1e-20, 0.4e-9, 1.0);
    let q = r * phi.sin();
    let f_cap = 2.0 * std::f64::consts::PI * gamma * q * q / (2.0 * r);
    let f_vdw = a * (r / 2.0) / (6.0 * dmin * dmin);
    (f_cap + f_vdw) / kp
}

#[test]
fn no_tunnelling_at_the_paper_parameters() {
    let d0 = static_overlap();
    assert!((d0 - 6.2e-9).abs() < 0.2e-9, "static overlap {d0:e}");
    let r = common::resolved(
        "",
        &[
            "particles.count=60",
            "particles.coverage=0.4",
            "solver.method=verlet",
            "solver.dt_s=1e-10",
            "output.t_end_s=4e-7",
        ],
    );
    let mut sim = Simulation::new(&r).unwrap();
    sim.rebuild().unwrap();
    let n = r.n;
    let radius = sim.system().particles.radius.clone();
    let (mut max_overlap, mut min_ratio) = (0.0f64, f64::INFINITY);
    let mut contacts_seen = 0usize;
    while sim.t() < 4e-7 {
        sim.step(4e-7).unwrap();
        let x = sim.positions();
        let mut contacts = 0;
        for i in 0..n {
            for j in i + 1..n {
                let dd = sim.system().bbox.delta(x[i], x[j]);
                let l = dd[0].hypot(dd[1]);
                let rs = radius[i] + radius[j];
                max_overlap = max_overlap.max(rs - l);
                min_ratio = min_ratio.min(l / rs);
                contacts += usize::from(l < rs);
            }
        }
        contacts_seen = contacts_seen.max(contacts);
    }
    eprintln!(
        "max overlap {max_overlap:.3e} m = {:.2} δ_static, min L/(Ri+Rj) = {min_ratio:.4}, up to {contacts_seen} contacts",
        max_overlap / d0
    );
    assert!(contacts_seen >= 5, "the run must form contacts");
    assert!(max_overlap > 0.3 * d0, "contacts must load the spring");
    assert!(
        max_overlap < 0.2 * 100e-9,
        "max overlap {max_overlap:e} m ≥ 0.2 R"
    );
    assert!(
        min_ratio > 0.5,
        "a pair reached L = {min_ratio} (R_i + R_j)"
    );
}
