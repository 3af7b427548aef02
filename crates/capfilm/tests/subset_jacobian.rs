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
    check_with(sets, false);
}

/// `check`; `mid_threshold`: the stiff W's threshold set to the median of
/// the pairs' largest stiffness entries, so that it leaves out half of the
/// pairs (at the default threshold every pair of this clustered state is
/// stiff, and the stiff W is the whole short-range one), and only the SPD
/// approximation (the multirate default's kind; each kind sorts its own
/// pairs).
fn check_with(sets: &[&str], mid_threshold: bool) {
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
    let kinds: &[JacobianKind] = if mid_threshold {
        let mut all = Jacobian::default();
        assert!(sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut all));
        // each pair's 8 triplets after the 4 n of the diagonal blocks
        let mut largest: Vec<f64> = all.kx[4 * n..]
            .chunks(8)
            .map(|b| b.iter().fold(0.0, |m: f64, v| m.max(v.abs())))
            .collect();
        largest.sort_by(f64::total_cmp);
        sys.jacobian_stiff_min = Some(largest[largest.len() / 2]);
        let pairs = sys.pairs.clone();
        sys.update_pairs(pairs, false);
        &[JacobianKind::SpdApprox]
    } else {
        &[JacobianKind::SpdApprox, JacobianKind::Exact]
    };
    let mut pairs_in_w = None;
    for &kind in kinds {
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
        pairs_in_w = Some((full.idx.len() - 4 * n) / 8);
    }
    if mid_threshold {
        // the threshold left pairs out (the check is not the whole W's)
        let whole = sys
            .pairs
            .flags
            .iter()
            .filter(|&&f| f & capfilm::neighbors::pairlist::SHORT != 0)
            .count();
        let kept = pairs_in_w.unwrap_or(whole);
        assert!(
            0 < kept && 2 * kept <= whole + 1,
            "{kept} of {whole} short-range pairs in W"
        );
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
fn subset_jacobian_is_the_principal_submatrix_of_a_stiff_w_that_leaves_pairs_out() {
    check_with(&["solver.jacobian=\"stiff-short-range\""], true);
}

#[test]
fn subset_jacobian_is_the_principal_submatrix_with_every_short_range_pair() {
    check(&["solver.jacobian=\"short-range\""]);
}

#[test]
fn subset_jacobian_is_the_principal_submatrix_with_every_pair() {
    check(&["solver.jacobian=\"spd-approx\""]);
}
