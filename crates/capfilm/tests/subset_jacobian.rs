//! The subset Jacobian of the multirate inner steps (`OdeSystem::jacobian_subset`,
//! `solver.inner_jacobian = "current"`, docs/DESIGN.md §17): on the clustered
//! paper scene, the Jacobian of a subset of particles is the principal
//! submatrix of the full Jacobian at the same state, bit for bit, for the
//! stiff short-range W-matrix of the default (docs/DESIGN.md §17, "Stop
//! 29"), the whole short-range one and for every pair in it.

use capfilm::init::clustered::clustered_simulation;
use capfilm::solvers::{Jacobian, JacobianKind, OdeSystem};

/// Dense m×m matrices (mass, kx) from a first-order Jacobian's triplets,
/// duplicates summed.
fn dense(jac: &Jacobian) -> (Vec<f64>, Vec<f64>) {
    let m = jac.m;
    let (mut mass, mut kx) = (vec![0.0; m * m], vec![0.0; m * m]);
    for (t, &(r, c)) in jac.idx.iter().enumerate() {
        let k = r as usize * m + c as usize;
        mass[k] += jac.mass[t];
        kx[k] += jac.kx[t];
    }
    (mass, kx)
}

fn check(sets: &[&str]) {
    let sets: Vec<String> = [
        "dynamics.model=\"overdamped\"",
        "solver.method=\"multirate\"",
    ]
    .iter()
    .chain(sets)
    .map(|s| s.to_string())
    .collect();
    let mut sim = clustered_simulation(300, 3, &sets).unwrap();
    let y = sim.y().to_vec();
    let n = y.len() / 2;
    // every 7th particle and, to take whole contact groups, its successor
    let parts: Vec<usize> = (0..n).filter(|i| i % 7 == 0 || i % 7 == 1).collect();
    let comps: Vec<usize> = parts.iter().flat_map(|&i| [2 * i, 2 * i + 1]).collect();
    let sys = sim.system_mut();
    for kind in [JacobianKind::SpdApprox, JacobianKind::Exact] {
        let mut full = Jacobian::default();
        assert!(sys.jacobian(0.0, &y, kind, &mut full));
        assert!(sys.prepare_subset(&comps));
        let mut sub = Jacobian::default();
        assert!(sys.jacobian_subset(0.0, &y, kind, &mut sub));
        assert_eq!(sub.m, comps.len());
        assert!(!sub.second_order);
        let (fm, fk) = dense(&full);
        let (sm, sk) = dense(&sub);
        let (mf, ms) = (full.m, sub.m);
        let mut off_diagonal = 0;
        for (a, &p) in comps.iter().enumerate() {
            for (b, &q) in comps.iter().enumerate() {
                let (s, f) = (a * ms + b, p * mf + q);
                assert_eq!(sm[s].to_bits(), fm[f].to_bits(), "mass ({p}, {q})");
                assert_eq!(sk[s].to_bits(), fk[f].to_bits(), "kx ({p}, {q}) {kind:?}");
                off_diagonal += usize::from(p / 2 != q / 2 && sk[s] != 0.0);
            }
        }
        // the subset holds coupled particles (the check is not vacuous)
        assert!(off_diagonal > 0, "no pair inside the subset");
        // only the subset's triplets: the diagonal blocks and the pairs
        // with both ends in it (8 each)
        assert_eq!((sub.idx.len() - 4 * parts.len()) % 8, 0);
    }
    // a subset that is not whole particles has none
    assert!(sys.prepare_subset(&[0, 2, 3]));
    let mut sub = Jacobian::default();
    assert!(!sys.jacobian_subset(0.0, &y, JacobianKind::SpdApprox, &mut sub));
}

#[test]
fn subset_jacobian_is_the_principal_submatrix() {
    check(&["solver.jacobian=\"auto-short-range\""]);
}

#[test]
fn subset_jacobian_is_the_principal_submatrix_with_every_short_range_pair() {
    check(&["solver.jacobian=\"short-range\""]);
}

#[test]
fn subset_jacobian_is_the_principal_submatrix_with_every_pair() {
    check(&["solver.jacobian=\"spd-approx\""]);
}
