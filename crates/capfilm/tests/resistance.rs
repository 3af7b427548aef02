//! Lubrication in the overdamped model as a pair resistance
//! (`lubrication.overdamped = "resistance"`, docs/DESIGN.md §2): on the
//! clustered paper scene, a partial evaluation (the multirate inner steps)
//! gives the full evaluation's velocities of its particles bit for bit,
//! lubricated groups that reach outside the subset included; the W-matrix
//! holds the resistance as a symmetric mass.

use capfilm::init::clustered::clustered_simulation;
use capfilm::solvers::{Jacobian, JacobianKind, OdeSystem};

fn sets(extra: &[&str]) -> Vec<String> {
    [
        "dynamics.model=\"overdamped\"",
        "solver.method=\"multirate\"",
        "lubrication.overdamped=\"resistance\"",
    ]
    .iter()
    .chain(extra)
    .map(|s| s.to_string())
    .collect()
}

#[test]
fn a_partial_evaluation_through_the_resistance_is_the_full_one() {
    let mut sim = clustered_simulation(300, 3, &sets(&[])).unwrap();
    let y = sim.y().to_vec();
    let n = y.len() / 2;
    let sys = sim.system_mut();
    let mut full = vec![0.0; 2 * n];
    sys.rhs(0.0, &y, &mut full);
    // without the resistance, for comparison
    let res = sys.resistance.take();
    let mut plain = vec![0.0; 2 * n];
    sys.rhs(0.0, &y, &mut plain);
    sys.resistance = res;
    let changed: Vec<usize> = (0..n)
        .filter(|&i| full[2 * i] != plain[2 * i] || full[2 * i + 1] != plain[2 * i + 1])
        .collect();
    assert!(
        changed.len() >= 10,
        "only {} of {n} particles lubricated in the clustered state",
        changed.len()
    );
    // every 5th particle: lubricated partners outside the subset
    let parts: Vec<usize> = (0..n).filter(|i| i % 5 == 0).collect();
    let comps: Vec<usize> = parts.iter().flat_map(|&i| [2 * i, 2 * i + 1]).collect();
    assert!(
        parts.iter().any(|p| changed.contains(p)),
        "no lubricated particle in the subset"
    );
    assert!(sys.prepare_subset(&comps));
    let mut part = vec![f64::NAN; 2 * n];
    sys.rhs_subset(0.0, &y, &mut part);
    for &q in &comps {
        assert_eq!(
            part[q].to_bits(),
            full[q].to_bits(),
            "component {q}: partial {} against full {}",
            part[q],
            full[q]
        );
    }
    let stats = sys.resistance.as_ref().unwrap().stats;
    assert!(stats.group_max >= 2, "{stats:?}");
}

#[test]
fn the_w_matrix_holds_the_resistance_as_a_symmetric_mass() {
    let mut sim = clustered_simulation(300, 3, &sets(&[])).unwrap();
    let y = sim.y().to_vec();
    let n = y.len() / 2;
    let sys = sim.system_mut();
    let mut jac = Jacobian::default();
    assert!(sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut jac));
    let m = jac.m;
    let mut mass = vec![0.0; m * m];
    for (t, &(r, c)) in jac.idx.iter().enumerate() {
        mass[r as usize * m + c as usize] += jac.mass[t];
    }
    let zeta = sys.particles.zeta.clone();
    let (mut off, mut raised) = (0, 0);
    for r in 0..m {
        for c in 0..m {
            assert_eq!(
                mass[r * m + c].to_bits(),
                mass[c * m + r].to_bits(),
                "M not symmetric at ({r}, {c})"
            );
            off += usize::from(r / 2 != c / 2 && mass[r * m + c] != 0.0);
        }
        raised += usize::from(mass[r * m + r] > zeta[r / 2]);
    }
    // lubricated pairs in W's pattern and on the diagonal
    assert!(off > 0 && raised > 0, "off-diagonal {off}, raised {raised}");
    // without the resistance M is diag(ζ)
    sys.resistance = None;
    let mut plain = Jacobian::default();
    assert!(sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut plain));
    for (t, &(r, c)) in plain.idx.iter().enumerate() {
        let want = if r == c { zeta[r as usize / 2] } else { 0.0 };
        assert_eq!(plain.mass[t], want, "({r}, {c}) of {n} particles");
    }
}
